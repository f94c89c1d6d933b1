"""The tactile skin of a spatial arm: taxels over each link's capsule surface (paper §4.1).

Every link with length carries rings of taxels every ``spacing`` metres along its body
axis, each ring ``n_around`` taxels round its circumference (``n_around`` =
round(2πr / spacing), at least 4); the last link also has one taxel at the tip, as DARCI's
sleeve did (§4.2). Each contact force is assigned to its nearest taxel on the same link; a
taxel measures the component of its summed force along its inward normal and reports
contact above the noise threshold — the planar skin's rule (:mod:`worlds.planar.taxels`) on a
cylinder.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.base import Contacts
from worlds.spatial.arm import SpatialArm

__all__ = ["Skin3D"]

_NO_CONTACTS = Contacts(link=np.zeros(0, dtype=int), point=np.zeros((0, 3)),
                        normal=np.zeros((0, 3)), force=np.zeros(0))


def _basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vector along ``axis`` and two unit vectors completing a right-handed frame."""
    a = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(a, helper)
    e1 /= np.linalg.norm(e1)
    return a, e1, np.cross(a, e1)


@dataclass(frozen=True)
class Skin3D:
    """Taxel layout in link coordinates (T taxels in all).

    Attributes:
        link: link carrying each taxel, (T,) int.
        local: taxel position on the surface in its link's frame, (T, 3) [m].
        s: distance of each taxel along its link's axis from the link's joint, (T,) [m]
            (the tip taxel's: the link's length plus the radius).
        normal: outward unit normal in the link's frame, (T, 3).
        ring: per link with body, (first taxel, rings, taxels around, length, axis frame):
            what the nearest-taxel search needs.
        tip: index of the tip taxel.
        radius: the largest link radius; spacing [m]; noise_threshold [N].
    """

    link: np.ndarray
    local: np.ndarray
    s: np.ndarray
    normal: np.ndarray
    rings: dict[int, tuple[int, int, int, float, np.ndarray]]
    tip: int
    radius: float
    spacing: float
    noise_threshold: float

    @staticmethod
    def build(arm: SpatialArm, spacing: float = 0.01, noise_threshold: float = 0.5) -> Skin3D:
        links, local, normal, along = [], [], [], []
        rings: dict[int, tuple[int, int, int, float, np.ndarray]] = {}
        count = 0
        for j, seg in enumerate(arm.segments):
            length = float(np.linalg.norm(seg))
            if length < 1e-9:
                continue
            r = float(arm.radii[j])
            n_around = max(4, int(round(2 * np.pi * r / spacing)))
            a, e1, e2 = _basis(seg)
            s = np.arange(0.0, length + 1e-9, spacing)
            phi = 2 * np.pi * np.arange(n_around) / n_around
            radial = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # (k, 3)
            pos = s[:, None, None] * a + r * radial[None]  # (rings, k, 3)
            links.append(np.full(s.size * n_around, j))
            local.append(pos.reshape(-1, 3))
            normal.append(np.broadcast_to(radial, pos.shape).reshape(-1, 3))
            along.append(np.repeat(s, n_around))
            rings[j] = (count, s.size, n_around, length, np.stack([a, e1, e2]))
            count += s.size * n_around
        last = arm.m - 1
        r = float(arm.radii[last])
        a = arm.segments[last] / np.linalg.norm(arm.segments[last])
        links.append(np.array([last]))
        local.append((arm.segments[last] + r * a)[None])
        normal.append(a[None])
        along.append(np.array([float(np.linalg.norm(arm.segments[last])) + r]))
        return Skin3D(link=np.concatenate(links).astype(int), local=np.vstack(local),
                      s=np.concatenate(along),
                      normal=np.vstack(normal), rings=rings, tip=count, radius=arm.radius,
                      spacing=float(spacing), noise_threshold=float(noise_threshold))

    def __len__(self) -> int:
        return int(self.link.size)

    def frames(self, pos: np.ndarray, rot: np.ndarray, taxels: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """World positions (k, 3) [m] and outward normals (k, 3) of the taxels ``taxels``
        (every taxel when None, k = T), from the link frames
        (:meth:`worlds.spatial.arm.SpatialArm.link_frames`)."""
        t = slice(None) if taxels is None else taxels
        link = self.link[t]
        R = rot[link]
        return (pos[link] + np.einsum("tij,tj->ti", R, self.local[t]),
                np.einsum("tij,tj->ti", R, self.normal[t]))

    def nearest(self, pos: np.ndarray, rot: np.ndarray, links: np.ndarray,
                points: np.ndarray) -> np.ndarray:
        """Index of the nearest taxel on the same link for each world point, (n,)."""
        out = np.empty(len(links), dtype=int)
        last = int(self.link[self.tip])
        for i, (j, p) in enumerate(zip(links, points, strict=True)):
            j = int(j)
            local = rot[j].T @ (p - pos[j])
            if j not in self.rings:  # a link without body (touched at a joint's sphere)
                j = min(self.rings, key=lambda k: abs(k - j))
                local = rot[j].T @ (p - pos[j])
            first, n_rings, k, length, frame = self.rings[j]
            s, u, v = frame @ local
            ring = int(min(max(np.rint(s / self.spacing), 0), n_rings - 1))
            sector = int(np.rint(np.arctan2(v, u) / (2 * np.pi / k))) % k
            idx = first + ring * k + sector
            if j == last:
                d_ring = np.linalg.norm(local - self.local[idx])
                d_tip = np.linalg.norm(local - self.local[self.tip])
                if d_tip < d_ring:
                    idx = self.tip
            out[i] = idx
        return out

    def measure_at(self, pos: np.ndarray, rot: np.ndarray, links: np.ndarray,
                   points: np.ndarray, forces: np.ndarray, idx: np.ndarray | None = None
                   ) -> tuple[np.ndarray, Contacts]:
        """Taxel readings for contact forces on the arm.

        Args:
            pos, rot: the link frames, (m, 3) [m] and (m, 3, 3).
            links: link of each contact, (n,); points: contact points on the arm, (n, 3)
                [m]; forces: force the object exerts on the arm there, (n, 3) [N].
            idx: each contact's taxel, when the caller has it (:meth:`nearest` of the same
                contacts); None finds it.

        Returns:
            Every taxel's reading, (T,) [N], and the taxels above the noise threshold as
            :class:`Contacts` (world positions and outward normals).
        """
        reading = np.zeros(len(self))
        if not len(links):
            return reading, _NO_CONTACTS
        if idx is None:
            idx = self.nearest(pos, rot, links, points)
        total = np.zeros((len(self), 3))
        np.add.at(total, idx, np.asarray(forces, dtype=float))
        touched = np.unique(idx)
        wpos, wnormal = self.frames(pos, rot, touched)  # only the taxels pressed
        # The force pushes into the arm: its component along the inward normal (−n̂).
        f = np.maximum(0.0, -np.einsum("ij,ij->i", total[touched], wnormal))
        reading[touched] = f
        on = f > self.noise_threshold
        t = touched[on]
        return reading, Contacts(link=self.link[t], point=wpos[on], normal=wnormal[on],
                                 force=f[on], taxel=t)
