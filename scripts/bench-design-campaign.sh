#!/usr/bin/env bash
# The design campaign on generated plants (docs/benchmarks.md, "Design: random plants"):
# designed / infeasible (set at fault) / over budget, time per subsystem and
# QP rows against nx. Arguments, if any, replace the defaults below;
#   scripts/bench-design-campaign.sh --users --seeds 50 --max-seconds 60
# runs the users' family instead (3-5 subsystems, nx 2-4, nu 1-2, next
# topology known or unknown: designed, refused, over budget; docs/benchmarks.md).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p dswmpc-codegen
if [ "$#" -eq 0 ]; then
  set -- --nx 2..6 --seeds 4 --max-seconds 120
fi
exec target/release/dswmpc-codegen campaign "$@"
