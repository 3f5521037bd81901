#!/usr/bin/env bash
# Validation figures of the lit realistic model's stages (issue 37): every checkpoint of a
# stage's run folder on 30 validation episodes of each training-family member as shipped,
# `realistic-tiles` and the paper's `train` (at its own scales). Usage:
#   bash docs/src/runs/realistic-lit/eval.sh runs/realistic-lit-s3 docs/src/runs/realistic-lit-s3
set -euo pipefail
run=$1
out=$2
tb=${TB:-tracking-bench}
mkdir -p "$out"
for s in walk hairpin crowd lookalike clutter paper tiles; do
  "$tb" eval --run "$run" --scenario "realistic-$s" --split validation --episodes 30 \
    --out "$out/validation-$s.csv"
done
"$tb" eval --run "$run" --scenario train --split validation --episodes 30 \
  --out "$out/validation-train.csv"
