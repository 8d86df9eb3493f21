#!/usr/bin/env bash
# The coaching study's methods in the no-pretraining regime of Table II (moving target, ρ 0.2,
# v_tar 2; 5 seeds × 50 maps, each deployment a fresh learner learning online for one episode:
# `sarcoach run`, which gives Table II's rows episode for episode), beside the paper's rows
# (results/study/default/table2.md):
#   sac-shield             SAC learning online under the collision-only shield (the no-pretraining
#                          form of the chosen moving-target method), shipped parameters
#   advisor-only-margin0.3 the advisor alone, swept-disk margin 0.3 m (screen 0's finding)
#   hsac-margin0.3         HSAC, margin 0.3 m
#   sac-shield-margin0.3   SAC under the collision-only shield, margin 0.3 m
# and, for the Table III setting (by target speed) and the Fig. 1 setting (multi-goal, by
# density), the same at margin 0.3 m with `-v1`/`-v3` (v_tar 1, 3) or `mg-…-rho0.1|0.2|0.3`.
# A row whose summary exists is skipped; an interrupted row starts again (seconds for an advisor
# row, ~20–30 core-minutes per learner row here). Then `python3 results/coaching/nopretrain.py`.
#
#   bash results/coaching/nopretrain.sh [row ...]
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=${NOPRETRAIN_OUT:-results/coaching/nopretrain}
declare -A ROW
ROW[sac-shield]="sac-shield"
ROW[advisor-only-margin0.3]="advisor-only advisor.clearance.contact_margin_m=0.3"
ROW[hsac-margin0.3]="hsac advisor.clearance.contact_margin_m=0.3"
ROW[sac-shield-margin0.3]="sac-shield advisor.clearance.contact_margin_m=0.3"
M3=advisor.clearance.contact_margin_m=0.3
for m in advisor-only sac-shield; do
  for v in 1 3; do ROW[$m-margin0.3-v$v]="$m $M3 --target-speed=$v"; done
  for r in 0.1 0.2 0.3; do ROW[mg-$m-margin0.3-rho$r]="$m $M3 --task=multi-goal --density=$r"; done
done
ORDER=(advisor-only-margin0.3 sac-shield hsac-margin0.3 sac-shield-margin0.3
  advisor-only-margin0.3-v1 advisor-only-margin0.3-v3
  mg-advisor-only-margin0.3-rho0.1 mg-advisor-only-margin0.3-rho0.2 mg-advisor-only-margin0.3-rho0.3
  sac-shield-margin0.3-v1 sac-shield-margin0.3-v3
  mg-sac-shield-margin0.3-rho0.1 mg-sac-shield-margin0.3-rho0.2 mg-sac-shield-margin0.3-rho0.3)
[ $# -gt 0 ] && ORDER=("$@")
for r in "${ORDER[@]}"; do
  [ -n "${ROW[$r]+x}" ] || { echo "unknown row $r (known: ${!ROW[*]})" >&2; exit 2; }
  read -r method sets <<<"${ROW[$r]}"
  [ -f "$OUT/$r/summary.md" ] && { echo "== $r: done"; continue; }
  args=(run --method "$method" --seeds 5 --maps 50 --jobs "${JOBS:-2}" --out "$OUT/$r")
  case " $sets " in *" --task="*) ;; *) args+=(--task moving-target) ;; esac
  for s in $sets; do
    case "$s" in --*) args+=("$s") ;; *) args+=(--set "$s") ;; esac
  done
  echo "== $r: $BIN ${args[*]}"
  RAYON_NUM_THREADS=1 "$BIN" "${args[@]}"
done
