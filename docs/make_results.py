"""Assemble docs/results.md: our Table 1 beside the paper's, from two report folders.

    clutter-report store.path=results/paper report.out=results/paper/report \
        report.only=[dynamic_mpc,quasistatic_mpc_paper]
    clutter-report store.path=results/paper report.out=results/paper/report_single_step \
        report.only=[dynamic_mpc,quasistatic_mpc]
    python docs/make_results.py --store results/paper --report results/paper/report \
        --single-step results/paper/report_single_step

The numbers come from the reports' CSV files and, for the outcome counts and the
layout-clustered intervals, from the dataset itself (pandas); the figures are copied next to
the output. The discussion (prose, written by people) is read from a separate Markdown file.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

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
# The lab's "estimated optimal": problems of 1 200 its planner (OpenRAVE, movable obstacles
# ignored) solved at 10-100 fixed obstacles, each layout also holding as many movable ones
# (DYN:sandbox_marc_darpa_m3/scripts/compare_delta_t.py:768; docs/campaign_rules.md).
LAB_PLANNER = {10: 1183, 20: 1133, 40: 983, 60: 783, 80: 555, 100: 446}
BASELINE = "quasistatic_mpc_paper"
# How the store's §5 prediction table was made: by the experiment's previous version, which
# wrote its own folder; its successor is
# `clutter-prediction store.path=results/paper prediction.every=10`.
PREDICTION_COMMAND = ("python -m campaign.prediction --out results/prediction --every 10 && "
                      "cp results/prediction/prediction/*.parquet results/paper/prediction/"
                      "  # previous version; now: clutter-prediction store.path=results/paper")


#: The tuning runs and the held-out comparison (the discussion's "Tuning" section).
TUNING_COMMANDS = [
    "# the tuning runs and the held-out comparison of the tuned controllers (section "
    "\"Tuning\"):",
    "clutter-tune tune.name=dual150 anneal.maxfun=154",
    "clutter-tune tune.name=orig150 anneal.method=original anneal.cycles=15 anneal.moves=10",
    "clutter-tune tune.name=orig150 anneal.method=original anneal.cycles=15 anneal.moves=10 \\",
    "    output.tuned_name=dynamic_mpc_tuned_original   # the same run (replayed), renamed config",
    "clutter-campaign +preset=paper campaign.n_trials=104 campaign.name=heldout "
    "store.path=results/heldout",
    "clutter-campaign --config-dir=results/tune/orig150/conf +preset=paper "
    "campaign.n_trials=104 \\",
    "    campaign.name=heldout store.path=results/heldout \\",
    "    hydra.sweeper.params.controller=dynamic_mpc_tuned_original   # likewise dual150's "
    "dynamic_mpc_tuned",
    "clutter-report store.path=results/heldout report.out=results/heldout/report_tuned \\",
    "    report.only=[dynamic_mpc,dynamic_mpc_tuned_original,dynamic_mpc_tuned,"
    "quasistatic_mpc_paper]",
    "# the paper's campaign at 1 200 trials per cell (section \"Table 1 at the paper's 1 200 "
    "trials per cell\"; its report is written at the end):",
    "clutter-campaign +preset=paper store.path=results/paper1200",
]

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


def side_by_side(t1: pd.DataFrame, trials: pd.DataFrame | None, baseline: str,
                 label: str) -> str:
    """Our Table 1 (value [95 % interval]) beside the paper's, and whether the paper's value
    lies inside our interval; ``baseline`` is our controller in the paper's quasistatic
    column."""
    out = ["| setting / statistic | dynamic MPC (ours) | paper | inside? | "
           f"{label} (ours) | paper's quasistatic MPC | inside? |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for (n, thr), paper in PAPER.items():
        cell = {c: r for c, r in t1[(t1.n_objects == n) & (t1.f_threshold == thr)]
                .set_index("controller").iterrows()}
        d, q = cell.get("dynamic_mpc"), cell.get(baseline)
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

        od, oq = ours(d, "dynamic_mpc"), ours(q, baseline)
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


def speedup_table(speedups: pd.DataFrame, baseline: str) -> str:
    """Dynamic MPC's speed-up over ``baseline`` on shared successes, beside the paper's
    (its Table 1 times: quasistatic ÷ dynamic)."""
    out = ["| setting | shared successes | dynamic MPC [s] | baseline [s] | speed-up [95 % CI] | "
           "Wilcoxon p | paper: dynamic / quasistatic [s] | paper's speed-up |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    sub = speedups[(speedups.controller_a == "dynamic_mpc") & (speedups.controller_b == baseline)]
    for (n, thr), paper in PAPER.items():
        r = sub[(sub.n_objects == n) & (sub.f_threshold == thr)]
        if r.empty:
            continue
        r = r.iloc[0]
        p_txt = "<1e-6" if r.wilcoxon_p < 1e-6 else f"{r.wilcoxon_p:.2g}"
        out.append(f"| {n} objects, {thr:g} N | {int(r.n_matched)} | {r.time_a:.1f} | "
                   f"{r.time_b:.1f} | {r.speedup:.2f} [{r.speedup_ci_low:.2f}, "
                   f"{r.speedup_ci_high:.2f}] | {p_txt} | {paper[0][4]} / {paper[1][4]} | "
                   f"{paper[1][4] / paper[0][4]:.2f} |")
    return "\n".join(out)


def density_table(feas: pd.DataFrame, t1: pd.DataFrame) -> str:
    """Feasible share and success rates against clutter density, beside the lab's planner."""
    f = feas.merge(t1[["setting", "controller", "n_objects", "f_threshold"]],
                   on=["setting", "controller"])
    out = ["| fixed obstacles | feasible share, ours [95 % CI] (problems) | lab's planner | "
           "threshold | controller | success rate | success on feasible [95 % CI] |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for (n, thr, c), r in f.sort_values(["n_objects", "f_threshold", "controller"]).groupby(
            ["n_objects", "f_threshold", "controller"]):
        r = r.iloc[0]
        lab = LAB_PLANNER.get(int(n))
        lab_txt = f"{100 * lab / 1200:.1f} % ({lab}/1200)" if lab else "—"
        out.append(
            f"| {n} | {100 * r.feasible_share:.1f} % [{100 * r.feasible_ci_low:.1f}, "
            f"{100 * r.feasible_ci_high:.1f}] ({int(r.n_feasible)}/{int(r.n_known)}) | "
            f"{lab_txt} | {thr:g} N | {c} | {100 * r.success_rate:.1f} % | "
            f"{100 * r.success_feasible:.1f} % [{100 * r.success_feasible_ci_low:.1f}, "
            f"{100 * r.success_feasible_ci_high:.1f}] |")
    return "\n".join(out)


