"""Reference trajectories of the thesis's scenarios (ch. 5.5): quintic, figure eight, line, capture point.

- ``Quintic``: r(t) = b0 + b1 t + … + b5 t⁵ (eq. 5.55) between two states (position, rate,
  acceleration) in T seconds — joint space (the unfolding θ0 → θ1) or Cartesian positions;
- ``figure_eight``: the "infinite ring" (a lemniscate of Gerono) of §5.5.3 in a plane;
- ``line``: a straight segment with a quintic time scaling (§5.5.3, into a singularity);
- ``capture_point_twist``: the two subtasks of §5.5.4 — align (eq. 5.56) and close in (eq. 5.57).

Each returns position, velocity and acceleration at t, in the units of its inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_common.rotations import quaternion_of
from racoon_dynamics.spatial import cross


@dataclass(frozen=True)
class Quintic:
    """Eq. 5.55: the unique quintic matching position, rate and acceleration at t = 0 and t = T."""

    coefficients: np.ndarray  # 6 × d: b0 … b5
    duration: float

    @classmethod
    def between(
        cls,
        start: np.ndarray,
        end: np.ndarray,
        duration: float,
        start_rate: np.ndarray | None = None,
        end_rate: np.ndarray | None = None,
        start_acceleration: np.ndarray | None = None,
        end_acceleration: np.ndarray | None = None,
    ) -> Quintic:
        if not duration > 0:
            raise ValueError(f"a quintic needs a duration > 0, got {duration}")
        p0, p1 = np.atleast_1d(np.asarray(start, float)), np.atleast_1d(np.asarray(end, float))
        zero = np.zeros_like(p0)
        v0 = zero if start_rate is None else np.asarray(start_rate, float)
        v1 = zero if end_rate is None else np.asarray(end_rate, float)
        a0 = zero if start_acceleration is None else np.asarray(start_acceleration, float)
        a1 = zero if end_acceleration is None else np.asarray(end_acceleration, float)
        t = duration
        # Boundary conditions at t = 0 and t = T as a 6 x 6 linear system.
        basis = np.array([
            [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
            [1, t, t**2, t**3, t**4, t**5], [0, 1, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4],
            [0, 0, 2, 6 * t, 12 * t**2, 20 * t**3],
        ], dtype=float)  # fmt: skip
        conditions = np.vstack([p0, v0, a0, p1, v1, a1])
        return cls(np.linalg.solve(basis, conditions), float(duration))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, rate and acceleration at t (held at the end values beyond T)."""
        t = min(max(t, 0.0), self.duration)
        b = self.coefficients
        powers = np.array([1.0, t, t**2, t**3, t**4, t**5])
        rates = np.array([0.0, 1.0, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4])
        accelerations = np.array([0.0, 0.0, 2.0, 6 * t, 12 * t**2, 20 * t**3])
        return powers @ b, rates @ b, accelerations @ b


