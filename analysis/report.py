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

from clutterbench.errors import ConfigError

from .cells import Cells, build_cells
from .comparisons import compute_comparisons
from .environments import Environments, environments_of
from .forces import exceedance_percent
from .html import report_html
from .labels import world_labels
from .load import Dataset, GroupedForces, load_dataset, read_grouped_forces
from .matched import MatchedTimes, intersection_times, matched_success_times
from .options import ReportOptions
from .prediction import summarise_prediction
from .sections import FIGURES, SECTIONS, Context
from .table1 import compute_table1

__all__ = ["ReportOptions", "ReportResult", "build_report", "check_out", "MARKER"]

#: The file a report folder holds so that a later report may replace it: the tool replaces
#: only a folder it wrote itself (or an empty one), never one a user made.
MARKER = ".clutter-report"
#: What a report folder written before the marker existed holds (its files only, no
#: sub-folder): such a folder is recognised as a report and may be replaced too.
_LEGACY_SUFFIXES = frozenset({".md", ".html", ".png", ".csv", ".tex"})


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
    incomplete: tuple[tuple[Path, tuple[str, ...]], ...] = ()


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
        *([f"- Left out: {len(ds.incomplete):,} trials part(s) whose batch is not whole ("
           + "; ".join(f"{f.name} lacks {', '.join(m)}" for f, m in ds.incomplete[:3])
           + ("; ..." if len(ds.incomplete) > 3 else "")
           + "); every trial they hold was run again and is stored whole"]
          if ds.incomplete else []),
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
        f"p < {options.alpha:g}; `n/a` where a statistic is undefined, each with its reason "
        "(no trials, no contact, no successes, no shared successes).",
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
    # The store's own checks come first (load_dataset), then report.out's, before any work.
    final = check_out(Path(store_path), options.out) if Path(store_path).is_dir() else None
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    ds = load_dataset(store_path, options.setting_columns, options.testbed_revision,
                      options.only)
    worlds = world_labels(ds.path)
    cells = build_cells(ds.trials, ds.setting_columns, options.controllers, worlds)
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
    assert final is not None  # load_dataset refused a store that is no folder
    final.parent.mkdir(parents=True, exist_ok=True)
    # Written in a temporary folder beside the final one and moved into place when whole,
    # so an interrupted report never leaves old and new files mixed.
    out = Path(tempfile.mkdtemp(prefix=f".tmp-{final.name}-", dir=final.parent))
    umask = os.umask(0)
    os.umask(umask)
    out.chmod(0o777 & ~umask)  # mkdtemp makes it private; a report folder is not
    try:
        files, figures, md = _write_all(out, ds, cells, forces, table1, comparisons, curves,
                                        pred, options, worlds)
        _replace_folder(out, final)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    seconds["write"] = time.perf_counter() - t0
    files = {k: final / v.name for k, v in files.items()}
    return ReportResult(final, files, table1, comparisons, seconds,
                        environments_of(ds.trials), ds.incomplete)


def _is_report(folder: Path) -> bool:
    """Whether ``folder`` is a report this tool wrote: it holds :data:`MARKER`, or (written
    before the marker existed) a ``report.md`` and nothing but report files."""
    if (folder / MARKER).is_file():
        return True
    entries = list(folder.iterdir())
    return ((folder / "report.md").is_file()
            and all(e.is_file() and not e.is_symlink() and e.suffix in _LEGACY_SUFFIXES
                    for e in entries))


def check_out(store: Path, out: Path | str | None) -> Path:
    """The report folder for the store at ``store`` (``report.out``, or
    ``<store>/report`` when None), checked before any work: replacing it must delete
    nothing the tool did not write.

    Refused, naming ``report.out``: the store itself, a folder that holds it, a folder
    inside it other than ``<store>/report``, a file, and an existing folder that is neither
    empty nor a report this tool wrote (:func:`_is_report`).

    Raises:
        ConfigError: naming ``report.out`` and why.
    """
    store_abs = Path(os.path.realpath(store))
    default = store_abs / "report"
    given = str(store / "report") if out is None else str(out)
    final = default if out is None else Path(os.path.realpath(Path(out)))
    if final == store_abs or store_abs.is_relative_to(final):
        raise ConfigError("report.out", given, f"holds the store {store}: a report there "
                          "would replace the trials; choose a folder outside it")
    if final.is_relative_to(store_abs) and final != default:
        raise ConfigError("report.out", given, f"is inside the store {store}, which holds "
                          f"only its data and its report folder ({default}); choose "
                          "report.out outside it, or leave it unset")
    if final.exists() or final.is_symlink():
        if not final.is_dir():
            raise ConfigError("report.out", given, "is a file; give a folder")
        if any(final.iterdir()) and not _is_report(final):
            raise ConfigError("report.out", given, f"is a folder that is neither empty nor "
                              f"a report (no {MARKER}): the report replaces its folder "
                              "whole; choose a new or empty folder")
    probe = final
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError("report.out", given, f"{probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK) or (
            final.exists() and not os.access(final.parent, os.W_OK | os.X_OK)):
        where = final.parent if final.exists() else probe
        raise ConfigError("report.out", given, f"cannot be written: {where} is not "
                          "writable (a read-only store?); pass report.out=<a writable "
                          "folder>")
    return final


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
               pred: pd.DataFrame | None, options: ReportOptions,
               worlds: dict[str, str] | None = None
               ) -> tuple[dict[str, Path], dict[str, str], str]:
    """Run every section and figure of :mod:`analysis.sections` into ``out``, then write
    ``report.md`` and ``report.html``."""
    ctx = Context(out, ds, cells, forces, table1, comparisons, curves, pred, options,
                  worlds=worlds or {})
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
    (out / MARKER).write_text("written by clutter-report: the next report replaces this "
                              "folder whole\n", encoding="utf-8")
    return files, figures, md
