#!/usr/bin/env bash
# The guarantee runs of docs/benchmarks.md: 10,000 closed loops of 30 steps per paper
# example (seeded random admissible switching signals, x(0) drawn from the set
# where DSwMPC can start), on every core. Reports in target/montecarlo/example<k>/
# (montecarlo.json, and x0.csv + switching.csv of any failing run, replayable
# with `dswmpc-sim run --x0 --switching`). Exits non-zero if any run violates
# a constraint, meets an infeasible QP, falls back or fails a check of the
# stability witness (docs/notes.md, "Stability: what is proved"). Then the same with
# --boundary: every other run starts on the boundary of the start set
# (target/montecarlo/boundary-example<k>/).
# RUNS=N overrides the number of runs per example.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${RUNS:-10000}"
cargo build -q --release -p dswmpc-sim
for e in 1 2 3; do
  ./target/release/dswmpc-sim montecarlo "examples/paper/example$e.toml" \
    --runs "$runs" --seed 2026 --steps 30 --out "target/montecarlo/example$e"
done
for e in 1 2 3; do
  ./target/release/dswmpc-sim montecarlo "examples/paper/example$e.toml" \
    --runs "$runs" --seed 2026 --steps 30 --boundary --out "target/montecarlo/boundary-example$e"
done
