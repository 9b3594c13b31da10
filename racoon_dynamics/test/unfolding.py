"""The thesis's approach manoeuvre (scenario 1, ch. 5.5.2) as test support: quintic θ0 → θ1 in 4 s."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

THETA_0 = np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
THETA_1 = np.array([0.0, np.pi / 4, 0.0, 2 * np.pi / 5, 0.0, -np.pi / 6, 0.0])
DURATION = 4.0


def quintic(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 5.55: rest-to-rest quintic from θ0 to θ1 over DURATION (position, rate, acceleration)."""
    s = min(max(t / DURATION, 0.0), 1.0)
    delta = THETA_1 - THETA_0
    position = THETA_0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * delta
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / DURATION * delta
    acceleration = (60 * s - 180 * s**2 + 120 * s**3) / DURATION**2 * delta
    return position, rate, acceleration


def reduced_dynamics(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H* and c* of the free-floating servicer (eq. 5.7), from Pinocchio's CRBA and RNEA."""
    inertia = pin.crba(model, data, q)
    inertia = np.triu(inertia) + np.triu(inertia, 1).T
    bias = pin.rnea(model, data, q, v, np.zeros(model.nv))
    h_b, h_bm, h_m = inertia[:6, :6], inertia[:6, 6:], inertia[6:, 6:]
    h_star = h_m - h_bm.T @ np.linalg.solve(h_b, h_bm)
    c_star = bias[6:] - h_bm.T @ np.linalg.solve(h_b, bias[:6])
    return h_star, c_star


def unfolding_torque(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
    """Feed-forward τ = H* θ̈_d + c* plus a joint PD on the quintic (computed torque)."""
    position, rate, acceleration = quintic(t)
    h_star, c_star = reduced_dynamics(model, data, q, v)
    correction = 100.0 * (position - q[7:]) + 20.0 * (rate - v[6:])
    return h_star @ (acceleration + correction) + c_star
