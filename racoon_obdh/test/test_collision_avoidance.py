"""Two-control-point collision avoidance: gains, blend, control points, and the 10R corridor."""

from __future__ import annotations

import json
import math

import coal
import numpy as np
import pytest

from racoon_obdh.planning import collision_avoidance as ca

P = ca.AvoidanceParameters(0.10, 0.05, 0.02, 5.0)


def test_gains_follow_eq_4_33_and_4_35() -> None:
    assert ca.alpha_c(0.06, P) == 0.0 and ca.alpha_c(0.025, P) == pytest.approx(3.0)
    assert ca.alpha_d(0.12, P) == 0.0 and ca.alpha_d(0.05, P) == 1.0 and ca.alpha_d(0.075, P) == pytest.approx(0.5)
    assert ca.alpha_e(0.021, P) == 1.0 and ca.alpha_e(0.02, P) == 0.0


def test_the_blend_is_symmetric_and_ignores_points_beyond_the_influence_distance() -> None:
    a, b = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    assert np.allclose(ca.blend_control_points(a, 0.03, b, 0.03, 0.1), [0.5, 0.0, 0.0])
    assert np.allclose(ca.blend_control_points(a, 0.03, b, 0.07, 0.1), ca.blend_control_points(b, 0.07, a, 0.03, 0.1))
    assert np.allclose(ca.blend_control_points(a, 0.03, b, 0.2, 0.1), a)  # clamped, not a negative weight


def box(centre, size) -> ca.Obstacle:
    return ca.Obstacle("box", coal.Box(*size), coal.Transform3s(np.eye(3), np.array(centre, dtype=float)))


def test_control_points_of_a_link_above_a_face() -> None:
    obstacle = box((0.0, 0.0, 0.0), (1.0, 1.0, 0.2))  # top face at z = 0.1
    tilted = ca.Capsule(np.array([-0.2, 0.0, 0.15]), np.array([0.2, 0.0, 0.25]), 0.01)
    one = ca.control_point([tilted], obstacle, False, 0.1)
    assert one.distance == pytest.approx(0.04)  # lower end 0.05 above the face, minus the radius
    assert np.allclose(one.point, tilted.start) and np.allclose(one.normal, [0.0, 0.0, 1.0])
    two = ca.control_point([tilted], obstacle, True, 0.1)
    assert np.allclose(two.mpd, tilted.end)  # the far end along the normal
    assert two.mpd_distance == pytest.approx(0.14)
    assert np.allclose(two.point, tilted.start)  # the far end is beyond d_if: P0 = P1
    flat = ca.Capsule(np.array([-0.2, 0.0, 0.15]), np.array([0.2, 0.0, 0.16]), 0.01)
    two = ca.control_point([flat], obstacle, True, 0.1)
    # Both ends within d_if (0.04 and 0.05 m): P0 = (0.06·start + 0.05·end)/0.11, between them.
    assert two.point[0] == pytest.approx((0.06 * -0.2 + 0.05 * 0.2) / 0.11, abs=1e-6)


def test_a_link_inside_an_obstacle_escapes_outwards() -> None:
    """Overlapping (signed distance < 0), coal's nearest points cross over: the normal must still point out of
    the obstacle, or a damper along it pushes the link deeper (contact physics makes overlaps real)."""
    obstacle = box((0.0, 0.0, 0.0), (1.0, 1.0, 0.2))  # top face at z = 0.1
    for height, outside in ((0.13, True), (0.105, False)):  # 2 cm above the face; 0.5 cm into it (radius 1 cm)
        link = ca.Capsule(np.array([-0.2, 0.0, height]), np.array([0.2, 0.0, height]), 0.01)
        point = ca.control_point([link], obstacle, False, 0.1)
        assert (point.distance > 0) is outside
        assert np.allclose(point.normal, [0.0, 0.0, 1.0]), (height, point.normal)


def test_the_mpd_point_is_the_end_farthest_from_the_obstacle() -> None:
    # A link leaving the top face over its edge (x = 0.5) while sinking: the end beyond the edge is
    # lower along the face's normal but farther from the box, so it is Table 4.1's maximum.
    obstacle = box((0.0, 0.0, 0.0), (1.0, 1.0, 0.2))
    link = ca.Capsule(np.array([0.3, 0.0, 0.15]), np.array([0.7, 0.0, 0.12]), 0.01)
    two = ca.control_point([link], obstacle, True, 0.3)
    edge = np.array([0.5, 0.0, 0.1])
    axis = (link.end - link.start) / np.linalg.norm(link.end - link.start)
    foot = link.start + ((edge - link.start) @ axis) * axis  # the axis point nearest the edge
    assert two.distance == pytest.approx(np.linalg.norm(foot - edge) - 0.01, abs=1e-6)
    assert np.allclose(two.nearest, foot, atol=1e-6)
    assert np.allclose(two.mpd, link.end)
    assert two.mpd_distance == pytest.approx(math.hypot(0.2, 0.02) - 0.01, abs=1e-6)


