#!/usr/bin/env bash
# The bus tests: tests/python/vcan/ under pytest, inside the vcan VM
# (scripts/vcan-vm.sh, five vcan links: an isolated run of example 1 puts the
# plant on vcan0 and node i on vcan<i>), with the pinned Python environment
# (scripts/python-env.sh). Exits with pytest's status, or 125 if the VM could
# not be run. Extra arguments go to pytest.
#
# The VM runs under TCG (no KVM), where one design takes minutes, so what
# needs no bus is made here on the host first, in target/python-prebuilt/
# (visible read-only in the VM, DSWMPC_PREBUILT): the in-process reference
# runs, and the host's tables file of example 1. The VM designs example 1
# itself first, at the deviation scale the host's design chose (the spec
# with `[design] deviation_scale` set: the same sets, lowering, bounds and
# checks, without trying the other scales, a third of the time), and must
# get the host's bytes of example 1 (the determinism promise across
# machines: an emulated CPU, another kernel); the bus tests then read the
# VM's own tables (DSWMPC_TABLES_DIR), nothing carried in.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/python-env.sh >/dev/null
pre="$PWD/target/python-prebuilt"
rm -rf "$pre"
mkdir -p "$pre"
# a copy of the binary: a build beside this run (by hand) would relink
# target/release/dswmpc-sim under the VM's processes
sim="$pre/dswmpc-sim"
cp target/release/dswmpc-sim "$sim"
export DSWMPC_SIM="$sim"
"$sim" lower examples/paper/example1.toml --out "$pre/host-example1-tables.bin" >/dev/null
target/release/dswmpc-codegen design examples/paper/example1.toml --out "$pre/host-example1" --no-plots -q >/dev/null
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
for k in 1; do
  "$sim" run "examples/paper/example$k.toml" --no-plots --out "$pre/inproc-example$k-15" > "$pre/stdout.txt"
  mv "$pre/stdout.txt" "$pre/inproc-example$k-15/stdout.txt"
done
"$sim" run examples/paper/example1.toml --no-plots --steps 30 --out "$pre/inproc-example1-30" > "$pre/stdout.txt"
mv "$pre/stdout.txt" "$pre/inproc-example1-30/stdout.txt"
export DSWMPC_PREBUILT="$pre"
# the processor-in-the-loop image (read from the host's tree in the VM)
DSWMPC_PIL_IMAGE="$(scripts/pil-image.sh 1 | tail -1)"
export DSWMPC_PIL_IMAGE
# the VM is slow: longer timeouts, slower bus clocks (tests/python/dswmpc_bus/procs.py)
export DSWMPC_TIMEOUT_SCALE="${DSWMPC_TIMEOUT_SCALE:-8}" DSWMPC_TIME_SCALE="${DSWMPC_TIME_SCALE:-10}"
exec scripts/vcan-vm.sh --ifaces 5 --timeout "${DSWMPC_VCAN_TIMEOUT:-2400}" -- \
  sh -c 'mkdir -p /tmp/vm-tables &&
    "$0" lower "$DSWMPC_PREBUILT/at-scale/example1.toml" --out /tmp/vm-tables/example1-tables.bin >/dev/null &&
    if cmp "$DSWMPC_PREBUILT/host-example1-tables.bin" /tmp/vm-tables/example1-tables.bin; then
      echo "vcan: example 1 designed in the VM (at the host'"'"'s deviation scale): the host'"'"'s tables file, byte for byte"
    else
      echo "vcan: example 1 designed in the VM gives other tables than the host" >&2; exit 1
    fi && DSWMPC_TABLES_DIR=/tmp/vm-tables exec "$@"' "$sim" \
  .venv/bin/python -m pytest -q -s -rfEsx -p no:cacheprovider tests/python/vcan "$@"
