"""The equivalence check of a re-baseline: do two arithmetics give the same Table 1?

A change of the controllers' arithmetic (another QP solver, other settings) changes trials:
clutter is chaotic, so a last-digit change of one command already moves some outcomes. Such
a change therefore lands not bit for bit but with this check (docs/benchmarks.md, "The
re-baseline rule"), on three stores of the same campaign (same cells, trial indices,
layouts and goals):

- ``old``: the old arithmetic; ``new``: the new one;
- ``floor``: the old arithmetic with every command scaled by 1 + 1e-15
  (``controller.params.perturb``), which shows how much a change that is *known* to be
  harmless moves the trials: the noise floor.

Two criteria, on the trials valid (no error row) in every store:

1. **Table 1's statistics.** For every cell (controller × setting) and each statistic of
   Table 1 (success rate, the force percentiles, the maximum force, the mean time to complete
   on the trials every controller of the setting completed), the change new − old is
   bootstrapped *paired*: each replicate redraws the setting's layouts (the independent
   units, as the report's intervals do) and recomputes the statistic in both stores on the
   same draw. The criterion holds when 0 lies in the interval of the change. With K such
   tests, each interval is at level 1 − (1 − ``level``)/K (Bonferroni), so that an
   equivalent change passes all of them with probability ≥ ``level``; at K = 40, a plain
   95 % per test would fail an equivalent change most of the time.
2. **Per-trial outcome agreement.** The share of trials whose outcome (success, stuck, …)
   is the same in ``new`` as in ``old`` must not be lower than the share that is the same in
   ``floor``: per cell, the criterion fails when the paired interval of
   agree(new) − agree(floor) lies wholly below 0 (same level as above); pooled over every
   cell, when an exact one-sided McNemar test on the trials where exactly one of ``new``
   and ``floor`` left the old outcome says ``new`` leaves it more often (p below the same
   per-test level, as one more test of the family).

The same Table 1 check is also run on ``floor`` against ``old``: a harmless change must pass
it, which shows the check is not too strict for this campaign. Reads the datasets only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from clutterbench.errors import DatasetError

from .forces import below_tail, exact_percentiles, replicate_percentiles, tail_counts
from .load import Dataset, read_grouped_forces
from .stats import percentile_interval, resample_counts, rng_for
from .table1 import percentile_column

__all__ = ["Change", "Equivalence", "Pooled", "check_equivalence", "equivalence_markdown",
           "table1_statistics"]

#: The trial columns that make a trial the same trial in every store.
MATCH = ("controller", "n_objects", "f_threshold", "trial_index", "layout_seed")
#: The columns that make a setting (the trials every controller runs).
SETTING = ("n_objects", "f_threshold")


def table1_statistics(percentiles: Sequence[float]) -> tuple[str, ...]:
    """Table 1's statistics, in its column names (:mod:`analysis.table1`)."""
    return ("success_rate", *(percentile_column(q) for q in percentiles), "force_max",
            "time_mean")


@dataclass(frozen=True)
class Change:
    """One statistic of one cell in both stores, and its paired-bootstrap interval.

    Attributes:
        controller, n_objects, f_threshold: the cell.
        statistic: a Table 1 column name (``success_rate``, ``force_p99``, …, ``agreement``).
        old, new: the statistic in each store (for ``agreement``: agree(floor), agree(new)).
        low, high: interval of new − old at the check's per-test level.
        passed: the criterion (module docstring).
    """

    controller: str
    n_objects: int
    f_threshold: float
    statistic: str
    old: float
    new: float
    low: float
    high: float
    passed: bool

    @property
    def change(self) -> float:
        return self.new - self.old


@dataclass(frozen=True)
class Pooled:
    """Outcome agreement pooled over every cell: trials whose outcome differs from the old
    store's in ``new`` and in ``floor``, those where only one of them differs, and the
    exact one-sided McNemar p-value that ``new`` differs more often."""

    n: int
    changed_new: int
    changed_floor: int
    only_new: int
    only_floor: int
    p_value: float
    passed: bool


@dataclass(frozen=True)
class Equivalence:
    """The check's result: every change, the calibration on the floor store, the verdict."""

    changes: list[Change]
    floor_changes: list[Change]
    n_trials: dict[tuple[str, int, float], int]
    level: float
    per_test_level: float
    pooled: Pooled

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.changes) and self.pooled.passed

    @property
    def floor_passed(self) -> bool:
        return all(c.passed for c in self.floor_changes)


