"""Reference trajectories: eq. 5.55 boundary conditions, derivatives, and the capture subtasks converging."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from racoon_obdh.planning import trajectories as tr

THETA_0 = np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
THETA_1 = np.array([0.0, np.pi / 4, 0.0, 2 * np.pi / 5, 0.0, -np.pi / 6, 0.0])


def numeric_derivative(f, t, h=1e-6):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_quintic_meets_its_boundary_conditions_and_is_the_textbook_profile() -> None:
    unfold = tr.Quintic.between(THETA_0, THETA_1, 4.0)
    for t, expected in ((0.0, THETA_0), (4.0, THETA_1)):
        position, rate, acceleration = unfold(t)
        assert np.allclose(position, expected) and np.allclose(rate, 0) and np.allclose(acceleration, 0)
    s = 0.3
    assert np.allclose(unfold(1.2)[0], THETA_0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * (THETA_1 - THETA_0))
    assert np.allclose(numeric_derivative(lambda t: unfold(t)[0], 1.7), unfold(1.7)[1], atol=1e-7)
    assert np.allclose(numeric_derivative(lambda t: unfold(t)[1], 2.9), unfold(2.9)[2], atol=1e-6)
    assert np.allclose(unfold(9.0)[0], THETA_1)  # held after the end
    moving = tr.Quintic.between(np.zeros(2), np.ones(2), 2.0, start_rate=np.array([0.5, 0.0]))
    assert np.allclose(moving(0.0)[1], [0.5, 0.0])
    with pytest.raises(ValueError, match="duration"):
        tr.Quintic.between(THETA_0, THETA_1, 0.0)


def test_figure_eight_and_line_derivatives() -> None:
    centre = np.array([0.5, 0.0, 1.5])
    for t in (0.3, 2.1, 7.7):
        pos = lambda x: tr.figure_eight(x, centre, 0.2, 0.1, 10.0)[0]  # noqa: E731
        vel = lambda x: tr.figure_eight(x, centre, 0.2, 0.1, 10.0)[1]  # noqa: E731
        assert np.allclose(numeric_derivative(pos, t), vel(t), atol=1e-8)
        assert np.allclose(numeric_derivative(vel, t), tr.figure_eight(t, centre, 0.2, 0.1, 10.0)[2], atol=1e-7)
    assert np.allclose(tr.figure_eight(0.0, centre, 0.2, 0.1, 10.0)[0], centre)
    assert np.allclose(tr.figure_eight(5.0, centre, 0.2, 0.1, 10.0)[0], centre, atol=1e-12)  # crosses itself
    start, end = np.array([0.0, 0.0, 1.0]), np.array([0.3, 0.1, 1.2])
    assert np.allclose(tr.line(10.0, start, end, 10.0)[0], end) and np.allclose(
        tr.line(5.0, start, end, 10.0)[1] / 0.1875, end - start
    )


def test_quaternion_error_points_to_the_desired_rotation() -> None:
    rotation = pin.rpy.rpyToMatrix(0.2, -0.3, 0.5)
    assert np.allclose(tr.quaternion_error(rotation, rotation), 0.0)
    turned = pin.exp3(np.array([0.0, 0.0, 0.1]))
    assert np.allclose(tr.quaternion_error(np.eye(3), turned), [0.0, 0.0, np.sin(0.05)])
    assert np.allclose(tr.quaternion_error(np.eye(3), pin.exp3(np.array([0.0, 0.0, -0.1]))), [0, 0, -np.sin(0.05)])


def simulate_tool(phase: str, tool: pin.SE3, gains: tr.CaptureGains, seconds: float = 12.0) -> tuple[pin.SE3, pin.SE3]:
    """A free-flying tool frame driven by the commanded twist after a tumbling capture frame."""
    capture = pin.SE3(pin.rpy.rpyToMatrix(0.3, 0.2, -0.4), np.array([1.0, 0.2, 0.5]))
    capture_twist = np.concatenate([np.array([0.002, 0.0, -0.001]), np.radians([0.5, 2.0, 1.0])])
    dt = 0.01
    for _ in range(int(seconds / dt)):
        twist = tr.capture_point_twist(tool, capture, capture_twist, phase, gains)
        tool = pin.SE3(pin.exp3(twist[3:] * dt) @ tool.rotation, tool.translation + twist[:3] * dt)
        capture = pin.SE3(
            pin.exp3(capture_twist[3:] * dt) @ capture.rotation, capture.translation + capture_twist[:3] * dt
        )
    return tool, capture


def test_align_puts_the_tool_on_the_approach_axis_facing_the_target() -> None:
    gains = tr.CaptureGains(1.0, 1.0, approach_axis=2, standoff=0.15)
    start = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.5, 0.0), np.array([0.6, -0.1, 0.4]))
    tool, capture = simulate_tool("align", start, gains)
    axis = capture.rotation[:, 2]
    offset = tool.translation - capture.translation
    lateral = offset - (offset @ axis) * axis
    assert np.linalg.norm(lateral) < 2e-3  # on the approach axis (feed-forward lag only)
    assert np.degrees(np.arccos(np.clip(tool.rotation[:, 2] @ axis, -1, 1))) < 0.5


def test_close_in_makes_the_frames_coincide() -> None:
    gains = tr.CaptureGains(1.0, 1.0)
    start = pin.SE3(pin.rpy.rpyToMatrix(0.2, 0.4, -0.1), np.array([0.8, 0.1, 0.3]))
    tool, capture = simulate_tool("close_in", start, gains)
    assert np.linalg.norm(tool.translation - capture.translation) < 1e-3
    assert np.degrees(np.linalg.norm(pin.log3(tool.rotation.T @ capture.rotation))) < 0.2
    with pytest.raises(ValueError, match="unknown capture subtask"):
        tr.capture_point_twist(tool, capture, np.zeros(6), "grab", gains)


def test_capture_errors_split_the_align_and_close_in_errors() -> None:
    """The tool 0.15 m before the capture point on its approach axis (z), 3 mm to the side, turned 10° about x."""
    capture = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 1.0), np.array([0.1, 0.4, 1.7]))
    local = pin.SE3(pin.rpy.rpyToMatrix(np.radians(10.0), 0.0, 0.0), np.array([0.003, 0.0, -0.15]))
    errors = tr.CaptureErrors.of(capture * local, capture, approach_axis=2)
    np.testing.assert_allclose(errors.offset, [0.003, 0.0, -0.15], atol=1e-12)
    assert errors.lateral == pytest.approx(0.003, abs=1e-12)
    assert errors.distance == pytest.approx(math.hypot(0.003, 0.15), abs=1e-12)
    assert errors.axis_angle_deg == pytest.approx(10.0, abs=1e-9) and errors.angle_deg == pytest.approx(10.0, abs=1e-9)
