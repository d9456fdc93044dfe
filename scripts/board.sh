#!/usr/bin/env bash
# The CAN FD board adapter (docs/bus.md, "The CAN FD board adapter"):
#  1. the adapter's host tests (adapters/fdcan, dswmpc-fdcan): frame headers
#     and DLCs against the codec's padding, the filter compression against
#     the FDCAN's filter semantics, the bit-timing solver, and for every node
#     of Examples 1-3 (designed and lowered in the test) the filter elements
#     against Node::accepts, the bit rates and the bit timing;
#  2. the NUCLEO-G474RE image (firmware/boards/nucleo-g474re, its own
#     workspace and lock file) for thumbv7em-none-eabihf, --locked, built in
#     firmware/target with firmware/'s profile, so that the tables' design
#     and the kernel built by scripts/firmware.sh are reused; its size.
# The image is built, never run: there is no board here (nor an emulator of
# the STM32G4's FDCAN). DSWMPC_NODE=<0-based subsystem> picks the node.
#
# The board's lock file holds the tables' build dependencies (dswmpc-codegen
# and its crates) as firmware/Cargo.lock does: when they change, update both
# (`cargo update -w` in each; scripts/check-msrv.sh reads both --locked), and
# keep their versions equal, or the design is built and run a second time.
#
# Needs: the rustup target thumbv7em-none-eabihf and the component
# llvm-tools (scripts/setup.sh installs both).
set -euo pipefail
cd "$(dirname "$0")/.."
target=thumbv7em-none-eabihf
if command -v rustup >/dev/null 2>&1 && ! rustup target list --installed | grep -qx "$target"; then
  echo "board: missing the rustup target $target (rustup target add $target, or scripts/setup.sh)" >&2
  exit 1
fi

echo "== board adapter: host tests (dswmpc-fdcan; Examples 1-3 are designed in the test)"
start=$SECONDS
cargo test -q --release --locked -p dswmpc-fdcan
echo "board adapter tests: $((SECONDS - start)) s"

echo "== board image: NUCLEO-G474RE ($target, --locked; built, not run)"
start=$SECONDS
board=firmware/boards/nucleo-g474re
(
  cd "$board"
  cargo fmt --check
  CARGO_TARGET_DIR="$PWD/../../target" cargo build -q --release --locked --target "$target"
)
elf=firmware/target/$target/release/dswmpc-board-nucleo-g474re
echo "board image: $elf, built in $((SECONDS - start)) s"
host=$(rustc -vV | sed -n 's/^host: //p')
size="$(rustc --print sysroot)/lib/rustlib/$host/bin/llvm-size"
if [ -x "$size" ]; then
  "$size" -A "$elf" | awk '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" || $1 == ".data" { flash += $2 }
    $1 == ".data" || $1 == ".bss" || $1 == ".uninit" { ram += $2 }
    END { printf "board image: flash %d B of 512 KiB, static RAM %d B of 96 KiB (the rest is stack)\n", flash, ram }'
fi
