"""A thin wrapper around piqp for the controllers' small QPs.

piqp solves

.. math::

    \\min_x \\tfrac12 x^T P x + c^T x \\quad\\text{s.t.}\\quad
    h_l \\le G x \\le h_u,\\; x_l \\le x \\le x_u

and reads only the upper triangle of P. Two facts about piqp 0.7 shape this module
(SPEC §4 notes): ``update()`` silently breaks when the sparsity pattern changes, and
``scipy.sparse.csc_matrix(dense)`` drops exact zeros and so changes the pattern from one
step to the next. We therefore build every CSC matrix from a *structural* pattern
(:class:`CscPattern`, fixed per problem shape, zeros kept as explicit entries) and always
check the solver status.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import piqp
import scipy.sparse as sp

__all__ = ["CscPattern", "QPSolution", "solve_sparse", "solver_settings"]


class CscPattern:
    """A fixed CSC sparsity pattern taken from a boolean mask of shape (rows, cols).

    :meth:`gather` reads the pattern's entries from a dense array in CSC order
    (column-major, rows ascending), so ``matrix(gather(D))`` equals D on the pattern and
    keeps explicit zeros there.
    """

    def __init__(self, mask: np.ndarray, shape: tuple[int, int] | None = None) -> None:
        """``mask`` marks the entries; ``shape`` (≥ mask.shape) pads the matrix with empty
        rows and columns beyond the mask, e.g. the slack columns of a Hessian."""
        mask = np.asarray(mask, dtype=bool)
        self.shape = tuple(shape) if shape is not None else mask.shape
        cols, rows = np.nonzero(mask.T)  # column-major order
        self.rows = rows.astype(np.int32)
        self.cols = cols.astype(np.int32)
        self.indptr = np.full(self.shape[1] + 1, rows.size, dtype=np.int32)
        self.indptr[0] = 0
        counts = np.bincount(cols, minlength=mask.shape[1])
        np.cumsum(counts, out=self.indptr[1 : mask.shape[1] + 1])
        self._flat = rows.astype(np.intp) * mask.shape[1] + cols

    @property
    def nnz(self) -> int:
        return int(self.rows.size)

    def gather(self, dense: np.ndarray) -> np.ndarray:
        """Entries of ``dense`` (the mask's shape) on the pattern, in CSC order."""
        return dense.reshape(-1)[self._flat]

    def matrix(self, data: np.ndarray) -> sp.csc_matrix:
        """The CSC matrix with these entries (length ``nnz``) on the pattern."""
        return sp.csc_matrix((data, self.rows, self.indptr), shape=self.shape)


@dataclass(frozen=True)
class QPSolution:
    """Result of one solve.

    Attributes:
        x: primal solution (zeros when not solved), shape (n,).
        solved: True when piqp reported PIQP_SOLVED.
        status: piqp's status name, e.g. ``"PIQP_SOLVED"`` or ``"PIQP_MAX_ITER_REACHED"``.
        iterations: interior-point iterations taken.
        solve_time: wall time of setup + solve [s].
    """

    x: np.ndarray
    solved: bool
    status: str
    iterations: int
    solve_time: float


def solver_settings(solver: piqp.SparseSolver | piqp.DenseSolver) -> None:
    """Settings shared by the controllers' solvers.

    Tolerances of 1e-7 are far below anything that matters for q_eq (≈1e-7 rad) and cost
    fewer iterations than piqp's defaults; the iteration cap bounds the worst-case step time.
    """
    st = solver.settings
    st.eps_abs = 1e-7
    st.eps_rel = 1e-8
    st.max_iter = 100
    st.verbose = False


def solve_sparse(
    P: sp.csc_matrix,
    c: np.ndarray,
    G: sp.csc_matrix,
    h_l: np.ndarray,
    h_u: np.ndarray,
    x_l: np.ndarray,
    x_u: np.ndarray,
) -> QPSolution:
    """Set up a fresh ``piqp.SparseSolver`` and solve (set-up is cheap for the sparse solver,
    and a fresh solver can never inherit a broken state from a mismatched ``update()``)."""
    t0 = time.perf_counter()
    solver = piqp.SparseSolver()
    solver_settings(solver)
    solver.setup(P, c, None, None, G, h_l, h_u, x_l, x_u)
    status = solver.solve()
    res = solver.result
    solved = status == piqp.PIQP_SOLVED
    x = np.array(res.x) if solved else np.zeros(c.size)
    return QPSolution(
        x=x,
        solved=bool(solved),
        status=status.name,
        iterations=int(res.info.iter),
        solve_time=time.perf_counter() - t0,
    )
