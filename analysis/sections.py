"""The report's parts as data: sections (a table or text in ``report.md``, with its files)
and figures (a PNG with its caption), which :func:`analysis.report.build_report` runs in
order.

A new statistic is one function and one line: a :class:`Section` in :data:`SECTIONS` (or a
:class:`Figure` in :data:`FIGURES`) reads the :class:`Context` (the dataset, its cells and
forces, and the statistics every part shares: Table 1, the comparisons, the Fig. 12 curves,
the prediction summary) and returns a :class:`Part`: its Markdown and the files it wrote.
Sections with ``after_figures`` come after the "Figures" heading in ``report.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .cells import Cells
from .comparisons import significance_display, speedup_display
from .experiments import write_sections
from .feasibility import compute_feasibility, feasibility_display
from .html import worst_trials_markdown
from .load import Dataset, GroupedForces
from .options import ReportOptions
from .qp_failures import (
    FLAG_SHARE,
    HOLD_FACTOR,
    HOLD_LIMIT,
    failure_markdown,
    failure_table,
    force_runs,
)
from .table1 import table1_display
from .tables import DisplayTable, write_csv
from .tails import tail_markdown, tail_sources

__all__ = ["FIGURES", "SECTIONS", "Context", "Figure", "Part", "Section"]


@dataclass
class Context:
    """What every part of the report reads.

    Attributes:
        out: the folder the report is written in.
        ds, cells, forces: the dataset, its cells and their force samples.
        table1: Table 1's statistics (:func:`analysis.table1.compute_table1`), one row per cell.
        comparisons: the pairwise tests and speed-ups (:mod:`analysis.comparisons`).
        curves: Fig. 12's exceedance curves, long format.
        pred: the §5 prediction summary, None when the store has none.
        options: the report's options.
        feasibility: the feasibility table, once its section has made it (the density
            figure reads it); None without a feasibility reference.
        worlds: the label of each 3-D world by its name (:func:`analysis.labels.world_labels`).
    """

    out: Path
    ds: Dataset
    cells: Cells
    forces: GroupedForces
    table1: pd.DataFrame
    comparisons: pd.DataFrame
    curves: pd.DataFrame
    pred: pd.DataFrame | None
    options: ReportOptions
    feasibility: pd.DataFrame | None = None
    worlds: dict[str, str] = field(default_factory=dict)


@dataclass
class Part:
    """What a section adds: its lines of ``report.md`` and the files it wrote (short name →
    path)."""

    markdown: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)


@dataclass(frozen=True)
class Section:
    """A part of ``report.md``: ``write`` computes, displays and writes it."""

    name: str
    write: Callable[[Context], Part]
    after_figures: bool = False


@dataclass(frozen=True)
class Figure:
    """A figure of the "Figures" heading: ``make`` draws it (or several, or none) and returns
    (path, caption) for each."""

    name: str
    make: Callable[[Context], list[tuple[Path, str]]]


def write_table(table: DisplayTable, frame: pd.DataFrame, out: Path, stem: str
                ) -> dict[str, Path]:
    """``<stem>.md`` and ``<stem>.tex`` from the display, ``<stem>.csv`` from the frame."""
    files = {}
    for ext, text in (("md", table.to_markdown()), ("tex", table.to_latex())):
        p = out / f"{stem}.{ext}"
        p.write_text(text, encoding="utf-8")
        files[f"{stem}.{ext}"] = p
    p = out / f"{stem}.csv"
    write_csv(frame, str(p))
    files[f"{stem}.csv"] = p
    return files


def _csv(out: Path, frame: pd.DataFrame, name: str) -> dict[str, Path]:
    write_csv(frame, str(out / name))
    return {name: out / name}


# ------------------------------------------------------------------------ sections


def _table1(c: Context) -> Part:
    t1 = table1_display(c.table1, c.cells, c.options)
    files = write_table(t1, c.table1, c.out, "table1")
    return Part(["## Table 1", "", t1.to_markdown(), ""], files)


#: Said in place of the comparison tables when a store has one controller per setting.
ALONE = ("No pair of controllers shares a setting in this store: the tests compare two "
         "controllers, so there is no table (and no file) to write.")
#: The speed-up columns of the comparisons frame; the significance table has the others.
SPEEDUP_PREFIXES = ("time", "speedup", "wilcoxon", "n_matched")
#: The two-proportion test's columns, which the speed-up table leaves out.
PROPORTION_COLUMNS = {"n_a", "success_a", "rate_a", "n_b", "success_b", "rate_b", "z",
                      "p_value", "significant"}


def _comparison(c: Context, title: str, display: Callable, columns: list[str], stem: str
                ) -> Part:
    """One of the pairwise tables: ``columns`` of the comparisons, or :data:`ALONE`."""
    if len(c.comparisons) == 0:
        return Part([title, "", ALONE, ""])
    shown = display(c.comparisons, c.options)
    return Part([title, "", shown.to_markdown(), ""],
                write_table(shown, c.comparisons[columns], c.out, stem))


def _significance(c: Context) -> Part:
    cols = [k for k in c.comparisons.columns if not k.startswith(SPEEDUP_PREFIXES)]
    return _comparison(c, "## Success rates: two-proportion tests", significance_display,
                       cols, "significance")


def _speedup(c: Context) -> Part:
    cols = [k for k in c.comparisons.columns if k not in PROPORTION_COLUMNS]
    return _comparison(c, "## Time to complete: speed-ups and paired tests", speedup_display,
                       cols, "speedup")


def _feasibility(c: Context) -> Part:
    if c.ds.feasible is None:
        return Part()
    c.feasibility = compute_feasibility(c.ds.trials, c.cells, c.ds.feasible,
                                        c.options.confidence)
    shown = feasibility_display(c.feasibility, c.ds.feasibility_method, c.ds.path)
    return Part(["## Which failures were avoidable (feasibility reference)", "",
                 shown.to_markdown(), ""],
                write_table(shown, c.feasibility, c.out, "feasibility"))


def _data_files(c: Context) -> Part:
    """The figures' data, written with or without the figures."""
    files = _csv(c.out, c.curves, "fig12_exceedance.csv")
    if c.pred is not None:
        files |= _csv(c.out, c.pred, "prediction_accuracy.csv")
    return Part([], files)


