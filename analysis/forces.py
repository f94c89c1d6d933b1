"""Contact-force statistics of one cell: exact percentiles, their trial-bootstrap interval,
and the exceedance curve of Fig. 12.

Percentile definition: numpy's default (``method="linear"``, Hyndman & Fan type 7) over all
force samples of the cell's trials: for n samples sorted as x_0 ≤ … ≤ x_{n-1}, the q-th
percentile is x at fractional position h = (n − 1)·q/100, interpolated linearly between
x_⌊h⌋ and x_⌈h⌉. The point estimates are exact (``np.percentile``).

Bootstrap: trials are the independent units (samples within a trial are strongly
correlated in time), so each replicate redraws the cell's trials with replacement and takes
the percentile of the pooled samples of the drawn trials. Pooling is done with counts: each
trial's samples are summarised by how many fall at or below a set of edges in the upper tail
(edges are sample values at geometrically spaced ranks, dense towards the maximum), so a
replicate's cumulative counts are one row of a matrix product. A replicate's order
statistic is exact when it falls on an edge (ties included) and interpolated between the two
edges around it otherwise; the percentile then follows numpy's linear definition. Checked
against ``np.percentile`` of the pooled samples: exact at the 99.9th percentile and within
1 % of the p98.5-p99.95 spread at the 99th on 10^4-sample cells, far below the interval's
width.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .stats import percentile_interval, resample_counts

__all__ = [
    "TailCounts",
    "exact_percentiles",
    "tail_counts",
    "replicate_percentiles",
    "below_tail",
    "bootstrap_percentile_intervals",
    "exceedance_percent",
]

#: Tail kept for the bootstrap: this many times the smallest exceedance asked for (10 × 1 %
#: for the 99th percentile), so that a replicate's target rank essentially never falls below.
_TAIL_FACTOR = 10.0
#: Number of edges in the tail.
_N_EDGES = 384


def exact_percentiles(force: np.ndarray, q: Sequence[float]) -> np.ndarray:
    """The q-th percentiles (numpy linear definition) of a cell's samples [N]; NaN if empty."""
    if force.size == 0:
        return np.full(len(q), np.nan)
    return np.percentile(force, list(q)).astype(np.float64)


@dataclass(frozen=True)
class TailCounts:
    """A cell's samples summarised per trial for the trial bootstrap.

    Attributes:
        edges: distinct force values in the upper tail, increasing, shape (E,) [N].
        le: samples of each trial at or below each edge, shape (T, E) float64.
        lt: samples of each trial strictly below each edge, shape (T, E) float64.
        total: samples of each trial, shape (T,) float64.
    """

    edges: np.ndarray
    le: np.ndarray
    lt: np.ndarray
    total: np.ndarray


def tail_counts(
    force: np.ndarray,
    trial_local: np.ndarray,
    n_trials: int,
    q_min: float,
    tail_factor: float = _TAIL_FACTOR,
) -> TailCounts | None:
    """Summarise a cell's samples by trial (see the module docstring); None if no samples.

    Args:
        force: the cell's samples, shape (n,) [N].
        trial_local: index of each sample's trial among the cell's trials, shape (n,) int.
        n_trials: number of trials in the cell (with or without samples).
        q_min: the smallest percentile that will be asked for.
        tail_factor: the tail kept holds this many times the exceedance 1 - q_min/100 of
            the samples (``inf``: all of them).
    """
    n = force.size
    if n == 0:
        return None
    cut_q = max(0.0, 1.0 - tail_factor * (1.0 - q_min / 100.0))
    k_cut = int(np.floor(cut_q * (n - 1)))
    threshold = np.partition(force, k_cut)[k_cut]
    in_tail = force >= threshold
    tail = force[in_tail].astype(np.float64)
    tail_trial = trial_local[in_tail].astype(np.int64)
    tail_sorted = np.sort(tail)
    m = tail_sorted.size
    ranks = np.round(m - np.geomspace(m, 1.0, _N_EDGES)).astype(np.int64)
    edges = np.unique(tail_sorted[np.clip(ranks, 0, m - 1)])  # edges[0] is the threshold
    e = edges.size
    # Sample in (edges[j-1], edges[j]] -> bin j, split into "< edges[j]" and "== edges[j]".
    j = np.searchsorted(edges, tail, side="left")
    on_edge = tail == edges[j]
    cell = tail_trial * e + j
    hist_in = np.bincount(cell[~on_edge], minlength=n_trials * e).reshape(n_trials, e)
    hist_eq = np.bincount(cell[on_edge], minlength=n_trials * e).reshape(n_trials, e)
    total = np.bincount(trial_local, minlength=n_trials).astype(np.float64)
    below = total - hist_in.sum(axis=1) - hist_eq.sum(axis=1)
    le = np.cumsum(hist_in + hist_eq, axis=1, dtype=np.float64) + below[:, None]
    return TailCounts(edges, le, le - hist_eq, total)


def _order_statistic(edges: np.ndarray, le: np.ndarray, lt: np.ndarray,
                     j: np.ndarray) -> np.ndarray:
    """Value of the j-th smallest (1-based) pooled sample per replicate, shape (R,) [N].

    Exact when it lies on an edge (ties included); between two edges the samples there are
    taken as evenly spread. Ranks below the tail are clamped to the lowest edge.
    """
    rows = np.arange(le.shape[0])
    b = np.minimum((le < j[:, None]).sum(axis=1), edges.size - 1)
    b0 = np.maximum(b - 1, 0)
    on_edge = (j > lt[rows, b]) | (b == 0)
    inside = lt[rows, b] - le[rows, b0]  # samples strictly between edges[b-1] and edges[b]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.clip((j - le[rows, b0]) / (inside + 1.0), 0.0, 1.0)
    between = edges[b0] + frac * (edges[b] - edges[b0])
    return np.where(on_edge, edges[b], between)


