#!/usr/bin/env bash
# Trains one learner of the coaching study for the confirmation at the paper's budget, resumably:
# the checkpoint (with its replay buffer, too large for git) lives under runs/coaching/, saved
# every 50 episodes (Ctrl-C saves at once); a rerun goes on from it. When the run passes 1000
# (and 2000) episodes the policy is exported, weights only, to
# results/coaching/policies/NAME-seedS-afterN (export.py), which the confirmation scripts fly.
#
#   bash results/coaching/train.sh METHOD TASK SEED NAME [EPISODES]    # EPISODES default 1000
#   e.g. bash results/coaching/train.sh sac-residual multi-goal 0 sac-residual-mg
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 4 ] || { sed -n 2,9p "$0" >&2; exit 2; }
method=$1 task=$2 seed=$3 name=$4 episodes=${5:-1000}
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
ckpt=runs/coaching/$name-seed$seed
mkdir -p "$ckpt"
done_eps() {
  [ -f "$ckpt/checkpoint.json" ] || { echo 0; return; }
  python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['episodes'])" "$ckpt/checkpoint.json"
}
lines=$ckpt/train.jsonl
for stop in 1000 2000; do
  [ "$stop" -le "$episodes" ] || break
  d=$(done_eps)
  if [ "$d" -lt "$stop" ]; then
    # A resumed run first drops the lines past its checkpoint.
    [ -f "$lines" ] && python3 -c "import json,sys; p,n=sys.argv[1],int(sys.argv[2]); L=[l for l in open(p) if l.strip() and json.loads(l)['episode']<n]; open(p,'w').writelines(L)" "$lines" "$d"
    load=()
    [ "$d" -gt 0 ] && load=(--load "$ckpt")
    echo "== $name seed $seed: train $method from episode $d to $stop"
    RAYON_NUM_THREADS=1 "$BIN" train --method "$method" --task "$task" --seed "$seed" --episodes $((stop - d)) "${load[@]}" \
      --save "$ckpt" --save-every 50 --episodes-out "$lines" >/dev/null
  fi
  out=results/coaching/policies/$name-seed$seed-after$stop
  [ -f "$out/checkpoint.json" ] || python3 results/coaching/export.py "$ckpt" "$out"
done
