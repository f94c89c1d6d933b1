"""An arm read from a URDF file (worlds/urdf_source.py): the chain written again (one link
per revolute joint, fixed subtrees merged, capsules for collision) has the source file's
dynamics, checked with Pinocchio on the source itself (its extra joints locked)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet_data
import pytest

from worlds.spatial.urdf_source import chain_segments, chain_urdf, read_chain

DATA = Path(pybullet_data.getDataPath())
ARMS = [("kuka_iiwa/model.urdf", (), None, 7),
        ("franka_panda/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2"),
         "panda_grasptarget", 7),
        ("xarm/xarm6_robot.urdf", (), None, 6)]


@pytest.mark.parametrize(("path", "fixed", "tip", "m"), ARMS)
def test_the_rewritten_chain_has_the_source_s_dynamics(path, fixed, tip, m):
    chain = read_chain(DATA / path, fixed, tip)
    assert len(chain.names) == m
    ours = pin.buildModelFromXML(chain_urdf(chain, "arm", np.full(m, 0.05), np.eye(4),
                                            collision=False))
    src = pin.buildModelFromUrdf(str(DATA / path))
    if fixed:
        src = pin.buildReducedModel(src, [src.getJointId(n) for n in fixed], pin.neutral(src))
    assert ours.nq == src.nq == m
    d_ours, d_src = ours.createData(), src.createData()
    rng = np.random.default_rng(1)
    for _ in range(10):
        q, v, a = (rng.uniform(-1.5, 1.5, m) for _ in range(3))
        np.testing.assert_allclose(pin.crba(ours, d_ours, q), pin.crba(src, d_src, q),
                                   atol=1e-9)
        np.testing.assert_allclose(pin.rnea(ours, d_ours, q, v, a), pin.rnea(src, d_src, q, v, a),
                                   atol=1e-9)
    # Total mass: every moving body of the source (the fixed base's is not the arm's).
    assert sum(b.mass for b in chain.bodies) == pytest.approx(
        sum(src.inertias[i].mass for i in range(1, src.njoints)))
    np.testing.assert_array_equal(chain.lower, src.lowerPositionLimit)
    np.testing.assert_array_equal(chain.effort, src.effortLimit)


def test_the_panda_s_hand_and_fingers_ride_on_its_last_link():
    chain = read_chain(DATA / "franka_panda/panda.urdf",
                       ("panda_finger_joint1", "panda_finger_joint2"), "panda_grasptarget")
    assert chain.bodies[-1].mass == pytest.approx(0.2 + 0.81 + 0.1 + 0.1)  # link7, hand, fingers
    # The grasp target: 0.107 m flange + 0.105 m along the last link's z.
    np.testing.assert_allclose(chain.tip, [0.0, 0.0, 0.212], atol=1e-12)
    segments = chain_segments(chain)
    assert segments.shape == (7, 3)
    np.testing.assert_allclose(segments[2], [0.0825, 0.0, 0.0])  # joint 4 in link 3's frame


def test_bad_files_and_joints_are_named(tmp_path):
    with pytest.raises(ValueError, match="no joint named 'nope'"):
        read_chain(DATA / "kuka_iiwa/model.urdf", ("nope",))
    with pytest.raises(ValueError, match="no link named 'hand'"):
        read_chain(DATA / "kuka_iiwa/model.urdf", (), "hand")
    forked = tmp_path / "forked.urdf"
    forked.write_text(
        '<robot name="y"><link name="b"/><link name="l"/><link name="r"/>'
        '<joint name="jl" type="revolute"><parent link="b"/><child link="l"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="jr" type="revolute"><parent link="b"/><child link="r"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>")
    with pytest.raises(ValueError, match="serial chain"):
        read_chain(forked)


def test_an_inertia_no_rigid_body_has_is_refused_naming_the_link():
    """pybullet_data's xArm6 gives links 2 and 3 principal moments that break the triangle
    inequality: PyBullet zeroes them without a word (its log says "Bad inertia tensor
    properties"), while the model would keep them. The arm's check refuses the file."""
    from clutterbench.errors import ConfigError
    from worlds.spatial.urdf_arm import UrdfArmParams

    arm = UrdfArmParams(urdf="xarm/xarm6_robot.urdf", tip_offset=[0.0, 0.0, 0.05],
                        q0_deg=[0.0] * 6, Kp=[1.0] * 6, Kd=[1.0] * 6, tau_max=[1.0] * 6)
    with pytest.raises(ConfigError, match="joint2.*no rigid body") as err:
        arm.check()
    assert err.value.key == "world.arm.urdf"
    chain = read_chain(DATA / "xarm/xarm6_robot.urdf")
    a, b, c = np.linalg.eigvalsh(chain.bodies[1].inertia)
    assert c > a + b  # the file's own numbers, not a rounding of ours
