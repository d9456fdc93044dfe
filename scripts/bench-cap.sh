#!/usr/bin/env bash
# The QP iteration cap in the closed loop (docs/benchmarks.md, "Iteration cap:
# hits and cost"): per paper example, RUNS Monte Carlo runs (default 2,000, 30
# steps, seed 2026, x(0) from the start set) at the tables' iteration bound and
# at a quarter of it (the same runs: the same seed), with how often the cap is
# hit and the summed state square errors; prints one table row per example
# (the SSE gap relative to the run at the bound). Reports in
# target/bench-cap/example<k>-{bound,quarter}/montecarlo.json.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${RUNS:-2000}"
cargo build -q --release -p dswmpc-sim
sim=./target/release/dswmpc-sim
out=target/bench-cap
rm -rf "$out"
mkdir -p "$out"
field() { python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])' "$1" "$2"; }
echo "| example | runs x steps | bound | hits at the bound | cap = bound / 4 | hits at the cap | fallbacks | violations | SSE at the bound | SSE at the cap | gap |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for e in 1 2 3; do
  spec=examples/paper/example$e.toml
  "$sim" montecarlo "$spec" --runs "$runs" --seed 2026 --steps 30 --out "$out/example$e-bound" >/dev/null
  b=$out/example$e-bound/montecarlo.json
  bound=$(field "$b" iteration_bound)
  cap=$(( bound / 4 > 0 ? bound / 4 : 1 ))
  "$sim" montecarlo "$spec" --runs "$runs" --seed 2026 --steps 30 --max-iterations "$cap" \
    --out "$out/example$e-quarter" >/dev/null
  q=$out/example$e-quarter/montecarlo.json
  python3 - "$b" "$q" "$e" "$runs" <<'PY'
import json, sys
b, q = (json.load(open(p)) for p in sys.argv[1:3])
e, runs = sys.argv[3], sys.argv[4]
gap = (q["sse"] - b["sse"]) / b["sse"]
print(f"| {e} | {runs} x 30 | {b['iteration_bound']} | {b['cap_hits']} | {q['cap']} | {q['cap_hits']} "
      f"of {q['subsystem_steps']} | {q['fallbacks']} | {q['violations']} | {b['sse']:.3f} | {q['sse']:.3f} | {100 * gap:+.3f} % |")
PY
done
