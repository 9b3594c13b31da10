"""The controller's model of the free-floating servicer (thesis §5.2.1–5.2.2).

- Reduced dynamics of the free-floating arm (eq. 5.7): H* = H_m − H_bmᵀ H_b⁻¹ H_bm and
  c* = c_m − H_bmᵀ H_b⁻¹ c_b, from Pinocchio's CRBA and RNEA on the free-flyer model (gravity zero).
- Feedback linearisation (eq. 5.12): τ = Ĥ u + ĉ turns the arm into n decoupled double
  integrators θ̈ = u. With a base wrench w_b (thrusters, wheels) the arm must also carry the part of
  it that the base passes on: τ = Ĥ u + ĉ + H_bmᵀ H_b⁻¹ w_b (eq. 5.7 solved for the base with w_b on
  its right-hand side; the thesis's servicer floats free, w_b = 0).
- Their discrete form (eq. 5.13 sampled with a zero-order hold at Ts):
  x = [θ, θ̇], A_d = [[E, Ts E], [0, E]], B_d = [[Ts²/2 E], [Ts E]], C_d = E_2n.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_dynamics.spatial import symmetric_from_upper

NV_BASE = 6


@dataclass(frozen=True)
class ReducedDynamics:
    inertia: np.ndarray  # H* (n × n)
    bias: np.ndarray  # c* (n)
    transmission: np.ndarray  # H_bmᵀ H_b⁻¹ (n × 6): the joint torques a base wrench needs for θ̈ unchanged

    def torque(self, acceleration: np.ndarray) -> np.ndarray:
        """Eq. 5.12: τ = Ĥ u + ĉ."""
        return self.inertia @ acceleration + self.bias

    def pushed(self, base_wrench: np.ndarray) -> ReducedDynamics:
        """The same with the base pushed by ``base_wrench`` (base frame; thrusters, wheels): ĉ + H_bmᵀ H_b⁻¹ w_b."""
        return dataclasses.replace(self, bias=self.bias + self.transmission @ np.asarray(base_wrench, dtype=float))

    def acceleration(self, torque: np.ndarray) -> np.ndarray:
        """u = Ĥ⁻¹ (τ − ĉ)."""
        return np.linalg.solve(self.inertia, torque - self.bias)


def reduced_dynamics(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> ReducedDynamics:
    """Eq. 5.7 at the configuration q and velocity v of the free-flyer model."""
    inertia = symmetric_from_upper(pin.crba(model, data, q))
    bias = pin.rnea(model, data, q, v, np.zeros(model.nv))
    h_b, h_bm, h_m = inertia[:NV_BASE, :NV_BASE], inertia[:NV_BASE, NV_BASE:], inertia[NV_BASE:, NV_BASE:]
    coupling = np.linalg.solve(h_b, np.column_stack([h_bm, bias[:NV_BASE]]))
    return ReducedDynamics(h_m - h_bm.T @ coupling[:, :-1], bias[NV_BASE:] - h_bm.T @ coupling[:, -1],
                           coupling[:, :-1].T)  # fmt: skip


def largest_fraction(start: np.ndarray, step: np.ndarray, bound: np.ndarray) -> float:
    """The largest s in [0, 1] with |start + s·step| ≤ bound in every component — or, where start is already out
    of its bound, no larger than |start| (the step may bring it back, never further out)."""
    fraction = 1.0
    for a, b, limit in zip(start, step, bound, strict=True):
        if b != 0.0:
            fraction = min(fraction, (max(limit, abs(a)) - (a if b > 0.0 else -a)) / abs(b))
    return max(0.0, fraction)


@dataclass(frozen=True)
class DoubleIntegrator:
    """Eq. 5.13 discretised: n joints, sample time Ts."""

    n: int
    sample_time: float

    @property
    def a(self) -> np.ndarray:
        n, ts = self.n, self.sample_time
        return np.block([[np.eye(n), ts * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])

    @property
    def b(self) -> np.ndarray:
        n, ts = self.n, self.sample_time
        return np.vstack([0.5 * ts**2 * np.eye(n), ts * np.eye(n)])

    @property
    def c(self) -> np.ndarray:
        return np.eye(2 * self.n)
