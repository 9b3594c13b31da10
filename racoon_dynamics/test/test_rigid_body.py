"""The torque-free target: exact conservation, unit quaternions, and the right motion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from racoon_common.rotations import quaternion_of
from racoon_dynamics.rigid_body import TorqueFreeBody

DEFAULT_OMEGA = np.radians([0.5, 2.0, 1.0])


def test_momentum_energy_and_attitude_stay_exact_over_60_s(target) -> None:
    body = TorqueFreeBody(target.mass, target.inertia)
    rotation = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)
    state = body.state_from_rate(np.zeros(3), rotation, np.array([0.01, 0.0, 0.0]), rotation @ DEFAULT_OMEGA)
    momentum, energy = state.angular_momentum.copy(), body.kinetic_energy(state)
    for _ in range(6000):  # 60 s at the control period
        state = body.step(state, 0.01)
        assert np.linalg.norm(state.angular_momentum - momentum) <= 1e-10 * np.linalg.norm(momentum)
        assert abs(body.kinetic_energy(state) - energy) <= 1e-10 * energy
        quaternion = quaternion_of(state.rotation)
        assert abs(quaternion.norm() - 1.0) < 1e-12
    assert np.allclose(state.position, [0.6, 0.0, 0.0])


def test_the_motion_matches_a_tight_reference_solution(target) -> None:
    """Euler's equations and quaternion kinematics by scipy at rtol 1e-12, on a fast tumble."""
    body = TorqueFreeBody(target.mass, target.inertia)
    omega_body = np.array([0.3, 1.5, 0.4])  # near the intermediate axis: a demanding tumble
    inertia, inertia_inv = target.inertia, np.linalg.inv(target.inertia)

    def rates(_t: float, x: np.ndarray) -> np.ndarray:
        w, quaternion = x[:3], x[3:]
        w_dot = inertia_inv @ (-np.cross(w, inertia @ w))
        qx, qy, qz, qw = quaternion
        omega = np.array([[qw, -qz, qy], [qz, qw, -qx], [-qy, qx, qw], [-qx, -qy, -qz]])
        return np.concatenate([w_dot, 0.5 * omega @ w])

    reference = solve_ivp(rates, (0.0, 20.0), np.concatenate([omega_body, [0, 0, 0, 1.0]]), rtol=1e-12, atol=1e-12)
    qx, qy, qz, qw = reference.y[3:, -1] / np.linalg.norm(reference.y[3:, -1])
    expected = pin.Quaternion(qw, qx, qy, qz).toRotationMatrix()
    state = body.state_from_rate(np.zeros(3), np.eye(3), np.zeros(3), omega_body)
    for _ in range(2000):
        state = body.step(state, 0.01)
    attitude_error = np.linalg.norm(pin.log3(expected.T @ state.rotation))
    assert attitude_error < 1e-6, attitude_error
    assert np.allclose(body.body_rate(state.rotation, state.angular_momentum), reference.y[:3, -1], atol=1e-6)
