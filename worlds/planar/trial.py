"""The planar testbed's trial: its built world as the loop sees it (:class:`PlanarWorld`),
built by :func:`build_planar_trial` and run by :func:`run_trial` (paper §6)."""

from __future__ import annotations

import time

import numpy as np

from controllers.base import Contacts, Controller
from worlds.params import TaskParams, WorldParams
from worlds.planar.arm import PlanarArm
from worlds.planar.clutter import Layout
from worlds.planar.scene import Scene
from worlds.planar.taxels import TaxelSkin
from worlds.record import BodyForces, TrialRecord
from worlds.trial import BuiltTrial, TickProbe, run_built

__all__ = ["run_trial", "build_planar_trial", "PlanarWorld"]


class PlanarWorld:
    """The planar testbed as the loop sees it: the scene, the skin and the arm's frames."""

    d = 2
    measures_truth = False

    def __init__(self, scene: Scene, skin: TaxelSkin, arm: PlanarArm) -> None:
        self.scene, self.skin, self.arm = scene, skin, arm
        self.taxel_s = skin.s

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.scene.state()

    def sense(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, Contacts]:
        P, U = self.arm.link_frames(q)  # once a tick: the hand and the skin's frames
        reading, contacts = self.skin.measure_at(P, U, *self.scene.contact_forces())
        return P[-1], reading, contacts

    def truth(self) -> BodyForces:
        return BodyForces.empty()

    def step(self, q_eq: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        return self.scene.step(q_eq, n)

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.hypot(*(a - b)))


def build_planar_trial(world: WorldParams, arm: PlanarArm, layout: Layout,
                       q_start: np.ndarray | None = None) -> BuiltTrial:
    """The skin, and the scene built from ``layout`` with the arm at rest at ``q_start``
    (None: ``world.arm.q0``)."""
    skin = TaxelSkin.build(arm, world.taxel_spacing, world.noise_threshold)
    scene = Scene.build(world, arm, layout)
    q_eq = (world.arm.q0 if q_start is None else np.asarray(q_start, dtype=float)).copy()
    scene.reset_arm(q_eq)
    return BuiltTrial(PlanarWorld(scene, skin, arm), scene, q_eq, arm.fk(q_eq),
                      np.asarray(layout.goal, dtype=float))


def run_trial(
    world: WorldParams,
    task: TaskParams,
    layout: Layout,
    controller: Controller,
    *,
    arm: PlanarArm | None = None,
    log: bool = False,
    q_start: np.ndarray | None = None,
    probe: TickProbe | None = None,
) -> TrialRecord:
    """Run one trial in this process's PyBullet client and return its record.

    Args:
        world, task: validated parameters (see :mod:`worlds.params`).
        layout: obstacles and goal (see :func:`worlds.planar.clutter.make_layout`).
        controller: any :class:`controllers.base.Controller`; it is reset first.
        arm: the arm model, when the caller already built it from ``world.arm``.
        log: keep a per-tick :class:`worlds.record.StepLog` in the record.
        q_start: start pose (m,) [rad]; None: ``world.arm.q0``.
        probe: called at every tick before the command is applied, with the scene
            (:data:`worlds.trial.TickProbe`).
    """
    wall0 = time.perf_counter()
    arm = world.arm.build() if arm is None else arm
    built = build_planar_trial(world, arm, layout, q_start)
    return run_built(built, world, task, controller, log=log, probe=probe, wall0=wall0)
