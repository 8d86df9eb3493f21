#!/usr/bin/env bash
# Screen 0 of the coaching study: no training. Trained policies flown frozen on the 100
# validation maps (disjoint from the 200 test maps) under each execution (docs/design.md §L8),
# with the shipped swept-disk margin (advisor.clearance.contact_margin_m 0.1) and wider ones
# (0.2, 0.3), beside the advisor alone and the full-map planner. Policies: the shipped HSAC (seed 2
# after 1000 training episodes of the Table V campaign) and, when present, SAC seed 0 after 1000
# (`results/coaching/policies/sac-seed0-after1000`: `sarcoach train --method sac --seed 0
# --episodes 1000`, the campaign's unit; see its README). Seconds per run; resumable.
#
#   bash results/coaching/screen0.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=${SCREEN0_OUT:-results/coaching/screen0}
policies=(--policy results/policy/hsac-moving-target)
[ -f results/coaching/policies/sac-seed0-after1000/checkpoint.json ] && policies+=(--policy results/coaching/policies/sac-seed0-after1000)
for margin in 0.1 0.2 0.3; do
  RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --advisor --planner --map-set validation --maps 100 --jobs 1 \
    --execution arbitrated,learner,collision-shield,caps-in-shield \
    --set advisor.clearance.contact_margin_m=$margin --out "$OUT/margin$margin" >/dev/null
done
