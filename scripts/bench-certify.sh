#!/usr/bin/env bash
# The iteration cap against the parameter set Theta (issue 13, item 1): for
# every (subsystem, local mode, remaining dwell delta) of Examples 1-3, the
# census of codegen/examples/certify_census.rs: SAMPLES uniform parameters of
# Theta (lower::certify::mpqp_of; hit-and-run), the distinct active-set
# sequences of the kernel's cold-start method they follow and Chao1's
# estimate of how many there are (each is at least one leaf of the exact
# partition of lower::certify::tree), then a local search from the 16 longest
# for longer ones, solved again by the controller's own rows and scan in f64
# and f32 (lower::certify::kernel_at), against the tables' sampled cap.
# Prints one line per (subsystem, mode, delta) and a summary per example.
# A benchmark, not a test: about 1 minute for Example 1, 3 for Example 3.
#
# usage: scripts/bench-certify.sh [SAMPLES (default 20000)] [EXAMPLE...]
set -euo pipefail
cd "$(dirname "$0")/.."
samples=${1:-20000}
shift || true
examples=("$@")
[ ${#examples[@]} -gt 0 ] || examples=(1 2 3)
cargo build -q --release --locked -p dswmpc-codegen --example certify_census
for e in "${examples[@]}"; do
  echo "== Example $e"
  target/release/examples/certify_census "examples/paper/example$e.toml" 0 0 0 "$samples"
done
