"""Small 3-vector helpers of the spatial notation (thesis §3.2), fast for single vectors.

``numpy.cross`` costs ~30–50 µs a call through its axis handling, ``numpy.linalg.norm`` ~5 µs through its
dispatch; these cost ~1 µs, with the same arithmetic (the same numbers to the bit). So does the symmetric mass
matrix from CRBA's upper triangle.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) of eq. 3.3: S(a) b = a × b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for two 3-vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """aᵢ × bᵢ for each row i of two m × 3 arrays (``cross``'s arithmetic, row-wise)."""
    result = np.empty_like(a)
    result[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    result[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    result[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return result


def row_norms(a: np.ndarray) -> np.ndarray:
    """|aᵢ| for each row i of an m × 3 array (``norm``'s sqrt(a·a), row-wise)."""
    return np.sqrt(np.einsum("ij,ij->i", a, a))


def exp3_rows(turns: np.ndarray) -> np.ndarray:
    """exp(S(θᵢ nᵢ)) for each row of an m × 3 array of rotation vectors (m × 3 × 3), by ``pinocchio.exp3``
    (~0.4 µs a row: cheaper than Rodrigues' formula in numpy's array operations at a blend's ~25 rows)."""
    return np.array([pin.exp3(turn) for turn in turns]).reshape(len(turns), 3, 3)


def log3_rows(rotations: np.ndarray) -> np.ndarray:
    """log(Rᵢ) for each of an m × 3 × 3 array of rotations (m × 3, θ ∈ [0, π]), by ``pinocchio.log3``."""
    return np.array([pin.log3(rotation) for rotation in rotations]).reshape(len(rotations), 3)


def symmetric_from_upper(upper: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose upper triangle is ``upper``'s (Pinocchio's CRBA fills only that one): a copy
    with the strict lower triangle mirrored, ~6 µs against ``triu(M) + triu(M, 1)ᵀ``'s ~27 µs at 13 × 13; the
    same numbers to the bit."""
    result = np.array(upper)
    lower = _strict_lower(result.shape[0])
    result[lower] = result.T[lower]
    return result


@functools.cache
def _strict_lower(n: int) -> tuple[np.ndarray, np.ndarray]:
    rows, columns = np.tril_indices(n, -1)
    rows.flags.writeable = columns.flags.writeable = False  # shared by every call
    return rows, columns


def norm(a: np.ndarray) -> float:
    """|a| of a vector: ``numpy.linalg.norm``'s own sqrt(a·a), without its dispatch."""
    return math.sqrt(a @ a)
