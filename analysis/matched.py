"""Time to complete on matched trials: trial i of a setting is the same environment for every
controller (same ``trial_index`` and ``layout_seed``), so times are compared on the trials
that the compared controllers all completed (the paper's "intersection").
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from clutterbench.errors import DatasetError

from .cells import Cells
from .schema import ERROR_OUTCOME, JSON_COLUMNS, RESULT_COLUMNS
from .stats import percentile_interval, rng_for, wilcoxon_paired

__all__ = ["MatchedTimes", "matched_success_times", "intersection_times", "PairTimes",
           "pair_times", "first_clash", "differing_entries", "clash_error"]


#: Columns of a match key: trial i of a setting, the same environment for every controller.
_MATCH_KEY = ["setting", "trial_index", "layout_seed", "controller"]

#: How many differing entries a clash names (a world's parameters may differ in many).
_NAMED = 4


def first_clash(trials: pd.DataFrame, setting_columns: Sequence[str]) -> list[int]:
    """Positions in ``trials`` of the first valid trials that share a match key (their
    setting, trial_index and layout_seed) under one controller name; empty when none do."""
    key = [*setting_columns, "trial_index", "layout_seed", "controller"]
    valid = (trials["outcome"].astype(str) != ERROR_OUTCOME).to_numpy()
    frame = trials.loc[valid, key].set_axis(np.flatnonzero(valid))
    dup = frame.duplicated(keep=False).to_numpy()
    if not dup.any():
        return []
    same = frame.eq(frame.iloc[np.argmax(dup)]).all(axis=1)
    return frame.index[same.to_numpy()].tolist()


def _flat(doc: object, prefix: str) -> dict[str, str]:
    """A JSON document's leaves as ``prefix.key.sub`` → the value as JSON text."""
    if isinstance(doc, dict):
        out: dict[str, str] = {}
        for k, v in doc.items():
            out.update(_flat(v, f"{prefix}.{k}"))
        return out
    return {prefix: json.dumps(doc, sort_keys=True)}


def _entries(row: pd.Series) -> dict[str, str]:
    """A trial row's configuration as text by name: its columns but those of the result,
    the JSON ones spread into their keys (``controller_params.solver``)."""
    out: dict[str, str] = {}
    for c, v in row.items():
        name = str(c)
        if name in RESULT_COLUMNS:
            continue
        if name in JSON_COLUMNS and isinstance(v, str):
            try:
                out.update(_flat(json.loads(v), name))
                continue
            except ValueError:
                pass
        out[name] = "null" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v)
    return out


def differing_entries(rows: pd.DataFrame) -> dict[str, list[str]]:
    """What tells trials apart: each configuration entry (:func:`_entries`) whose values
    differ between ``rows``, and those values (``(absent)`` where a row lacks it)."""
    each = [_entries(r) for _, r in rows.iterrows()]
    names = list(dict.fromkeys(k for e in each for k in e))
    out = {}
    for k in names:
        values = [e.get(k, "(absent)") for e in each]
        if len(set(values)) > 1:
            out[k] = list(dict.fromkeys(values))
    return out


def _short(text: str, width: int = 30) -> str:
    return text if len(text) <= width else text[:width - 1] + "…"


def clash_error(rows: pd.DataFrame, setting_columns: Sequence[str]) -> DatasetError:
    """The refusal of trials that share a match key under one controller name (``rows``,
    with every column at hand), naming the columns that differ between them and the two
    ways out."""
    first = rows.iloc[0]
    setting = ", ".join(f"{c}={first[c]}" for c in setting_columns)
    where = (f"controller {first['controller']!r} has several trials with trial_index="
             f"{first['trial_index']} layout_seed={first['layout_seed']} in one setting "
             f"({setting})")
    diff = differing_entries(rows)
    if diff:
        named = [f"{k} ({' / '.join(_short(v) for v in vs)})"
                 for k, vs in list(diff.items())[:_NAMED]]
        more = f" and {len(diff) - _NAMED} more" if len(diff) > _NAMED else ""
        what = f"; its {len(rows)} differ in {', '.join(named)}{more}"
    else:
        what = f"; its {len(rows)} differ in no stored column but trial_key"
    fix = ("; run each configuration under its own controller.name=<name> (its trials are "
           "run again under that name)")
    # A plain column may become a setting; a controller's own (its kind, its parameters)
    # would put each controller in a setting of its own, with nothing to compare.
    splits = [k for k in diff if "." not in k and k != "controller_kind"]
    if splits:
        fix += (", or tell them apart in the report: "
                f"report.setting_columns=[{','.join([*setting_columns, *splits])}]")
    return DatasetError(where + what + fix)


