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
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display on a cluster node or in CI

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from clutterbench.figures import save_figure  # noqa: E402

from .cells import format_setting_value  # noqa: E402
from .labels import direction_label, plural  # noqa: E402
from .stats import wilson_interval  # noqa: E402
from .style import SERIES, SOURCES, STATISTICS, color, display_name  # noqa: E402

__all__ = ["plot_exceedance", "plot_cell_metric", "plot_prediction", "plot_density",
           "plot_force_histograms", "plot_fig18", "plot_sweep", "SWEEP_COLUMNS"]

#: Setting columns a campaign may sweep; with 3 values or more, the report draws its
#: statistics as lines against the swept value (:func:`plot_sweep`).
SWEEP_COLUMNS = ("n_objects", "f_threshold")
_SWEEP_LABELS = {"n_objects": "obstacles", "f_threshold": "force threshold f_thr [N]"}

_DPI = 150
#: The prediction figure's two quantities: greys, not a controller's colour (it is no
#: controller's figure, and C0 is dynamic MPC's everywhere else).
_ERROR, _ACTUAL = "0.25", "0.65"


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 2) if n <= 4 else math.ceil(math.sqrt(n))
    return math.ceil(n / cols), cols


#: Width of one average character of the figures' font, in units of its size: what
#: :func:`_wrap` divides a width by (DejaVu Sans averages about 0.55 em; the rest is slack).
_CHAR_EM = 0.62


def _wrap(text: str, width_in: float, fontsize: float) -> str:
    """``text`` broken into lines that fit ``width_in`` inches at ``fontsize`` points: a
    title wider than its figure is cut at both edges (matplotlib does not wrap it)."""
    chars = max(16, int(width_in * 72 / (_CHAR_EM * fontsize)))
    return "\n".join(textwrap.wrap(text, chars)) or text


