"""The 7-DoF spatial arm (conf/arm/darci.yaml) and random observations on it, for the
controllers' d = 3 tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from controllers.base import Contacts, Observation
from worlds.params import WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.params import SpatialArmParams

ROOT = Path(__file__).resolve().parents[1]


def darci_params() -> SpatialArmParams:
    """conf/arm/darci.yaml as its schema reads it (as tests/test_spatial_arm.py does)."""
    doc = yaml.safe_load((ROOT / "conf" / "arm" / "darci.yaml").read_text())
    doc.pop("defaults")  # Hydra's: the schema it is composed under
    return SpatialArmParams(**doc)


def darci() -> SpatialArm:
    return SpatialArm(darci_params())


def start_pose(arm: SpatialArm) -> np.ndarray:
    """The arm's configured start pose q0, (m,) [rad]."""
    return np.deg2rad(np.asarray(arm.params.q0_deg, dtype=float))


def surface_contacts(rng: np.random.Generator, arm: SpatialArm, q: np.ndarray, n: int,
                     f_lo: float, f_hi: float) -> Contacts:
    """n taxels on the arm's capsules: a random link with a body, a point along its axis,
    pushed out by the radius along a random normal perpendicular to the axis; forces
    uniform in [f_lo, f_hi] N."""
    pos, rot = arm.link_frames(q)
    bodies = np.flatnonzero(np.linalg.norm(arm.segments, axis=1) > 1e-9)
    link = rng.choice(bodies, n)
    point, normal = np.empty((n, 3)), np.empty((n, 3))
    for i, j in enumerate(link):
        axis = rot[j] @ arm.segments[j]
        a = axis / np.linalg.norm(axis)
        v = rng.normal(size=3)
        v -= (v @ a) * a
        v /= np.linalg.norm(v)
        normal[i] = v
        point[i] = pos[j] + rng.uniform(0.1, 0.9) * axis + arm.radius * v
    return Contacts(link.astype(int), point, normal, rng.uniform(f_lo, f_hi, n))


def random_observation(rng: np.random.Generator, arm: SpatialArm, n: int,
                       f_hi: float = 12.0, qdot_scale: float = 0.02) -> Observation:
    """q near the start pose, small q̇ and q_eq offsets, a goal 5-15 cm away, n taxels pressed
    with 0.5-f_hi N."""
    q = np.clip(start_pose(arm) + rng.normal(0.0, 0.2, arm.m), arm.q_min + 0.1,
                arm.q_max - 0.1)
    x_ee = arm.fk(q)
    step = rng.normal(size=3)
    goal = x_ee + rng.uniform(0.05, 0.15) * step / np.linalg.norm(step)
    return Observation(t=0.0, q=q, qdot=rng.normal(0.0, qdot_scale, arm.m),
                       q_eq=q + rng.normal(0.0, 0.01, arm.m), x_ee=x_ee, goal=goal,
                       contacts=surface_contacts(rng, arm, q, n, 0.5, f_hi))


def part_point(arm: SpatialArm, q: np.ndarray, spec: list) -> tuple[np.ndarray, int]:
    """Where a post's spec ``[link or part, along, ...]`` puts its point on the arm in pose
    ``q``: the point at fraction ``along`` of the part's length along its links' axes (of
    the link's, for a link number), and the link it lies on. A second reading of
    world.arm.parts, walked on the model's frames, for the posts' tests."""
    pos, rot = arm.link_frames(q)
    named = spec[0]
    if isinstance(named, str):
        value = arm.params.parts[named]
        links = [value] if isinstance(value, int) else list(value)
    else:
        links = [int(named)]
    axes = [(j, rot[j] @ arm.segments[j]) for j in links]
    axes = [(j, a) for j, a in axes if np.linalg.norm(a) > 1e-9]
    left = float(spec[1]) * sum(float(np.linalg.norm(a)) for _, a in axes)
    for j, a in axes:
        length = float(np.linalg.norm(a))
        if left <= length + 1e-12 or j == axes[-1][0]:
            return pos[j] + min(left / length, 1.0) * a, j
        left -= length
    raise AssertionError("unreachable")


def horizontal_heading(arm: SpatialArm, q: np.ndarray, link: int) -> np.ndarray:
    """The unit x–y direction that gives a post beside ``link`` its left and ahead: the
    link's own, or, when it stands within 30° of vertical, that of the nearest link before
    it that does not (the posts' rule, read again from the model's frames), (2,)."""
    _, rot = arm.link_frames(q)
    for j in range(link, -1, -1):
        a = rot[j] @ arm.segments[j]
        if np.linalg.norm(a) > 1e-9 and np.hypot(*a[:2]) >= 0.5 * np.linalg.norm(a):
            return a[:2] / np.hypot(*a[:2])
    raise AssertionError(f"no link up to {link} has a heading")


def composed_world(*overrides: str) -> WorldParams:
    """The world a campaign command composes from ``overrides`` (Hydra, as the app does)."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    from campaign.config import register_configs

    register_configs()
    with initialize_config_module(config_module="conf", version_base="1.3"):
        cfg = compose("config", overrides=list(overrides))
    world = OmegaConf.to_object(cfg.world)
    assert isinstance(world, WorldParams)
    return world
