"""Small dense matrix arithmetic for the controllers' ``numba`` kernels.

The MPC's matrices are tiny (3 to 9 rows). Inside a kernel a BLAS call costs more in
overhead than its few hundred multiply-adds, and ``scipy.linalg.expm`` cannot be called at
all, so the two operations the kernels need are written here:

- :func:`matmul`: C = A B by three loops (BLAS for the larger products of a 7-joint arm).
- :func:`expm`: e^A by scaling and squaring with the degree-13 Padé approximant, the
  algorithm of Higham (2005), "The scaling and squaring method for the matrix exponential
  revisited", SIAM J. Matrix Anal. Appl. 26(4), the one ``scipy.linalg.expm`` uses for
  matrices of large norm. The paper likewise used a Padé approximation (§3.2).
  ``tests/test_smallmat.py`` checks it against scipy.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["expm", "matmul"]

#: Coefficients b_0..b_13 of the [13/13] Padé approximant of e^x (Higham 2005, Table 2.3).
PADE13 = np.array([
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0,
])
#: Largest 1-norm for which the degree-13 approximant is accurate to double precision
#: without scaling, θ_13 (Higham 2005, Table 2.3).
THETA13 = 5.371920351148152


#: From this size on in every dimension (rows, inner, columns) :func:`matmul` calls BLAS:
#: a 7-joint arm's 21 × 21 exponential costs 3× less so. Below it, the loops: every
#: product of the planar 3-joint arm (at most 9 in one of its dimensions, 2 or 3 inner)
#: stays the loops' arithmetic, bit for bit that of its stored trials.
BLAS_MIN_DIM = 10


@numba.njit(cache=True)
def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A B for A (r, k) and B (k, c), any memory layout."""
    r, k = A.shape
    c = B.shape[1]
    if min(r, k, c) >= BLAS_MIN_DIM:
        return np.dot(np.ascontiguousarray(A), np.ascontiguousarray(B))
    out = np.zeros((r, c))
    for i in range(r):
        for l in range(k):
            a = A[i, l]
            if a != 0.0:
                for j in range(c):
                    out[i, j] += a * B[l, j]
    return out


@numba.njit(cache=True)
def expm(A: np.ndarray) -> np.ndarray:
    """e^A of a square matrix (n, n) by scaling and squaring with the [13/13] Padé
    approximant: A is scaled by 2^-s so that ‖A‖₁ ≤ θ_13, r_13(A/2^s) is formed from the even
    powers A², A⁴, A⁶, and squared s times."""
    n = A.shape[0]
    norm = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            col += abs(A[i, j])
        norm = max(norm, col)
    s = 0
    if norm > THETA13:
        s = int(np.ceil(np.log2(norm / THETA13)))
    X = A / 2.0**s
    b = PADE13
    X2 = matmul(X, X)
    X4 = matmul(X2, X2)
    X6 = matmul(X2, X4)
    eye = np.eye(n)
    U = matmul(X, matmul(X6, b[13] * X6 + b[11] * X4 + b[9] * X2)
               + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * eye)
    V = matmul(X6, b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 \
        + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        R = matmul(R, R)
    return R
