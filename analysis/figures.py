"""The report's figures as PNG (matplotlib, Agg backend; nothing is shown on screen).

- Fig. 12: percent of force samples at or above x against x, one panel per setting,
  controllers overlaid, log y axis, the setting's force threshold marked.
- Success rate and mean time to complete per cell, with their intervals.
- §5 prediction accuracy (Figs. 8 and 10): median |error| with 25th/75th percentile bars per
  horizon step, beside the median |actual change|, free space and contact.
- Success rate against clutter density with the feasible share (the original lab's plots
  of controllers beside their planner's "estimated optimal").
- Fig. 15: histograms of the skin's and the ground truth's forces reaching in foliage.
- Fig. 18: the force on the post against f_thr (maximum, 99th and 50th percentile).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display on a cluster node or in CI

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from clutterbench.figures import save_figure  # noqa: E402

from .cells import format_setting_value  # noqa: E402
from .stats import wilson_interval  # noqa: E402
from .style import color, display_name  # noqa: E402

__all__ = ["plot_exceedance", "plot_cell_metric", "plot_prediction", "plot_density",
           "plot_force_histograms", "plot_fig18", "plot_sweep", "SWEEP_COLUMNS"]

#: Setting columns a campaign may sweep; with 3 values or more, the report draws its
#: statistics as lines against the swept value (:func:`plot_sweep`).
SWEEP_COLUMNS = ("n_objects", "f_threshold")
_SWEEP_LABELS = {"n_objects": "obstacles", "f_threshold": "force threshold f_thr [N]"}

_DPI = 150


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 2) if n <= 4 else math.ceil(math.sqrt(n))
    return math.ceil(n / cols), cols


def _color(i: int) -> str:
    return f"C{i % 10}"


def plot_exceedance(curves: pd.DataFrame, settings: pd.DataFrame, controllers: list[str],
                    path: Path, table1: pd.DataFrame | None = None) -> Path:
    """Fig. 12 from the long table ``curves`` (setting, controller, force, percent_above).

    ``settings`` gives panel order and labels (``label``) and, when present, the
    ``f_threshold`` marked as a dashed line [N]. ``table1`` (its ``setting``,
    ``controller``, ``n_valid`` and ``n_force_samples``) puts each curve's n of trials and
    samples in its legend entry.
    """
    counts: dict[tuple[str, str], str] = {}
    if table1 is not None:
        for r in table1.itertuples(index=False):
            counts[(str(r.setting), str(r.controller))] = (
                f" ({int(r.n_valid)} trials, {int(r.n_force_samples):,} samples)")
    rows, cols = _grid(len(settings))
    fig, axes = plt.subplots(rows, cols, figsize=(5.0 * cols, 3.6 * rows), squeeze=False)
    for ax, (_, s) in zip(axes.flat, settings.iterrows(), strict=False):
        sub = curves[curves["setting"] == s["label"]]
        for c in controllers:
            cc = sub[(sub["controller"] == c) & (sub["percent_above"] > 0)]
            if len(cc):
                ax.step(cc["force"], cc["percent_above"], where="post", color=color(c),
                        label=display_name(c) + counts.get((str(s["label"]), c), ""))
        if "f_threshold" in s:
            ax.axvline(float(s["f_threshold"]), color="0.4", ls="--", lw=1,
                       label=f"threshold {float(s['f_threshold']):g} N")
        ax.set_yscale("log")
        ax.set_title(str(s["label"]))
        ax.set_xlabel("contact force x [N]")
        ax.set_ylabel("samples ≥ x [%]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(settings):]:
        ax.set_visible(False)
    fig.suptitle("Percent of contact-force samples at or above x (cf. paper Fig. 12)")
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic


def plot_cell_metric(table1: pd.DataFrame, settings: pd.DataFrame, controllers: list[str],
                     value: str, low: str, high: str, ylabel: str, title: str, path: Path,
                     scale: float = 1.0, n_column: str = "n_valid",
                     empty: str = "no trials") -> Path:
    """One point per cell with its interval: settings along x, controllers side by side,
    each point's n (``n_column``: trials, or matched successes) beneath it. A cell whose
    value is undefined is marked where its point would be, saying why (``empty``)."""
    fig, ax = plt.subplots(figsize=(max(5.0, 1.7 * len(settings) + 2), 4.0))
    width = 0.8 / max(len(controllers), 1)
    missing: list[float] = []
    for i, c in enumerate(controllers):
        sub = table1[table1["controller"] == c].set_index("setting")
        x, y, lo, hi, n = [], [], [], [], []
        for j, label in enumerate(settings["label"]):
            xj = j - 0.4 + width * (i + 0.5)
            if label in sub.index and np.isfinite(sub.at[label, value]):
                v = sub.at[label, value] * scale
                a, b = sub.at[label, low] * scale, sub.at[label, high] * scale
                x.append(xj)
                y.append(v)
                # max(·, 0): an interval end can sit a rounding error on the wrong side of
                # its value (Wilson's lower end at 0 successes), which matplotlib refuses.
                lo.append(max(v - a, 0.0) if np.isfinite(a) else 0.0)
                hi.append(max(b - v, 0.0) if np.isfinite(b) else 0.0)
                n.append(int(sub.at[label, n_column]) if n_column in sub.columns else None)
            elif label in sub.index:
                missing.append(xj)
        if x:
            ax.errorbar(x, y, yerr=[lo, hi], fmt="o", capsize=4, color=color(c),
                        label=display_name(c))
            for xi, yi, li, ni in zip(x, y, lo, n, strict=True):
                if ni is not None:
                    ax.annotate(f"n={ni}", (xi, yi - li), textcoords="offset points",
                                xytext=(0, -10), ha="center", va="top", fontsize=6,
                                color=color(c))
    ax.margins(y=0.12)
    bottom = ax.get_ylim()[0]
    for xm in missing:  # after the points, where the axis has settled
        ax.text(xm, bottom, empty, rotation=90, ha="center", va="bottom", fontsize=6,
                color="0.45")
    # Two-line labels, centred under their setting: nothing clipped at the right edge.
    ax.set_xticks(range(len(settings)),
                  [str(lbl).replace(", ", "\n") for lbl in settings["label"]])
    ax.set_xlim(-0.5, len(settings) - 0.5)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, axis="y", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # not when every cell is empty
        ax.legend(fontsize=8)
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic


def plot_sweep(table1: pd.DataFrame, column: str, controllers: list[str], path: Path,
               others: list[str]) -> Path:
    """Success rate (with its Wilson interval), 99th percentile force and mean time to
    complete against a swept setting ``column``: one line per controller and per value of
    the ``others`` setting columns that vary (line style)."""
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.8))
    panels = (("success_rate", "success rate [%]", 100.0),
              ("force_p99", "99th percentile force [N]", 1.0),
              ("time_mean", "mean time to complete [s]\n(matched trials)", 1.0))
    groups = (table1.groupby(others, sort=True) if others
              else [((), table1)])
    styles = ["-", "--", ":", "-."]
    for g, (key, sub) in enumerate(groups):
        key = key if isinstance(key, tuple) else (key,)
        tag = ", ".join(format_setting_value(c, v) for c, v in zip(others, key, strict=True))
        for c in controllers:
            cc = sub[sub["controller"] == c].sort_values(column)
            if cc.empty:
                continue
            for ax, (col, _, scale) in zip(axes, panels, strict=True):
                ax.plot(cc[column], cc[col] * scale, styles[g % len(styles)], marker="o",
                        ms=3, color=color(c),
                        label=display_name(c) + (f" ({tag})" if tag else ""))
            axes[0].fill_between(cc[column], cc["success_ci_low"] * 100,
                                 cc["success_ci_high"] * 100, color=color(c), alpha=0.12,
                                 lw=0)
    for ax, (_, ylabel, _) in zip(axes, panels, strict=True):
        ax.set_xlabel(_SWEEP_LABELS.get(column, column))
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    n = int(table1["n_valid"].sum())
    fig.suptitle(f"Against {_SWEEP_LABELS.get(column, column)} ({n} trials; shaded: the "
                 "success rate's Wilson interval)", fontsize=10)
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic


def plot_prediction(summary: pd.DataFrame, path: Path) -> Path:
    """Figs. 8 and 10: top, median |error| with 25th/75th percentile bars per horizon step;
    bottom, median |error| beside median |actual change|; one column per setting."""
    pooled = summary[summary["joint"] == "all"]
    order = [s for s in ("free", "contact") if s in set(pooled["setting"])]
    order += sorted(set(pooled["setting"]) - set(order))
    fig, axes = plt.subplots(2, len(order), figsize=(4.5 * len(order), 6.5), squeeze=False)
    for k, s in enumerate(order):
        d = pooled[pooled["setting"] == s].sort_values("horizon_step")
        h = d["horizon_step"].to_numpy()
        med = d["error_median"].to_numpy()
        top, bottom = axes[0, k], axes[1, k]
        top.errorbar(h, med, yerr=[med - d["error_p25"], d["error_p75"] - med], fmt="o-",
                     capsize=4, color="C0")
        n = f", n = {int(d['n'].max())} per step" if "n" in d and len(d) else ""
        top.set_title(f"{s}: |prediction error|{n}")
        top.set_xlabel("horizon step")
        top.set_ylabel("median |error| [rad]\n(bars: 25th-75th pct)")
        w = 0.38
        bottom.bar(h - w / 2, med, w, color="C0", label="median |error|")
        bottom.bar(h + w / 2, d["actual_median"], w, color="C3", label="median |actual change|")
        bottom.set_title(f"{s}: error vs actual change")
        bottom.set_xlabel("horizon step")
        bottom.set_ylabel("[rad]")
        bottom.legend(fontsize=8)
        for ax in (top, bottom):
            ax.set_xticks(h)
            ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Linear prediction model accuracy (cf. paper Figs. 8 and 10)")
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic


def plot_density(frame: pd.DataFrame, settings: pd.DataFrame, controllers: list[str],
                 path: Path) -> Path:
    """Success rate against the number of obstacles, one panel per force threshold, each
    controller with its Wilson interval, and the feasible share as the ceiling.

    Args:
        frame: :func:`analysis.feasibility.compute_feasibility` rows.
        settings: the settings table (columns n_objects, f_threshold and label).
    """
    merged = frame.merge(settings[["label", "n_objects", "f_threshold"]],
                         left_on="setting", right_on="label")
    thresholds = sorted(merged["f_threshold"].unique())
    fig, axes = plt.subplots(1, len(thresholds), figsize=(5.2 * len(thresholds), 3.8),
                             squeeze=False, sharey=True)
    for ax, thr in zip(axes[0], thresholds, strict=True):
        sub = merged[merged["f_threshold"] == thr].sort_values("n_objects")
        share = sub.groupby("n_objects")[["feasible_share", "feasible_ci_low",
                                          "feasible_ci_high"]].first()
        ax.fill_between(share.index, 100 * share["feasible_ci_low"],
                        100 * share["feasible_ci_high"], color="0.85")
        ax.plot(share.index, 100 * share["feasible_share"], "k--",
                label="feasible (collision-free path exists)")
        for c in controllers:
            g = sub[sub["controller"] == c]
            if g.empty:
                continue
            n = g["n_valid"].to_numpy()
            k = np.round(g["success_rate"].to_numpy() * n)
            lo, hi = wilson_interval(k, n)
            y = 100 * g["success_rate"].to_numpy()
            yerr = np.maximum([y - 100 * lo, 100 * hi - y], 0.0)  # rounding, as above
            ax.errorbar(g["n_objects"], y, yerr=yerr, fmt="o-",
                        capsize=3, color=color(c), label=display_name(c))
        ax.set_xlabel("fixed obstacles")
        ax.set_title(f"threshold {thr:g} N ({int(sub['n_valid'].sum())} trials)")
        ax.set_ylim(0, 102)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("success rate [%]")
    axes[0][-1].legend(fontsize=8, loc="lower left")
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic


def plot_force_histograms(data: Any, path: Path, safety: float) -> Path:
    """Fig. 15: histograms of the contact forces of every foliage trial, one panel per
    controller, skin and ground truth overlaid, log counts; f_thr and the safety threshold
    marked. ``data``: :class:`analysis.experiments.SpatialData`."""
    t = data.trials[data.trials["kind"] == "foliage"]
    ctrls = list(dict.fromkeys(t["controller"]))
    fig, axes = plt.subplots(1, max(1, len(ctrls)), figsize=(5.0 * max(1, len(ctrls)), 3.6),
                             squeeze=False, sharey=True)
    top = max(1.0, float(data.skin["force"].max()) if len(data.skin) else 1.0,
              float(data.truth["force"].max()) if len(data.truth) else 1.0)
    bins = np.linspace(0.0, top, 60)
    for ax, ctrl in zip(axes[0], ctrls, strict=False):
        keys = set(t.loc[t["controller"] == ctrl, "trial_key"])
        skin = data.skin.loc[data.skin["trial_key"].isin(keys), "force"].to_numpy()
        truth = data.truth.loc[data.truth["trial_key"].isin(keys), "force"].to_numpy()
        ax.hist(skin, bins=bins, color="C0", alpha=0.7, label=f"skin (n={skin.size:,})")
        ax.hist(truth, bins=bins, histtype="step", color="C3", lw=1.2,
                label=f"ground truth (n={truth.size:,})")
        for f_thr in sorted(t.loc[t["controller"] == ctrl, "f_threshold"].unique()):
            ax.axvline(f_thr, color="k", ls="--", lw=0.8, label=f"f_thr {f_thr:g} N")
        ax.axvline(safety, color="C1", ls=":", lw=1.0, label=f"safety {safety:g} N")
        ax.set_yscale("log")
        ax.set_xlabel("contact force [N]")
        ax.set_title(f"{display_name(ctrl)} ({len(keys)} trials)")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("samples")
    fig.suptitle("Contact forces reaching in foliage (paper Fig. 15)")
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic


def plot_fig18(stats: pd.DataFrame, path: Path) -> Path:
    """Fig. 18: maximum, 99th and 50th percentile of the force on the post against f_thr,
    one panel per direction and pooled, ground truth (solid) and skin (dashed), with their
    intervals."""
    directions = list(dict.fromkeys(stats["direction"]))
    fig, axes = plt.subplots(1, len(directions), figsize=(4.2 * len(directions), 3.6),
                             squeeze=False, sharey=True)
    for ax, direction in zip(axes[0], directions, strict=True):
        for source, ls in (("truth", "-"), ("skin", "--")):
            g = stats[(stats["direction"] == direction) & (stats["source"] == source)]
            g = g.sort_values("f_threshold")
            for i, (name, label) in enumerate((("max", "maximum"), ("p99", "99th pct"),
                                               ("p50", "50th pct"))):
                err = np.vstack([g[name] - g[f"{name}_lo"], g[f"{name}_hi"] - g[name]])
                ax.errorbar(g["f_threshold"], g[name], yerr=np.nan_to_num(err), ls=ls,
                            marker="o", ms=3, color=_color(i), capsize=2,
                            label=f"{label} ({source})")
        xs = np.sort(stats["f_threshold"].unique())
        ax.plot(xs, xs, color="0.5", ls=":", lw=1.0, label="force = f_thr")
        n = int(stats.loc[(stats["direction"] == direction)
                          & (stats["source"] == "truth"), "n_trials"].sum())
        ax.set_title(f"{direction} ({n} trials)")
        ax.set_xlabel("f_threshold [N]")
    axes[0][0].set_ylabel("force [N]")
    axes[0][-1].legend(fontsize=7)
    fig.suptitle("Force on the post against the force threshold (paper Fig. 18)")
    return save_figure(fig, path, _DPI, atomic=False)  # the report folder is atomic