def matched_success_times(trials: pd.DataFrame, cells: Cells) -> pd.DataFrame:
    """Wide table of times to complete: one row per (setting, trial_index, layout_seed),
    one column per controller; NaN where that controller did not complete the trial or has
    no valid trial there. Error trials are left out.

    Raises:
        DatasetError: a controller has two valid trials with the same match key in a setting
            (e.g. two parameter sets under one controller name), naming what differs
            between them among the columns of ``trials``
            (:func:`analysis.load.load_dataset` refuses them first, naming every column).
    """
    clash = first_clash(trials, cells.setting_columns)
    if clash:
        raise clash_error(trials.iloc[clash], cells.setting_columns)
    v = cells.valid
    frame = pd.DataFrame(
        {
            "setting": cells.trial_setting[v],
            "trial_index": trials["trial_index"].to_numpy()[v],
            "layout_seed": trials["layout_seed"].to_numpy()[v],
            "controller": trials["controller"].astype(str).to_numpy()[v],
            "time": np.where(
                trials["success"].to_numpy()[v], trials["time_to_complete"].to_numpy()[v], np.nan
            ),
        }
    )
    wide = frame.set_index(_MATCH_KEY)["time"].unstack("controller")
    return wide.reindex(columns=[c for c in cells.controllers if c in wide.columns])


@dataclass(frozen=True)
class MatchedTimes:
    """Mean time to complete of each controller of one setting over the trials all of them
    completed.

    Attributes:
        n: number of such trials.
        mean: per controller, mean time [s] (NaN when n == 0).
        ci: per controller, bootstrap interval of the mean (low, high) [s].
    """

    n: int
    mean: dict[str, float]
    ci: dict[str, tuple[float, float]]


def _bootstrap_means(
    x: np.ndarray, rng: np.random.Generator, n_resamples: int
) -> np.ndarray:
    """Means of paired resamples of the rows of x (n, k) -> (n_resamples, k)."""
    idx = rng.integers(0, x.shape[0], size=(n_resamples, x.shape[0]))
    return x[idx].mean(axis=1)


def intersection_times(
    wide: pd.DataFrame,
    setting: int,
    controllers: Sequence[str],
    *,
    seed: int,
    n_resamples: int,
    confidence: float,
    identity: Sequence[object] = (),
) -> MatchedTimes:
    """Mean times over the trials of ``setting`` that every one of ``controllers`` completed.

    Resampling draws matched trials (rows), so all controllers' means move together.
    """
    ctrls = [c for c in controllers if c in wide.columns]
    nan2 = (np.nan, np.nan)
    if setting not in wide.index.get_level_values("setting") or not ctrls:
        return MatchedTimes(0, {c: np.nan for c in controllers}, {c: nan2 for c in controllers})
    x = wide.xs(setting, level="setting")[ctrls].to_numpy(float)
    x = x[np.all(np.isfinite(x), axis=1)]
    if x.shape[0] == 0:
        return MatchedTimes(0, {c: np.nan for c in controllers}, {c: nan2 for c in controllers})
    mean = dict(zip(ctrls, x.mean(axis=0).tolist(), strict=True))
    ci: dict[str, tuple[float, float]] = {c: nan2 for c in ctrls}
    if n_resamples > 0:
        reps = _bootstrap_means(x, rng_for(seed, ("times", *identity)), n_resamples)
        ci = {c: percentile_interval(reps[:, i], confidence) for i, c in enumerate(ctrls)}
    return MatchedTimes(int(x.shape[0]), mean, ci)


@dataclass(frozen=True)
class PairTimes:
    """Times of controllers a and b of one setting over the trials both completed.

    Attributes:
        n: number of such trials.
        mean_a, mean_b: mean times [s].
        speedup: mean_b / mean_a, how many times faster a is than b (NaN when n == 0).
        speedup_ci: paired-bootstrap interval of the speed-up.
        wilcoxon_p: two-sided Wilcoxon signed-rank p-value of the paired times.
    """

    n: int
    mean_a: float
    mean_b: float
    speedup: float
    speedup_ci: tuple[float, float]
    wilcoxon_p: float


def pair_times(
    wide: pd.DataFrame,
    setting: int,
    a: str,
    b: str,
    *,
    seed: int,
    n_resamples: int,
    confidence: float,
    identity: Sequence[object] = (),
) -> PairTimes:
    """Speed-up of a over b and the paired Wilcoxon test, on their pairwise intersection."""
    empty = PairTimes(0, np.nan, np.nan, np.nan, (np.nan, np.nan), np.nan)
    if a not in wide.columns or b not in wide.columns:
        return empty
    if setting not in wide.index.get_level_values("setting"):
        return empty
    x = wide.xs(setting, level="setting")[[a, b]].to_numpy(float)
    x = x[np.all(np.isfinite(x), axis=1)]
    if x.shape[0] == 0:
        return empty
    mean_a, mean_b = x.mean(axis=0)
    ci = (np.nan, np.nan)
    if n_resamples > 0:
        reps = _bootstrap_means(x, rng_for(seed, ("speedup", *identity)), n_resamples)
        with np.errstate(divide="ignore", invalid="ignore"):
            ci = percentile_interval(reps[:, 1] / reps[:, 0], confidence)
    speedup = float(mean_b / mean_a) if mean_a > 0 else np.nan
    return PairTimes(int(x.shape[0]), float(mean_a), float(mean_b), speedup, ci,
                     wilcoxon_paired(x[:, 0], x[:, 1]))
