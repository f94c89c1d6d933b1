"""Dynamic MPC on the 7-DoF arm in simulation: the gravity integral term (Eq. 37,
Algorithm 1) corrects what a gravity-model error leaves, as it did on DARCI (§7.2)."""

from __future__ import annotations

import dataclasses

import pytest
from test_spatial_arm import darci_params

from controllers.registry import make_controller
from worlds.params import TaskParams, WorldParams
from worlds.spatial.params import SpaceParams
from worlds.spatial.spaces import make_space_layout
from worlds.spatial.trial import run_spatial_trial


@pytest.mark.slow
def test_the_gravity_integral_closes_the_gap_a_gravity_model_error_leaves():
    """Ĝ = 0.9 G: the arm sags, the model (which has no gravity) does not know it, and the
    hand settles short of the goal; with d_grav it settles much closer. (With the sign of
    Eq. 37 as printed the integral would push the other way and the gap would grow.)"""
    arm_p = dataclasses.replace(darci_params(), gravity_model_scale=0.9)
    world = WorldParams(arm=arm_p, space=SpaceParams(n_trunks=0, n_leaves=0))
    arm = world.validate()
    task = TaskParams(timeout=10.0, success_radius=0.005, f_threshold=5.0, max_force=100.0)
    layout = make_space_layout(world.space, arm, 5)
    gaps = {}
    for name, opts in (("without", {}), ("with", {"grav_k_i": 0.02, "grav_x_th": 0.3})):
        ctrl = make_controller("dynamic_mpc", opts, arm, task.f_threshold, world.control_dt)
        gaps[name] = run_spatial_trial(world, task, layout, ctrl, arm=arm).final_distance
    assert gaps["without"] > 0.03  # the error is there to correct
    assert gaps["with"] < 0.5 * gaps["without"]
