"""Issue 39: which constraints of a failed dynamic-MPC QP conflict (the phase-one LP and its
Farkas certificate), and the elastic QP solved in its place (feasible by construction, the
same minimiser as the QP where that is feasible), checked on closed-form problems, against
a second solver and on QPs captured from real trials (tests/data/failing_qps.npz, made by
tests/data/make_failing_qps.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import random_contacts
from scipy.optimize import linprog

from controllers.base import Contacts, Observation
from controllers.dynamic_mpc import DynamicMPC, DynamicMPCParams
from controllers.elastic import FAMILIES, diagnose, elastic_qp, row_families, toward_q
from controllers.qp import HingeQP, solve_hinge_qp
from controllers.solvers import DaqpSolver, PiqpSolver
from worlds.planar.params import paper_arm

ARM = paper_arm()
DATA = Path(__file__).resolve().parent / "data" / "failing_qps.npz"
FIELDS = ("P", "c", "A", "lo", "hi", "H", "b", "w", "u_max")
IMPULSE, JOINTS, TORQUES, BOX = range(4)


def captured() -> list[dict[str, np.ndarray]]:
    """The captured failing ticks, each a dict of the stored arrays."""
    with np.load(DATA) as z:
        return [{k.split("/", 1)[1]: z[k] for k in z.files if k.startswith(f"{i}/")}
                for i in range(int(z["n"]))]


CAPTURED = captured()


def observation(cap: dict[str, np.ndarray]) -> Observation:
    contacts = Contacts(link=cap["link"], point=cap["point"], normal=cap["normal"],
                        force=cap["force"])
    return Observation(t=0.0, q=cap["q"], qdot=cap["qdot"], q_eq=cap["q_eq"],
                       x_ee=cap["x_ee"], goal=cap["goal"], contacts=contacts)


def stored_qp(cap: dict[str, np.ndarray]) -> HingeQP:
    return HingeQP(*(cap[f] for f in FIELDS))


def tiny_qp(A: np.ndarray, lo: np.ndarray, hi: np.ndarray, u_max: np.ndarray) -> HingeQP:
    n = A.shape[1]
    return HingeQP(np.eye(n), np.zeros(n), A, lo, hi, np.zeros((0, n)), np.zeros(0),
                   np.zeros(0), u_max)


def feasible(G: np.ndarray, h: np.ndarray) -> bool:
    """Whether G u ≤ h has a solution, by an LP of another form than the diagnosis's: no
    slacks, HiGHS's interior-point method."""
    res = linprog(np.zeros(G.shape[1]), A_ub=G, b_ub=h, bounds=[(None, None)] * G.shape[1],
                  method="highs-ipm")
    assert res.status in (0, 2), res.message
    return res.status == 0


# ---------------------------------------------------------------- closed forms


def test_a_row_beyond_the_box_conflicts_with_it_by_exactly_the_gap() -> None:
    """u ≤ −1 (an impulse row) against |u| ≤ 0.5: the least violation is 0.5, and the
    certificate weighs the row and the box's lower side equally."""
    qp = tiny_qp(np.array([[1.0]]), np.array([-np.inf]), np.array([-1.0]), np.array([0.5]))
    c = diagnose(qp, np.array([IMPULSE]))
    assert c.kind == "impulse+box" and c.infeasible
    assert c.violation == pytest.approx(0.5, abs=1e-9)
    assert c.y @ c.h == pytest.approx(-0.5, abs=1e-9)
    np.testing.assert_allclose(c.G.T @ c.y, 0.0, atol=1e-12)


def test_two_rows_that_exclude_each_other_leave_the_box_out() -> None:
    """u ≤ −1 (joint limit) and u ≥ 1 (impulse) in a box of 10: violation 2, no box in the
    certificate; with the box at 0.5 both still conflict (the LP names one subsystem)."""
    A = np.array([[1.0], [1.0]])
    qp = tiny_qp(A, np.array([-np.inf, 1.0]), np.array([-1.0, np.inf]), np.array([10.0]))
    c = diagnose(qp, np.array([JOINTS, IMPULSE]))
    assert c.kind == "impulse+joint_limits" and c.violation == pytest.approx(2.0, abs=1e-9)


