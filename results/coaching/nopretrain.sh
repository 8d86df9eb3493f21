#!/usr/bin/env bash
# The coaching study's methods in the no-pretraining regime of Table II (moving target, ρ 0.2,
# v_tar 2; 5 seeds × 50 deployments per row on the paper's maps, each deployment a fresh learner
# learning online for one episode), beside the paper's rows (results/study/default/table2.md):
#   default     sac-shield (SAC learning online under the collision-only shield: the no-pretraining
#               form of the chosen moving-target method)
#   margin0.3   advisor-only and hsac with the swept-disk margin at 0.3 m (screen 0's finding)
# Resumable (reproduce skips finished units). ~20 core-minutes per learner row here.
#
#   bash results/coaching/nopretrain.sh [variant ...]
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=${NOPRETRAIN_OUT:-results/coaching/nopretrain}
declare -A METHODS SETS
METHODS[default]=sac-shield;           SETS[default]=""
METHODS[margin0.3]=advisor-only,hsac;  SETS[margin0.3]="advisor.clearance.contact_margin_m=0.3"
ORDER=(default margin0.3)
[ $# -gt 0 ] && ORDER=("$@")
for v in "${ORDER[@]}"; do
  [ -n "${METHODS[$v]+x}" ] || { echo "unknown variant $v (known: ${!METHODS[*]})" >&2; exit 2; }
  args=(reproduce --preset paper --only table2 --methods "${METHODS[$v]}" --jobs "${JOBS:-2}" --out "$OUT/$v")
  for s in ${SETS[$v]}; do args+=(--set "$s"); done
  echo "== $v: $BIN ${args[*]}"
  RAYON_NUM_THREADS=1 "$BIN" "${args[@]}"
done
