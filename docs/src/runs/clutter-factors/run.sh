#!/bin/sh
# Where the shipped `realistic` model fails on `realistic-clutter`: each file here is the
# member with one group of its additions removed or narrowed; 30 episodes on the member's
# validation seeds (850000-), `walk-ground` on `realistic-walk`'s (810000-).
# Run from the repository root after `cargo build --release -p tracking-bench`.
set -e
d=docs/src/runs/clutter-factors
for f in light-only props-only no-crossing crossing-only lighting effects noise exposure \
         bright-ambient dim-ambient plain-ground high-sun; do
  printf '%s: ' "$f"
  target/release/tracking-bench rollout --controller realistic --scenario $d/$f.toml \
    --episodes 30 --seed 850000 --out out/clutter-factors/$f | tail -1
done
printf 'walk-ground: '
target/release/tracking-bench rollout --controller realistic --scenario $d/walk-ground.toml \
  --episodes 30 --seed 810000 --out out/clutter-factors/walk-ground | tail -1
