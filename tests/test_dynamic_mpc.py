"""Dynamic MPC (Eqs. 26-35) against an independent solve, its constraints and behaviour;
the registry's checks of its parameters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import random_contacts
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, minimize

from clutterbench.errors import ConfigError
from controllers.base import Contacts, Observation
from controllers.dynamic_mpc import DynamicMPC, DynamicMPCParams
from controllers.elastic import elastic_qp
from controllers.qp import solve_hinge_qp
from controllers.registry import make_controller
from worlds.planar.params import paper_arm

ARM = paper_arm()
GOAL = np.array([0.6, 0.0])
CONF = Path(__file__).resolve().parents[1] / "conf" / "controller"


def random_observation(rng: np.random.Generator, n: int, qdot_scale: float = 0.02
                       ) -> Observation:
    """q inside the limits, small q̇ and q_eq offsets, n taxels on the arm surface."""
    q = rng.uniform(ARM.q_min + 0.15, ARM.q_max - 0.15)
    contacts = random_contacts(rng, ARM, q, n, 12.0)
    return Observation(t=0.0, q=q, qdot=rng.normal(0, qdot_scale, 3),
                       q_eq=q + rng.normal(0, 0.01, 3), x_ee=ARM.fk(q),
                       goal=GOAL + rng.normal(0, 0.05, 2), contacts=contacts)


def reference_cost(ctl: DynamicMPC, obs: Observation, dq_seq: np.ndarray):
    """The paper's cost (Eqs. 26-29) and predicted trajectory, by forward simulation of
    Eq. 20 (no condensing, no slacks): returns cost, q[1..N], q̇[1..N], forces f[1..N]."""
    p = ctl.params
    qp, lm, _, _ = ctl.build(obs)
    full = np.zeros((ctl.N, 3))
    full[: ctl.nu] = dq_seq.reshape(ctl.nu, 3)
    x = lm.simulate(obs.q_eq + np.cumsum(full, axis=0))
    q, qd = x[:, 3:], x[:, :3]
    q_all = np.vstack([obs.q, q])
    f = lm.predicted_forces(q)
    df = (q_all[1:] - q_all[:-1]) @ lm.f_rows.T
    dx_des = ctl.waypoint(obs.x_ee, obs.goal, p.waypoint)
    nu = ctl.nu
    top, s = lab_rows(ctl, obs)
    cost = (p.alpha * np.sum((dx_des - lm.J_ee @ (q[-1] - obs.q)) ** 2)
            + p.beta * np.maximum(s * (f[:nu] - top), 0).sum()
            + p.zeta * np.maximum(s * (np.abs(df[:nu]) - p.df_rate), 0).sum()
            + p.mu * np.sum(dq_seq**2))
    return cost, q, qd, f, lm


def lab_rows(ctl: DynamicMPC, obs: Observation) -> tuple[float, np.ndarray]:
    """The hinge's start and each contact's row scale as the lab code computes them
    (``diff = f_thresh - f - 1``; ``1/(abs(diff)*100)``, 1 when ``abs(diff) < 0.01``), for
    ``force_margin`` and ``force_scale``; (f_thr, ones) when they are off."""
    p = ctl.params
    top = ctl.f_threshold - (p.force_margin or 0.0)
    diff = top - np.asarray(obs.contacts.force, dtype=float)
    if p.force_scale is None:
        return top, np.ones_like(diff)
    return top, np.where(np.abs(diff) < 0.01, 1.0, 1.0 / (np.abs(diff) * p.force_scale))


def reference_solve(ctl: DynamicMPC, obs: Observation) -> np.ndarray:
    """The same problem as an explicit QP in z = [u; s; t] solved by scipy's trust-constr.

    Independent of the controller's condensing and presolve: the state map is measured by
    forward-simulating Eq. 20 (already checked against integration) for each unit Δq_eq;
    the hinges are epigraph slacks s ≥ f − f_thr, t ≥ ±Δf − Δf_rate."""
    p, nu, N, n = ctl.params, ctl.nu, ctl.N, len(obs.contacts)
    nU, nh = 3 * nu, nu * n
    lm = ctl.build(obs)[1]

    def states(u):
        full = np.zeros((N, 3))
        full[:nu] = u.reshape(nu, 3)
        return lm.simulate(obs.q_eq + np.cumsum(full, axis=0))

    X0 = states(np.zeros(nU))
    S = np.stack([states(e) - X0 for e in np.eye(nU)], axis=-1)  # (N, 6, nU)
    q0f, S_q = np.vstack([obs.q, X0[:, 3:]]), np.concatenate([np.zeros((1, 3, nU)), S[:, 3:]])
    F = lm.f_rows
    f0 = (lm.forces + (q0f[1:nu + 1] - obs.q) @ F.T).ravel()
    S_f = np.einsum("im,kmj->kij", F, S_q[1:nu + 1]).reshape(nh, nU)
    d0 = ((q0f[1:nu + 1] - q0f[:nu]) @ F.T).ravel()
    S_d = np.einsum("im,kmj->kij", F, S_q[1:nu + 1] - S_q[:nu]).reshape(nh, nU)
    # The lab's rows (CVXGEN's pos(n_K_J (q[t+1] − q[0]) − delta_f_max)): each contact's
    # force and rate rows multiplied by its scale, as the lab code builds them.
    top, scale = lab_rows(ctl, obs)
    D = np.tile(scale, nu)[:, None]
    S_f, S_d = D * S_f, D * S_d
    T = lm.J_ee @ S_q[-1]
    dx = ctl.waypoint(obs.x_ee, obs.goal, p.waypoint) - lm.J_ee @ (q0f[-1] - obs.q)
    Hz = np.zeros((nU + 2 * nh, nU + 2 * nh))
    Hz[:nU, :nU] = 2 * p.alpha * T.T @ T + 2 * p.mu * np.eye(nU)
    g = np.concatenate([-2 * p.alpha * T.T @ dx, np.full(nh, p.beta), np.full(nh, p.zeta)])
    O, I, pad = np.zeros((nh, nh)), np.eye(nh), np.zeros((3 * N, 2 * nh))
    S_imp = np.einsum("ab,kbj->kaj", 2 * lm.M, S[:, :3]).reshape(-1, nU)
    imp0 = (2 * X0[:, :3] @ lm.M.T).ravel()
    inf = np.full(nh, np.inf)
    # Sparse matrices keep trust-constr on sparse factorisations: with dense ones it calls
    # multithreaded BLAS, which crawls (×50) when other processes load the cores.
    rows = LinearConstraint(
        sparse.csr_matrix(np.block([[S_q[1:].reshape(-1, nU), pad], [S_imp, pad],
                                    [S_f, -I, O], [S_d, O, -I], [S_d, O, I]])),
        np.concatenate([(ARM.q_min - q0f[1:]).ravel(), -ctl.impulse_max - imp0, -inf, -inf,
                        D[:, 0] * (-p.df_rate - d0)]),
        np.concatenate([(ARM.q_max - q0f[1:]).ravel(), ctl.impulse_max - imp0,
                        D[:, 0] * (top - f0), D[:, 0] * (p.df_rate - d0), inf]))
    box = Bounds(np.concatenate([np.full(nU, -p.dq_max), np.zeros(2 * nh)]),
                 np.concatenate([np.full(nU, p.dq_max), np.full(2 * nh, np.inf)]))
    res = minimize(lambda z: 0.5 * z @ Hz @ z + g @ z, np.zeros(nU + 2 * nh),
                   jac=lambda z: Hz @ z + g, hess=lambda z: sparse.csr_matrix(Hz),
                   method="trust-constr",
                   constraints=[rows], bounds=box,
                   options={"gtol": 1e-12, "xtol": 1e-14, "barrier_tol": 1e-12, "maxiter": 5000})
    return res.x[:nU]


# Seeds 0-5: the original parameters; 6-9: a tight force rate (Eq. 28 active) and forces
# around the threshold (Eq. 27 active), so that every term of the cost matters somewhere;
# 10-13: as 6-9 with the lab code's force rows (margin 1 N, rows scaled 1/(100|diff|)).
@pytest.mark.parametrize("seed", range(14))
def test_matches_independent_solve_and_constraints(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obs = random_observation(rng, n=1 + seed % 5 if seed >= 6 else seed % 6)
    f_thr = [5.0, 25.0][seed % 2] if seed < 6 else 5.0
    lab = {"force_margin": 1.0, "force_scale": 100.0} if seed >= 10 else {}
    params = (DynamicMPCParams() if seed < 6
              else DynamicMPCParams(df_rate=0.5, zeta=20.0, **lab))
    if seed >= 6:
        c = obs.contacts
        obs = Observation(t=0.0, q=obs.q, qdot=obs.qdot, q_eq=obs.q_eq, x_ee=obs.x_ee,
                          goal=obs.goal, contacts=Contacts(c.link, c.point, c.normal,
                                                           rng.uniform(4.0, 5.5, len(c))))
    ctl = DynamicMPC(ARM, f_thr, 0.01, params)
    cmd = ctl.step(obs)
    assert cmd.solved, cmd.status
    pred = ctl.last_prediction
    u = pred.dq_eq[: ctl.nu].ravel()
    ref = reference_solve(ctl, obs)
    c_piqp, q, qd, f, lm = reference_cost(ctl, obs, u)
    c_ref = reference_cost(ctl, obs, ref)[0]
    # The problem is strictly convex in u (μ > 0): same minimiser, piqp never worse.
    assert c_piqp <= c_ref + 1e-8 * max(1.0, abs(c_ref))
    np.testing.assert_allclose(u, ref, atol=1e-6)
    if lab:  # the lab's rows are another problem: the paper's answer is not theirs
        plain = DynamicMPC(ARM, f_thr, 0.01, DynamicMPCParams(df_rate=0.5, zeta=20.0))
        assert np.abs(plain.step(obs).dq_eq - cmd.dq_eq).max() > 1e-4
    # Every constraint of Eqs. 32-35, on the forward-simulated trajectory.
    tol = 1e-6
    assert np.all(q >= ARM.q_min - tol) and np.all(q <= ARM.q_max + tol)
    assert np.all(np.abs(u) <= ctl.params.dq_max + 1e-9)
    assert np.all(np.abs(2.0 * qd @ lm.M.T) <= ctl.impulse_max + tol)
    # The stored prediction is the forward simulation of the stored sequence.
    np.testing.assert_allclose(pred.q, q, atol=1e-10)
    np.testing.assert_allclose(pred.qdot, qd, atol=1e-9)
    np.testing.assert_allclose(pred.forces, f, atol=1e-5)
    np.testing.assert_allclose(cmd.dq_eq, pred.dq_eq[0])
    assert np.all(pred.dq_eq[ctl.nu:] == 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_presolve_is_exact(seed: int) -> None:
    """Dropping provably inactive rows and hinges changes nothing beyond the solver's
    tolerance (≈1e-6 rad on Δq_eq, 1e-7 relative on the cost), and shrinks the problem."""
    obs = random_observation(np.random.default_rng(100 + seed), n=5)
    qp = DynamicMPC(ARM, 5.0, 0.01).build(obs)[0]
    a, b = solve_hinge_qp(qp, presolve=True), solve_hinge_qp(qp, presolve=False)
    assert a.solved and b.solved
    assert a.n_vars < b.n_vars and a.n_rows < b.n_rows
    np.testing.assert_allclose(a.u, b.u, atol=1e-5)
    assert qp.cost(a.u) == pytest.approx(qp.cost(b.u), rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("solver", ["daqp", "piqp"])
@pytest.mark.parametrize("n", [0, 1, 5, 20])
def test_step_solves_the_qp_that_build_returns(n: int, solver: str) -> None:
    """step() hands the assembled QP to the presolve inside one kernel call (step_form);
    build() returns the same assembly (assemble) for solve_hinge_qp to presolve from Python.
    The same Δq_eq to the last bit, for every contact count (20 contacts takes piqp's sparse
    path), and the prediction is that of the step. Where that QP fails (these fast arms:
    Eq. 35), the step's command is the elastic QP's (controllers/elastic.py), likewise."""
    rng = np.random.default_rng(200 + n)
    ctl = DynamicMPC(ARM, 5.0, 0.01, DynamicMPCParams(solver=solver))
    elastic = 0
    for _ in range(5):
        obs = random_observation(rng, n, qdot_scale=0.2)
        cmd = ctl.step(obs)
        qp = ctl.build(obs)[0]
        ref = solve_hinge_qp(qp, solver=ctl.solver)
        if not ref.solved:
            ref = solve_hinge_qp(elastic_qp(qp, ctl.elastic_weights), solver=ctl.solver)
            assert cmd.status.startswith("elastic:")
            elastic += 1
        assert cmd.solved and ref.solved
        np.testing.assert_array_equal(cmd.dq_eq, ref.u[:3])
        assert ctl.last_prediction is not None
        np.testing.assert_array_equal(ctl.last_prediction.dq_eq[: ctl.nu].ravel(), ref.u)
    assert elastic < 5


def at_rest(q_deg, contacts: Contacts | None = None) -> Observation:
    """At rest (q̇ = 0) and in equilibrium: q_eq = q − K_p⁻¹ τ_c0 balances the contacts."""
    q = np.deg2rad(q_deg)
    c = contacts or Contacts.empty()
    J = ARM.point_jacobians(q, c.link, c.point)
    tau_c0 = -np.einsum("nam,na,n->m", J, c.normal, c.force)
    q_eq = q - tau_c0 / np.array([30.0, 20.0, 15.0])
    return Observation(t=0.0, q=q, qdot=np.zeros(3), q_eq=q_eq, x_ee=ARM.fk(q), goal=GOAL,
                       contacts=c)


@pytest.mark.parametrize("f_thr", [5.0, 25.0])
def test_free_space_first_step_moves_toward_goal(f_thr: float) -> None:
    obs = at_rest([-50.0, 70.0, 145.0])
    ctl = DynamicMPC(ARM, f_thr, 0.01)
    cmd = ctl.step(obs)
    toward = (obs.goal - obs.x_ee) / np.linalg.norm(obs.goal - obs.x_ee)
    J_ee = ARM.jacobian_ee(obs.q)
    assert cmd.solved and (J_ee @ cmd.dq_eq) @ toward > 1e-4
    predicted = J_ee @ (ctl.last_prediction.q[-1] - obs.q)
    assert predicted @ toward > 0.5 * np.linalg.norm(predicted)


def test_forces_near_threshold_stay_within_it() -> None:
    """A 4.5 N contact on the forearm whose normal faces the goal: moving on would press it,
    so the predicted force stays ≤ f_thr (+ the hinge's tiny trade-off) over the horizon."""
    q = np.deg2rad([-50.0, 70.0, 145.0])
    p = ARM.joint_positions(q)
    d = (p[3] - p[2]) / np.linalg.norm(p[3] - p[2])
    normal = np.array([-d[1], d[0]])
    if normal @ (GOAL - p[3]) < 0:
        normal = -normal
    point = p[2] + 0.7 * (p[3] - p[2]) + ARM.radius * normal
    c = Contacts(np.array([2]), point[None], normal[None], np.array([4.5]))
    ctl = DynamicMPC(ARM, 5.0, 0.01)
    cmd = ctl.step(at_rest([-50.0, 70.0, 145.0], c))
    assert cmd.solved
    assert np.all(ctl.last_prediction.forces[: ctl.nu] <= 5.0 + 0.01)


def test_infeasible_problem_is_solved_elastic() -> None:
    """A joint rate far beyond the impulse bound of Eq. 35 makes the QP infeasible: the
    step solves the elastic QP instead, whose plan predicts less impulse excess over the
    horizon than holding q_eq would (Eq. 35's rows, from the prediction)."""
    obs = at_rest([-50.0, 70.0, 145.0])
    obs = Observation(t=0.0, q=obs.q, qdot=np.array([3.0, -3.0, 3.0]), q_eq=obs.q_eq,
                      x_ee=obs.x_ee, goal=GOAL)
    ctl = DynamicMPC(ARM, 5.0, 0.01)
    cmd = ctl.step(obs)
    assert cmd.solved and cmd.status == "elastic:impulse+box" and ctl.n_failures == 1
    pred, b = ctl.last_prediction, ctl.build(obs)
    assert pred is not None
    M2 = 2.0 * ARM.mass_matrix(obs.q)

    def excess(qdot: np.ndarray) -> float:
        return float(np.maximum(np.abs(qdot @ M2.T) - ctl.impulse_max, 0.0).sum())

    assert excess(pred.qdot) < 0.5 * excess(b.x_free[1:, :3])


# ---------------------------------------------------------------- registry and config
# (Building every registered controller from its defaults and its YAML, and the YAMLs
# listing every parameter: test_controller_contract.py.)
@pytest.mark.parametrize(
    ("name", "params", "key"),
    [
        ("nope", {}, "controller.name"),
        ("dynamic_mpc", {"alhpa": 1.0}, "controller.params.alhpa"),
        ("dynamic_mpc", {"alpha": -1.0}, "controller.params.alpha"),
        ("dynamic_mpc", {"mu": 0.0}, "controller.params.mu"),
        ("dynamic_mpc", {"H_u": -1}, "controller.params.H_u"),
        ("dynamic_mpc", {"H_y": 1.5}, "controller.params.H_y"),
        ("dynamic_mpc", {"dq_max": "big"}, "controller.params.dq_max"),
        ("dynamic_mpc", {"Kp": [1.0, 2.0]}, "controller.params.Kp"),
        ("dynamic_mpc", {"k_c": float("nan")}, "controller.params.k_c"),
        ("quasistatic_mpc", {"w": -1e-5}, "controller.params.w"),
        ("quasistatic_mpc", {"df_above_max": 1.0}, "controller.params.df_above_max"),
    ],
)
def test_bad_configuration_names_the_key(name: str, params: dict, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        make_controller(name, params, ARM, 5.0, 0.01)
    assert err.value.key == key


def test_params_are_validated_without_the_registry() -> None:
    with pytest.raises(ConfigError, match="beta"):
        DynamicMPCParams(beta=-2.0)
