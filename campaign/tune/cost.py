"""The tuning cost of one trial and of one evaluation (a parameter vector on the training set).

Per trial (docs/design.md §3, the original simulated-annealing cost; weights from
:class:`CostConf`):

.. math::

    c = w_t\\, T + w_s\\, \\#\\{f_j ≥ f_{thr}\\} + w_m \\max(0, f_{max} - f_{thr})
        + w_f\\, [\\text{goal not reached}]

with T the trial's simulated duration [s], f_j its force samples (every taxel above the
noise threshold at 100 Hz) [N] and f_max its largest force [N]. Defaults: w_t = 10 /s,
w_s = 0.1, w_m = 100 /N, w_f = 25 000. A trial that raised (``outcome == "error"``) has no
duration or forces: it is charged as a failure that lasted the whole timeout.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from campaign.tune.config import CostConf
from worlds.record import Outcome

__all__ = ["TERMS", "TrialCost", "trial_cost", "summarise"]

#: Cost terms, in the order of the log's ``cost_<term>`` columns.
TERMS = ("time", "force_samples", "max_force", "failure")


@dataclass(frozen=True)
class TrialCost:
    """The weighted cost terms of one trial and what they were computed from."""

    time: float
    force_samples: float
    max_force: float
    failure: float
    n_over: int  # force samples ≥ f_thr
    duration: float  # [s] (the timeout for an error row)
    success: bool
    error: bool

    @property
    def total(self) -> float:
        return self.time + self.force_samples + self.max_force + self.failure


def trial_cost(row: Mapping[str, Any], forces: np.ndarray, f_threshold: float,
               timeout: float, w: CostConf) -> TrialCost:
    """Cost of one trial from its row (``outcome``, ``success``, ``duration``,
    ``max_force``) and its force samples ``forces`` (n,) [N], at threshold f_thr [N]."""
    error = row["outcome"] == Outcome.ERROR
    success = bool(row["success"]) and not error
    duration = float(row["duration"])
    if error or not math.isfinite(duration):
        duration = float(timeout)
    f_max = float(row["max_force"])
    excess = max(0.0, f_max - f_threshold) if math.isfinite(f_max) else 0.0
    n_over = int(np.count_nonzero(np.asarray(forces) >= f_threshold))
    return TrialCost(
        time=w.time * duration,
        force_samples=w.force_sample * n_over,
        max_force=w.max_force * excess,
        failure=0.0 if success else w.failure,
        n_over=n_over,
        duration=duration,
        success=success,
        error=error,
    )


def summarise(costs: Iterable[TrialCost]) -> dict[str, Any]:
    """Sums of every term over an evaluation's trials, its total and success counts.

    ``mean_time_to_complete`` is over successful trials (NaN if none);
    ``force_cost`` is the two force terms together, per trial.
    """
    costs = list(costs)
    out: dict[str, Any] = {f"cost_{t}": float(sum(getattr(c, t) for c in costs))
                           for t in TERMS}
    out["cost_total"] = float(sum(out[f"cost_{t}"] for t in TERMS))
    ok = [c.duration for c in costs if c.success]
    out["n_trials"] = len(costs)
    out["n_success"] = len(ok)
    out["n_errors"] = sum(c.error for c in costs)
    out["mean_time_to_complete"] = float(np.mean(ok)) if ok else float("nan")
    out["mean_duration"] = float(np.mean([c.duration for c in costs])) if costs else math.nan
    out["force_cost"] = ((out["cost_force_samples"] + out["cost_max_force"]) / len(costs)
                         if costs else math.nan)
    return out