def test_consistent_rows_are_no_conflict() -> None:
    qp = tiny_qp(np.array([[1.0, 1.0]]), np.array([-1.0]), np.array([1.0]),
                 np.array([0.5, 0.5]))
    c = diagnose(qp, np.array([TORQUES]))
    assert c.kind == "consistent" and not c.infeasible and c.violation == pytest.approx(0.0)


def test_row_families_follow_the_condensed_rows() -> None:
    """N·m joint rows, then impulse rows (unless Eq. 35 is soft), then torques (Eq. 36)."""
    fam = row_families(2, 3, True, True)
    assert [FAMILIES[i] for i in fam[::3]] == ["joint_limits"] * 2 + ["impulse"] * 2 + [
        "torques"] * 2
    assert (row_families(2, 3, False, False) == JOINTS).all()


# ---------------------------------------------------------------- captured QPs


@pytest.mark.parametrize("cap", CAPTURED, ids=[f"tick{int(c['tick'])}" for c in CAPTURED])
def test_captured_qp_is_the_controllers_and_daqp_calls_it_infeasible(cap) -> None:
    ctl = DynamicMPC(ARM, float(cap["f_threshold"]), 0.01)
    qp = ctl.build(observation(cap)).qp
    for f in FIELDS:
        np.testing.assert_allclose(getattr(qp, f), cap[f], rtol=1e-9, atol=1e-12, err_msg=f)
    assert not solve_hinge_qp(qp, True, DaqpSolver()).solved


@pytest.mark.parametrize("cap", CAPTURED, ids=[f"tick{int(c['tick'])}" for c in CAPTURED])
def test_captured_conflict_has_a_valid_certificate(cap) -> None:
    """The certificate is a Farkas one (y ≥ 0, Gᵀy = 0, hᵀy < 0), the rows it names are
    infeasible by themselves (a second LP), and here they are Eq. 35 and the Δq box: the
    impulse rows alone, without the box, are feasible."""
    ctl = DynamicMPC(ARM, float(cap["f_threshold"]), 0.01)
    qp = stored_qp(cap)
    c = diagnose(qp, ctl.families)
    assert c.kind == "impulse+box"
    y, G, h = c.y, c.G, c.h
    assert (y >= 0).all() and y @ h < 0
    assert np.abs(G.T @ y).max() <= 1e-9 * np.abs(G).max() * y.sum()
    assert y @ h == pytest.approx(-c.violation, rel=1e-6)
    named = y > 1e-9 * y.max()
    assert not feasible(G[named], h[named])
    # Every row of A satisfied with the box dropped: Eq. 35 alone can hold.
    up, down = np.isfinite(qp.hi), np.isfinite(qp.lo)
    assert feasible(np.vstack((qp.A[up], -qp.A[down])),
                    np.concatenate((qp.hi[up], -qp.lo[down])))


def test_a_failed_step_is_named_by_its_conflict() -> None:
    cap = CAPTURED[0]
    ctl = DynamicMPC(ARM, float(cap["f_threshold"]), 0.01)
    cmd = ctl.step(observation(cap))
    assert cmd.status.endswith(":impulse+box")


# ---------------------------------------------------------------- the elastic QP


@pytest.mark.parametrize(("rho", "expected"), [(1.0, 0.5), (1.8, 0.2), (10.0, -0.5)])
def test_elastic_qp_of_a_row_beyond_the_box_in_closed_form(rho: float, expected: float
                                                           ) -> None:
    """min ½u² − 2u + ρ max(u + 1, 0) over |u| ≤ 0.5 (the row u ≤ −1 cannot hold in the
    box): the hinge is linear there, so u* = clip(2 − ρ, −0.5, 0.5)."""
    qp = HingeQP(np.eye(1), np.array([-2.0]), np.array([[1.0]]), np.array([-np.inf]),
                 np.array([-1.0]), np.zeros((0, 1)), np.zeros(0), np.zeros(0),
                 np.array([0.5]))
    el = elastic_qp(qp, np.array([rho]))
    assert el.A.shape == (0, 1) and el.H.shape == (1, 1)
    for solver in (DaqpSolver(), PiqpSolver()):
        sol = solve_hinge_qp(el, True, solver)
        assert sol.solved and sol.u[0] == pytest.approx(expected, abs=1e-6)


