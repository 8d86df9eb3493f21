#!/usr/bin/env bash
# The paper's second budget for the coaching study's multi-goal method: SAC trained alone, its
# 1000-episode trainings (`policies/sac-mg-seed{0,1,2}-after1000`) continued from their
# checkpoints with the replay buffer to 2000 episodes (`policies/sac-mg-seed{0,1,2}-after2000`,
# those present), flown frozen on the paper's 200 test maps alone and under the collision-only
# shield at the 0.3 m swept-disk margin chosen after 1000 and at the 0.2 m the validation maps
# choose after 2000.
# Minutes; a rerun adds the policies that appeared.
#
#   bash results/coaching/confirm-multi-goal-after2000.sh && for m in 0.3 0.2; do python3 results/coaching/confirm.py --dir results/coaching/confirm-multi-goal-after2000/margin$m --against results/coaching/confirm-multi-goal/margin0.3; done
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
policies=()
for s in 0 1 2; do
  [ -f results/coaching/policies/sac-mg-seed$s-after2000/checkpoint.json ] && policies+=(--policy results/coaching/policies/sac-mg-seed$s-after2000)
done
[ ${#policies[@]} -gt 0 ] || { echo "no policies/sac-mg-seed*-after2000 yet" >&2; exit 2; }
# 0.3 m: the margin chosen for the 1000-episode learner; 0.2 m: the one the validation maps choose
# for the 2000-episode learner (results/coaching/validation2000/).
for m in 0.3 0.2; do
  RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --task multi-goal --map-set test --maps 200 \
    --jobs "${JOBS:-2}" --execution learner,collision-shield --set advisor.clearance.contact_margin_m=$m \
    --out results/coaching/confirm-multi-goal-after2000/margin$m
done
