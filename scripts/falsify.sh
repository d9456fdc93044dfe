#!/usr/bin/env bash
# The falsifier campaign of docs/benchmarks.md: `dswmpc-sim falsify` (adversarial
# switching from points on the boundary of the start set, three policies per
# start) on the paper's Examples 1-3 and on generated rings of 5 and 8
# subsystems. Reports in target/falsify/<name>/falsify.json (and x0.csv +
# switching.csv of any counterexample, replayable with `dswmpc-sim run --x0
# --switching`). Exits non-zero on any counterexample.
# STARTS=N overrides the starts per spec (default 200).
set -euo pipefail
cd "$(dirname "$0")/.."
starts="${STARTS:-200}"
cargo build -q --release -p dswmpc-sim
mkdir -p target/falsify
for m in 5 8; do
  cargo run -q --release -p dswmpc-codegen --example ring_spec -- "$m" > "target/falsify/ring$m.toml"
done
for spec in examples/paper/example1.toml examples/paper/example2.toml \
  examples/paper/example3.toml target/falsify/ring5.toml target/falsify/ring8.toml; do
  name=$(basename "$spec" .toml)
  ./target/release/dswmpc-sim falsify "$spec" --starts "$starts" --seed 2026 --steps 30 \
    --out "target/falsify/$name"
done
