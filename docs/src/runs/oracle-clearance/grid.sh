#!/usr/bin/env bash
# The oracle's clearance from people (issue 37), a grid on the training family's
# validation seeds (30 episodes each): each family file with `clear_radius` / `k_clear`
# added under [oracle], flown by the oracle.
#   bash docs/src/runs/oracle-clearance/grid.sh   # B=path/to/tracking-bench OUT=folder
set -euo pipefail
cd "$(dirname "$0")/../../../.."
B=${B:-target/release/tracking-bench}
OUT=${OUT:-out/oracle-clearance}
mkdir -p "$OUT"
for s in crowd lookalike clutter; do
  base=$(grep '^seed' tracking-env/scenarios/realistic-$s.toml | awk '{print $3}')
  seed=$((base + 10000))
  for rk in "0 0" "1.5 1" "2 1" "2.5 1" "2 2" "2.5 2" "3 1"; do
    set -- $rk; r=$1; k=$2
    f=$OUT/realistic-$s-r$r-k$k.toml
    sed "s/^kp_phi = \(.*\)/kp_phi = \1\nclear_radius = $r\nk_clear = $k/" \
      tracking-env/scenarios/realistic-$s.toml > "$f"
    "$B" rollout --controller oracle --scenario "$f" --episodes 30 --seed $seed \
      --out "$OUT/out-$s-r$r-k$k" > "$OUT/out-$s-r$r-k$k.log" 2>&1
    echo "$s r=$r k=$k $(tail -1 "$OUT/out-$s-r$r-k$k.log")"
  done
done
