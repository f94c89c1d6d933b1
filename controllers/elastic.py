"""When the dynamic MPC's QP has no solution: which constraints conflict, and what to do.

Three pieces, run only on a tick whose QP (:class:`controllers.qp.HingeQP`, the rows
l ≤ A u ≤ h and the box |u| ≤ u_max) the solver did not solve (issue 39):

- :func:`diagnose`: the phase-one (elastic) LP

  .. math::

      \\min_{u, s \\ge 0} \\mathbf{1}^T s \\quad\\text{s.t.}\\quad G u - s \\le h,
      \\qquad G = [A_{h<∞}; -A_{l>-∞}; I; -I],\\; h = [h; -l; u_{max}; u_{max}],

  solved by HiGHS (scipy's ``linprog``). Its optimum v* is the least total violation; when
  v* > 0 its duals y (the negated marginals of the rows, 0 ≤ y ≤ 1) are a Farkas
  certificate of infeasibility: y ≥ 0, Gᵀy = 0, hᵀy = −v* < 0. The constraint *families*
  whose rows carry y > 0 (:data:`FAMILIES`: Eq. 35's impulse bound, the joint limits of
  Eqs. 32-33, Eq. 36's torques, Eq. 34's Δq box) are a subsystem that is infeasible by
  itself, which :class:`Conflict` names (``kind``, e.g. ``"impulse+box"``).
- :func:`elastic_qp`: the same QP with every row of A moved into the cost as an exact ℓ1
  penalty, ρ_r (max(A_r u − h_r, 0) + max(l_r − A_r u, 0)) — hinges of
  :class:`~controllers.qp.HingeQP` — and the box kept. u = 0 lies in the box and the
  hinges need no constraint, so it is feasible by construction; P ≻ 0 (μ > 0) keeps its
  minimiser unique. When the original QP is feasible and every ρ_r exceeds the row's KKT
  multiplier, both have the same minimiser (the exact-penalty theorem; docs/design.md §9
  gives the argument).
- :func:`toward_q`: the fallback when even the elastic QP is not solved (numerical
  trouble): q_eq moved straight toward q by at most the box, which shrinks the impedance
  law's push K_p(q_eq − q) on every joint instead of holding it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import linprog

from controllers.qp import HingeQP

__all__ = ["FAMILIES", "Conflict", "diagnose", "elastic_qp", "row_families", "toward_q"]

#: The constraint families of the dynamic MPC's QP, in the order a kind names them: Eq. 35
#: (|2 M q̇[k+1]| ≤ d_impact f_thr Δt_impact), Eqs. 32-33 (q_min ≤ q[k+1] ≤ q_max), Eq. 36
#: (|τ[k]| ≤ τ_max), Eq. 34 (|Δq_eq[k]| ≤ Δq_max).
FAMILIES = ("impulse", "joint_limits", "torques", "box")
_IMPULSE, _JOINTS, _TORQUES, _BOX = range(4)
#: A certificate's row counts as part of the conflict above this share of its largest entry.
_SUPPORT = 1e-9
#: Least total violation below which the LP calls the rows consistent (a solver's numerical
#: failure, not a conflict) [the rows' units].
_FEASIBLE = 1e-9


class Conflict(NamedTuple):
    """What :func:`diagnose` found.

    Attributes:
        kind: the families of the certificate's support joined by ``+`` in
            :data:`FAMILIES` order (``"impulse+box"``), or ``"consistent"`` when the LP
            found the rows feasible (the solver's failure was numerical), or ``"lp_failed"``.
        violation: the LP's optimum v*, the least total violation [the rows' units].
        G, h: the LP's rows G u ≤ h, (r, n_u), (r,); family: each row's index in
            :data:`FAMILIES`, (r,).
        y: the certificate, (r,) (zeros unless infeasible): y ≥ 0, Gᵀy ≈ 0, hᵀy = −v*.
    """

    kind: str
    violation: float
    G: np.ndarray
    h: np.ndarray
    family: np.ndarray
    y: np.ndarray

    @property
    def infeasible(self) -> bool:
        return self.kind not in ("consistent", "lp_failed")


def row_families(N: int, m: int, impulse_rows: bool, torque_rows: bool) -> np.ndarray:
    """The family (index into :data:`FAMILIES`) of each row of the dynamic MPC's A, in the
    order :func:`controllers.condensed_qp.condensed_qp` writes them: N·m joint-limit rows,
    then N·m impulse rows (Eq. 35 as a constraint), then N·m torque rows (Eq. 36 on)."""
    fam = [np.full(N * m, _JOINTS)]
    if impulse_rows:
        fam.append(np.full(N * m, _IMPULSE))
    if torque_rows:
        fam.append(np.full(N * m, _TORQUES))
    return np.concatenate(fam)


def _rows(qp: HingeQP, families: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The QP's constraints as G u ≤ h (finite sides only) and each row's family."""
    up, down = np.isfinite(qp.hi), np.isfinite(qp.lo)
    boxed = np.isfinite(qp.u_max)
    n_u = qp.c.size
    eye = np.eye(n_u)[boxed]
    G = np.vstack((qp.A[up], -qp.A[down], eye, -eye))
    h = np.concatenate((qp.hi[up], -qp.lo[down], qp.u_max[boxed], qp.u_max[boxed]))
    fam = np.concatenate((families[up], families[down],
                          np.full(2 * int(boxed.sum()), _BOX)))
    return G, h, fam


