"""Statistics against references: scipy's Wilson interval, a hand-computed z-test and the
chi-squared test of the 2×2 table, Wilcoxon, and the trial bootstrap of percentiles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sps

from analysis.forces import (
    below_tail,
    bootstrap_percentile_intervals,
    exact_percentiles,
    exceedance_percent,
    replicate_percentiles,
    tail_counts,
)
from analysis.stats import (
    percentile_interval,
    resample_counts,
    rng_for,
    two_proportion_ztest,
    wilcoxon_paired,
    wilson_interval,
)


@pytest.mark.parametrize("k,n", [(0, 10), (3, 10), (10, 10), (895, 1200), (1, 1), (37, 41)])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_wilson_matches_scipy(k: int, n: int, confidence: float) -> None:
    lo, hi = wilson_interval(k, n, confidence)
    ref = sps.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    assert float(lo) == pytest.approx(ref.low, abs=1e-12)
    assert float(hi) == pytest.approx(ref.high, abs=1e-12)


def test_wilson_empty_is_nan() -> None:
    lo, hi = wilson_interval(np.array([0, 2]), np.array([0, 4]))
    assert np.isnan(lo[0]) and np.isnan(hi[0]) and 0 < lo[1] < 0.5 < hi[1] < 1


def test_ztest_by_hand() -> None:
    # Paper-sized example: 80.9 % of 1200 vs 77.3 % of 1200.
    k1, n1, k2, n2 = 971, 1200, 928, 1200
    p = (k1 + k2) / (n1 + n2)
    z = (k1 / n1 - k2 / n2) / math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2))
    pv = math.erfc(abs(z) / math.sqrt(2))  # 2 * (1 - Phi(|z|))
    t = two_proportion_ztest(k1, n1, k2, n2)
    assert t.z == pytest.approx(z, rel=1e-12)
    assert t.p_value == pytest.approx(pv, rel=1e-10)
    assert t.p_value < 0.05


@pytest.mark.parametrize("k1,n1,k2,n2", [(3, 10, 7, 12), (895, 1200, 867, 1200), (0, 5, 4, 5),
                                         (30, 31, 1, 2)])
def test_ztest_equals_chi2_without_correction(k1: int, n1: int, k2: int, n2: int) -> None:
    table = np.array([[k1, n1 - k1], [k2, n2 - k2]])
    chi2, p, _, _ = sps.chi2_contingency(table, correction=False)
    t = two_proportion_ztest(k1, n1, k2, n2)
    assert t.z**2 == pytest.approx(chi2, rel=1e-10)
    assert t.p_value == pytest.approx(p, rel=1e-10)


@pytest.mark.parametrize("k1,n1,k2,n2", [(0, 5, 0, 7), (5, 5, 3, 3), (1, 0, 2, 3)])
def test_ztest_undefined_is_nan(k1: int, n1: int, k2: int, n2: int) -> None:
    t = two_proportion_ztest(k1, n1, k2, n2)
    assert np.isnan(t.z) and np.isnan(t.p_value)


def test_wilcoxon_matches_scipy_and_degenerate_cases() -> None:
    rng = np.random.default_rng(1)
    a = rng.gamma(9, 1.2, 40)
    b = a * 1.7 + rng.normal(0, 1, 40)
    assert wilcoxon_paired(a, b) == pytest.approx(sps.wilcoxon(a, b).pvalue)
    assert np.isnan(wilcoxon_paired(a, a))
    assert np.isnan(wilcoxon_paired(np.array([]), np.array([])))


def test_resample_counts_rows_sum_to_n() -> None:
    w = resample_counts(np.random.default_rng(0), 17, 50)
    assert w.shape == (50, 17) and np.all(w.sum(axis=1) == 17) and np.all(w >= 0)
    assert resample_counts(np.random.default_rng(0), 0, 3).shape == (3, 0)


def test_rng_for_is_deterministic_per_identity() -> None:
    a = rng_for(3, ("forces", "20 objects, 5 N — dyn")).random(4)
    b = rng_for(3, ("forces", "20 objects, 5 N — dyn")).random(4)
    c = rng_for(3, ("forces", "80 objects, 5 N — dyn")).random(4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_percentile_interval_ignores_nan() -> None:
    lo, hi = percentile_interval(np.r_[np.arange(101.0), np.nan], 0.9)
    assert (lo, hi) == pytest.approx((5.0, 95.0))
    assert all(np.isnan(percentile_interval(np.array([np.nan]))))


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 400),
    n_trials=st.integers(1, 12),
    decimals=st.integers(0, 2),
    seed=st.integers(0, 2**32 - 1),
)
def test_replicate_percentiles_are_numpys_on_pooled_samples(n, n_trials, decimals, seed):
    """With few samples every value is an edge, so replicate percentiles are exactly
    np.percentile of the pooled (repeated) samples, ties included."""
    rng = np.random.default_rng(seed)
    force = np.round(rng.gamma(2.0, 3.0, n), decimals).astype(np.float32)
    trial = rng.integers(0, n_trials, n)
    q = [99.0, 99.9]
    tc = tail_counts(force, trial, n_trials, min(q), tail_factor=np.inf)
    weights = resample_counts(rng, n_trials, 4)
    weights[0] = 1.0
    reps = replicate_percentiles(tc, weights, q)
    for r in range(weights.shape[0]):
        pooled = np.repeat(force, weights[r, trial].astype(int))
        if pooled.size == 0:
            assert np.all(np.isnan(reps[r]))
        else:
            # np.percentile interpolates float32 samples in float32; we do it in float64.
            np.testing.assert_allclose(reps[r], np.percentile(pooled, q), rtol=1e-6, atol=0)


def test_bootstrap_widens_the_tail_instead_of_clamping() -> None:
    # Trial 0 holds 17 % of the samples, all high: a replicate without it needs the 99th
    # percentile of the low forces, below a tail of the top 10 % (all 50 N).
    force = np.r_[np.full(200, 50.0), np.linspace(1.0, 2.0, 980)].astype(np.float32)
    trial = np.r_[np.zeros(200, int), 1 + np.arange(980) % 9]
    tc = tail_counts(force, trial, 10, 99.0)
    w = np.zeros((1, 10))
    w[0, 1:] = 1.0
    assert below_tail(tc, w, [99.0]).all()
    ci = bootstrap_percentile_intervals(force, trial, 10, [99.0], np.random.default_rng(0),
                                        200, 0.95)
    assert 1.0 <= ci[0, 0] <= 2.0  # a replicate without trial 0: p99 of 1..2 N, not clamped
    assert ci[0, 1] == pytest.approx(50.0)


def test_bootstrap_interval_brackets_exact_percentiles_on_many_samples() -> None:
    rng = np.random.default_rng(7)
    n_trials = 300
    per_trial = rng.geometric(1 / 200, n_trials)
    trial = np.repeat(np.arange(n_trials), per_trial)
    force = (0.5 + 5 * rng.lognormal(0, 0.3, trial.size)).astype(np.float32)
    q = (99.0, 99.9)
    exact = exact_percentiles(force, q)
    np.testing.assert_allclose(exact, np.percentile(force, q))
    tc = tail_counts(force, trial, n_trials, 99.0)
    ident = replicate_percentiles(tc, np.ones((1, n_trials)), q)[0]
    spread = np.percentile(force, 99.95) - np.percentile(force, 98.5)
    assert np.all(np.abs(ident - exact) < 0.01 * spread)
    ci = bootstrap_percentile_intervals(force, trial, n_trials, q, rng, 300, 0.95)
    assert np.all(ci[:, 0] <= exact) and np.all(exact <= ci[:, 1])
    assert np.all(ci[:, 1] - ci[:, 0] < 0.2 * exact)


def test_exceedance_percent_by_hand() -> None:
    force = np.array([1.0, 2.0, 2.0, 3.0, 10.0], np.float32)
    grid = np.array([0.0, 2.0, 2.5, 10.0, 11.0])
    np.testing.assert_allclose(exceedance_percent(force, grid), [100, 80, 40, 20, 0])
    assert np.all(np.isnan(exceedance_percent(np.empty(0, np.float32), grid)))


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 300), points=st.integers(2, 60), uniform=st.booleans(),
       seed=st.integers(0, 2**32 - 1))
def test_exceedance_percent_matches_brute_force(n, points, uniform, seed) -> None:
    rng = np.random.default_rng(seed)
    force = rng.gamma(2.0, 3.0, n).astype(np.float32)
    top = float(force.max()) * rng.uniform(0.5, 1.2)
    grid = (np.linspace(0.0, top, points) if uniform
            else np.sort(rng.uniform(0.0, top, points)))
    force[: n // 3] = grid[rng.integers(0, points, n // 3)].astype(np.float32)  # on the grid
    want = [100.0 * np.mean(force.astype(np.float64) >= g) for g in grid]
    np.testing.assert_allclose(exceedance_percent(force, grid), want, rtol=1e-12)


def test_wilson_ends_are_exact_at_no_and_all_successes() -> None:
    """Computed, the lower end at 0 successes came out 2.8e-17 for n = 12, above the
    estimate 0, which the report's error bars refused."""
    n = np.arange(1, 200)
    lo, _ = wilson_interval(np.zeros_like(n), n)
    _, hi = wilson_interval(n, n)
    assert (lo == 0.0).all() and (hi == 1.0).all()
