"""The skin's numpy implementation, kept as the reference the numba kernel is checked
against (worlds/planar/taxels.py's ``_measure_kernel``; it was the skin until the kernel replaced
it for speed). Test-only."""

from __future__ import annotations

import numpy as np

from worlds.planar.taxels import TaxelSkin


def nearest(skin: TaxelSkin, P: np.ndarray, U: np.ndarray, links: np.ndarray,
            points: np.ndarray) -> np.ndarray:
    """Nearest taxel on the same link for each point, shape (n,)."""
    u = U[links]
    d = points - P[links]
    s = d[:, 0] * u[:, 0] + d[:, 1] * u[:, 1]
    lateral = d[:, 1] * u[:, 0] - d[:, 0] * u[:, 1]
    count = skin.count[links]
    k = np.clip(np.rint(s / skin.spacing), 0, count - 1).astype(int)
    right = lateral < 0
    idx = skin.first[links] + right * count + k
    last = links == len(U) - 1
    if last.any():
        d_side = (s - k * skin.spacing) ** 2 + (np.abs(lateral) - skin.radius) ** 2
        d_tip = (s - skin.s[-1] - skin.radius) ** 2 + lateral**2
        idx = np.where(last & (d_tip < d_side), len(skin) - 1, idx)
    return idx


def frames_of(skin: TaxelSkin, P: np.ndarray, U: np.ndarray,
              idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and outward normals of the taxels ``idx``, each (k, 2)."""
    link = skin.link[idx]
    u = U[link]
    side = skin.side[idx]
    left = np.column_stack([-u[:, 1], u[:, 0]])
    normal = np.where((side == 0)[:, None], u, side[:, None] * left)
    pos = P[link] + skin.s[idx][:, None] * u + skin.radius * normal
    return pos, normal


def measure(skin: TaxelSkin, P: np.ndarray, U: np.ndarray, links: np.ndarray,
            points: np.ndarray, forces: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Reading (T,), touched taxels, their positions, normals and forces (all of them,
    above the noise threshold or not)."""
    reading = np.zeros(len(skin))
    idx = nearest(skin, P, U, links, points)
    if idx.size == 1:
        touched, summed = idx, np.asarray(forces, dtype=float)
    else:
        touched, inverse = np.unique(idx, return_inverse=True)
        summed = np.zeros((touched.size, 2))
        np.add.at(summed, inverse, forces)
    pos, normal = frames_of(skin, P, U, touched)
    f = np.maximum(0.0, -np.einsum("tk,tk->t", summed, normal))
    reading[touched] = f
    return reading, touched, pos, normal, f
