#!/usr/bin/env bash
# The Table III question — how does the method fare as the target gets slower or faster? — asked
# of the coaching study's moving-target method after the paper's second budget: the SAC policies
# of `policies/sac-seed{0,1,2}-after2000` (trained at v_tar 2) flown frozen on the paper's 200
# test maps with the target at 1 and 3 m/s, alone and under the collision-only shield (the
# shipped 0.1 m margin, as chosen for this mission), beside the advisor alone.
# Minutes.
#
#   bash results/coaching/speeds-after2000.sh && for v in 1 3; do python3 results/coaching/confirm.py --dir results/coaching/speeds-after2000/v$v --against results/coaching/confirm-after2000; done
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
policies=()
for s in 0 1 2; do
  policies+=(--policy results/coaching/policies/sac-seed$s-after2000)
done
for v in 1 3; do
  RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --advisor --target-speed $v --map-set test --maps 200 \
    --jobs "${JOBS:-2}" --execution learner,collision-shield --out results/coaching/speeds-after2000/v$v
done
