"""Velocity-level inverse kinematics with task priority, STR and DLS (thesis §4.1–4.2).

- ``pseudo_inverse``: Moore–Penrose inverse by SVD (eq. 4.2);
- ``null_space_projector``: E_n − J⁺J, symmetric and idempotent (eq. 4.2, 4.5);
- ``singular_task_reconstruction``: STR, eq. 4.9–4.14 (and 4.18, 4.20, 4.23 at each level);
- ``dls_inverse``: damped least squares with numerical filtering, eq. 4.24–4.25;
- ``prioritized_velocities``: the recursive solution of eq. 4.21 over any number of tasks,
  each inverted plainly, with STR, or with DLS;
- ``saturate_in_null_space``: joint-rate bounds (the joint limits ahead) kept without bending the
  task: saturated joints leave the task to the others, and only if they cannot take it all is the
  task scaled down, whole (Flacco, De Luca and Khatib's SNS, 2012; the thesis leaves joint limits to
  the NMPC's output constraints, eq. 5.37, which would cut a joint and bend the task instead);
- ``saturate_keeping_escape``: the same with collision escapes (eq. 4.36) kept at least at the task's
  share, never turned back towards the obstacle.

The orientation of u_m. SVD returns the minor left-singular vector up to its sign, but STR needs
to know which way along u_m leads out of the singularity (eq. 4.12–4.14 push along +u_m and
only reshape a task with ẋ·u_m ≤ 0). Here u_m is signed so that moving along it increases σ_m:
the joint motion realising ẋ = u_m is θ̇ = v_m/σ_m, and dσ_m/dθ along v_m equals
u_mᵀ (dJ/dθ · v_m) v_m, evaluated by a forward difference of the task Jacobian along v_m (only
its sign is used, and one look-ahead Jacobian costs a whole kinematics update on the servicer).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from proxsuite import proxqp
from scipy.optimize import linprog

JacobianFunction = Callable[[np.ndarray], np.ndarray]
# HiGHS's simplex iterations for saturate_keeping_escape's LP (n + 1 variables): bounded work, the same on any
# machine; out of them the arm stands still, which always fits.
ESCAPE_ITERATION_LIMIT = 200


def pseudo_inverse(jacobian: np.ndarray, tolerance: float = 1e-10) -> np.ndarray:
    """J⁺ by SVD; singular values below ``tolerance`` are treated as zero."""
    return pseudo_inverse_from_svd(*np.linalg.svd(jacobian, full_matrices=False), tolerance)


def pseudo_inverse_from_svd(u: np.ndarray, s: np.ndarray, vt: np.ndarray, tolerance: float = 1e-10) -> np.ndarray:
    """J⁺ = V Σ⁻¹ Uᵀ from a thin SVD already computed."""
    inverse_s = np.where(s > tolerance, 1.0 / np.where(s > tolerance, s, 1.0), 0.0)
    return (vt.T * inverse_s) @ u.T


def null_space_projector(jacobian: np.ndarray) -> np.ndarray:
    """E_n − J⁺J (eq. 4.2)."""
    n = jacobian.shape[1]
    return np.eye(n) - pseudo_inverse(jacobian) @ jacobian


@dataclass(frozen=True)
class STRParameters:
    """Turning parameters of eq. 4.11 and 4.13 (thesis §4.2.4: α0 = 20, σ_if = 0.05, σ_uf = 0.02)."""

    sigma_influence: float = 0.05
    sigma_unsafe: float = 0.02
    escape_gain: float = 20.0


@dataclass(frozen=True)
class DLSParameters:
    """Eq. 4.25 (thesis §4.2.4: ε = 0.05, λ_max = 0.1)."""

    epsilon: float = 0.05
    lambda_max: float = 0.1


def alpha_v(sigma: float, p: STRParameters) -> float:
    """Eq. 4.11: 0 outside the influence zone, 1 inside the unsafe zone, a cosine ramp between."""
    if sigma > p.sigma_influence:
        return 0.0
    if sigma <= p.sigma_unsafe:
        return 1.0
    return 0.5 * (1.0 + math.cos(math.pi * (sigma - p.sigma_unsafe) / (p.sigma_influence - p.sigma_unsafe)))


def alpha_h(sigma: float, p: STRParameters) -> float:
    """Eq. 4.13: the escape term, proportional to how deep σ_m is in the unsafe zone."""
    return p.escape_gain * (p.sigma_unsafe - sigma) if sigma <= p.sigma_unsafe else 0.0


def singular_task_reconstruction(
    task_rate: np.ndarray, u_min: np.ndarray, sigma: float, p: STRParameters
) -> np.ndarray:
    """Eq. 4.14: ẋ_p = (E − ½(1 − sgn(ẋ·u_m)) α_v u_m u_mᵀ) ẋ + α_h u_m (u_m signed away from the singularity)."""
    along = float(task_rate @ u_min)
    gate = 0.5 * (1.0 - math.copysign(1.0, along)) if along != 0.0 else 0.5
    return task_rate - gate * alpha_v(sigma, p) * along * u_min + alpha_h(sigma, p) * u_min


def dls_inverse(jacobian: np.ndarray, p: DLSParameters) -> np.ndarray:
    """Eq. 4.24–4.25: Jᵀ(JJᵀ + λ² u_m u_mᵀ)⁻¹, damping only the smallest singular value.

    The thesis prints J⁺ in front; with J⁺ the expression would not reduce to J⁺ at λ = 0, so
    this reads it as Jᵀ (Maciejewski and Klein's numerical filtering). By SVD it is
    Σ σ_i / (σ_i² + λ² δ_im) v_i u_iᵀ.
    """
    u, s, vt = np.linalg.svd(jacobian, full_matrices=False)
    sigma_min = s[-1]
    damping = (1.0 - (sigma_min / p.epsilon) ** 2) * p.lambda_max**2 if sigma_min <= p.epsilon else 0.0
    denominators = s**2
    denominators[-1] += damping
    gains = np.where(denominators > 1e-20, s / np.where(denominators > 1e-20, denominators, 1.0), 0.0)
    return (vt.T * gains) @ u.T


def oriented_minor_direction(
    jacobian_along: Callable[[float], np.ndarray], u_min: np.ndarray, v_min: np.ndarray, step: float = 1e-6
) -> np.ndarray:
    """u_m signed so that moving along it increases σ_m (see the module docstring).

    ``jacobian_along(h)`` is the (projected) task Jacobian at θ + h·v_m.
    """
    derivative = (jacobian_along(step) - jacobian_along(0.0)) / step
    growth = float(u_min @ derivative @ v_min)
    return u_min if growth >= 0.0 else -u_min


@dataclass(frozen=True)
class Task:
    """One priority level: a Jacobian function of θ and the commanded task rate ẋ_c (eq. 4.26)."""

    jacobian: JacobianFunction
    rate: np.ndarray


@dataclass
class LevelReport:
    sigma_min: float  # smallest singular value of this level's projected Jacobian J̄_i
    reconstructed: bool  # STR changed the task (σ_m ≤ σ_if)


@dataclass
class Solution:
    joint_rate: np.ndarray
    levels: list[LevelReport] = field(default_factory=list)
    null_space: np.ndarray | None = None  # J*_{n+1}: the projector onto what every level leaves free


def projected_jacobian(theta: np.ndarray, tasks: Sequence[Task]) -> np.ndarray:
    """J̄_i = J_i J*_i of the last of ``tasks``, with J*_i rebuilt from the higher levels at θ."""
    projector = np.eye(theta.shape[0])
    for task in tasks[:-1]:
        projected = task.jacobian(theta) @ projector
        projector = projector - pseudo_inverse(projected) @ projected
    return tasks[-1].jacobian(theta) @ projector


def prioritized_velocities(
    theta: np.ndarray,
    tasks: Sequence[Task],
    method: str = "str",
    str_parameters: STRParameters | None = None,
    dls_parameters: DLSParameters | None = None,
) -> Solution:
    """Eq. 4.21: θ̇ = Σ_i J̄_i⁺ x̂̇_ip, J̄_i = J_i J*_i, J*_i = J*_{i−1} − J̄⁺_{i−1} J̄_{i−1}.

    ``method``: "pinv" (plain pseudo-inverse), "str" (eq. 4.23 at every level) or "dls" (eq. 4.24
    at every level). x̂̇_i = ẋ_i − J_i Σ_{k<i} θ̇_k: the task rate left by the higher priorities
    (the thesis writes J_i θ̇_{i−1}; the sum is what makes each level exact in turn).
    """
    if method not in ("pinv", "str", "dls"):
        raise ValueError(f"unknown inverse kinematics method {method!r}")
    str_p = str_parameters or STRParameters()
    dls_p = dls_parameters or DLSParameters()
    n = theta.shape[0]
    projector = np.eye(n)  # J*_i
    joint_rate = np.zeros(n)
    levels: list[LevelReport] = []
    for level, task in enumerate(tasks):
        jacobian = task.jacobian(theta)
        projected = jacobian @ projector
        remaining = task.rate - jacobian @ joint_rate
        u, s, vt = np.linalg.svd(projected, full_matrices=False)
        sigma_min = float(s[-1])
        reconstructed = False
        plain_inverse = pseudo_inverse_from_svd(u, s, vt)
        if method == "dls":
            inverse = dls_inverse(projected, dls_p)
            rate = remaining
        else:
            inverse = plain_inverse
            rate = remaining
            if method == "str" and sigma_min <= str_p.sigma_influence:
                levels_so_far = tasks[: level + 1]

                def along(h: float, _v: np.ndarray = vt[-1], _tasks: Sequence[Task] = levels_so_far) -> np.ndarray:
                    # The whole chain at θ + h v: an algorithmic singularity lives in the projector.
                    return projected_jacobian(theta + h * _v, _tasks)

                u_min = oriented_minor_direction(along, u[:, -1], vt[-1])
                rate = singular_task_reconstruction(remaining, u_min, sigma_min, str_p)
                reconstructed = True
        level_rate = inverse @ rate
        joint_rate = joint_rate + level_rate
        projector = projector - plain_inverse @ projected
        levels.append(LevelReport(sigma_min, reconstructed))
    return Solution(joint_rate, levels, projector)


@dataclass(frozen=True)
class Saturated:
    joint_rate: np.ndarray
    scale: float  # the share of the task rate realised: 1 unless the free joints could not take it all
    saturated: tuple[int, ...]  # the joints held at a bound


def saturate_in_null_space(
    jacobian: np.ndarray,
    joint_rate: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tolerance: float = 1e-9,
    min_singular_value: float = 0.0,
) -> Saturated:
    """The joint rate within [lower, upper] that realises the task rate J θ̇ of ``joint_rate``, or the
    largest share s ≤ 1 of it it can find: SNS (Flacco, De Luca and Khatib, ICRA 2012) for one task.

    The joint that binds first as the task is scaled up is held at the bound it would cross, and the
    task is solved again by the joints left free, as near ``joint_rate`` as they can (its null-space
    motion kept where it fits); then the next, until the whole task fits or the free joints no longer
    span it. Clipping the joint alone, as a controller's joint limits do, would leave the other joints'
    share as it was: the task would be bent, not slowed. A rate within the bounds comes back unchanged.
    When the task must be scaled, the search is run again from the minimum-norm rate (no null-space
    motion), which often fits more of it, and the larger share wins. The bounds must hold zero.

    Holding a joint can leave the free ones singular (the elbow at its limit, shoulder and wrist axes
    aligned: the free columns' σ_min 0.002). Their pseudo-inverse then asks huge rates along the
    near-null direction, the share collapses and the linearisation no longer holds: a 30-mm stroke
    swung joint 1 through 1.1 rad and went 38 mm sideways. Free joints whose smallest singular value is
    below ``min_singular_value`` (the servicer IK passes STR's unsafe σ_uf, eq. 4.11) therefore no
    longer span the task once a joint is held: the share found before holding that joint stands, and
    the task slows to a stop at the limit instead. (The whole arm near a singularity is not refused:
    that is STR's and the dampers' to handle.)
    """
    rate = np.asarray(joint_rate, dtype=float)
    if np.any(lower > 0.0) or np.any(upper < 0.0):
        raise ValueError("saturate_in_null_space needs lower ≤ 0 ≤ upper")
    if np.all(rate >= lower - tolerance) and np.all(rate <= upper + tolerance):
        return Saturated(rate, 1.0, ())
    task = jacobian @ rate
    best = _saturate(jacobian, task, rate, lower, upper, tolerance, min_singular_value)
    if best.scale < 1.0 - tolerance:
        minimum_norm = pseudo_inverse(jacobian) @ task
        if not np.allclose(minimum_norm, rate, rtol=0.0, atol=tolerance):
            other = _saturate(jacobian, task, minimum_norm, lower, upper, tolerance, min_singular_value)
            best = other if other.scale > best.scale else best
    return best


def _saturate(jacobian: np.ndarray, task: np.ndarray, preferred: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              tolerance: float, min_singular_value: float) -> Saturated:  # fmt: skip
    n, m = preferred.shape[0], jacobian.shape[0]
    free = np.ones(n, dtype=bool)
    held = np.zeros(n)  # the saturated joints' rates
    best = Saturated(np.zeros(n), 0.0, tuple(range(n)))  # standing still always fits
    while free.any():
        columns = jacobian[:, free]
        u, s, vt = np.linalg.svd(columns, full_matrices=False)
        # Once a joint is held, free joints near a singularity count as not spanning the task; the whole arm
        # near one is STR's and the dampers' to handle, so the first pass keeps the plain rank test.
        floor = 1e-9 * s[0] if free.all() else max(1e-9 * s[0], min_singular_value)
        if s.shape[0] < m or s[-1] <= floor:
            break  # the free joints no longer span the task (or only near a singularity)
        inverse = pseudo_inverse_from_svd(u, s, vt)
        near = preferred[free]
        # θ̇_free(σ) = base + σ·step realises σ·task with the held joints at their bounds.
        base = near - inverse @ (columns @ near + jacobian[:, ~free] @ held[~free])
        step = inverse @ task
        low, high = lower[free], upper[free]
        # Each free joint fits its bounds for σ in [first, last].
        moving = np.abs(step) > tolerance
        safe = np.where(moving, step, 1.0)
        to_low, to_high = (low - base) / safe, (high - base) / safe
        inside = (base >= low - tolerance) & (base <= high + tolerance)
        first = np.where(moving, np.minimum(to_low, to_high), np.where(inside, -np.inf, np.inf))
        last = np.where(moving, np.maximum(to_low, to_high), np.where(inside, np.inf, -np.inf))
        scale = min(1.0, float(last.min()))
        if scale >= max(0.0, float(first.max())) - tolerance and scale > best.scale:
            candidate = held.copy()
            candidate[free] = np.clip(base + scale * step, low, high)
            best = Saturated(candidate, scale, tuple(int(i) for i in np.flatnonzero(~free)))
        if best.scale >= 1.0 - tolerance:
            break
        whole = base + step  # where the free joints go with the whole task
        over = (whole < low - tolerance) | (whole > high + tolerance)
        if not over.any():
            break
        critical = int(np.argmin(np.where(over, last, np.inf)))  # of those out of bounds, the first to bind
        joint = int(np.flatnonzero(free)[critical])
        held[joint] = upper[joint] if whole[critical] > high[critical] else lower[joint]
        free[joint] = False
    return best


def saturate_keeping_escape(
    jacobian: np.ndarray, escape: np.ndarray, joint_rate: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> Saturated:
    """SNS for a task with collision escapes in its null space: the largest share s of the task rate
    J θ̇ of ``joint_rate`` whose joint rate keeps [lower, upper] and moves each control point away by
    at least s times its planned distance rate (``escape`` rows: J_d = n0ᵀ J_P0, eq. 4.35), then the
    joint rate of that share nearest ``joint_rate``.

    ``saturate_in_null_space`` keeps the task's direction but moves its null space, where the escape
    of eq. 4.36 lives, wherever the search leads. Here the escape is an inequality, not a second task:
    a link may escape faster, never slower than the tool's share. Two small convex problems: an LP
    (HiGHS) for s, a QP (ProxQP) for the rate. The bounds must hold zero (then s = 0, θ̇ = 0 fits).
    """
    rate = np.asarray(joint_rate, dtype=float)
    if np.any(lower > 0.0) or np.any(upper < 0.0):
        raise ValueError("saturate_keeping_escape needs lower ≤ 0 ≤ upper")
    n = rate.shape[0]
    task, planned = jacobian @ rate, escape @ rate
    # max s  s.t.  J θ̇ − s J θ̇₀ = 0,  −J_d θ̇ + s J_d θ̇₀ ≤ 0,  lower ≤ θ̇ ≤ upper,  0 ≤ s ≤ 1
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    outcome = linprog(cost, A_ub=np.hstack([-escape, planned[:, None]]), b_ub=np.zeros(escape.shape[0]),
                      A_eq=np.hstack([jacobian, -task[:, None]]), b_eq=np.zeros(jacobian.shape[0]),
                      bounds=[*zip(lower, upper, strict=True), (0.0, 1.0)], method="highs",
                      options={"maxiter": ESCAPE_ITERATION_LIMIT})  # fmt: skip
    if outcome.status != 0:
        return Saturated(np.zeros(n), 0.0, tuple(range(n)))  # undecided: standing still always fits
    # Just inside the largest share: at the LP's optimum the feasible rates can shrink to one point, where
    # ProxQP converges slowly. The LP's point scaled by the same factor stays feasible (the set is convex, 0 in it).
    shrink = 1.0 - 1e-9
    share = float(outcome.x[-1]) * shrink
    nearest = np.clip(outcome.x[:n] * shrink, lower, upper)
    problem = proxqp.dense.QP(n, jacobian.shape[0], escape.shape[0] + n)
    problem.settings.eps_abs = 1e-9
    problem.settings.max_iter = 200
    problem.settings.verbose = False
    rows = np.vstack([escape, np.eye(n)])
    row_lower, row_upper = np.concatenate([share * planned, lower]), np.concatenate([np.full(len(escape), 1e20), upper])
    problem.init(np.eye(n), -rate, jacobian, share * task, rows, row_lower, row_upper)
    problem.solve()
    if problem.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED:
        nearest = np.clip(problem.results.x, lower, upper)  # else the LP's point: feasible, if not the nearest
    held = np.flatnonzero((nearest <= lower + 1e-9) | (nearest >= upper - 1e-9))
    return Saturated(nearest, share, tuple(int(i) for i in held))
