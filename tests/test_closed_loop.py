"""Closed loop in the PyBullet testbed on a fixed handful of low-clutter trials (paper §6).

The trials are those of campaign seed 0 at 20 objects, indices 5-30, in which both MPCs
touched the clutter (read off the reproduction campaign): twelve matched environments.
"""

from __future__ import annotations

import numpy as np
import pytest

from campaign.identity import layout_seed
from controllers.registry import make_controller
from worlds.params import TaskParams, WorldParams
from worlds.planar.clutter import make_layout
from worlds.planar.trial import run_trial

pytestmark = pytest.mark.slow

TRIALS = [5, 8, 14, 15, 18, 20, 21, 23, 26, 28, 29, 30]
F_THR = 5.0


@pytest.fixture(scope="module")
def records():
    world, task = WorldParams(n_objects=20), TaskParams(f_threshold=F_THR, timeout=30.0)
    arm = world.validate()
    out = {}
    for name in ("naive", "quasistatic_mpc", "dynamic_mpc"):
        out[name] = []
        for i in TRIALS:
            layout = make_layout(world, arm, layout_seed(0, world.n_objects, i))
            ctrl = make_controller(name, {}, arm, F_THR, world.control_dt)
            out[name].append(run_trial(world, task, layout, ctrl, arm=arm))
    return out


def _p99(recs) -> float:
    return float(np.percentile(np.concatenate([r.force_samples for r in recs]), 99))


def test_mpcs_hold_forces_near_threshold_where_naive_does_not(records):
    assert _p99(records["naive"]) > 4 * F_THR  # ignoring contact: forces run away
    for name in ("quasistatic_mpc", "dynamic_mpc"):
        assert _p99(records[name]) < 1.6 * F_THR, name
        assert all(r.solver_failures <= 0.01 * r.n_steps for r in records[name])


def test_dynamic_mpc_is_faster_on_trials_both_complete(records):
    both = [(d.time_to_complete, q.time_to_complete)
            for d, q in zip(records["dynamic_mpc"], records["quasistatic_mpc"], strict=True)
            if d.success and q.success]
    assert len(both) >= 8
    t_dyn, t_qs = np.mean(both, axis=0)
    assert t_dyn < t_qs
