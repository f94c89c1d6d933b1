"""Small convex problems with hinge penalties, presolved and handed to piqp.

The MPC problems here all have the form (u ∈ ℝ^{n_u})

.. math::

    \\min_u \\tfrac12 u^T P u + c^T u + \\sum_j w_j \\max(H_j u + b_j, 0)
    \\quad\\text{s.t.}\\quad l \\le A u \\le h,\\; |u| \\le u_{max}

(:class:`HingeQP`). Each hinge that can change sign becomes a slack s_j ≥ 0 with
H_j u − s_j ≤ −b_j and linear cost w_j s_j, and piqp solves

.. math::

    \\min_x \\tfrac12 x^T P x + c^T x \\quad\\text{s.t.}\\quad
    h_l \\le G x \\le h_u,\\; x_l \\le x \\le x_u, \\qquad x = [u; s]

reading only the upper triangle of P.

Presolve: the box |u| ≤ ū bounds every row, H_j u ∈ [−ρ_j, ρ_j] with ρ_j = Σ_i |H_ji| ū_i,
where ū = min(u_max, r) also uses a radius r ≥ ‖u*‖₂ that the caller may know (adding the
box |u| ≤ r, which the minimiser u* satisfies, does not change the problem's unique
minimiser). A hinge with b_j + ρ_j ≤ 0 is identically zero and is dropped; one with
b_j − ρ_j ≥ 0 is identically linear and moves into c; a constraint row that the box alone
satisfies is dropped. These are exact (same optimum), and they shrink the MPC problems
several-fold, which is what makes piqp fast here: its cost is set-up plus ~15 interior-point
iterations whose price grows with the number of rows and slacks.

The kernels take and return named records (:class:`HingeQP`, :class:`PiqpForm`). A kernel
called from Python takes the plain tuple of a record's fields instead (``tuple(qp)``):
numba's dispatcher types a plain tuple argument in C but a NamedTuple in Python, which
costs ~4 µs per call, a tenth of the dynamic MPC's whole build.

piqp 0.7 facts (docs/design.md §4): ``update()`` breaks silently when the pattern changes, so since
the presolved pattern changes every step we always set up afresh (cheap); CSC matrices
are built from structural masks, never with ``csc_matrix(dense)`` (which drops zeros); the
status is always checked.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba
import numpy as np
import piqp
import scipy.sparse as sp

__all__ = ["HingeQP", "PiqpForm", "QPSolution", "piqp_form", "solve_hinge_qp",
           "solve_piqp_form", "dense_solver"]

#: Up to this many variables piqp's dense solver is faster than its sparse one, CSC assembly
#: included (whole dynamic-MPC steps, piqp 0.7, 2026-12-13: dense 2× faster at 0-2 contacts
#: (15-25 variables), 1.25× at 5 (~33), even at 10 (~47); sparse 1.35× faster at 20 (~66+)).
DENSE_MAX_VARS = 64


class HingeQP(NamedTuple):
    """Data of the hinge-penalised QP in the module docstring (a record the kernels read).

    Attributes:
        P: Hessian, (n_u, n_u), symmetric positive definite.
        c: linear cost, (n_u,).
        A: constraint rows, (r, n_u); lo, hi: their bounds, (r,) (±inf allowed).
        H: hinge rows, (h, n_u); b: hinge offsets, (h,); w: hinge weights ≥ 0, (h,).
        u_max: box bound on |u|, (n_u,), positive.
        radius: a bound on ‖u*‖₂ of the minimiser, known to the caller (inf if none).
        mask_A, mask_H: structural non-zeros of A and H (None: all entries), for the sparse
            solver only; the kernels do not read them.
    """

    P: np.ndarray
    c: np.ndarray
    A: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    H: np.ndarray
    b: np.ndarray
    w: np.ndarray
    u_max: np.ndarray
    radius: float = np.inf
    mask_A: np.ndarray | None = None  # noqa: N815 - named after the matrix A
    mask_H: np.ndarray | None = None  # noqa: N815 - named after the matrix H

    def cost(self, u: np.ndarray) -> float:
        """The original (non-smooth) objective at u."""
        hinge = np.maximum(self.H @ u + self.b, 0.0)
        return float(0.5 * u @ self.P @ u + self.c @ u + self.w @ hinge)


#: Fields of :class:`HingeQP` that the kernels read (all but the masks).
_KERNEL_FIELDS = len(HingeQP._fields) - 2


class PiqpForm(NamedTuple):
    """piqp's data for x = [u; s] (:func:`piqp_form`).

    Attributes:
        P: Hessian padded with zeros for the slacks, (n_x, n_x); c: linear cost, (n_x,).
        G: rows (n_a + n_s, n_x): the kept rows of A, then H_j u − s_j per kept hinge;
            h_l, h_u: their bounds, (n_a + n_s,).
        x_l, x_u: bounds on x, (n_x,): the box on u, s ≥ 0.
        ia, ih: indices of the kept rows of A, (n_a,), and of the kept hinges, (n_s,).
    """

    P: np.ndarray
    c: np.ndarray
    G: np.ndarray
    h_l: np.ndarray
    h_u: np.ndarray
    x_l: np.ndarray
    x_u: np.ndarray
    ia: np.ndarray
    ih: np.ndarray


class Csc(NamedTuple):
    """A compressed-sparse-column matrix's arrays, as ``scipy.sparse.csc_matrix`` takes them."""

    data: np.ndarray
    indices: np.ndarray
    indptr: np.ndarray


