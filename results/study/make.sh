#!/usr/bin/env bash
# The no-pretraining study: every open choice, one at a time against the
# defaults, at the paper's counts (5 seeds × 50 maps per row; Fig. 1 at ρ 0.1/0.2/0.3, Tables
# II–III at v_tar 1/2/3). Each variant runs only the methods it can change; the others are the
# `default` variant's rows (the behaviour is the same bit for bit: e.g. SAC never reads the advice).
# Resumable: rerun to go on (reproduce skips finished units). Then `python3 results/study/render.py`.
#
#   bash results/study/make.sh [variant ...]     # default: every variant below, in order
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=${STUDY_OUT:-results/study}
JOBS=${JOBS:-2}
H=hdqn,hsac,hsac-no-maer               # the arbitrated methods
L=dqn,hdqn,sac,hsac,hsac-no-maer       # every learner
A=hdqn,hsac,hsac-no-maer,advisor-only  # everything that reads the advice
# Every variant runs on top of the shipped parameters (the chosen defaults, docs/design.md);
# `literal-explore` is the reading the defaults replaced (π_exp may execute avoided actions).
# EXTRA (environment) is appended to every reproduce call, e.g. EXTRA="--maps 20 --scenarios
# multi-goal-rho0.2-K3,moving-target-rho0.2-v2" for a screening run; run.json records it.
declare -A METHODS SETS
METHODS[default]=all;                    SETS[default]=""
METHODS[literal-explore]=$H;             SETS[literal-explore]="learner.arbitration.explore_outside_avoided=false"
METHODS[learning-starts-0]=$L;           SETS[learning-starts-0]="learner.dqn.schedule.learning_starts=0 learner.sac.schedule.learning_starts=0"
METHODS[learning-starts-256]=$L;         SETS[learning-starts-256]="learner.dqn.schedule.learning_starts=256 learner.sac.schedule.learning_starts=256"
METHODS[spacing-1]=all;                  SETS[spacing-1]="simulator.world.obstacle_spacing_cells=1"
METHODS[full-width-sectors]=$A;          SETS[full-width-sectors]="advisor.sector.emergency_half_width_deg=15.0 advisor.sector.avoidance_half_width_deg=9.0 advisor.sector.nominal_half_width_deg=5.0"
METHODS[bracketed-window]=$A;            SETS[bracketed-window]="advisor.free_space.window_half_width_deg=19.999"
METHODS[rec-no-fallback]=hsac,hsac-no-maer; SETS[rec-no-fallback]="learner.arbitration.recommend_falls_back_to_safe=false"
METHODS[maer-avoid-flag]=hdqn,hsac;      SETS[maer-avoid-flag]="learner.replay.avoided_action_full_risk=true"
ORDER=(default literal-explore learning-starts-0 learning-starts-256 spacing-1 full-width-sectors bracketed-window rec-no-fallback maer-avoid-flag)
[ $# -gt 0 ] && ORDER=("$@")
for v in "${ORDER[@]}"; do
  [ -n "${METHODS[$v]+x}" ] || { echo "unknown variant $v (known: ${!METHODS[*]})" >&2; exit 2; }
  args=(reproduce --preset paper --only fig1,table2,table3 --jobs "$JOBS" --out "$OUT/$v")
  [ "${METHODS[$v]}" = all ] || args+=(--methods "${METHODS[$v]}")
  for s in ${SETS[$v]}; do args+=(--set "$s"); done
  # shellcheck disable=SC2206
  args+=(${EXTRA:-})
  echo "== $v: $BIN ${args[*]}"
  RAYON_NUM_THREADS=1 "$BIN" "${args[@]}"
done
