"""The original campaign's rules, each an option (docs/campaign_rules.md): the stuck rule,
grid goals, goal clearance, contact damping, and what +preset=paper composes."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from hydra import compose, initialize_config_module

from campaign.cell import plan_cell
from campaign.config import register_configs
from clutterbench.errors import ConfigError
from controllers.base import Command, Controller, Observation
from worlds.params import TaskParams, WorldParams
from worlds.planar.clutter import Layout, grid_goals, make_layout
from worlds.planar.scene import Scene
from worlds.planar.trial import run_trial
from worlds.record import Outcome
from worlds.rules import StuckRule


def _original_stuck_tick(x: np.ndarray, hist: int = 50, step: int = 1000,
                         thresh: float = 0.001) -> int | None:
    """The original rule written out as the lab's code reads: after each sample, append the
    mean of the last ``hist`` positions to a buffer; once the buffer holds ``step`` means,
    the arm is stuck when buffer[-1] and buffer[-step] are less than ``thresh`` apart."""
    means: list[np.ndarray] = []
    for k in range(len(x)):
        if k + 1 >= hist:
            means.append(x[k + 1 - hist:k + 1].mean(axis=0))
        if len(means) >= step and np.linalg.norm(means[-1] - means[-step]) < thresh:
            return k
    return None


def _stuck_tick(x: np.ndarray, task: TaskParams) -> int | None:
    rule = StuckRule(task, 0.01, len(x))
    for k, xk in enumerate(x):
        if rule(k, xk):
            return k
    return None


@pytest.mark.parametrize("case", ["still", "slowing", "creeping", "oscillating"])
def test_stuck_rule_matches_the_original_buffer_of_means(case):
    t = np.arange(3000) * 0.01
    if case == "still":
        x = np.zeros((3000, 2)) + [0.1, -0.2]
    elif case == "slowing":  # decelerates to a stop: stuck some time after it stops
        s = 0.3 * (1 - np.exp(-t / 2.0))
        x = np.column_stack([s, 0.5 * s])
    elif case == "creeping":  # 0.11 mm/s: 1.1 mm per 10 s, never stuck
        x = np.column_stack([1.1e-4 * t, np.zeros_like(t)])
    else:  # fast oscillation about a fixed point: its mean does not move, so stuck
        x = np.column_stack([0.01 * np.sin(2 * np.pi * 5 * t), np.zeros_like(t)])
    task = TaskParams(stuck_window=10.0, stuck_average=0.5, stuck_distance=0.001)
    assert _stuck_tick(x, task) == _original_stuck_tick(x)
    if case == "creeping":
        assert _stuck_tick(x, task) is None
    else:  # never before the buffer holds 1000 means: sample 1049, tick 1048
        assert _stuck_tick(x, task) >= 1048


def test_stuck_rule_off_by_default():
    x = np.zeros((2000, 2))
    assert _stuck_tick(x, TaskParams()) is None


class _Hold(Controller):
    """Never moves q_eq."""

    def __init__(self, *a, **k) -> None:
        pass

    def reset(self) -> None:
        pass

    def step(self, obs: Observation) -> Command:
        return Command(np.zeros(3))


def test_a_trial_that_never_moves_ends_stuck_at_10_48_s(arm):
    world = WorldParams(n_objects=0)
    lay = Layout(np.zeros((0, 2)), 0.01, np.array([0.6, 0.0]))
    rec = run_trial(world, TaskParams(stuck_window=10.0), lay, _Hold(), arm=arm)
    assert rec.outcome == Outcome.STUCK
    assert rec.duration == pytest.approx(10.48)
    off = run_trial(world, TaskParams(timeout=12.0), lay, _Hold(), arm=arm)
    assert off.outcome == Outcome.TIMEOUT and off.duration == pytest.approx(12.0)


class _HoldEveryOther(_Hold):
    """Never moves q_eq, and sends a command only at every other tick (a 50 Hz loop)."""

    def reset(self) -> None:
        self.k = 0

    def step(self, obs: Observation) -> Command:
        self.k += 1
        return Command(np.zeros(3), issued=self.k % 2 == 1)


def test_the_stuck_rule_samples_once_per_issued_command(arm):
    """The original monitor sampled once per command: at 50 Hz its 1000-sample window and
    50-sample mean span twice the time, so a still arm ends stuck at sample 1048 = tick 2096
    (20.96 s), not 10.48 s."""
    world = WorldParams(n_objects=0)
    lay = Layout(np.zeros((0, 2)), 0.01, np.array([0.6, 0.0]))
    ctrl = _HoldEveryOther()
    rec = run_trial(world, TaskParams(stuck_window=10.0), lay, ctrl, arm=arm)
    assert rec.outcome == Outcome.STUCK
    assert rec.duration == pytest.approx(20.96)


@pytest.mark.parametrize(("key", "value"), [("stuck_window", -1.0), ("stuck_window", np.nan),
                                            ("stuck_average", 0.0), ("stuck_average", 11.0),
                                            ("stuck_distance", -0.001)])
def test_bad_stuck_values_name_the_key(key, value):
    task = TaskParams(**({"stuck_window": 10.0} | {key: value}))
    with pytest.raises(ConfigError, match=f"task.{key}"):
        task.validate()


def test_grid_goals_are_the_original_polar_grid(arm):
    world = WorldParams(n_objects=80, goal_mode="grid")
    world.validate()
    g = grid_goals(world)
    r = np.hypot(*g.T)
    th = np.rad2deg(np.arctan2(g[:, 1], g[:, 0]))
    expect = [(0.5, -30), (0.5, 0), (0.5, 30), (0.6, -15), (0.6, 15), (0.7, -30), (0.7, 0),
              (0.7, 30)]
    np.testing.assert_allclose(np.column_stack([r, th]), expect, atol=1e-12)
    layouts = [make_layout(world, arm, 11, i) for i in range(8)]
    for i, lay in enumerate(layouts):  # one layout, eight goals
        np.testing.assert_array_equal(lay.centers, layouts[0].centers)
        np.testing.assert_allclose(lay.goal, g[i])
    with pytest.raises(IndexError):
        make_layout(world, arm, 11, 8)


def test_goal_clearance_switch(arm):
    """With clearance every obstacle surface stays r_arm + r away from every grid goal;
    without it, some of 40 dense layouts put an obstacle over a goal."""
    def min_gap(clear: bool) -> float:
        world = WorldParams(n_objects=80, goal_mode="grid", goal_clearance=clear)
        gaps = []
        for s in range(40):
            c = make_layout(world, arm, s).centers
            gaps.append(np.min(np.linalg.norm(c[:, None] - grid_goals(world)[None], axis=2)))
        return min(gaps)

    clear = arm.radius + 0.01
    assert min_gap(True) >= clear
    assert min_gap(False) < clear


def test_contact_damping_reaches_the_simulator(arm):
    world = WorldParams(n_objects=0, contact_damping=1.0, contact_stiffness=48000.0)
    sc = Scene.build(world, arm, Layout(np.zeros((0, 2)), 0.01, np.array([0.6, 0.0])))
    for j in sc.joints:
        info = p.getDynamicsInfo(sc.arm_id, j, physicsClientId=sc.cid)
        assert info[8] == pytest.approx(1.0) and info[9] == pytest.approx(48000.0)


def test_paper_preset_composes_the_original_rules(tmp_path):
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=["+preset=paper", "campaign.n_trials=16",
                                           "controller=dynamic_mpc"])
    assert cfg.task.success_radius == 0.015 and cfg.task.max_force == 50.0
    assert cfg.task.stuck_window == 10.0 and cfg.task.stuck_distance == 0.001
    assert cfg.world.goal_mode == "grid" and cfg.world.goal_clearance is False
    assert cfg.world.contact_damping == 1.0
    plan = plan_cell(cfg, tmp_path / "store")
    # 16 trials = 2 layouts x 8 goals, matched by index across cells.
    seeds = [s.layout_seed for s in plan.specs]
    assert len(set(seeds[:8])) == 1 and len(set(seeds[8:])) == 1 and seeds[0] != seeds[8]
    assert [s.goal_index for s in plan.specs] == list(range(8)) * 2
