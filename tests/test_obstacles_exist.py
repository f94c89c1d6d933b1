"""Every obstacle of a layout exists in the simulator, by the simulator's own account.

PyBullet keeps only the first 16 child shapes of a compound and drops the rest without a
word; until testbed revision 2 every fixed layout ran among 16 obstacles. These tests ask
the simulator (rays, contacts, shape counts), never the layout.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

import worlds.planar.scene as scene_module
from clutterbench.errors import SceneError
from worlds.params import WorldParams
from worlds.planar.clutter import Layout, make_layout
from worlds.planar.scene import MAX_COMPOUND_SHAPES, Scene, compound_groups, obstacle_shape_count


def _ray_hits(sc: Scene, centers: np.ndarray) -> np.ndarray:
    """For each centre, whether a vertical ray through it hits an obstacle body there."""
    starts = [[float(x), float(y), 1.0] for x, y in centers]
    ends = [[float(x), float(y), -1.0] for x, y in centers]
    hits = p.rayTestBatch(starts, ends, physicsClientId=sc.cid)
    out = np.zeros(len(centers), dtype=bool)
    for i, (h, c) in enumerate(zip(hits, centers, strict=True)):
        body, pos = h[0], np.array(h[3][:2])
        # The ray meets the capsule's top cap straight above its axis.
        out[i] = body in sc.obstacle_ids and np.hypot(*(pos - c)) < 1e-6
    return out


@pytest.mark.parametrize(
    ("n", "movable"),
    [(16, False), (17, False), (20, False), (80, False), (150, False),
     (17, True), (20, True), (80, True)],
)
def test_ray_through_every_centre_hits_an_obstacle(arm, n, movable):
    world = WorldParams(n_objects=n, movable=movable)
    layout = make_layout(world, arm, seed=7)
    sc = Scene.build(world, arm, layout)
    hits = _ray_hits(sc, layout.centers)
    assert hits.all(), f"missing obstacles at indices {np.flatnonzero(~hits).tolist()}"
    assert obstacle_shape_count(sc.cid, sc.obstacle_ids) == n
    # And nothing where there is no obstacle: a ray 5 cm beside the first is empty unless
    # another obstacle happens to be there.
    off = layout.centers[:1] + np.array([[0.0, 0.05]])
    if np.min(np.hypot(*(layout.centers - off).T)) > 2 * layout.radius:
        assert not _ray_hits(sc, off).any()


def test_probe_pushed_against_obstacle_past_sixteen_meets_it(arm):
    world = WorldParams(n_objects=80)
    layout = make_layout(world, arm, seed=3)
    sc = Scene.build(world, arm, layout)
    # An obstacle far in compound order from the first 16 (its index and its group both ≥ 16th).
    target = int(compound_groups(layout.centers)[-1][-1])
    c = layout.centers[target]
    r_probe = 0.004
    # Approach from the side with the most room, so only the target can stop the probe.
    others = np.delete(layout.centers, target, axis=0)
    dirs = [np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 16, False)]
    room = [np.min(np.hypot(*(others - (c + 0.03 * d)).T)) for d in dirs]
    d = dirs[int(np.argmax(room))]
    start = c + d * (layout.radius + r_probe + 0.01)
    shape = p.createCollisionShape(p.GEOM_SPHERE, radius=r_probe, physicsClientId=sc.cid)
    probe = p.createMultiBody(baseMass=0.05, baseCollisionShapeIndex=shape,
                              basePosition=[*start, 0.0], physicsClientId=sc.cid)
    p.changeDynamics(probe, -1, linearDamping=0.0, lateralFriction=0.0,
                     contactStiffness=world.contact_stiffness,
                     contactDamping=world.contact_damping, physicsClientId=sc.cid)
    touched = False
    closest = np.inf
    for _ in range(400):  # 0.4 s pushed towards the centre with a constant 0.5 N
        pos3 = p.getBasePositionAndOrientation(probe, physicsClientId=sc.cid)[0]
        p.applyExternalForce(probe, -1, [*(-0.5 * d), 0.0], pos3, p.WORLD_FRAME,
                             physicsClientId=sc.cid)
        p.stepSimulation(physicsClientId=sc.cid)
        pos = np.array(p.getBasePositionAndOrientation(probe, physicsClientId=sc.cid)[0][:2])
        closest = min(closest, float(np.hypot(*(pos - c))))
        for pt in p.getContactPoints(bodyA=probe, physicsClientId=sc.cid):
            touched |= pt[2] in sc.obstacle_ids and pt[9] > 0
    assert touched
    # Stopped at the surface (a little penetration of the compliant contact), not through.
    assert closest > layout.radius + r_probe - 2e-3


def test_build_refuses_a_scene_that_dropped_obstacles(arm, monkeypatch):
    """The old one-compound build is caught by the shape count."""

    def one_compound(cid, centers, radius):
        n = len(centers)
        shape = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_CAPSULE] * n, radii=[radius] * n, lengths=[0.2] * n,
            collisionFramePositions=[[float(x), float(y), 0.0] for x, y in centers],
            physicsClientId=cid)
        return [p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                  physicsClientId=cid)]

    monkeypatch.setattr(scene_module, "_build_fixed", one_compound)
    world = WorldParams(n_objects=20)
    layout = make_layout(world, arm, seed=1)
    with pytest.raises(SceneError, match="holds 16 obstacle shapes, the layout has 20"):
        Scene.build(world, arm, layout)
    # Within PyBullet's limit the same build is accepted.
    small = Layout(layout.centers[:MAX_COMPOUND_SHAPES], layout.radius, layout.goal)
    sc = Scene.build(world, arm, small)
    assert obstacle_shape_count(sc.cid, sc.obstacle_ids) == MAX_COMPOUND_SHAPES


def test_compound_groups_cover_every_index_once():
    rng = np.random.default_rng(0)
    for n in (0, 1, 16, 17, 80, 150):
        groups = compound_groups(rng.uniform(0, 1, (n, 2)))
        flat = np.concatenate(groups) if groups else np.zeros(0, int)
        assert sorted(flat.tolist()) == list(range(n))
        assert all(len(g) <= MAX_COMPOUND_SHAPES for g in groups)
        assert len(groups) == -(-n // MAX_COMPOUND_SHAPES)
