"""The QP solvers a controller can run its step on, one object each, chosen by name.

Every controller builds the same solver-neutral data each tick, a
:class:`controllers.qp.PiqpForm` (x = [u; s], the kept constraint rows and hinge slacks
after the presolve), and hands it to ``solver.solve(form, n_u, mask_A, mask_H)``, which
returns a :class:`controllers.qp.QPSolution`. ``controller.params.solver`` names the solver
(:data:`SOLVERS`); the name is part of every trial's identity, and
:data:`controllers.revision.CONTROLLER_REVISION` records a change of any solver's settings,
so trials of two solvers never share a key (docs/benchmarks.md, "The re-baseline rule").

- :class:`DaqpSolver` (the default): DAQP's dual active-set method, on the form exactly as
  it is. The hinge slacks' cost is linear, so the Hessian is only semidefinite; DAQP then
  runs proximal-point iterations (its automatic regularisation, ``eps_prox`` = −1e-6), each
  an active-set solve, to the exact minimiser. (Giving the slacks a Hessian ε I instead
  solves a perturbed problem and, at ε = 1e-9, failed a 7-DoF problem with 84 impulse
  hinges that the proximal iterations solve in 110 iterations.)
- :class:`PiqpSolver`: piqp's interior-point method, the solver of controller revision 1
  (every trial before the re-baseline), kept for the equivalence check and comparison; bit
  for bit what the controllers ran before.

Adding a solver is one class with ``name`` and ``solve`` plus one line in :data:`SOLVERS`.
"""

from __future__ import annotations

import time
from typing import ClassVar, Protocol

import daqp
import numpy as np

from controllers.qp import PiqpForm, QPSolution, dense_solver, solve_piqp_form

__all__ = ["DAQP_STATUS", "DaqpSolver", "FormSolver", "PiqpSolver", "SOLVERS",
           "make_solver"]

#: DAQP's exit flags (https://darnstrom.github.io/daqp/parameters), as the status names a
#: trial records for a failed step.
DAQP_STATUS = {1: "DAQP_OPTIMAL", 2: "DAQP_SOFT_OPTIMAL", -1: "DAQP_INFEASIBLE",
               -2: "DAQP_CYCLING", -3: "DAQP_UNBOUNDED", -4: "DAQP_ITERLIMIT",
               -5: "DAQP_NONCONVEX", -6: "DAQP_OVERDETERMINED_INITIAL",
               -7: "DAQP_TIME_LIMIT", -8: "DAQP_UNSUPPORTED"}


class FormSolver(Protocol):
    """What a controller needs of a solver: one method, the form in, the solution out."""

    name: ClassVar[str]

    def solve(self, form: PiqpForm, n_u: int, mask_A: np.ndarray | None = None,
              mask_H: np.ndarray | None = None) -> QPSolution:
        """Solve ``form`` whose first ``n_u`` variables are u; ``mask_A``, ``mask_H`` are
        the structural non-zeros of the original A and H rows (used by sparse solvers)."""
        ...


class PiqpSolver:
    """piqp, dense up to :data:`controllers.qp.DENSE_MAX_VARS` variables, sparse above,
    with the settings of :func:`controllers.qp.dense_solver` (controller revision 1)."""

    name: ClassVar[str] = "piqp"

    def __init__(self) -> None:
        self._dense = dense_solver()  # set up afresh every tick; kept to save its creation

    def solve(self, form: PiqpForm, n_u: int, mask_A: np.ndarray | None = None,
              mask_H: np.ndarray | None = None) -> QPSolution:
        return solve_piqp_form(form, n_u, mask_A, mask_H, self._dense)


class DaqpSolver:
    """DAQP 0.11 (dual active set, dense), one ``daqp.solve`` per tick, default settings.

    The form's bounds on x are DAQP's simple bounds (the first n_x entries of its bound
    vectors), its rows G its general constraints; ±inf bounds pass as they are. Warm starts
    are not used: the problems take 2-7 iterations cold, and a cold start keeps a step a
    function of its own observation only.
    """

    name: ClassVar[str] = "daqp"

    def solve(self, form: PiqpForm, n_u: int, mask_A: np.ndarray | None = None,
              mask_H: np.ndarray | None = None) -> QPSolution:
        t0 = time.perf_counter()
        x, _, flag, info = daqp.solve(form.P, form.c, form.G,
                                      np.concatenate((form.x_u, form.h_u)),
                                      np.concatenate((form.x_l, form.h_l)))
        solve_time = time.perf_counter() - t0
        solved = flag == 1
        return QPSolution(
            u=np.array(x[:n_u]) if solved else np.zeros(n_u), solved=solved,
            status=DAQP_STATUS.get(flag, f"DAQP_EXITFLAG_{flag}"),
            iterations=int(info["iterations"]), solve_time=solve_time, n_vars=form.c.size,
            n_rows=form.h_l.size)


#: Every solver by its ``controller.params.solver`` name.
SOLVERS: dict[str, type[FormSolver]] = {s.name: s for s in (DaqpSolver, PiqpSolver)}


def make_solver(name: str) -> FormSolver:
    """A new solver named ``name`` (a key of :data:`SOLVERS`, checked by the parameters)."""
    return SOLVERS[name]()
