"""An arm read from a URDF file: its serial chain of revolute joints, written again as the
URDF the simulator and the model load (capsule collisions along the links, every other
joint fixed and its links merged into the arm link they ride on).

Why rewrite it rather than load it as it is: the skin lies on capsules, so the simulator
must collide on the same capsules (a mesh's surface is not the skin's); links beyond the
last arm joint (a hand, fingers) and links between arm joints joined by fixed joints are
rigidly attached, so their masses and inertias belong to the arm link that carries them;
and one link per joint keeps the simulator's joint indices the model's.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["Chain", "read_chain", "chain_urdf"]


def _vec(text: str | None, n: int = 3) -> np.ndarray:
    return np.zeros(n) if not text else np.array([float(x) for x in text.split()], float)


def _attr(el: ET.Element, path: str, key: str) -> str:
    """Attribute ``key`` of ``el``'s sub-element ``path``; ValueError when either is
    missing (a URDF that lacks what every URDF must hold)."""
    sub = el.find(path)
    value = None if sub is None else sub.get(key)
    if value is None:
        raise ValueError(f"URDF element {el.tag} {el.get('name')!r}: no {path} {key}")
    return value


def _origin(el: ET.Element | None) -> np.ndarray:
    """The 4×4 transform of an ``<origin xyz rpy>`` (identity when absent)."""
    T = np.eye(4)
    if el is None:
        return T
    T[:3, :3] = Rotation.from_euler("xyz", _vec(el.get("rpy"))).as_matrix()
    T[:3, 3] = _vec(el.get("xyz"))
    return T


@dataclass
class _Body:
    """Mass [kg], CoM (3,) [m] and inertia about the CoM (3, 3) [kg·m²], in a link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def moved(self, T: np.ndarray) -> _Body:
        R = T[:3, :3]
        return _Body(self.mass, R @ self.com + T[:3, 3], R @ self.inertia @ R.T)

    def __add__(self, other: _Body) -> _Body:
        m = self.mass + other.mass
        if m <= 0.0:
            return _Body(0.0, np.zeros(3), np.zeros((3, 3)))
        c = (self.mass * self.com + other.mass * other.com) / m
        inertia = np.zeros((3, 3))
        for b in (self, other):
            d = b.com - c
            inertia += b.inertia + b.mass * (d @ d * np.eye(3) - np.outer(d, d))
        return _Body(m, c, inertia)


