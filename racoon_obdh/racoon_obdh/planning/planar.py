"""Planar n-revolute arms, the verification cases of thesis ch. 4 (3R of §4.2.4, 10R of §4.3.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlanarArm:
    lengths: tuple[float, ...]

    @property
    def n(self) -> int:
        return len(self.lengths)

    @property
    def reach(self) -> float:
        return float(sum(self.lengths))

    def joint_positions(self, theta: np.ndarray) -> np.ndarray:
        """(n + 1) × 2: the joints' positions, base first, then the end effector."""
        angles = np.cumsum(theta)
        steps = np.stack([np.cos(angles), np.sin(angles)], axis=1) * np.asarray(self.lengths)[:, None]
        return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])

    def end_effector(self, theta: np.ndarray) -> np.ndarray:
        return self.joint_positions(theta)[-1]

    def orientation(self, theta: np.ndarray) -> float:
        """End-effector angle φ = Σθ_i [rad] (the secondary task of §4.2.4)."""
        return float(np.sum(theta))

    def point_jacobian(self, theta: np.ndarray, point: np.ndarray, link: int) -> np.ndarray:
        """2 × n Jacobian of a point rigidly on link ``link`` (0-based): ẑ × (p − p_i) for joints i ≤ link."""
        joints = self.joint_positions(theta)[:-1]
        jacobian = np.zeros((2, self.n))
        offsets = point - joints[: link + 1]
        jacobian[0, : link + 1] = -offsets[:, 1]
        jacobian[1, : link + 1] = offsets[:, 0]
        return jacobian

    def position_jacobian(self, theta: np.ndarray) -> np.ndarray:
        return self.point_jacobian(theta, self.end_effector(theta), self.n - 1)

    def orientation_jacobian(self, _theta: np.ndarray) -> np.ndarray:
        return np.ones((1, self.n))

    def links(self, theta: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each link as a segment (start, end)."""
        joints = self.joint_positions(theta)
        return [(joints[i], joints[i + 1]) for i in range(self.n)]


def solve_position(
    arm: PlanarArm, target: np.ndarray, theta: np.ndarray, orientation: float | None = None, iterations: int = 200
) -> np.ndarray:
    """Damped Newton iterations from a seed posture to put the end effector at ``target``
    (and at ``orientation`` [rad], when given)."""
    theta = np.array(theta, dtype=float)
    for _ in range(iterations):
        error = target - arm.end_effector(theta)
        jacobian = arm.position_jacobian(theta)
        if orientation is not None:
            error = np.append(error, orientation - arm.orientation(theta))
            jacobian = np.vstack([jacobian, arm.orientation_jacobian(theta)])
        if np.linalg.norm(error) < 1e-12:
            break
        theta += jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-9 * np.eye(len(error)), error)
    return theta