def _lines(label: str) -> str:
    """A setting's label one part a line ("foliage (8 trunks, 70 leaves), 5 N" on two):
    split at its commas outside parentheses."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(label):
        depth += (ch == "(") - (ch == ")")
        if label.startswith(", ", i) and depth == 0:
            parts.append(label[start:i])
            start = i + 2
    return "\n".join([*parts, label[start:]])


def _suptitle(fig: Any, text: str, fontsize: float = 11.0) -> None:
    fig.suptitle(_wrap(text, fig.get_figwidth() - 0.2, fontsize), fontsize=fontsize)


def _title(ax: Any, text: str, width_in: float | None = None, fontsize: float = 10.0,
           **kwargs: Any) -> None:
    """A panel title wrapped to ``width_in`` inches (default: its panel's width before the
    layout, which legends beside the panel then narrow: give it for those)."""
    width = width_in or ax.get_position().width * ax.get_figure().get_figwidth()
    ax.set_title(_wrap(text, width, fontsize), fontsize=fontsize, **kwargs)


def _legend_right(ax: Any, fontsize: float = 7.0) -> None:
    """The legend beside its panel, right of it: never over the data (constrained layout
    makes room for it)."""
    ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.02, 1.0),
              borderaxespad=0.0, handlelength=3.0)


def _legend_below(fig: Any, axes: Any, fontsize: float = 7.5) -> None:
    """One legend for every panel, below them all (the panels' handles, each label once)."""
    seen: dict[str, Any] = {}
    for ax in np.ravel(axes):
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(label, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside lower center",
                   ncols=min(len(seen), 3), fontsize=fontsize, handlelength=3.5)


def plot_exceedance(curves: pd.DataFrame, settings: pd.DataFrame, controllers: list[str],
                    path: Path, table1: pd.DataFrame | None = None) -> Path:
    """Fig. 12 from the long table ``curves`` (setting, controller, force, percent_above).

    ``settings`` gives panel order and labels (``label``) and, when present, the
    ``f_threshold`` marked as a dashed line [N]. ``table1`` (its ``setting``,
    ``controller``, ``n_valid`` and ``n_force_samples``) puts each curve's n of trials and
    samples in its legend entry, and names the controllers whose trials touched nothing; a
    panel without a single sample says so.
    """
    counts: dict[tuple[str, str], tuple[int, int]] = {}
    if table1 is not None:
        for r in table1.itertuples(index=False):
            counts[(str(r.setting), str(r.controller))] = (int(r.n_valid),
                                                           int(r.n_force_samples))
    rows, cols = _grid(len(settings))
    # 5 in of axes and 1.9 in of legend beside each panel.
    fig, axes = plt.subplots(rows, cols, figsize=(6.9 * cols, 3.6 * rows), squeeze=False,
                             layout="constrained")
    for ax, (_, s) in zip(axes.flat, settings.iterrows(), strict=False):
        label = str(s["label"])
        sub = curves[curves["setting"] == label]
        drawn = 0
        for i, c in enumerate(controllers):
            n = counts.get((label, c))
            cc = sub[(sub["controller"] == c) & (sub["percent_above"] > 0)]
            style, marker = SERIES[i % len(SERIES)]
            if len(cc):
                text = display_name(c) + (f"\n{plural(n[0], 'trial')}, "
                                          f"{plural(n[1], 'sample')}" if n else "")
                ax.step(cc["force"], cc["percent_above"], where="post", color=color(c),
                        ls=style, label=text)
                drawn += 1
            elif n is not None and n[0] > 0:
                # In the legend all the same: a controller missing from a panel must not
                # look like a controller left out of the campaign.
                ax.plot([], [], color=color(c), ls=style,
                        label=f"{display_name(c)}\n{plural(n[0], 'trial')}, no contact")
        if drawn and "f_threshold" in s:
            ax.axvline(float(s["f_threshold"]), color="0.4", ls="--", lw=1,
                       label=f"threshold {float(s['f_threshold']):g} N")
        if drawn:
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
        else:
            n_trials = sum(v[0] for (lbl, _), v in counts.items() if lbl == label)
            ax.text(0.5, 0.5, "no contact: not one force sample"
                    + (f"\nin {plural(n_trials, 'trial')}" if n_trials else ""),
                    ha="center", va="center", transform=ax.transAxes, fontsize=9,
                    color="0.35")
            ax.set_xticks([])
            ax.set_yticks([])
        ax.set_xlabel("contact force x [N]")
        ax.set_ylabel("samples ≥ x [%]")
        _title(ax, label, 4.6)
        if ax.get_legend_handles_labels()[0]:
            _legend_right(ax)
    for ax in list(axes.flat)[len(settings):]:
        ax.set_visible(False)
    _suptitle(fig, "Percent of contact-force samples at or above x (cf. paper Fig. 12)")
    # Laid out by constrained layout: tight_layout would ignore the legends beside the axes.
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic


def plot_cell_metric(table1: pd.DataFrame, settings: pd.DataFrame, controllers: list[str],
                     value: str, low: str, high: str, ylabel: str, title: str, path: Path,
                     scale: float = 1.0, n_column: str = "n_valid",
                     empty: str = "no trials") -> Path:
    """One point per cell with its interval: settings along x, controllers side by side,
    each point's n (``n_column``: trials, or matched successes) beneath it. A cell whose
    value is undefined is marked where its point would be, saying why (``empty``)."""
    # The axes' width, and 2.4 in for the legend beside them.
    fig, ax = plt.subplots(figsize=(max(5.0, 1.7 * len(settings) + 2) + 2.4, 4.0),
                           layout="constrained")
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
            ax.errorbar(x, y, yerr=[lo, hi], fmt=SERIES[i % len(SERIES)][1], capsize=4,
                        color=color(c), label=display_name(c))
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
    ax.set_xticks(range(len(settings)), [_lines(str(lbl)) for lbl in settings["label"]])
    ax.set_xlim(-0.5, len(settings) - 0.5)
    ax.set_ylabel(ylabel)
    _title(ax, title, fig.get_figwidth() - 0.6, fontsize=11.0)
    ax.grid(True, axis="y", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # not when every cell is empty
        _legend_right(ax, 8.0)
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic


def plot_sweep(table1: pd.DataFrame, column: str, controllers: list[str], path: Path,
               others: list[str], names: Mapping[str, str] | None = None) -> Path:
    """Success rate (with its Wilson interval), 99th percentile force and mean time to
    complete against a swept setting ``column``: one line per controller (colour) and per
    value of the ``others`` setting columns that vary (line style and marker), named in
    one legend below the panels. ``names``: a 3-D world's label by its name
    (:func:`analysis.labels.world_labels`)."""
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 4.6), layout="constrained")
    panels = (("success_rate", "success rate [%]", 100.0),
              ("force_p99", "99th percentile force [N]", 1.0),
              ("time_mean", "mean time to complete [s]\n(matched trials)", 1.0))
    groups = (table1.groupby(others, sort=True) if others
              else [((), table1)])
    names = names or {}
    for g, (key, sub) in enumerate(groups):
        key = key if isinstance(key, tuple) else (key,)
        tag = ", ".join(names.get(str(v), "") or format_setting_value(c, v)
                        for c, v in zip(others, key, strict=True))
        style, marker = SERIES[g % len(SERIES)]
        for c in controllers:
            cc = sub[sub["controller"] == c].sort_values(column)
            if cc.empty:
                continue
            for ax, (col, _, scale) in zip(axes, panels, strict=True):
                ax.plot(cc[column], cc[col] * scale, ls=style, marker=marker,
                        ms=4, color=color(c),
                        label=display_name(c) + (f" ({tag})" if tag else ""))
            axes[0].fill_between(cc[column], cc["success_ci_low"] * 100,
                                 cc["success_ci_high"] * 100, color=color(c), alpha=0.12,
                                 lw=0)
    for ax, (_, ylabel, _) in zip(axes, panels, strict=True):
        ax.set_xlabel(_SWEEP_LABELS.get(column, column))
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    _legend_below(fig, axes)
    n = int(table1["n_valid"].sum())
    _suptitle(fig, f"Against {_SWEEP_LABELS.get(column, column)} ({plural(n, 'trial')}; "
              "shaded: the success rate's Wilson interval)", fontsize=10)
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic


