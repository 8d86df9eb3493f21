#!/usr/bin/env bash
# The confirmation of the residual learner on multi-goal (docs/design.md §L12) on the held-out test
# maps (Table IV setting: ρ 0.2, the paper's 200 test maps), after the validation screen
# (screen/sac-residual-mg): `policies/sac-residual-mg-seed{0,1,2}-after1000` (those present,
# trained by `train.sh sac-residual multi-goal S sac-residual-mg`) flown frozen alone and under
# the collision-only shield at the shipped swept-disk margin, beside SAC trained alone for the same
# 1000 episodes with the same seeds (`policies/sac-mg-seed{0,1,2}-after1000`) and the advisor alone.
# Minutes; resumable (a rerun adds the policies that appeared).
#
#   bash results/coaching/confirm-residual-mg.sh && python3 results/coaching/confirm.py --dir results/coaching/confirm-residual-mg \
#     --versus sac-residual:collision-shield,sac:collision-shield --versus sac-residual:collision-shield,advisor-only:own
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=results/coaching/confirm-residual-mg
policies=()
for s in 0 1 2; do
  for name in sac-residual-mg sac-mg; do
    p=results/coaching/policies/$name-seed$s-after1000
    [ -f "$p/checkpoint.json" ] && policies+=(--policy "$p")
  done
done
RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --advisor --task multi-goal --map-set test --maps 200 \
  --jobs "${JOBS:-2}" --execution learner,collision-shield --out "$OUT"
