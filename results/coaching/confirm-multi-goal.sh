#!/usr/bin/env bash
# The confirmation of the coaching study's multi-goal methods on the held-out test maps (Table IV
# setting: ρ 0.2, the paper's 200 test maps), chosen on the validation maps
# (results/coaching/validation1000/): SAC trained alone for 1000 episodes
# (`policies/sac-mg-seed{0,1,2}-after1000`, those present) flown alone and under the collision-only
# shield, at the shipped swept-disk margin (0.1 m) and at 0.3 m; HDQN with the cap as a soft bias
# after 1000 episodes (`policies/hdqn-soft-cap-mg-seed{0,1,2}-after1000`) under its own execution,
# alone and under the shield; beside the advisor alone and the full-map planner. Minutes;
# resumable (a rerun adds the policies that appeared).
#
#   bash results/coaching/confirm-multi-goal.sh && python3 results/coaching/confirm.py --dir results/coaching/confirm-multi-goal/margin0.1 && python3 results/coaching/confirm.py --dir results/coaching/confirm-multi-goal/margin0.3
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=results/coaching/confirm-multi-goal
sac=() hdqn=()
for s in 0 1 2; do
  [ -f results/coaching/policies/sac-mg-seed$s-after1000/checkpoint.json ] && sac+=(--policy results/coaching/policies/sac-mg-seed$s-after1000)
  [ -f results/coaching/policies/hdqn-soft-cap-mg-seed$s-after1000/checkpoint.json ] && hdqn+=(--policy results/coaching/policies/hdqn-soft-cap-mg-seed$s-after1000)
done
RAYON_NUM_THREADS=1 "$BIN" evaluate "${sac[@]}" "${hdqn[@]}" --advisor --planner --task multi-goal --map-set test --maps 200 \
  --jobs "${JOBS:-2}" --execution own,learner,collision-shield --out "$OUT/margin0.1"
RAYON_NUM_THREADS=1 "$BIN" evaluate "${sac[@]}" --advisor --task multi-goal --map-set test --maps 200 \
  --jobs "${JOBS:-2}" --execution learner,collision-shield --set advisor.clearance.contact_margin_m=0.3 --out "$OUT/margin0.3"
