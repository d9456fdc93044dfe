#!/usr/bin/env bash
# The main job: design DSwMPC for the paper's Example 1 and write every set,
# table, report and plot into out/example1.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo run -q --release -p dswmpc-codegen -- design examples/paper/example1.toml --out out/example1
echo "report: out/example1/report.md; sets: out/example1/design.json; tables: out/example1/tables.rs; plots: out/example1/sets_subsystem*.png"
