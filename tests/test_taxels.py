"""The tactile skin: layout, nearest-taxel assignment, normal-only sensing, noise threshold."""

from __future__ import annotations

import numpy as np
import pytest
import reference_taxels

from worlds.planar.taxels import TaxelSkin


def test_layout_has_taxels_every_centimetre_on_both_sides_plus_tip(arm):
    skin = TaxelSkin.build(arm, spacing=0.01)
    per_link = [int(np.floor(L / 0.01 + 1e-9)) + 1 for L in arm.link_lengths]
    assert len(skin) == 2 * sum(per_link) + 1
    pos, normal = skin.frames(arm, arm.q_min * 0 + 0.3)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0)
    # Neighbouring taxels on one side of a link are one centimetre apart.
    side0 = pos[(skin.link == 1) & (skin.side == 1)]
    np.testing.assert_allclose(np.linalg.norm(np.diff(side0, axis=0), axis=1), 0.01, atol=1e-12)
    # The tip taxel lies one radius beyond the end effector, facing along the forearm.
    q = np.array([0.1, 0.4, 0.9])
    pos, normal = skin.frames(arm, q)
    tip = skin.side == 0
    np.testing.assert_allclose(pos[tip][0], arm.fk(q) + arm.radius * normal[tip][0])


def test_force_goes_to_nearest_taxel_and_only_normal_part_is_measured(arm):
    skin = TaxelSkin.build(arm, noise_threshold=0.5)
    q = np.array([0.2, 0.6, 1.0])
    pos, normal = skin.frames(arm, q)
    i = int(np.flatnonzero((skin.link == 1) & (skin.side == -1))[7])
    tangent = np.array([-normal[i, 1], normal[i, 0]])
    point = pos[i] + 0.003 * tangent  # 3 mm off: still nearest to taxel i
    force = -4.0 * normal[i] + 3.0 * tangent  # 4 N pushing in, 3 N of friction
    reading, contacts = skin.measure(arm, q, np.array([1]), point[None], force[None])
    assert reading[i] == pytest.approx(4.0)
    assert np.count_nonzero(reading) == 1
    assert len(contacts) == 1 and contacts.link[0] == 1
    np.testing.assert_allclose(contacts.normal[0], normal[i])
    # Two forces on one taxel add up before projection.
    reading2, _ = skin.measure(arm, q, np.array([1, 1]), np.stack([point, pos[i]]),
                               np.stack([force, -1.0 * normal[i]]))
    assert reading2[i] == pytest.approx(5.0)


def test_noise_threshold_and_pulling_forces_report_nothing(arm):
    skin = TaxelSkin.build(arm, noise_threshold=0.5)
    q = np.array([0.2, 0.6, 1.0])
    pos, normal = skin.frames(arm, q)
    i = 10
    _, weak = skin.measure(arm, q, skin.link[[i]], pos[[i]], -0.4 * normal[[i]])
    _, pull = skin.measure(arm, q, skin.link[[i]], pos[[i]], 5.0 * normal[[i]])
    _, strong = skin.measure(arm, q, skin.link[[i]], pos[[i]], -0.6 * normal[[i]])
    assert len(weak) == 0 and len(pull) == 0 and len(strong) == 1


def test_contact_only_assigned_to_taxels_of_its_own_link(arm):
    skin = TaxelSkin.build(arm)
    q = np.array([0.0, 0.5, 1.0])
    P = arm.joint_positions(q)
    # At the elbow, link 1's and link 2's taxels coincide; the link index decides.
    for link in (1, 2):
        _, c = skin.measure(arm, q, np.array([link]), P[2][None], np.array([[3.0, 3.0]]))
        assert set(c.link.tolist()) <= {link}


def test_nearest_taxel_matches_brute_force_search(arm):
    skin = TaxelSkin.build(arm)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(arm.q_min, arm.q_max)
        P = arm.joint_positions(q)
        links = rng.integers(0, arm.m, 30)
        # Points around each link's capsule, caps and tip included.
        s = rng.uniform(-0.02, 1.0, 30) * (arm.link_lengths[links] + 0.02)
        th = arm.link_angles(q)[links]
        u = np.stack([np.cos(th), np.sin(th)], axis=1)
        off = rng.uniform(-1.2, 1.2, 30)[:, None] * arm.radius
        points = P[links] + s[:, None] * u + off * np.stack([-u[:, 1], u[:, 0]], 1)
        pos, _ = skin.frames(arm, q)
        d2 = np.sum((points[:, None] - pos[None]) ** 2, axis=-1)
        d2[skin.link[None, :] != links[:, None]] = np.inf
        brute = d2.min(axis=1)
        got = d2[np.arange(30), skin.nearest(arm, q, links, points)]
        np.testing.assert_allclose(got, brute, atol=1e-15)  # ties may pick either taxel


def test_kernel_reads_the_same_bits_as_the_numpy_reference(arm):
    """The numba skin against its numpy implementation (tests/reference_taxels.py) on
    random contacts, several per taxel included: every reading equal bit for bit."""
    skin = TaxelSkin.build(arm)
    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 7, 25, 60):
        for _ in range(30):
            q = rng.uniform(arm.q_min, arm.q_max)
            P, U = arm.link_frames(q)
            links = rng.integers(0, arm.m, n)
            s = rng.uniform(-0.02, 1.0, n) * (arm.link_lengths[links] + 0.02)
            off = rng.uniform(-1.2, 1.2, n)[:, None] * arm.radius
            u = U[links]
            points = P[links] + s[:, None] * u + off * np.stack([-u[:, 1], u[:, 0]], 1)
            forces = rng.normal(0.0, 8.0, (n, 2))
            want = reference_taxels.measure(skin, P, U, links, points, forces)
            reading, contacts = skin.measure(arm, q, links, points, forces)
            assert np.array_equal(reading, want[0])
            on = want[4] > skin.noise_threshold
            assert np.array_equal(contacts.force, want[4][on])
            assert np.array_equal(contacts.point, want[2][on])
            assert np.array_equal(contacts.normal, want[3][on])
            assert np.array_equal(contacts.link, skin.link[want[1][on]])
            assert np.array_equal(skin.nearest(arm, q, links, points),
                                  reference_taxels.nearest(skin, P, U, links, points))