def plot_prediction(summary: pd.DataFrame, path: Path) -> Path:
    """Figs. 8 and 10: top, median |error| with 25th/75th percentile bars per horizon step;
    bottom, median |error| beside median |actual change|; one column per setting."""
    pooled = summary[summary["joint"] == "all"]
    order = [s for s in ("free", "contact") if s in set(pooled["setting"])]
    order += sorted(set(pooled["setting"]) - set(order))
    fig, axes = plt.subplots(2, len(order), figsize=(4.5 * len(order), 7.0), squeeze=False,
                             layout="constrained")
    for k, s in enumerate(order):
        d = pooled[pooled["setting"] == s].sort_values("horizon_step")
        h = d["horizon_step"].to_numpy()
        med = d["error_median"].to_numpy()
        top, bottom = axes[0, k], axes[1, k]
        top.errorbar(h, med, yerr=[med - d["error_p25"], d["error_p75"] - med], fmt="o-",
                     capsize=4, color=_ERROR)
        n = f", n = {int(d['n'].max())} per step" if "n" in d and len(d) else ""
        _title(top, f"{s}: |prediction error|{n}")
        top.set_xlabel("horizon step")
        top.set_ylabel("median |error| [rad]\n(bars: 25th-75th pct)")
        w = 0.38
        bottom.bar(h - w / 2, med, w, color=_ERROR, label="median |error|")
        bottom.bar(h + w / 2, d["actual_median"], w, color=_ACTUAL,
                   label="median |actual change|")
        bottom.set_title(f"{s}: error vs actual change")
        bottom.set_xlabel("horizon step")
        bottom.set_ylabel("[rad]")
        for ax in (top, bottom):
            ax.set_xticks(h)
            ax.grid(True, axis="y", alpha=0.3)
    _legend_below(fig, axes[1], 8.0)  # the bars' two colours, the same in every column
    _suptitle(fig, "Linear prediction model accuracy (cf. paper Figs. 8 and 10)")
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic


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
    fig, axes = plt.subplots(1, len(thresholds), figsize=(5.2 * len(thresholds), 4.4),
                             squeeze=False, sharey=True, layout="constrained")
    for ax, thr in zip(axes[0], thresholds, strict=True):
        sub = merged[merged["f_threshold"] == thr].sort_values("n_objects")
        share = sub.groupby("n_objects")[["feasible_share", "feasible_ci_low",
                                          "feasible_ci_high"]].first()
        ax.fill_between(share.index, 100 * share["feasible_ci_low"],
                        100 * share["feasible_ci_high"], color="0.85")
        ax.plot(share.index, 100 * share["feasible_share"], "k--",
                label="feasible (collision-free path exists)")
        for i, c in enumerate(controllers):
            g = sub[sub["controller"] == c]
            if g.empty:
                continue
            n = g["n_valid"].to_numpy()
            k = np.round(g["success_rate"].to_numpy() * n)
            lo, hi = wilson_interval(k, n)
            y = 100 * g["success_rate"].to_numpy()
            yerr = np.maximum([y - 100 * lo, 100 * hi - y], 0.0)  # rounding, as above
            style, marker = SERIES[i % len(SERIES)]
            ax.errorbar(g["n_objects"], y, yerr=yerr, ls=style, marker=marker,
                        capsize=3, color=color(c), label=display_name(c))
        ax.set_xlabel("fixed obstacles")
        _title(ax, f"threshold {thr:g} N ({plural(int(sub['n_valid'].sum()), 'trial')})")
        ax.set_ylim(0, 102)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("success rate [%]")
    _legend_below(fig, axes, 8.0)
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic


