#!/usr/bin/env bash
# The CAN FD board adapter (docs/bus.md, "The CAN FD board adapter"):
#  1. the NUCLEO-G474RE image (firmware/boards/nucleo-g474re, its own
#     workspace and lock file) for thumbv7em-none-eabihf, --locked, built in
#     firmware/target with firmware/'s profile, so that the kernel built by
#     scripts/firmware.sh is reused, without the tables' `design` feature:
#     the tables are the host's design (scripts/paper-tables.sh);
#  2. the footprint of a node: that image for every node of Examples 1-3,
#     each linking its own tables alone (NODES_F32[i]); flash held to 96 KiB.
#     Its static RAM is printed beside the node's own part (the controller);
#     the node's stack is measured under emulation by scripts/firmware.sh
#     (its `stack ... node=` lines).
# The adapter's host tests (adapters/fdcan: frame headers and DLCs against the
# codec's padding, the filter compression against the FDCAN's semantics, the
# bit-timing solver, and the filters, rates and timing of every node of
# Examples 1-3 against Node::accepts) run in `cargo test --workspace`.
# `--larger` adds a generated plant of 6 states and 3 inputs per subsystem.
# The image is built, never run: there is no board here (nor an emulator of
# the STM32G4's FDCAN). DSWMPC_NODE=<0-based subsystem> picks the node.
#
# The board's lock file holds the tables' build dependencies (dswmpc-codegen
# and its crates, for the `design` feature) as firmware/Cargo.lock does: when
# they change, update both (`cargo update -w` in each; scripts/check-msrv.sh
# reads both --locked), and keep their versions equal.
#
# Needs: the rustup target thumbv7em-none-eabihf and the component
# llvm-tools (scripts/setup.sh installs both).
set -euo pipefail
cd "$(dirname "$0")/.."
larger=0
for a in "$@"; do
  case $a in
    --larger) larger=1 ;;
    *) echo "usage: scripts/board.sh [--larger]" >&2; exit 2 ;;
  esac
done
target=thumbv7em-none-eabihf
if command -v rustup >/dev/null 2>&1 && ! rustup target list --installed | grep -qx "$target"; then
  echo "board: missing the rustup target $target (rustup target add $target, or scripts/setup.sh)" >&2
  exit 1
fi

target_dir=$PWD/firmware/target
board=firmware/boards/nucleo-g474re
elf=$target_dir/$target/release/dswmpc-board-nucleo-g474re
tables=$(scripts/paper-tables.sh)
# the board's image of that node of that example's tables, built without the
# tables' `design` feature from the host's design (scripts/paper-tables.sh)
build() { # example node
  local e=$1 n=$2
  (cd "$board" && DSWMPC_TABLES_RS="$tables/example$e/tables.rs" DSWMPC_NODE="$n" \
    CARGO_TARGET_DIR="$target_dir" cargo build -q --release --locked --no-default-features --target "$target")
}
host=$(rustc -vV | sed -n 's/^host: //p')
bin="$(rustc --print sysroot)/lib/rustlib/$host/bin"
if [ ! -x "$bin/llvm-size" ] || [ ! -x "$bin/llvm-nm" ]; then
  echo "board: missing llvm-size/llvm-nm (rustup component add llvm-tools, or scripts/setup.sh)" >&2
  exit 1
fi
sizes() { # elf -> "flash ram tables node"
  "$bin/llvm-size" -A "$1" | awk '
    $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" || $1 == ".data" { flash += $2 }
    $1 == ".rodata" { tables = $2 }
    $1 == ".data" || $1 == ".bss" || $1 == ".uninit" { ram += $2 }
    END { printf "%d %d %d", flash, ram, tables }'
  # the node itself: the static that holds the controller (main's singleton)
  "$bin/llvm-nm" -S -C --radix=d "$1" | awk '$3 ~ /^[bB]$/ && $4 ~ /__cortex_m_rt_main/ { n += $2 } END { printf " %d\n", n }'
}