def density_figure(feas: pd.DataFrame, t1: pd.DataFrame, path: Path) -> None:
    """Success rate against fixed obstacles at 5 N, our feasible share and the lab's
    planner's, in the manner of the lab's compare_vary_clutter plots."""
    f = feas.merge(t1[["setting", "controller", "n_objects", "f_threshold"]],
                   on=["setting", "controller"])
    f = f[f.f_threshold == 5.0]
    share = f.groupby("n_objects")[["feasible_share", "feasible_ci_low",
                                    "feasible_ci_high"]].first()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.fill_between(share.index, 100 * share.feasible_ci_low, 100 * share.feasible_ci_high,
                    color="0.85")
    ax.plot(share.index, 100 * share.feasible_share, "k--o", ms=4,
            label="feasible, ours (joint-grid search)")
    lab = sorted(LAB_PLANNER.items())
    ax.plot([n for n, _ in lab], [100 * k / 1200 for _, k in lab], "r-s", ms=4, mew=0,
            label="lab's planner (\"estimated optimal\")")
    for c, style in (("dynamic_mpc", "C0-o"), (BASELINE, "C1^"), ("quasistatic_mpc", "C2v")):
        g = f[f.controller == c].sort_values("n_objects")
        if g.empty:
            continue
        ax.plot(g.n_objects, 100 * g.success_rate, style, ms=5, label=f"{c} success")
    ax.set_xlabel("fixed obstacles")
    ax.set_ylabel("share of problems [%]")
    ax.set_title("5 N threshold, +preset=paper")
    ax.set_ylim(0, 102)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", required=True,
                    help="report of dynamic MPC and the quasistatic baseline")
    ap.add_argument("--single-step", default=None,
                    help="report of dynamic MPC and docs/design.md §2's single-step "
                         "quasistatic_mpc")
    ap.add_argument("--store", required=True, help="the dataset both reports read")
    ap.add_argument("--out", default="docs/results.md")
    ap.add_argument("--discussion", default="docs/results_discussion.md")
    a = ap.parse_args(argv)
    rep, out, store = Path(a.report), Path(a.out), Path(a.store)
    figs = out.parent / "results"
    figs.mkdir(parents=True, exist_ok=True)
    t1 = pd.read_csv(rep / "table1.csv")
    trials = pd.read_parquet(store / "trials",
                             columns=["n_objects", "f_threshold", "controller", "outcome",
                                      "success", "layout_seed", "testbed_revision"])
    revisions = sorted(trials["testbed_revision"].unique())
    if len(revisions) != 1:
        raise SystemExit(f"{store}: testbed revisions {revisions}; report one at a time")
    single = None
    if a.single_step:
        single = pd.read_csv(Path(a.single_step) / "table1.csv")
    speedups = pd.read_csv(rep / "speedup.csv")
    text = [
        "# Reproduction of the paper's simulation study (§6, Table 1, Fig. 12, §5)", "",
        "Produced by:", "", "```bash",
        "# the paper's eight cells (dynamic MPC and the lab's quasistatic loop), and",
        "# docs/design.md §2's single-step quasistatic MPC on the same trials:",
        "clutter-campaign +preset=paper campaign.n_trials=400 store.path=results/paper",
        "clutter-campaign +preset=paper campaign.n_trials=400 controller=quasistatic_mpc \\",
        "    store.path=results/paper  # its 20-object 25 N cell: the first 200 (a finished step)",
        "# the density sweep, dynamic MPC at 5 N, 13 layouts x 8 goals per density:",
        "clutter-campaign +preset=paper campaign.n_trials=104 controller=dynamic_mpc \\",
        "    world.n_objects=10,40,60,100 task.f_threshold=5 store.path=results/paper",
        PREDICTION_COMMAND,
        "clutter-feasibility store.path=results/paper",
        "clutter-report store.path=results/paper report.out=results/paper/report \\",
        f"    report.only=[dynamic_mpc,{BASELINE}]",
        "clutter-report store.path=results/paper report.out=results/paper/report_single_step \\",
        "    report.only=[dynamic_mpc,quasistatic_mpc]",
        "python docs/make_results.py --store results/paper --report results/paper/report \\",
        "    --single-step results/paper/report_single_step",
        *TUNING_COMMANDS,
        "```", "",
        "Every figure on this page was measured on **testbed revision "
        f"{int(revisions[0])}** "
        "(every obstacle present; `worlds/revision.py`), under the original campaign's rules "
        "(`+preset=paper`: 1.5 cm success, 50 N force failure, stuck rule, 8 grid goals per "
        "layout, no goal clearance, contact damping 1 N·s/m; docs/campaign_rules.md). "
        f"The quasistatic baseline is `{BASELINE}`, the lab's loop "
        "(docs/quasistatic_original.md).", "",
        "## Table 1, ours beside the paper's", "",
        side_by_side(t1, trials, BASELINE, "quasistatic baseline"), "",
        "Our values with 95 % intervals: Wilson for success rates widened to the "
        "layout-clustered bootstrap where that is wider (eight trials share a layout), "
        "percentile bootstrap over trials for force percentiles and mean times; the maximum "
        "has none. *inside?*: whether the paper's value lies in our interval (to the shown "
        "precision). Times are on the trials both controllers completed.", "",
        "## The paper's headline: dynamic MPC's speed-up over quasistatic MPC", "",
        speedup_table(speedups, BASELINE), "",
        "Speed-up: ratio of the mean times on the shared successes, with a paired bootstrap "
        "interval; Wilcoxon signed-rank test on the paired times.", "",
    ]
    if single is not None:
        text += [
            "## docs/design.md §2's single-step quasistatic MPC on the same trials", "",
            "`quasistatic_mpc`: one greedy QP step per 10 ms tick at the nominal 5 cm/s hand "
            "speed, what docs/design.md §2 describes (times on the trials it and dynamic MPC both "
            "completed).", "",
            side_by_side(single, trials, "quasistatic_mpc", "single-step quasistatic MPC"), "",
            "### Its speed-ups", "",
            speedup_table(pd.read_csv(Path(a.single_step) / "speedup.csv"),
                          "quasistatic_mpc"), "",
        ]
    text += ["## How the trials ended", "", outcome_table(trials), ""]
    if (rep / "feasibility.md").exists():
        feas = pd.read_csv(rep / "feasibility.csv")
        density_figure(feas, t1, figs / "density_vs_lab.png")
        text += [
            "## Which failures were avoidable (feasibility reference)", "",
            "`clutter-feasibility store.path=results/paper`: for every trial, whether a "
            "collision-free path exists from the start pose to the goal region among the "
            "fixed obstacles (worlds/planar/feasibility.py; a lower bound on the feasible "
            "share).", "",
            (rep / "feasibility.md").read_text(), "",
            "## Success against clutter density, beside the lab's planner", "",
            "Our layouts hold only fixed obstacles; the lab's planner counts are for layouts "
            "with as many movable obstacles again, which its planner ignored "
            "(docs/campaign_rules.md). Trials per density: see the table above.", "",
            density_table(feas, t1), "",
            "![density_vs_lab.png](results/density_vs_lab.png)", "",
        ]
    text += [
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
             Path(a.discussion).read_text()]
    out.write_text("\n".join(text))


if __name__ == "__main__":
    main()
