"""quaternion_of: the same rotation as Pinocchio's, and no memory kept per call (eigenpy's leak)."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin

from racoon_common.processes import resident_bytes
from racoon_common.rotations import quaternion_of


def test_the_quaternion_is_the_rotation() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        rotation = pin.exp3(rng.normal(size=3))
        quaternion = quaternion_of(np.ascontiguousarray(rotation))
        np.testing.assert_allclose(quaternion.toRotationMatrix(), rotation, atol=1e-12)
        assert abs(quaternion.norm() - 1.0) < 1e-12


def test_no_memory_is_kept_per_call() -> None:
    # pin.Quaternion(C-ordered matrix) keeps ~80 B a call: 50 000 calls would be ~4 MB.
    rotation = np.ascontiguousarray(pin.utils.rotate("z", 0.3))
    assert rotation.flags.c_contiguous and not rotation.flags.f_contiguous
    for _ in range(1000):
        quaternion_of(rotation)
    before = resident_bytes(os.getpid())
    for _ in range(50_000):
        quaternion_of(rotation)
    assert resident_bytes(os.getpid()) - before < 1_000_000
