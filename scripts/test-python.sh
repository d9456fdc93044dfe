#!/usr/bin/env bash
# The Python bus tests (tests/python/): the pinned venv (scripts/python-env.sh),
# a release dswmpc-sim (cargo builds it if anything changed), then
#  1. the host suites (test_protocol, test_faults, test_restart, test_identity,
#     test_pil with the firmware image of scripts/pil-image.sh) over python-can's
#     UDP multicast, in a network namespace of their own (`unshare --net`, only
#     loopback, with a multicast route): multicast never touches the machine's
#     own network;
#  2. tests/python/vcan in the vcan VM (scripts/test-vcan.sh), unless the
#     first argument is --host-only (scripts/test.sh runs the VM suites
#     itself, beside other stages).
# Both always run; the exit status is non-zero if either failed. Extra
# arguments go to the host's pytest (e.g. -k loss).
#
# The paper examples' tables files are made once first (`dswmpc-sim lower`,
# in target/python-tables/, DSWMPC_TABLES_DIR): the suites' runs read them
# (`run --tables`) instead of designing the spec again in every run.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
start=$(date +%s)
vm=1
if [ "${1:-}" = --host-only ]; then
  vm=0
  shift
fi
py="$(scripts/python-env.sh | tail -1)"
cargo build --release -q -p dswmpc-sim
# the processor-in-the-loop image of Example 1 (tests/python/test_pil.py)
DSWMPC_PIL_IMAGE="$(scripts/pil-image.sh 1 | tail -1)"
export DSWMPC_PIL_IMAGE
tables="$PWD/target/python-tables"
rm -rf "$tables"
mkdir -p "$tables"
pids=()
for e in 1 2 3; do
  target/release/dswmpc-sim lower "examples/paper/example$e.toml" \
    --out "$tables/example$e-tables.bin" >/dev/null &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
export DSWMPC_TABLES_DIR="$tables"

userns=()
[ "$(id -u)" -ne 0 ] && userns=(--map-root-user)
host=0
echo "test-python: the UDP multicast suites, in a fresh network namespace"
unshare --net "${userns[@]}" sh -c '
  set -e
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
  py="$1"; shift
  exec "$py" -m pytest -q -s -rfEsx --durations=8 --ignore=tests/python/vcan tests/python "$@"
' sh "$py" "$@" || host=$?

vcan=0
if [ "$vm" -eq 1 ]; then
  echo "test-python: the vcan suites, in the VM"
  scripts/test-vcan.sh || vcan=$?
fi

echo "test-python: host suites exit $host, vcan suites exit $vcan, $(( $(date +%s) - start )) s"
[ "$host" -eq 0 ] && [ "$vcan" -eq 0 ]
