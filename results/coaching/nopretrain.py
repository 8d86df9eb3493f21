"""The coaching study's no-pretraining rows (results/coaching/nopretrain/<row>/summary.md, made by
`bash results/coaching/nopretrain.sh`) beside the paper's Table II rows as reproduced with the
shipped parameters (results/study/default/table2.md), in results/coaching/nopretrain/nopretrain.md.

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
    (HERE / "nopretrain" / "nopretrain.md").write_text("\n".join(out) + "\n")
    print("\n".join(out))


if __name__ == "__main__":
    main()
