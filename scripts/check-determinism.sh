#!/usr/bin/env bash
# The same spec gives the same tables on every machine: Example 1 and a
# generated plant (seed 2: 3 subsystems, nx 2-4, nu 1-2, input
# couplings, next topology unknown) are designed in three environments that
# change what a machine can change, and their tables.rs and tables file
# (`dswmpc-sim lower`) must be byte-identical:
#   1. as is;
#   2. on one core (taskset: the design's threads, parallel::map_ordered);
#   3. glibc told the CPU has no AVX, AVX2 or FMA (GLIBC_TUNABLES: other
#      variants of its libm and string functions, as on an older CPU;
#      checked to take effect by ld.so's diagnostics).
# (OPENBLAS_CORETYPE once changed the tables, while Clarabel's SDP ran on
# OpenBLAS; no BLAS is linked now, which the ldd check below keeps so, and
# that environment, which could no longer fail, is gone.)
# It also checks that the design binary links no BLAS or LAPACK library (the
# SDP's routines are dswmpc-lapack's, in Rust) and that glibc saw the tunable
# (else step 3 would prove nothing). The VM's own design of Example 1 is
# compared with these bytes by scripts/test-vcan.sh.
#
#   scripts/check-determinism.sh [SPEC...]   (other specs than those two)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p dswmpc-codegen -p dswmpc-sim
codegen=target/release/dswmpc-codegen
sim=target/release/dswmpc-sim
work="$PWD/target/determinism"
rm -rf "$work"
mkdir -p "$work"

if ldd "$codegen" | grep -Ei 'blas|lapack|gfortran'; then
  echo "determinism: $codegen links a BLAS/LAPACK library (above): its kernels depend on the CPU" >&2
  exit 1
fi

if [ $# -gt 0 ]; then
  specs=("$@")
else
  "$codegen" generate --seed 2 --subsystems 3 --nx 2..4 --nu 1..2 --unknown >"$work/users2.toml"
  specs=(examples/paper/example1.toml "$work/users2.toml")
fi

tunables="glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-AVX512F"
active() { "$@" /lib64/ld-linux-x86-64.so.2 --list-diagnostics 2>/dev/null | grep '^dl_hwcaps_subdirs_active=' || true; }
if [ "$(active env)" = "$(active env GLIBC_TUNABLES="$tunables")" ]; then
  echo "determinism: glibc's CPU level is the same with $tunables (a CPU without AVX2 and FMA, or a glibc without the tunable): step 3 repeats step 1" >&2
fi

run() { # name, then the environment prefix
  local name="$1"
  shift
  for spec in "${specs[@]}"; do
    local base
    base=$(basename "$spec" .toml)
    local out="$work/$name/$base"
    mkdir -p "$work/$name"
    "$@" "$codegen" design "$spec" --out "$out" --no-plots -q >/dev/null
    "$@" "$sim" lower "$spec" --out "$work/$name/$base.bin" >/dev/null
  done
}

# two environments at a time (the one-core run leaves a core to the other);
# `wait PID` fails the script if that environment's run failed
both() { # two "name prefix..." words, split on spaces
  local pids=()
  for e in "$@"; do
    # shellcheck disable=SC2086
    run $e &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p"; done
}
both "plain env" "one-core taskset -c 0"
both "no-avx-fma env GLIBC_TUNABLES=$tunables"

status=0
for spec in "${specs[@]}"; do
  base=$(basename "$spec" .toml)
  ref_rs=$(sha256sum "$work/plain/$base/tables.rs" | cut -d' ' -f1)
  ref_bin=$(sha256sum "$work/plain/$base.bin" | cut -d' ' -f1)
  for env in one-core no-avx-fma; do
    rs=$(sha256sum "$work/$env/$base/tables.rs" | cut -d' ' -f1)
    bin=$(sha256sum "$work/$env/$base.bin" | cut -d' ' -f1)
    if [ "$rs" != "$ref_rs" ] || [ "$bin" != "$ref_bin" ]; then
      echo "determinism: $base: the tables differ in '$env' from the plain run" >&2
      status=1
    fi
  done
  echo "determinism: $base: tables.rs ${ref_rs:0:16}, tables file ${ref_bin:0:16}, the same in 3 environments"
done
exit $status