def plot_force_histograms(data: Any, path: Path, safety: float,
                          controllers: list[str] | None = None) -> Path:
    """Fig. 15: histograms of the contact forces of every foliage trial, one panel per
    controller (in ``controllers``' order, the report's), skin and ground truth overlaid in
    their own colours, log counts; f_thr and the safety threshold marked.
    ``data``: :class:`analysis.experiments.SpatialData`."""
    t = data.trials[data.trials["kind"] == "foliage"]
    present = list(dict.fromkeys(t["controller"]))
    ctrls = [c for c in (controllers or []) if c in present]
    ctrls += [c for c in present if c not in ctrls]
    n_panels = max(1, len(ctrls))
    fig, axes = plt.subplots(1, n_panels, figsize=(5.0 * n_panels, 4.3), squeeze=False,
                             sharey=True, layout="constrained")
    top = max(1.0, float(data.skin["force"].max()) if len(data.skin) else 1.0,
              float(data.truth["force"].max()) if len(data.truth) else 1.0)
    bins = np.linspace(0.0, top, 60)
    (skin_colour, skin_name), (truth_colour, truth_name) = SOURCES["skin"], SOURCES["truth"]
    for ax, ctrl in zip(axes[0], ctrls, strict=False):
        keys = set(t.loc[t["controller"] == ctrl, "trial_key"])
        skin = data.skin.loc[data.skin["trial_key"].isin(keys), "force"].to_numpy()
        truth = data.truth.loc[data.truth["trial_key"].isin(keys), "force"].to_numpy()
        ax.hist(skin, bins=bins, color=skin_colour, alpha=0.6, label=skin_name)
        ax.hist(truth, bins=bins, histtype="step", color=truth_colour, lw=1.2,
                label=truth_name)
        for f_thr in sorted(t.loc[t["controller"] == ctrl, "f_threshold"].unique()):
            ax.axvline(f_thr, color="0.3", ls="--", lw=0.8, label=f"f_thr {f_thr:g} N")
        ax.axvline(safety, color="firebrick", ls=":", lw=1.2, label=f"safety {safety:g} N")
        ax.set_yscale("log")
        ax.set_xlabel("contact force [N]")
        # The panel's controller in its colour, as in every other figure.
        _title(ax, f"{display_name(ctrl)}: {plural(len(keys), 'trial')}; samples: "
               f"{skin.size:,} skin, {truth.size:,} truth", color=color(ctrl))
        if not skin.size and not truth.size:
            ax.text(0.5, 0.5, "no contact: not one force sample", ha="center",
                    va="center", transform=ax.transAxes, fontsize=9, color="0.35")
    axes[0][0].set_ylabel("samples")
    _legend_below(fig, axes, 8.0)
    _suptitle(fig, "Contact forces reaching in foliage (paper Fig. 15)")
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic


def plot_fig18(stats: pd.DataFrame, path: Path) -> Path:
    """Fig. 18: maximum, 99th and 50th percentile of the force on the post against f_thr,
    one panel per direction and pooled, ground truth and skin (each its own colour; the
    statistic by line style and marker), with their intervals."""
    directions = list(dict.fromkeys(stats["direction"]))
    fig, axes = plt.subplots(1, len(directions), figsize=(4.4 * len(directions), 4.4),
                             squeeze=False, sharey=True, layout="constrained")
    for ax, direction in zip(axes[0], directions, strict=True):
        for source in ("truth", "skin"):
            colour, source_name = SOURCES[source]
            g = stats[(stats["direction"] == direction) & (stats["source"] == source)]
            g = g.sort_values("f_threshold")
            for name, (ls, marker, label) in STATISTICS.items():
                err = np.vstack([g[name] - g[f"{name}_lo"], g[f"{name}_hi"] - g[name]])
                ax.errorbar(g["f_threshold"], g[name], yerr=np.nan_to_num(err), ls=ls,
                            marker=marker, ms=4, color=colour, capsize=2,
                            label=f"{label}, {source_name}")
        xs = np.sort(stats["f_threshold"].unique())
        ax.plot(xs, xs, color="0.6", ls=(0, (1, 2)), lw=1.0, label="force = f_thr")
        n = int(stats.loc[(stats["direction"] == direction)
                          & (stats["source"] == "truth"), "n_trials"].sum())
        _title(ax, f"{direction_label(direction)} ({plural(n, 'trial')})")
        ax.set_xlabel("f_thr [N]")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("force [N]")
    _legend_below(fig, axes, 8.0)
    _suptitle(fig, "Force on the post against the force threshold (paper Fig. 18)")
    return save_figure(fig, path, _DPI, layout=False, atomic=False)  # the folder is atomic
