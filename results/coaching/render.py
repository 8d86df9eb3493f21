#!/usr/bin/env python3
"""Renders the coaching study (results/coaching/) into coaching.md and coaching.csv:

- screen 0 (no training): every `screen0*/margin*/episodes.jsonl` of `sarcoach evaluate`, one row
  per (policy, execution, swept-disk margin);
- the training screen: every `screen/<variant>/` of screen.sh — the training episodes
  (`train.jsonl`) and the frozen evaluation on the validation maps (`eval/episodes.jsonl`).

Rates with a 95 % Wilson interval over the maps (one policy, one seed: the maps are the only
independent draws), the mean episode length and return. Standard library only.

    python3 results/coaching/render.py [--dir results/coaching]
"""
import argparse
import csv
import json
import math
from collections import Counter, defaultdict
from pathlib import Path

OUTCOMES = ["success", "collision", "battery_depleted", "timeout"]


def wilson(k, n, z=1.959964):
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def rates(eps):
    n = len(eps)
    c = Counter(e["outcome"] for e in eps)
    out = {}
    for o in OUTCOMES:
        lo, hi = wilson(c[o], n)
        out[o] = (c[o] / n if n else float("nan"), lo, hi)
    out["steps"] = sum(e["steps"] for e in eps) / n if n else float("nan")
    out["return"] = sum(e["return"] for e in eps) / n if n else float("nan")
    out["n"] = n
    return out


def cell(r, o):
    m, lo, hi = r[o]
    return f"{m:.2f} [{lo:.2f}, {hi:.2f}]"


def lines(path):
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", default="results/coaching")
    a = ap.parse_args()
    root = Path(a.dir)
    md = ["# The coaching study: results", "", "Made by `python3 results/coaching/render.py` from the runs of `screen0.sh` and `screen.sh` (see README.md). Rates: value [95 % Wilson interval over the maps]; one policy (one training seed) per row, so the interval says nothing about seed-to-seed spread (±0.1 at these budgets).", ""]
    rows = []
    md += ["## Screen 0 — trained policies frozen on 100 validation maps, by execution and swept-disk margin", ""]
    md += ["| mission | policy | execution | margin (m) | success | collision | battery | timeout | steps | return | maps |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in sorted(root.glob("screen0*/margin*")):
        f = d / "episodes.jsonl"
        if not f.exists():
            continue
        margin = d.name.removeprefix("margin")
        groups = defaultdict(list)
        for l in lines(f):
            groups[(l["policy"], l["execution"] or "–")].append(l["episode"])
        for (policy, execution), eps in sorted(groups.items()):
            r = rates(eps)
            task = eps[0]["task"]
            md.append(f"| {task} | {policy} | {execution} | {margin} | {cell(r, 'success')} | {cell(r, 'collision')} | {cell(r, 'battery_depleted')} | {cell(r, 'timeout')} | {r['steps']:.0f} | {r['return']:.0f} | {r['n']} |")
            rows.append(["screen0", task, policy, execution, margin, "", *[r[o][0] for o in OUTCOMES], r["steps"], r["return"], r["n"]])
    md += ["", "## Training screen — one seed × 300 training episodes, then frozen on 100 validation maps", ""]
    md += ["| variant | task | training: success / collision (last 100) | training steps | execution | validation success | collision | battery | timeout | steps | return | maps |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in sorted((root / "screen").glob("*")):
        t, e = d / "train.jsonl", d / "eval" / "episodes.jsonl"
        if not t.exists() or not e.exists():
            continue
        tr = lines(t)
        last = tr[-100:]
        ts = sum(x["outcome"] == "success" for x in last) / len(last)
        tc = sum(x["outcome"] == "collision" for x in last) / len(last)
        groups = defaultdict(list)
        for l in lines(e):
            groups[l["execution"] or "–"].append(l["episode"])
        for execution, eps in sorted(groups.items()):
            r = rates(eps)
            task = eps[0]["task"]
            md.append(f"| {d.name} | {task} | {ts:.2f} / {tc:.2f} ({len(tr)} episodes) | {sum(x['steps'] for x in tr)} | {execution} | {cell(r, 'success')} | {cell(r, 'collision')} | {cell(r, 'battery_depleted')} | {cell(r, 'timeout')} | {r['steps']:.0f} | {r['return']:.0f} | {r['n']} |")
            rows.append(["screen", task, d.name, execution, "", len(tr), *[r[o][0] for o in OUTCOMES], r["steps"], r["return"], r["n"]])
    (root / "coaching.md").write_text("\n".join(md) + "\n")
    with open(root / "coaching.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stage", "task", "policy_or_variant", "execution", "margin_m", "training_episodes", *OUTCOMES, "steps", "return", "maps"])
        w.writerows(rows)
    print("\n".join(md))


if __name__ == "__main__":
    main()