class _Presolved(NamedTuple):
    ia: np.ndarray  # kept rows of A
    ih: np.ndarray  # hinges that can change sign inside the box
    c: np.ndarray  # c with the hinges that are linear there folded in


@dataclass(frozen=True)
class QPSolution:
    """Result of one solve.

    Attributes:
        u: the minimiser (zeros when not solved), (n_u,).
        solved: True when piqp reported PIQP_SOLVED.
        status: piqp's status name, e.g. ``"PIQP_SOLVED"`` or ``"PIQP_PRIMAL_INFEASIBLE"``.
        iterations: interior-point iterations.
        solve_time: wall time of piqp set-up + solve [s] (matrix assembly and presolve are
            the caller's build time).
        n_vars, n_rows: size of the presolved problem handed to piqp.
    """

    u: np.ndarray
    solved: bool
    status: str
    iterations: int
    solve_time: float
    n_vars: int
    n_rows: int


@numba.njit(cache=True)
def _csc_parts(form: tuple, n_u: int, mask_A: np.ndarray, mask_H: np.ndarray
               ) -> tuple[Csc, Csc]:
    """The upper triangle of P's u-block and G of a :class:`PiqpForm` (``form``, its plain
    tuple) as CSC arrays, on the structural non-zeros (explicit zeros kept): rows of A on
    ``mask_A``, hinge rows on ``mask_H`` plus their −1 slack entry."""
    f = PiqpForm(*form)
    P, G, ia, ih = f.P, f.G, f.ia, f.ih
    n_x, n_a, n_s = G.shape[1], ia.size, ih.size
    P_ptr = np.zeros(n_x + 1, dtype=np.int32)
    P_idx = np.empty(n_u * (n_u + 1) // 2, dtype=np.int32)
    P_val = np.empty(n_u * (n_u + 1) // 2)
    nnz = 0
    for j in range(n_x):
        for i in range(min(j + 1, n_u) if j < n_u else 0):
            P_idx[nnz], P_val[nnz] = i, P[i, j]
            nnz += 1
        P_ptr[j + 1] = nnz
    G_ptr = np.zeros(n_x + 1, dtype=np.int32)
    G_idx = np.empty((n_a + n_s) * n_u + n_s, dtype=np.int32)
    G_val = np.empty((n_a + n_s) * n_u + n_s)
    nnz = 0
    for j in range(n_u):
        for r in range(n_a):
            if mask_A[ia[r], j]:
                G_idx[nnz], G_val[nnz] = r, G[r, j]
                nnz += 1
        for t in range(n_s):
            if mask_H[ih[t], j]:
                G_idx[nnz], G_val[nnz] = n_a + t, G[n_a + t, j]
                nnz += 1
        G_ptr[j + 1] = nnz
    for t in range(n_s):
        G_idx[nnz], G_val[nnz] = n_a + t, -1.0
        nnz += 1
        G_ptr[n_u + t + 1] = nnz
    return Csc(P_val, P_idx, P_ptr), Csc(G_val[:nnz], G_idx[:nnz], G_ptr)


@numba.njit(cache=True)
def _presolve(qp: HingeQP, u_box: np.ndarray) -> _Presolved:
    """Rows of A that the box |u| ≤ u_box does not satisfy by itself, hinges that can change
    sign inside it, and c with the hinges that are linear there folded in (module docstring).
    """
    A, lo, hi, H, b, w = qp.A, qp.lo, qp.hi, qp.H, qp.b, qp.w
    n_u = u_box.size
    ia = np.empty(lo.size, dtype=np.int64)
    n_a = 0
    for r in range(lo.size):
        rho = 0.0  # max of |A_r u| over the box
        for i in range(n_u):
            rho += abs(A[r, i]) * u_box[i]
        if rho > hi[r] or rho > -lo[r]:
            ia[n_a] = r
            n_a += 1
    ih = np.empty(b.size, dtype=np.int64)
    n_h = 0
    c_u = qp.c.copy()
    for r in range(b.size):
        rho = 0.0
        for i in range(n_u):
            rho += abs(H[r, i]) * u_box[i]
        if b[r] >= rho:
            for i in range(n_u):
                c_u[i] += w[r] * H[r, i]
        elif b[r] > -rho:
            ih[n_h] = r
            n_h += 1
    return _Presolved(ia[:n_a], ih[:n_h], c_u)


@numba.njit(cache=True)
def piqp_form(qp: HingeQP, presolve: bool) -> PiqpForm:
    """piqp's data (:class:`PiqpForm`) for x = [u; s]: P padded with zeros, c, G with bounds
    h_l, h_u (kept rows of A, then H_j u − s_j ≤ −b_j per kept hinge), x_l, x_u; and the kept
    row indices. Without ``presolve`` (or a finite box) every row is kept."""
    n_u = qp.c.size
    u_box = np.minimum(qp.u_max, qp.radius)
    if presolve and np.all(np.isfinite(u_box)):
        kept = _presolve(qp, u_box)
        ia, ih, c_u = kept.ia, kept.ih, kept.c
    else:
        ia, ih, c_u = np.arange(qp.lo.size), np.arange(qp.b.size), qp.c.copy()
    n_a, n_s = ia.size, ih.size
    n_x = n_u + n_s
    P_x = np.zeros((n_x, n_x))
    P_x[:n_u, :n_u] = qp.P
    c_x = np.zeros(n_x)
    c_x[:n_u] = c_u
    x_l = np.zeros(n_x)
    x_u = np.full(n_x, np.inf)
    x_l[:n_u], x_u[:n_u] = -u_box, u_box
    G = np.zeros((n_a + n_s, n_x))
    h_l = np.empty(n_a + n_s)
    h_u = np.empty(n_a + n_s)
    for r in range(n_a):
        G[r, :n_u] = qp.A[ia[r]]
        h_l[r], h_u[r] = qp.lo[ia[r]], qp.hi[ia[r]]
    for r in range(n_s):
        G[n_a + r, :n_u] = qp.H[ih[r]]
        G[n_a + r, n_u + r] = -1.0
        h_l[n_a + r], h_u[n_a + r] = -np.inf, -qp.b[ih[r]]
        c_x[n_u + r] = qp.w[ih[r]]
    return PiqpForm(P_x, c_x, G, h_l, h_u, x_l, x_u, ia, ih)


@numba.njit(cache=True)
def _piqp_form_from_python(qp: tuple, presolve: bool) -> PiqpForm:
    """:func:`piqp_form` for a call from Python: ``qp`` is the plain tuple of a
    :class:`HingeQP`'s kernel fields (P … radius; module docstring)."""
    return piqp_form(HingeQP(*qp), presolve)


def _settings(solver: piqp.SparseSolver | piqp.DenseSolver) -> None:
    # 1e-7 is far below anything that matters for q_eq and costs fewer iterations than
    # piqp's defaults; the iteration cap bounds the worst-case step time.
    st = solver.settings
    st.eps_abs = 1e-7
    st.eps_rel = 1e-8
    st.max_iter = 100
    st.verbose = False


def dense_solver() -> piqp.DenseSolver:
    """A configured dense piqp solver, for a controller to keep and reuse every tick.

    ``setup`` on a used solver starts from scratch: its solutions are bit for bit those of
    a new solver (checked on 1 500 closed-loop problems), and the construction and
    settings (~5 µs a tick) are paid once. (``update`` would be faster still, but its
    solutions differ from a fresh set-up's in the last digits.)
    """
    solver = piqp.DenseSolver()
    _settings(solver)
    return solver


def solve_hinge_qp(qp: HingeQP, presolve: bool = True, solver: Any = None) -> QPSolution:
    """Presolve ``qp`` (module docstring) and solve it with ``solver``, one of
    :mod:`controllers.solvers` (anything with their ``solve(form, n_u, mask_A, mask_H)``),
    or with piqp when None: its dense solver for problems of at most
    :data:`DENSE_MAX_VARS` variables, the sparse one above. The presolve needs a finite
    box; without one it is skipped.
    """
    fields = qp._replace(radius=float(qp.radius))[:_KERNEL_FIELDS]
    form = _piqp_form_from_python(fields, presolve)
    if solver is not None:
        return solver.solve(form, qp.c.size, qp.mask_A, qp.mask_H)
    return solve_piqp_form(form, qp.c.size, qp.mask_A, qp.mask_H)


def solve_piqp_form(form: PiqpForm, n_u: int, mask_A: np.ndarray | None = None,
                    mask_H: np.ndarray | None = None,
                    solver: piqp.DenseSolver | None = None) -> QPSolution:
    """Solve the output of :func:`piqp_form` with piqp; ``n_u`` is the number of original
    variables, ``mask_A``, ``mask_H`` the structural non-zeros of A and H (:class:`HingeQP`),
    used by the sparse solver; ``solver``: a :func:`dense_solver` to reuse (None: a new
    one)."""
    P, c, G = form.P, form.c, form.G
    n_x = c.size
    if n_x <= DENSE_MAX_VARS:
        t0 = time.perf_counter()
        qp_solver: piqp.DenseSolver | piqp.SparseSolver = (
            dense_solver() if solver is None else solver)
    else:
        # No mask: every entry of the kept rows is structural.
        ia, ih = form.ia, form.ih
        P_csc, G_csc = _csc_parts(
            tuple(form), n_u,
            np.ones((ia.max(initial=-1) + 1, n_u), dtype=np.bool_) if mask_A is None else mask_A,
            np.ones((ih.max(initial=-1) + 1, n_u), dtype=np.bool_) if mask_H is None else mask_H)
        P = sp.csc_matrix(tuple(P_csc), shape=P.shape)  # piqp reads the upper triangle
        G = sp.csc_matrix(tuple(G_csc), shape=G.shape)
        t0 = time.perf_counter()
        qp_solver = piqp.SparseSolver()
        _settings(qp_solver)
    qp_solver.setup(P, c, None, None, G, form.h_l, form.h_u, form.x_l, form.x_u)
    status = qp_solver.solve()
    solve_time = time.perf_counter() - t0
    solved = status == piqp.PIQP_SOLVED
    result = qp_solver.result  # each attribute read crosses into C++
    return QPSolution(
        u=np.array(result.x[:n_u]) if solved else np.zeros(n_u),
        solved=bool(solved),
        status=status.name,
        iterations=int(result.info.iter),
        solve_time=solve_time,
        n_vars=n_x,
        n_rows=form.h_l.size,
    )
