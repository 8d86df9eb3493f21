#!/usr/bin/env bash
# The paper's second budget for the coaching study's moving-target method: unadvised SAC after
# 2000 training episodes, three seeds (`policies/sac-seed{0,1,2}-after2000`, those present; the
# same trainings as the 1000-episode policies, continued), flown frozen on the paper's 200 test
# maps alone, under the collision-only shield and under the paper's arbitration, as confirm.sh
# flies them after 1000. Minutes; a rerun adds the policies that appeared.
#
#   bash results/coaching/confirm-after2000.sh && python3 results/coaching/confirm.py --dir results/coaching/confirm-after2000
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
policies=()
for s in 0 1 2; do
  [ -f results/coaching/policies/sac-seed$s-after2000/checkpoint.json ] && policies+=(--policy results/coaching/policies/sac-seed$s-after2000)
done
[ ${#policies[@]} -gt 0 ] || { echo "no policies/sac-seed*-after2000 yet" >&2; exit 2; }
RAYON_NUM_THREADS=1 "$BIN" evaluate "${policies[@]}" --map-set test --maps 200 \
  --jobs "${JOBS:-2}" --execution learner,collision-shield,arbitrated --out results/coaching/confirm-after2000
