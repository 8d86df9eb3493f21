#!/usr/bin/env bash
# Regenerates results/advisor-only/: the advisor-only baseline (§IV-B) on both missions at
# ρ = 0.10, 0.20, 0.30 (moving target at v_tar = 1, 2, 3), 5 seeds × 50 maps each, with the
# shipped params. Run from the repository root: bash results/advisor-only/make.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --locked -q -p sarcoach-cli
bin=target/release/sarcoach
out=results/advisor-only
rm -rf "$out/multi-goal" "$out/moving-target"   # a fresh run: the params may have changed
report=$out/tables.md
{
  echo "# Advisor-only baseline, 5 seeds × 50 maps per row (mean ± std across seeds, then the 95 % bootstrap interval: seeds, then maps resampled)"
  echo
  echo "Made by \`bash results/advisor-only/make.sh\` at commit $(git rev-parse --short HEAD); per-run"
  echo "episodes, params, command and commit are in each subfolder (episodes.jsonl, run.json)."
  echo
} > "$report"
for space in continuous discrete; do
  for rho in 0.1 0.2 0.3; do
    d=$out/multi-goal/$space/rho$rho
    $bin run --task multi-goal --action-space $space --density $rho --seeds 5 --maps 50 --out "$d" > /dev/null
    { echo "## multi-goal, K = 3 + terminal, ρ = $rho, $space actions"; echo; tail -n +5 "$d/summary.md"; echo; } >> "$report"
  done
done
for rho in 0.1 0.2 0.3; do
  for v in 1 2 3; do
    d=$out/moving-target/continuous/rho$rho-v$v
    $bin run --task moving-target --action-space continuous --density $rho --target-speed $v --seeds 5 --maps 50 --out "$d" > /dev/null
    { echo "## moving-target, ρ = $rho, v_tar = $v, continuous actions"; echo; tail -n +5 "$d/summary.md"; echo; } >> "$report"
  done
done
cat "$report"
