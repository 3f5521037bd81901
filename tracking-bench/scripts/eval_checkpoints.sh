#!/usr/bin/env bash
# Evaluates every checkpoint of a training run on a scenario (10 episodes, deterministic
# actions), once each, appending `ITERATION episodes=.. success_rate=.. mean_steps=..
# mean_return=..` to RUN/eval.txt; with --watch it keeps going while the run writes more.
#   tracking-bench/scripts/eval_checkpoints.sh runs/paper [--watch]
# The baselines on the same episodes:
#   cargo run --release -p tracking-bench -- rollout --controller {kcf,mil,hover} \
#       --scenario tracking-bench/scenarios/eval-25m.toml --episodes 10
set -euo pipefail
cd "$(dirname "$0")/../.."
run=${1:?usage: eval_checkpoints.sh RUN_DIR [--watch]}
scenario=${SCENARIO:-tracking-bench/scenarios/eval-25m.toml}
episodes=${EPISODES:-10}
bin=target/release/tracking-bench
[ -x "$bin" ] || cargo build --release -q -p tracking-bench
while true; do
  for c in "$run"/checkpoints/iter-*.safetensors; do
    [ -e "$c" ] || continue
    i=$(basename "$c" .safetensors | sed 's/iter-0*//')
    grep -q "^$i " "$run/eval.txt" 2>/dev/null && continue
    r=$("$bin" rollout --controller learned --model "$c" --scenario "$scenario" \
        --episodes "$episodes" --out "$run/eval-rollout" 2>&1 | tail -1)
    echo "$i $r" >> "$run/eval.txt"
  done
  [ "${2:-}" = "--watch" ] || break
  sleep 20
done