# the stack guard's layout (memory.x, dswmpc-stack-guard): the reserve at the
# bottom of SRAM, on a 32 KiB boundary, the statics above it; empty if so,
# else what is wrong
layout() { # elf
  local lo=0 hi=0 data=0 bss=0 addr kind name
  while read -r addr kind name; do
    case $name in
      _stack_end) lo=$((16#$addr)) ;;
      _stack_start) hi=$((16#$addr)) ;;
      __sdata) data=$((16#$addr)) ;;
      __sbss) bss=$((16#$addr)) ;;
    esac
  done < <("$bin/llvm-nm" "$1")
  if [ "$lo" -ne $((0x20000000)) ]; then
    printf 'the stack reserve starts at 0x%x, not 0x20000000 ' "$lo"
  fi
  if [ "$hi" -le "$lo" ] || [ "$data" -lt "$hi" ] || [ "$bss" -lt "$hi" ]; then
    printf 'the statics (0x%x, 0x%x) are not above the reserve [0x%x, 0x%x)' "$data" "$bss" "$lo" "$hi"
  fi
}

echo "== board image: NUCLEO-G474RE ($target, --locked; built, not run)"
start=$SECONDS
(cd "$board" && cargo fmt --check)
limit_flash=$((96 * 1024))
fail=0
images=0
printf '%-9s %5s %8s %8s %10s %8s\n' example node flash rodata static_ram node_ram
for e in 1 2 3; do # Example 1's tables first: scripts/firmware.sh left them built
  nodes=$(grep -c '^\[\[subsystem' "examples/paper/example$e.toml")
  for ((n = nodes - 1; n >= 0; n--)); do
    build "$e" "$n"
    images=$((images + 1))
    last="Example $e, node $((n + 1))"
    read -r flash ram rodata node <<<"$(sizes "$elf")"
    printf '%-9s %5d %8d %8d %10d %8d\n' "example$e" "$((n + 1))" "$flash" "$rodata" "$ram" "$node"
    wrong=$(layout "$elf")
    if [ -n "$wrong" ]; then
      echo "FAIL: example$e node $((n + 1)): $wrong (memory.x)" >&2
      fail=1
    fi
    if [ "$flash" -gt "$limit_flash" ]; then
      echo "FAIL: example$e node $((n + 1)): the board image needs $flash bytes of flash (limit $limit_flash)" >&2
      fail=1
    fi
  done
done
# --larger: a larger node too, reported (not held): a generated plant of 4
# subsystems with 6 states and 3 inputs each (nz = 21, 426 QP rows), node 1.
# Not in the test command (its design takes about 30 s).
if [ "$larger" = 1 ]; then
  gen=$target_dir/board/generated-nx6-nu3.toml
  mkdir -p "$(dirname "$gen")"
  cargo run -q --release --locked -p dswmpc-codegen -- generate --seed 1 --subsystems 4 --nx 6 --nu 3 >"$gen"
  (cd "$board" && DSWMPC_SPEC="$gen" DSWMPC_NODE=0 CARGO_TARGET_DIR="$target_dir" \
    cargo build -q --release --locked --target "$target")
  read -r flash ram rodata node <<<"$(sizes "$elf")"
  printf '%-9s %5d %8d %8d %10d %8d   (generated: nx 6, nu 3, nz 21; reported, not held)\n' nx6-nu3 1 "$flash" "$rodata" "$ram" "$node"
  images=$((images + 1))
  last="the generated plant, node 1"
fi
echo "board image: $elf ($last); $images images built in $((SECONDS - start)) s"
echo "(flash = vector_table + text + rodata + data; static_ram = data + bss + uninit, above the"
echo " 16 KiB stack reserve at the bottom of the STM32G474RE's 96 KiB, the 32 KiB below the reserve"
echo " an MPU guard; node_ram = the controller; rodata = the node's tables and constants; the"
echo " node's stack high-water is scripts/firmware.sh's 'node=' figure)"
[ "$fail" -eq 0 ] || exit 1
