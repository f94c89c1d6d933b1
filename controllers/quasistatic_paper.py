"""Quasistatic MPC as the lab ran it for Table 1 (docs/quasistatic_original.md).

The QP of every step is the one of :mod:`controllers.quasistatic_mpc` (docs/design.md §2),
built by an inner :class:`~controllers.quasistatic_mpc.QuasistaticMPC`; this controller only
changes what the step is built on and when it is applied, as the lab's loop did:

- **Equilibrium-echo lag** (``ep_lag_ticks`` = L). The lab built each command on the
  simulator's echo of the equilibrium angles, which (most likely) still held the command
  before the last one, so an increment was overwritten:

  .. math:: q_{eq}[k+1] = q_{eq}[k-L] + Δφ_k

  With L = 1 the equilibrium advances one 0.5 mm-worth step every other tick (2.5 cm/s net).
- **State delay** (``obs_delay_ticks`` = d). Joint angles, skin and the echo reached the
  controller in one publication, so the problem is built on the observation of d ticks ago.
- **Control period** (``control_period_ticks`` = N), the other candidate explanation: a new
  command every N ticks, held in between; the force-change bound uses the period
  min(N, 2)·Δt (the lab capped its measured period at twice the nominal one), the hand step
  keeps the nominal v_hand·Δt (the lab did not scale it).
- **Equilibrium box** (``jep_box_scale`` = b): the lab's bounds on Δφ,
  b (q_min − φ) ≤ Δφ ≤ b (q_max − φ) with φ the equilibrium the command is built on (b = 10
  for its 3-link simulation, loose unless φ leaves the limits); b = 0 turns it off.

With L = d = 0, N = 1 and b = 0 the commands are those of ``quasistatic_mpc``, bit for bit
(tests/test_quasistatic_paper.py).
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from clutterbench.params import param
from controllers.base import ArmModel, Command, Controller, Observation
from controllers.quasistatic_mpc import QuasistaticMPC, QuasistaticMPCParams

__all__ = ["QuasistaticMPCPaper", "QuasistaticMPCPaperParams"]

#: The lab capped the measured controller period used in the force-rate bound at this many
#: nominal time steps (epc_skin.py:578, ``max_t = ep_gen.time_step * 2``).
PERIOD_CAP_TICKS = 2


@dataclass
class QuasistaticMPCPaperParams(QuasistaticMPCParams):
    """Parameters of :class:`QuasistaticMPCPaper`, the lab's values (docs/quasistatic_original.md).

    The one home of every default, unit and source: the ``controller`` group's
    ``quasistatic_mpc_paper_schema`` is this dataclass
    (:func:`campaign.config.register_controller_schemas`), so
    ``conf/controller/quasistatic_mpc_paper.yaml`` holds only the arm's gains.

    Sources: hrl-haptic-manip, branch mpc_quasi-static_three_link_tests at 5436e2e;
    ES = hrl_haptic_controllers_darpa_m3/src/hrl_haptic_controllers_darpa_m3/epc_skin.py,
    ESM = .../epc_skin_math.py, SW = sandbox_advait_darpa_m3/src/mid_level_control/
    switch_among_controllers_node.py, SIM = hrl_software_simulation_darpa_m3/src/simulator.cpp.

    Attributes:
        k_c: k_c, contact stiffness K_ci = k_c n̂n̂ᵀ, fixed: the online estimate is
            commented out [N/m] (SW:638 'k': 1000.; ES:326-341).
        w: w, weight of the "min jerk" term w‖K_j Δφ‖² [m²/(N·m)²] (ES:631
            jerk_opt_weight).
        delta: δ, offset of Σ (Δf_i + δ)² − δ² for forces above f_thr [N] (ESM:193-194).
        force_rate: ḟ_max, force change bound |Δf_i| ≤ ḟ_max·min(N, 2)·Δt [N/s] (ES:630,
            705; period cap ES:578).
        hand_speed: v_hand, hand step Δx_g = min(‖goal − x_ee‖, v_hand·Δt), 0.5 mm per
            10 ms [m/s] (SW:640; ES:686, 460-473).
        df_above_max: δf_max for a contact already above f_thr: the force must drop [N]
            (ES:941).
        df_above_min: δf_min for a contact already above f_thr [N] (ES:942).
        Kp: K_j = K_p diagonal, joint stiffness [N·m/rad]: the simulated arm's
            (three_link_planar_common.py:26 b_jt_kp; docs/design.md §1); None takes the
            arm's own, and a given one must equal it (:func:`controllers.params.model_gain`).
        solver: the QP solver of each step, ``"daqp"`` (default) or ``"piqp"`` (controller
            revision 1's); the testbed's choice of arithmetic (controllers/solvers.py), not
            the lab's.
        perturb: ε: each command Δq_eq times (1 + ε), the re-baseline's noise floor
            (docs/benchmarks.md) [-]; None (default): off. The testbed's, not the lab's.
        ep_lag_ticks: L, command built on the equilibrium of L ticks ago,
            q_eq[k+1] = q_eq[k−L] + Δφ_k [ticks] (stale echo: ES:880-883, 1000;
            gen_sim_arms.py:44,51-53,73-76; SIM:101-105, 127-142; inference, ~60 %).
        obs_delay_ticks: d, QP built on the observation of d ticks ago: q, skin and echo
            came in one 10 ms publication [ticks] (SIM:101-105, simulator.h:445-450;
            inference).
        control_period_ticks: N, a new command every N ticks, q_eq held between (N = 2 with
            L = 0 is the other explanation, a 20 ms loop) [ticks] (SW:649 'time_step': 0.01).
        jep_box_scale: b, bounds b(q_min − φ) ≤ Δφ ≤ b(q_max − φ); 0 = off [-]
            (ESM:207-217 "HACK ... lb = lb * 10.").

    The QP's own parameters (k_c to perturb) are :class:`QuasistaticMPCParams`'s, with the
    same defaults.
    """

    ep_lag_ticks: int = param(1, lo=0, hi=100, kind=int)
    obs_delay_ticks: int = param(1, lo=0, hi=100, kind=int)
    control_period_ticks: int = param(1, lo=1, hi=100, kind=int)
    jep_box_scale: float = param(10.0, lo=0.0)


class QuasistaticMPCPaper(Controller):
    """Quasistatic MPC with the lab's loop; see the module docstring.

    Args:
        arm: arm model (Jacobians, joint limits).
        f_threshold: the task's force threshold f_thr [N].
        dt: control period Δt of the testbed [s] (the lab's nominal time step, 0.01 s).
        params: controller parameters; defaults are the lab's.
    """

    name = "quasistatic_mpc_paper"

    def __init__(self, arm: ArmModel, f_threshold: float, dt: float,
                 params: QuasistaticMPCPaperParams | None = None) -> None:
        super().__init__(arm, f_threshold, dt)
        p = self.params = params or QuasistaticMPCPaperParams()
        # The inner QP multiplies force_rate by dt; the lab used the (capped) measured period.
        period = min(p.control_period_ticks, PERIOD_CAP_TICKS)
        shared: dict[str, Any] = {f.name: getattr(p, f.name)
                                  for f in dataclasses.fields(QuasistaticMPCParams)}
        shared["force_rate"] = p.force_rate * period
        shared["Kp"] = None if p.Kp is None else list(p.Kp)
        self.core = QuasistaticMPC(arm, f_threshold, dt, QuasistaticMPCParams(**shared))
        self._history: deque[Observation] = deque(
            maxlen=max(p.ep_lag_ticks, p.obs_delay_ticks) + 1)
        self._tick = 0
        self.n_failures = 0

    def reset(self) -> None:
        self.core.reset()
        self._history.clear()
        self._tick = 0
        self.n_failures = 0

    def _past(self, ticks: int) -> Observation:
        """The observation of ``ticks`` ticks ago; the first one while the trial is younger
        (the lab's echo and state before the first command are the start state)."""
        h = self._history
        return h[-1 - ticks] if len(h) > ticks else h[0]

    def step(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        p, m = self.params, self.arm.m
        # Copies: the history must not change if the caller reuses its arrays (built
        # directly: dataclasses.replace costs ~4 µs a tick).
        self._history.append(Observation(
            obs.t, np.array(obs.q, dtype=float), obs.qdot, np.array(obs.q_eq, dtype=float),
            np.array(obs.x_ee, dtype=float), np.array(obs.goal, dtype=float), obs.contacts))
        tick, self._tick = self._tick, self._tick + 1
        if tick % p.control_period_ticks:
            return Command(dq_eq=np.zeros(m), build_time=time.perf_counter() - t0,
                           status="held (control period)", issued=False)
        snap = self._past(p.obs_delay_ticks)
        phi = self._past(p.ep_lag_ticks).q_eq  # φ, the equilibrium the command builds on
        if p.jep_box_scale > 0:
            b = p.jep_box_scale
            form, s = self.core.form(snap, b * (self.arm.q_min - phi), b * (self.arm.q_max - phi))
        else:
            form, s = self.core.form(snap)
        sol = self.core.solver.solve(form, m)
        build_time = time.perf_counter() - t0 - sol.solve_time
        if not sol.solved:
            # The lab sent φ + 0 (the stale echo); the testbed's convention is to hold q_eq.
            self.n_failures += 1
            return Command(dq_eq=np.zeros(m), build_time=build_time,
                           solve_time=sol.solve_time, solved=False, status=sol.status)
        # (φ − q_eq) first: exactly 0 when L = 0, so the step is then bit for bit the core's.
        dq_eq = (phi - obs.q_eq) + sol.u * s
        return Command(dq_eq=dq_eq, build_time=build_time, solve_time=sol.solve_time)
