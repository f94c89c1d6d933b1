"""An arm's named parts (world.arm.parts) and the posts that name them: a part is checked
against the arm, a post naming it is the same trial as one naming its link (DARCI), a part
of several links puts a post at a fraction of their joint length, and every bad value is
refused before any work, naming it."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from campaign_helpers import run_app
from spatial_helpers import composed_world, darci_params

from campaign.identity import canonical_json
from clutterbench.errors import ConfigError
from worlds.params import WorldParams
from worlds.spatial.params import SpaceParams
from worlds.spatial.parts import resolve_posts
from worlds.spatial.spaces import make_space_layout


def _darci_world(posts, **arm) -> WorldParams:
    return WorldParams(arm=dataclasses.replace(darci_params(), **arm),
                       space=SpaceParams(name="t", kind="posts", posts=posts,
                                         start_jitter_deg=2.0, post_jitter=0.02))


def test_a_post_naming_darcis_forearm_is_the_trial_naming_its_link_4():
    by_name = _darci_world([["forearm", 0.6, 1, 0.02, 0.0], ["hand", 1.0, -1, 0.0, 0.0]])
    by_number = _darci_world([[4, 0.6, 1, 0.02, 0.0], [6, 1.0, -1, 0.0, 0.0]])
    assert canonical_json(by_name.identity()) == canonical_json(by_number.identity())
    assert by_name.identity()["space"]["posts"] == [[4, 0.6, 1, 0.02, 0.0],
                                                    [6, 1.0, -1, 0.0, 0.0]]
    assert "parts" not in by_name.identity()["arm"]  # the link numbers hold it
    arm = by_name.validate()
    a, b = (make_space_layout(w.space, arm, 7) for w in (by_name, by_number))
    assert np.array_equal(a.posts, b.posts) and np.array_equal(a.q_start, b.q_start)
    assert np.array_equal(a.post_heights, b.post_heights)


def test_a_stored_world_names_links_only_and_rebuilds_to_its_key():
    world = composed_world("+preset=multicontact", "arm=iiwa", "space=multicontact_1")
    world.validate()
    ident = world.identity()
    assert all(isinstance(post[0], int) for post in ident["space"]["posts"])
    again = WorldParams.from_identity(json.loads(canonical_json(ident)))
    assert again.arm.parts == {}
    assert canonical_json(again.identity()) == canonical_json(ident)


def test_a_part_of_two_links_puts_along_on_their_joint_length():
    """The iiwa's forearm is links 3 and 4 (the elbow to the wrist): 0.6 of it lies on
    link 4, as far past link 3's end as 0.6 of the sum less link 3's length."""
    arm = composed_world("+preset=post", "arm=iiwa").validate()
    lengths = np.linalg.norm(arm.segments, axis=1)
    [[link, along, *rest]] = resolve_posts([["forearm", 0.6, -1, 0.02, 0.0]],
                                           arm.params.parts, lengths, "iiwa")
    assert (link, rest) == (4, [-1, 0.02, 0.0])
    assert along * lengths[4] == pytest.approx(0.6 * (lengths[3] + lengths[4]) - lengths[3])
    [[link, along, *_]] = resolve_posts([["forearm", 0.2, 1, 0.0, 0.0]], arm.params.parts,
                                        lengths, "iiwa")
    assert link == 3 and along == pytest.approx(0.2 * (lengths[3] + lengths[4]) / lengths[3])


def test_a_part_the_arm_does_not_declare_is_refused_naming_it_and_the_declared_ones():
    with pytest.raises(ConfigError) as err:
        _darci_world([["elbow", 0.5, 1, 0.02, 0.0]]).validate()
    assert err.value.key == "world.space.posts"
    assert "'elbow'" in str(err.value) and "forearm, hand, upper_arm" in str(err.value)
    with pytest.raises(ConfigError, match="it declares none: give its YAML a 'parts' entry"):
        _darci_world([["forearm", 0.5, 1, 0.02, 0.0]], parts={}).validate()
    with pytest.raises(ConfigError, match="'along' 1.5 is not a fraction of the part"):
        _darci_world([["forearm", 1.5, 1, 0.02, 0.0]]).validate()


@pytest.mark.parametrize("value,says", [
    ([4, 6], "consecutive"),
    ([7], "does not have"),
    (3, "no link with a body"),
    ("four", "link index"),
    ([], "link index"),
])
def test_a_bad_part_is_refused_naming_it(value, says):
    parts = {"upper_arm": 2, "forearm": value, "hand": 6}
    with pytest.raises(ConfigError) as err:
        _darci_world([[4, 0.6, 1, 0.02, 0.0]], parts=parts).validate()
    assert err.value.key == "world.arm.parts.forearm" and says in str(err.value)


def test_a_numbered_link_without_a_body_says_which_parts_to_name():
    with pytest.raises(ConfigError, match="link 4 is not one of the arm's links with a body "
                                          r"\[1, 2, 3, 5, 6\] .*forearm, hand, upper_arm"):
        composed_world("+preset=post", "arm=panda", "world.space.posts=[[4,0.6,-1,0.02,0.0]]"
                  ).validate()


def test_a_post_beside_a_link_as_steep_as_every_link_before_it_is_refused():
    """The iiwa's link 0 is its upright column: no horizontal direction gives a post beside
    it a left and a right."""
    with pytest.raises(ConfigError, match="post 0 stands beside link 0, which stands within "
                                          "30° of vertical"):
        composed_world("+preset=post", "arm=iiwa", "world.space.posts=[[0,0.5,1,0.02,0.0]]"
                  ).validate()


def test_posts_rise_above_a_high_point_of_the_arm_and_darcis_keep_their_height():
    """DARCI's points lie under its 0.35 m posts; the iiwa's forearm (its elbow high) does
    not, so its post rises two of the link's radii above the point it stands beside."""
    darci = composed_world("+preset=multicontact")
    arm = darci.validate()
    for space in ("multicontact_1", "multicontact_2", "multicontact_3"):
        world = composed_world("+preset=multicontact", f"space={space}")
        lay = make_space_layout(world.space, arm, 0)
        assert np.all(lay.post_heights == world.space.post_height)
    iiwa = composed_world("+preset=post", "arm=iiwa")
    arm = iiwa.validate()
    lay = make_space_layout(iiwa.space, arm, 0)
    from spatial_helpers import part_point

    point, _ = part_point(arm, arm.params.q0, iiwa.space.posts[0])
    assert point[2] > iiwa.space.post_height
    assert lay.post_heights[0] == pytest.approx(point[2] + 2 * arm.radius)


