#!/usr/bin/env bash
# The confirmation of the coaching study's best moving-target method on the held-out test maps:
# unadvised SAC after 1000 training episodes, three seeds (`policies/sac-seed{0,1,2}-after1000`,
# those present; a rerun adds the others and skips what is done),
# flown frozen on the paper's 200 test maps alone, under the collision-only shield and under the
# paper's arbitration, beside the advisor alone and the full-map planner. Minutes; resumable.
#
#   bash results/coaching/confirm.sh && python3 results/coaching/confirm.py
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
policies=()
policies+=(--policy results/policy/hsac-moving-target) # the shipped HSAC (seed 2 of the Table V campaign)
for s in 0 1 2; do
  [ -f results/coaching/policies/sac-seed$s-after1000/checkpoint.json ] && policies+=(--policy results/coaching/policies/sac-seed$s-after1000)
done
RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --advisor --planner --map-set test --maps 200 \
  --jobs "${JOBS:-2}" --execution learner,collision-shield,arbitrated --out results/coaching/confirm
