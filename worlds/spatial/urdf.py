"""A spatial arm's description as URDF: what PyBullet simulates and Pinocchio models.

Both read the same text (:func:`arm_urdf`), so the simulated arm and the controllers' model
of it cannot drift. The collision capsules use PyBullet's ``<capsule>`` extension to URDF;
the model's copy leaves them out (``collision=False``): Pinocchio's dynamics read only the
joints and the inertias.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np
from scipy.spatial.transform import Rotation

from worlds.spatial.params import AXES, SpatialArmParams

__all__ = ["arm_urdf", "link_segments", "BASE_LINK", "link_name", "joint_name"]

BASE_LINK = "base"


def link_name(i: int) -> str:
    return f"link{i}"


def joint_name(i: int) -> str:
    return f"joint{i}"


def _xyz(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


def link_segments(arm: SpatialArmParams) -> np.ndarray:
    """Each link's body axis: from its frame's origin to the next joint (to the tip for the
    last link), in the link's frame; shape (m, 3) [m]. A zero row: no body."""
    offsets = np.asarray(arm.joint_offsets, dtype=float)
    return np.vstack([offsets[1:], np.asarray(arm.tip_offset, dtype=float)[None]])


def _capsule(segment: np.ndarray, radius: float) -> str:
    """A capsule along ``segment`` (from the link frame's origin), as collision XML."""
    length = float(np.linalg.norm(segment))
    axis = segment / length
    # The capsule's own axis is z; turn it onto the segment (URDF rpy: fixed-axis x-y-z).
    rot, _ = Rotation.align_vectors([axis], [[0.0, 0.0, 1.0]])
    rpy = rot.as_euler("xyz")
    return (f'<collision><origin xyz="{_xyz(segment / 2)}" rpy="{_xyz(rpy)}"/>'
            f'<geometry><capsule radius="{radius!r}" length="{length!r}"/></geometry>'
            "</collision>")


def arm_urdf(arm: SpatialArmParams, collision: bool = True) -> str:
    """The URDF of ``arm`` (checked first): a fixed base at ``base_xyz``, one revolute joint
    and link per joint, inertias at the CoMs along the link axes, capsules (``collision``)
    on the links with length."""
    arm.check()
    lo, hi = np.deg2rad(arm.q_min_deg), np.deg2rad(arm.q_max_deg)
    offsets = np.asarray(arm.joint_offsets, dtype=float)
    offsets[0] = offsets[0] + np.asarray(arm.base_xyz, dtype=float)
    segments = link_segments(arm)
    parts = [f"<robot name={quoteattr(arm.name)}>",
             f'<link name="{BASE_LINK}"><inertial><mass value="0"/>'
             '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>']
    for i in range(arm.m):
        parent = BASE_LINK if i == 0 else link_name(i - 1)
        parts.append(
            f'<joint name="{joint_name(i)}" type="revolute">'
            f'<parent link="{parent}"/><child link="{link_name(i)}"/>'
            f'<origin xyz="{_xyz(offsets[i])}" rpy="0 0 0"/>'
            f'<axis xyz="{_xyz(np.array(AXES[arm.joint_axes[i]]))}"/>'
            f'<limit lower="{float(lo[i])!r}" upper="{float(hi[i])!r}" effort="1000" '
            'velocity="100"/>'
            "</joint>")
        ixx, iyy, izz = (float(x) for x in arm.inertia[i])
        body = ""
        if collision and np.linalg.norm(segments[i]) > 1e-9:
            body = _capsule(segments[i], float(arm.radius))
        parts.append(
            f'<link name="{link_name(i)}"><inertial>'
            f'<origin xyz="{_xyz(np.asarray(arm.com[i], dtype=float))}" rpy="0 0 0"/>'
            f'<mass value="{float(arm.masses[i])!r}"/>'
            f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>'
            f"</inertial>{body}</link>")
    parts.append("</robot>")
    return "\n".join(parts)
