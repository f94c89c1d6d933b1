"""The controllers' revision: part of every trial's identity.

A change of the controllers' arithmetic that no parameter records (another solver's
settings, a rewritten kernel that rounds differently) bumps it, so trials computed by
different arithmetic never share a key: a campaign rerun into an old store runs its trials
anew. Such a change lands only with the equivalence check of docs/benchmarks.md ("The
re-baseline rule"); a refactor keeps every trial bit for bit and the revision as it is.

History:
    1: every QP solved by piqp 0.7 (dense up to 64 variables; eps_abs 1e-7, eps_rel 1e-8).
       Keys of this revision hold no controller revision.
    2: the QP solver is a parameter, ``controller.params.solver`` (controllers/solvers.py),
       DAQP 0.11 by default (hinge slacks' Hessian 1e-9); ``solver=piqp`` is revision 1's
       arithmetic bit for bit, under new keys.
    3: a dynamic-MPC tick whose QP is not solved no longer holds q_eq (issue 39): the
       elastic QP (every row an exact ℓ1 penalty, ``rho_*``; controllers/elastic.py) is
       solved in its place, and if that fails too q_eq moves toward q. Ticks whose QP is
       solved, and every other controller, compute exactly as in revision 2.
"""

from __future__ import annotations

__all__ = ["CONTROLLER_REVISION"]

#: Revision of the controllers' arithmetic that this code runs (see the history above).
CONTROLLER_REVISION = 3
