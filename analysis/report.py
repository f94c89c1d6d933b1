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
from .comparisons import compute_comparisons
from .environments import Environments, environments_of
from .forces import exceedance_percent
from .html import report_html
from .load import Dataset, GroupedForces, load_dataset, read_grouped_forces
from .matched import MatchedTimes, intersection_times, matched_success_times
from .options import ReportOptions
from .prediction import summarise_prediction
from .sections import FIGURES, SECTIONS, Context
from .table1 import compute_table1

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


def _report_md(ds: Dataset, cells: Cells, forces: GroupedForces, before: list[str],
               figures: list[tuple[str, str]], after: list[str], options: ReportOptions
               ) -> str:
    """``report.md``: the provenance, the sections before the figures, the figures with
    their captions, the sections after them, and the methods."""
    parts = ["# Reaching-in-clutter campaign report", "", *_provenance(ds, cells, forces), "",
             *before]
    if figures:
        parts += ["## Figures", ""]
        for name, caption in figures:
            parts += [f"### {caption}", "", f"![{caption}]({name})", ""]
    parts += after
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
    """Run every section and figure of :mod:`analysis.sections` into ``out``, then write
    ``report.md`` and ``report.html``."""
    ctx = Context(out, ds, cells, forces, table1, comparisons, curves, pred, options)
    files: dict[str, Path] = {}
    before: list[str] = []
    after: list[str] = []
    for section in SECTIONS:
        part = section.write(ctx)
        files |= part.files
        (after if section.after_figures else before).extend(part.markdown)
    figures: dict[str, str] = {}
    captions: list[tuple[str, str]] = []
    if options.figures:
        for figure in FIGURES:
            for path, caption in figure.make(ctx):
                files[path.name] = path
                figures[path.name] = path.name
                captions.append((path.name, caption))
    md = _report_md(ds, cells, forces, before, captions, after, options)
    (out / "report.md").write_text(md, encoding="utf-8")
    files["report.md"] = out / "report.md"
    (out / "report.html").write_text(report_html(md, out), encoding="utf-8")
    files["report.html"] = out / "report.html"
    return files, figures, md
