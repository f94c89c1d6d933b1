"""The original annealing schedule (campaign/tune/schedule.py) on objectives with a known
optimum, against a line-by-line transcription of the lab's loop, and its bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from campaign.tune.schedule import OriginalSchedule, original_annealing
from clutterbench.errors import ConfigError


def _lab_anneal(fun, x0, n, m, rng):
    """anneal.py:35-141 (DYN branch) transcribed, with numpy draws in the same order as
    :func:`original_annealing` (one vector of uniforms per move, then one for acceptance)."""
    p1, p50 = 0.2, 0.00001
    t_s, t_f = -1.0 / math.log(p1), -1.0 / math.log(p50)
    frac = (t_f / t_s) ** (1.0 / (n - 1.0))
    search_mag = 1 / 2.5
    na = 1.0
    xc = list(x0)
    fc = fun(np.array(xc))
    t = t_s
    de_avg = 0.0
    seen = [fc]
    for i in range(n):
        for j in range(m):
            r = rng.random(len(xc))
            xi = [max(min(xc[k] + (r[k] - 0.5) * 1.0 * search_mag, 1.0), 0.0)
                  for k in range(len(xc))]
            cur = fun(np.array(xi))
            seen.append(cur)
            de = abs(cur - fc)
            if cur > fc:
                if i == 0 and j == 0:
                    de_avg = de
                accept = rng.random() < math.exp(-de / (de_avg * t))
            else:
                accept = True
            if accept:
                xc = xi
                fc = cur
                na += 1.0
                de_avg = (de_avg * (na - 1.0) + de) / na
        t = frac * t
    return np.array(xc), fc, seen


def _rastrigin_like(u: np.ndarray) -> float:
    """The lab's own test function (anneal.py:19-23) on [-1, 1]², minimum 0 at the origin,
    here on the unit cube (origin at u = 0.5)."""
    x = 2.0 * np.asarray(u) - 1.0
    return float(0.2 + np.sum(x**2) - 0.1 * np.sum(np.cos(6.0 * math.pi * x)))


def test_the_temperatures_accept_an_average_worse_move_with_0_2_then_1e_5():
    t = OriginalSchedule().temperatures
    assert t.shape == (15,)
    np.testing.assert_allclose(np.exp(-1.0 / t[[0, -1]]), [0.2, 1e-5], rtol=1e-12)
    assert np.all(np.diff(t) < 0) and np.allclose(t[1:] / t[:-1], t[1] / t[0])


def test_matches_the_lab_loop_move_for_move():
    seen: list[float] = []
    res = original_annealing(lambda u: seen.append(_rastrigin_like(u)) or seen[-1],
                             np.array([0.9, 0.1]), OriginalSchedule(), seed=3)
    x_lab, f_lab, seen_lab = _lab_anneal(_rastrigin_like, [0.9, 0.1], 15, 15,
                                         np.random.default_rng(3))
    assert seen == pytest.approx(seen_lab, abs=0.0)
    np.testing.assert_array_equal(res.x_final, x_lab)
    assert res.fun_final == f_lab
    assert res.nfev == 226 == OriginalSchedule().budget


def test_finds_the_known_minimum_of_the_labs_test_function():
    """From a corner, 226 evaluations reach the global basin (f < 0.05; the nearest local
    minima of the cosine ripples are at f ≈ 0.11) on most seeds."""
    found = [original_annealing(_rastrigin_like, np.array([0.95, 0.05]), seed=s).fun
             for s in range(10)]
    assert min(found) < 0.02
    assert sum(f < 0.05 for f in found) >= 7
    start = _rastrigin_like(np.array([0.95, 0.05]))
    assert all(f < start for f in found)


def test_quadratic_bowl_in_nine_dimensions_coarse_but_steady():
    """Nine parameters, as in the tuner: every move shifts all nine by up to ±20 % of the
    range, so the schedule is a coarse search. From the centre (cost 0.3375) it gets below a
    quarter of the start on every seed, and its median to within ~0.05 of the optimum 0."""
    c = np.linspace(0.2, 0.8, 9)
    start = float(np.sum((0.5 - c) ** 2))
    best = [original_annealing(lambda u: float(np.sum((u - c) ** 2)), np.full(9, 0.5),
                               seed=s).fun for s in range(10)]
    assert start == pytest.approx(0.3375)
    assert max(best) < 0.25 * start
    assert float(np.median(best)) < 0.05


def test_same_seed_same_points_and_a_replayed_log_repeats_nothing():
    calls: dict[tuple, float] = {}
    simulated = [0]

    def memo(u):
        k = tuple(u.tolist())
        if k not in calls:
            simulated[0] += 1
            calls[k] = _rastrigin_like(u)
        return calls[k]

    a = original_annealing(memo, np.array([0.3, 0.6]), OriginalSchedule(cycles=4, moves=5),
                           seed=7)
    first = simulated[0]
    b = original_annealing(memo, np.array([0.3, 0.6]), OriginalSchedule(cycles=4, moves=5),
                           seed=7)
    assert simulated[0] == first  # every point of the rerun came from the "log"
    np.testing.assert_array_equal(a.x, b.x)
    assert a.nfev == b.nfev == 21
    c = original_annealing(memo, np.array([0.3, 0.6]), OriginalSchedule(cycles=4, moves=5),
                           seed=8)
    assert simulated[0] > first and not np.array_equal(a.x_final, c.x_final)


def test_moves_stay_in_the_cube_and_within_twenty_percent():
    pts: list[np.ndarray] = []
    original_annealing(lambda u: pts.append(u.copy()) or 1.0,  # flat: every move accepted
                       np.array([0.0, 1.0, 0.5]), OriginalSchedule(cycles=3, moves=10), seed=1)
    p = np.array(pts)
    assert p.min() >= 0.0 and p.max() <= 1.0
    assert np.max(np.abs(np.diff(p, axis=0))) <= 0.2 + 1e-12


@pytest.mark.parametrize(("field", "value"), [("cycles", 1), ("moves", 0), ("p_start", 1.5),
                                              ("p_end", 0.3), ("step", 0.0)])
def test_bad_schedule_names_the_key(field, value):
    with pytest.raises(ConfigError, match=f"anneal.{field}"):
        original_annealing(_rastrigin_like, np.array([0.5, 0.5]),
                           OriginalSchedule(**{field: value}))


def test_x0_outside_the_cube_is_refused():
    with pytest.raises(ConfigError, match="x0"):
        original_annealing(_rastrigin_like, np.array([1.5, 0.5]))
