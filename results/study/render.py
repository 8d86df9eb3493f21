#!/usr/bin/env python3
"""Renders the no-pretraining study (results/study/<variant>/runs.jsonl) into study.md, study.csv
and one SVG per metric, with 95 % bootstrap confidence intervals.

Intervals: a cell (variant, scenario, method) holds seeds x maps episodes. Its CI resamples seeds
with replacement, then maps within each resampled seed (two-stage bootstrap, 2000 resamples,
percentile interval); the point value is the mean over all episodes. A variant's difference to the
reference variant for the same method and scenario is paired: both flew the same worlds
(world_seed(seed, map) does not depend on the method or the parameters that a variant changes, as
long as the world parameters are the same), so the bootstrap resamples (seed, map) pairs and takes
the mean difference. A variant that did not run a method (run.json `methods`) shows the
reference's cell for it, marked "=ref". Standard library only; deterministic (fixed seed).

    python3 results/study/render.py [--dir results/study] [--reference default]
"""
import argparse
import csv
import json
import math
import os
import random
from collections import defaultdict

METRICS = [
    ("success", "Success", lambda e: float(e["outcome"] == "success")),
    ("collision", "Collision", lambda e: float(e["outcome"] == "collision")),
    ("battery", "Battery depletion", lambda e: float(e["outcome"] == "battery_depleted")),
    ("timeout", "Timeout", lambda e: float(e["outcome"] == "timeout")),
    ("return", "Return", lambda e: e["return"]),
    ("steps", "Episode length (steps)", lambda e: float(e["steps"])),
]
METHOD_ORDER = ["dqn", "hdqn", "sac", "hsac", "hsac-no-maer", "advisor-only"]
LABEL = {"dqn": "DQN", "hdqn": "HDQN", "sac": "SAC", "hsac": "HSAC", "hsac-no-maer": "HSAC (No MA-ER)", "advisor-only": "Advisor-only"}
RESAMPLES = 2000


def scenario_of(e):
    if e["task"] == "multi-goal":
        return f"multi-goal ρ {e['density']}, K {e['num_goals']}"
    return f"moving target ρ {e['density']}, v_tar {e['target_speed_mps']:g}"


def load_variant(path):
    recs = []
    with open(os.path.join(path, "runs.jsonl")) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            r = json.loads(line)
            if r.get("kind") == "deploy":
                recs.append(r["episode"])
    with open(os.path.join(path, "run.json")) as f:
        run = json.load(f)
    return recs, run


def two_stage(by_seed, fn, rng):
    """95 % CI of the episode mean: resample seeds, then maps within each."""
    values = [[fn(e) for e in eps] for eps in by_seed.values()]
    k = len(values)
    stats = []
    for _ in range(RESAMPLES):
        tot, n = 0.0, 0
        for v in rng.choices(values, k=k):
            tot += sum(rng.choices(v, k=len(v)))
            n += len(v)
        stats.append(tot / n)
    stats.sort()
    return stats[int(0.025 * RESAMPLES)], stats[int(0.975 * RESAMPLES) - 1]


def paired(diffs, rng):
    """95 % CI of a mean of paired differences (resampling the pairs)."""
    n = len(diffs)
    stats = sorted(sum(rng.choices(diffs, k=n)) / n for _ in range(RESAMPLES))
    return stats[int(0.025 * RESAMPLES)], stats[int(0.975 * RESAMPLES) - 1]


def fmt(x, key):
    return f"{x:.2f}" if key not in ("return", "steps") else f"{x:.0f}"


