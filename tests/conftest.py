"""Shared fixtures: the paper's arm and default parameters."""

from __future__ import annotations

import inspect
import os
import re

# Single-threaded BLAS, as in campaign workers (see campaign/__init__.py); set before numpy.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from controllers.base import Contacts
from controllers.registry import compile_kernels
from worlds.params import TaskParams, WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.params import paper_arm

#: The controller configs (``controller=<name>``).
CONTROLLER_CONF = Path(__file__).resolve().parents[1] / "conf" / "controller"


def controller_node(name: str | Path) -> Any:
    """conf/controller/<name>.yaml (or the controller config at a path, in a
    ``<dir>/controller/`` folder) composed as a campaign composes it, over its schema
    (``<kind>_schema``: every parameter with its default), in the default campaign config;
    the ``controller`` node, unresolved."""
    from hydra import compose, initialize_config_module

    from campaign.config import register_configs

    path = name if isinstance(name, Path) else CONTROLLER_CONF / f"{name}.yaml"
    assert path.parent.name == "controller", path
    overrides = [f"controller={path.stem}"]
    if path.parent.resolve() != CONTROLLER_CONF:
        overrides.append(f"hydra.searchpath=[file://{path.parent.parent.resolve()}]")
    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        return compose("config", overrides=overrides).controller


def controller_conf(name: str | Path, world: WorldParams | None = None) -> dict[str, Any]:
    """:func:`controller_node` resolved: its interpolations (the arm's gains,
    ``${world.arm.Kp}``) taken from ``world`` (default: the composed one, whose arm is
    ``WorldParams()``'s), as a plain dict."""
    node = controller_node(name)
    root = node._get_root()
    if world is not None:
        root.world = OmegaConf.structured(world)
    resolved = OmegaConf.to_container(node, resolve=True)
    assert isinstance(resolved, dict)
    return resolved


def attribute_docs(cls: type) -> dict[str, str]:
    """The ``Attributes:`` section of a dataclass's docstring: field name -> its entry
    (continuation lines joined)."""
    doc = inspect.getdoc(cls) or ""
    section = doc.split("Attributes:", 1)[1] if "Attributes:" in doc else ""
    entries: dict[str, str] = {}
    name = None
    for line in section.splitlines():
        head = re.match(r"    (\w+): (.*)", line)
        if head:
            name = head.group(1)
            entries[name] = head.group(2)
        elif line.startswith("        ") and name:
            entries[name] += " " + line.strip()
        elif line.strip() and not line.startswith(" "):
            break  # the section's end: a paragraph at the docstring's own indentation
        else:
            name = None if not line.strip() else name
    return entries


def controller_yaml(name: str) -> dict[str, Any]:
    """conf/controller/<name>.yaml as written (no composition, no interpolation)."""
    doc = yaml.safe_load((CONTROLLER_CONF / f"{name}.yaml").read_text())
    assert isinstance(doc, dict)
    return doc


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
