"""Writes the tables of results/README.md — ours beside the paper's — between the markers
<!-- compare:begin --> and <!-- compare:end -->: Tables II–III and Fig. 1 (no pretraining) from
`--deploy` (default results/study/default: the paper's counts), Tables IV–V from `--limited`
(default results/paper: the paper's budgets) where that campaign has the table, else from
`--train`, and Table VI from `--train` (default results/quick). The paper's numbers (its Tables II–VI, Ramezani & Voos) are below,
typed in once. Our cells: mean ± std over seeds, then the 95 % bootstrap interval where the CSV
has one.

usage: python3 results/compare.py [--deploy DIR] [--limited DIR] [--train DIR] [--readme results/README.md]
"""
import argparse
import csv
from pathlib import Path

# (row key..., method) -> (success, collision) as printed in the paper.
PAPER = {
    "table2": {("SAC",): (0.15, 0.69), ("HSAC",): (0.29, 0.49), ("Advisor-only",): (0.20, 0.56), ("HSAC (No MA-ER)",): (0.24, 0.55)},
    "table3": {
        ("1", "SAC"): (0.24, 0.56), ("1", "HSAC"): (0.42, 0.36),
        ("2", "SAC"): (0.15, 0.69), ("2", "HSAC"): (0.30, 0.48),
        ("3", "SAC"): (0.06, 0.82), ("3", "HSAC"): (0.15, 0.63),
    },
    "table4": {("1", "DQN"): (0.62, 0.28), ("1", "HDQN"): (0.74, 0.18), ("2", "DQN"): (0.78, 0.16), ("2", "HDQN"): (0.87, 0.10)},
    "table5": {("1", "SAC"): (0.58, 0.30), ("1", "HSAC"): (0.70, 0.20), ("2", "SAC"): (0.72, 0.18), ("2", "HSAC"): (0.82, 0.11)},
    "table6": {
        ("multi-goal", "DQN"): (0.20, 0.46), ("multi-goal", "HDQN"): (0.32, 0.31),
        ("multi-goal", "SAC"): (0.25, 0.40), ("multi-goal", "HSAC"): (0.39, 0.26),
        ("moving target", "SAC"): (0.44, 0.31), ("moving target", "HSAC"): (0.61, 0.18),
        ("moving target", "HSAC (No MA-ER)"): (0.55, 0.21),
    },
}
PAPER_BUDGET = {"1": 1000, "2": 2000}


def rows(d, name):
    with open(Path(d) / f"{name}.csv", newline="") as f:
        return list(csv.DictReader(f))


def pm(r, k):
    s = f"{float(r[k + '_mean']):.2f} ± {float(r[k + '_std']):.2f}"
    if r.get(k + "_ci_lo") not in (None, "", "NaN"):
        s += f" [{float(r[k + '_ci_lo']):.2f}, {float(r[k + '_ci_hi']):.2f}]"
    return s


def n(r):
    return f"{r['episodes']} ({r['seeds']})"


def paper(table, key):
    v = PAPER[table].get(key)
    return (f"{v[0]:.2f}", f"{v[1]:.2f}") if v else ("–", "–")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--deploy", default="results/study/default")
    ap.add_argument("--limited", default="results/paper")
    ap.add_argument("--train", default="results/quick")
    ap.add_argument("--readme", default="results/README.md")
    args = ap.parse_args()
    d, t = args.deploy, args.train
    readme = Path(args.readme)
    out = []
    w = out.append
    w(f"### Table II — moving target, no pretraining, ρ = 0.2, v_tar = 2 (ours: `{d}`)\n")
    w("| Method | Success | paper | Collision | paper | episodes (seeds) |")
    w("|---|---|---|---|---|---|")
    for r in rows(d, "table2"):
        ps, pc = paper("table2", (r["Method"],))
        w(f"| {r['Method']} | {pm(r, 'success')} | {ps} | {pm(r, 'collision')} | {pc} | {n(r)} |")
    w(f"\n### Table III — moving target, no pretraining, ρ = 0.2, by v_tar (ours: `{d}`)\n")
    w("| V_tar | Method | Success | paper | Collision | paper | episodes (seeds) |")
    w("|---|---|---|---|---|---|---|")
    for r in rows(d, "table3"):
        ps, pc = paper("table3", (r["V_tar"], r["Method"]))
        w(f"| {r['V_tar']} | {r['Method']} | {pm(r, 'success')} | {ps} | {pm(r, 'collision')} | {pc} | {n(r)} |")
    w(f"\n### Fig. 1 — multi-goal, no pretraining (the paper plots it without numbers; ours: `{d}`)\n")
    w("| ρ | Method | Success | Collision | Battery | Timeout | episodes (seeds) |")
    w("|---|---|---|---|---|---|---|")
    for r in rows(d, "fig1"):
        w(f"| {r['ρ']} | {r['Method']} | {pm(r, 'success')} | {pm(r, 'collision')} | {pm(r, 'battery_depletion')} | {pm(r, 'timeout')} | {n(r)} |")
    for name, title in (("table4", "Table IV — multi-goal, limited pretraining, ρ = 0.2"), ("table5", "Table V — moving target, limited pretraining, ρ = 0.2, v_tar = 2")):
        src = args.limited if (Path(args.limited) / f"{name}.csv").exists() else t
        w(f"\n### {title} (ours: `{src}`)\n")
        w("| Episodes (ours / paper) | Method | Success | paper | Collision | paper | episodes (seeds) |")
        w("|---|---|---|---|---|---|---|")
        budgets = sorted({int(r["Training episodes"]) for r in rows(src, name)})
        for r in rows(src, name):
            rank = str(budgets.index(int(r["Training episodes"])) + 1)
            ps, pc = paper(name, (rank, r["Method"]))
            w(f"| {r['Training episodes']} / {PAPER_BUDGET[rank]} | {r['Method']} | {pm(r, 'success')} | {ps} | {pm(r, 'collision')} | {pc} | {n(r)} |")
    w(f"\n### Table VI — after training (ours 60 episodes, paper 5000), shifted test (ρ 0.3; K 3 + terminal / v_tar 3; ours: `{t}`)\n")
    w("| Task | Method | Success | paper | Collision | paper | Timeout |")
    w("|---|---|---|---|---|---|---|")
    for r in rows(t, "table6"):
        task = "multi-goal" if r["Task"].startswith("multi-goal") else "moving target"
        ps, pc = paper("table6", (task, r["Method"]))
        w(f"| {task} | {r['Method']} | {pm(r, 'success')} | {ps} | {pm(r, 'collision')} | {pc} | {pm(r, 'timeout')} |")
    block = "\n".join(out) + "\n"
    text = readme.read_text()
    begin, end = "<!-- compare:begin -->\n", "<!-- compare:end -->"
    a, b = text.index(begin) + len(begin), text.index(end)
    readme.write_text(text[:a] + "\n" + block + "\n" + text[b:])


if __name__ == "__main__":
    main()
