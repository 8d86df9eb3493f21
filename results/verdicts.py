#!/usr/bin/env python3
"""Per-claim verdicts for the paper's no-pretraining claims (Tables II-III, Fig. 1), from the
study's default variant at the paper's counts (results/study/default/runs.jsonl), and for its
limited-pretraining claims (Tables IV-V) from the paper-preset campaign (results/paper/runs.jsonl:
the frozen evaluations after 1000 and 2000 training episodes on the 200 test maps), written into
results/README.md between <!-- verdicts:begin --> and <!-- verdicts:end -->.

Each claim is a difference between two cells that flew the same worlds (same seed and map:
world_seed(seed, map) does not depend on the method, and a v_tar changes only the target's speed),
so the test is a bootstrap of the mean difference (2000 resamples, 95 % percentile interval; fixed
seed) at the level at which the worlds are shared. No pretraining: every (seed, map) pair is its own
world and its own fresh learner, so the pairs are resampled. Limited pretraining: a pair is
(training seed, test map), and both are shared — every seed is evaluated on the same test maps and
every map sees the same seed's network — so seeds and maps are resampled separately (crossed
bootstrap: each resample draws the seeds and the maps with replacement and averages the difference
over the drawn seed × map grid). A cell flown by one seed only (the advisor alone, which does not
train) is compared map by map with every seed of the other. The paper's difference is its table's value (or, for Fig. 1,
its stated direction). Verdict:
  holds        — the interval excludes 0 on the paper's side (", smaller than the paper's" when it
                 also lies below the paper's difference);
  fails        — the interval excludes 0 on the other side, or excludes the paper's difference
                 while containing 0 (no effect of the paper's size);
  cannot tell  — the interval contains both 0 and the paper's difference.

In the limited-pretraining tables both methods trained with the same seed's worlds and were
evaluated on the same test worlds.

    python3 results/verdicts.py [--runs results/study/default/runs.jsonl] [--paper-runs results/paper/runs.jsonl] [--readme results/README.md]
"""
import argparse
import json
import random
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "study"))
from render import RESAMPLES, paired  # noqa: E402  (the study's paired bootstrap, one implementation)
OUTCOME = {"success": "success", "collision": "collision", "battery": "battery_depleted", "timeout": "timeout"}


def crossed(d, rng):
    """95 % CI of the mean of d[(seed, map)] over a seed x map grid, seeds and maps resampled
    separately (the grid may have holes: each resample averages over the cells it holds)."""
    seeds = sorted({s for s, _ in d})
    maps = sorted({m for _, m in d})
    rows = [[d.get((s, m)) for m in maps] for s in seeds]
    stats = []
    for _ in range(RESAMPLES):
        wm = [0] * len(maps)
        for k in rng.choices(range(len(maps)), k=len(maps)):
            wm[k] += 1
        tot = n = 0.0
        for row in rng.choices(rows, k=len(rows)):
            for w, x in zip(wm, row):
                if w and x is not None:
                    tot += w * x
                    n += w
        if n:
            stats.append(tot / n)
    stats.sort()
    k = len(stats)
    return stats[int(0.025 * k)], stats[int(0.975 * k) - 1]


def metric(e, m):
    if m == "return":
        return e["return"]
    if m == "stopped":  # failures that are not collisions: battery depletion or timeout
        return float(e["outcome"] in ("battery_depleted", "timeout"))
    return float(e["outcome"] == OUTCOME[m])


