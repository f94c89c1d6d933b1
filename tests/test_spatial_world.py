"""The 3-D world of a spatial arm, checked by asking the simulator: the clutter is there
(shape counts and rays), leaves bend as their springs say (a closed-form balance), the skin
reads what presses on it, and a trial is reproducible bit for bit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from spatial_helpers import composed_world
from test_spatial_arm import darci_params

from clutterbench.errors import SceneError
from controllers.base import Command, Controller, Observation
from worlds.params import TaskParams, WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.layout import SpaceLayout, arm_segments
from worlds.spatial.params import SpaceParams
from worlds.spatial.scene import SpatialScene
from worlds.spatial.skin import Skin3D
from worlds.spatial.spaces import make_space_layout
from worlds.spatial.trial import run_spatial_trial


@pytest.fixture(scope="module")
def world() -> WorldParams:
    return WorldParams(arm=darci_params())


@pytest.fixture(scope="module")
def arm(world) -> SpatialArm:
    return world.validate()


class TowardGoal(Controller):
    """A damped least-squares step toward the goal (the test's own, independent of the
    project's controllers)."""

    def step(self, obs: Observation) -> Command:
        dx = obs.goal - obs.x_ee
        n = np.linalg.norm(dx)
        if n > 0.05 * self.dt:
            dx *= 0.05 * self.dt / n
        J = self.arm.jacobian_ee(obs.q)
        dq = J.T @ np.linalg.solve(J @ J.T + 0.0025 * np.eye(3), dx)
        return Command(dq_eq=np.clip(obs.q_eq + dq, self.arm.q_min, self.arm.q_max) - obs.q_eq)


def test_layouts_are_seeded_inside_their_region_and_clear(world, arm):
    sp = world.space
    a = make_space_layout(sp, arm, 7)
    b = make_space_layout(sp, arm, 7)
    c = make_space_layout(sp, arm, 8)
    assert all(np.array_equal(getattr(a, f.name), getattr(b, f.name))
               for f in dataclasses.fields(SpaceLayout))
    assert not np.array_equal(a.goal, c.goal)
    centres = np.vstack([a.trunks, a.anchors])
    assert len(a.trunks) == sp.n_trunks and len(a.anchors) == sp.n_leaves
    assert np.all((centres[:, 0] >= sp.region_x[0]) & (centres[:, 0] <= sp.region_x[1]))
    assert np.all((centres[:, 1] >= sp.region_y[0]) & (centres[:, 1] <= sp.region_y[1]))
    d = np.linalg.norm(centres[:, None] - centres[None], axis=-1) + np.eye(len(centres))
    assert d.min() >= sp.spacing
    base = np.asarray(arm.params.base_xyz)
    r = np.hypot(*(a.goal[:2] - base[:2]))
    assert sp.goal_r[0] <= r <= sp.goal_r[1]
    assert sp.goal_z[0] <= a.goal[2] - sp.ground_z <= sp.goal_z[1]
    # No trunk touches the arm in its start pose.
    s0, s1 = arm_segments(arm, arm.params.q0)
    for x, y in a.trunks:
        pts = s0[:, None] + np.linspace(0, 1, 50)[None, :, None] * (s1 - s0)[:, None]
        low = pts[..., 2] <= sp.ground_z + sp.trunk_height
        gap = np.hypot(pts[..., 0] - x, pts[..., 1] - y)[low]
        assert gap.size == 0 or gap.min() > sp.trunk_radius + arm.radius


def test_the_simulator_holds_every_trunk_and_leaf(world, arm):
    lay = make_space_layout(world.space, arm, 3)
    scene = SpatialScene.build_world(world, arm, lay)
    n_bodies = p.getNumBodies(physicsClientId=scene.cid)
    assert n_bodies == 1 + 1 + world.space.n_trunks + 1  # arm, ground, trunks, leaves
    assert p.getNumJoints(scene.leaf_ids[0], physicsClientId=scene.cid) == 2 * world.space.n_leaves
    # A layout naming one more trunk than was built is caught by the rays and counts.
    extra = dataclasses.replace(lay, trunks=np.vstack([lay.trunks, [[0.5, 0.25]]]))
    with pytest.raises(SceneError, match="trunk"):
        scene.check_built(extra, world.space)
    # A leaf moved away from where the layout says is caught by its ray.
    moved = dataclasses.replace(lay, anchors=lay.anchors + [0.0, 0.3])
    with pytest.raises(SceneError, match="ray"):
        scene.check_built(moved, world.space)


def test_a_pushed_leaf_bends_to_its_springs_balance(world, arm):
    """A horizontal force F at the leaf's centre, along y, tips it about x until
    k θ = F s cos θ + m g s sin θ (a spring-held inverted pendulum)."""
    space = dataclasses.replace(world.space, n_trunks=0, n_leaves=1, leaf_damping=0.05)
    w = dataclasses.replace(world, space=space)
    stem = 0.2
    lay = SpaceLayout(trunks=np.zeros((0, 2)), anchors=np.array([[0.6, 0.2]]),
                      stems=np.array([stem]), yaw=np.zeros(1), goal=np.zeros(3))
    scene = SpatialScene.build_world(w, arm, lay)
    scene.reset_arm(arm.params.q0)
    F, k, m, g = 0.3, space.leaf_stiffness, space.leaf_mass, arm.params.gravity
    for _ in range(4000):
        pos = p.getLinkState(scene.leaf_ids[0], 1, physicsClientId=scene.cid)[0]
        p.applyExternalForce(scene.leaf_ids[0], 1, [0.0, F, 0.0], pos, p.WORLD_FRAME,
                             physicsClientId=scene.cid)
        scene.step(arm.params.q0, 1)
    theta = -scene.leaf_angles()[0, 0]  # +y pushes the top toward +y: a turn about −x
    from scipy.optimize import brentq
    want = brentq(lambda th: k * th - F * stem * np.cos(th) - m * g * stem * np.sin(th),
                  0.0, 1.5)
    assert theta > 0.05 and theta == pytest.approx(want, rel=2e-3)


def test_skin_reads_the_normal_part_at_the_nearest_taxel(arm):
    skin = Skin3D.build(arm, spacing=0.01, noise_threshold=0.5)
    pos, rot = arm.link_frames(arm.params.q0)
    wpos, wnormal = skin.frames(pos, rot)
    forearm = np.flatnonzero(skin.link == 4)
    t = forearm[len(forearm) // 3]
    n = wnormal[t]
    tangent = np.cross(n, rot[4] @ (arm.segments[4] / np.linalg.norm(arm.segments[4])))
    point = wpos[t] + 0.002 * tangent  # 2 mm off the taxel: still its nearest
    force = -4.0 * n + 1.5 * tangent   # presses 4 N in, 1.5 N of friction
    reading, contacts = skin.measure_at(pos, rot, np.array([4]), point[None], force[None])
    assert reading[t] == pytest.approx(4.0, abs=1e-9)
    assert np.count_nonzero(reading) == 1
    assert contacts.link.tolist() == [4] and contacts.force == pytest.approx([4.0])
    np.testing.assert_allclose(contacts.normal[0], n, atol=1e-12)
    # The nearest taxel found equals the brute-force nearest among the link's taxels.
    rng = np.random.default_rng(0)
    for _ in range(200):
        j = int(rng.choice([2, 4, 6]))
        mine = np.flatnonzero(skin.link == j)
        q = wpos[rng.choice(mine)] + rng.normal(0, 0.004, 3)
        got = skin.nearest(pos, rot, np.array([j]), q[None])[0]
        best = mine[np.argmin(np.linalg.norm(wpos[mine] - q, axis=1))]
        assert np.linalg.norm(wpos[got] - q) <= np.linalg.norm(wpos[best] - q) + 1e-3
    # A pull (outward) reads nothing; a push under the noise threshold is not reported.
    reading, contacts = skin.measure_at(pos, rot, np.array([4]), point[None], (3.0 * n)[None])
    assert reading.max() == 0 and len(contacts) == 0
    reading, contacts = skin.measure_at(pos, rot, np.array([4]), point[None], (-0.4 * n)[None])
    assert reading[t] == pytest.approx(0.4) and len(contacts) == 0


def test_skin_covers_every_link_with_length(arm):
    skin = Skin3D.build(arm, spacing=0.01)
    around = max(4, round(2 * np.pi * arm.radius / 0.01))
    for j, seg in enumerate(arm.segments):
        L = np.linalg.norm(seg)
        want = 0 if L < 1e-9 else (int(np.floor(L / 0.01 + 1e-9)) + 1) * around
        want += 1 if j == arm.m - 1 else 0  # the tip taxel
        assert np.count_nonzero(skin.link == j) == want, j


def test_spatial_trial_is_bit_for_bit_reproducible_and_skin_meets_ground_truth(world, arm):
    task = TaskParams(timeout=6.0, success_radius=0.04, f_threshold=5.0, max_force=100.0)
    lay = make_space_layout(world.space, arm, 1)
    a = run_spatial_trial(world, task, lay, TowardGoal(arm, 5.0, world.control_dt), arm=arm)
    b = run_spatial_trial(world, task, lay, TowardGoal(arm, 5.0, world.control_dt), arm=arm)
    assert (a.outcome, a.duration, a.n_steps, a.path_length) == (
        b.outcome, b.duration, b.n_steps, b.path_length)
    np.testing.assert_array_equal(a.force_samples, b.force_samples)
    assert a.force_samples.size > 0, "this layout's reach is meant to touch the clutter"
    # The skin's largest taxel reading cannot exceed the largest resultant on one body by
    # more than that body's friction share; both see the same contact.
    assert 0.5 * a.max_force_truth <= a.max_force <= 1.5 * a.max_force_truth


def test_bad_space_values_are_refused_naming_the_key(world):
    from clutterbench.errors import ConfigError
    bad = dataclasses.replace(world, space=SpaceParams(goal_z=[0.3, 0.1]))
    with pytest.raises(ConfigError, match="world.space.goal_z"):
        bad.validate()
    far = dataclasses.replace(world, space=SpaceParams(goal_r=[0.5, 2.0]))
    with pytest.raises(ConfigError, match="outside the arm's reach"):
        far.validate()


#: Every shipped 3-D world: the presets and each space option under the 7-DoF arm.
_SPACE_OPTIONS = sorted((Path(__file__).resolve().parents[1] / "conf" / "space").glob("*.yaml"))
_SHIPPED_SPACES = [["+preset=foliage"], ["+preset=post"], ["+preset=multicontact"],
                   ["arm=darci"]] + [["arm=darci", f"space={p.stem}"] for p in _SPACE_OPTIONS]


@pytest.mark.parametrize("overrides", _SHIPPED_SPACES, ids=" ".join)
def test_shipped_3d_worlds_pass_the_packing_bound(overrides):
    world = composed_world(*overrides)
    world.validate()
    if world.space.kind == "foliage":
        assert world.space.n_trunks + world.space.n_leaves <= world.space.packing_capacity()


def test_the_packing_bound_is_the_disc_area_over_the_grown_region():
    space = SpaceParams()  # 0.6 x 1.05 m, 6 cm apart
    assert space.packing_capacity() == int(0.66 * 1.11 / (np.pi * 0.03 ** 2))  # 259
    # A hexagonal packing that fits (rows 6 cm apart in x, 6·√3/2 cm in y) stays under it.
    rows = int(1.05 / (0.06 * np.sqrt(3) / 2)) + 1
    assert rows * (int(0.6 / 0.06) + 1) <= space.packing_capacity()


@pytest.mark.parametrize("overrides", [["+preset=foliage"], ["arm=darci", "space=foliage"]],
                         ids=" ".join)
def test_more_trunks_than_fit_are_refused_before_any_trial(overrides):
    from clutterbench.errors import ConfigError

    world = composed_world(*overrides, "world.space.n_trunks=10000")
    with pytest.raises(ConfigError) as err:
        world.validate()
    assert err.value.key == "world.space.n_trunks"
    bound = world.space.packing_capacity()
    assert f"at most {bound} centres" in str(err.value) and bound < 10000


def test_more_trunks_than_fit_exit_2_naming_the_key_and_the_bound(tmp_path):
    from campaign_helpers import run_app

    store = tmp_path / "ds"
    res = run_app(store, "arm=darci", "space=foliage", "world.space.n_trunks=10000",
                  "campaign.progress=false", check=False)
    assert res.returncode == 2, res.stderr
    assert "world.space.n_trunks=10000" in res.stderr and "at most 259 centres" in res.stderr
    assert "max_placement_draws" not in res.stderr
    assert not store.exists()


def test_a_leaf_size_of_the_wrong_shape_says_what_leaf_size_holds(world):
    from clutterbench.errors import ConfigError

    bad = dataclasses.replace(world, space=SpaceParams(leaf_size=[0.1, 0.05]))
    with pytest.raises(ConfigError) as err:
        bad.validate()
    assert err.value.key == "world.space.leaf_size"
    assert "needs shape [3]" in str(err.value) and "[length, width, thickness]" in str(err.value)
    assert "joint" not in str(err.value)
