#!/usr/bin/env bash
# The main job: the paper's Example 1 in closed loop on the in-process bus,
# with DSwMPC and both baselines (CSwMPC, DeSwMPC): trajectories, summaries
# and plots in out/example1-sim; the offline design (sets, tables, report,
# set plots) in out/example1.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo run -q --release -p dswmpc-codegen -- design examples/paper/example1.toml --out out/example1
cargo run -q --release -p dswmpc-sim -- run examples/paper/example1.toml --controller all --out out/example1-sim
echo "design: out/example1/report.md (sets, tables, plots beside it)"
echo "closed loop: out/example1-sim/comparison.png, out/example1-sim/<controller>/{trajectory.csv,summary.json,states_inputs_subsystem*.png}"