@dataclass(frozen=True)
class _Cell:
    """One cell's matched trials in one store: rows in trial_index order."""

    success: np.ndarray  # (T,) bool
    time: np.ndarray  # (T,) time to complete, NaN unless success [s]
    outcome: np.ndarray  # (T,) str
    trial_max: np.ndarray  # (T,) largest sample of each trial, 0 with none [N]
    force: np.ndarray  # (n,) every sample [N]
    force_trial: np.ndarray  # (n,) each sample's trial in 0..T-1


def _valid_trials(dataset: Dataset) -> pd.DataFrame:
    t = dataset.trials.assign(_row=np.arange(len(dataset.trials)))
    return t.loc[t["outcome"].astype(str) != "error"]


def _matched(stores: Sequence[Dataset]) -> pd.DataFrame:
    """The match keys of the trials valid in every store and for every controller of their
    setting (an error row anywhere drops that trial from each controller, as the layout
    bootstrap and Table 1's shared-success times need the same trials in every cell), sorted.
    """
    keys = None
    for d in stores:
        k = _valid_trials(d)[list(MATCH)].drop_duplicates()
        keys = k if keys is None else keys.merge(k, on=list(MATCH))
    assert keys is not None
    trial = [*SETTING, "trial_index", "layout_seed"]
    n_ctrl = keys.groupby(list(SETTING))["controller"].transform("nunique")
    n_here = keys.groupby(trial)["controller"].transform("nunique")
    keys = keys[n_here == n_ctrl]
    return keys.sort_values(list(MATCH)).reset_index(drop=True)


def _cells(dataset: Dataset, keys: pd.DataFrame) -> dict[tuple[str, int, float], _Cell]:
    """Each cell's matched trials in ``dataset``, in the order of ``keys``."""
    trials = _valid_trials(dataset).merge(keys, on=list(MATCH))
    trials = trials.sort_values(list(MATCH)).reset_index(drop=True)
    group = np.full(len(dataset.trials), -1, np.int64)
    cell_ids = trials.groupby(["controller", *SETTING], sort=True).ngroup().to_numpy()
    group[trials["_row"].to_numpy()] = cell_ids
    forces = read_grouped_forces(dataset, group, int(cell_ids.max(initial=-1)) + 1)
    out = {}
    for (ctrl, n, f), rows in trials.groupby(["controller", *SETTING], sort=True):
        g = int(cell_ids[rows.index[0]])
        local = np.full(len(dataset.trials), -1, np.int64)
        local[rows["_row"].to_numpy()] = np.arange(len(rows))
        ft = local[forces.trial[g]]
        trial_max = np.zeros(len(rows))
        np.maximum.at(trial_max, ft, forces.force[g].astype(np.float64))
        success = rows["success"].to_numpy(bool)
        out[(str(ctrl), int(n), float(f))] = _Cell(
            success=success,
            time=np.where(success, rows["time_to_complete"].to_numpy(float), np.nan),
            outcome=rows["outcome"].astype(str).to_numpy(), trial_max=trial_max,
            force=forces.force[g].astype(np.float64), force_trial=ft)
    return out


def _percentile_reps(cell: _Cell, w: np.ndarray, qs: Sequence[float]) -> np.ndarray:
    """The percentiles of the pooled samples under trial weights w (R, T): (R, len(qs))."""
    if cell.force.size == 0:
        return np.full((w.shape[0], len(qs)), np.nan)
    for factor in (10.0, 100.0, np.inf):  # widen the tail kept until no replicate needs more
        tc = tail_counts(cell.force, cell.force_trial, w.shape[1], min(qs), factor)
        if tc is not None and not below_tail(tc, w, qs).any():
            break
    assert tc is not None  # the cell has samples
    return replicate_percentiles(tc, w, qs)


