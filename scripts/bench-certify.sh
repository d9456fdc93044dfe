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
# First, the small plant examples/small/scalar-pair.toml with the exact
# certificate (`--exact`, the partition the design makes, within 20,000
# regions per (mode, delta)): the certified worst case beside the largest
# counts the draws and the local search found and the controller's count at
# the worst region's witness (about 3 seconds). The paper's examples are out
# of the partition's reach (their census says why) and get the census alone.
# With --estimate PROBES (first), each (subsystem, mode, delta) also gets
# Knuth's estimate of its partition's size from PROBES random root-to-leaf
# probes (lower::certify::estimate) and the time the exhaustive search
# would take at its rate on the first 20,000 regions, and each example the
# sum: why the paper's caps stay sampled (about 10 minutes for Example 1 at
# 100 probes).
# A benchmark, not a test: about 1 minute for Example 1, 3 for Example 3.
#
# usage: scripts/bench-certify.sh [--estimate PROBES] [SAMPLES (default 20000)] [EXAMPLE...]
#   (EXAMPLE: 1, 2, 3 or small; default: small 1 2 3)
set -euo pipefail
cd "$(dirname "$0")/.."
estimate=()
if [ "${1:-}" = --estimate ]; then
  estimate=(--estimate "$2")
  shift 2
fi
samples=${1:-20000}
shift || true
examples=("$@")
[ ${#examples[@]} -gt 0 ] || examples=(small 1 2 3)
cargo build -q --release --locked -p dswmpc-codegen --example certify_census
for e in "${examples[@]}"; do
  if [ "$e" = small ]; then
    echo "== examples/small/scalar-pair.toml, with the exact certificate"
    target/release/examples/certify_census examples/small/scalar-pair.toml 0 0 0 "$samples" --exact 20000 "${estimate[@]}"
  else
    echo "== Example $e"
    target/release/examples/certify_census "examples/paper/example$e.toml" 0 0 0 "$samples" "${estimate[@]}"
  fi
done
