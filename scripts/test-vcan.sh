#!/usr/bin/env bash
# The bus tests: tests/python/vcan/ under pytest, inside the vcan VM
# (scripts/vcan-vm.sh, five vcan links: an isolated run of example 1 puts the
# plant on vcan0 and node i on vcan<i>), with the pinned Python environment
# (scripts/python-env.sh), and the design of example 1 in the VM. Exits with
# pytest's status (or the design check's), or 125 if the VM could not be run.
# Extra arguments go to pytest.
#
#   scripts/test-vcan.sh                 the design check, then the suites (one VM)
#   scripts/test-vcan.sh --suites        the suites only
#   scripts/test-vcan.sh --design-check  the design check only (its own VM)
#
# The VM runs under TCG (no KVM), where one design takes minutes, so what
# needs no bus is made here on the host first, in target/python-prebuilt/
# (visible read-only in the VM, DSWMPC_PREBUILT): the in-process reference
# runs, and the host's tables file of example 1. The design check: the VM
# designs example 1 itself, at the deviation scale the host's design chose
# (the spec with `[design] deviation_scale` set: the same sets, lowering,
# bounds and checks, without trying the other scales, a third of the time),
# and must get the host's bytes of example 1 (the determinism promise across
# machines: an emulated CPU, another kernel). The bus tests read the VM's
# own tables (DSWMPC_TABLES_DIR) after the check in one VM; with --suites,
# the host's file, the bytes the check compares with. scripts/test.sh runs
# the suites alone, their wall-clock deadlines in the foreground, and the
# design check (no deadline) beside its other emulation and builds.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
mode=all
case "${1:-}" in
  --suites) mode=suites; shift ;;
  --design-check) mode=design; shift ;;
esac
scripts/python-env.sh >/dev/null
pre="$PWD/target/python-prebuilt"
[ "$mode" = design ] && pre="$PWD/target/vm-design-check"
rm -rf "$pre"
mkdir -p "$pre"
# copies of the binaries: a build beside this run (scripts/test.sh's lanes,
# or by hand) would relink target/release/ under the VM's processes
sim="$pre/dswmpc-sim" codegen="$pre/dswmpc-codegen"
cp target/release/dswmpc-sim "$sim"
cp target/release/dswmpc-codegen "$codegen"
export DSWMPC_SIM="$sim"
"$sim" lower examples/paper/example1.toml --out "$pre/host-example1-tables.bin" >/dev/null
"$codegen" design examples/paper/example1.toml --out "$pre/host-example1" --no-plots -q >/dev/null
scale=$(.venv/bin/python -c 'import json, sys; print(json.load(open(sys.argv[1]))["design_parameters"]["deviation_scale"])' "$pre/host-example1/design.json")
mkdir -p "$pre/at-scale"
.venv/bin/python - "$scale" examples/paper/example1.toml "$pre/at-scale/example1.toml" <<'PY'
import sys
scale, src, dst = sys.argv[1:]
text = open(src).read()
assert "[design]" not in text, "example 1 has a [design] table: set deviation_scale in it"
i = text.index("[[subsystem]]")
open(dst, "w").write(text[:i] + f"[design]\ndeviation_scale = {scale}\n\n" + text[i:])
PY
export DSWMPC_PREBUILT="$pre"
# the VM's design of example 1 against the host's bytes
check='mkdir -p /tmp/vm-tables &&
  "$DSWMPC_SIM" lower "$DSWMPC_PREBUILT/at-scale/example1.toml" --out /tmp/vm-tables/example1-tables.bin >/dev/null &&
  if cmp "$DSWMPC_PREBUILT/host-example1-tables.bin" /tmp/vm-tables/example1-tables.bin; then
    echo "vcan: example 1 designed in the VM (at the host'"'"'s deviation scale): the host'"'"'s tables file, byte for byte"
  else
    echo "vcan: example 1 designed in the VM gives other tables than the host" >&2; exit 1
  fi'
if [ "$mode" = design ]; then
  exec scripts/vcan-vm.sh --ifaces 1 --timeout "${DSWMPC_VCAN_TIMEOUT:-2400}" -- sh -c "$check"
fi
for k in 1; do
  "$sim" run "examples/paper/example$k.toml" --no-plots --out "$pre/inproc-example$k-15" > "$pre/stdout.txt"
  mv "$pre/stdout.txt" "$pre/inproc-example$k-15/stdout.txt"
done
"$sim" run examples/paper/example1.toml --no-plots --steps 30 --out "$pre/inproc-example1-30" > "$pre/stdout.txt"
mv "$pre/stdout.txt" "$pre/inproc-example1-30/stdout.txt"
# the processor-in-the-loop image (read from the host's tree in the VM)
DSWMPC_PIL_IMAGE="$(scripts/pil-image.sh 1 | tail -1)"
export DSWMPC_PIL_IMAGE
# the VM is slow: longer timeouts, slower bus clocks (tests/python/dswmpc_bus/procs.py)
export DSWMPC_TIMEOUT_SCALE="${DSWMPC_TIMEOUT_SCALE:-8}" DSWMPC_TIME_SCALE="${DSWMPC_TIME_SCALE:-10}"
if [ "$mode" = suites ]; then
  mkdir -p "$pre/tables"
  cp "$pre/host-example1-tables.bin" "$pre/tables/example1-tables.bin"
  tables="$pre/tables" check=true
else
  tables=/tmp/vm-tables
fi
exec scripts/vcan-vm.sh --ifaces 5 --timeout "${DSWMPC_VCAN_TIMEOUT:-2400}" -- \
  sh -c "$check"' && DSWMPC_TABLES_DIR="$0" exec "$@"' "$tables" \
  .venv/bin/python -m pytest -q -s -rfEsx --durations=4 -p no:cacheprovider tests/python/vcan "$@"
