"""The spatial helpers give numpy's numbers to the bit, faster."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from racoon_dynamics.spatial import cross, cross_rows, exp3_rows, log3_rows, norm, row_norms, symmetric_from_upper


def test_the_helpers_agree_with_numpy_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=3), rng.normal(size=3)
    assert np.array_equal(cross(a, b), np.cross(a, b))
    rows_a, rows_b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    assert np.array_equal(
        cross_rows(rows_a, rows_b), np.array([cross(x, y) for x, y in zip(rows_a, rows_b, strict=True)])
    )
    assert norm(a) == float(np.sqrt(a @ a))


def test_the_symmetric_matrix_mirrors_the_upper_triangle_and_leaves_its_input() -> None:
    rng = np.random.default_rng(4)
    for n in (6, 13):
        upper = np.triu(rng.normal(size=(n, n))) + np.tril(rng.normal(size=(n, n)), -1)  # garbage below, as CRBA
        before = upper.copy()
        result = symmetric_from_upper(upper)
        assert np.array_equal(result, np.triu(upper) + np.triu(upper, 1).T)
        assert np.array_equal(upper, before)  # a copy: CRBA's data.M is not touched


def test_the_row_helpers_are_their_one_row_helpers_row_by_row() -> None:
    rng = np.random.default_rng(5)
    turns = rng.normal(size=(7, 3))
    # (einsum's sum of squares may round its last bit otherwise than a @ a: within 1e-15, relative)
    np.testing.assert_allclose(row_norms(turns), np.array([norm(turn) for turn in turns]), rtol=1e-15, atol=0.0)
    rotations = exp3_rows(turns)
    assert np.array_equal(rotations, np.array([pin.exp3(turn) for turn in turns]))
    assert np.array_equal(log3_rows(rotations), np.array([pin.log3(rotation) for rotation in rotations]))
    assert exp3_rows(np.zeros((0, 3))).shape == (0, 3, 3) and log3_rows(np.zeros((0, 3, 3))).shape == (0, 3)
