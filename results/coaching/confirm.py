#!/usr/bin/env python3
"""Renders the confirmation of the coaching study (results/coaching/confirm/, made by
confirm.sh) into confirm.md and confirm.csv.

Each row is a method flown frozen under one execution on the paper's 200 test maps: the trained
policies of one method (one per training seed) pooled, the advisor alone and the planner (no
training seed). Rates are the mean over seeds of each seed's rate over the maps, with the 95 %
crossed-bootstrap interval (seeds and maps resampled separately, as every seed flies the same
maps: results/verdicts.py). The differences pair the two executions on the same (seed, map).
Standard library only.

`--versus A:EXEC,B:EXEC` adds the paired difference of two methods in the folder: pairs are
(training seed, map), both methods trained with the same seed's worlds (world_seed does not depend
on the method) and flown on the same test maps, resampled crossed as above.

    python3 results/coaching/confirm.py [--dir results/coaching/confirm] [--against DIR] [--versus A:EXEC,B:EXEC ...]
"""
import argparse
import csv
import json
import random
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from verdicts import crossed  # noqa: E402

OUTCOMES = ["success", "collision", "battery_depleted", "timeout"]
SEED = 20261222


def label(rec):
    ep = rec["episode"]
    if rec["execution"] is None:
        return ep["method"], "own"
    return ep["method"], rec["execution"]


