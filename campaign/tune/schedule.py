"""The original simulated-annealing schedule of the paper's tuning run (docs/design.md §3).

The lab tuned dynamic MPC with a textbook annealer
(DYN:sandbox_marc_darpa_m3/src/haptic_controllers/three_link_mpc_lin_dyn/anneal.py:35-141,
called with 15 cycles of 15 moves at anneal.py:221-236):

- a move perturbs every coordinate of the current point by a uniform draw in ±20 % of its
  range (``search_mag = 1/2.5`` times ``random() − 0.5``) and clips it to the range;
- a better point is always accepted; a worse one with probability
  p = exp(−ΔE / (ΔE_avg · t)), where ΔE_avg is the running mean of |ΔE| over accepted moves
  (seeded with the first move's |ΔE|);
- the temperature starts at t_s = −1 / ln 0.2 (so a move as much worse as the average is
  accepted with p = 0.2) and falls geometrically once per cycle to t_f = −1 / ln 1e-5.

Here it works on the tuner's unit cube (:class:`campaign.tune.space.SearchSpace`), so on a
log-scaled parameter ±20 % is of the log range. The lab returned the last accepted point;
:func:`original_annealing` returns the best point evaluated as ``x`` and the last accepted one
as ``x_final``. Its draws come from one seeded generator and depend only on the costs, so a
rerun whose costs are answered from the evaluation log proposes the same points in the same
order, like ``scipy.optimize.dual_annealing`` with the same seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeResult

from clutterbench.errors import ConfigError

__all__ = ["OriginalSchedule", "original_annealing"]


@dataclass(frozen=True)
class OriginalSchedule:
    """The original schedule's constants (docs/design.md §3; anneal.py:42-56).

    Attributes:
        cycles: temperature levels n (15).
        moves: moves per level m (15); the budget is 1 + n·m evaluations (x0 first).
        p_start: acceptance probability of an average worse move at the first level (0.2).
        p_end: the same at the last level (1e-5).
        step: half-width of a move as a fraction of each range (0.2: ±20 %).
    """

    cycles: int = 15
    moves: int = 15
    p_start: float = 0.2
    p_end: float = 1e-5
    step: float = 0.2

    def check(self, prefix: str = "anneal") -> None:
        """Raise :class:`ConfigError` naming the first bad value."""
        if not isinstance(self.cycles, int) or self.cycles < 2:
            raise ConfigError(f"{prefix}.cycles", self.cycles, "an integer >= 2")
        if not isinstance(self.moves, int) or self.moves < 1:
            raise ConfigError(f"{prefix}.moves", self.moves, "an integer >= 1")
        for name in ("p_start", "p_end"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 < v < 1.0):
                raise ConfigError(f"{prefix}.{name}", v, "a probability in (0, 1)")
        if not self.p_end < self.p_start:
            raise ConfigError(f"{prefix}.p_end", self.p_end,
                              f"below {prefix}.p_start = {self.p_start} (the schedule cools)")
        if not (isinstance(self.step, int | float) and 0.0 < self.step <= 1.0):
            raise ConfigError(f"{prefix}.step", self.step, "a fraction of the range in (0, 1]")

    @property
    def temperatures(self) -> np.ndarray:
        """t_i = t_s · r^i, i < cycles, from −1/ln p_start to −1/ln p_end, shape (cycles,)."""
        t_s, t_f = -1.0 / math.log(self.p_start), -1.0 / math.log(self.p_end)
        return t_s * (t_f / t_s) ** (np.arange(self.cycles) / (self.cycles - 1.0))

    @property
    def budget(self) -> int:
        """Evaluations of one run: x0, then cycles × moves."""
        return 1 + self.cycles * self.moves


def original_annealing(
    fun: Callable[[np.ndarray], float],
    x0: np.ndarray,
    schedule: OriginalSchedule = OriginalSchedule(),
    seed: int = 0,
    callback: Callable[[int, int, np.ndarray, float, float], None] | None = None,
) -> OptimizeResult:
    """Minimise ``fun`` over the unit cube with the original schedule.

    Args:
        fun: cost of a point u, shape (n,), each coordinate in [0, 1].
        x0: start point, shape (n,), inside the cube.
        schedule: the schedule's constants.
        seed: seed of the one generator that draws every move and acceptance.
        callback: called after every move as (cycle, move, u, cost, temperature).

    Returns:
        ``scipy.optimize.OptimizeResult`` with ``x`` / ``fun`` the best point evaluated,
        ``x_final`` / ``fun_final`` the last accepted one (the original's answer), ``nfev``,
        ``n_accepted``, and per cycle ``temperatures`` (cycles,) and ``current_costs``
        (cycles + 1,), the accepted cost at the start and after every cycle.
    """
    schedule.check()
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 1 or not np.all((x0 >= 0.0) & (x0 <= 1.0)):
        raise ConfigError("x0", x0.tolist(), "a point of the unit cube, shape (n,)")
    rng = np.random.default_rng(seed)
    xc, fc = x0.copy(), float(fun(x0))
    best_x, best_f = xc.copy(), fc
    de_avg, n_acc, nfev = 0.0, 1, 1
    costs = [fc]
    temps = schedule.temperatures
    for i, t in enumerate(temps):
        for j in range(schedule.moves):
            xi = np.clip(xc + (rng.random(xc.size) - 0.5) * 2.0 * schedule.step, 0.0, 1.0)
            fi = float(fun(xi))
            nfev += 1
            de = abs(fi - fc)
            if fi > fc:
                if de_avg == 0.0:  # the original seeds the mean with the first |ΔE|
                    de_avg = de
                accept = bool(rng.random() < math.exp(-de / (de_avg * t)))
            else:
                accept = True
            if accept:
                xc, fc = xi, fi
                n_acc += 1
                de_avg = (de_avg * (n_acc - 1) + de) / n_acc
            if fi < best_f:
                best_x, best_f = xi.copy(), fi
            if callback is not None:
                callback(i, j, xi, fi, float(t))
        costs.append(fc)
    return OptimizeResult(x=best_x, fun=best_f, x_final=xc, fun_final=fc, nfev=nfev,
                          n_accepted=n_acc, temperatures=temps,
                          current_costs=np.asarray(costs), success=True,
                          message=[f"original schedule: {schedule.cycles} cycles × "
                                   f"{schedule.moves} moves"])
