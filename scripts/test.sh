#!/usr/bin/env bash
# Every test of dswmpc: formatting and lints, the Rust test suite (release; its
# bus tests run over udp-multicast in a fresh network namespace and over vcan
# in the VM of scripts/vcan-vm.sh), the python-can bus tests
# (scripts/test-python.sh), the firmware cross-build, the build.rs
# regeneration check, and the design of the three paper examples through the CLI.
# At the end (also after a failure) it prints each stage's wall time and CPU
# time, and the slowest test binaries: where the time goes.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p target
log=target/test-timing
: >"$log.stages"
tck=$(getconf CLK_TCK)
start=$SECONDS
# CPU ticks of this shell's finished children (user + system, /proc/PID/stat
# fields 16-17); `me` is the shell (a lane's subshell counts its own), read
# here because $(cpu) runs in a subshell of its own
me=$$
cpu() { awk '{print $16 + $17}' "/proc/$me/stat"; }
current="" w0=0 c0=0
record() { printf '%6d %6d  %s\n' $((SECONDS - w0)) $((($(cpu) - c0) / tck)) "$1" >>"$log.stages"; }
stage() { # NAME CMD...: run CMD as the stage NAME and record its times
  current=$1 w0=$SECONDS c0=$(cpu)
  shift
  echo "== $current"
  "$@"
  record "$current"
  current=""
}
summary() {
  [ -n "$current" ] && record "$current (FAILED)"
  echo "== timing (wall s, CPU s; $(nproc) cores)"
  cat "$log.stages"
  printf '%6d         total\n' $((SECONDS - start))
  if [ -s "$log.binaries" ]; then
    echo "   slowest test binaries (wall s, run 2 at a time by scripts/run-tests.py):"
    head -8 "$log.binaries"
  fi
}
trap summary EXIT
# Two lanes side by side, each a function of stages, its output kept in a
# file and printed whole when both have ended (the first lane's first): for
# stages with no wall-clock deadline (emulation under -icount, builds,
# designs), which share no target directory's files but through cargo's lock.
lanes() { # LANE1 LANE2 (function names)
  local pids=() rc=0 f
  for f in "$@"; do
    (
      me=$BASHPID current=""
      trap '[ -n "$current" ] && record "$current (FAILED)"' EXIT
      "$f"
    ) >"$log.$f" 2>&1 &
    pids+=($!)
  done
  for f in "${pids[@]}"; do
    wait "$f" || rc=1
  done
  for f in "$@"; do
    cat "$log.$f"
  done
  return $rc
}
# The workspace's binaries, with the features the test stage built them with
# (the Cargo.toml files keep `--workspace --bins` and the tests' units the
# same), so nothing is compiled again.
bins() { cargo build -q --release --workspace --bins; }
paper_examples() {
  bins
  for e in 1 2 3; do
    ./target/release/dswmpc-codegen design "examples/paper/example$e.toml" --out "target/ci-designs/example$e" -q
  done
}
main_job() {
  bins
  rm -rf target/ci-sim/example1
  ./target/release/dswmpc-sim run examples/paper/example1.toml --controller all --out target/ci-sim/example1
}


stage "set-up (Debian packages, Rust target)" scripts/setup.sh
stage "minimum Rust version (rust-version) against the dependencies" scripts/check-msrv.sh
stage "cargo fmt --check" cargo fmt --all -- --check
# clippy in the release profile: the build script's design stack it compiles
# (build-dependencies are built, not checked) is the one the tests link.
stage "cargo clippy -D warnings" cargo clippy -q --release --workspace --all-targets -- -D warnings
stage "cargo test (release; the test binaries side by side, scripts/run-tests.py)" scripts/run-tests.py
stage "python-can bus tests over udp-multicast, in a fresh network namespace" scripts/test-python.sh --host-only
# The vcan suites in the emulated VM, in the foreground: their deadlines are
# wall-clock ones, which CPU-heavy stages beside them would make pass.
stage "python-can bus tests over vcan, in the VM" scripts/test-vcan.sh --suites
# the firmware's lane (firmware/target) beside the host's (target/) and the
# VM's design (its own copy of the binary)
# (the board's images after the host's stages: firmware.sh is the longest,
# and the two share firmware/target's lock only while they build)
firmware_lane() {
  stage "[lane 1] firmware cross-build (thumbv7em-none-eabihf)" \
    cargo build -q --release -p dswmpc-kernel -p dswmpc-tables --target thumbv7em-none-eabihf
  stage "[lane 1] firmware image: footprint, Cortex-M4 emulation, panic-free link" scripts/firmware.sh
}
host_lane() {
  stage "[lane 2] build.rs regeneration" scripts/check-regeneration.sh
  stage "[lane 2] the same tables in every environment (threads, glibc's CPU level)" \
    scripts/check-determinism.sh
  stage "[lane 2] paper examples through the CLI" paper_examples
  stage "[lane 2] Example 1 closed loop through the simulator CLI (the main job)" main_job
  stage "[lane 2] board image: NUCLEO-G474RE, every node of Examples 1-3 (built, not run)" scripts/board.sh
}
vm_lane() {
  stage "[lane 3] example 1 designed in the VM: the host's tables, byte for byte" \
    scripts/test-vcan.sh --design-check
}
stage "the firmware, host and VM lanes, side by side" lanes firmware_lane host_lane vm_lane
echo "all tests passed"