def test_a_campaign_naming_an_undeclared_part_exits_2_before_any_work(tmp_path):
    store = tmp_path / "ds"
    res = run_app(store, "+preset=post", "arm=iiwa", "space=post_left_to_right",
                  "task.f_threshold=5", "world.space.posts=[[elbow,0.6,-1,0.02,0.0]]",
                  "campaign.progress=false", check=False)
    assert res.returncode == 2, res.stderr
    assert "world.space.posts=" in res.stderr and "'elbow'" in res.stderr
    assert "upper_arm" in res.stderr
    assert not store.exists()


def test_a_urdf_arms_parts_are_checked_against_its_file_s_links():
    with pytest.raises(ConfigError) as err:
        composed_world("+preset=post", "arm=iiwa", "world.arm.parts.forearm=[3,5]").validate()
    assert err.value.key == "world.arm.parts.forearm" and "consecutive" in str(err.value)
    with pytest.raises(ConfigError, match="its links are 0 to 6"):
        composed_world("+preset=post", "arm=panda", "world.arm.parts.hand=[6,7]").validate()


@pytest.mark.parametrize("post,says", [
    ([4, 0.6, 1, 0.02], "five entries"),
    ([None, 0.6, 1, 0.02, 0.0], "neither a link's number nor a part's name"),
    (["", 0.6, 1, 0.02, 0.0], "neither a link's number nor a part's name"),
    (["forearm", "x", 1, 0.02, 0.0], "need finite numbers"),
    (["forearm", 0.6, 1, float("nan"), 0.0], "need finite numbers"),
    (["forearm", 0.6, 0, 0.02, 0.0], "side"),
])
def test_a_malformed_post_is_refused_naming_what_is_wrong(post, says):
    with pytest.raises(ConfigError) as err:
        SpaceParams(kind="posts", posts=[post]).check()
    assert err.value.key == "world.space.posts" and says in str(err.value)


def test_a_post_keeps_its_gap_from_its_own_link_when_the_links_radii_differ():
    """The iiwa with a thinner forearm and hand than its upper arm (world.arm.link_radii):
    multi-contact test 1's posts (the hand's tip, mid-forearm, both touching) still pass the
    cut check, and a ray from each post's point on the arm, the arm out of the world, meets
    the post at that link's own radius."""
    import pybullet as p
    from spatial_helpers import horizontal_heading, part_point

    from worlds.spatial.scene import SpatialScene

    world = composed_world("+preset=multicontact", "arm=iiwa", "space=multicontact_1",
                      "world.arm.link_radii=[0.075,0.075,0.075,0.055,0.055,0.055,0.055]",
                      "world.space.start_jitter_deg=0", "world.space.post_jitter=0")
    arm = world.validate()
    layout = make_space_layout(world.space, arm, 0)
    scene = SpatialScene.build_world(world, arm, layout)
    scene.reset_arm(layout.q_start)
    for j in range(-1, arm.m):
        p.setCollisionFilterGroupMask(scene.arm_id, j, 0, 0, physicsClientId=scene.cid)
    for i, spec in enumerate(world.space.posts):
        point, link = part_point(arm, layout.q_start, spec)
        u = horizontal_heading(arm, layout.q_start, link)
        toward = point + spec[2] * np.array([-u[1], u[0], 0.0])
        hit = p.rayTest(point.tolist(), toward.tolist(), physicsClientId=scene.cid)[0]
        assert hit[0] == scene.post_ids[i]
        assert hit[2] == pytest.approx(arm.radii[link], abs=1e-3), (i, link)
    assert arm.radii[6] < arm.radius  # the hand's post stands closer than the widest link
