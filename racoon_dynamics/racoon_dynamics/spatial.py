"""Small 3-vector helpers of the spatial notation (thesis §3.2), fast for single vectors.

``numpy.cross`` costs ~30–50 µs a call through its axis handling; these cost ~1 µs.
"""

from __future__ import annotations

import numpy as np


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) of eq. 3.3: S(a) b = a × b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for two 3-vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
