"""Shared fixtures: the paper's arm and default parameters."""

from __future__ import annotations

import os

# Single-threaded BLAS, as in campaign workers (see campaign/__init__.py); set before numpy.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from omegaconf import OmegaConf

from controllers.base import Contacts
from controllers.registry import compile_kernels
from worlds.arm import PlanarArm
from worlds.params import TaskParams, WorldParams, paper_arm

#: The controller configs (``controller=<name>``).
CONTROLLER_CONF = Path(__file__).resolve().parents[1] / "conf" / "controller"


def controller_conf(name: str | Path, world: WorldParams | None = None) -> dict[str, Any]:
    """conf/controller/<name>.yaml (or the controller config at a path) as a campaign
    resolves it: its interpolations (the arm's gains, ``${world.arm.Kp}``) taken from
    ``world`` (default: ``WorldParams()``)."""
    path = name if isinstance(name, Path) else CONTROLLER_CONF / f"{name}.yaml"
    root = OmegaConf.create({"world": OmegaConf.structured(world or WorldParams()),
                             "controller": OmegaConf.load(path)})
    resolved = OmegaConf.to_container(root, resolve=True)
    assert isinstance(resolved, dict)
    return resolved["controller"]


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels() -> None:
    """Compile the numba kernels once, before any test: the campaign tests start worker
    processes that would otherwise all compile them at the same time."""
    compile_kernels(paper_arm())


@pytest.fixture
def arm() -> PlanarArm:
    return paper_arm()


@pytest.fixture
def world() -> WorldParams:
    return WorldParams()


@pytest.fixture
def task() -> TaskParams:
    return TaskParams()


def random_contacts(rng: np.random.Generator, arm: PlanarArm, q: np.ndarray, n: int,
                    f_max: float) -> Contacts:
    """n taxels at random points on the arm's surface (random link and side, normal
    perpendicular to the link) pressed with forces uniform in [0.5, f_max] N."""
    p = arm.joint_positions(q)
    link = rng.integers(0, arm.m, n)
    d = p[link + 1] - p[link]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) * rng.choice([-1.0, 1.0], (n, 1))
    point = p[link] + rng.uniform(0, 1, (n, 1)) * (p[link + 1] - p[link]) + arm.radius * normal
    return Contacts(link, point, normal, rng.uniform(0.5, f_max, n))


def random_q(rng: np.random.Generator, arm: PlanarArm) -> np.ndarray:
    """A configuration drawn uniformly inside the joint limits, shape (m,) [rad]."""
    return rng.uniform(arm.q_min, arm.q_max)


class _FailingPiqp:
    """Stands in for piqp's solvers: every solve stops at the iteration limit."""

    def __init__(self, real: type, counter: list[int]) -> None:
        self._s, self._counter = real(), counter
        self.settings, self.setup = self._s.settings, self._s.setup

    @property
    def result(self):
        return self._s.result

    def solve(self):
        import piqp

        self._counter[0] += 1
        self._s.solve()
        return piqp.PIQP_MAX_ITER_REACHED


def fail_every_solve(monkeypatch: pytest.MonkeyPatch, solver: str) -> tuple[list[int], str]:
    """Make every solve of ``solver`` (a name in controllers.solvers.SOLVERS) stop at its
    iteration limit; returns a one-element call counter and the status a step then reports."""
    import controllers.qp as qp
    import controllers.solvers as solvers

    calls = [0]
    if solver == "piqp":
        for attr in ("SparseSolver", "DenseSolver"):
            real = getattr(qp.piqp, attr)
            monkeypatch.setattr(qp.piqp, attr,
                                lambda real=real: _FailingPiqp(real, calls))
        return calls, "PIQP_MAX_ITER_REACHED"
    real_solve = solvers.daqp.solve

    def failing(*args: Any, **kwargs: Any) -> tuple:
        calls[0] += 1
        x, fval, _, info = real_solve(*args, **kwargs)
        return x, fval, -4, info

    monkeypatch.setattr(solvers.daqp, "solve", failing)
    return calls, "DAQP_ITERLIMIT"
