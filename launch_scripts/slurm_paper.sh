#!/usr/bin/env bash
# Runs `sarcoach reproduce --preset paper` as a Slurm job array of N shards, then merges them.
#
#   sbatch --array=0-31 launch_scripts/slurm_paper.sh          # 32 shards (set SHARDS to match)
#   SHARDS=32 sbatch --dependency=afterok:<jobid> --export=ALL,MERGE=1 launch_scripts/slurm_paper.sh
#
# Environment: PRESET (paper; quick, smoke), OUT (results/$PRESET), SHARDS (the array's task
# count), MERGE=1 (the merge job), SARCOACH_BIN (target/release/sarcoach, built if missing).
# `sbatch --output=…` overrides the log path below (it names results/paper).
#
# Every shard appends finished units to $OUT/shard-<i>/runs.jsonl; resubmitting a shard
# skips what it finished. Ten minutes before the time limit Slurm sends SIGTERM: running trainings
# checkpoint under shard-<i>/partial/ (they also do every 100 episodes) and a resubmitted shard
# goes on inside them, exactly as if it had not stopped. Each unit is single-threaded (candle on one core), so give a shard as
# many CPUs as units it should run at once.
#SBATCH --job-name=sarcoach-paper
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=48:00:00
#SBATCH --signal=B:TERM@600
#SBATCH --output=results/paper/slurm-%A_%a.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-$(dirname "$0")/..}"
SHARDS=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:-1}}
PRESET=${PRESET:-paper}
OUT=${OUT:-results/$PRESET}
case "$PRESET" in paper|quick|smoke) ;; *) echo "slurm_paper.sh: PRESET must be paper, quick or smoke, not '$PRESET'" >&2; exit 2 ;; esac
BIN=${SARCOACH_BIN:-target/release/sarcoach}
[ -x "$BIN" ] || cargo build --release --locked -p sarcoach-cli
export RAYON_NUM_THREADS=1   # candle: one thread per learner (docs/platform-facts.md)
export GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=268435456
if [ "${MERGE:-0}" = 1 ]; then
  exec "$BIN" merge --preset "$PRESET" --out "$OUT" "$OUT"/shard-*
fi
ID=${SLURM_ARRAY_TASK_ID:?run under sbatch --array, or set SLURM_ARRAY_TASK_ID}
exec "$BIN" reproduce --preset "$PRESET" --shard "$ID/$SHARDS" --jobs "${SLURM_CPUS_PER_TASK:-1}" --out "$OUT/shard-$ID"
