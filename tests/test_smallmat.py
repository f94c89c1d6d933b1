"""The kernels' small-matrix helpers against numpy and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from controllers.smallmat import expm, matmul


@pytest.mark.parametrize("n", [1, 2, 5, 9, 12])
@pytest.mark.parametrize("scale", [1e-3, 0.1, 1.0, 5.0, 30.0, 100.0])
def test_expm_matches_scipy(n: int, scale: float) -> None:
    """Norms below and far above θ_13 (no scaling, up to ~7 squarings)."""
    rng = np.random.default_rng([n, int(scale * 1000)])
    A = rng.normal(size=(n, n)) * scale / np.sqrt(n)
    E = scipy_expm(A)
    np.testing.assert_allclose(expm(A), E, rtol=0, atol=1e-11 * np.abs(E).max())


def test_expm_closed_forms() -> None:
    """e^{[[0, t], [-t, 0]]} is a rotation by t; a nilpotent matrix's series stops."""
    t = 2.5
    R = expm(np.array([[0.0, t], [-t, 0.0]]))
    np.testing.assert_allclose(R, [[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]],
                               atol=1e-14)
    N = np.array([[0.0, 1.0, 2.0], [0.0, 0.0, 3.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(expm(N), np.eye(3) + N + N @ N / 2, atol=1e-14)


def test_matmul_matches_numpy_for_any_layout() -> None:
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(4, 7)), rng.normal(size=(9, 5))
    np.testing.assert_allclose(matmul(A, B[:7]), A @ B[:7], atol=1e-14)
    np.testing.assert_allclose(matmul(A.T.copy().T, B[1:8:1]), A @ B[1:8], atol=1e-14)
    np.testing.assert_allclose(matmul(A[:, ::2], B[:4]), A[:, ::2] @ B[:4], atol=1e-14)
