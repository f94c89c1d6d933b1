"""Assemble docs/results.md: our Table 1 beside the paper's, from a report folder.

    clutter-report store.path=results/paper report.out=results/paper/report
    python docs/make_results.py results/paper/report docs/results.md docs/discussion.md

The numbers come from the report's CSV files; the figures are copied next to the output.
The discussion (prose, written by people) is read from a separate Markdown file.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pandas as pd

# The paper's Table 1 (Killpack, Kapusta, Kemp 2016): (objects, threshold) -> values for
# (dynamic, quasistatic): success [%], p99 [N], p99.9 [N], max [N], mean time [s].
PAPER = {
    (20, 25.0): ((74.6, 28.3, 32.3, 38.2, 10.9), (72.3, 27.6, 36.1, 74.6, 22.3)),
    (80, 25.0): ((24.6, 28.5, 34.1, 39.5, 14.2), (23.3, 27.8, 39.8, 196.4, 21.1)),
    (20, 5.0): ((80.9, 6.5, 9.9, 21.0, 12.8), (77.3, 7.9, 21.2, 68.2, 22.3)),
    (80, 5.0): ((30.1, 7.1, 10.6, 22.6, 14.6), (28.3, 8.6, 22.0, 122.1, 21.1)),
}
ROWS = ["Success rate [%]", "99th percentile force [N]", "99.9th percentile force [N]",
        "Maximum force [N]", "Avg. time to complete [s] (shared successes)"]
FIGURES = ["fig12_exceedance.png", "success_rate.png", "time_to_complete.png",
           "prediction_accuracy.png"]


def side_by_side(t1: pd.DataFrame) -> str:
    out = ["| setting / statistic | dynamic MPC (ours) | dynamic MPC (paper) | "
           "quasistatic MPC (ours) | quasistatic MPC (paper) |",
           "| --- | --- | --- | --- | --- |"]
    for (n, thr), paper in PAPER.items():
        cell = {c: r for c, r in t1[(t1.n_objects == n) & (t1.f_threshold == thr)]
                .set_index("controller").iterrows()}
        d, q = cell.get("dynamic_mpc"), cell.get("quasistatic_mpc")
        out.append(f"| **{n} objects, {thr:g} N** (trials: {int(d.n_valid)} / "
                   f"{int(q.n_valid)}; shared successes: {int(d.n_matched)}) | | | | |")

        def ours(r: pd.Series) -> list[str]:
            return [f"{100 * r.success_rate:.1f}", f"{r.force_p99:.1f}", f"{r.force_p99_9:.1f}",
                    f"{r.force_max:.1f}", f"{r.time_mean:.1f}"]

        for i, name in enumerate(ROWS):
            out.append(f"| {name} | {ours(d)[i]} | {paper[0][i]} | {ours(q)[i]} | {paper[1][i]} |")
    return "\n".join(out)


def main(report: str, dest: str, discussion: str) -> None:
    rep, out = Path(report), Path(dest)
    figs = out.parent / "results"
    figs.mkdir(parents=True, exist_ok=True)
    t1 = pd.read_csv(rep / "table1.csv")
    text = [
        "# Reproduction of the paper's simulation study (§6, Table 1, Fig. 12, §5)", "",
        "Produced by:", "", "```bash",
        "clutter-campaign +preset=paper campaign.n_trials=N   # grown N = 25, 50, 100, ...",
        "python -m campaign.prediction --out results/prediction --every 10",
        "cp results/prediction/prediction/*.parquet results/paper/prediction/",
        "clutter-report store.path=results/paper report.out=results/paper/report",
        f"python docs/make_results.py {report} {dest} {discussion}", "```", "",
        "## Table 1, ours beside the paper's", "", side_by_side(t1), "",
        "Ours: the report's `table1.md` (with 95 % intervals) is reproduced in full below.", "",
        "## Significance of the success rates (two-proportion z-test)", "",
        (rep / "significance.md").read_text(), "",
        "## Speed-ups on matched trials", "", (rep / "speedup.md").read_text(), "",
        "## Figures", "",
    ]
    for f in FIGURES:
        if (rep / f).exists():
            shutil.copy(rep / f, figs / f)
            text += [f"![{f}](results/{f})", ""]
    text += ["## Full Table 1 with intervals", "", (rep / "table1.md").read_text(), "",
             Path(discussion).read_text()]
    out.write_text("\n".join(text))


if __name__ == "__main__":
    main(*sys.argv[1:4])