def random_observation(rng: np.random.Generator, n: int) -> Observation:
    q = rng.uniform(ARM.q_min + 0.2, ARM.q_max - 0.2)
    return Observation(t=0.0, q=q, qdot=rng.normal(0, 0.02, 3), q_eq=q + rng.normal(0, 0.01, 3),
                       x_ee=ARM.fk(q), goal=np.array([0.6, 0.0]) + rng.normal(0, 0.05, 2),
                       contacts=random_contacts(rng, ARM, q, n, 12.0))


def test_where_the_qp_is_feasible_the_elastic_one_has_its_minimiser() -> None:
    """The exact-penalty theorem: with ρ above every KKT multiplier (here ρ = 10⁶ on every
    row) the elastic QP's minimiser is the QP's, on random feasible ticks, by DAQP and by
    piqp."""
    rng = np.random.default_rng(39)
    ctl = DynamicMPC(ARM, 5.0, 0.01)
    checked = 0
    for _ in range(30):
        qp = ctl.build(random_observation(rng, int(rng.integers(0, 4)))).qp
        hard = solve_hinge_qp(qp, True, DaqpSolver())
        if not hard.solved:
            continue
        el = elastic_qp(qp, np.full(qp.lo.size, 1e6))
        for solver in (DaqpSolver(), PiqpSolver()):
            soft = solve_hinge_qp(el, True, solver)
            assert soft.solved
            np.testing.assert_allclose(soft.u, hard.u, atol=2e-6)
        checked += 1
    assert checked >= 20


def elastic_cost(qp: HingeQP, rho: np.ndarray, u: np.ndarray) -> float:
    """The elastic objective written out: the QP's (hinges included) plus ρ times each
    row's violation."""
    Au = qp.A @ u
    over = np.maximum(Au - qp.hi, 0.0) + np.maximum(qp.lo - Au, 0.0)
    return qp.cost(u) + float(rho @ np.nan_to_num(over))


@pytest.mark.parametrize("cap", CAPTURED, ids=[f"tick{int(c['tick'])}" for c in CAPTURED])
def test_captured_qp_elastic_is_solved_and_no_worse_than_any_point_of_the_box(cap) -> None:
    """On every captured infeasible QP the elastic one is solved (both solvers, the same
    minimiser), inside the box, and its objective is no higher than at u = 0, at the
    phase-one LP's point of least violation, or at 200 random points of the box."""
    ctl = DynamicMPC(ARM, float(cap["f_threshold"]), 0.01, DynamicMPCParams())
    qp, rho = stored_qp(cap), ctl.elastic_weights
    el = elastic_qp(qp, rho)
    sols = [solve_hinge_qp(el, True, s) for s in (DaqpSolver(), PiqpSolver())]
    assert all(s.solved for s in sols)
    np.testing.assert_allclose(sols[0].u, sols[1].u, atol=1e-5)
    u = sols[0].u
    assert np.all(np.abs(u) <= qp.u_max + 1e-12)
    best = elastic_cost(qp, rho, u)
    c = diagnose(qp, ctl.families)
    G, h = c.G, c.h
    lp = linprog(np.concatenate((np.zeros(u.size), np.ones(h.size))),
                 A_ub=np.hstack((G, -np.eye(h.size))), b_ub=h,
                 bounds=[(None, None)] * u.size + [(0, None)] * h.size, method="highs")
    rng = np.random.default_rng(int(cap["tick"]))
    others = [np.zeros(u.size), np.clip(lp.x[:u.size], -qp.u_max, qp.u_max),
              *rng.uniform(-qp.u_max, qp.u_max, (200, u.size))]
    assert all(best <= elastic_cost(qp, rho, v) + 1e-7 * (1 + abs(best)) for v in others)