def _inertial(link: ET.Element) -> _Body:
    el = link.find("inertial")
    if el is None:
        return _Body(0.0, np.zeros(3), np.zeros((3, 3)))
    T = _origin(el.find("origin"))
    mass = float(_attr(el, "mass", "value"))
    g = {k: float(_attr(el, "inertia", k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                        [g["ixz"], g["iyz"], g["izz"]]])
    return _Body(mass, np.zeros(3), inertia).moved(T)


@dataclass
class Chain:
    """An arm's serial chain of m revolute joints, each link's frame at its joint.

    Attributes:
        names: the source URDF's joint names, (m,).
        origins: each joint's frame in its parent arm link's frame (the base's for joint
            0), (m, 4, 4).
        axes: each joint's unit axis in its own frame, (m, 3).
        lower, upper: joint limits [rad], (m,); effort [N·m] and velocity [rad/s] limits, (m,).
        bodies: what each arm link carries (itself and every link fixed to it).
        tip: the chain's last fixed frame in the last link's frame (the flange or hand), (3,).
    """

    names: list[str]
    origins: np.ndarray
    axes: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray
    velocity: np.ndarray
    bodies: list[_Body]
    tip: np.ndarray


def read_chain(path: str | Path, fixed: tuple[str, ...] = (), tip_link: str | None = None
               ) -> Chain:
    """The serial chain of revolute joints of the URDF at ``path``, from its root link out:
    at each link the one child joint that leads to a further moving joint is the chain,
    and every other subtree (a hand, fingers: fixed joints, or joints named in ``fixed``)
    is held rigid and merged into the arm link that carries it. ``tip_link``: the link
    whose origin is the chain's tip (default: the last arm link's origin).

    Raises:
        ValueError: no revolute joint, a joint named in ``fixed`` that is not in the
            file, or two branches that both hold moving joints (not a serial chain).
    """
    root = ET.parse(path).getroot()
    links = {str(el.get("name")): el for el in root.findall("link")}
    joints = root.findall("joint")
    unknown = set(fixed) - {j.get("name") for j in joints}
    if unknown:
        raise ValueError(f"{path}: no joint named {sorted(unknown)[0]!r}")
    children: dict[str, list[ET.Element]] = {}
    child_links = set()
    for j in joints:
        children.setdefault(_attr(j, "parent", "link"), []).append(j)
        child_links.add(_attr(j, "child", "link"))
    bases = [name for name in links if name not in child_links]
    if len(bases) != 1:
        raise ValueError(f"{path}: {len(bases)} root links; an arm has one")

    def moves(j: ET.Element) -> bool:
        return j.get("type") in ("revolute", "continuous") and j.get("name") not in fixed

    def child_of(j: ET.Element) -> str:
        return _attr(j, "child", "link")

    def has_moving(link: str) -> bool:
        return any(moves(j) or has_moving(child_of(j)) for j in children.get(link, []))

    names: list[str] = []
    origins, axes, lower, upper, effort, velocity = [], [], [], [], [], []
    bodies: list[_Body] = []
    frames: dict[str, np.ndarray] = {}  # link → its frame in its arm link's frame

    def merge(link: str, T: np.ndarray) -> None:
        """Hold ``link`` (at T in the last arm link's frame) and its subtree rigid."""
        frames[link] = T
        if bodies:
            bodies[-1] = bodies[-1] + _inertial(links[link]).moved(T)
        for j in children.get(link, []):
            merge(child_of(j), T @ _origin(j.find("origin")))

    T = np.eye(4)
    link = bases[0]
    while True:
        frames[link] = T
        chain = [j for j in children.get(link, []) if moves(j) or has_moving(child_of(j))]
        if len(chain) > 1:
            raise ValueError(f"{path}: link {link!r} carries {len(chain)} branches with moving "
                             "joints; an arm is a serial chain")
        for j in children.get(link, []):
            if j not in chain:
                merge(child_of(j), T @ _origin(j.find("origin")))
        if not chain:
            break
        j = chain[0]
        child = child_of(j)
        T = T @ _origin(j.find("origin"))
        if moves(j):
            names.append(str(j.get("name")))
            origins.append(T)
            ax = j.find("axis")
            axis = _vec(ax.get("xyz") if ax is not None else "1 0 0")
            axes.append(axis / np.linalg.norm(axis))
            lim = j.find("limit")
            cont = j.get("type") == "continuous" or lim is None
            lower.append(-np.pi if cont else float(lim.get("lower", -np.pi)))  # type: ignore[union-attr]
            upper.append(np.pi if cont else float(lim.get("upper", np.pi)))  # type: ignore[union-attr]
            effort.append(np.inf if lim is None else float(lim.get("effort", np.inf)))
            velocity.append(np.inf if lim is None else float(lim.get("velocity", np.inf)))
            bodies.append(_inertial(links[child]))
            T = np.eye(4)
        elif bodies:
            bodies[-1] = bodies[-1] + _inertial(links[child]).moved(T)
        link = child
    if not names:
        raise ValueError(f"{path}: no revolute joint")
    if tip_link is not None and tip_link not in frames:
        raise ValueError(f"{path}: no link named {tip_link!r}")
    tip = np.zeros(3) if tip_link is None else frames[tip_link][:3, 3].copy()
    return Chain(names, np.array(origins), np.array(axes), np.array(lower), np.array(upper),
                 np.array(effort), np.array(velocity), bodies, tip)


def _xyz(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


def chain_segments(chain: Chain) -> np.ndarray:
    """Each arm link's body axis, from its frame's origin to the next joint (to the tip
    for the last link), in the link's frame; shape (m, 3) [m]. A zero row: no body."""
    return np.vstack([chain.origins[1:, :3, 3], chain.tip[None]])


def _capsule(segment: np.ndarray, radius: float) -> str:
    length = float(np.linalg.norm(segment))
    rot, _ = Rotation.align_vectors([segment / length], [[0.0, 0.0, 1.0]])
    with warnings.catch_warnings():  # a segment along ±x: any third angle turns it right
        warnings.simplefilter("ignore", UserWarning)
        rpy = rot.as_euler("xyz")
    return (f'<collision><origin xyz="{_xyz(segment / 2)}" rpy="{_xyz(rpy)}"/>'
            f'<geometry><capsule radius="{radius!r}" length="{length!r}"/></geometry>'
            "</collision>")


def chain_urdf(chain: Chain, name: str, radii: np.ndarray, base: np.ndarray,
               collision: bool = True) -> str:
    """The URDF of ``chain``: a massless fixed base placed at ``base`` (4×4, in the
    world), one revolute joint and link per joint with its full inertia, and (when
    ``collision``) a capsule of ``radii[i]`` on each link that has length."""
    segments = chain_segments(chain)
    parts = [f'<robot name="{name}">',
             '<link name="base"><inertial><mass value="0"/>'
             '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>']
    for i in range(len(chain.names)):
        T = base @ chain.origins[i] if i == 0 else chain.origins[i]
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
        parent = "base" if i == 0 else f"link{i - 1}"
        parts.append(
            f'<joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{_xyz(T[:3, 3])}" rpy="{_xyz(rpy)}"/>'
            f'<axis xyz="{_xyz(chain.axes[i])}"/>'
            f'<limit lower="{float(chain.lower[i])!r}" upper="{float(chain.upper[i])!r}" '
            'effort="1000" velocity="100"/></joint>')
        b = chain.bodies[i]
        I = [[repr(float(x)) for x in row] for row in b.inertia]
        body = (_capsule(segments[i], float(radii[i]))
                if collision and np.linalg.norm(segments[i]) > 1e-9 else "")
        parts.append(
            f'<link name="link{i}"><inertial><origin xyz="{_xyz(b.com)}" rpy="0 0 0"/>'
            f'<mass value="{float(b.mass)!r}"/><inertia ixx="{I[0][0]}" ixy="{I[0][1]}" '
            f'ixz="{I[0][2]}" iyy="{I[1][1]}" iyz="{I[1][2]}" izz="{I[2][2]}"/>'
            f"</inertial>{body}</link>")
    parts.append("</robot>")
    return "\n".join(parts)
