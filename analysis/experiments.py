"""The paper's §7 and §8 experiments in a report: Table 2 and Fig. 15 (reaching in foliage),
Fig. 18 (the force tests against one post), Table 3 (the multi-contact tests).

Each is a :class:`Section` of :data:`SECTIONS`: which trials it reads (by the trials'
``world`` column: the 3-D arrangement's name, ``world.space.name``), what it computes and
writes. A store holds any of them; the report writes those whose trials it finds. Adding an
experiment's section is one :class:`Section` and one line in :data:`SECTIONS`.

Every statistic comes with its interval at ``report.confidence``: Wilson for rates, and for
means and percentiles a bootstrap that resamples whole trials (the samples of one trial are
strongly correlated, so resampling samples would understate the spread). Forces are the
skin's (taxels above the noise threshold) and the simulator's ground truth (the resultant
force each body exerts on the arm, per control tick: the ``truth`` table), the latter as a
force–torque sensor under each post measured it in §8.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from clutterbench import dataset as ds

from .labels import plural
from .options import ReportOptions
from .stats import rng_for, wilson_interval

__all__ = ["Section", "SECTIONS", "SpatialData", "load_spatial", "write_sections",
           "table2", "fig18", "fig18_correlation", "table3", "cluster_bootstrap", "markdown"]

#: The paper's Table 2 (DARCI, 105 reaches in foliage, dynamic MPC) and §7.4's figures.
PAPER_TABLE2: dict[str, str] = {
    "success": "85.7 % (90/105)",
    "safety": "0 times",
    "avg_max_all": "0.9",
    "avg_max_over": "8.8",
    "avg_all": "1.6",
    "avg_over": "8.1",
    "time_all": "5.5",
    "time_success": "3.0",
    "path_success": "0.35",
    "speed_success": "22.2",
    "speed_all": "12.5",
    "max": "13.9",
}

#: The paper's Table 3: per multi-contact test, 99th percentile, mean of all forces, mean and
#: maximum of per-trial maxima [N] (force–torque sensors, 20 trials each).
PAPER_TABLE3: dict[int, tuple[float, float, float, float]] = {
    1: (8.6, 2.5, 8.1, 10.0), 2: (15.9, 7.5, 13.8, 25.3), 3: (18.3, 5.1, 13.3, 28.1)}


@dataclass(frozen=True)
class SpatialData:
    """The 3-D trials of a report and their samples.

    Attributes:
        trials: one row per valid trial (errors dropped): trial_key, world, kind (the
            world's ``space.kind``), controller, f_threshold, success, duration,
            time_to_complete, path_length, max_force, max_force_truth.
        skin: force samples, columns trial_key, force [N].
        truth: ground-truth samples, columns trial_key, tick, body, force [N].
    """

    trials: pd.DataFrame
    skin: pd.DataFrame
    truth: pd.DataFrame


_TRIAL_COLUMNS = ["trial_key", "world", "controller", "f_threshold", "outcome", "success",
                  "duration", "time_to_complete", "path_length", "max_force",
                  "max_force_truth", "world_params"]


def load_spatial(root: str | Path, keys: Sequence[str]) -> SpatialData | None:
    """The 3-D trials among ``keys`` (the report's trials, after its revision and duplicate
    rules) with their samples; None when the store has none (or parts older than the
    ``world`` column)."""
    files = ds.trial_parts(root)
    if not files or not all("world" in ds.read_part_schema(f).names for f in files):
        return None
    t = ds.read_trials(root, _TRIAL_COLUMNS).to_pandas()
    t = t[t["trial_key"].isin(set(keys)) & (t["world"] != "planar")
          & (t["outcome"] != ds.Outcome.ERROR)]
    t = t[ds.first_of_each(t["trial_key"].to_numpy(object))]
    if t.empty:
        return None
    t = t.assign(kind=[json.loads(w).get("space", {}).get("kind", "foliage")
                       for w in t["world_params"]]).drop(columns=["world_params", "outcome"])
    t = t.reset_index(drop=True)
    wanted = list(t["trial_key"])
    skin = ds.read_forces(root, wanted).to_pandas()
    truth = ds.read_truth(root, wanted).to_pandas()
    for frame in (skin, truth):
        frame["trial_key"] = frame["trial_key"].astype(str)
    truth["body"] = truth["body"].astype(str)
    return SpatialData(t, skin, truth)


def cluster_bootstrap(values: Sequence[np.ndarray], stat: Callable[[np.ndarray], float],
                      rng: np.random.Generator, n_resamples: int, confidence: float
                      ) -> tuple[float, float, float]:
    """``stat`` of the pooled samples and its bootstrap interval resampling whole clusters
    (trials): ``values[i]`` are cluster i's samples. NaN where there are none."""
    parts = [np.asarray(v, float) for v in values]
    pooled = np.concatenate(parts) if parts else np.zeros(0)
    if pooled.size == 0:
        return float("nan"), float("nan"), float("nan")
    est = float(stat(pooled))
    if n_resamples == 0 or len(parts) < 2:
        return est, float("nan"), float("nan")
    reps = np.empty(n_resamples)
    for r in range(n_resamples):
        pick = rng.integers(0, len(parts), len(parts))
        sample = np.concatenate([parts[i] for i in pick])
        reps[r] = stat(sample) if sample.size else np.nan
    a = (1 - confidence) / 2
    lo, hi = np.nanquantile(reps, [a, 1 - a])
    return est, float(lo), float(hi)


def _fmt(est: float, lo: float = float("nan"), hi: float = float("nan"), digits: int = 1,
         scale: float = 1.0, why: str = "no samples") -> str:
    """``est [lo, hi]``, or ``n/a: <why>`` where it is undefined: a reader must not have to
    guess whether n/a means no data or a failure."""
    if not np.isfinite(est):
        return f"n/a: {why}"
    text = f"{est * scale:.{digits}f}"
    if np.isfinite(lo) and np.isfinite(hi):
        text += f" [{lo * scale:.{digits}f}, {hi * scale:.{digits}f}]"
    return text


def _per_trial(samples: pd.DataFrame, keys: Sequence[str]) -> list[np.ndarray]:
    """Each trial's sample forces, in the order of ``keys`` (empty arrays for none)."""
    groups = {k: g.to_numpy(float) for k, g in samples.groupby("trial_key")["force"]}
    return [groups.get(k, np.zeros(0)) for k in keys]


def _force_rows(per: list[np.ndarray], f_thr: float, safety: float,
                rng: np.random.Generator, opts: ReportOptions) -> dict[str, str]:
    """Table 2's force rows of one controller from per-trial samples."""
    n, conf = opts.n_resamples, opts.confidence
    maxima = [np.array([v.max() if v.size else 0.0]) for v in per]
    over = [m for m in maxima if m[0] > f_thr]
    above = [v[v > f_thr] for v in per]
    n_safe = sum(bool(v.size and v.max() > safety) for v in per)
    samples_safe = int(sum(int((v > safety).sum()) for v in per))
    top = max((float(v.max()) for v in per if v.size), default=float("nan"))
    return {
        "safety": f"{plural(n_safe, 'trial')} ({plural(samples_safe, 'sample')})",
        "avg_max_all": _fmt(*cluster_bootstrap(maxima, np.mean, rng, n, conf),
                            why="no trials"),
        "avg_max_over": (_fmt(*cluster_bootstrap(over, np.mean, rng, n, conf),
                              why="no trial's maximum above f_thresh")
                         + ("" if not over else f" (n={len(over)})")),
        "avg_all": _fmt(*cluster_bootstrap(per, np.mean, rng, n, conf),
                        why="no contact in any trial"),
        "avg_over": _fmt(*cluster_bootstrap([a for a in above if a.size], np.mean, rng, n,
                                            conf), why="no sample above f_thresh"),
        "max": _fmt(top, why="no contact in any trial"),
    }


def _mean_ci(x: np.ndarray, rng: np.random.Generator, opts: ReportOptions
             ) -> tuple[float, float, float]:
    return cluster_bootstrap([np.array([v]) for v in x], np.mean, rng, opts.n_resamples,
                             opts.confidence)


_TABLE2_ROWS = [
    ("success", "Success rate"),
    ("safety", "Exceeded safety threshold ({safety:g} N)"),
    ("avg_max_all", "Avg. max. of all contact forces [N]"),
    ("avg_max_over", "Avg. max. of contact forces over f_thresh [N]"),
    ("avg_all", "Avg. of all contact forces [N]"),
    ("avg_over", "Avg. of contact forces over f_thresh [N]"),
    ("max", "Maximum contact force [N]"),
    ("time_all", "Avg. time to complete all trials [s]"),
    ("time_success", "Avg. time to complete successful trials [s]"),
    ("path_success", "Avg. hand path on successes [m]"),
    ("speed_success", "Avg. hand speed on successes [cm/s]"),
    ("speed_all", "Avg. hand speed, all trials [cm/s]"),
]


def table2(data: SpatialData, opts: ReportOptions, safety: float) -> pd.DataFrame:
    """Table 2 for every foliage world, threshold and controller: rows as the paper's, the
    skin's force rows and the ground truth's (``truth:`` rows), and the paper's column."""
    t = data.trials[data.trials["kind"] == "foliage"]
    columns: dict[str, dict[str, str]] = {}
    for (world, f_thr, ctrl), g in t.groupby(["world", "f_threshold", "controller"]):
        rng = rng_for(opts.seed, ("table2", world, f_thr, ctrl))
        keys = list(g["trial_key"])
        k, n = int(g["success"].sum()), len(g)
        lo, hi = wilson_interval(k, n, opts.confidence)
        succ = g[g["success"]]
        col = {"success": f"{100 * k / n:.1f} % [{100 * float(lo):.1f}, "
                          f"{100 * float(hi):.1f}] ({k}/{n})"}
        col |= _force_rows(_per_trial(data.skin, keys), f_thr, safety, rng, opts)
        truth = data.truth[data.truth["trial_key"].isin(keys)]
        col |= {f"truth:{k2}": v for k2, v in
                _force_rows(_per_trial(truth, keys), f_thr, safety, rng, opts).items()}
        # A goal within the success radius of the start succeeds at t = 0: no speed.
        moved, moved_all = succ[succ["duration"] > 0], g[g["duration"] > 0]
        speed = moved["path_length"] / moved["duration"]
        col |= {
            "time_all": _fmt(*_mean_ci(g["duration"].to_numpy(), rng, opts), digits=2),
            "time_success": _fmt(*_mean_ci(succ["time_to_complete"].to_numpy(), rng, opts),
                                 digits=2, why="no successes"),
            "path_success": _fmt(*_mean_ci(succ["path_length"].to_numpy(), rng, opts),
                                 digits=3, why="no successes"),
            "speed_success": _fmt(*_mean_ci(speed.to_numpy(), rng, opts), scale=100.0,
                                  why="no success that moved"),
            "speed_all": _fmt(*_mean_ci((moved_all["path_length"]
                                         / moved_all["duration"]).to_numpy(), rng, opts),
                              scale=100.0, why="no trial that moved"),
        }
        columns[f"{ctrl} ({world}, {f_thr:g} N)"] = col
    rows = []
    for key, label in _TABLE2_ROWS:
        rows.append((key, label.format(safety=safety)))
        if key in ("safety", "avg_max_all", "avg_max_over", "avg_all", "avg_over", "max"):
            rows.append((f"truth:{key}", "  ground truth: " + label.format(safety=safety)))
    frame = pd.DataFrame({name: [col.get(k, "") for k, _ in rows]
                          for name, col in columns.items()},
                         index=[label for _, label in rows])
    frame["paper (DARCI, dynamic MPC)"] = [PAPER_TABLE2.get(k, "") for k, _ in rows]
    return frame


def _percentiles(per: list[np.ndarray], rng: np.random.Generator, opts: ReportOptions
                 ) -> dict[str, tuple[float, float, float]]:
    n, conf = opts.n_resamples, opts.confidence
    return {"max": cluster_bootstrap(per, np.max, rng, n, conf),
            "p99": cluster_bootstrap(per, lambda v: np.percentile(v, 99), rng, n, conf),
            "p50": cluster_bootstrap(per, np.median, rng, n, conf)}


def _on_posts(truth: pd.DataFrame) -> pd.DataFrame:
    return truth[truth["body"].str.startswith("post")]


def fig18(data: SpatialData, opts: ReportOptions) -> pd.DataFrame:
    """Fig. 18's statistics: maximum, 99th and 50th percentile of the force on the post
    (ground truth) and of the skin's, per direction (world ``post_*``) and pooled, per
    threshold; one row per (source, direction, f_thr) with n trials and samples."""
    t = data.trials[data.trials["world"].str.startswith("post_")]
    out = []
    posts = _on_posts(data.truth)
    for direction in [*sorted(t["world"].unique()), "pooled"]:
        here = t if direction == "pooled" else t[t["world"] == direction]
        for f_thr, g in here.groupby("f_threshold"):
            keys = list(g["trial_key"])
            rng = rng_for(opts.seed, ("fig18", direction, f_thr))
            for source, samples in (("truth", posts), ("skin", data.skin)):
                per = _per_trial(samples[samples["trial_key"].isin(keys)], keys)
                row = {"source": source, "direction": direction, "f_threshold": f_thr,
                       "n_trials": len(keys), "n_samples": int(sum(v.size for v in per)),
                       "success_rate": float(g["success"].mean())}
                for name, (est, lo, hi) in _percentiles(per, rng, opts).items():
                    row |= {name: est, f"{name}_lo": lo, f"{name}_hi": hi}
                out.append(row)
    return pd.DataFrame(out)


#: Thresholds with samples that a correlation needs: through two points any line fits.
MIN_THRESHOLDS = 3


def fig18_correlation(stats: pd.DataFrame) -> pd.DataFrame:
    """Pearson's r of the 99th percentile against f_thr, per source and direction (the
    paper: 0.99975 for the pooled ground truth), and ``why`` r is undefined where it is
    (empty where it is not)."""
    rows = []
    for (source, direction), g in stats.groupby(["source", "direction"], sort=False):
        ok = g.dropna(subset=["p99"])
        r, why = float("nan"), ""
        if ok["f_threshold"].nunique() < MIN_THRESHOLDS:
            why = (f"{plural(ok['f_threshold'].nunique(), 'threshold')} with samples; "
                   f"r needs {MIN_THRESHOLDS}")
        elif ok["p99"].std() == 0:
            why = (f"the 99th percentile is {float(ok['p99'].iloc[0]):.2f} N at every "
                   "threshold: it does not vary, so r is undefined")
        else:
            r = float(np.corrcoef(ok["f_threshold"], ok["p99"])[0, 1])
        rows.append({"source": source, "direction": direction, "r_p99": r,
                     "thresholds": len(ok), "why": why})
    return pd.DataFrame(rows)


def table3(data: SpatialData, opts: ReportOptions) -> pd.DataFrame:
    """Table 3 per multi-contact test (worlds ``multicontact_<i>``): 99th percentile, mean
    of all forces, mean and maximum of per-trial maxima, from the ground truth (the force
    on each post) and from the skin, beside the paper's."""
    t = data.trials[data.trials["world"].str.startswith("multicontact_")]
    posts = _on_posts(data.truth)
    rows = []
    for world, g in t.groupby("world"):
        keys = list(g["trial_key"])
        rng = rng_for(opts.seed, ("table3", world))
        test = int(world.rsplit("_", 1)[1]) if world.rsplit("_", 1)[1].isdigit() else 0
        paper = PAPER_TABLE3.get(test, (np.nan,) * 4)
        for source, samples in (("truth", posts), ("skin", data.skin)):
            per = _per_trial(samples[samples["trial_key"].isin(keys)], keys)
            maxima = [np.array([v.max()]) for v in per if v.size]
            n, conf = opts.n_resamples, opts.confidence
            p99 = cluster_bootstrap(per, lambda v: np.percentile(v, 99), rng, n, conf)
            mean = cluster_bootstrap(per, np.mean, rng, n, conf)
            mmax = cluster_bootstrap(maxima, np.mean, rng, n, conf)
            top = max((float(m[0]) for m in maxima), default=float("nan"))
            # §8.2: two taxels pressing one post let the post read up to twice f_thr while
            # each taxel stays at f_thr; the share of post samples within 2 f_thr says how
            # much of the ground truth that explains.
            pooled = np.concatenate(per) if per else np.zeros(0)
            f_thr = float(g["f_threshold"].iloc[0])
            within = float(np.mean(pooled <= 2 * f_thr)) if pooled.size else float("nan")
            above, explained = _two_taxels(samples[samples["trial_key"].isin(keys)], f_thr,
                                           source == "truth")
            rows.append({"test": world, "source": source, "n_trials": len(keys),
                         "success_rate": float(g["success"].mean()),
                         "p99": p99, "mean": mean, "mean_max": mmax, "max_max": top,
                         "share_within_2fthr": within, "share_above_fthr": above,
                         "share_explained": explained, "paper": paper})
    return pd.DataFrame(rows)


def _two_taxels(samples: pd.DataFrame, f_thr: float, is_truth: bool) -> tuple[float, float]:
    """§8.2's explanation, on a post's ground-truth samples: the share of samples above
    f_thr, and of those the share the skin saw as several taxels none of which read more
    than f_thr (the controller holding each taxel at the threshold while the post, pressed
    by two or more, reads up to a multiple of it). NaN for the skin's own samples, or for
    stores whose truth table lacks the taxel columns."""
    if not is_truth or "taxels" not in samples or samples["taxels"].isna().all():
        return float("nan"), float("nan")
    f = samples["force"].to_numpy(float)
    above = f > f_thr
    if not above.any():
        return 0.0, float("nan")
    several = (samples["taxels"].to_numpy() >= 2) & (samples["taxel_max"].to_numpy() <= f_thr)
    return float(above.mean()), float((above & several).sum() / above.sum())


def _table3_display(t3: pd.DataFrame) -> pd.DataFrame:
    rows = {}
    for _, r in t3.iterrows():
        p = r["paper"]
        rows[f"{r['test']} ({r['source']}, {plural(r['n_trials'], 'trial')})"] = {
            "99th pct [N]": _fmt(*r["p99"]) + (f" (paper {p[0]:g})" if r["source"] ==
                                                "truth" else ""),
            "mean of all [N]": _fmt(*r["mean"]) + (f" (paper {p[1]:g})" if r["source"] ==
                                                    "truth" else ""),
            "mean of maxima [N]": _fmt(*r["mean_max"]) + (f" (paper {p[2]:g})" if
                                                          r["source"] == "truth" else ""),
            "max of maxima [N]": _fmt(r["max_max"]) + (f" (paper {p[3]:g})" if
                                                       r["source"] == "truth" else ""),
            "≤ 2 f_thr": f"{100 * r['share_within_2fthr']:.1f} %",
            "> f_thr (of which: ≥ 2 taxels, each ≤ f_thr)":
                (f"{100 * r['share_above_fthr']:.1f} % ({_pct(r['share_explained'])})"
                 if np.isfinite(r["share_above_fthr"]) else ""),
            "success": f"{100 * r['success_rate']:.0f} %",
        }
    return pd.DataFrame(rows).T


def _pct(x: float, why: str = "no sample above f_thr") -> str:
    return f"n/a: {why}" if not np.isfinite(x) else f"{100 * x:.0f} %"


def _fig18_display(stats: pd.DataFrame) -> pd.DataFrame:
    rows = {}
    for _, r in stats.iterrows():
        why = "no contact" if r["source"] == "skin" else "the post was not touched"
        rows[f"{r['source']} | {r['direction']} | {r['f_threshold']:g} N"] = {
            "trials (samples)": f"{r['n_trials']} ({r['n_samples']})",
            "max [N]": _fmt(r["max"], r["max_lo"], r["max_hi"], why=why),
            "99th pct [N]": _fmt(r["p99"], r["p99_lo"], r["p99_hi"], why=why),
            "50th pct [N]": _fmt(r["p50"], r["p50_lo"], r["p50_hi"], why=why),
            "success": f"{100 * r['success_rate']:.0f} %",
        }
    return pd.DataFrame(rows).T


def _correlation_display(corr: pd.DataFrame) -> pd.DataFrame:
    """The correlation table with each undefined r's reason in its cell."""
    shown = corr.drop(columns=["why"]).astype({"r_p99": object})
    shown["r_p99"] = [f"{r:.5f}" if np.isfinite(r) else f"n/a: {why}"
                      for r, why in zip(corr["r_p99"], corr["why"], strict=True)]
    return shown


def markdown(frame: pd.DataFrame, index: bool = True, floatfmt: str = ".5f") -> str:
    """A DataFrame as a Markdown table (the index as the first column when ``index``)."""
    def cell(v: object) -> str:
        if isinstance(v, float):
            return "n/a" if not np.isfinite(v) else format(v, floatfmt)
        return str(v).replace("|", "\\|")

    head = ([str(frame.index.name or "")] if index else []) + [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for label, row in zip(frame.index, frame.itertuples(index=False), strict=True):
        cells = ([cell(label)] if index else []) + [cell(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class Section:
    """One experiment's part of the report.

    Attributes:
        name: file stem of what it writes (``<name>.md``, ``<name>.csv``, figures).
        title: its heading in report.md.
        applies: whether the report's 3-D trials hold this experiment's.
        write: computes and writes it into the report folder; returns its Markdown and the
            files it wrote.
    """

    name: str
    title: str
    applies: Callable[[pd.DataFrame], bool]
    write: Callable[[SpatialData, Path, ReportOptions], tuple[str, list[Path]]]


def _write_table2(data: SpatialData, out: Path, opts: ReportOptions
                  ) -> tuple[str, list[Path]]:
    frame = table2(data, opts, opts.safety_threshold)
    files = [out / "table2.csv"]
    frame.to_csv(files[0])
    md = [markdown(frame), "",
          "Intervals: Wilson for the success rate, otherwise a bootstrap over whole trials "
          f"({opts.n_resamples} resamples, {opts.confidence:.0%}). Skin forces are taxel "
          "readings above the noise threshold at every control tick; ground-truth rows are "
          "the simulator's resultant force of each body on the arm per tick (above the same "
          "threshold). 'Avg. max. of all' counts a trial without contact as 0 N, as the "
          "paper's 0.9 N does; 'over f_thresh' averages the maxima of the trials whose "
          "maximum exceeded it. Hand speeds: path length over duration per trial, trials "
          "ending at t = 0 (a goal within the success radius of the start) left out. "
          "Paper: DARCI's 105 reaches with dynamic MPC (§7.4)."]
    if opts.figures:
        from . import figures as fig

        files.append(fig.plot_force_histograms(data, out / "fig15_force_histogram.png",
                                               opts.safety_threshold,
                                               list(opts.controllers or ())))
        md += ["", "![Fig. 15](fig15_force_histogram.png)"]
    return "\n".join(md), files


def _write_fig18(data: SpatialData, out: Path, opts: ReportOptions) -> tuple[str, list[Path]]:
    stats = fig18(data, opts)
    corr = fig18_correlation(stats)
    files = [out / "fig18.csv", out / "fig18_correlation.csv"]
    stats.to_csv(files[0], index=False)
    corr.to_csv(files[1], index=False)
    md = [markdown(_fig18_display(stats)), "",
          "Correlation of the 99th percentile with f_thresh (paper, pooled ground truth: "
          "0.99975):", "", markdown(_correlation_display(corr), index=False), "",
          "Ground truth: the resultant force of the post on the arm at every control tick "
          "(what §8's force–torque sensor under the post measured); skin: taxel readings."]
    if opts.figures:
        from . import figures as fig

        files.append(fig.plot_fig18(stats, out / "fig18_post_forces.png"))
        md += ["", "![Fig. 18](fig18_post_forces.png)"]
    return "\n".join(md), files


def _write_table3(data: SpatialData, out: Path, opts: ReportOptions
                  ) -> tuple[str, list[Path]]:
    t3 = table3(data, opts)
    display = _table3_display(t3)
    files = [out / "table3.csv"]
    display.to_csv(files[0])
    md = [markdown(display), "",
          "Ground truth: the resultant force of each post on the arm per control tick "
          "(one force–torque sensor per post, as in §8.2); the paper's values in brackets "
          "are its Table 3. '≤ 2 f_thr': the share of the samples at or below twice the "
          "threshold, what two taxels each holding f_thr on one post can explain (§8.2); "
          "'> f_thr': the share above the threshold, and of those the share the skin saw "
          "as two or more taxels on that post none above f_thr (the paper's explanation: "
          "the controller held every taxel's force while the post read more)."]
    return "\n".join(md), files


#: The experiment sections, in report order.
SECTIONS: tuple[Section, ...] = (
    Section("table2", "Table 2: reaching in foliage (paper §7)",
            lambda t: bool((t["kind"] == "foliage").any()), _write_table2),
    Section("fig18", "Fig. 18: force tests against one post (paper §8.1)",
            lambda t: bool(t["world"].str.startswith("post_").any()), _write_fig18),
    Section("table3", "Table 3: multi-contact tests (paper §8.2)",
            lambda t: bool(t["world"].str.startswith("multicontact_").any()),
            _write_table3),
)


def write_sections(out: Path, root: str | Path, keys: Sequence[str], opts: ReportOptions
                   ) -> tuple[str, list[Path]]:
    """Every section whose trials the report holds: their Markdown (empty when none) and
    the files written."""
    data = load_spatial(root, keys)
    if data is None:
        return "", []
    parts, files = [], []
    for section in SECTIONS:
        if section.applies(data.trials):
            md, written = section.write(data, out, opts)
            parts += [f"## {section.title}", "", md, ""]
            files += written
    return "\n".join(parts), files