def figure_eight(
    t: float, centre: np.ndarray, half_width: float, half_height: float, period: float, axes: tuple[int, int] = (1, 2)
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The "infinite ring": x = w sin(φ), y = h sin(φ) cos(φ) = (h/2) sin(2φ), φ = 2πt/T, in two world axes."""
    omega = 2 * math.pi / period
    phase = omega * t
    position = np.array(centre, dtype=float)
    velocity = np.zeros(3)
    acceleration = np.zeros(3)
    a, b = axes
    position[a] += half_width * math.sin(phase)
    position[b] += 0.5 * half_height * math.sin(2 * phase)
    velocity[a] = half_width * omega * math.cos(phase)
    velocity[b] = half_height * omega * math.cos(2 * phase)
    acceleration[a] = -half_width * omega**2 * math.sin(phase)
    acceleration[b] = -2 * half_height * omega**2 * math.sin(2 * phase)
    return position, velocity, acceleration


def line(t: float, start: np.ndarray, end: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A straight segment from ``start`` to ``end`` in ``duration``, rest to rest (quintic scaling)."""
    s, s_dot, s_ddot = Quintic.between(np.array([0.0]), np.array([1.0]), duration)(t)
    direction = np.asarray(end, float) - np.asarray(start, float)
    return np.asarray(start, float) + s[0] * direction, s_dot[0] * direction, s_ddot[0] * direction


def quaternion_error(current: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """Eq. 5.57's orientation error η_e ε_c − η_c ε_e − S(ε_c) ε_e from rotation matrices (world axes)."""
    q_e = quaternion_of(current)
    q_c = quaternion_of(desired)
    if q_e.dot(q_c) < 0.0:  # the shorter way round: q and −q are the same rotation
        q_c = pin.Quaternion(-q_c.coeffs())
    eta_e, eps_e = q_e.w, q_e.vec()
    eta_c, eps_c = q_c.w, q_c.vec()
    return eta_e * eps_c - eta_c * eps_e - cross(eps_c, eps_e)


@dataclass(frozen=True)
class CaptureGains:
    position: float = 1.0  # K_P [1/s]
    orientation: float = 1.0  # K_O [1/s]
    approach_axis: int = 2  # the axis of the capture frame along which the tool approaches (z here, x in the thesis)
    standoff: float = 0.15  # [m] where the align subtask holds the tool on the approach axis


@dataclass(frozen=True)
class CaptureErrors:
    """Where the tool is against the capture frame (§5.5.4), as the AMM's progress events judge it."""

    offset: np.ndarray  # tool − capture point, capture frame [m]
    lateral: float  # off the approach axis [m] (align's position error, eq. 5.56)
    axis_angle_deg: float  # between the approach axes (align's orientation error)
    distance: float  # ‖offset‖ [m] (close-in's position error, eq. 5.57)
    angle_deg: float  # the whole relative rotation (close-in's orientation error)

    @classmethod
    def of(cls, tool: pin.SE3, capture: pin.SE3, approach_axis: int) -> CaptureErrors:
        offset = capture.rotation.T @ (tool.translation - capture.translation)
        cosine = float(np.clip(tool.rotation[:, approach_axis] @ capture.rotation[:, approach_axis], -1.0, 1.0))
        return cls(offset, float(np.linalg.norm(np.delete(offset, approach_axis))), math.degrees(math.acos(cosine)),
                   float(np.linalg.norm(offset)),
                   math.degrees(float(np.linalg.norm(pin.log3(tool.rotation.T @ capture.rotation)))))  # fmt: skip


def capture_point_twist(
    tool: pin.SE3, capture: pin.SE3, capture_twist: np.ndarray, phase: str, gains: CaptureGains
) -> np.ndarray:
    """Commanded tool twist [v, ω] (world axes) for the two capture subtasks of §5.5.4.

    ``align`` (eq. 5.56): servo the tool onto the capture point's approach axis, ``standoff``
    metres in front of it, and turn its approach axis onto the capture frame's (n_e × n_c with the
    approach axis for n); motion along and about that axis is left free, as in the thesis.
    ``close_in`` (eq. 5.57): full position error and the quaternion error, to make the frames coincide.
    ``capture_twist`` is the capture point's [v, ω] (world axes), fed forward in both.
    """
    axis = gains.approach_axis
    approach = capture.rotation[:, axis]
    velocity, rate = capture_twist[:3].copy(), capture_twist[3:].copy()
    if phase == "align":
        goal = capture.translation - gains.standoff * approach
        # Feed forward the motion of the approach axis where the tool is on it (the axis turns).
        on_axis = ((tool.translation - capture.translation) @ approach) * approach
        velocity += cross(capture_twist[3:], on_axis)
        error = capture.rotation.T @ (goal - tool.translation)  # in the capture frame
        error[axis] = 0.0  # translation along the approach axis is free in this subtask
        velocity += gains.position * (capture.rotation @ error)
        turn = cross(tool.rotation[:, axis], approach)  # n_e × n_c: aligns the approach axes
        turn_local = capture.rotation.T @ turn
        turn_local[axis] = 0.0  # rotation about the approach axis is free
        rate += gains.orientation * (capture.rotation @ turn_local)
    elif phase == "close_in":
        velocity += gains.position * (capture.translation - tool.translation)
        rate += gains.orientation * quaternion_error(tool.rotation, capture.rotation)
    else:
        raise ValueError(f"unknown capture subtask {phase!r}; expected 'align' or 'close_in'")
    return np.concatenate([velocity, rate])