def _statistics(cells: dict[tuple[str, int, float], _Cell], setting: tuple[int, float],
                w: np.ndarray, qs: Sequence[float]) -> dict[tuple[str, str], np.ndarray]:
    """Every Table 1 statistic of one setting's cells under trial weights w (R, T): the
    replicate values, (R,) each, by (controller, statistic). ``w`` of ones gives the
    estimate itself (percentiles then from :func:`exact_percentiles`)."""
    mine = {k[0]: c for k, c in cells.items() if k[1:] == setting}
    exact = np.all(w == 1.0)
    out: dict[tuple[str, str], np.ndarray] = {}
    # Table 1's time: mean over the trials that every controller of the setting completed.
    both = np.logical_and.reduce([c.success for c in mine.values()])
    for ctrl, c in mine.items():
        total = w.sum(axis=1)
        out[(ctrl, "success_rate")] = (w @ c.success) / total
        pct = (exact_percentiles(c.force, qs)[None, :] if exact
               else _percentile_reps(c, w, qs))
        for i, q in enumerate(qs):
            out[(ctrl, percentile_column(q))] = pct[:, i]
        out[(ctrl, "force_max")] = np.where(w > 0, c.trial_max[None, :], 0.0).max(axis=1)
        wt = w * both[None, :]
        with np.errstate(invalid="ignore", divide="ignore"):
            out[(ctrl, "time_mean")] = (wt @ np.where(both, c.time, 0.0)) / wt.sum(axis=1)
    return out


def _agreement(a: _Cell, b: _Cell, w: np.ndarray) -> np.ndarray:
    same = (a.outcome == b.outcome).astype(float)
    return (w @ same) / w.sum(axis=1)


def _layout_weights(seeds: np.ndarray, rng: np.random.Generator, n_resamples: int
                    ) -> np.ndarray:
    """Trial weights (R, T) of a layout bootstrap: each replicate redraws the layouts."""
    layouts, layout_of = np.unique(seeds, return_inverse=True)
    return resample_counts(rng, layouts.size, n_resamples)[:, layout_of]


def check_equivalence(old: Dataset, new: Dataset, floor: Dataset, *,
                      percentiles: Sequence[float] = (99.0, 99.9), level: float = 0.95,
                      n_resamples: int = 2000, seed: int = 0) -> Equivalence:
    """Run both criteria of the module docstring on three stores of one campaign.

    Raises:
        DatasetError: the stores share no valid trial, or a cell is missing from one.
    """
    if not 0.0 < level < 1.0:
        raise DatasetError(f"level={level}: must be in (0, 1)")
    keys = _matched([old, new, floor])
    if keys.empty:
        raise DatasetError(f"{old.path}, {new.path}, {floor.path}: no valid trial is in all "
                           "three stores; run the same campaign (same cells and "
                           "campaign.n_trials) into each")
    by_store = [_cells(d, keys) for d in (old, new, floor)]
    qs = tuple(percentiles)
    settings = sorted({k[1:] for k in by_store[0]})
    n_controllers = len({k[0] for k in by_store[0]})
    n_tests = len(settings) * n_controllers * (len(table1_statistics(qs)) + 1) + 1
    per_test = 1.0 - (1.0 - level) / n_tests
    changes: list[Change] = []
    floor_changes: list[Change] = []
    n_trials = {}
    left_new, left_floor = [], []  # per trial: outcome differs from the old store's
    for setting in settings:
        rows = keys[(keys.n_objects == setting[0]) & (keys.f_threshold == setting[1])]
        first = rows[rows.controller == rows.controller.iloc[0]]
        seeds = first["layout_seed"].to_numpy()
        rng = rng_for(seed, ("equivalence", *setting))
        w = _layout_weights(seeds, rng, n_resamples)
        ones = np.ones((1, seeds.size))
        est = [_statistics(s, setting, ones, qs) for s in by_store]
        reps = [_statistics(s, setting, w, qs) for s in by_store]
        for (ctrl, stat), old_est in est[0].items():
            for target, store in ((changes, 1), (floor_changes, 2)):
                lo, hi = percentile_interval(reps[store][(ctrl, stat)] - reps[0][(ctrl, stat)],
                                             per_test)
                o, n = float(old_est[0]), float(est[store][(ctrl, stat)][0])
                # Undefined in both (no completed trial in common): nothing to compare.
                passed = (np.isnan(o) and np.isnan(n)) or o == n or lo <= 0.0 <= hi
                target.append(Change(ctrl, *setting, stat, o, n, lo, hi, bool(passed)))
        for ctrl in sorted({k[0] for k in by_store[0] if k[1:] == setting}):
            a, b, c = (s[(ctrl, *setting)] for s in by_store)
            n_trials[(ctrl, *setting)] = a.success.size
            left_new.append(a.outcome != b.outcome)
            left_floor.append(a.outcome != c.outcome)
            agree_new, agree_floor = _agreement(a, b, w), _agreement(a, c, w)
            lo, hi = percentile_interval(agree_new - agree_floor, per_test)
            e_new, e_floor = (float(_agreement(a, x, ones)[0]) for x in (b, c))
            changes.append(Change(ctrl, *setting, "agreement", e_floor, e_new, lo, hi,
                                  bool(not hi < 0.0)))
    dn, dfl = np.concatenate(left_new), np.concatenate(left_floor)
    only_new, only_floor = int(np.sum(dn & ~dfl)), int(np.sum(dfl & ~dn))
    p = (stats.binomtest(only_new, only_new + only_floor, 0.5, alternative="greater").pvalue
         if only_new + only_floor else 1.0)
    pooled = Pooled(n=int(dn.size), changed_new=int(dn.sum()), changed_floor=int(dfl.sum()),
                    only_new=only_new, only_floor=only_floor, p_value=float(p),
                    passed=bool(p >= 1.0 - per_test))
    return Equivalence(changes=changes, floor_changes=floor_changes, n_trials=n_trials,
                       level=level, per_test_level=per_test, pooled=pooled)