def _experiments(c: Context) -> Part:
    text, written = write_sections(c.out, c.ds.path, list(c.ds.trials["trial_key"]),
                                   c.options)
    return Part([text] if text else [], {p.name: p for p in written})


def _prediction(c: Context) -> Part:
    if c.pred is None:
        return Part()
    pooled = c.pred[c.pred["joint"] == "all"]
    lines = ["## Prediction accuracy (§5)", "",
             "| setting | horizon step | n | median abs error [rad] (25th–75th) | "
             "median abs actual change [rad] |", "| --- | --- | --- | --- | --- |"]
    for r in pooled.itertuples(index=False):
        lines.append(f"| {r.setting} | {r.horizon_step} | {r.n} | {r.error_median:.2e} "
                     f"({r.error_p25:.2e}–{r.error_p75:.2e}) | {r.actual_median:.2e} |")
    return Part([*lines, "", "Per-joint rows: `prediction_accuracy.csv`.", ""])


def _tails(c: Context) -> Part:
    valid = c.cells.valid
    tails = tail_sources(c.ds.path, c.ds.trials[valid], c.cells.trial_cell[valid],
                         list(c.cells.cells["label"]))
    if tails is None:
        return Part()
    text = "\n".join([
        "## Where the force tail comes from", "",
        "Per cell, the samples above its 99.9th percentile: the outcome of their trials, "
        "the phase of contact (impact: a taxel's first 0.1 s of contact; stuck: the hand "
        "moved under 1 mm/s over the last 0.5 s, from stored trajectories; several links: "
        "two or more links pressed at the tick; sliding: the rest), the link, whether it "
        "was pinned (pressed at that tick in two places 3 cm apart or more), and the "
        "joints' speed at the impacts of the runs holding them against all impacts' "
        "(analysis/tails.py). 'lab buffer': the percentile and maximum over each trial's "
        "last 20 000 samples only, as the original code's logger kept them.", "",
        tail_markdown(tails), ""])
    return Part([text], _csv(c.out, tails, "tail_sources.csv"))


def _failures(c: Context) -> Part:
    runs = force_runs(c.ds.path, c.ds.trials)
    table = failure_table(c.ds.trials, c.cells, runs)
    if table.empty:
        return Part()
    rule = ("" if runs is not None else " (The store's forces hold no ticks, forces version "
            "1: no sustained-force rule.)")
    text = "\n".join([
        "## Solver failures and sustained forces", "",
        "Per cell, the ticks whose controller did not solve its problem as designed, by "
        "kind (`action:conflict`: held = q_eq kept, elastic = the QP with its rows as exact "
        "penalties, fallback = q_eq moved toward q; the conflict is the constraint families "
        "of the phase-one LP's certificate, `consistent` when the rows were feasible; "
        "`unrecorded`: a row stored before the kinds were, its solver failures), 'q_eq "
        "unsolved': the ticks whose command no QP solved (held or fallback), and the "
        f"sustained-force rule: the longest run of ticks with a taxel above "
        f"{HOLD_FACTOR:g} × f_thr, and the trials holding one for more than {HOLD_LIMIT:g} s "
        f"(analysis/qp_failures.py). Named first: the cells where more than "
        f"{100 * FLAG_SHARE:g} % of ticks failed.{rule}", "",
        *failure_markdown(table), ""])
    md = c.out / "solver_failures.md"
    md.write_text("\n".join(failure_markdown(table)) + "\n", encoding="utf-8")
    files = {"solver_failures.md": md}
    if runs is not None:
        per_trial = c.ds.trials[["trial_key", "controller"]].assign(
            cell=c.cells.cells["label"].to_numpy()[c.cells.trial_cell],
            longest_hold_s=runs.to_numpy())
        files.update(_csv(c.out, per_trial, "sustained_forces.csv"))
    return Part([text], {**_csv(c.out, table, "solver_failures.csv"), **files})


