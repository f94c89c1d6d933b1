"""Shared fixtures: the paper's arm and default parameters."""

from __future__ import annotations

import os

# Single-threaded BLAS, as in campaign workers (see campaign/__init__.py); set before numpy.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import pytest

from worlds.arm import PlanarArm, paper_arm
from worlds.params import TaskParams, WorldParams


@pytest.fixture
def arm() -> PlanarArm:
    return paper_arm()


@pytest.fixture
def world() -> WorldParams:
    return WorldParams()


@pytest.fixture
def task() -> TaskParams:
    return TaskParams()


def random_q(rng: np.random.Generator, arm: PlanarArm) -> np.ndarray:
    """A configuration drawn uniformly inside the joint limits, shape (m,) [rad]."""
    return rng.uniform(arm.q_min, arm.q_max)
