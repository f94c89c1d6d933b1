"""A spatial arm's trial: one reach through 3-D clutter (§7.3 in simulation).

The loop is every kind's (:func:`worlds.trial.run_loop`), here on a spatial world: the 3-D
scene, skin and arm frames (:class:`SpatialWorld`). Beside the skin it keeps the
simulator's own contact forces as ground truth: the largest resultant force any one body
(trunk, leaf, post, ground) exerts on the arm (:attr:`TrialRecord.max_force_truth`), and at
every tick each body's resultant (:attr:`TrialRecord.truth`): what a force–torque sensor
under that body would read, as the paper's §8 posts measured.
"""

from __future__ import annotations

import time

import numpy as np

from controllers.base import Contacts, Controller
from worlds.params import TaskParams, WorldParams
from worlds.record import BodyForces, TrialRecord
from worlds.spatial.arm import SpatialArm
from worlds.spatial.layout import SpaceLayout
from worlds.spatial.scene import SpatialScene
from worlds.spatial.skin import Skin3D
from worlds.trial import BuiltTrial, TickProbe, run_built

__all__ = ["run_spatial_trial", "build_spatial_trial", "truth_forces", "SpatialWorld"]


def truth_forces(force: np.ndarray, bodies: list[tuple[int, int]]
                 ) -> tuple[list[tuple[int, int]], np.ndarray]:
    """The bodies in contact and the magnitude of the resultant force each exerts on the
    arm, (b,) [N]: what a force–torque sensor under that body would read (normal and
    friction parts), in the order the bodies first appear.

    Args:
        force: each contact's force on the arm, (n, 3) [N]; bodies: each contact's body
            (:meth:`worlds.spatial.scene.SpatialScene.contacts`).
    """
    per: dict[tuple[int, int], np.ndarray] = {}
    for f, key in zip(force, bodies, strict=True):
        per[key] = per.get(key, 0.0) + f
    return list(per), np.array([np.linalg.norm(v) for v in per.values()])


class SpatialWorld:
    """A spatial arm's built world as the trial loop sees it (:class:`worlds.trial.TrialWorld`)."""

    d = 3
    measures_truth = True

    def __init__(self, scene: SpatialScene, skin: Skin3D, arm: SpatialArm) -> None:
        self.scene, self.skin, self.arm = scene, skin, arm
        self.taxel_s = skin.s
        # The last tick's contact forces and bodies: the ground truth reads what the skin
        # read, without asking the simulator again.
        self._force: np.ndarray = np.zeros((0, 3))
        self._bodies: list[tuple[int, int]] = []
        self._taxel: np.ndarray = np.zeros(0, dtype=int)  # each contact's taxel
        self._reading: np.ndarray = np.zeros(len(skin))

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.scene.state()

    def sense(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, Contacts]:
        pos, rot = self.arm.link_frames(q)
        link, point, self._force, self._bodies = self.scene.contacts()
        self._taxel = (self.skin.nearest(pos, rot, link, point) if len(link)
                       else np.zeros(0, dtype=int))
        reading, contacts = self.skin.measure_at(pos, rot, link, point, self._force,
                                                 idx=self._taxel)
        self._reading = reading
        return pos[-1] + rot[-1] @ self.arm.tip, reading, contacts

    def truth(self) -> BodyForces:
        bodies, forces = truth_forces(self._force, self._bodies)
        taxels = np.zeros(len(bodies), dtype=np.int32)
        top = np.zeros(len(bodies))
        on = self._reading > self.skin.noise_threshold
        for i, b in enumerate(bodies):
            # The taxels this body's contacts pressed, and what the skin read there.
            mine = np.unique(self._taxel[[k for k, c in enumerate(self._bodies) if c == b]])
            mine = mine[on[mine]]
            taxels[i] = mine.size
            top[i] = self._reading[mine].max() if mine.size else 0.0
        return BodyForces([self.scene.body_label(b) for b in bodies], forces, taxels, top)

    def step(self, q_eq: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        return self.scene.step(q_eq, n)

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(a - b))


def build_spatial_trial(world: WorldParams, arm: SpatialArm, layout: SpaceLayout
                        ) -> BuiltTrial:
    """The skin, and the 3-D scene built from ``layout`` with the arm at rest at the
    layout's start pose (None: the arm's ``q0``)."""
    skin = Skin3D.build(arm, world.taxel_spacing, world.noise_threshold)
    scene = SpatialScene.build_world(world, arm, layout)
    q_eq = (arm.params.q0 if layout.q_start is None else layout.q_start).copy()
    scene.reset_arm(q_eq)
    return BuiltTrial(SpatialWorld(scene, skin, arm), scene, q_eq, arm.fk(q_eq),
                      np.asarray(layout.goal, dtype=float))


def run_spatial_trial(world: WorldParams, task: TaskParams, layout: SpaceLayout,
                      controller: Controller, *, arm: SpatialArm | None = None,
                      log: bool = False, probe: TickProbe | None = None) -> TrialRecord:
    """Run one spatial trial in this process's PyBullet client and return its record.

    Args:
        world, task: validated parameters (``world.arm`` a spatial arm).
        layout: trunks, leaves or posts, start pose and goal
            (:func:`worlds.spatial.spaces.make_space_layout`).
        controller: any :class:`controllers.base.Controller` for a 3-D arm; reset first.
        arm: the arm model, when the caller already built it.
        log: keep a per-tick :class:`worlds.record.StepLog` in the record.
        probe: called at every tick before the command is applied, with the scene
            (:data:`worlds.trial.TickProbe`); it must leave the scene as it found it.
    """
    wall0 = time.perf_counter()
    arm = world.validate() if arm is None else arm
    built = build_spatial_trial(world, arm, layout)
    return run_built(built, world, task, controller, log=log, probe=probe, wall0=wall0)
