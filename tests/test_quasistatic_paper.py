"""quasistatic_mpc_paper: the lab's loop around the quasistatic QP (docs/quasistatic_original.md).

Expected steps are worked out from the free-space solution of docs/design.md §2's QP,
Δφ* = (JᵀJ + w K_jᵀK_j)⁻¹ Jᵀ Δx_g (P2 = K_j⁻¹ without contacts), and from the lag rule
q_eq[k+1] = q_eq[k−L] + Δφ_k, never from the controller's own code.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import attribute_docs, controller_conf, random_contacts
from reference_arm import point_jacobian

from controllers.base import Contacts, Observation
from controllers.quasistatic_mpc import QuasistaticMPC
from controllers.quasistatic_paper import QuasistaticMPCPaper, QuasistaticMPCPaperParams
from controllers.registry import CONTROLLERS, make_controller, make_params
from worlds.planar.params import paper_arm

ARM = paper_arm()
GOAL = np.array([0.6, 0.0])
Q0 = np.deg2rad([-50.0, 70.0, 145.0])  # the lab's start, jep_start (SW:603)
K_J = np.diag([30.0, 20.0, 15.0])
CONF = Path(__file__).resolve().parents[1] / "conf" / "controller"


def ctl(**kw) -> QuasistaticMPCPaper:
    return QuasistaticMPCPaper(ARM, 5.0, 0.01, QuasistaticMPCPaperParams(**kw))


def free_step(q: np.ndarray, goal: np.ndarray, size: float = 5e-4) -> np.ndarray:
    """Δφ* of docs/design.md §2 in free space for a hand step of ``size`` [m] toward ``goal``."""
    D, x = ARM.jacobian_ee(q), ARM.fk(q)
    step = size * (goal - x) / np.linalg.norm(goal - x)
    return np.linalg.solve(D.T @ D + 1e-5 * K_J.T @ K_J, D.T @ step)


def frozen_run(c: QuasistaticMPCPaper, n: int) -> tuple[list[np.ndarray], np.ndarray]:
    """n ticks with the arm held at Q0 (only q_eq moves, as the testbed applies dq_eq)."""
    q_eq, out = Q0.copy(), []
    for k in range(n):
        cmd = c.step(Observation(t=0.01 * k, q=Q0, qdot=np.zeros(3), q_eq=q_eq.copy(),
                                 x_ee=ARM.fk(Q0), goal=GOAL))
        assert cmd.solved, cmd.status
        out.append(cmd.dq_eq)
        q_eq = q_eq + cmd.dq_eq
    return out, q_eq


# ---------------------------------------------------------------- hand-worked steps
def test_lag_one_advances_the_equilibrium_every_other_tick() -> None:
    """L = 1: q_eq[1] = q_eq[−1] + Δφ = Q0 + Δφ*, q_eq[2] = q_eq[0] + Δφ* = Q0 + Δφ*,
    q_eq[3] = Q0 + 2Δφ*, ...: steps Δφ*, 0, Δφ*, 0, ...; 3Δφ* after 6 ticks, half speed."""
    d = free_step(Q0, GOAL)
    steps, q_eq = frozen_run(ctl(), 6)
    for k, s in enumerate(steps):
        np.testing.assert_allclose(s, d if k % 2 == 0 else 0.0, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(q_eq - Q0, 3 * d, rtol=1e-6)
    # The equilibrium's hand moves 0.5 mm per two ticks (less the w-shrinkage, < 10 % here).
    adv = np.linalg.norm(ARM.jacobian_ee(Q0) @ (q_eq - Q0)) / 6
    assert 0.9 * 2.5e-4 < adv <= 2.5e-4


def test_lag_two_advances_every_third_tick() -> None:
    """L = 2: q_eq[k+1] = q_eq[k−2] + Δφ*: Q0+Δ, Q0+Δ, Q0+Δ, Q0+2Δ, Q0+2Δ, Q0+2Δ, Q0+3Δ."""
    d = free_step(Q0, GOAL)
    steps, q_eq = frozen_run(ctl(ep_lag_ticks=2, obs_delay_ticks=0), 7)
    for k, s in enumerate(steps):
        np.testing.assert_allclose(s, d if k % 3 == 0 else 0.0, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(q_eq - Q0, 3 * d, rtol=1e-6)


def test_lag_zero_is_full_speed() -> None:
    d = free_step(Q0, GOAL)
    steps, q_eq = frozen_run(ctl(ep_lag_ticks=0), 4)
    for s in steps:
        np.testing.assert_allclose(s, d, rtol=1e-6, atol=1e-12)


def test_control_period_two_holds_every_other_tick() -> None:
    """N = 2 (the 20 ms-loop explanation): Δφ*, held, Δφ*, held; same net half speed."""
    c = ctl(ep_lag_ticks=0, obs_delay_ticks=0, control_period_ticks=2)
    d = free_step(Q0, GOAL)
    q_eq = Q0.copy()
    for k in range(4):
        cmd = c.step(Observation(t=0.01 * k, q=Q0, qdot=np.zeros(3), q_eq=q_eq,
                                 x_ee=ARM.fk(Q0), goal=GOAL))
        if k % 2:
            assert np.all(cmd.dq_eq == 0.0) and cmd.solved and "held" in cmd.status
            assert not cmd.issued  # not a sample of the stuck rule's monitor
        else:
            np.testing.assert_allclose(cmd.dq_eq, d, rtol=1e-6, atol=1e-12)
            assert cmd.issued
        q_eq = q_eq + cmd.dq_eq


def test_observation_delay_builds_on_the_previous_observation() -> None:
    """d = 1: at tick 1 the step is Δφ* of tick 0's configuration and goal."""
    qa, qb = Q0, Q0 + np.array([0.1, -0.1, 0.05])
    ga, gb = GOAL, np.array([0.3, 0.4])
    c = ctl(ep_lag_ticks=0, obs_delay_ticks=1)
    first = c.step(Observation(t=0.0, q=qa, qdot=np.zeros(3), q_eq=qa, x_ee=ARM.fk(qa), goal=ga))
    second = c.step(Observation(t=0.01, q=qb, qdot=np.zeros(3), q_eq=qb, x_ee=ARM.fk(qb),
                                goal=gb))
    np.testing.assert_allclose(first.dq_eq, free_step(qa, ga), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(second.dq_eq, free_step(qa, ga), rtol=1e-6, atol=1e-12)
    assert np.linalg.norm(second.dq_eq - free_step(qb, gb)) > 1e-4  # the fresh step differs


@pytest.mark.parametrize(("period", "bound"), [(1, 0.1), (2, 0.2), (3, 0.2)])
def test_force_rate_bound_uses_the_capped_period(period: int, bound: float) -> None:
    """A taxel at the hand, 1 N, normal along the hand step: going the whole 0.5 mm would add
    k_c·0.5 mm = 0.5 N, so the bound Δf ≤ min(f_thr − f, 10 N/s · min(N, 2) · 10 ms) is
    active: 0.1 N at N = 1, 0.2 N at N = 2 and still 0.2 N at N = 3 (lab cap, ES:578)."""
    x = ARM.fk(Q0)
    n_hat = (GOAL - x) / np.linalg.norm(GOAL - x)
    contacts = Contacts(link=np.array([2]), point=x[None], normal=n_hat[None],
                        force=np.array([1.0]))
    obs = Observation(t=0.0, q=Q0, qdot=np.zeros(3), q_eq=Q0, x_ee=x, goal=GOAL,
                      contacts=contacts)
    c = ctl(ep_lag_ticks=0, obs_delay_ticks=0, control_period_ticks=period)
    cmd = c.step(obs)
    assert cmd.solved
    J = point_jacobian(ARM, Q0, 2, x)
    dq = np.linalg.solve(K_J + 1000.0 * J.T @ np.outer(n_hat, n_hat) @ J, K_J @ cmd.dq_eq)
    assert 1000.0 * n_hat @ J @ dq == pytest.approx(bound, abs=1e-6)


def test_equilibrium_box_pushes_an_equilibrium_outside_the_limits_back() -> None:
    """φ 0.01 rad above q_max,0: Δφ_0 ≤ 10 (q_max,0 − φ_0) = −0.1 rad (ESM:207-217)."""
    q = 0.5 * (ARM.q_min + ARM.q_max)
    phi = q.copy()
    phi[0] = ARM.q_max[0] + 0.01
    obs = Observation(t=0.0, q=q, qdot=np.zeros(3), q_eq=phi, x_ee=ARM.fk(q), goal=GOAL)
    cmd = ctl(ep_lag_ticks=0, obs_delay_ticks=0).step(obs)
    assert cmd.solved and cmd.dq_eq[0] <= -0.1 + 1e-7
    off = ctl(ep_lag_ticks=0, obs_delay_ticks=0, jep_box_scale=0.0).step(obs)
    assert off.solved and np.all(np.abs(off.dq_eq) < 0.02)


# ---------------------------------------------------------------- same QP as quasistatic_mpc
@pytest.mark.parametrize("seed", range(12))
def test_without_the_loop_effects_it_is_quasistatic_mpc_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    ref = QuasistaticMPC(ARM, 5.0, 0.01)
    c = ctl(ep_lag_ticks=0, obs_delay_ticks=0, control_period_ticks=1, jep_box_scale=0.0)
    for i in range(4):
        q = rng.uniform(ARM.q_min + 0.15, ARM.q_max - 0.15)
        obs = Observation(t=0.01 * i, q=q, qdot=rng.normal(0, 0.02, 3),
                          q_eq=q + rng.normal(0, 0.01, 3), x_ee=ARM.fk(q),
                          goal=GOAL + rng.normal(0, 0.05, 2),
                          contacts=random_contacts(rng, ARM, q, (seed + i) % 5, 8.0))
        a, b = c.step(obs), ref.step(obs)
        assert a.solved == b.solved and a.status == b.status
        assert np.array_equal(a.dq_eq, b.dq_eq)


# ---------------------------------------------------------------- invariants
def test_random_observations_give_finite_bounded_steps() -> None:
    c = make_controller("quasistatic_mpc_paper", {}, ARM, 5.0, 0.01)
    rng = np.random.default_rng(7)
    prev_q_eq = None
    for i in range(30):
        q = rng.uniform(ARM.q_min + 0.15, ARM.q_max - 0.15)
        q_eq = q + rng.normal(0, 0.01, 3)
        obs = Observation(t=0.01 * i, q=q, qdot=np.zeros(3), q_eq=q_eq, x_ee=ARM.fk(q),
                          goal=GOAL, contacts=random_contacts(rng, ARM, q, i % 6, 12.0))
        cmd = c.step(obs)
        assert cmd.dq_eq.shape == (3,) and np.all(np.isfinite(cmd.dq_eq))
        if not cmd.solved:
            assert np.all(cmd.dq_eq == 0.0)
        elif prev_q_eq is not None:
            # dq_eq = (φ − q_eq) + Δφ with φ last tick's q_eq; a 0.5 mm step needs ~1e-3 rad.
            assert np.all(np.abs(cmd.dq_eq - (prev_q_eq - q_eq)) < 0.05)
        prev_q_eq = q_eq


def test_at_the_goal_at_rest_nothing_moves() -> None:
    c = make_controller("quasistatic_mpc_paper", {}, ARM, 5.0, 0.01)
    q = np.deg2rad([-40.0, 80.0, 120.0])
    for k in range(4):
        cmd = c.step(Observation(t=0.01 * k, q=q, qdot=np.zeros(3), q_eq=q, x_ee=ARM.fk(q),
                                 goal=ARM.fk(q)))
        assert cmd.solved and np.all(np.abs(cmd.dq_eq) < 1e-9)


def test_reset_forgets_the_history() -> None:
    c, fresh = ctl(), ctl()
    frozen_run(c, 3)
    c.reset()
    obs = Observation(t=0.0, q=Q0, qdot=np.zeros(3), q_eq=Q0, x_ee=ARM.fk(Q0), goal=GOAL)
    assert np.array_equal(c.step(obs).dq_eq, fresh.step(obs).dq_eq)


# ---------------------------------------------------------------- registry and YAML
def test_registry_builds_it_from_its_yaml_with_every_parameter_unit_and_source() -> None:
    text = (CONF / "quasistatic_mpc_paper.yaml").read_text()
    # The defaults are the lab's (the dataclass's); the YAML names only the arm's gains.
    assert yaml.safe_load(text)["params"] == {"Kp": "${world.arm.Kp}"}
    conf = controller_conf("quasistatic_mpc_paper")
    assert conf["name"] == "quasistatic_mpc_paper"
    params = make_params("quasistatic_mpc_paper", conf["params"])
    assert params == QuasistaticMPCPaperParams(Kp=ARM.Kp.tolist())
    assert set(conf["params"]) == set(vars(QuasistaticMPCPaperParams()))
    c = make_controller("quasistatic_mpc_paper", conf["params"], ARM, 5.0, 0.01)
    assert isinstance(c, QuasistaticMPCPaper) and c.name == "quasistatic_mpc_paper"
    # The lab's parameters carry a unit and a source line in the dataclass's docstring; the
    # solver and the perturbation are the testbed's choices of arithmetic
    # (controllers/solvers.py), not the lab's.
    docs = attribute_docs(QuasistaticMPCPaperParams)
    for key in set(conf["params"]) - {"solver", "perturb"}:
        entry = docs[key]
        assert re.search(r"\[[^\]]+\]", entry) and re.search(r"\([^)]*:\d", entry), entry


def test_todays_quasistatic_mpc_is_still_registered_with_its_values() -> None:
    assert CONTROLLERS["quasistatic_mpc"][0] is QuasistaticMPC
    p = make_params("quasistatic_mpc", {})
    assert (p.k_c, p.w, p.delta, p.force_rate, p.hand_speed) == (1000.0, 1e-5, 0.2, 10.0, 0.05)
    assert not hasattr(p, "ep_lag_ticks")


# ---------------------------------------------------------------- free space in PyBullet
#: Lab's quasistatic hand speed, path length / duration over successful trials (DYN branch,
#: sandbox_marc_darpa_m3/scripts/pdf_results/*_results.txt line 9): 0.0247-0.0255 m/s.
LAB_SPEED = 0.025


@pytest.fixture(scope="module")
def free_space():
    """Time and speed to the goal (0.6, 0) and the eight grid goals (r 0.5, 0.6, 0.7 m),
    no obstacles, success radius 1.5 cm (the lab's stopping distance, SW:918)."""
    from worlds.params import TaskParams, WorldParams
    from worlds.planar.clutter import Layout, grid_goals
    from worlds.planar.trial import run_trial

    world, task = WorldParams(n_objects=0), TaskParams(success_radius=0.015)
    arm = world.validate()
    goals = [GOAL, *grid_goals(world)]
    out = {}
    for name in ("quasistatic_mpc", "quasistatic_mpc_paper"):
        out[name] = [run_trial(world, task, Layout(centers=np.zeros((0, 2)),
                                                   radius=world.obstacle_radius, goal=g),
                               make_controller(name, {}, arm, 5.0, world.control_dt), arm=arm)
                     for g in goals]
    for name, recs in out.items():
        figures = (f"{r.duration:.2f} s/{100 * r.path_length / r.duration:.2f} cm/s"
                   for r in recs)
        print(f"\n{name}: " + ", ".join(figures))
    return out


@pytest.mark.slow
def test_free_space_reach_takes_twice_as_long_as_quasistatic_mpc(free_space) -> None:
    """Half speed from the lost increments: the same path in 1.8-2.05× the time."""
    for qs, paper in zip(free_space["quasistatic_mpc"], free_space["quasistatic_mpc_paper"],
                         strict=True):
        assert qs.success and paper.success
        assert qs.solver_failures == 0 and paper.solver_failures == 0
        assert paper.path_length == pytest.approx(qs.path_length, rel=0.02)
        assert 1.8 < paper.duration / qs.duration < 2.05


@pytest.mark.slow
def test_free_space_hand_speed_is_near_the_labs(free_space) -> None:
    """Mean path length / duration: within 15 % of the lab's 2.5 cm/s (measured here
    2.2 cm/s; the lab's figure is over cluttered successes, see the doc), while today's
    quasistatic_mpc runs at 4-5 cm/s (nominal 5 cm/s)."""
    def speed(recs):
        return float(np.mean([r.path_length / r.duration for r in recs]))
    assert abs(speed(free_space["quasistatic_mpc_paper"]) / LAB_SPEED - 1) < 0.15
    assert 0.04 < speed(free_space["quasistatic_mpc"]) < 0.05
