#!/usr/bin/env bash
# QP benchmark: the kernel's QP solver against Clarabel and OSQP on the paper
# examples' QPs (cargo bench, which also writes target/qp-instances.jsonl), then
# DAQP on the same instances (scripts/bench_daqp.py in a venv with pinned
# versions at target/bench-venv). Figures, not a test. Needs cmake (the osqp
# crate builds OSQP's C sources) and python3 with venv.
set -euo pipefail
cd "$(dirname "$0")/.."

command -v cmake >/dev/null || {
  echo "bench-qp: cmake is needed to build OSQP (apt-get install cmake)" >&2
  exit 1
}

cargo bench -p dswmpc-codegen --bench qp

venv=target/bench-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q --disable-pip-version-check daqp==0.11.0 numpy==2.4.6
echo
"$venv/bin/python" scripts/bench_daqp.py target/qp-instances.jsonl "$@"