def svg_plot(path, title, rows, variants, methods):
    """One panel per scenario: a point with its CI whisker per (method, variant)."""
    colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
    panels = [sc for sc in rows]
    pw, ph, left, top = 360, 260, 60, 40
    width = left + len(panels) * (pw + 20) + 200
    height = top + ph + 90
    vals = [c for sc in panels for c in rows[sc].values()]
    lo = min(c[1] for c in vals)
    hi = max(c[2] for c in vals)
    if hi - lo < 1e-9:
        hi = lo + 1.0
    pad = 0.05 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    y = lambda v: top + ph - (v - lo) / (hi - lo) * ph
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="DejaVu Sans, sans-serif" font-size="11">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{left}" y="18" font-size="14">{title} — 95 % bootstrap CIs</text>']
    for p, sc in enumerate(panels):
        x0 = left + p * (pw + 20)
        out.append(f'<rect x="{x0}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="#888"/>')
        out.append(f'<text x="{x0 + 4}" y="{top - 6}">{sc}</text>')
        for t in range(5):
            v = lo + t * (hi - lo) / 4
            out.append(f'<line x1="{x0}" x2="{x0 + pw}" y1="{y(v):.1f}" y2="{y(v):.1f}" stroke="#eee"/>')
            if p == 0:
                out.append(f'<text x="{x0 - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{v:.2f}</text>')
        ms = [m for m in methods if any((m, v) in rows[sc] for v in variants)]
        slot = pw / max(1, len(ms))
        for i, m in enumerate(ms):
            xm = x0 + slot * (i + 0.5)
            out.append(f'<text x="{xm:.1f}" y="{top + ph + 14}" text-anchor="middle">{LABEL[m]}</text>')
            for j, v in enumerate(variants):
                if (m, v) not in rows[sc]:
                    continue
                mean, a, b = rows[sc][(m, v)]
                xx = xm + (j - (len(variants) - 1) / 2) * min(10, slot / (len(variants) + 1))
                c = colors[j % len(colors)]
                out.append(f'<line x1="{xx:.1f}" x2="{xx:.1f}" y1="{y(a):.1f}" y2="{y(b):.1f}" stroke="{c}" stroke-width="1.5"/>')
                out.append(f'<circle cx="{xx:.1f}" cy="{y(mean):.1f}" r="3" fill="{c}"/>')
    lx = left + len(panels) * (pw + 20)
    for j, v in enumerate(variants):
        c = colors[j % len(colors)]
        out.append(f'<circle cx="{lx + 6}" cy="{top + 10 + 16 * j}" r="4" fill="{c}"/><text x="{lx + 16}" y="{top + 14 + 16 * j}">{v}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dir", default=os.path.join(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("--reference", default="default")
    a = ap.parse_args()
    variants = sorted(d for d in os.listdir(a.dir) if os.path.isfile(os.path.join(a.dir, d, "runs.jsonl")))
    if a.reference not in variants:
        raise SystemExit(f"{a.dir}: no reference variant `{a.reference}` (found: {', '.join(variants) or 'none'})")
    variants.remove(a.reference)
    variants.insert(0, a.reference)
    data, runs = {}, {}
    for v in variants:
        recs, run = load_variant(os.path.join(a.dir, v))
        runs[v] = run
        cells = defaultdict(list)
        for e in recs:
            cells[(scenario_of(e), e["method"])].append(e)
        data[v] = cells
    ref = data[a.reference]
    rng = random.Random(20261216)
    scenarios = sorted({sc for cells in data.values() for sc, _ in cells})
    ref_stats = {}
    table = []  # (scenario, method, variant, from_ref, n, {metric: (mean, lo, hi)}, {metric: (d, lo, hi)})
    for sc in scenarios:
        for m in METHOD_ORDER:
            for v in variants:
                cell = data[v].get((sc, m))
                from_ref = False
                if cell is None:
                    ran = runs[v].get("methods") or []
                    if not ran or m in ran or (sc, m) not in ref:
                        continue
                    cell, from_ref = ref[(sc, m)], True
                by_seed = defaultdict(list)
                for e in cell:
                    by_seed[e["seed"]].append(e)
                stats, deltas = {}, {}
                for key, _, fn in METRICS:
                    if from_ref:
                        stats[key] = ref_stats[(sc, m)][key]
                        continue
                    mean = sum(fn(e) for e in cell) / len(cell)
                    stats[key] = (mean,) + two_stage(by_seed, fn, rng)
                    if v != a.reference and not from_ref and (sc, m) in ref:
                        base = {(e["seed"], e["map"]): e for e in ref[(sc, m)]}
                        diffs = [fn(e) - fn(base[(e["seed"], e["map"])]) for e in cell if (e["seed"], e["map"]) in base]
                        if diffs:
                            deltas[key] = (sum(diffs) / len(diffs),) + paired(diffs, rng)
                if v == a.reference:
                    ref_stats[(sc, m)] = stats
                table.append((sc, m, v, from_ref, len(cell), stats, deltas))
    # CSV
    with open(os.path.join(a.dir, "study.csv"), "w", newline="") as f:
        w = csv.writer(f)
        head = ["scenario", "method", "variant", "from_reference", "episodes"]
        for key, _, _ in METRICS:
            head += [key, key + "_lo", key + "_hi", "d_" + key, "d_" + key + "_lo", "d_" + key + "_hi"]
        w.writerow(head)
        for sc, m, v, fr, n, st, dl in table:
            row = [sc, m, v, int(fr), n]
            for key, _, _ in METRICS:
                row += [f"{x:.6g}" for x in st[key]] + ([f"{x:.6g}" for x in dl[key]] if key in dl else ["", "", ""])
            w.writerow(row)
    # Markdown
    lines = ["# No-pretraining study", "",
             "Made by `bash results/study/make.sh` then `python3 results/study/render.py`. Each variant changes the",
             f"parameters below against the reference `{a.reference}`; every cell is one deployment episode per (seed,",
             "map), 95 % CIs in brackets (two-stage bootstrap over seeds, then maps). Δ columns: the paired",
             "difference to the reference on the same worlds (same seed and map), with its 95 % CI; **bold** when",
             "the CI excludes 0. `=ref`: the variant cannot change that method, the reference's cell is shown.", "",
             "| variant | commit | params hash | parameters set |", "|---|---|---|---|"]
    for v in variants:
        r = runs[v]
        cmd = r.get("command", [])
        sets = [cmd[i + 1] for i, c in enumerate(cmd) if c == "--set" and i + 1 < len(cmd)]
        lines.append(f"| {v} | {str(r.get('git_commit', '?'))[:10]} | {r.get('params_hash', '?')} | {', '.join('`' + s + '`' for s in sets) or '(shipped params)'} |")
    lines.append("")

    def cell(st, key):
        mean, lo, hi = st[key]
        return f"{fmt(mean, key)} [{fmt(lo, key)}, {fmt(hi, key)}]"

    def delta(dl, key):
        if key not in dl:
            return ""
        d, lo, hi = dl[key]
        s = f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}]" if key not in ("return", "steps") else f"{d:+.0f} [{lo:+.0f}, {hi:+.0f}]"
        return f"**{s}**" if lo > 0 or hi < 0 else s

    for sc in scenarios:
        lines += [f"## {sc}", "",
                  "| method | variant | n | success | collision | battery | timeout | return | steps | Δ success | Δ collision | Δ return |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for t in (t for t in table if t[0] == sc):
            _, m, v, fr, n, st, dl = t
            name = v + (" =ref" if fr else "")
            lines.append(f"| {LABEL[m]} | {name} | {n} | " + " | ".join(cell(st, k) for k in ("success", "collision", "battery", "timeout", "return", "steps"))
                         + " | " + " | ".join(delta(dl, k) for k in ("success", "collision", "return")) + " |")
        lines.append("")
    lines += ["Plots (one per metric, every scenario, method and variant): " + ", ".join(f"`study_{k}.svg`" for k, _, _ in METRICS) + ".", ""]
    with open(os.path.join(a.dir, "study.md"), "w") as f:
        f.write("\n".join(lines))
    for key, title, _ in METRICS:
        rows = defaultdict(dict)
        for sc, m, v, fr, n, st, dl in table:
            rows[sc][(m, v)] = st[key]
        svg_plot(os.path.join(a.dir, f"study_{key}.svg"), title, rows, variants, METHOD_ORDER)
    print(f"wrote {a.dir}/study.md, study.csv and {len(METRICS)} plots ({len(table)} cells)")


if __name__ == "__main__":
    main()
