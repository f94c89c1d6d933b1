"""Issue 39: which constraints of a failed dynamic-MPC QP conflict (the phase-one LP and its
Farkas certificate), checked on closed-form problems and on QPs captured from real trials
(tests/data/failing_qps.npz, made by tests/data/make_failing_qps.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from controllers.base import Contacts, Observation
from controllers.dynamic_mpc import DynamicMPC
from controllers.elastic import FAMILIES, diagnose, row_families
from controllers.qp import HingeQP, solve_hinge_qp
from controllers.solvers import DaqpSolver
from worlds.params import paper_arm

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
