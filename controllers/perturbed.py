"""A controller whose every command is scaled by (1 + ε): a last-digit change of the control.

``controller.params.perturb = 1e-15`` runs a QP controller this way (a few units in the last
place of each Δq_eq). Clutter makes the trials chaotic, so such a change alters some
outcomes: how many, on the same trials, is the noise floor that the equivalence check of a
re-baseline compares a new solver against (docs/benchmarks.md, "The re-baseline rule";
``benchmarks/check_same_records.py --perturb``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from controllers.base import Command, Controller, Observation

__all__ = ["Perturbed"]


class Perturbed(Controller):
    """``inner`` with every command Δq_eq multiplied by (1 + ``eps``); every other attribute
    is ``inner``'s."""

    def __init__(self, inner: Controller, eps: float) -> None:
        super().__init__(inner.arm, inner.f_threshold, inner.dt)
        self.inner, self.eps = inner, eps
        self.name = inner.name

    def __getattr__(self, attr: str) -> Any:
        return getattr(self.inner, attr)

    def reset(self) -> None:
        self.inner.reset()

    def step(self, obs: Observation) -> Command:
        cmd = self.inner.step(obs)
        return dataclasses.replace(cmd, dq_eq=np.asarray(cmd.dq_eq) * (1.0 + self.eps))
