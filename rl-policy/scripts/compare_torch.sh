#!/usr/bin/env bash
# Side-by-side: the PyTorch reference bench (eager and torch.compile, 2 threads), then
# bench_fast on the same machine, which prints the ratios. Needs the venv of
# ../shared/reference/torch-policy-bench.md:
#   python3 -m venv .venv-torch && .venv-torch/bin/pip install torch numpy
set -euo pipefail
cd "$(dirname "$0")/../.."
ref=../shared/reference/torch_policy_bench.py
out=torch-bench-results
py=${PYTHON:-.venv-torch/bin/python}
reps=${REPS:-7}
"$py" "$ref" --threads 2 --reps "$reps" --out-dir "$out" > /dev/null
"$py" "$ref" --threads 2 --reps "$reps" --compile --out-dir "$out" > /dev/null
cargo run --release -q -p rl-policy --example bench_fast -- --reps "$reps" \
  --torch-json "$out/torch_threads2.json" --torch-json "$out/torch_threads2_compile.json"
