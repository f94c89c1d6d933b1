"""Table 1 of the paper, for any campaign: one row per cell (setting × controller) with the
success rate, force percentiles, maximum force and mean time to complete on the trials that
every controller of the setting completed, each with its interval and the count behind it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .cells import Cells
from .forces import bootstrap_max_interval, bootstrap_percentile_intervals, exact_percentiles
from .load import GroupedForces
from .matched import MatchedTimes
from .options import ReportOptions
from .stats import rng_for, wilson_interval
from .tables import NA, Block, DisplayTable, fmt_ci, fmt_pct

__all__ = ["percentile_column", "local_trial_index", "layout_clusters", "compute_table1",
           "table1_display"]


def percentile_column(q: float) -> str:
    """Column name of a percentile: 99 -> ``force_p99``, 99.9 -> ``force_p99_9``."""
    return "force_p" + f"{q:g}".replace(".", "_")


def _ordinal(q: float) -> str:
    s = f"{q:g}"
    if s.endswith(("11", "12", "13")):
        return s + "th"
    return s + {"1": "st", "2": "nd", "3": "rd"}.get(s[-1], "th")


def local_trial_index(cells: Cells) -> tuple[np.ndarray, np.ndarray]:
    """Index of each valid trial among its cell's valid trials, and valid trials per cell.

    Returns:
        (local, n_valid): shapes (n_trials,) int64 (-1 for error trials) and (n_cells,).
    """
    cell = np.where(cells.valid, cells.trial_cell, cells.n_cells)
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=cells.n_cells + 1)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    local = np.empty(cell.size, np.int64)
    local[order] = np.arange(cell.size) - starts[cell[order]]
    local[~cells.valid] = -1
    return local, counts[: cells.n_cells]


def layout_clusters(trials: pd.DataFrame, cells: Cells) -> tuple[np.ndarray, np.ndarray]:
    """Each valid trial's layout among its cell's layouts (its ``layout_seed``), and the
    layouts per cell: the units of the clustered bootstrap.

    Returns:
        (cluster, n_clusters): shapes (n_trials,) int64 (-1 for error trials) and (n_cells,).
    """
    cluster = np.full(len(trials), -1, np.int64)
    n_clusters = np.zeros(cells.n_cells, np.int64)
    seeds = trials["layout_seed"].to_numpy()
    for c in range(cells.n_cells):
        rows = np.flatnonzero(cells.valid & (cells.trial_cell == c))
        _, inverse = np.unique(seeds[rows], return_inverse=True)
        cluster[rows] = inverse
        n_clusters[c] = inverse.max() + 1 if rows.size else 0
    return cluster, n_clusters


def compute_table1(
    trials: pd.DataFrame,
    cells: Cells,
    forces: GroupedForces,
    times: dict[int, MatchedTimes],
    options: ReportOptions,
) -> pd.DataFrame:
    """The tidy Table 1: one row per cell, NaN where a value is undefined.

    Args:
        trials: the trials table.
        cells: its settings and cells.
        forces: force samples grouped by cell id.
        times: per setting id, the mean times over the setting's intersection.
        options: percentiles, interval level, bootstrap.
    """
    valid = cells.valid
    cell = cells.trial_cell
    n_cells = cells.n_cells
    n_trials = np.bincount(cell, minlength=n_cells)
    n_valid = np.bincount(cell[valid], minlength=n_cells)
    success = trials["success"].to_numpy(bool) & valid
    n_success = np.bincount(cell[success], minlength=n_cells)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(n_valid > 0, n_success / np.maximum(n_valid, 1), np.nan)
    lo, hi = wilson_interval(n_success, n_valid, options.confidence)
    max_force = np.full(n_cells, np.nan)
    mf = trials["max_force"].to_numpy(float)
    ok = valid & np.isfinite(mf)
    np.fmax.at(max_force, cell[ok], mf[ok])

    local, _ = local_trial_index(cells)
    cluster, n_clusters = layout_clusters(trials, cells)
    qs = options.percentiles
    pct = np.full((n_cells, len(qs)), np.nan)
    pct_ci = np.full((n_cells, len(qs), 2), np.nan)
    above = np.zeros((n_cells, len(qs)), np.int64)
    max_ci = np.full((n_cells, 2), np.nan)
    n_samples = np.zeros(n_cells, np.int64)
    n_contact = np.zeros(n_cells, np.int64)
    for c in range(n_cells):  # one iteration per cell; the work inside is vectorised
        f = forces.force[c]
        n_samples[c] = f.size
        if f.size == 0:
            continue
        tl = local[forces.trial[c]]
        n_contact[c] = np.count_nonzero(np.bincount(tl, minlength=n_valid[c]))
        pct[c] = exact_percentiles(f, qs)
        for i in range(len(qs)):  # how many trials carry the samples above each percentile
            above[c, i] = np.unique(tl[f > pct[c, i]]).size
        # Resampled by layout: the trials of a layout (its grid goals) and the samples of a
        # trial are correlated, so a layout is the unit that is independent.
        rng = rng_for(options.seed, ("forces", cells.cells.at[c, "label"]))
        units = cluster[forces.trial[c]]
        pct_ci[c] = bootstrap_percentile_intervals(
            f, units, int(n_clusters[c]), qs, rng, options.n_resamples, options.confidence
        )
        max_ci[c] = bootstrap_max_interval(f, units, int(n_clusters[c]), rng,
                                           options.n_resamples, options.confidence)

    frame = cells.settings.loc[cells.cells["setting"], list(cells.setting_columns)].reset_index(
        drop=True
    )
    frame.insert(0, "setting", cells.settings["label"].to_numpy()[cells.cells["setting"]])
    frame["controller"] = cells.cells["controller"].to_numpy()
    frame["n_trials"] = n_trials
    frame["n_errors"] = n_trials - n_valid
    frame["n_valid"] = n_valid
    frame["n_success"] = n_success
    frame["success_rate"] = rate
    frame["success_ci_low"] = lo
    frame["success_ci_high"] = hi
    frame["n_force_samples"] = n_samples
    frame["n_contact_trials"] = n_contact
    for i, q in enumerate(qs):
        col = percentile_column(q)
        frame[col] = pct[:, i]
        frame[col + "_ci_low"] = pct_ci[:, i, 0]
        frame[col + "_ci_high"] = pct_ci[:, i, 1]
        frame[col + "_trials"] = above[:, i]
    frame["force_max"] = max_force
    frame["force_max_ci_low"] = max_ci[:, 0]
    frame["force_max_ci_high"] = max_ci[:, 1]
    frame["n_layouts"] = n_clusters
    sid = cells.cells["setting"].to_numpy()
    ctrl = cells.cells["controller"].to_numpy()
    frame["n_matched"] = [times[s].n for s in sid]
    frame["time_mean"] = [times[s].mean.get(k, np.nan) for s, k in zip(sid, ctrl, strict=True)]
    ci = [times[s].ci.get(k, (np.nan, np.nan)) for s, k in zip(sid, ctrl, strict=True)]
    frame["time_ci_low"] = [x[0] for x in ci]
    frame["time_ci_high"] = [x[1] for x in ci]
    return frame


#: Why a cell of Table 1 is n/a: the controller has no trial in that setting, or its
#: trials touched nothing (no force samples: no percentile).
NOT_RUN = f"{NA}: not run in this setting"
NO_CONTACT = "no contact"


def table1_display(frame: pd.DataFrame, cells: Cells, options: ReportOptions) -> DisplayTable:
    """Table 1 laid out as in the paper: one block per setting, one column per controller."""
    ctrls = list(cells.controllers)
    conf = f"{100 * options.confidence:g} %"
    blocks = []
    for _, setting in cells.settings.iterrows():  # one block per setting
        sub = frame[frame["setting"] == setting["label"]].set_index("controller")

        def row(label: str, render, sub=sub) -> list[str]:
            return [label] + [render(sub.loc[c]) if c in sub.index else NOT_RUN
                              for c in ctrls]

        rows = [
            row("Trials (errors, excluded)", lambda r: f"{r.n_trials} ({r.n_errors})"),
            row(f"Success rate [{conf} CI] (successes/trials)",
                lambda r: f"{fmt_pct(r.success_rate, r.success_ci_low, r.success_ci_high)}"
                f" ({r.n_success}/{r.n_valid})"),
        ]
        for q in options.percentiles:
            col = percentile_column(q)
            rows.append(row(
                f"{_ordinal(q)} percentile contact force [N] (trials above it)",
                lambda r, col=col: fmt_ci(r[col], r[col + "_ci_low"], r[col + "_ci_high"])
                + (f" ({r[col + '_trials']})" if np.isfinite(r[col]) else f": {NO_CONTACT}"),
            ))
        rows += [
            row("Maximum force in all trials [N]",
                lambda r: fmt_ci(r.force_max, r.force_max_ci_low, r.force_max_ci_high)
                + ("" if np.isfinite(r.force_max) else f": {NO_CONTACT}")),
            row("Force samples (trials with contact)",
                lambda r: f"{r.n_force_samples:,} ({r.n_contact_trials})"),
            row("Avg. time to complete [s] (matched trials)",
                lambda r: f"{fmt_ci(r.time_mean, r.time_ci_low, r.time_ci_high, 2)}"
                + (f" (n={r.n_matched})" if np.isfinite(r.time_mean)
                   else ": no trial every controller completed (n=0)")),
        ]
        blocks.append(Block(str(setting["label"]), rows))
    notes = [
        f"Intervals: Wilson ({conf}) for success rates; percentile bootstrap "
        f"({options.n_resamples} resamples) over layouts for force percentiles and the "
        "maximum (a layout's trials and a trial's samples are resampled together: they are "
        "correlated), over matched trials for mean times. 'Trials above it': how many "
        "trials hold the samples above the percentile.",
        "Percentiles: numpy's linear definition over all force samples above the noise "
        "threshold (world.noise_threshold: 0.5 N by default, 0.2 N in the 3-D presets) of the "
        "setting's valid trials.",
        "Time to complete: mean over the trials (same trial_index and layout_seed) that every "
        "controller of the setting completed.",
        "Error trials are excluded from every statistic and counted in the first row.",
    ]
    caption = "Table 1: success rate, contact force and time to complete per setting"
    return DisplayTable(["Setting / statistic", *ctrls], blocks, caption, notes)
