"""Build the report folder of a results dataset: Table 1 (Markdown, CSV, LaTeX), the
pairwise tests and speed-ups, the figures, the paper's §7-§8 experiments where the store
holds them (:mod:`analysis.experiments`: Table 2, Figs. 15 and 18, Table 3), the trials
worth a look with the commands that replay them, and ``report.md`` putting them together
(and ``report.html``, the same in one self-contained page: :mod:`analysis.html`).

    from analysis.report import ReportOptions, build_report
    build_report("results/default", ReportOptions())
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from clutterbench.errors import DatasetError

from .cells import Cells, build_cells
from .comparisons import compute_comparisons, significance_display, speedup_display
from .environments import Environments, environments_of
from .experiments import write_sections
from .feasibility import compute_feasibility, feasibility_display
from .forces import exceedance_percent
from .html import report_html, worst_trials_markdown
from .load import Dataset, GroupedForces, load_dataset, read_grouped_forces
from .matched import MatchedTimes, intersection_times, matched_success_times
from .options import ReportOptions
from .prediction import summarise_prediction
from .table1 import compute_table1, table1_display
from .tables import DisplayTable, write_csv
from .tails import tail_markdown, tail_sources

__all__ = ["ReportOptions", "ReportResult", "build_report"]


@dataclass(frozen=True)
class ReportResult:
    """What was written. ``files`` maps a short name to its path; ``seconds`` the wall time
    of each stage [s]."""

    out: Path
    files: dict[str, Path]
    table1: pd.DataFrame
    comparisons: pd.DataFrame
    seconds: dict[str, float]
    environments: Environments


def _exceedance_curves(cells: Cells, forces: GroupedForces, points: int) -> pd.DataFrame:
    """Fig. 12 data, long format, on one force grid per setting (0 to its largest sample)."""
    parts = []
    for sid, setting in cells.settings.iterrows():
        ids = np.flatnonzero(cells.cells["setting"].to_numpy() == sid)
        top = max((float(forces.force[c].max()) for c in ids if forces.force[c].size),
                  default=0.0)
        if top <= 0.0:
            continue
        grid = np.linspace(0.0, top, points)
        for c in ids:
            if forces.force[c].size == 0:
                continue
            parts.append(pd.DataFrame({
                "setting": setting["label"],
                "controller": cells.cells.at[c, "controller"],
                "force": grid,
                "percent_above": exceedance_percent(forces.force[c], grid),
            }))
    if not parts:
        return pd.DataFrame(columns=["setting", "controller", "force", "percent_above"])
    return pd.concat(parts, ignore_index=True)


def _write_table(table: DisplayTable, frame: pd.DataFrame, out: Path, stem: str,
                 files: dict[str, Path]) -> None:
    for ext, text in (("md", table.to_markdown()), ("tex", table.to_latex())):
        p = out / f"{stem}.{ext}"
        p.write_text(text, encoding="utf-8")
        files[f"{stem}.{ext}"] = p
    p = out / f"{stem}.csv"
    write_csv(frame, str(p))
    files[f"{stem}.csv"] = p


def _provenance(ds: Dataset, cells: Cells, forces: GroupedForces) -> list[str]:
    t = ds.trials
    n_err = int((~cells.valid).sum())
    lines = [
        f"- Dataset: `{ds.path}`",
        f"- Testbed revision: {ds.testbed_revision}"
        + (f" ({len(ds.other_revision_keys):,} stored trials of other revisions left out)"
           if ds.other_revision_keys else ""),
        f"- Trials: {len(t):,} ({n_err:,} error trials, excluded from every statistic)"
        + (f"; {len(ds.duplicates):,} repeated row(s) of the same trials (stored twice by "
           "concurrent writers) counted once" if ds.duplicates else ""),
        f"- Force samples used: {forces.n_samples:,}"
        + (f"; {forces.n_excluded:,} of error, other-revision or unselected trials left out"
           if forces.n_excluded else "")
        + (f"; {forces.n_orphans:,} without a trial row dropped" if forces.n_orphans else ""),
        f"- Controllers: {', '.join(cells.controllers)}"
        + (f" (report.only; {len(ds.unselected_keys):,} stored trials of other controllers "
           "left out)" if ds.unselected_keys else ""),
        f"- Settings ({len(cells.settings)}): "
        + "; ".join(str(x) for x in cells.settings["label"]),
    ]
    lines += environments_of(t).lines()
    if cells.constant:
        lines.append("- Same in every trial: " + ", ".join(
            f"{k}={v}" for k, v in cells.constant.items()))
    if ds.metadata:
        lines.append("- Written by: " + ", ".join(
            f"clutterbench {v} (schema {s})" for s, v in sorted(ds.metadata)))
    lines.append(f"- Report generated {datetime.now(UTC):%Y-%m-%d %H:%M UTC}")
    return lines


def _report_md(ds: Dataset, cells: Cells, forces: GroupedForces, tables: dict[str, str],
               figures: dict[str, str], pred: pd.DataFrame | None,
               options: ReportOptions) -> str:
    parts = ["# Reaching-in-clutter campaign report", "", *_provenance(ds, cells, forces), ""]
    parts += ["## Table 1", "", tables["table1"], ""]
    parts += ["## Success rates: two-proportion tests", "", tables["significance"], ""]
    parts += ["## Time to complete: speed-ups and paired tests", "", tables["speedup"], ""]
    if "feasibility" in tables:
        parts += ["## Which failures were avoidable (feasibility reference)", "",
                  tables["feasibility"], ""]
    captions = {
        "feasibility_density.png": "Success rate against clutter density, with the share of "
                                   "problems a collision-free path solves",
        "fig12_exceedance.png": "Fig. 12: percent of contact-force samples at or above x",
        "success_rate.png": "Success rate per cell (Wilson interval)",
        "time_to_complete.png": "Mean time to complete on matched trials (bootstrap interval)",
        "prediction_accuracy.png": "Prediction accuracy over the horizon (Figs. 8 and 10)",
        "sweep_n_objects.png": "Success, force and time against clutter density",
        "sweep_f_threshold.png": "Success, force and time against the force threshold",
    }
    if figures:
        parts += ["## Figures", ""]
        for name in figures:
            parts += [f"### {captions.get(name, name)}", "", f"![{captions.get(name, name)}]"
                      f"({name})", ""]
    if tables.get("experiments"):
        parts += [tables["experiments"]]
    if pred is not None:
        pooled = pred[pred["joint"] == "all"]
        parts += ["## Prediction accuracy (§5)", "",
                  "| setting | horizon step | n | median abs error [rad] (25th–75th) | "
                  "median abs actual change [rad] |", "| --- | --- | --- | --- | --- |"]
        for r in pooled.itertuples(index=False):
            parts.append(f"| {r.setting} | {r.horizon_step} | {r.n} | {r.error_median:.2e} "
                         f"({r.error_p25:.2e}–{r.error_p75:.2e}) | {r.actual_median:.2e} |")
        parts += ["", "Per-joint rows: `prediction_accuracy.csv`.", ""]
    if tables.get("tails"):
        parts += [tables["tails"]]
    if tables.get("worst"):
        parts += [tables["worst"]]
    parts += [
        "## Methods", "",
        "- Percentiles of force: numpy's linear definition over all samples of a cell's valid "
        "trials (the forces table holds only samples above each trial's "
        "world.noise_threshold: 0.5 N by default, 0.2 N in the 3-D presets).",
        f"- Intervals at {100 * options.confidence:g} %: Wilson score for success rates; "
        f"percentile bootstrap with {options.n_resamples} resamples of trials (not samples, "
        "which are correlated within a trial) for force percentiles and mean times, seed "
        f"{options.seed}.",
        "- Mean time to complete in Table 1: over the trials that every controller of the "
        "setting completed, matched by setting, trial_index and layout_seed. Speed-ups and "
        "Wilcoxon tests use each pair's own matched successes.",
        f"- Success rates compared with the pooled two-proportion z-test, significance at "
        f"p < {options.alpha:g}; `n/a` where a statistic is undefined (no trials, no successes, "
        "no shared successes).",
        "",
    ]
    return "\n".join(parts)


def build_report(store_path: str | Path, options: ReportOptions | None = None) -> ReportResult:
    """Read a dataset and write its report folder.

    Args:
        store_path: the dataset directory (``store.path``).
        options: what to compute; defaults to :class:`ReportOptions` ().

    Raises:
        DatasetError: the dataset is missing, incomplete or inconsistent.
    """
    options = options or ReportOptions()
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    ds = load_dataset(store_path, options.setting_columns, options.testbed_revision,
                      options.only)
    cells = build_cells(ds.trials, ds.setting_columns, options.controllers)
    seconds["read trials"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    group = np.where(cells.valid, cells.trial_cell, -1)
    forces = read_grouped_forces(ds, group, cells.n_cells)
    seconds["read forces"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    wide = matched_success_times(ds.trials, cells)
    valid_cells = cells.cells.assign(n_valid=np.bincount(
        cells.trial_cell[cells.valid], minlength=cells.n_cells))
    times: dict[int, MatchedTimes] = {}
    for sid, setting in cells.settings.iterrows():
        here = valid_cells[(valid_cells["setting"] == sid) & (valid_cells["n_valid"] > 0)]
        times[sid] = intersection_times(
            wide, sid, list(here["controller"]), seed=options.seed,
            n_resamples=options.n_resamples, confidence=options.confidence,
            identity=(setting["label"],),
        )
    table1 = compute_table1(ds.trials, cells, forces, times, options)
    comparisons = compute_comparisons(table1, cells, wide, options)
    curves = _exceedance_curves(cells, forces, options.exceedance_points)
    pred = summarise_prediction(ds.prediction) if ds.prediction is not None else None
    seconds["statistics"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    final = Path(options.out) if options.out is not None else ds.path / "report"
    if final.exists() and not final.is_dir():
        raise DatasetError(f"{final}: the report folder is a file; move it or pass "
                           "report.out=<folder>")
    final.parent.mkdir(parents=True, exist_ok=True)
    # Written in a temporary folder beside the final one and moved into place when whole,
    # so an interrupted report never leaves old and new files mixed.
    out = Path(tempfile.mkdtemp(prefix=f".tmp-{final.name}-", dir=final.parent))
    umask = os.umask(0)
    os.umask(umask)
    out.chmod(0o777 & ~umask)  # mkdtemp makes it private; a report folder is not
    try:
        files, figures, md = _write_all(out, ds, cells, forces, table1, comparisons, curves,
                                        pred, options)
        _replace_folder(out, final)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    seconds["write"] = time.perf_counter() - t0
    files = {k: final / v.name for k, v in files.items()}
    return ReportResult(final, files, table1, comparisons, seconds,
                        environments_of(ds.trials))


def _replace_folder(new: Path, final: Path) -> None:
    """Put the folder ``new`` at ``final``; an old report there is moved aside first and
    deleted once the new one is in place (two renames: a reader sees the old or the new)."""
    old = None
    if final.exists():
        old = final.with_name(f".old-{final.name}-{os.getpid()}")
        shutil.rmtree(old, ignore_errors=True)
        os.replace(final, old)
    os.replace(new, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write_all(out: Path, ds: Dataset, cells: Cells, forces: GroupedForces,
               table1: pd.DataFrame, comparisons: pd.DataFrame, curves: pd.DataFrame,
               pred: pd.DataFrame | None, options: ReportOptions
               ) -> tuple[dict[str, Path], dict[str, str], str]:
    files: dict[str, Path] = {}
    t1 = table1_display(table1, cells, options)
    _write_table(t1, table1, out, "table1", files)
    sig = significance_display(comparisons, options)
    spd = speedup_display(comparisons, options)
    sig_cols = [c for c in comparisons.columns if not c.startswith(("time", "speedup",
                                                                    "wilcoxon", "n_matched"))]
    spd_cols = [c for c in comparisons.columns if c not in
                {"n_a", "success_a", "rate_a", "n_b", "success_b", "rate_b", "z", "p_value",
                 "significant"}]
    # One controller: nothing to compare. Say so instead of writing two empty tables.
    single = len(comparisons) == 0
    if not single:
        _write_table(sig, comparisons[sig_cols], out, "significance", files)
        _write_table(spd, comparisons[spd_cols], out, "speedup", files)
    feas = feas_md = None
    if ds.feasible is not None:
        feas = compute_feasibility(ds.trials, cells, ds.feasible, options.confidence)
        feas_display = feasibility_display(feas, ds.feasibility_method, ds.path)
        _write_table(feas_display, feas, out, "feasibility", files)
        feas_md = feas_display.to_markdown()
    write_csv(curves, str(out / "fig12_exceedance.csv"))
    files["fig12_exceedance.csv"] = out / "fig12_exceedance.csv"
    if pred is not None:
        write_csv(pred, str(out / "prediction_accuracy.csv"))
        files["prediction_accuracy.csv"] = out / "prediction_accuracy.csv"

    figures: dict[str, str] = {}
    if options.figures:
        from . import figures as fig  # matplotlib is imported only when figures are wanted

        ctrls = list(cells.controllers)
        made: list[Path] = [
            fig.plot_exceedance(curves, cells.settings, ctrls, out / "fig12_exceedance.png",
                                table1),
            fig.plot_cell_metric(table1, cells.settings, ctrls, "success_rate",
                                 "success_ci_low", "success_ci_high", "success rate [%]",
                                 "Success rate (Wilson interval)", out / "success_rate.png",
                                 scale=100.0),
            fig.plot_cell_metric(table1, cells.settings, ctrls, "time_mean", "time_ci_low",
                                 "time_ci_high", "mean time to complete [s]",
                                 "Time to complete on matched trials (bootstrap interval)",
                                 out / "time_to_complete.png", n_column="n_matched",
                                 empty="no shared successes"),
        ]
        for col in fig.SWEEP_COLUMNS:  # a density or threshold sweep: lines against it
            if col in cells.settings and cells.settings[col].nunique() >= 3:
                others = [c for c in fig.SWEEP_COLUMNS + ("movable", "world")
                          if c != col and c in table1 and table1[c].nunique() > 1]
                made.append(fig.plot_sweep(table1, col, ctrls, out / f"sweep_{col}.png",
                                           others))
        if pred is not None:
            made.append(fig.plot_prediction(pred, out / "prediction_accuracy.png"))
        if (feas is not None and "n_objects" in cells.settings
                and cells.settings["n_objects"].nunique() > 1):
            made.append(fig.plot_density(feas, cells.settings, ctrls,
                                         out / "feasibility_density.png"))
        for p in made:
            files[p.name] = p
            figures[p.name] = p.name

    alone = ("No pair of controllers shares a setting in this store: the tests compare "
             "two controllers, so there is no table (and no file) to write.")
    tables = {"table1": t1.to_markdown(),
              "significance": alone if single else sig.to_markdown(),
              "speedup": alone if single else spd.to_markdown()}
    if feas_md is not None:
        tables["feasibility"] = feas_md
    experiments, written = write_sections(out, ds.path, list(ds.trials["trial_key"]), options)
    tables["experiments"] = experiments
    tables["worst"] = "\n".join(worst_trials_markdown(ds.trials, cells, ds.path))
    tails = tail_sources(ds.path, ds.trials[cells.valid], cells.trial_cell[cells.valid],
                         list(cells.cells["label"]))
    if tails is not None:
        write_csv(tails, str(out / "tail_sources.csv"))
        files["tail_sources.csv"] = out / "tail_sources.csv"
        tables["tails"] = "\n".join([
            "## Where the force tail comes from", "",
            "Per cell, the samples above its 99.9th percentile: the outcome of their trials, "
            "the phase of contact (impact: a taxel's first 0.1 s of contact; stuck: the hand "
            "moved under 1 mm/s over the last 0.5 s, from stored trajectories; several links: "
            "two or more links pressed at the tick; sliding: the rest), the link, and the "
            "joints' speed at the impacts of the runs holding them against all impacts' "
            "(analysis/tails.py). 'lab buffer': the percentile and maximum over each trial's "
            "last 20 000 samples only, as the original code's logger kept them.", "",
            tail_markdown(tails), ""])
    for p in written:
        files[p.name] = p
    md = _report_md(ds, cells, forces, tables, figures, pred, options)
    (out / "report.md").write_text(md, encoding="utf-8")
    files["report.md"] = out / "report.md"
    (out / "report.html").write_text(report_html(md, out), encoding="utf-8")
    files["report.html"] = out / "report.html"
    return files, figures, md

