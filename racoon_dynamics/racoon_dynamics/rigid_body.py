"""Torque-free rigid body: the tumbling target (docs/architecture.md §6, thesis §5.5.4).

The state carries the inertial angular momentum ``L`` instead of the body rate: with no external
torque ``L`` is constant, so it is conserved to round-off by construction, and the body rate is
derived from it, ω_body = I⁻¹ Rᵀ L. Only the attitude is integrated, Ṙ = R [ω_body]×, with a
fourth-order Runge–Kutta–Munthe-Kaas scheme on SO(3) (Iserles et al., 2000): every stage moves
along the exponential map, so R stays a rotation and the quaternion stays unit. Kinetic energy
½ Lᵀ R I⁻¹ Rᵀ L is conserved to the scheme's order (measured: test_rigid_body.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_dynamics.spatial import cross


def dexp_inv(omega: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """φ̇ for R = R₀ exp(φ) moving with body rate ω: dexp⁻¹ of so(3), truncated at RKMK4's order."""
    phi_x_omega = cross(phi, omega)
    return omega + 0.5 * phi_x_omega + cross(phi, phi_x_omega) / 12.0


@dataclass
class RigidBodyState:
    position: np.ndarray  # centre of mass in world [m]
    rotation: np.ndarray  # body → world rotation matrix
    velocity: np.ndarray  # centre-of-mass velocity in world [m/s]
    angular_momentum: np.ndarray  # about the centre of mass, in world [N·m·s]

    def copy(self) -> RigidBodyState:
        return RigidBodyState(
            self.position.copy(), self.rotation.copy(), self.velocity.copy(), self.angular_momentum.copy()
        )


class TorqueFreeBody:
    """A rigid body with mass ``mass`` and body-frame inertia ``inertia`` about its centre of mass."""

    def __init__(self, mass: float, inertia: np.ndarray) -> None:
        self.mass = float(mass)
        self.inertia = np.asarray(inertia, dtype=float)
        self.inertia_inv = np.linalg.inv(self.inertia)

    def state_from_rate(
        self, position: np.ndarray, rotation: np.ndarray, velocity: np.ndarray, omega_world: np.ndarray
    ) -> RigidBodyState:
        angular_momentum = rotation @ self.inertia @ rotation.T @ np.asarray(omega_world, dtype=float)
        return RigidBodyState(
            np.array(position, dtype=float), np.array(rotation, dtype=float), np.array(velocity, dtype=float),
            angular_momentum,
        )  # fmt: skip

    def body_rate(self, rotation: np.ndarray, angular_momentum: np.ndarray) -> np.ndarray:
        return self.inertia_inv @ (rotation.T @ angular_momentum)

    def world_rate(self, state: RigidBodyState) -> np.ndarray:
        return state.rotation @ self.body_rate(state.rotation, state.angular_momentum)

    def kinetic_energy(self, state: RigidBodyState) -> float:
        omega_body = self.body_rate(state.rotation, state.angular_momentum)
        return 0.5 * self.mass * float(state.velocity @ state.velocity) + 0.5 * float(
            omega_body @ self.inertia @ omega_body
        )

    def step(self, state: RigidBodyState, dt: float) -> RigidBodyState:
        """Advance ``dt`` seconds: straight-line centre of mass, RKMK4 attitude, L unchanged."""
        rotation, momentum = state.rotation, state.angular_momentum

        def rate(phi: np.ndarray) -> np.ndarray:
            return self.body_rate(rotation @ pin.exp3(phi), momentum)

        k1 = dt * rate(np.zeros(3))
        k2 = dt * dexp_inv(rate(0.5 * k1), 0.5 * k1)
        k3 = dt * dexp_inv(rate(0.5 * k2), 0.5 * k2)
        k4 = dt * dexp_inv(rate(k3), k3)
        phi = (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        return RigidBodyState(
            state.position + dt * state.velocity, rotation @ pin.exp3(phi), state.velocity.copy(), momentum.copy()
        )
