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
replicate's cumulative count is one row of a matrix product, and its percentile is
interpolated between the two edges around the target rank. The replicate percentiles are
thus exact at the edges and linear between them, far finer than the interval's width.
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
        edges: force values in the upper tail, increasing, shape (E,) [N].
        le: samples of each trial at or below each edge, shape (T, E) float64.
        total: samples of each trial, shape (T,) float64.
    """

    edges: np.ndarray
    le: np.ndarray
    total: np.ndarray


def tail_counts(
    force: np.ndarray, trial_local: np.ndarray, n_trials: int, q_min: float
) -> TailCounts | None:
    """Summarise a cell's samples by trial (see the module docstring); None if no samples.

    Args:
        force: the cell's samples, shape (n,) [N].
        trial_local: index of each sample's trial among the cell's trials, shape (n,) int.
        n_trials: number of trials in the cell (with or without samples).
        q_min: the smallest percentile that will be asked for.
    """
    n = force.size
    if n == 0:
        return None
    cut_q = max(0.0, 1.0 - _TAIL_FACTOR * (1.0 - q_min / 100.0))
    k_cut = int(np.floor(cut_q * (n - 1)))
    threshold = np.partition(force, k_cut)[k_cut]
    in_tail = force >= threshold
    tail = force[in_tail]
    tail_trial = trial_local[in_tail]
    tail_sorted = np.sort(tail)
    m = tail_sorted.size
    ranks = np.unique(np.round(m - np.geomspace(m, 1.0, _N_EDGES)).astype(np.int64))
    edges = np.unique(tail_sorted[np.clip(ranks, 0, m - 1)]).astype(np.float64)
    edges[0] = tail_sorted[0]
    e = edges.size
    # Sample in (edges[j-1], edges[j]] -> bin j; "at or below edges[b]" = bins 0..b.
    j = np.searchsorted(edges, tail.astype(np.float64), side="left")
    hist = np.bincount(tail_trial * e + j, minlength=n_trials * e).reshape(n_trials, e)
    total = np.bincount(trial_local, minlength=n_trials).astype(np.float64)
    below = total - hist.sum(axis=1)
    le = np.cumsum(hist, axis=1, dtype=np.float64) + below[:, None]
    return TailCounts(edges, le, total)


def replicate_percentiles(tc: TailCounts, weights: np.ndarray, q: Sequence[float]) -> np.ndarray:
    """Percentiles of pooled samples, each trial's samples repeated weights[r, t] times.

    Args:
        tc: the cell's tail counts.
        weights: trial multiplicities per replicate, shape (R, T).
        q: percentiles [0-100].

    Returns:
        shape (R, len(q)) [N]; NaN for a replicate with no samples. A target below the tail
        (practically never) is clamped to the lowest edge.
    """
    counts = weights @ tc.le  # (R, E): pooled samples at or below each edge
    n_w = weights @ tc.total  # (R,)
    out = np.empty((weights.shape[0], len(q)))
    edges = tc.edges
    for i, qi in enumerate(q):
        # 1-based rank of the linear-definition position h = (n - 1) q / 100.
        k = (n_w - 1.0) * (qi / 100.0) + 1.0
        b = np.minimum((counts < k[:, None]).sum(axis=1), edges.size - 1)
        b0 = np.maximum(b - 1, 0)
        rows = np.arange(counts.shape[0])
        c0, c1 = counts[rows, b0], counts[rows, b]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(c1 > c0, (k - c0) / (c1 - c0), 1.0)
        v = edges[b0] + np.clip(frac, 0.0, 1.0) * (edges[b] - edges[b0])
        out[:, i] = np.where(n_w > 0, np.where(b == 0, edges[0], v), np.nan)
    return out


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
    tc = tail_counts(force, trial_local, n_trials, min(q))
    if tc is None or n_resamples <= 0:
        return out
    reps = replicate_percentiles(tc, resample_counts(rng, n_trials, n_resamples), q)
    for i in range(len(q)):
        out[i] = percentile_interval(reps[:, i], confidence)
    return out


def exceedance_percent(force: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Percent of a cell's samples at or above each grid force (Fig. 12) [%]; NaN if empty.

    Args:
        force: the cell's samples, shape (n,) [N].
        grid: increasing force values, shape (G,) [N].
    """
    if force.size == 0:
        return np.full(grid.size, np.nan)
    # Index of the largest grid point <= each sample; samples >= grid[i] have index >= i.
    idx = np.searchsorted(grid, force.astype(np.float64), side="right") - 1
    counts = np.bincount(idx + 1, minlength=grid.size + 1)[1:]
    at_or_above = np.cumsum(counts[::-1])[::-1]
    return 100.0 * at_or_above / force.size
