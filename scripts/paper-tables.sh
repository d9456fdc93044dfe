#!/usr/bin/env bash
# The tables of the paper's Examples 1-3 for the firmware and board images
# (scripts/firmware.sh, scripts/board.sh): firmware/target/tables/exampleN/
# tables.rs, designed on the host by the main workspace's dswmpc-codegen
# (built here if needed, with the features the tests build it with), and
# designed again only when the spec or the binary is newer. Those images are
# built without the tables' `design` feature, from these files
# (DSWMPC_TABLES_RS): their own workspace then compiles nothing of the design
# stack. The bytes are those the tables' build script writes: both are
# dswmpc_codegen::emit::tables::tables_rs of the verified design
# (scripts/check-regeneration.sh, scripts/check-determinism.sh).
# Prints the directory.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release --workspace --bins
codegen=$PWD/target/release/dswmpc-codegen
dir=$PWD/firmware/target/tables
mkdir -p "$dir"
for e in 1 2 3; do
  spec=examples/paper/example$e.toml
  out=$dir/example$e
  if [ -f "$out/tables.rs" ] && [ "$out/tables.rs" -nt "$spec" ] && [ "$out/tables.rs" -nt "$codegen" ]; then
    continue
  fi
  rm -rf "$out"
  "$codegen" design "$spec" --out "$out" --no-plots -q >&2
done
echo "$dir"
