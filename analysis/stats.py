"""Small statistics used by the report: Wilson intervals, the pooled two-proportion z-test,
percentile-bootstrap helpers, a paired Wilcoxon test, and seeds derived from a cell's identity.

Undefined results (no trials, no variance) are NaN here; the table writers print them as
``n/a``. Nothing here raises on an empty cell.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

__all__ = [
    "ZTest",
    "wilson_interval",
    "two_proportion_ztest",
    "resample_counts",
    "percentile_interval",
    "wilcoxon_paired",
    "rng_for",
]


def _z_crit(confidence: float) -> float:
    return float(sps.norm.ppf(0.5 + confidence / 2.0))


def wilson_interval(
    k: np.ndarray | int, n: np.ndarray | int, confidence: float = 0.95
) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval for a binomial proportion k/n (vectorised; NaN where n == 0).

    .. math::
        \\frac{\\hat p + z^2/2n \\pm z\\sqrt{\\hat p(1-\\hat p)/n + z^2/4n^2}}{1 + z^2/n}

    Matches ``scipy.stats.binomtest(k, n).proportion_ci("wilson")``.
    """
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    z = _z_crit(confidence)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = k / n
        denom = 1.0 + z * z / n
        center = (p + z * z / (2.0 * n)) / denom
        half = z / denom * np.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
        # At k = 0 (k = n) the lower (upper) end is exactly 0 (1); computed, it can land a
        # rounding error inside, above the estimate itself.
        lo = np.where(n > 0, np.where(k == 0, 0.0, np.clip(center - half, 0.0, 1.0)), np.nan)
        hi = np.where(n > 0, np.where(k == n, 1.0, np.clip(center + half, 0.0, 1.0)), np.nan)
    return lo, hi


@dataclass(frozen=True)
class ZTest:
    """Result of the pooled two-proportion z-test (McClave et al. 2008, §8).

    Attributes:
        p1, p2: the two success proportions.
        z: the statistic (p1 - p2) / SE_pooled (NaN when undefined).
        p_value: two-sided p-value (NaN when undefined: an empty sample, or both samples all
            successes or all failures, where the pooled variance is zero).
    """

    p1: float
    p2: float
    z: float
    p_value: float


def two_proportion_ztest(k1: int, n1: int, k2: int, n2: int) -> ZTest:
    """Pooled two-proportion z-test of H0: p1 == p2, two-sided.

    .. math::
        \\hat p = \\frac{k_1 + k_2}{n_1 + n_2}, \\quad
        z = \\frac{k_1/n_1 - k_2/n_2}{\\sqrt{\\hat p (1 - \\hat p)(1/n_1 + 1/n_2)}},
        \\quad p = 2\\,\\Phi(-|z|)

    Equal to the chi-squared test of the 2×2 table without continuity correction (z² = χ²).
    """
    if n1 <= 0 or n2 <= 0:
        return ZTest(np.nan if n1 <= 0 else k1 / n1, np.nan if n2 <= 0 else k2 / n2,
                     np.nan, np.nan)
    p1, p2 = k1 / n1, k2 / n2
    pooled = (k1 + k2) / (n1 + n2)
    var = pooled * (1.0 - pooled) * (1.0 / n1 + 1.0 / n2)
    if var <= 0.0:
        return ZTest(p1, p2, np.nan, np.nan)
    z = (p1 - p2) / np.sqrt(var)
    return ZTest(p1, p2, float(z), float(2.0 * sps.norm.sf(abs(z))))


def resample_counts(rng: np.random.Generator, n: int, n_resamples: int) -> np.ndarray:
    """How many times each of n units is drawn in each of n_resamples bootstrap resamples
    (n draws with replacement each), shape (n_resamples, n) float64.

    Resampling as counts lets a statistic over millions of samples grouped into n trials be
    bootstrapped by trials with one matrix product instead of n_resamples concatenations.
    """
    if n == 0:
        return np.zeros((n_resamples, 0))
    draws = rng.integers(0, n, size=(n_resamples, n))
    flat = draws + (np.arange(n_resamples)[:, None] * n)
    return np.bincount(flat.ravel(), minlength=n_resamples * n).reshape(n_resamples, n).astype(
        np.float64
    )


def percentile_interval(values: np.ndarray, confidence: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap interval of bootstrap replicates (NaN replicates ignored;
    (NaN, NaN) when none is finite)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return np.nan, np.nan
    a = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(v, [a, 1.0 - a])
    return float(lo), float(hi)


def wilcoxon_paired(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired samples a, b (NaN with fewer than
    one non-zero difference, where the test is undefined)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size == 0 or not np.any(a != b):
        return np.nan
    return float(sps.wilcoxon(a, b).pvalue)


def rng_for(seed: int, identity: Sequence[object]) -> np.random.Generator:
    """A generator seeded from the base seed and a cell's identity (e.g. its label), so a
    cell's bootstrap does not depend on which other cells the dataset holds or their order."""
    digest = zlib.crc32("\x1f".join(map(str, identity)).encode())
    return np.random.default_rng(np.random.SeedSequence([int(seed), digest]))
