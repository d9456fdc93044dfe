#!/usr/bin/env bash
# Every test of dswmpc: formatting and lints, the Rust test suite (release; its
# bus tests run over udp-multicast in a fresh network namespace and over vcan
# in the VM of scripts/vcan-vm.sh), the python-can bus tests
# (scripts/test-python.sh), the firmware cross-build, the build.rs
# regeneration check, and the design of the three paper examples through the CLI.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh

echo "== minimum Rust version (rust-version) against the dependencies"
scripts/check-msrv.sh
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy -D warnings"
cargo clippy -q --workspace --all-targets -- -D warnings
echo "== cargo test (release)"
cargo test --workspace --release
echo "== python-can bus tests: udp-multicast in a fresh network namespace, vcan in the VM"
scripts/test-python.sh
echo "== firmware cross-build (thumbv7em-none-eabihf)"
cargo build -q --release -p dswmpc-kernel -p dswmpc-tables --target thumbv7em-none-eabihf
echo "== firmware image: footprint, Cortex-M4 emulation, panic-free link"
scripts/firmware.sh
scripts/board.sh # the NUCLEO-G474RE node image for every node of Examples 1-3 (built, not run; flash <= 64 KiB)
echo "== build.rs regeneration"
scripts/check-regeneration.sh
echo "== the same tables in every environment (threads, glibc's CPU level, OpenBLAS's variables)"
scripts/check-determinism.sh
echo "== paper examples through the CLI"
cargo build -q --release -p dswmpc-codegen
for e in 1 2 3; do
  ./target/release/dswmpc-codegen design "examples/paper/example$e.toml" --out "target/ci-designs/example$e" -q
done
echo "== Example 1 closed loop through the simulator CLI (the main job)"
cargo build -q --release -p dswmpc-sim
rm -rf target/ci-sim/example1
./target/release/dswmpc-sim run examples/paper/example1.toml --controller all --out target/ci-sim/example1
echo "all tests passed"
