"""Inequality constraints of the NMPC as linear rows in ΔU (thesis §5.3, eq. 5.29–5.51).

Every builder returns a labelled ``ConstraintSet`` (G ΔU ≤ g):

- ``torque_exact``: τ_min ≤ Ĥ u(k+i) + ĉ ≤ τ_max for i < Nc with u(k+i) = u(k−1) + Σ_{j≤i} Δu(k+j)
  — exactly the physical limits of eq. 5.29 under the model frozen over the horizon (hard);
- ``torque_box``: the thesis's translation to a box on u (eq. 5.30–5.36): each u_i's extremes over
  the torque box (the LP of eq. 5.33, solved in closed form: a linear function over a box takes its
  extremes at the vertices). The box contains torques outside the limits (it bounds the
  parallelotope H⁻¹(τ − c) from outside), which is why the exact form is the default;
- ``output_limits``: joint position and rate limits over the prediction horizon (eq. 5.37),
  operational (soft);
- velocity dampers (eq. 5.38–5.50): anti-collision for each control point inside d_if and
  anti-singularity for each singular value inside σ_if, passive: soft in the influence zone, hard
  inside the security zone (§5.4.2). They bound the next joint rates θ̇(k+1).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from racoon_obdh.control.model import ReducedDynamics
from racoon_obdh.control.prediction import Prediction
from racoon_obdh.control.qp import ConstraintSet
from racoon_obdh.planning.collision_avoidance import ControlPoint


@functools.cache
def _current_rows(n: int, blocks: int, repeats: int = 2) -> np.ndarray:
    """Rows of the first control step in a [upper; lower] stack of ``blocks`` blocks of n rows (read only)."""
    mask = np.zeros(blocks * n, dtype=bool)
    mask[:n] = True
    rows = np.tile(mask, repeats)
    rows.flags.writeable = False  # one array for every period's sets
    return rows


def torque_exact(
    dynamics: ReducedDynamics, prediction: Prediction, last_input: np.ndarray, torque_limit: np.ndarray
) -> ConstraintSet:
    n, nc = prediction.n, prediction.control_horizon
    # Ĥ Σ Δu: diag(Ĥ, …, Ĥ) Ψ, which is Ψ's pattern of ones with Ĥ for each (the same numbers, without the product).
    rows = np.kron(prediction.sum_pattern, dynamics.inertia)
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
    return ConstraintSet(
        "joint_limits", prediction.output_rows, np.concatenate([y_max - free, free - y_min]), False, priority
    )


@dataclass(frozen=True)
class DamperParameters:
    """Velocity dampers (eq. 5.38–5.45): influence, security and unsafe levels, damper gains η."""

    distance_influence: float = 0.10  # d_if [m]
    distance_security: float = 0.05  # d_sr [m]
    distance_unsafe: float = 0.02  # d_uf [m]: the requirement, never to be crossed
    collision_gain: float = 0.5  # η_ac [m/s]
    sigma_influence: float = 0.05
    sigma_security: float = 0.03
    sigma_unsafe: float = 0.02  # σ_uf: the requirement
    singularity_gain: float = 0.5  # η_as [1/s]
    # The dampers drive d and σ towards d_uf and σ_uf from above, but their rate bound is linearised and
    # acts on θ̇(k+1) only: the nonlinear σ_min came to 0.0199988 on the line scenario, 1.2e-6 below σ_uf.
    # So they aim a small design margin beyond the requirement; the requirement itself is unchanged
    # and checked as it stands (scenarios, repro metrics).
    distance_margin: float = 0.0005  # [m]
    sigma_margin: float = 0.0002

    @property
    def distance_aim(self) -> float:
        return self.distance_unsafe + self.distance_margin

    @property
    def sigma_aim(self) -> float:
        return self.sigma_unsafe + self.sigma_margin


@dataclass(frozen=True)
class VelocityDamper:
    """λ aᵀ θ̇(k+1) ≥ b: one passive constraint on the next joint rates (eq. 5.41 or 5.45)."""

    kind: str  # "collision" or "singularity"
    row: np.ndarray  # a: J_Pᵀ n (collision, eq. 5.41) or Jᵀ u_i (singularity, eq. 5.45)
    lower: float  # b
    hard: bool  # inside the security zone: a hard constraint (§5.4.2), else soft


def collision_damper(
    normal: np.ndarray, point_jacobian: np.ndarray, distance: float, p: DamperParameters,
    obstacle_velocity: np.ndarray | None = None,
) -> VelocityDamper | None:  # fmt: skip
    """Eq. 5.41 for one control point inside the influence zone (None outside: λ_ac = 0, eq. 5.39), its
    unsafe distance d_uf plus the design margin (``DamperParameters.distance_aim``)."""
    if distance >= p.distance_influence:
        return None
    approach = 0.0 if obstacle_velocity is None else float(obstacle_velocity @ normal)
    bound = approach - p.collision_gain * (distance - p.distance_aim) / (p.distance_influence - p.distance_aim)
    return VelocityDamper("collision", point_jacobian.T @ normal, bound, distance < p.distance_security)


def control_point_dampers(point: ControlPoint, jacobian_at: Callable[[np.ndarray], np.ndarray],
                          p: DamperParameters) -> list[VelocityDamper]:  # fmt: skip
    """Eq. 5.41 at both points of a link's control point (P1, the nearest, and P2, the MPD of Table 4.1) that
    lie inside the influence zone; ``jacobian_at``: a point's 3 × n Jacobian on the link, asked for only there
    (a link far from everything costs no Jacobian)."""
    candidates = [(point.nearest, point.distance)]
    if point.mpd is not None and point.mpd_distance is not None:
        candidates.append((point.mpd, point.mpd_distance))
    dampers = []
    for location, gap in candidates:
        if gap < p.distance_influence:
            damper = collision_damper(point.normal, jacobian_at(location), gap, p)
            assert damper is not None  # inside the influence zone
            dampers.append(damper)
    return dampers


def singularity_dampers(gradients: np.ndarray, sigmas: np.ndarray, p: DamperParameters) -> list[VelocityDamper]:
    """Eq. 5.43 for each singular value inside the influence zone: σ̇_i ≥ −η (σ_i − σ_uf)/(σ_if − σ_uf),
    σ_uf plus the design margin (``DamperParameters.sigma_aim``).

    σ̇_i = (∇_θ σ_i)ᵀ θ̇ with ``gradients[i]`` = ∇_θ σ_i. The thesis writes σ̇_i = ⟨Jθ̇, u_i⟩
    (eq. 5.42), which is σ_i ⟨θ̇, v_i⟩: not the rate of σ_i, and a row that vanishes at the
    singularity — measured here, its damper let σ_min reach zero on the line scenario.
    """
    dampers = []
    for sigma, gradient in zip(sigmas, gradients, strict=True):
        if sigma >= p.sigma_influence:
            continue
        bound = -p.singularity_gain * (sigma - p.sigma_aim) / (p.sigma_influence - p.sigma_aim)
        dampers.append(VelocityDamper("singularity", gradient, bound, sigma < p.sigma_security))
    return dampers


def damper_sets(
    dampers: list[VelocityDamper], prediction: Prediction, state: np.ndarray, last_input: np.ndarray,
    sample_time: float, priorities: dict[str, int],
) -> list[ConstraintSet]:  # fmt: skip
    """Eq. 5.46–5.50: θ̇(k+1) = θ̇(k) + Ts (u(k−1) + Δu(k)), so aᵀθ̇(k+1) ≥ b is a row on Δu(k)."""
    n = prediction.n
    rate_next = state[n:] + sample_time * last_input  # C_vd (A x + B u(k−1))
    sets = []
    for kind in ("collision", "singularity"):
        for hard in (True, False):
            chosen = [d for d in dampers if d.kind == kind and d.hard == hard]
            if not chosen:
                continue
            rows = np.zeros((len(chosen), prediction.control_horizon * n))
            upper = np.zeros(len(chosen))
            for i, damper in enumerate(chosen):
                rows[i, :n] = -sample_time * damper.row
                upper[i] = damper.row @ rate_next - damper.lower
            current = np.ones(len(chosen), dtype=bool)
            sets.append(ConstraintSet(kind, rows, upper, hard, priorities.get(kind, 2), current_step=current))
    return sets
