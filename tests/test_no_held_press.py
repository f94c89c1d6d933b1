"""Issue 39 in closed loop: the trial whose held q_eq pressed 84.9 N for 84 s (campaign seed
4711, 80 objects, 5 N, trial 6, the default ``dynamic_mpc``) no longer holds a force above
3 f_thr for 1 s, with the elastic QP or with the fallback alone (a solver broken for good);
the same trial with the failed ticks held (revision 2's behaviour) still does, so the test
can fail."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from campaign.identity import layout_seed
from controllers.base import Command
from controllers.dynamic_mpc import DynamicMPC
from worlds.params import TaskParams, WorldParams
from worlds.planar.clutter import make_layout
from worlds.planar.trial import run_trial

pytestmark = pytest.mark.slow

F_THR = 5.0


class Holding(DynamicMPC):
    """Revision 2's dynamic MPC: a failed solve holds q_eq."""

    def _recover(self, obs, t, status, t0, solve_time) -> Command:  # noqa: ANN001
        self.n_failures += 1
        return Command(dq_eq=np.zeros(self.arm.m), solved=False, status=f"held:{status}")


def longest_run_above(rec, limit: float) -> int:
    """Ticks in the longest run with some taxel above ``limit`` [N], by a loop."""
    hot = sorted(set(rec.forces.tick[rec.forces.force > limit].tolist()))
    best = run = 0
    for i, t in enumerate(hot):
        run = run + 1 if i and t == hot[i - 1] + 1 else 1
        best = max(best, run)
    return best


class FailingFrom:
    """A solver that fails every solve from the ``start``-th on (DAQP's iteration limit)."""

    def __init__(self, inner, start: int) -> None:  # noqa: ANN001
        self.inner, self.start, self.calls = inner, start, 0
        self.name = inner.name

    def solve(self, *args, **kwargs):  # noqa: ANN002, ANN003
        self.calls += 1
        sol = self.inner.solve(*args, **kwargs)
        if self.calls < self.start:
            return sol
        return dataclasses.replace(sol, u=np.zeros_like(sol.u), solved=False,
                                   status="DAQP_ITERLIMIT")


class BrokenSolver(DynamicMPC):
    """Dynamic MPC whose solver breaks down for good at tick 1 500, before the plateau."""

    def __init__(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003
        super().__init__(*args, **kwargs)
        self.solver = FailingFrom(self.solver, 1500)


@pytest.fixture(scope="module")
def trial6():
    # The plateau starts at 15.6 s (tick 1 562); 25 s shows 9 s of it.
    world, task = WorldParams(n_objects=80), TaskParams(f_threshold=F_THR, timeout=25.0)
    arm = world.validate()
    layout = make_layout(world, arm, layout_seed(4711, 80, 6))
    return {cls.__name__: run_trial(world, task, layout, cls(arm, F_THR, world.control_dt),
                                    arm=arm)
            for cls in (DynamicMPC, Holding, BrokenSolver)}


def test_held_q_eq_presses_for_seconds(trial6) -> None:
    held = trial6["Holding"]
    assert held.solver_failures > 500
    assert longest_run_above(held, 3 * F_THR) * 0.01 > 5.0 and held.max_force > 80.0


def test_the_elastic_qp_lets_go(trial6) -> None:
    rec = trial6["DynamicMPC"]
    assert set(rec.step_statuses) == {"elastic:impulse+box"}
    # 7 elastic ticks where holding failed on 938 (of 2 500)
    assert rec.solver_failures == 0 and sum(rec.step_statuses.values()) < 0.01 * rec.n_steps
    assert longest_run_above(rec, 3 * F_THR) * 0.01 < 1.0


def test_a_solver_that_never_solves_again_lets_go(trial6) -> None:
    """From tick 1 500 on no QP is solved (the QP, then the elastic one): every tick is
    the fallback, q_eq follows q, and the press of the held trial never builds up."""
    rec = trial6["BrokenSolver"]
    assert rec.solver_failures == rec.n_steps - 1499
    assert set(rec.step_statuses) == {"fallback:DAQP_ITERLIMIT"}
    assert longest_run_above(rec, 3 * F_THR) * 0.01 < 1.0