def test_every_link_inside_the_influence_distance_has_its_own_control_point() -> None:
    obstacle = box((0.0, 0.0, 0.0), (1.0, 1.0, 0.2))  # top face at z = 0.1
    links = [
        ca.Capsule(np.array([-0.3, 0.0, 0.20]), np.array([-0.1, 0.0, 0.16]), 0.01),  # 0.05 at its lower end
        ca.Capsule(np.array([-0.1, 0.0, 0.16]), np.array([0.1, 0.0, 0.17]), 0.01),  # 0.05 at its start too
        ca.Capsule(np.array([0.1, 0.0, 0.17]), np.array([0.3, 0.0, 0.40]), 0.01),  # 0.06
        ca.Capsule(np.array([0.3, 0.0, 0.40]), np.array([0.4, 0.0, 0.50]), 0.01),  # 0.29: outside d_if
    ]
    inside = ca.control_points_inside(links, obstacle, True, 0.1)
    assert [p.link for p in inside] == [0, 1, 2]
    assert [p.distance for p in inside] == pytest.approx([0.05, 0.05, 0.06], abs=1e-6)
    assert ca.control_point(links, obstacle, True, 0.1).link in (0, 1)
    for point in inside:  # each blends its own link's nearest and farthest points
        link = links[point.link]
        assert any(np.allclose(point.mpd, end) for end in (link.start, link.end))


def test_the_escape_acts_in_the_null_space_of_the_primary_task() -> None:
    rng = np.random.default_rng(2)
    jacobian = rng.normal(size=(2, 6))
    point_jacobian = rng.normal(size=(3, 6))
    point = ca.ControlPoint(3, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.03, np.zeros(3), None, None)
    rate = ca.avoidance_velocities(jacobian, np.array([0.1, 0.0]), [point_jacobian], [point], P)
    assert np.allclose(jacobian @ rate, [0.1, 0.0])  # the primary task is untouched
    escape = point.normal @ point_jacobian @ rate
    assert escape == pytest.approx(ca.alpha_c(0.03, P) * P.nominal_speed)  # full homogeneous solution inside d_sr
    far = ca.ControlPoint(3, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.2, np.zeros(3), None, None)
    plain = ca.avoidance_velocities(jacobian, np.array([0.1, 0.0]), [point_jacobian], [far], P)
    assert np.allclose(plain, np.linalg.pinv(jacobian) @ [0.1, 0.0])
    unsafe = ca.ControlPoint(3, np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.01, np.zeros(3), None, None)
    cancelled = ca.avoidance_velocities(jacobian, np.array([0.1, 0.0]), [point_jacobian], [unsafe], P)
    assert np.allclose(jacobian @ cancelled, 0.0)  # α_e = 0: only the escape remains


def test_the_10r_corridor(tmp_path) -> None:
    from racoon_obdh.planning.repro_collision_10r import main

    assert main(["--out", str(tmp_path), "--layouts", "1"]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["none"]["min_distance"] < 0.0  # without avoidance the arm hits obstacle A
    for mode in ("one_point", "two_points"):
        assert metrics[mode]["min_distance"] >= metrics["d_uf"]
        assert metrics[mode]["task_error_difference_from_none_m"] < 1e-4  # avoidance in the null space
    assert "fig_layouts.png" in metrics["figures"]
    for name in metrics["figures"]:
        assert (tmp_path / name).stat().st_size > 20_000
    # The survey's layout collides without avoidance; its ratios are those of its runs.
    (layout,) = json.loads((tmp_path / "layouts.json").read_text())
    for policy in ("every_link", "closest_link"):
        runs = layout[policy]
        assert runs["ratio"] == pytest.approx(
            runs["two_points"]["max_joint_velocity_step"] / runs["one_point"]["max_joint_velocity_step"]
        )
        assert metrics["survey"][policy]["median_two_over_one_max_joint_velocity_step"] == pytest.approx(runs["ratio"])
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path), "--layouts", "-1"])