# ---------------------------------------------------------------- the fallback


def test_fallback_moves_q_eq_straight_toward_q_within_the_box() -> None:
    q, q_eq = np.array([0.0, 1.0, -1.0]), np.array([0.2, 0.95, -1.0])
    # The largest gap, 0.2 rad on joint 0, is twice the box: half of every gap.
    np.testing.assert_allclose(toward_q(q, q_eq, np.full(3, 0.1)), [-0.1, 0.025, 0.0])
    # Inside the box (or without one, Eq. 36's case): all the way, q_eq = q.
    np.testing.assert_array_equal(toward_q(q, q_eq, np.full(3, 0.5)), q - q_eq)
    np.testing.assert_array_equal(toward_q(q, q_eq, np.full(3, np.inf)), q - q_eq)
    np.testing.assert_array_equal(toward_q(q, q, np.full(3, 0.1)), np.zeros(3))


def one_contact_statics(K_p: np.ndarray, k_c: float, a: np.ndarray, q_c: np.ndarray,
                        q_eq: np.ndarray) -> tuple[np.ndarray, float]:
    """The rest pose q and force f of K_p(q_eq − q) = k_c a aᵀ(q − q_c), f = k_c aᵀ(q − q_c)."""
    q = np.linalg.solve(K_p + k_c * np.outer(a, a), K_p @ q_eq + k_c * a * (a @ q_c))
    return q, float(k_c * a @ (q - q_c))


def test_fallback_lowers_one_contacts_static_force() -> None:
    """One contact, the linear model's statics (no gravity in the plane): K_p(q_eq − q) =
    k_c a aᵀ(q − q_c) with a = J_cᵀn̂ and f = k_c aᵀ(q − q_c). q_eq' = q_eq + λ(q − q_eq) gives
    f' = f(1 − λ + λ/(1 + k_c aᵀK_p⁻¹a)) < f for λ > 0 (docs/design.md §2.2), checked by
    solving the statics directly."""
    rng = np.random.default_rng(5)
    K_p, k_c = np.diag([30.0, 20.0, 15.0]), 48000.0
    checked = 0
    for _ in range(40):
        a, q_c = rng.normal(size=3), rng.normal(size=3)
        q_eq = q_c + rng.normal(size=3)
        q, f = one_contact_statics(K_p, k_c, a, q_c, q_eq)
        if f <= 0:  # not in contact
            continue
        dq = toward_q(q, q_eq, np.full(3, 0.1))
        lam = min(1.0, 0.1 / np.abs(q - q_eq).max())
        _, f_new = one_contact_statics(K_p, k_c, a, q_c, q_eq + dq)
        ratio = 1 - lam + lam / (1 + k_c * a @ np.linalg.solve(K_p, a))
        assert f_new == pytest.approx(f * ratio, rel=1e-6) and f_new < f
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("cap", CAPTURED, ids=[f"tick{int(c['tick'])}" for c in CAPTURED])
def test_fallback_predicts_no_force_above_holdings(cap) -> None:
    """On the captured ticks, the linear model's largest force over the horizon after the
    fallback (then q_eq held) is no higher than after holding q_eq, contact by contact, and
    the pressing contact's stays below its measured force. (Step by step it is not: at one
    step of the horizon a contact's prediction is 0.3 N above holding's.)"""
    ctl = DynamicMPC(ARM, float(cap["f_threshold"]), 0.01)
    obs = observation(cap)
    b = ctl.build(obs)
    u = np.zeros(ctl.nu * 3)
    hold = b.model.predicted_forces((b.x_free[1:] + b.Gam @ u)[:, 3:])
    u[:3] = toward_q(obs.q, obs.q_eq, ctl.horizon.u_max[:3])
    moved = b.model.predicted_forces((b.x_free[1:] + b.Gam @ u)[:, 3:])
    assert np.all(moved.max(axis=0) <= hold.max(axis=0) + 1e-9)
    top = int(np.argmax(obs.contacts.force))
    assert moved[:, top].max() < obs.contacts.force[top]