def _fmt(stat: str, x: float) -> str:
    if not np.isfinite(x):
        return "–"
    if stat in ("success_rate", "agreement"):
        return f"{100 * x:.1f} %"
    return f"{x:.2f}"


def equivalence_markdown(eq: Equivalence, labels: tuple[str, str, str]) -> str:
    """The check as Markdown: one row per cell and statistic, then the verdict."""
    old, new, floor = labels
    head = (f"| cell | statistic | {old} | {new} | change | interval | {floor} − {old} "
            "| interval | |\n|---|---|---|---|---|---|---|---|---|\n")
    fl = {(c.controller, c.n_objects, c.f_threshold, c.statistic): c for c in eq.floor_changes}
    lines = []
    for c in eq.changes:
        cell = f"{c.controller}, {c.n_objects} obj, {c.f_threshold:g} N"
        if c.statistic == "agreement":
            n = eq.n_trials[(c.controller, c.n_objects, c.f_threshold)]
            lines.append(
                f"| {cell} | outcome agreement with {old} (n={n}) "
                f"| {_fmt('agreement', c.old)} ({floor}) | {_fmt('agreement', c.new)} | "
                f"{100 * c.change:+.1f} pp | [{100 * c.low:+.1f}, {100 * c.high:+.1f}] | | | "
                f"{'ok' if c.passed else 'LOWER'} |")
            continue
        f = fl[(c.controller, c.n_objects, c.f_threshold, c.statistic)]
        scale = 100.0 if c.statistic == "success_rate" else 1.0
        unit = " pp" if scale == 100.0 else ""
        lines.append(
            f"| {cell} | {c.statistic} | {_fmt(c.statistic, c.old)} | {_fmt(c.statistic, c.new)}"
            f" | {scale * c.change:+.2f}{unit} | [{scale * c.low:+.2f}, {scale * c.high:+.2f}] "
            f"| {scale * f.change:+.2f}{unit} | [{scale * f.low:+.2f}, {scale * f.high:+.2f}] "
            f"| {'ok' if c.passed else 'OUTSIDE'}{'' if f.passed else ' (floor outside)'} |")
    pl = eq.pooled
    lines.append(
        f"| all cells | outcome changed against {old} (n={pl.n}) | {pl.changed_floor} ({floor}) "
        f"| {pl.changed_new} | only {new}: {pl.only_new}, only {floor}: {pl.only_floor} | "
        f"McNemar p = {pl.p_value:.3g} | | | {'ok' if pl.passed else 'LOWER'} |")
    failed = [c for c in eq.changes if not c.passed] + ([] if pl.passed else [pl])
    n_criteria = len(eq.changes) + 1
    verdict = ("**Verdict: equivalent**" if eq.passed else
               f"**Verdict: not equivalent** ({len(failed)} of {n_criteria} criteria fail)")
    calib = ("the floor store passes the same Table 1 check" if eq.floor_passed else
             f"the floor store FAILS the Table 1 check in "
             f"{sum(not c.passed for c in eq.floor_changes)} places: the check is too strict "
             "for this campaign, or the floor is not harmless")
    return (head + "\n".join(lines) + "\n\n"
            f"{verdict}: per-test intervals at {100 * eq.per_test_level:.3f} % "
            f"(familywise {100 * eq.level:g} %, Bonferroni over {n_criteria} tests); "
            f"{calib}.\n")