def _worst(c: Context) -> Part:
    text = "\n".join(worst_trials_markdown(c.ds.trials, c.cells, c.ds.path))
    return Part([text] if text else [])


#: The report's sections, in the order of ``report.md``.
SECTIONS: tuple[Section, ...] = (
    Section("table1", _table1),
    Section("solver failures", _failures),
    Section("significance", _significance),
    Section("speedup", _speedup),
    Section("feasibility", _feasibility),
    Section("figure data", _data_files),
    Section("experiments", _experiments, after_figures=True),
    Section("prediction", _prediction, after_figures=True),
    Section("tails", _tails, after_figures=True),
    Section("worst trials", _worst, after_figures=True),
)


# ------------------------------------------------------------------------- figures


def _fig12(c: Context) -> list[tuple[Path, str]]:
    from . import figures as fig  # matplotlib is imported only when figures are wanted

    path = fig.plot_exceedance(c.curves, c.cells.settings, list(c.cells.controllers),
                               c.out / "fig12_exceedance.png", c.table1)
    return [(path, "Fig. 12: percent of contact-force samples at or above x")]


def _success(c: Context) -> list[tuple[Path, str]]:
    from . import figures as fig

    path = fig.plot_cell_metric(c.table1, c.cells.settings, list(c.cells.controllers),
                                "success_rate", "success_ci_low", "success_ci_high",
                                "success rate [%]", "Success rate (Wilson interval)",
                                c.out / "success_rate.png", scale=100.0)
    return [(path, "Success rate per cell (Wilson interval)")]


def _times(c: Context) -> list[tuple[Path, str]]:
    from . import figures as fig

    path = fig.plot_cell_metric(c.table1, c.cells.settings, list(c.cells.controllers),
                                "time_mean", "time_ci_low", "time_ci_high",
                                "mean time to complete [s]",
                                "Time to complete on matched trials (bootstrap interval)",
                                c.out / "time_to_complete.png", n_column="n_matched",
                                empty="no shared successes")
    return [(path, "Mean time to complete on matched trials (bootstrap interval)")]


#: Caption of each sweep figure, by the column swept.
SWEEP_CAPTIONS = {"n_objects": "Success, force and time against clutter density",
                  "f_threshold": "Success, force and time against the force threshold"}


def _sweeps(c: Context) -> list[tuple[Path, str]]:
    """A density or threshold sweep of three values or more: lines against it."""
    from . import figures as fig

    made = []
    for col in fig.SWEEP_COLUMNS:
        if col in c.cells.settings and c.cells.settings[col].nunique() >= 3:
            others = [k for k in fig.SWEEP_COLUMNS + ("movable", "world")
                      if k != col and k in c.table1 and c.table1[k].nunique() > 1]
            path = fig.plot_sweep(c.table1, col, list(c.cells.controllers),
                                  c.out / f"sweep_{col}.png", others, c.worlds)
            made.append((path, SWEEP_CAPTIONS.get(col, path.name)))
    return made


def _prediction_figure(c: Context) -> list[tuple[Path, str]]:
    if c.pred is None:
        return []
    from . import figures as fig

    path = fig.plot_prediction(c.pred, c.out / "prediction_accuracy.png")
    return [(path, "Prediction accuracy over the horizon (Figs. 8 and 10)")]


def _density(c: Context) -> list[tuple[Path, str]]:
    settings = c.cells.settings
    if (c.feasibility is None or "n_objects" not in settings
            or settings["n_objects"].nunique() <= 1):
        return []
    from . import figures as fig

    path = fig.plot_density(c.feasibility, settings, list(c.cells.controllers),
                            c.out / "feasibility_density.png")
    return [(path, "Success rate against clutter density, with the share of problems a "
                   "collision-free path solves")]


#: The figures under the "Figures" heading, in order (``report.figures=false``: none).
FIGURES: tuple[Figure, ...] = (
    Figure("fig12", _fig12),
    Figure("success rate", _success),
    Figure("time to complete", _times),
    Figure("sweeps", _sweeps),
    Figure("prediction", _prediction_figure),
    Figure("feasibility density", _density),
)
