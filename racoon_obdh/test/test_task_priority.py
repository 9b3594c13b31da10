"""Chapter 4's inverse kinematics: projector algebra, STR and DLS limits, priority, the 3R results."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from racoon_obdh.planning import task_priority as tp
from racoon_obdh.planning.planar import PlanarArm, solve_position
from racoon_obdh.planning.repro_str_dls import HELD_AT_SIGMA_UF

ARM = PlanarArm((0.35, 0.35, 0.26))
RNG = np.random.default_rng(11)


def test_null_space_projector_is_symmetric_idempotent_and_annihilates_j() -> None:
    for _ in range(20):
        jacobian = RNG.normal(size=(2, 5))
        projector = tp.null_space_projector(jacobian)
        assert np.allclose(projector, projector.T, atol=1e-12)
        assert np.allclose(projector @ projector, projector, atol=1e-12)
        assert np.allclose(jacobian @ projector, 0.0, atol=1e-12)


def test_pseudo_inverse_of_a_rank_deficient_matrix() -> None:
    jacobian = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]])
    inverse = tp.pseudo_inverse(jacobian)
    assert np.allclose(inverse, np.linalg.pinv(jacobian))


def test_str_is_the_plain_pseudo_inverse_far_from_singularities() -> None:
    theta = np.array([0.3, 1.2, -0.8])  # σ_min well above σ_if
    task = tp.Task(ARM.position_jacobian, np.array([0.1, -0.05]))
    plain = tp.prioritized_velocities(theta, [task], "pinv")
    reconstructed = tp.prioritized_velocities(theta, [task], "str")
    assert plain.levels[0].sigma_min > 0.05
    assert np.allclose(plain.joint_rate, reconstructed.joint_rate)
    assert not reconstructed.levels[0].reconstructed
    assert np.allclose(plain.joint_rate, np.linalg.pinv(ARM.position_jacobian(theta)) @ task.rate)


def test_dls_is_the_pseudo_inverse_above_its_threshold_and_damped_below() -> None:
    jacobian = np.diag([1.0, 0.2])
    assert np.allclose(tp.dls_inverse(jacobian, tp.DLSParameters(0.05, 0.1)), np.linalg.pinv(jacobian))
    near = np.diag([1.0, 0.01])
    damped = tp.dls_inverse(near, tp.DLSParameters(0.05, 0.1))
    lam2 = (1 - (0.01 / 0.05) ** 2) * 0.01
    assert damped[1, 1] == pytest.approx(0.01 / (0.01**2 + lam2))
    assert damped[0, 0] == pytest.approx(1.0)  # only the smallest singular value is damped


def test_turning_parameters() -> None:
    p = tp.STRParameters(0.05, 0.02, 20.0)
    assert tp.alpha_v(0.06, p) == 0.0 and tp.alpha_v(0.02, p) == 1.0 and tp.alpha_v(0.035, p) == pytest.approx(0.5)
    assert tp.alpha_h(0.03, p) == 0.0 and tp.alpha_h(0.01, p) == pytest.approx(0.2)


def test_str_removes_the_approach_and_pushes_out() -> None:
    p = tp.STRParameters(0.05, 0.02, 20.0)
    u = np.array([1.0, 0.0])  # out of the singularity along +x
    toward = np.array([-0.3, 0.2])
    assert np.allclose(tp.singular_task_reconstruction(toward, u, 0.01, p), [0.2, 0.2])  # −x removed, +α_h
    away = np.array([0.3, 0.2])
    assert np.allclose(tp.singular_task_reconstruction(away, u, 0.03, p), away)  # leaving: untouched


def test_the_minor_direction_points_out_of_the_singularity() -> None:
    theta = np.array([0.0, 0.05, 0.05])  # nearly stretched along x
    u, _s, vt = np.linalg.svd(ARM.position_jacobian(theta))
    direction = tp.oriented_minor_direction(lambda h: ARM.position_jacobian(theta + h * vt[-1]), u[:, -1], vt[-1])
    assert direction[0] < -0.9  # pulling the hand in (−x) bends the arm: σ_min grows


def test_the_second_task_lives_in_the_first_tasks_null_space() -> None:
    theta = np.array([0.4, 0.9, -0.5])
    position = tp.Task(ARM.position_jacobian, np.array([0.05, 0.02]))
    orientation = tp.Task(ARM.orientation_jacobian, np.array([0.7]))
    alone = tp.prioritized_velocities(theta, [position], "pinv")
    both = tp.prioritized_velocities(theta, [position, orientation], "pinv")
    jacobian = ARM.position_jacobian(theta)
    assert np.allclose(jacobian @ both.joint_rate, position.rate)  # priority 1 exact with the second task
    assert np.allclose(jacobian @ alone.joint_rate, position.rate)
    assert ARM.orientation_jacobian(theta) @ both.joint_rate == pytest.approx([0.7])  # feasible here: exact too
    # What the levels leave free: the primary task's null space alone, nothing once the 3R arm has both.
    assert np.allclose(alone.null_space, tp.null_space_projector(jacobian), atol=1e-12)
    assert np.allclose(both.null_space, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="unknown inverse kinematics method"):
        tp.prioritized_velocities(theta, [position], "newton")


def test_planar_jacobian_matches_finite_differences() -> None:
    theta = np.array([0.2, -0.7, 1.1])
    numeric = np.column_stack(
        [(ARM.end_effector(theta + h) - ARM.end_effector(theta - h)) / 2e-7 for h in np.eye(3) * 1e-7]
    )
    assert np.allclose(ARM.position_jacobian(theta), numeric, atol=1e-7)
    solved = solve_position(ARM, np.array([0.5, 0.2]), theta, orientation=math.pi / 2)
    assert np.allclose(ARM.end_effector(solved), [0.5, 0.2]) and ARM.orientation(solved) == pytest.approx(math.pi / 2)


def test_str_dls_single_reproduces_the_thesis(tmp_path) -> None:
    from racoon_obdh.planning.repro_str_dls import main_single

    assert main_single(["--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert HELD_AT_SIGMA_UF[0] <= metrics["str"]["min_sigma"] <= HELD_AT_SIGMA_UF[1]  # held near σ_uf
    assert metrics["dls"]["min_sigma"] < HELD_AT_SIGMA_UF[0]  # DLS lets it fall
    assert metrics["dls_over_str_peak_joint_speed_near_singularity"] >= 2.0  # thesis: about 4
    assert metrics["str"]["final_task_error"] < 1e-4 and metrics["dls"]["final_task_error"] < 1e-4
    assert (tmp_path / metrics["figure"]).stat().st_size > 20_000


def test_sns_keeps_a_rate_within_its_bounds_unchanged() -> None:
    jacobian, rate = RNG.normal(size=(6, 7)), RNG.normal(size=7) * 0.1
    result = tp.saturate_in_null_space(jacobian, rate, -np.ones(7), np.ones(7))
    assert np.array_equal(result.joint_rate, rate)
    assert result.scale == 1.0 and result.saturated == ()


def test_sns_holds_a_joint_at_its_bound_and_gives_its_share_to_the_others() -> None:
    """One joint over its bound, the others free: the same task rate, where clipping that joint bends it."""
    for _ in range(20):
        jacobian, rate = RNG.normal(size=(6, 7)), RNG.normal(size=7)
        joint = int(np.argmax(np.abs(rate)))
        lower, upper = -np.full(7, 1e3), np.full(7, 1e3)
        (upper if rate[joint] > 0 else lower)[joint] = 0.3 * rate[joint]
        result = tp.saturate_in_null_space(jacobian, rate, lower, upper)
        assert result.saturated == (joint,) and result.scale == pytest.approx(1.0)
        assert result.joint_rate[joint] == pytest.approx(0.3 * rate[joint])
        task = jacobian @ rate
        assert np.allclose(jacobian @ result.joint_rate, task, atol=1e-10)
        bent = jacobian @ np.clip(rate, lower, upper)  # what a controller's joint limits make of it
        assert math.acos(bent @ task / np.linalg.norm(bent) / np.linalg.norm(task)) > 0.01


def test_sns_scales_a_task_that_does_not_fit_and_keeps_its_direction() -> None:
    for _ in range(50):
        jacobian, rate = RNG.normal(size=(6, 7)), RNG.normal(size=7)
        lower, upper = -np.abs(RNG.normal(size=7)) * 0.3, np.abs(RNG.normal(size=7)) * 0.3
        result = tp.saturate_in_null_space(jacobian, rate, lower, upper)
        assert np.all(result.joint_rate >= lower - 1e-9) and np.all(result.joint_rate <= upper + 1e-9)
        assert 0.0 <= result.scale <= 1.0
        assert np.allclose(jacobian @ result.joint_rate, result.scale * (jacobian @ rate), atol=1e-9)
    with pytest.raises(ValueError, match="lower ≤ 0 ≤ upper"):
        tp.saturate_in_null_space(np.eye(2), np.ones(2), np.array([0.1, -1.0]), np.ones(2))


def test_sns_keeping_escape_keeps_bounds_direction_and_the_escape_at_the_tasks_share() -> None:
    """Random 6×7 tasks with one escape row: plain SNS turns the escape back in many; this never does."""
    reversed_by_sns = 0
    for _ in range(200):
        jacobian, escape, rate = RNG.normal(size=(6, 7)), RNG.normal(size=(1, 7)), RNG.normal(size=7)
        lower, upper = -np.abs(RNG.normal(size=7)) * 0.3, np.abs(RNG.normal(size=7)) * 0.3
        if (escape @ rate)[0] <= 0.0:
            rate = rate + escape[0] * (1.0 - (escape @ rate)[0]) / float(escape[0] @ escape[0])  # it escapes
        plain = tp.saturate_in_null_space(jacobian, rate, lower, upper)
        reversed_by_sns += int((escape @ plain.joint_rate)[0] < 0.0)
        kept = tp.saturate_keeping_escape(jacobian, escape, rate, lower, upper)
        assert np.all(kept.joint_rate >= lower - 1e-9) and np.all(kept.joint_rate <= upper + 1e-9)
        assert 0.0 <= kept.scale <= 1.0
        assert np.allclose(jacobian @ kept.joint_rate, kept.scale * (jacobian @ rate), atol=1e-7)
        assert (escape @ kept.joint_rate)[0] >= kept.scale * (escape @ rate)[0] - 1e-7
        # The largest such share: the escape's rows as equalities (stacked SNS) can only do as well or worse.
        stacked = tp.saturate_in_null_space(np.vstack([jacobian, escape]), rate, lower, upper)
        assert kept.scale >= stacked.scale - 1e-7
    assert reversed_by_sns > 20  # the premise: plain SNS does turn escapes back


def test_sns_keeping_escape_refuses_bounds_without_zero() -> None:
    with pytest.raises(ValueError, match="lower ≤ 0 ≤ upper"):
        tp.saturate_keeping_escape(np.eye(2), np.ones((1, 2)), np.ones(2), np.array([0.1, -1.0]), np.ones(2))


def test_sns_near_a_singularity_of_the_whole_arm_still_saturates_instead_of_stopping() -> None:
    """The σ_uf floor on the free joints applies once a joint is held: an arm whose own σ_min is below it,
    a rate over one joint's bound, still gets the share the free joints can give (not zero)."""
    jacobian = np.array([[1.0, 0.0, 0.0], [0.0, 0.01, 0.01]])  # σ_min ≈ 0.014 < σ_uf = 0.02
    rate = np.array([2.0, 0.0, 0.0])  # joint 1 over its bound of 1
    lower, upper = -np.ones(3), np.ones(3)
    result = tp.saturate_in_null_space(jacobian, rate, lower, upper, min_singular_value=0.02)
    assert result.scale == pytest.approx(0.5) and np.allclose(jacobian @ result.joint_rate, 0.5 * jacobian @ rate)
