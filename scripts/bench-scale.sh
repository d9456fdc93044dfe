#!/usr/bin/env bash
# The scale benchmark: generated rings of M = 4, 16, 64, 256 subsystems, each
# designed, then run in closed loop in one process on 1 and 2 threads; prints
# steps per second and the cost per subsystem-step (host-sim/benches/scale.rs).
# SCALE_SIZES=4,16 and SCALE_STEPS=40 override the sizes and the steps.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -q -p dswmpc-sim --bench scale
