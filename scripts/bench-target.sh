#!/usr/bin/env bash
# DAQP as the anchor of the kernel's QP, on the same QPs (issue 13): on the
# emulated Cortex-M4F and on the host. A benchmark command, not a test.
#
#  1. DAQP 0.11.0's C sources from PyPI (scripts/bench-daqp-sources.sh: pip
#     download, sha256 pinned, csrc/ into target/daqp/; not vendored);
#  2. the QPs: every QP the nodes (f32) solved in Examples 1-3 (dswmpc-sim run
#     --dump-qp) into target/bench-target/exN.jsonl;
#  3. on the M4F: bench/daqp/m4f (arm-none-eabi-gcc -O2, cortex-m4 hard float,
#     DAQP in f32) under qemu-system-arm mps2-an386 -icount shift=0 as
#     scripts/firmware.sh runs the firmware: DAQP's instructions per QP (one
#     workspace per (subsystem, mode, delta), set up once, its setup printed
#     apart; f and b updated and solved), every solution checked against the
#     kernel's;
#  4. the kernel/DAQP instruction ratios per example (bench/daqp/ratios.py),
#     joined by (t, node) with the firmware's replay logs
#     (firmware/target/images/replay-exN.log or replay-exampleN.log, written
#     by scripts/firmware.sh); where there is none, Example 1 is joined with
#     the self-test's step lines (the same closed loop run on the target, not a
#     replay; said so in the output) and the others print DAQP alone;
#  5. on the host: bench/daqp/host (its own Cargo workspace; DAQP's C built by
#     the cc crate) times DAQP (f64, f32) and the kernel's QpSolver (f64, f32)
#     on the same dumps in one run.
#
# Usage: scripts/bench-target.sh [--reps N] [--no-dump]
#   --reps N   timed repetitions per QP and variant on the host (default 301)
#   --no-dump  reuse the dumps in target/bench-target/ (DSWMPC_SIM=BINARY runs
#              that simulator binary instead of cargo run -p dswmpc-sim)
# Needs (installed with apt-get when missing and run as root): the Debian
# packages gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm,
# binutils (nm, for the f32 build of the host benchmark); python3 with venv.
set -euo pipefail
cd "$(dirname "$0")/.."

reps=301
dump=1
while [ "$#" -gt 0 ]; do
  case $1 in
    --reps) reps=$2; shift 2 ;;
    --no-dump) dump=0; shift ;;
    *) echo "usage: $0 [--reps N] [--no-dump]" >&2; exit 2 ;;
  esac
done
examples=(1 2 3)
out=target/bench-target
mkdir -p "$out"

# --- prerequisites ------------------------------------------------------------
newlib_ok() { [ -f "$(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -print-file-name=libc_nano.a)" ]; }
missing=()
command -v arm-none-eabi-gcc >/dev/null 2>&1 || missing+=(gcc-arm-none-eabi)
{ command -v arm-none-eabi-gcc >/dev/null 2>&1 && newlib_ok; } || missing+=(libnewlib-arm-none-eabi)
command -v qemu-system-arm >/dev/null 2>&1 || missing+=(qemu-system-arm)
command -v nm >/dev/null 2>&1 || missing+=(binutils)
if [ "${#missing[@]}" -gt 0 ]; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "bench-target: apt-get install ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "bench-target: missing Debian packages: ${missing[*]}" >&2
    echo "  install them as root: apt-get install ${missing[*]}" >&2
    exit 1
  fi
fi
command -v python3 >/dev/null 2>&1 || { echo "bench-target: python3 is needed" >&2; exit 1; }
echo "== tools: $(arm-none-eabi-gcc --version | head -n 1); $(qemu-system-arm --version | head -n 1)"

# --- 1. DAQP's sources ----------------------------------------------------------
csrc=$(scripts/bench-daqp-sources.sh | tail -n 1)
echo "== DAQP sources: $csrc"

# --- 2. the QPs -----------------------------------------------------------------
if [ "$dump" -eq 1 ]; then
  if [ -n "${DSWMPC_SIM:-}" ]; then
    sim=("$DSWMPC_SIM")
  else
    cargo build -q --release -p dswmpc-sim
    sim=(target/release/dswmpc-sim)
  fi
  for e in "${examples[@]}"; do
    rm -f "$out/ex$e.jsonl"
    "${sim[@]}" run "examples/paper/example$e.toml" --controller dswmpc --out "$out/run-ex$e" \
      --no-plots --dump-qp "$out/ex$e.jsonl" >"$out/run-ex$e.log" 2>&1 || {
      echo "bench-target: the simulator failed on Example $e ($out/run-ex$e.log):" >&2
      tail -n 5 "$out/run-ex$e.log" >&2
      exit 1
    }
  done
fi
for e in "${examples[@]}"; do
  [ -s "$out/ex$e.jsonl" ] || { echo "bench-target: no dump $out/ex$e.jsonl (run without --no-dump)" >&2; exit 1; }
done
echo "== QPs: $(for e in "${examples[@]}"; do printf 'Example %s: %s QPs; ' "$e" "$(wc -l <"$out/ex$e.jsonl")"; done)"

# --- 3. DAQP on the emulated Cortex-M4F ---------------------------------------------
echo "== DAQP on the Cortex-M4F (qemu-system-arm mps2-an386, -icount shift=0)"
for e in "${examples[@]}"; do
  bench/daqp/m4f/run.sh "$e" "$out/ex$e.jsonl" "$csrc" "$out/m4f"
done

# --- 4. kernel / DAQP on the target -----------------------------------------------
images=firmware/target/images
join=()
notes=()
for e in "${examples[@]}"; do
  log=
  for cand in "$images/replay-ex$e.log" "$images/replay-example$e.log"; do
    if [ -s "$cand" ] && grep -q '^replay t=' "$cand"; then
      log=$cand
      break
    fi
  done
  if [ -z "$log" ] && [ "$e" = 1 ] && [ -s "$images/selftest.log" ]; then
    log=$out/kernel-ex1-from-selftest.log
    python3 bench/daqp/ratios.py --from-selftest "$images/selftest.log" "$log" >/dev/null
    notes+=("Example 1's kernel figures are the self-test's steps ($images/selftest.log, systick x 40), not a replay of the dumped QPs")
  fi
  if [ -z "$log" ]; then
    notes+=("Example $e: no replay log in $images (scripts/firmware.sh writes it): DAQP alone")
    log=-
  fi
  join+=("$e" "$out/m4f/daqp-ex$e.log" "$log")
done
echo "== kernel / DAQP instructions on the Cortex-M4F"
for n in "${notes[@]}"; do echo "note: $n"; done
ratios_rc=0
python3 bench/daqp/ratios.py "${join[@]}" || ratios_rc=$?

# --- 5. on the host ---------------------------------------------------------------
echo
echo "== on the host ($(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg))"
host_rc=0
dumps=()
for e in "${examples[@]}"; do dumps+=("$e=$out/ex$e.jsonl"); done
DAQP_CSRC=$PWD/$csrc cargo run -q --release --manifest-path bench/daqp/host/Cargo.toml -- --reps "$reps" \
  "${dumps[@]}" || host_rc=$?

echo
echo "logs: $out/m4f/daqp-exN.log (the M4F), $out/exN.jsonl (the QPs)"
if [ "$ratios_rc" -ne 0 ] || [ "$host_rc" -ne 0 ]; then
  echo "bench-target: a check failed (ratios $ratios_rc, host $host_rc)" >&2
  exit 1
fi