def replicate_percentiles(tc: TailCounts, weights: np.ndarray, q: Sequence[float]) -> np.ndarray:
    """Percentiles (numpy linear definition) of pooled samples, each trial's samples repeated
    weights[r, t] times.

    Args:
        tc: the cell's tail counts.
        weights: trial multiplicities per replicate, shape (R, T).
        q: percentiles [0-100].

    Returns:
        shape (R, len(q)) [N]; NaN for a replicate with no samples. A rank below the tail
        is clamped to the lowest edge: check with :func:`below_tail`.
    """
    le = weights @ tc.le  # (R, E): pooled samples at or below each edge
    lt = weights @ tc.lt
    n_w = weights @ tc.total  # (R,)
    out = np.empty((weights.shape[0], len(q)))
    for i, qi in enumerate(q):
        h = np.maximum(n_w - 1.0, 0.0) * (qi / 100.0)  # 0-based fractional position
        lo = np.floor(h)
        x_lo = _order_statistic(tc.edges, le, lt, lo + 1.0)
        x_hi = _order_statistic(tc.edges, le, lt, np.minimum(lo + 2.0, np.maximum(n_w, 1.0)))
        out[:, i] = np.where(n_w > 0, x_lo + (h - lo) * (x_hi - x_lo), np.nan)
    return out


def below_tail(tc: TailCounts, weights: np.ndarray, q: Sequence[float]) -> np.ndarray:
    """Replicates whose lowest needed rank falls below the tail kept, shape (R,) bool."""
    n_w = weights @ tc.total
    below = weights @ tc.lt[:, 0]
    h = np.maximum(n_w - 1.0, 0.0) * (min(q) / 100.0)
    return (n_w > 0) & (np.floor(h) + 1.0 <= below)


def bootstrap_percentile_intervals(
    force: np.ndarray,
    trial_local: np.ndarray,
    n_trials: int,
    q: Sequence[float],
    rng: np.random.Generator,
    n_resamples: int,
    confidence: float,
) -> np.ndarray:
    """Trial-bootstrap percentile intervals of the q-th force percentiles.

    Returns:
        shape (len(q), 2): low and high bound per percentile [N]; NaN when the cell has no
        samples or resampling is disabled (n_resamples == 0).
    """
    out = np.full((len(q), 2), np.nan)
    if force.size == 0 or n_resamples <= 0:
        return out
    weights = resample_counts(rng, n_trials, n_resamples)
    # A replicate that drew mostly low-force trials can need ranks below the tail: widen it
    # (to the whole cell at worst) rather than clamp.
    for factor in (_TAIL_FACTOR, 10 * _TAIL_FACTOR, np.inf):
        tc = tail_counts(force, trial_local, n_trials, min(q), factor)
        if tc is None or not below_tail(tc, weights, q).any():
            break
    if tc is None:
        return out
    reps = replicate_percentiles(tc, weights, q)
    for i in range(len(q)):
        out[i] = percentile_interval(reps[:, i], confidence)
    return out


def bootstrap_max_interval(force: np.ndarray, unit: np.ndarray, n_units: int,
                           rng: np.random.Generator, n_resamples: int, confidence: float
                           ) -> np.ndarray:
    """Bootstrap interval of the largest force, resampling units (layouts, trials).

    Args:
        force: the samples, (n,) [N]; unit: each sample's unit in 0..n_units-1, (n,).

    Returns:
        (2,): low and high bound [N]; NaN without samples or with ``n_resamples == 0``. The
        high bound is the observed maximum: a bootstrap cannot see past it.
    """
    out = np.full(2, np.nan)
    if force.size == 0 or n_resamples <= 0:
        return out
    top = np.zeros(n_units)
    np.maximum.at(top, unit, force)  # each unit's largest sample (0 for none)
    weights = resample_counts(rng, n_units, n_resamples)  # (R, n_units) draws of each unit
    reps = np.where(weights > 0, top[None, :], 0.0).max(axis=1)
    return np.asarray(percentile_interval(reps, confidence))


def exceedance_percent(force: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Percent of a cell's samples at or above each grid force (Fig. 12) [%]; NaN if empty.

    Args:
        force: the cell's samples, shape (n,) [N].
        grid: increasing force values, shape (G,) [N].
    """
    if force.size == 0:
        return np.full(grid.size, np.nan)
    if grid.size > 1 and np.array_equal(grid, np.linspace(grid[0], grid[-1], grid.size)):
        # Uniform grid: np.histogram's equal-bin path is linear (no binary search), about
        # 8x faster on millions of samples. Its bins are [g_i, g_i+1), the last one closed.
        hist, _ = np.histogram(force, bins=grid.size - 1, range=(grid[0], grid[-1]))
        above_last = np.count_nonzero(force > grid[-1])
        at_or_above = np.empty(grid.size, np.int64)
        at_or_above[:-1] = np.cumsum(hist[::-1])[::-1] + above_last
        at_or_above[-1] = np.count_nonzero(force >= grid[-1])
    else:
        # Index of the largest grid point <= each sample; samples >= grid[i] have index >= i.
        idx = np.searchsorted(grid, force.astype(np.float64), side="right") - 1
        counts = np.bincount(idx + 1, minlength=grid.size + 1)[1:]
        at_or_above = np.cumsum(counts[::-1])[::-1]
    return 100.0 * at_or_above / force.size
