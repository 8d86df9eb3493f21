#!/usr/bin/env bash
# The screen of the coaching study: one training seed × 300 training episodes per variant, each
# learner then flown frozen on 100 validation maps (disjoint from the 200 test maps, which stay
# held out) under its own execution, alone (the actor's or greedy action as it is) and under the
# collision-only shield (docs/design.md §L8). Variants are methods (the paper's and those beyond it,
# docs/design.md §L8) on top of the shipped parameters, some with one parameter changed.
# Resumable: a variant whose training stopped goes on from its last checkpoint (every 50
# episodes; Ctrl-C saves at once), a finished one is skipped, and `evaluate` skips the maps it has.
# Then `python3 results/coaching/render.py`.
#
#   bash results/coaching/screen.sh [variant ...]     # default: every variant below, in order
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
OUT=${SCREEN_OUT:-results/coaching/screen}
EPISODES=${EPISODES:-300}
MAPS=${MAPS:-100}
SEED=${SEED:-0}
# variant → "method task [KEY=VALUE ...]"
declare -A V
V[sac]="sac moving-target"
V[hsac]="hsac moving-target"
V[sac-shield]="sac-shield moving-target"
V[sac-shield-margin0.3]="sac-shield moving-target advisor.clearance.contact_margin_m=0.3"
V[hsac-margin0.3]="hsac moving-target advisor.clearance.contact_margin_m=0.3"
V[hsac-soft-cap]="hsac-soft-cap moving-target"
V[dqn]="dqn multi-goal"
V[hdqn]="hdqn multi-goal"
V[dqn-shield-margin0.3]="dqn-shield multi-goal advisor.clearance.contact_margin_m=0.3"
V[hdqn-soft-cap]="hdqn-soft-cap multi-goal"
V[sac-jsrl]="sac-jsrl moving-target"
V[sac-mg]="sac multi-goal"
V[sac-shield-mg]="sac-shield multi-goal"
V[dqn-jsrl]="dqn-jsrl multi-goal"
V[sac-bc]="sac-bc moving-target"
V[sac-residual]="sac-residual moving-target"
V[sac-bc-mg]="sac-bc multi-goal"
V[sac-residual-mg]="sac-residual multi-goal"
ORDER=(sac-mg dqn hdqn dqn-jsrl dqn-shield-margin0.3 hdqn-soft-cap sac-shield-margin0.3 sac hsac sac-jsrl hsac-soft-cap sac-shield hsac-margin0.3 sac-shield-mg sac-residual sac-bc sac-residual-mg sac-bc-mg)
[ $# -gt 0 ] && ORDER=("$@")
for v in "${ORDER[@]}"; do
  [ -n "${V[$v]+x}" ] || { echo "unknown variant $v (known: ${!V[*]})" >&2; exit 2; }
  read -r method task sets <<<"${V[$v]}"
  extra=(--task "$task")
  for s in $sets; do extra+=(--set "$s"); done
  dir="$OUT/$v"
  mkdir -p "$dir"
  ckpt="$dir/policy"
  done_eps=0
  [ -f "$ckpt/checkpoint.json" ] && done_eps=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['episodes'])" "$ckpt/checkpoint.json")
  if [ "$done_eps" -lt "$EPISODES" ]; then
    # A line per training episode, kept beside the checkpoint (not committed) until the variant
    # is trained; a resumed run first drops the lines past its checkpoint.
    lines="$ckpt/train.jsonl"
    mkdir -p "$ckpt"
    [ -f "$lines" ] || { [ -f "$dir/train.jsonl" ] && cp "$dir/train.jsonl" "$lines"; } || true
    if [ -f "$lines" ]; then
      python3 -c "import json,sys; p,n=sys.argv[1],int(sys.argv[2]); L=[l for l in open(p) if l.strip() and json.loads(l)['episode']<n]; open(p,'w').writelines(L)" "$lines" "$done_eps"
    fi
    load=()
    [ "$done_eps" -gt 0 ] && load=(--load "$ckpt")
    echo "== $v: train $method from episode $done_eps to $EPISODES"
    RAYON_NUM_THREADS=1 "$BIN" train --method "$method" --seed "$SEED" --episodes $((EPISODES - done_eps)) "${load[@]}" \
      --save "$ckpt" --save-every 50 --episodes-out "$lines" "${extra[@]}" >/dev/null
    cp "$lines" "$dir/train.jsonl"
  fi
  echo "== $v: evaluate on $MAPS validation maps"
  RAYON_NUM_THREADS=1 "$BIN" evaluate --policy "$ckpt" --map-set validation --maps "$MAPS" --jobs 1 \
    --execution own,learner,collision-shield --out "$dir/eval" "${extra[@]}" >/dev/null
done
