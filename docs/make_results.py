"""Assemble docs/results.md: our Table 1 beside the paper's, from a report folder.

    clutter-report store.path=results/paper report.out=results/paper/report
    python docs/make_results.py results/paper/report docs/results.md docs/results_discussion.md \
        results/paper

The numbers come from the report's CSV files and, for the outcome counts and the
layout-clustered intervals, from the dataset itself (pandas); the figures are copied next to
the output. The discussion (prose, written by people) is read from a separate Markdown file.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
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
           "prediction_accuracy.png", "feasibility_density.png"]


OUTCOMES = ["success", "force_limit", "stuck", "timeout", "error"]


def cluster_interval(trials: pd.DataFrame, n_resamples: int = 4000, seed: int = 0
                     ) -> tuple[float, float]:
    """95 % bootstrap interval of a success rate, resampling whole layouts.

    With grid goals eight trials share a layout and their outcomes are correlated, so the
    Wilson interval (independent trials) is too narrow; resampling layouts is not.
    """
    by_layout = trials.groupby("layout_seed")["success"].agg(["sum", "count"]).to_numpy()
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, len(by_layout), size=(n_resamples, len(by_layout)))
    rates = by_layout[pick, 0].sum(axis=1) / by_layout[pick, 1].sum(axis=1)
    lo, hi = np.quantile(rates, [0.025, 0.975])
    return float(lo), float(hi)


def side_by_side(t1: pd.DataFrame, trials: pd.DataFrame | None) -> str:
    """Our Table 1 (value [95 % interval]) beside the paper's, and whether the paper's value
    lies inside our interval."""
    out = ["| setting / statistic | dynamic MPC (ours) | paper | inside? | "
           "quasistatic MPC (ours) | paper | inside? |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for (n, thr), paper in PAPER.items():
        cell = {c: r for c, r in t1[(t1.n_objects == n) & (t1.f_threshold == thr)]
                .set_index("controller").iterrows()}
        d, q = cell.get("dynamic_mpc"), cell.get("quasistatic_mpc")
        if d is None or q is None:
            continue
        out.append(f"| **{n} objects, {thr:g} N** (trials: {int(d.n_valid)} / "
                   f"{int(q.n_valid)}; shared successes: {int(d.n_matched)}) | | | | | | |")

        def ours(r: pd.Series, controller: str, n: int = n, thr: float = thr
                 ) -> list[tuple[float, float, float, float]]:
            """(value, low, high, scale) per row; NaN bounds where there is no interval."""
            lo, hi = r.success_ci_low, r.success_ci_high
            if trials is not None:  # layouts, not trials, are the independent units
                sub = trials[(trials.n_objects == n) & (trials.f_threshold == thr)
                             & (trials.controller == controller) & (trials.outcome != "error")]
                c_lo, c_hi = cluster_interval(sub)
                lo, hi = min(lo, c_lo), max(hi, c_hi)
            nan = float("nan")
            return [(r.success_rate, lo, hi, 100.0),
                    (r.force_p99, r.force_p99_ci_low, r.force_p99_ci_high, 1.0),
                    (r.force_p99_9, r.force_p99_9_ci_low, r.force_p99_9_ci_high, 1.0),
                    (r.force_max, nan, nan, 1.0),
                    (r.time_mean, r.time_ci_low, r.time_ci_high, 1.0)]

        def fmt(v: tuple[float, float, float, float], ref: float) -> tuple[str, str]:
            x, lo, hi, k = v
            if np.isnan(x):
                return "n/a", ""
            if np.isnan(lo):
                return f"{k * x:.1f}", "—"
            inside = "yes" if k * lo - 0.05 <= ref <= k * hi + 0.05 else "no"
            return f"{k * x:.1f} [{k * lo:.1f}, {k * hi:.1f}]", inside

        od, oq = ours(d, "dynamic_mpc"), ours(q, "quasistatic_mpc")
        for i, name in enumerate(ROWS):
            dv, din = fmt(od[i], paper[0][i])
            qv, qin = fmt(oq[i], paper[1][i])
            out.append(f"| {name} | {dv} | {paper[0][i]} | {din} | {qv} | {paper[1][i]} | "
                       f"{qin} |")
    return "\n".join(out)


def outcome_table(trials: pd.DataFrame) -> str:
    """How the trials of each cell ended, counts and shares."""
    out = ["| setting | controller | trials | " + " | ".join(OUTCOMES) + " |",
           "| --- | --- | --- | " + " | ".join("---" for _ in OUTCOMES) + " |"]
    for (n, thr, c), g in trials.groupby(["n_objects", "f_threshold", "controller"]):
        counts = g["outcome"].value_counts()
        cells = [f"{int(counts.get(o, 0))} ({100 * counts.get(o, 0) / len(g):.1f} %)"
                 for o in OUTCOMES]
        out.append(f"| {n} objects, {thr:g} N | {c} | {len(g)} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(report: str, dest: str, discussion: str, store: str | None = None) -> None:
    rep, out = Path(report), Path(dest)
    figs = out.parent / "results"
    figs.mkdir(parents=True, exist_ok=True)
    t1 = pd.read_csv(rep / "table1.csv")
    trials = None
    if store is not None:
        trials = pd.read_parquet(Path(store) / "trials",
                                 columns=["n_objects", "f_threshold", "controller", "outcome",
                                          "success", "layout_seed", "testbed_revision"])
        revisions = sorted(trials["testbed_revision"].unique())
        if len(revisions) != 1:
            raise SystemExit(f"{store}: testbed revisions {revisions}; report one at a time")
    text = [
        "# Reproduction of the paper's simulation study (§6, Table 1, Fig. 12, §5)", "",
        "Produced by:", "", "```bash",
        "# the paper's eight cells, 400 matched trials each (two processes shared the cells;",
        "# the quasistatic 20-object 25 N cell was cut to a finished step of 200 trials):",
        "clutter-campaign +preset=paper campaign.n_trials=400 store.path=results/paper",
        "clutter-campaign +preset=paper campaign.n_trials=400 controller=quasistatic_mpc \\",
        "    world.n_objects=80 store.path=results/paper",
        "clutter-campaign +preset=paper campaign.n_trials=200 controller=quasistatic_mpc \\",
        "    world.n_objects=20 task.f_threshold=25 store.path=results/paper",
        "# the lab's quasistatic loop on one setting (run as the four-cell sweep and stopped",
        "# after its first cell; a store view without it keeps Table 1's shared successes",
        "# over the two MPCs):",
        "clutter-campaign +preset=paper campaign.n_trials=104 controller=quasistatic_mpc_paper \\",
        "    world.n_objects=20 task.f_threshold=5 store.path=results/paper",
        "clutter-prediction --store results/paper --every 10",
        "clutter-feasibility --store results/paper",
        f"clutter-report store.path=<the store without quasistatic_mpc_paper> report.out={report}",
        f"python docs/make_results.py {report} {dest} {discussion} {store or ''}".rstrip(),
        "```", "",
        "Every figure on this page was measured on **testbed revision "
        f"{int(trials['testbed_revision'].iloc[0]) if trials is not None else '?'}** "
        "(every obstacle present; `worlds/revision.py`), under the original campaign's rules "
        "(`+preset=paper`: 1.5 cm success, 50 N force failure, stuck rule, 8 grid goals per "
        "layout, no goal clearance, contact damping 1 N·s/m; docs/campaign_rules.md).", "",
        "## Table 1, ours beside the paper's", "", side_by_side(t1, trials), "",
        "Our values with 95 % intervals: Wilson for success rates widened to the "
        "layout-clustered bootstrap where that is wider (eight trials share a layout), "
        "percentile bootstrap over trials for force percentiles and mean times; the maximum "
        "has none. *inside?*: whether the paper's value lies in our interval (to the shown "
        "precision).", "",
        *(["## How the trials ended", "", outcome_table(trials), ""] if trials is not None
          else []),
        *(["## Which failures were avoidable (feasibility reference)", "",
           "`clutter-feasibility --store results/paper`: for every trial, whether a "
           "collision-free path exists from the start pose to the goal region among the "
           "fixed obstacles (worlds/feasibility.py; a lower bound on the feasible share).", "",
           (rep / "feasibility.md").read_text(), ""]
          if (rep / "feasibility.md").exists() else []),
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
    main(*sys.argv[1:5])
