#!/usr/bin/env bash
# The Fig. 1 question — how does the method fare in sparser and denser clutter? — asked of the
# coaching study's multi-goal method after the paper's second budget: the SAC policies of
# `policies/sac-mg-seed{0,1,2}-after2000` (trained at ρ 0.2) flown frozen on the paper's 200 test
# maps at ρ 0.1 and 0.3, alone and under the collision-only shield at the 0.2 m margin chosen for
# them, beside the advisor alone (same parameters). Minutes.
#
#   bash results/coaching/densities-after2000.sh && for r in 0.1 0.3; do python3 results/coaching/confirm.py --dir results/coaching/densities-after2000/rho$r --against results/coaching/confirm-multi-goal-after2000/margin0.2; done
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
policies=()
for s in 0 1 2; do
  policies+=(--policy results/coaching/policies/sac-mg-seed$s-after2000)
done
for r in 0.1 0.3; do
  RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --advisor --task multi-goal --density $r --map-set test --maps 200 \
    --jobs "${JOBS:-2}" --execution learner,collision-shield --set advisor.clearance.contact_margin_m=0.2 \
    --out results/coaching/densities-after2000/rho$r
done
