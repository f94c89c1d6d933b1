"""Dynamic MPC (Killpack et al. 2016, §3.4, Eqs. 26-35), solved by DAQP or piqp.

Over a horizon of N = H_u + H_y + 1 steps of Δt_d the controller chooses Δq_eq[0..H_u]
(Δq_eq[k] = 0 for k > H_u) to

.. math::

    \\min\\; α‖Δx_{des} - J_{ee}(q[N] - q[0])‖² + β \\sum_{k=0}^{H_u}\\sum_i
    \\max(f_i[k+1] - f_{thr}, 0) + ζ \\sum_{k=0}^{H_u}\\sum_i \\max(|f_i[k+1] - f_i[k]|
    - Δf_{rate}, 0) + μ \\sum_{k=0}^{H_u} ‖Δq_{eq}[k]‖²

with f_i[k] = f_i + k_c n̂ᵢᵀJ_ci(q[k] − q[0]) and subject to the linear model of Eq. 30
(:mod:`controllers.linear_model`), q_min ≤ q[k+1] ≤ q_max, |Δq_eq[k]| ≤ Δq_max and
|2 M q̇[k+1]| ≤ d_impact f_thr Δt_impact for k = 0..N−1.

The QP is *condensed*: the states are affine in u = [Δq_eq[0]; …; Δq_eq[H_u]],
``x[k+1] = x_free[k+1] + Γ[k] u``, so its variables are u (rad) and the hinge slacks only
(newtons, ≥ 0, linear cost β or ζ), built by :func:`controllers.qp.solve_hinge_qp`. The
|·| of Eq. 28 splits exactly into two one-sided hinges since Δf_rate ≥ 0. The presolve there
drops every hinge and limit row that cannot bind inside the Δq_max box (most of them: far
from the joint limits, and force rates that cannot reach Δf_rate in one step), which is what
makes the solve fast. :attr:`DynamicMPC.last_prediction` keeps the predicted trajectory for
the model-accuracy study of paper §5 (assembled only when asked for).

The QP is assembled in one place, the kernel :func:`controllers.condensed_qp.assemble`:
:meth:`DynamicMPC.step` runs it and the presolve in one kernel call straight to the solver's data
(:mod:`controllers.solvers`),
:meth:`DynamicMPC.build` runs it alone and returns the QP with what it was built from, for
the prediction and the tests.

The arm may be planar (d = 2 Cartesian dimensions, ``arm.d``) or spatial (d = 3): x_ee,
the goal, contact points and normals are d-vectors, Jacobians have d rows; one code path.

Paper §7.2 (DARCI) options, each off (None) by default; a trial's identity leaves out
parameters that are None (:func:`campaign.identity.identity_json`), so that the trial keys
of the existing configurations stay as they were:

- ``tau_max``: Eq. 36's joint-torque limit −τ_max ≤ K_p(q_eq[k+1] − q[k]) − K_d q̇[k] ≤ τ_max
  for k = 0..N−1, *in place of* Eq. 34's bound Δq_max;
- ``impulse_weight``: Eq. 35 moved into the cost as the hinge
  w Σ_k Σ_j max(|2 M q̇[k+1]|_j − d_impact f_thr Δt_impact, 0);
- ``grav_k_i`` with ``grav_x_th``: the integral term d_grav of Eq. 37 (Algorithm 1,
  :func:`gravity_integral`), updated once per step and forgotten by :meth:`DynamicMPC.reset`.
  Eq. 37 as printed subtracts d_grav inside the norm, ‖Δx_des − J_ee(q[N] − q[0]) − d_grav‖²,
  which would aim the hand *short* of a persistent error e_o = x_des − x_ee; an integral
  that counters a sagging arm must lengthen the step, so the target here is
  Δx_des + d_grav (the sign is the one open reading of the paper; see
  tests/test_controllers_spatial.py).

H_u = 2, H_y = 3 at 25 Hz (dt = 0.04 s, ``dt_d`` = 0.04 s) is a setting of the existing
parameters.

A tick whose QP the solver does not solve (issue 39; controller revision 3) is never a
held press: :mod:`controllers.elastic` names the conflicting constraint families (a
phase-one LP's certificate), then solves the *elastic* QP, every row of A (Eqs. 32-33, 35,
36) an exact ℓ1 penalty ρ (``rho_impulse``, ``rho_joint_limits``, ``rho_torques``) and the
box kept, which is feasible by construction (docs/design.md §2.2); only if that fails too
is q_eq moved toward q. The status says which (``"elastic:impulse+box"``); a tick whose QP
is solved is computed exactly as before.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from clutterbench.errors import ConfigError
from clutterbench.params import check_fields, param
from controllers.base import ArmModel, Command, Controller, Observation
from controllers.condensed_qp import Horizon, Tick, assemble, step_form
from controllers.elastic import diagnose, elastic_qp, row_families, toward_q
from controllers.linear_model import FrozenState, LinearModel, jacobians_with_ee
from controllers.params import PREFIX, gains
from controllers.qp import HingeQP, solve_hinge_qp
from controllers.solvers import SOLVERS, make_solver

__all__ = ["Build", "DynamicMPC", "DynamicMPCParams", "Prediction", "gravity_integral",
           "impact_dt"]

#: Smallest impact duration Δt_impact [s]: a + b·f_thr turns negative for large thresholds
#: when b < 0, which would make Eq. 35 infeasible for any motion.
IMPACT_DT_MIN = 0.01


def impact_dt(a: float, b: float, f_threshold: float) -> float:
    """Δt_impact = max(a + b·f_thr, :data:`IMPACT_DT_MIN`) [s], the impact duration of
    Eq. 35 for intercept a [s], slope b [s/N] and threshold f_thr [N]."""
    return max(a + b * f_threshold, IMPACT_DT_MIN)


class Build(NamedTuple):
    """What :meth:`DynamicMPC.build` returns: the QP (with its structural masks), the linear
    model it came from, x_free (N+1, 2m) and Γ (N, 2m, nu·m)
    (see :class:`controllers.condensed_qp.Condensed`)."""

    qp: HingeQP
    model: LinearModel
    x_free: np.ndarray
    Gam: np.ndarray


#: The §7.2 options: off (None) by default.
OPTIONS_7_2 = ("tau_max", "impulse_weight", "grav_k_i", "grav_x_th")
#: The lab code's force rows (docs/results.md, "The rare-force gap"): off (None) by default.
OPTIONS_LAB = ("force_margin", "force_scale")


@dataclass
class DynamicMPCParams:
    """Parameters of :class:`DynamicMPC` (paper §3.4, Eqs. 26-35, and docs/design.md §3).

    The one home of every default, unit, equation and source: the ``controller`` group's
    ``dynamic_mpc_schema`` is this dataclass (:func:`campaign.config.register_controller_schemas`),
    so ``conf/controller/dynamic_mpc*.yaml`` hold only what differs from these defaults.
    Defaults are the original simulation values (docs/design.md §3) except
    Δq_max = 0.1 rad (docs/design.md §7). Out-of-range values raise
    :class:`~clutterbench.errors.ConfigError` at construction.

    Attributes:
        alpha: α, weight of the end-effector waypoint term, Eq. 26 [1/m²].
        beta: β, weight of predicted force above f_thr (a hinge), Eq. 27 [1/N].
        zeta: ζ, weight of force change faster than df_rate (a hinge), Eq. 28 [1/N].
        mu: μ, weight of the control effort ‖Δq_eq[k]‖², Eq. 29 [1/rad²]; > 0, which keeps
            the QP strictly convex.
        waypoint: waypoint step size toward the goal for Δx_des, Eq. 26 [m].
        dq_max: Δq_max,eq, bound on each |Δq_eq[k]| entry, Eq. 34 [rad].
        df_rate: Δf_rate, allowed force change per model step, Eq. 28 [N].
        impact_dt_a: a in Δt_impact = a + b·f_thr, Eq. 35 [s] (:func:`impact_dt`).
        impact_dt_b: b in Δt_impact = a + b·f_thr, Eq. 35 [s/N]; Δt_impact is kept
            ≥ :data:`IMPACT_DT_MIN` = 0.01 s.
        d_impact: d_impact, the impact moment arm, Eqs. 22 and 35 [m].
        k_c: k_c, the model's contact stiffness K_c = k_c n̂n̂ᵀ, Eq. 4 [N/m] (the testbed
            value).
        H_u: H_u, last horizon step with free Δq_eq, Eqs. 26-34 [steps].
        H_y: H_y, further steps with Δq_eq = 0; the horizon is N = H_u + H_y + 1 [steps].
        Kp: K_p diagonal, the joint stiffness of the arm's impedance controller the model
            assumes, Eq. 1 [N·m/rad]. None (the default) takes the arm's own, and a given
            one must equal it (:func:`controllers.params.model_gain`); the configs give the
            simulated arm's, ``${world.arm.Kp}``, so that the trial key records it.
        Kd: K_d diagonal, the joint damping, Eq. 1 [N·m·s/rad]; likewise
            (``${world.arm.Kd}``).
        dt_d: Δt_d, the model's discretisation step, Eqs. 18-19 [s].
        tau_max: §7.2 (DARCI), Eq. 36: joint-torque limit τ_max = −τ_min per joint [N·m],
            in place of Eq. 34's Δq_max; None (default): off, Eq. 34 holds.
        impulse_weight: §7.2: Eq. 35 moved into the cost, the weight of the impulse excess
            (a hinge) [1/(N·m·s)], in place of its constraint; None (default): the
            constraint.
        grav_k_i: §7.2, Eq. 37 / Algorithm 1: integral gain k_i of d_grav [-]; None
            (default): no integral term. Needs ``grav_x_th``.
        grav_x_th: Algorithm 1's threshold x_th [m]: integrate while ‖goal − x_ee‖ < x_th,
            saturated at ‖e_int‖ ≤ x_th; None (default), with grav_k_i.
        force_margin: the lab code's margin [N]: Eq. 27's hinge starts at
            f_thr − force_margin (the lab: 1 N); None (default): at f_thr, as the paper
            writes it.
        force_scale: the lab code's relative force rows, c [1/N]: contact i's Eq. 27-28
            terms divided by c·|f_thr − margin − f_i| (1 within 0.01 N; the lab: c = 100);
            None (default): unscaled, as the paper writes it. Source and measured effect
            of both: docs/results.md, "The rare-force gap".
        rho_impulse: ρ, the exact ℓ1 penalty of Eq. 35's rows in the elastic QP solved on
            a tick whose QP is infeasible (:mod:`controllers.elastic`, docs/design.md
            §2.2) [1/(N·m·s)]; 100, the weight ``dynamic_mpc_darci`` gives Eq. 35 in its
            cost. (At 10⁶ it would minimise the impulse excess first, and on trial 6 of
            issue 39 that pressed harder: 104 N.)
        rho_joint_limits: ρ of the joint-limit rows (Eqs. 32-33) there [1/rad].
        rho_torques: ρ of Eq. 36's torque rows there [1/(N·m)].
        solver: the QP solver of each step, a name in :data:`controllers.solvers.SOLVERS`
            (controllers/solvers.py): ``"daqp"`` (default) or ``"piqp"`` (controller
            revision 1's).
        perturb: ε: each command Δq_eq multiplied by (1 + ε), the re-baseline's noise
            floor (:mod:`controllers.perturbed`, docs/benchmarks.md) [-]; None (default): off.

    The §7.2 options and the lab's force rows are off (None) by default; off, they are left
    out of the trial key (:func:`campaign.identity.identity_json`).
    """

    alpha: float = param(239.0, lo=0.0)
    beta: float = param(255.0, lo=0.0)
    zeta: float = param(0.743, lo=0.0)
    mu: float = param(15.0, lo=0.0, lo_open=True)  # μ > 0 keeps the QP strictly convex
    waypoint: float = param(0.015, lo=0.0, lo_open=True)
    dq_max: float = param(0.1, lo=0.0, lo_open=True)
    df_rate: float = param(35.0, lo=0.0)
    impact_dt_a: float = param(0.825)
    impact_dt_b: float = param(-0.025)
    d_impact: float = param(0.02, lo=0.0, lo_open=True)
    k_c: float = param(48000.0, lo=0.0)
    H_u: int = param(4, lo=0, kind=int)
    H_y: int = param(1, lo=0, kind=int)
    Kp: list[float] | None = param(None, lo=0.0, lo_open=True, kind=list)
    Kd: list[float] | None = param(None, lo=0.0, kind=list)
    dt_d: float = param(0.01, lo=0.0, lo_open=True)
    tau_max: list[float] | None = param(None, lo=0.0, lo_open=True, kind=list)
    impulse_weight: float | None = param(None, lo=0.0)
    grav_k_i: float | None = param(None, lo=0.0)
    grav_x_th: float | None = param(None, lo=0.0, lo_open=True)
    force_margin: float | None = param(None, lo=0.0)
    force_scale: float | None = param(None, lo=0.0, lo_open=True)
    rho_impulse: float = param(100.0, lo=0.0, lo_open=True)
    rho_joint_limits: float = param(1.0e4, lo=0.0, lo_open=True)
    rho_torques: float = param(100.0, lo=0.0, lo_open=True)
    solver: str = param("daqp", kind=str, choices=tuple(SOLVERS))
    perturb: float | None = param(None, lo=-1e-6, hi=1e-6)

    def __post_init__(self) -> None:
        check_fields(self, PREFIX)
        if (self.grav_k_i is None) != (self.grav_x_th is None):
            raise ConfigError("controller.params.grav_x_th", self.grav_x_th,
                              "the integral term d_grav (Eq. 37) needs both grav_k_i and "
                              f"grav_x_th, or neither (grav_k_i={self.grav_k_i})")


def gravity_integral(e_int: np.ndarray, e_o: np.ndarray, k_i: float, x_th: float
                     ) -> np.ndarray:
    """One step of Algorithm 1 (paper §7.2): the new e_int = d_grav, (d,) [m].

    Args:
        e_int: the previous step's e_int[k−1], (d,) [m].
        e_o: the position error x_des − x_ee[k], (d,) [m].
        k_i: integral gain [-]. x_th: threshold distance [m].

    Accumulate k_i e_o while ‖e_o‖ < x_th, else start from zero; saturate ‖e_int‖ at x_th;
    zero every component whose sign differs from e_o's (anti-windup against overshoot).
    """
    e_o = np.asarray(e_o, dtype=float)
    e = e_int + k_i * e_o if np.linalg.norm(e_o) < x_th else np.zeros_like(e_o)
    size = np.linalg.norm(e)
    if size > x_th:
        e = e / size * x_th
    e[e * e_o < 0.0] = 0.0
    return e


@dataclass(frozen=True)
class Prediction:
    """The linear model's prediction for the last solved step (paper §5, Figs. 8-11).

    Attributes:
        q: predicted joint angles q[1..N], (N, m) [rad].
        qdot: predicted joint rates q̇[1..N], (N, m) [rad/s].
        dq_eq: the full control sequence Δq_eq[0..N−1] (zeros after H_u), (N, m) [rad].
        q_eq: equilibrium angles applied during each step, q_eq[k+1], (N, m) [rad].
        forces: predicted normal forces f_i[1..N] of the model contacts, (N, n) [N].
        model: the linear model the prediction came from.
    """

    q: np.ndarray
    qdot: np.ndarray
    dq_eq: np.ndarray
    q_eq: np.ndarray
    forces: np.ndarray
    model: LinearModel


class DynamicMPC(Controller):
    """Dynamic MPC of Eqs. 26-35; see the module docstring for the optimisation problem.

    Args:
        arm: arm model giving M, C and the Jacobians.
        f_threshold: the task's contact force threshold f_thr [N].
        dt: control period [s] (the model step is ``params.dt_d``).
        params: controller parameters; the defaults are the paper's original values.

    After each solved step :attr:`last_prediction` holds the predicted trajectory.
    """

    name = "dynamic_mpc"

    def __init__(
        self,
        arm: ArmModel,
        f_threshold: float,
        dt: float,
        params: DynamicMPCParams | None = None,
    ) -> None:
        super().__init__(arm, f_threshold, dt)
        self.params = params or DynamicMPCParams()
        self.K_p, self.K_d = gains(self.params, arm)
        p = self.params
        self.impact_dt = impact_dt(p.impact_dt_a, p.impact_dt_b, self.f_threshold)
        #: Bound on every entry of 2 M q̇[k+1] (Eq. 35) [N·m·s].
        self.impulse_max = p.d_impact * self.f_threshold * self.impact_dt
        self.N = p.H_u + p.H_y + 1
        self.nu = p.H_u + 1
        N, nu, m = self.N, self.nu, arm.m
        #: Cartesian dimensions of the arm's positions (2 planar, 3 spatial).
        self.d = int(getattr(arm, "d", 2))
        tau_limit, impulse_soft = p.tau_max is not None, p.impulse_weight is not None
        self._col_step = np.arange(nu * m) // m  # horizon step of each entry of u
        # Rows of A, each a block of N·m rows on step k = 0..N−1 (u_j reaches it for j ≤ k):
        # q limits, 2 M q̇ (Eq. 35 as a constraint), torques (Eq. 36).
        blocks = 1 + (not impulse_soft) + tau_limit
        self._mask_A = (self._col_step[None, :]
                        <= np.tile(np.repeat(np.arange(N), m), blocks)[:, None])
        self._mask_H: dict[int, np.ndarray] = {}
        if tau_limit and len(p.tau_max or ()) != m:
            raise ConfigError("controller.params.tau_max", p.tau_max,
                              f"needs {m} entries, one per joint of the arm")
        # Eq. 36 replaces Eq. 34's box on Δq_eq.
        u_max = np.full(nu * m, np.inf if tau_limit else p.dq_max)
        self.e_int = np.zeros(self.d)  # Algorithm 1's e_int, d_grav of Eq. 37 [m]
        #: The kernels' fixed inputs; ``_hz`` is its plain tuple (see :mod:`controllers.qp`).
        self.horizon = Horizon(
            K_p=self.K_p, K_d=self.K_d, k_c=float(p.k_c), dt_d=float(p.dt_d),
            q_min=np.ascontiguousarray(arm.q_min, dtype=float),
            q_max=np.ascontiguousarray(arm.q_max, dtype=float),
            impulse_max=float(self.impulse_max), N=N, nu=nu, alpha=float(p.alpha),
            mu=float(p.mu), beta=float(p.beta), zeta=float(p.zeta), f_thr=self.f_threshold,
            df_rate=float(p.df_rate), waypoint=float(p.waypoint), u_max=u_max,
            tau_limit=tau_limit,
            tau_max=np.asarray(p.tau_max if tau_limit else np.zeros(m), dtype=float),
            impulse_soft=impulse_soft,
            impulse_weight=0.0 if p.impulse_weight is None else float(p.impulse_weight),
            dgrav=p.grav_k_i is not None,
            f_margin=0.0 if p.force_margin is None else float(p.force_margin),
            f_scale=0.0 if p.force_scale is None else float(p.force_scale))
        self._hz = tuple(self.horizon)
        self.solver = make_solver(p.solver)
        #: The family of each row of the QP's A (:func:`controllers.elastic.row_families`).
        self.families = row_families(N, m, not impulse_soft, tau_limit)
        #: ρ of each row of A in the elastic QP, by family (the box stays a constraint).
        self.elastic_weights = np.array(
            [p.rho_impulse, p.rho_joint_limits, p.rho_torques, np.nan])[self.families]
        self._last: tuple | None = None
        self._prediction: Prediction | None = None
        self.n_failures = 0

    def reset(self) -> None:
        self._last = self._prediction = None
        self.n_failures = 0
        self.e_int = np.zeros(self.d)

    @property
    def last_prediction(self) -> Prediction | None:
        """The predicted trajectory of the last step, None when it failed or none was made.

        Built on first access from the same kernel (:meth:`build`): the trial loop never
        asks for it, the §5 study does at every tick it samples.
        """
        if self._prediction is None and self._last is not None:
            obs, u = self._last
            b = self.build(obs)
            m, N, nu = self.arm.m, self.N, self.nu
            x = b.x_free[1:] + b.Gam @ u
            dq = np.zeros((N, m))
            dq[:nu] = u.reshape(nu, m)
            self._prediction = Prediction(
                q=x[:, m:], qdot=x[:, :m], dq_eq=dq,
                q_eq=np.asarray(obs.q_eq, dtype=float) + np.cumsum(dq, axis=0),
                forces=b.model.predicted_forces(x[:, m:]), model=b.model,
            )
        return self._prediction

    # ------------------------------------------------------------------ step
    def tick(self, obs: Observation) -> Tick:
        """The kernels' view of an observation: the arm model's M, C and Jacobians at q,
        and the current d_grav (:attr:`e_int`)."""
        arm, vec, d = self.arm, np.ascontiguousarray, self.d
        q, qdot = vec(obs.q, dtype=float), vec(obs.qdot, dtype=float)
        M, C = arm.mass_and_coriolis(q, qdot)
        contacts, x_ee = obs.contacts, vec(obs.x_ee, dtype=float)
        n = len(contacts)
        return Tick(M=M, C=C, J_all=jacobians_with_ee(arm, q, contacts, x_ee),
                    normals=vec(contacts.normal, dtype=float).reshape(n, d),
                    forces=vec(contacts.force, dtype=float), q=q, qdot=qdot,
                    q_eq=vec(obs.q_eq, dtype=float), x_ee=x_ee, goal=vec(obs.goal, dtype=float),
                    d_grav=self.e_int)

    def update_integral(self, obs: Observation) -> None:
        """Algorithm 1 once per step, x_des = the goal (when ``grav_k_i`` is set)."""
        p = self.params
        if p.grav_k_i is not None and p.grav_x_th is not None:
            e_o = np.asarray(obs.goal, dtype=float) - np.asarray(obs.x_ee, dtype=float)
            self.e_int = gravity_integral(self.e_int, e_o, p.grav_k_i, p.grav_x_th)

    def build(self, obs: Observation) -> Build:
        """The QP of Eqs. 26-35 over u = [Δq_eq[0]; …; Δq_eq[H_u]] (nu·m,) [rad], as
        :meth:`step` assembles it, with its structural masks, the linear model, the free
        response x_free (N+1, 2m) and Γ (N, 2m, nu·m): the predicted states are
        x[k+1] = x_free[k+1] + Γ[k] u."""
        t = self.tick(obs)
        model, cq = assemble(tuple(t), self._hz)
        n = t.forces.size
        J_c = t.J_all[:n]
        lm = LinearModel.of(model, FrozenState(t.M, t.C, J_c, t.normals, t.forces), self.K_p,
                            t.J_all[n], np.concatenate((t.qdot, t.q)), self.horizon.k_c,
                            self.horizon.dt_d)
        qp = cq.qp._replace(mask_A=self._mask_A, mask_H=self._causal(n))
        return Build(qp=qp, model=lm, x_free=cq.x_free, Gam=cq.Gam)

    def _causal(self, n: int) -> np.ndarray:
        """Structural non-zeros of the hinge rows for n contacts: Δq_eq[j] reaches the
        states from step j on (cached per n); the impulse hinges (Eq. 35 soft) last."""
        if n not in self._mask_H:
            step = np.tile(np.repeat(np.arange(self.nu), n), 3)
            if self.horizon.impulse_soft:
                m = self.arm.m
                step = np.concatenate((step, np.tile(np.repeat(np.arange(self.N), m), 2)))
            self._mask_H[n] = self._col_step[None, :] <= step[:, None]
        return self._mask_H[n]

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        m = self.arm.m
        self.update_integral(obs)
        t = self.tick(obs)
        form = step_form(tuple(t), self._hz)
        sol = self.solver.solve(form, self.nu * m, self._mask_A, self._causal(t.forces.size))
        build_time = time.perf_counter() - t0 - sol.solve_time
        self._prediction = None
        if not sol.solved:
            return self._recover(obs, t, sol.status, t0, sol.solve_time)
        self._last = (obs, sol.u)
        return Command(dq_eq=sol.u[:m].copy(), build_time=build_time,
                       solve_time=sol.solve_time)

    def _recover(self, obs: Observation, t: Tick, status: str, t0: float, solve_time: float
                 ) -> Command:
        """The command of a tick whose QP the solver did not solve (status ``status``):
        the conflict diagnosed (:func:`controllers.elastic.diagnose`), then the elastic QP
        (:func:`controllers.elastic.elastic_qp`, feasible by construction) solved in its
        place; only when that fails too, the fallback q_eq → q
        (:func:`controllers.elastic.toward_q`). ``t0``: when the step began; ``solve_time``:
        the failed solve's."""
        m = self.arm.m
        self.n_failures += 1
        qp = assemble(tuple(t), self._hz)[1].qp._replace(
            mask_A=self._mask_A, mask_H=self._causal(t.forces.size))
        conflict = diagnose(qp, self.families)
        kind = conflict.kind if conflict.infeasible else status
        sol = solve_hinge_qp(elastic_qp(qp, self.elastic_weights), True, self.solver)
        solve_time += sol.solve_time
        build_time = time.perf_counter() - t0 - solve_time
        if sol.solved:
            self._last = (obs, sol.u)
            return Command(dq_eq=sol.u[:m].copy(), build_time=build_time,
                           solve_time=solve_time, status=f"elastic:{kind}")
        self._last = None
        dq = toward_q(t.q, t.q_eq, self.horizon.u_max[:m])
        return Command(dq_eq=dq, build_time=build_time, solve_time=solve_time, solved=False,
                       status=f"fallback:{kind}")
