"""The coaching study's no-pretraining rows (results/coaching/nopretrain/<row>/summary.md, made by
`bash results/coaching/nopretrain.sh`) beside the paper's Table II rows as reproduced with the
shipped parameters (results/study/default/table2.md), then the same for the Table III (by
target speed) and Fig. 1 (multi-goal, by density) settings, in
results/coaching/nopretrain/nopretrain.md.

    python3 results/coaching/nopretrain.py
"""
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
ROWS = [  # (directory, what differs from the shipped parameters)
    ("sac-shield", "shipped (margin 0.1 m)"),
    ("advisor-only-margin0.3", "swept-disk margin 0.3 m"),
    ("hsac-margin0.3", "swept-disk margin 0.3 m"),
    ("sac-shield-margin0.3", "swept-disk margin 0.3 m"),
]


# The rows that exist by target speed and by density (`nopretrain.sh`): the directory stem and
# what the method is.
MARGIN_ROWS = [("advisor-only", "Advisor-only"), ("sac-shield", "SAC + collision shield")]


def table_rows(md: pathlib.Path):
    """The data rows of the one table in a summary file."""
    lines = [l for l in md.read_text().splitlines() if l.startswith("| ") and not l.startswith("| Method") and not l.startswith("|---")]
    if not lines:
        sys.exit(f"{md}: no table rows")
    return lines


def main():
    out = ["# No pretraining (Table II setting): the coaching study's rows", "",
           "Made by `python3 results/coaching/nopretrain.py` from `bash results/coaching/nopretrain.sh`. Moving target, ρ 0.2, v_tar 2, 5 seeds × 50 maps, each deployment a fresh learner learning online for one episode; cells as in Table II (mean ± std over seeds, 95 % bootstrap interval). The paper's rows are our reproduction with the shipped parameters (`results/study/default/table2.md`).", "",
           "| Method | parameters | Success | Collision | Battery depletion | Timeout | Steps to success | Return | Episodes (seeds) |",
           "|---|---|---|---|---|---|---|---|---|"]
    for line in table_rows(ROOT / "results/study/default/table2.md"):
        cells = line.split("|")
        out.append("|".join(cells[:2] + [" shipped (paper's methods) "] + cells[2:]))
    for d, what in ROWS:
        md = HERE / "nopretrain" / d / "summary.md"
        if not md.exists():
            print(f"{d}: not run yet", file=sys.stderr)
            continue
        for line in table_rows(md):
            cells = line.split("|")
            out.append("|".join(cells[:2] + [f" {what} "] + cells[2:]))
    # Table III (moving target by v_tar) and Fig. 1 (multi-goal by ρ): the study's rows, then ours.
    for title, ref, key, rows in [
        ("Table III setting: moving target, ρ 0.2, by target speed", "table3.md", "V_tar",
         [(v, f"{m}-margin0.3" + ("" if v == "2" else f"-v{v}"), label) for m, label in MARGIN_ROWS for v in ("1", "2", "3")]),
        ("Fig. 1 setting: multi-goal (K = 3 plus terminal), by obstacle density", "fig1.md", "ρ",
         [(r, f"mg-{m}-margin0.3-rho{r}", label) for m, label in MARGIN_ROWS for r in ("0.1", "0.2", "0.3")]),
    ]:
        out += ["", f"## {title}", "",
                f"The study's rows with the shipped parameters (`results/study/default/{ref}`), then the coaching study's at the 0.3 m swept-disk margin (rows of `nopretrain.sh`; 5 seeds × 50 maps).", "",
                f"| {key} | Method | parameters | Success | Collision | Battery depletion | Timeout | Steps to success | Return | Episodes (seeds) |",
                "|---|---|---|---|---|---|---|---|---|---|"]
        ours = {}
        for k, d, label in rows:
            md = HERE / "nopretrain" / d / "summary.md"
            if md.exists():
                for line in table_rows(md):
                    cells = line.split("|")
                    ours.setdefault(k, []).append("|".join(cells[:1] + [f" {k} "] + cells[1:2] + [" swept-disk margin 0.3 m "] + cells[2:]))
            else:
                print(f"{d}: not run yet", file=sys.stderr)
        ref_rows = [l for l in table_rows(ROOT / "results/study/default" / ref) if l.split("|")[2].strip() != "Method"]
        for k in sorted({l.split("|")[1].strip() for l in ref_rows} | set(ours)):
            for line in ref_rows:
                cells = line.split("|")
                if cells[1].strip() == k:
                    out.append("|".join(cells[:3] + [" shipped (paper's methods) "] + cells[3:]))
            out += ours.get(k, [])
    (HERE / "nopretrain" / "nopretrain.md").write_text("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    main()
