"""The simulated tactile skin (paper §4.1, Fig. 5; docs/design.md §1).

Taxels sit every ``spacing`` metres along both sides of every link, on the capsule surface,
plus one at the end-effector tip. Each contact force is assigned to its nearest taxel on the
same link; a taxel measures only the component of its summed force along its inward normal,
and reports contact above the noise threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from controllers.base import Contacts
from worlds.planar.arm import PlanarArm

__all__ = ["TaxelSkin"]


@numba.njit(cache=True)
def _nearest_kernel(P: np.ndarray, U: np.ndarray, links: np.ndarray, points: np.ndarray,
                    T: int, tip_s: float, count: np.ndarray, first: np.ndarray,
                    spacing: float, radius: float) -> np.ndarray:
    """Index of the nearest taxel on the same link for each of n points, shape (n,).

    In link coordinates the along-link coordinate picks the row and the sign of the
    lateral coordinate the side; on the last link the tip taxel (index T − 1, at
    ``tip_s`` along the link) competes too.
    """
    m = U.shape[0]
    n = links.size
    nearest = np.empty(n, dtype=np.int64)
    for i in range(n):
        j = links[i]
        u0, u1 = U[j, 0], U[j, 1]
        d0 = points[i, 0] - P[j, 0]
        d1 = points[i, 1] - P[j, 1]
        s = d0 * u0 + d1 * u1
        lateral = d1 * u0 - d0 * u1
        c = count[j]
        k = min(max(np.rint(s / spacing), 0.0), float(c - 1))
        ki = int(k)
        idx = first[j] + (c if lateral < 0 else 0) + ki
        if j == m - 1:
            a = s - ki * spacing
            b = abs(lateral) - radius
            e = s - tip_s - radius
            if e * e + lateral * lateral < a * a + b * b:
                idx = T - 1
        nearest[i] = idx
    return nearest


@numba.njit(cache=True)
def _measure_kernel(P: np.ndarray, U: np.ndarray, links: np.ndarray, points: np.ndarray,
                    forces: np.ndarray, t_link: np.ndarray, t_s: np.ndarray,
                    t_side: np.ndarray, count: np.ndarray, first: np.ndarray,
                    spacing: float, radius: float,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The skin's reading of n contact forces, in one pass (``TaxelSkin.measure_at``).

    Each contact goes to its nearest taxel on its link (:func:`_nearest_kernel`); forces on
    one taxel are summed in contact order and the taxel measures the inward normal part.
    The arithmetic is the numpy reference's (tests/reference_taxels.py), operation for
    operation, so readings agree bit for bit; numpy spent ~100 µs a tick on call overhead
    for these few-element arrays.

    Returns:
        reading (T,) [N]; touched taxels in increasing index order (k,); their positions
        (k, 2) [m], outward normals (k, 2) and measured forces (k,) [N].
    """
    T = t_link.size
    n = links.size
    nearest = _nearest_kernel(P, U, links, points, T, t_s[T - 1], count, first, spacing,
                              radius)
    touched = np.unique(nearest)
    K = touched.size
    summed = np.zeros((K, 2))
    for i in range(n):
        r = np.searchsorted(touched, nearest[i])
        summed[r, 0] += forces[i, 0]
        summed[r, 1] += forces[i, 1]
    reading = np.zeros(T)
    pos = np.empty((K, 2))
    normal = np.empty((K, 2))
    f = np.empty(K)
    for r in range(K):
        t = touched[r]
        j = t_link[t]
        u0, u1 = U[j, 0], U[j, 1]
        side = t_side[t]
        if side == 0:
            n0, n1 = u0, u1
        else:
            n0, n1 = side * -u1, side * u0
        pos[r, 0] = P[j, 0] + t_s[t] * u0 + radius * n0
        pos[r, 1] = P[j, 1] + t_s[t] * u1 + radius * n1
        normal[r, 0], normal[r, 1] = n0, n1
        # The object pushes into the arm, against the outward normal.
        fr = max(0.0, -(summed[r, 0] * n0 + summed[r, 1] * n1))
        f[r] = fr
        reading[t] = fr
    return reading, touched, pos, normal, f


def _read_only_empty() -> Contacts:
    c = Contacts.empty()
    for a in (c.link, c.point, c.normal, c.force):
        a.setflags(write=False)
    return c


#: What a tick without contact reports, made once (Contacts.empty() is ~4 µs a tick); its
#: arrays are read-only, so no caller can change it for the next.
_NO_CONTACTS = _read_only_empty()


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
        return self.measure_at(*arm.link_frames(q), links, points, forces)

    def measure_at(
        self,
        P: np.ndarray,
        U: np.ndarray,
        links: np.ndarray,
        points: np.ndarray,
        forces: np.ndarray,
    ) -> tuple[np.ndarray, Contacts]:
        """:meth:`measure` with the arm's frames already computed.

        Args:
            P, U: joint positions (m+1, 2) [m] and unit link directions (m, 2), as
                :meth:`worlds.planar.arm.PlanarArm.link_frames` returns them.
            links, points, forces: as for :meth:`measure`.
        """
        if not len(links):
            return np.zeros(len(self)), _NO_CONTACTS
        reading, touched, pos, normal, f = _measure_kernel(
            P, U, np.asarray(links, dtype=np.int64), np.asarray(points, dtype=float),
            np.asarray(forces, dtype=float), self.link, self.s, self.side, self.count,
            self.first, self.spacing, self.radius)
        on = f > self.noise_threshold
        contacts = Contacts(
            link=self.link[touched[on]], point=pos[on], normal=normal[on], force=f[on],
            taxel=touched[on])
        return reading, contacts

    def nearest(
        self, arm: PlanarArm, q: np.ndarray, links: np.ndarray, points: np.ndarray
    ) -> np.ndarray:
        """Index of the nearest taxel on the same link for each point, shape (n,)."""
        P, U = arm.link_frames(q)
        return _nearest_kernel(P, U, np.asarray(links, dtype=np.int64).reshape(-1),
                               np.asarray(points, dtype=float).reshape(-1, 2), len(self),
                               float(self.s[-1]), self.count, self.first, self.spacing,
                               self.radius)
