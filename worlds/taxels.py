"""The simulated tactile skin (paper §4.1, Fig. 5; SPEC §1).

Taxels sit every ``spacing`` metres along both sides of every link, on the capsule surface,
plus one at the end-effector tip. Each contact force is assigned to its nearest taxel on the
same link; a taxel measures only the component of its summed force along its inward normal,
and reports contact above the noise threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.base import Contacts
from worlds.arm import PlanarArm

__all__ = ["TaxelSkin"]


@dataclass(frozen=True)
class TaxelSkin:
    """Taxel layout in link coordinates (T taxels in all).

    Attributes:
        link: link carrying each taxel, shape (T,), int.
        s: distance along the link from its joint, shape (T,) [m].
        side: +1 left of the link, -1 right, 0 for the tip taxel, shape (T,).
        radius: arm capsule radius [m].
        noise_threshold: force below which a taxel reports nothing [N].
    """

    link: np.ndarray
    s: np.ndarray
    side: np.ndarray
    radius: float
    noise_threshold: float
    spacing: float
    count: np.ndarray  # taxels on each side of each link, (m,)
    first: np.ndarray  # index of each link's first left-side taxel, (m,)

    @staticmethod
    def build(arm: PlanarArm, spacing: float = 0.01, noise_threshold: float = 0.5) -> TaxelSkin:
        links, ss, sides = [], [], []
        for j, length in enumerate(arm.link_lengths):
            s = np.arange(0.0, length + 1e-9, spacing)
            for side in (1.0, -1.0):
                links.append(np.full(s.size, j))
                ss.append(s)
                sides.append(np.full(s.size, side))
        count = np.array([x.size for x in ss[::2]])
        links.append(np.array([arm.m - 1]))
        ss.append(np.array([arm.link_lengths[-1]]))
        sides.append(np.array([0.0]))
        return TaxelSkin(
            link=np.concatenate(links).astype(int),
            s=np.concatenate(ss),
            side=np.concatenate(sides),
            radius=float(arm.radius),
            noise_threshold=float(noise_threshold),
            spacing=float(spacing),
            count=count,
            first=np.concatenate([[0], np.cumsum(2 * count)[:-1]]),
        )

    def __len__(self) -> int:
        return int(self.link.size)

    def frames(self, arm: PlanarArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (T, 2) [m] and outward unit normals (T, 2) of every taxel."""
        p = arm.joint_positions(q)
        th = arm.link_angles(q)[self.link]
        u = np.stack([np.cos(th), np.sin(th)], axis=1)  # along the link
        v = np.stack([-u[:, 1], u[:, 0]], axis=1)  # left of the link
        tip = self.side == 0
        normal = np.where(tip[:, None], u, self.side[:, None] * v)
        pos = p[self.link] + self.s[:, None] * u + self.radius * normal
        return pos, normal

    def measure(
        self,
        arm: PlanarArm,
        q: np.ndarray,
        links: np.ndarray,
        points: np.ndarray,
        forces: np.ndarray,
    ) -> tuple[np.ndarray, Contacts]:
        """Taxel readings for a set of contact forces on the arm.

        Args:
            links: link index of each contact, shape (n,).
            points: contact point on the arm in world coordinates, shape (n, 2) [m].
            forces: force the object exerts on the arm at each point, shape (n, 2) [N].

        Returns:
            The reading of every taxel, shape (T,) [N] (0 where nothing presses), and the
            taxels above the noise threshold as :class:`Contacts`.
        """
        reading = np.zeros(len(self))
        if not len(links):
            return reading, Contacts.empty()
        links = np.asarray(links, dtype=int)
        P, U = arm.link_frames(q)
        nearest = self._nearest(P, U, links, points)
        if nearest.size == 1:
            touched, summed = nearest, np.asarray(forces, dtype=float)
        else:
            touched, inverse = np.unique(nearest, return_inverse=True)
            summed = np.zeros((touched.size, 2))
            np.add.at(summed, inverse, forces)
        pos, normal = self._frames_of(P, U, touched)
        # The object pushes into the arm, against the outward normal.
        f = np.maximum(0.0, -np.einsum("tk,tk->t", summed, normal))
        reading[touched] = f
        on = f > self.noise_threshold
        contacts = Contacts(
            link=self.link[touched[on]], point=pos[on], normal=normal[on], force=f[on]
        )
        return reading, contacts

    def nearest(
        self, arm: PlanarArm, q: np.ndarray, links: np.ndarray, points: np.ndarray
    ) -> np.ndarray:
        """Index of the nearest taxel on the same link for each point, shape (n,)."""
        P, U = arm.link_frames(q)
        return self._nearest(P, U, np.asarray(links, dtype=int), points)

    def _nearest(
        self, P: np.ndarray, U: np.ndarray, links: np.ndarray, points: np.ndarray
    ) -> np.ndarray:
        # In link coordinates the along-link coordinate picks the row and the sign of the
        # lateral coordinate the side; on the last link the tip taxel competes too.
        u = U[links]
        d = points - P[links]
        s = d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1]
        lateral = d[:, 1] * u[:, 0] - d[:, 0] * u[:, 1]
        count = self.count[links]
        k = np.clip(np.rint(s / self.spacing), 0, count - 1).astype(int)
        right = lateral < 0
        idx = self.first[links] + right * count + k
        last = links == len(U) - 1
        if last.any():
            d_side = (s - k * self.spacing) ** 2 + (np.abs(lateral) - self.radius) ** 2
            d_tip = (s - self.s[-1] - self.radius) ** 2 + lateral**2
            idx = np.where(last & (d_tip < d_side), len(self) - 1, idx)
        return idx

    def _frames_of(
        self, P: np.ndarray, U: np.ndarray, idx: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions and outward normals of the taxels ``idx``, each (k, 2)."""
        link = self.link[idx]
        u = U[link]
        side = self.side[idx]
        left = np.column_stack([-u[:, 1], u[:, 0]])
        normal = np.where((side == 0)[:, None], u, side[:, None] * left)
        pos = P[link] + self.s[idx][:, None] * u + self.radius * normal
        return pos, normal
