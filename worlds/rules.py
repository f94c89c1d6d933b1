"""The rules that end a trial, as small objects the trial loop runs in order.

Each rule names the outcome it ends a trial with and when it is checked: ``sensed`` rules
see the tick's observation before the controller steps (in :data:`ENDING_RULES` order:
success, force limit, timeout, as docs/campaign_rules.md says), ``commanded`` rules see it
after the controller's command (the stuck rule samples only issued commands, as the
original monitor did). Adding a rule is one class here and one line in
:func:`ending_rules` (README, "Adding an ending rule").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from worlds.params import TaskParams
from worlds.record import Outcome

__all__ = ["TickView", "EndingRule", "Success", "ForceLimit", "Timeout", "Stuck",
           "StuckRule", "ending_rules"]


@dataclass
class TickView:
    """What a rule may look at on tick k.

    Attributes:
        k: the tick index.
        x_ee: the hand's position, (d,) [m].
        goal_distance: its distance to the goal [m].
        reading: every taxel's reading, (T,) [N].
        issued: whether the controller issued a new command this tick (None before it
            stepped).
    """

    k: int
    x_ee: np.ndarray
    goal_distance: float
    reading: np.ndarray
    issued: bool | None = None


class EndingRule(Protocol):
    outcome: ClassVar[str]
    phase: ClassVar[str]  # "sensed" or "commanded"

    def __call__(self, tick: TickView) -> bool:
        """True when the trial ends on this tick."""
        ...


@dataclass
class Success:
    """The hand within ``task.success_radius`` of the goal (paper §6: 2 cm)."""

    radius: float
    outcome: ClassVar[str] = Outcome.SUCCESS
    phase: ClassVar[str] = "sensed"

    def __call__(self, tick: TickView) -> bool:
        return tick.goal_distance < self.radius


@dataclass
class ForceLimit:
    """A taxel reading above ``task.max_force`` (paper §6: 100 N; the original code 50 N)."""

    max_force: float
    outcome: ClassVar[str] = Outcome.FORCE_LIMIT
    phase: ClassVar[str] = "sensed"

    def __call__(self, tick: TickView) -> bool:
        return bool(tick.reading.size and tick.reading.max() > self.max_force)


@dataclass
class Timeout:
    """``task.timeout`` of simulated time used up: n_max ticks (paper §6: 100 s)."""

    n_max: int
    outcome: ClassVar[str] = Outcome.TIMEOUT
    phase: ClassVar[str] = "sensed"

    def __call__(self, tick: TickView) -> bool:
        return tick.k >= self.n_max


class StuckRule:
    """The original campaign's "end-effector not moving" rule (``task.stuck_*``).

    At every sample the mean of the last ``A`` end-effector positions is kept; the trial is
    stuck when the latest mean lies less than ``d`` from the mean ``W − 1`` samples earlier,
    with A = stuck_average / control_dt and W = stuck_window / control_dt. That is the
    original code's comparison of the newest and the W-th newest entry of its buffer of
    50-sample means (W = 1000, d = 1 mm; docs/campaign_rules.md); it first applies once W
    means exist, A + W − 1 samples into the trial. The trial loop takes one sample per
    command the controller issues (every tick for a controller that commands at every tick,
    so the window is then ``stuck_window`` seconds), as the original monitor did
    (QS:sandbox_advait_darpa_m3/src/mid_level_control/log_and_monitor_node.py:477-479, 556,
    570-575: a flag set by each command on /sim_arm/command/jep, polled at 100 Hz).
    """

    def __init__(self, task: TaskParams, control_dt: float, n_max: int, d: int = 2) -> None:
        self.on = task.stuck_window > 0
        self.A = max(1, int(round(task.stuck_average / control_dt)))
        self.W = max(2, int(round(task.stuck_window / control_dt)))
        self.d2 = task.stuck_distance**2
        # Running sum of positions: csum[k + 1] = Σ_{j ≤ k} x_j, shape (n_max + 2, d).
        self._csum = np.zeros((n_max + 2, d)) if self.on else np.zeros((0, d))

    def __call__(self, k: int, x_ee: np.ndarray) -> bool:
        """Record sample ``k``'s end-effector position (d,) [m]; True when stuck."""
        if not self.on:
            return False
        cs = self._csum
        cs[k + 1] = cs[k] + x_ee
        j = k - (self.W - 1)  # the sample whose mean is compared with sample k's
        if j < self.A - 1:
            return False
        A = self.A
        delta = (cs[k + 1] - cs[k + 1 - A]) - (cs[j + 1] - cs[j + 1 - A])
        return float(delta @ delta) < self.d2 * A * A


class Stuck:
    """:class:`StuckRule` on the issued commands: one sample per command the controller
    issues (held ticks are not samples)."""

    outcome: ClassVar[str] = Outcome.STUCK
    phase: ClassVar[str] = "commanded"

    def __init__(self, task: TaskParams, control_dt: float, n_max: int, d: int) -> None:
        self.rule = StuckRule(task, control_dt, n_max, d)
        self.n_samples = 0

    def __call__(self, tick: TickView) -> bool:
        if not tick.issued:
            return False
        if self.rule(self.n_samples, tick.x_ee):
            return True
        self.n_samples += 1
        return False


def ending_rules(task: TaskParams, control_dt: float, n_max: int, d: int
                 ) -> list[EndingRule]:
    """A trial's ending rules, in the order they are checked (fresh state per trial)."""
    return [Success(task.success_radius), ForceLimit(task.max_force), Timeout(n_max),
            Stuck(task, control_dt, n_max, d)]