def cell_key(e):
    return (e["task"], e["density"], e["target_speed_mps"] if e["task"] == "moving-target" else None, e["method"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default="results/study/default/runs.jsonl")
    ap.add_argument("--paper-runs", default="results/paper/runs.jsonl")
    ap.add_argument("--readme", default="results/README.md")
    a = ap.parse_args()
    cells = defaultdict(dict)
    for line in open(a.runs):
        if line.strip():
            r = json.loads(line)
            if r.get("kind") == "deploy":
                e = r["episode"]
                cells[cell_key(e)][(e["seed"], e["map"])] = e
    if Path(a.paper_runs).exists():
        for line in open(a.paper_runs):
            if line.strip():
                r = json.loads(line)
                if r.get("kind") == "train" and r.get("group", "").startswith("limited-"):
                    for ev in r["evaluations"]:
                        for e in ev["episodes"]:
                            cells[("limited", e["task"], ev["after_episodes"], e["method"])][(r["seed"], e["map"])] = e
    rng = random.Random(20261216)

    def test(x, y, m, paper_diff, sign):
        """x − y for metric m; sign = +1 when the paper has x above y."""
        cx, cy = cells.get(x), cells.get(y)
        if not cx or not cy:
            return None
        if x[0] == "limited":
            # A cell of one seed (the advisor alone) is the same policy under every seed.
            one = lambda c: {k[1]: v for k, v in c.items()} if len({k[0] for k in c}) == 1 else None
            ox, oy = one(cx), one(cy)
            keys = set(cx) | set(cy)
            get = lambda c, o, k: o.get(k[1]) if o is not None else c.get(k)
            d = {k: metric(a, m) - metric(b, m) for k in keys if (a := get(cx, ox, k)) is not None and (b := get(cy, oy, k)) is not None}
            if not d:
                return None
            n = len(d)
            lo, hi = crossed(d, rng)
            mean = sum(d.values()) / n
        else:
            pairs = sorted(set(cx) & set(cy))
            if not pairs:
                return None
            d = [metric(cx[p], m) - metric(cy[p], m) for p in pairs]
            n = len(d)
            lo, hi = paired(d, rng)
            mean = sum(d) / n
        lo_s, hi_s = (lo, hi) if sign > 0 else (-hi, -lo)  # in the paper's direction
        pd = abs(paper_diff) if paper_diff is not None else None
        if lo_s > 0 and pd is not None and hi_s < pd:
            v = "holds in direction, smaller than the paper's"
        elif lo_s > 0:
            v = "holds"
        elif hi_s < 0:
            v = "fails (reversed)"
        elif pd is not None and hi_s < pd:
            v = "fails (no effect of the paper's size)"
        else:
            v = "cannot tell"
        return mean, lo, hi, n, v

    mt = lambda v, m: ("moving-target", 0.2, v, m)
    mg = lambda rho, m: ("multi-goal", rho, None, m)
    claims = []
    # Table II (ρ 0.2, v_tar 2): success, collision.
    claims += [
        ("Table II", "HSAC succeeds more than SAC", mt(2.0, "hsac"), mt(2.0, "sac"), "success", 0.29 - 0.15, +1),
        ("Table II", "HSAC collides less than SAC", mt(2.0, "hsac"), mt(2.0, "sac"), "collision", 0.49 - 0.69, -1),
        ("Table II", "HSAC succeeds more than the advisor alone", mt(2.0, "hsac"), mt(2.0, "advisor-only"), "success", 0.29 - 0.20, +1),
        ("Table II", "HSAC collides less than the advisor alone", mt(2.0, "hsac"), mt(2.0, "advisor-only"), "collision", 0.49 - 0.56, -1),
        ("Table II", "HSAC has a higher return than SAC", mt(2.0, "hsac"), mt(2.0, "sac"), "return", -35 - -120, +1),
        ("Table II", "MA-ER: HSAC succeeds more than HSAC (No MA-ER)", mt(2.0, "hsac"), mt(2.0, "hsac-no-maer"), "success", 0.29 - 0.24, +1),
        ("Table II", "MA-ER: HSAC collides less than HSAC (No MA-ER)", mt(2.0, "hsac"), mt(2.0, "hsac-no-maer"), "collision", 0.49 - 0.55, -1),
    ]
    paper3 = {1.0: ((0.24, 0.56), (0.42, 0.36)), 2.0: ((0.15, 0.69), (0.30, 0.48)), 3.0: ((0.06, 0.82), (0.15, 0.63))}
    for v, ((ss, sc), (hs, hc)) in paper3.items():
        claims += [
            ("Table III", f"v_tar {v:g}: HSAC succeeds more than SAC", mt(v, "hsac"), mt(v, "sac"), "success", hs - ss, +1),
            ("Table III", f"v_tar {v:g}: HSAC collides less than SAC", mt(v, "hsac"), mt(v, "sac"), "collision", hc - sc, -1),
        ]
    claims += [
        ("Table III", "HSAC's success falls with target speed (v_tar 1 above 3)", mt(1.0, "hsac"), mt(3.0, "hsac"), "success", 0.42 - 0.15, +1),
        ("Table III", "SAC's success falls with target speed (v_tar 1 above 3)", mt(1.0, "sac"), mt(3.0, "sac"), "success", 0.24 - 0.06, +1),
    ]
    for rho in (0.1, 0.2, 0.3):
        for h, b in (("hdqn", "dqn"), ("hsac", "sac")):
            H, B = h.upper(), b.upper()
            claims += [
                ("Fig. 1", f"ρ {rho}: {H} collides less than {B}", mg(rho, h), mg(rho, b), "collision", None, -1),
                ("Fig. 1", f"ρ {rho}: {H} has a higher return than {B}", mg(rho, h), mg(rho, b), "return", None, +1),
                ("Fig. 1", f"ρ {rho}: {H}'s failures shift to battery/timeout", mg(rho, h), mg(rho, b), "stopped", None, +1),
            ]
        # A product target (the paper's Fig. 1 has no advisor-only line): the
        # advised continuous learner no less safe than the (continuous) advisor alone.
        claims.append(("Fig. 1", f"ρ {rho}: HSAC collides less than the advisor alone", mg(rho, "hsac"), mg(rho, "advisor-only"), "collision", None, -1))
    lim = lambda task, n, m: ("limited", task, n, m)
    paper45 = {
        ("Table IV", "multi-goal", "hdqn", "dqn"): {1000: ((0.62, 0.28), (0.74, 0.18)), 2000: ((0.78, 0.16), (0.87, 0.10))},
        ("Table V", "moving-target", "hsac", "sac"): {1000: ((0.58, 0.30), (0.70, 0.20)), 2000: ((0.72, 0.18), (0.82, 0.11))},
    }
    for (src, task, h, b), by_n in paper45.items():
        H, B = h.upper(), b.upper()
        for n, ((bs, bc), (hs, hc)) in by_n.items():
            claims += [
                (src, f"{n} episodes: {H} succeeds more than {B}", lim(task, n, h), lim(task, n, b), "success", hs - bs, +1),
                (src, f"{n} episodes: {H} collides less than {B}", lim(task, n, h), lim(task, n, b), "collision", hc - bc, -1),
            ]
        (_, _), (hs1, _) = by_n[1000]
        (_, _), (hs2, _) = by_n[2000]
        claims.append((src, f"{H} succeeds more after 2000 episodes than after 1000", lim(task, 2000, h), lim(task, 1000, h), "success", hs2 - hs1, +1))
        # Not a claim of the paper (its Tables IV-V have no advisor-only row) but the question
        # coaching must answer: does the coached learner beat its coach?
        for n in (1000, 2000):
            claims.append((src, f"{n} episodes: {H} succeeds more than the advisor alone", lim(task, n, h), lim(task, n, "advisor-only"), "success", None, +1))
    out = ["| claim | source | difference (ours) [95 % CI] | paper | pairs | verdict |", "|---|---|---|---|---|---|"]
    for src, text, x, y, m, pd, sign in claims:
        r = test(x, y, m, pd, sign)
        paper = "direction only" if pd is None else (f"{pd:+.0f}" if m == "return" else f"{pd:+.2f}")
        if r is None:
            out.append(f"| {text} | {src} | (not run yet) | {paper} | 0 | – |")
            continue
        mean, lo, hi, n, v = r
        f = (lambda z: f"{z:+.0f}") if m == "return" else (lambda z: f"{z:+.2f}")
        out.append(f"| {text} | {src} | {m}: {f(mean)} [{f(lo)}, {f(hi)}] | {paper} | {n} | **{v}** |")
    block = "\n".join(out) + "\n"
    readme = Path(a.readme)
    text = readme.read_text()
    begin, end = "<!-- verdicts:begin -->\n", "<!-- verdicts:end -->"
    if begin in text and end in text:
        i, j = text.index(begin) + len(begin), text.index(end)
        readme.write_text(text[:i] + "\n" + block + "\n" + text[j:])
    print(block)


if __name__ == "__main__":
    main()
