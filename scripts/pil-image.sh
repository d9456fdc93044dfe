#!/usr/bin/env bash
# The processor-in-the-loop image (firmware/src/bin/pil.rs) of paper Example N
# (default 1): dswmpc-pil built with that example's tables
# (scripts/paper-tables.sh), copied to firmware/target/pil/exampleN.elf, whose
# path is the last line on stdout. `dswmpc-sim run --pil K=IMAGE` and
# `dswmpc-sim pil --image IMAGE` run it under qemu-system-arm.
#
#   scripts/pil-image.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
e=${1:-1}
case "$e" in 1 | 2 | 3) ;; *) echo "pil-image: Example $e: the paper has Examples 1-3" >&2; exit 2 ;; esac
tables=$(scripts/paper-tables.sh | tail -1)/example$e/tables.rs
out=$PWD/firmware/target/pil
mkdir -p "$out"
(
  cd firmware
  DSWMPC_TABLES_RS=$tables cargo build -q --release --no-default-features --bin dswmpc-pil
)
# a copy per example: the build's own path is overwritten by the next example's
cp firmware/target/thumbv7em-none-eabihf/release/dswmpc-pil "$out/example$e.elf.tmp"
mv "$out/example$e.elf.tmp" "$out/example$e.elf"
echo "$out/example$e.elf"
