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

    @staticmethod
    def build(arm: PlanarArm, spacing: float = 0.01, noise_threshold: float = 0.5) -> TaxelSkin:
        links, ss, sides = [], [], []
        for j, length in enumerate(arm.link_lengths):
            s = np.arange(0.0, length + 1e-9, spacing)
            for side in (1.0, -1.0):
                links.append(np.full(s.size, j))
                ss.append(s)
                sides.append(np.full(s.size, side))
        links.append(np.array([arm.m - 1]))
        ss.append(np.array([arm.link_lengths[-1]]))
        sides.append(np.array([0.0]))
        return TaxelSkin(
            link=np.concatenate(links).astype(int),
            s=np.concatenate(ss),
            side=np.concatenate(sides),
            radius=float(arm.radius),
            noise_threshold=float(noise_threshold),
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
        pos, normal = self.frames(arm, q)
        # Nearest taxel on the same link: mask other links with an infinite distance.
        d2 = np.sum((points[:, None, :] - pos[None, :, :]) ** 2, axis=-1)
        d2[self.link[None, :] != np.asarray(links)[:, None]] = np.inf
        nearest = np.argmin(d2, axis=1)
        summed = np.zeros((len(self), 2))
        np.add.at(summed, nearest, forces)
        # The object pushes into the arm, against the outward normal.
        reading = np.maximum(0.0, -np.einsum("tk,tk->t", summed, normal))
        on = np.flatnonzero(reading > self.noise_threshold)
        contacts = Contacts(
            link=self.link[on], point=pos[on], normal=normal[on], force=reading[on]
        )
        return reading, contacts