def diagnose(qp: HingeQP, families: np.ndarray) -> Conflict:
    """Which constraint families of ``qp`` conflict: the phase-one LP of the module
    docstring and its certificate (:class:`Conflict`). ``families``: the family of each row
    of ``qp.A`` (:func:`row_families`)."""
    G, h, fam = _rows(qp, families)
    r, n_u = G.shape
    res = linprog(np.concatenate((np.zeros(n_u), np.ones(r))),
                  A_ub=np.hstack((G, -np.eye(r))), b_ub=h,
                  bounds=[(None, None)] * n_u + [(0.0, None)] * r, method="highs")
    if res.status != 0:
        return Conflict("lp_failed", float("nan"), G, h, fam, np.zeros(r))
    if res.fun <= _FEASIBLE:
        return Conflict("consistent", float(res.fun), G, h, fam, np.zeros(r))
    y = np.maximum(-np.asarray(res.ineqlin.marginals, dtype=float), 0.0)
    support = set(fam[y > _SUPPORT * y.max()].tolist())
    kind = "+".join(FAMILIES[i] for i in range(len(FAMILIES)) if i in support)
    return Conflict(kind, float(res.fun), G, h, fam, y)


def elastic_qp(qp: HingeQP, rho: np.ndarray) -> HingeQP:
    """``qp`` with every finite side of its rows l ≤ A u ≤ h moved into the cost as an exact
    ℓ1 penalty: hinges ρ_r max(A_r u − h_r, 0) and ρ_r max(l_r − A_r u, 0) after ``qp``'s
    own, the box |u| ≤ u_max kept, no rows left (module docstring). ``rho``: ρ of each row
    of ``qp.A``, (r,), > 0 [1/(the row's unit)]. The radius is dropped (the original's
    assumed u = 0 feasible for *it*); the structural masks follow the rows."""
    up, down = np.isfinite(qp.hi), np.isfinite(qp.lo)
    n_u = qp.c.size
    H = np.vstack((qp.H, qp.A[up], -qp.A[down]))
    b = np.concatenate((qp.b, -qp.hi[up], qp.lo[down]))
    w = np.concatenate((qp.w, rho[up], rho[down]))
    mask_H = None
    if qp.mask_H is not None and qp.mask_A is not None:
        mask_H = np.vstack((qp.mask_H, qp.mask_A[up], qp.mask_A[down]))
    none = np.zeros((0, n_u))
    return HingeQP(qp.P, qp.c, none, np.zeros(0), np.zeros(0), H, b, w, qp.u_max,
                   np.inf, None if qp.mask_A is None else qp.mask_A[:0], mask_H)


def toward_q(q: np.ndarray, q_eq: np.ndarray, dq_max: np.ndarray) -> np.ndarray:
    """The fallback command Δq_eq = λ (q − q_eq), (m,) [rad], with the largest λ ≤ 1 that
    keeps every |Δq_eq|_j ≤ Δq_max,j: q_eq moved straight toward the measured q (all the way
    when the box allows, or is ∞), so that the impedance torque K_p (q_eq − q) keeps its
    direction and shrinks by the factor 1 − λ on every joint (K_p diagonal). ``dq_max``: (m,)
    [rad]. Why this and not a clip per joint: docs/design.md §2.2."""
    gap = np.asarray(q, float) - np.asarray(q_eq, float)
    over = np.abs(gap) / np.asarray(dq_max, float)
    worst = float(over.max(initial=0.0))
    return gap if worst <= 1.0 else gap / worst
