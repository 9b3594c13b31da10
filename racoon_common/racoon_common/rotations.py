"""Rotation matrix → quaternion, the one way every package makes it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def quaternion_of(rotation: np.ndarray) -> pin.Quaternion:
    """The unit quaternion of a 3×3 rotation matrix (Eigen's order for ``coeffs()``: x, y, z, w).

    Why not ``pin.Quaternion(rotation)`` directly: eigenpy 3.13 leaks about 80 bytes per call when
    the matrix is a C-ordered (row-major) numpy array — the column-major copy it makes for its
    ``Eigen::Ref<const Matrix3>`` argument is never freed; a column-major array is mapped, not
    copied. At 100 Hz that was the whole of the dynamics node's soak growth (0.46 MiB/min,
    bench/soak.py), and part of the OBDH's.
    """
    return pin.Quaternion(np.asfortranarray(rotation, dtype=float))
