"""Inequality constraints of the NMPC as linear rows in ΔU (thesis §5.3, eq. 5.29–5.51).

Every builder returns a labelled ``ConstraintSet`` (G ΔU ≤ g):

- ``torque_exact``: τ_min ≤ Ĥ u(k+i) + ĉ ≤ τ_max for i < Nc with u(k+i) = u(k−1) + Σ_{j≤i} Δu(k+j)
  — exactly the physical limits of eq. 5.29 under the model frozen over the horizon (hard);
- ``torque_box``: the thesis's translation to a box on u (eq. 5.30–5.36): each u_i's extremes over
  the torque box (the LP of eq. 5.33, solved in closed form: a linear function over a box takes its
  extremes at the vertices). The box contains torques outside the limits (it bounds the
  parallelotope H⁻¹(τ − c) from outside), which is why the exact form is the default;
- ``output_limits``: joint position and rate limits over the prediction horizon (eq. 5.37),
  operational (soft).
"""

from __future__ import annotations

import numpy as np

from racoon_obdh.control.model import ReducedDynamics
from racoon_obdh.control.prediction import Prediction
from racoon_obdh.control.qp import ConstraintSet


def _current_rows(n: int, blocks: int, repeats: int = 2) -> np.ndarray:
    """Rows of the first control step in a [upper; lower] stack of ``blocks`` blocks of n rows."""
    mask = np.zeros(blocks * n, dtype=bool)
    mask[:n] = True
    return np.tile(mask, repeats)


def torque_exact(
    dynamics: ReducedDynamics, prediction: Prediction, last_input: np.ndarray, torque_limit: np.ndarray
) -> ConstraintSet:
    n, nc = prediction.n, prediction.control_horizon
    psi = prediction.input_sum()
    rows = np.kron(np.eye(nc), dynamics.inertia) @ psi  # Ĥ Σ Δu
    offset = np.tile(dynamics.inertia @ last_input + dynamics.bias, nc)  # Ĥ u(k−1) + ĉ
    limit = np.tile(torque_limit, nc)
    return ConstraintSet(
        "torque", np.vstack([rows, -rows]), np.concatenate([limit - offset, limit + offset]), True,
        current_step=_current_rows(n, nc),
    )  # fmt: skip


def input_box(dynamics: ReducedDynamics, torque_limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u_min, u_max of eq. 5.33: the extremes of u = Ĥ⁻¹(τ − ĉ) over −τ_max ≤ τ ≤ τ_max."""
    inverse = np.linalg.inv(dynamics.inertia)
    free = inverse @ dynamics.bias
    spread = np.abs(inverse) @ torque_limit
    return -spread - free, spread - free


def torque_box(
    dynamics: ReducedDynamics, prediction: Prediction, last_input: np.ndarray, torque_limit: np.ndarray
) -> ConstraintSet:
    n, nc = prediction.n, prediction.control_horizon
    u_min, u_max = input_box(dynamics, torque_limit)
    psi = prediction.input_sum()
    previous = np.tile(last_input, nc)
    upper = np.concatenate([np.tile(u_max, nc) - previous, previous - np.tile(u_min, nc)])
    return ConstraintSet("torque", np.vstack([psi, -psi]), upper, True, current_step=_current_rows(n, nc))


def output_limits(
    prediction: Prediction,
    state: np.ndarray,
    last_input: np.ndarray,
    position_lower: np.ndarray,
    position_upper: np.ndarray,
    rate_limit: np.ndarray,
    priority: int = 1,
) -> ConstraintSet:
    """Eq. 5.37 over the horizon: y_min ≤ Y_p + Θ ΔU ≤ y_max, y = [θ, θ̇]."""
    free = prediction.free_response(state, last_input)
    y_max = np.tile(np.concatenate([position_upper, rate_limit]), prediction.horizon)
    y_min = np.tile(np.concatenate([position_lower, -rate_limit]), prediction.horizon)
    theta = prediction.theta
    return ConstraintSet(
        "joint_limits", np.vstack([theta, -theta]), np.concatenate([y_max - free, free - y_min]), False, priority
    )