def read(root):
    """(method, execution) -> {(seed, map): episode} of a confirmation folder."""
    cells = defaultdict(dict)
    with open(root / "episodes.jsonl") as f:
        for line in f:
            if line.strip():
                r = json.loads(line)
                ep = r["episode"]
                cells[label(r)][(ep["seed"], ep["map"])] = ep
    return cells


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", default="results/coaching/confirm")
    ap.add_argument("--against", help="another confirmation (e.g. the same seeds after fewer training episodes): paired differences DIR − AGAINST on the same (method, execution, seed, map)")
    ap.add_argument("--versus", action="append", default=[], help="METHOD:EXECUTION,METHOD:EXECUTION: the paired difference first − second")
    a = ap.parse_args()
    root = Path(a.dir)
    cells = read(root)
    rng = random.Random(SEED)
    md = [
        "# Confirmation on the test maps",
        "",
        f"Made by `python3 results/coaching/confirm.py --dir {a.dir}` from its `episodes.jsonl` (`sarcoach evaluate`; the command is in its `run.json`). "
        "Frozen policies on the paper's 200 test maps; rate = mean over training seeds [95 % crossed-bootstrap interval, seeds and maps resampled separately]. "
        "Executions: `learner` = the learner's own action, `collision-shield` = the learner's action unless it steers into an obstacle (A_avoid's obstacle tests without the speed cap), "
        "`arbitrated` = the paper's eq. (10) with the advisor's weights (docs/design.md §L8).",
        "",
        "| method | execution | seeds | success | collision | battery | timeout | steps |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows = []
    for (method, execution), d in sorted(cells.items()):
        seeds = sorted({s for s, _ in d})
        out = []
        for o in OUTCOMES:
            x = {k: float(e["outcome"] == o) for k, e in d.items()}
            per_seed = [sum(v for (s, _), v in x.items() if s == seed) / sum(1 for (s, _) in x if s == seed) for seed in seeds]
            mean = sum(per_seed) / len(per_seed)
            lo, hi = crossed(x, rng)
            out.append((mean, lo, hi))
        steps = sum(e["steps"] for e in d.values()) / len(d)
        md.append(f"| {method} | {execution} | {len(seeds)} | " + " | ".join(f"{m:.3f} [{lo:.3f}, {hi:.3f}]" for m, lo, hi in out) + f" | {steps:.0f} |")
        rows.append([method, execution, len(seeds), len(d), *[m for m, _, _ in out], *[v for _, lo, hi in out for v in (lo, hi)], steps])
    md += ["", "Paired differences (same training seed, same map):", "", "| method | executions | success | collision |", "|---|---|---|---|"]
    for method in sorted({m for m, _ in cells}):
        for a_ex, b_ex in [("collision-shield", "learner"), ("collision-shield", "arbitrated")]:
            a_d, b_d = cells.get((method, a_ex)), cells.get((method, b_ex))
            if not a_d or not b_d:
                continue
            keys = a_d.keys() & b_d.keys()
            diffs = []
            for o in ("success", "collision"):
                x = {k: float(a_d[k]["outcome"] == o) - float(b_d[k]["outcome"] == o) for k in keys}
                lo, hi = crossed(x, rng)
                diffs.append(f"{sum(x.values()) / len(x):+.3f} [{lo:+.3f}, {hi:+.3f}]")
            md.append(f"| {method} | {a_ex} − {b_ex} | {diffs[0]} | {diffs[1]} |")
    if a.versus:
        md += ["", "Paired differences between methods (same training seed's worlds, same map):", "", "| first | second | seeds | success | collision |", "|---|---|---|---|---|"]
        for pair in a.versus:
            try:
                first, second = (tuple(x.split(":")) for x in pair.split(","))
            except ValueError:
                sys.exit(f"--versus {pair}: expected METHOD:EXECUTION,METHOD:EXECUTION")
            for k in (first, second):
                if k not in cells:
                    sys.exit(f"--versus {pair}: no `{k[0]}` flown under `{k[1]}` in {root}")
            # The advisor (one policy, no training seed) is the same under every seed.
            b = cells[second]
            one = len({s for s, _ in b}) == 1
            keys = [k for k in cells[first] if (k[1] if one else k) in ({m for _, m in b} if one else b)]
            get = (lambda k: next(v for (s2, m), v in b.items() if m == k[1])) if one else (lambda k: b[k])
            diffs = []
            for o in ("success", "collision"):
                x = {k: float(cells[first][k]["outcome"] == o) - float(get(k)["outcome"] == o) for k in keys}
                lo, hi = crossed(x, rng)
                diffs.append(f"{sum(x.values()) / len(x):+.3f} [{lo:+.3f}, {hi:+.3f}]")
            seeds = len({s for s, _ in keys})
            md.append(f"| {first[0]} ({first[1]}) | {second[0]} ({second[1]}) | {seeds} | {diffs[0]} | {diffs[1]} |")
    if a.against:
        other = read(Path(a.against))
        md += ["", f"Paired against `{a.against}` (same method, execution, training seed and map; this folder minus that one):", "", "| method | execution | seeds | success | collision | steps to success |", "|---|---|---|---|---|---|"]
        for key in sorted(cells.keys() & other.keys()):
            keys = cells[key].keys() & other[key].keys()
            if not keys:
                continue
            diffs = []
            for o in ("success", "collision"):
                x = {k: float(cells[key][k]["outcome"] == o) - float(other[key][k]["outcome"] == o) for k in keys}
                lo, hi = crossed(x, rng)
                diffs.append(f"{sum(x.values()) / len(x):+.3f} [{lo:+.3f}, {hi:+.3f}]")
            both = [k for k in keys if cells[key][k]["outcome"] == "success" == other[key][k]["outcome"]]
            steps = sum(cells[key][k]["steps"] - other[key][k]["steps"] for k in both) / max(1, len(both))
            seeds = len({s for s, _ in keys})
            md.append(f"| {key[0]} | {key[1]} | {seeds} | {diffs[0]} | {diffs[1]} | {steps:+.1f} (on the {len(both)} maps both succeed) |")
    (root / "confirm.md").write_text("\n".join(md) + "\n")
    with open(root / "confirm.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "execution", "seeds", "episodes", *OUTCOMES, *[f"{o}_{b}" for o in OUTCOMES for b in ("lo", "hi")], "steps"])
        w.writerows(rows)
    print("\n".join(md))


if __name__ == "__main__":
    main()
