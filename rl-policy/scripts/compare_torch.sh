#!/usr/bin/env bash
# Side by side, in one run on this machine: this repository's PyTorch version of the network
# (eager and torch.compile, 2 threads; rl-policy/scripts/torch_bench.py), then bench_fast,
# which prints the ratios. Without PYTHON it makes its own venv (rl-policy/scripts/.venv)
# from the pinned requirements.txt.
#   bash rl-policy/scripts/compare_torch.sh        # REPS=7 by default
# Last line: train_unshared_ratio=.. train_shared_samples_per_s=.. infer_b1_ratio=..
#            rollout_ratio=.. peak_mem_mb=..
set -euo pipefail
cd "$(dirname "$0")/../.."
here=rl-policy/scripts
out=${OUT:-target/torch-bench}
reps=${REPS:-7}
if [ -z "${PYTHON:-}" ]; then
  if [ ! -x "$here/.venv/bin/python" ]; then
    python3 -m venv "$here/.venv"
    "$here/.venv/bin/pip" install -q -r "$here/requirements.txt"
  fi
  PYTHON="$here/.venv/bin/python"
fi
cargo build --release -q -p rl-policy --example bench_fast
"$PYTHON" "$here/torch_bench.py" --threads 2 --reps "$reps" --out "$out/torch_eager.json"
"$PYTHON" "$here/torch_bench.py" --threads 2 --reps "$reps" --compile --out "$out/torch_compile.json"
cargo run --release -q -p rl-policy --example bench_fast -- --reps "$reps" \
  --torch-json "$out/torch_eager.json" --torch-json "$out/torch_compile.json"
