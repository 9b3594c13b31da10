"""The condensed MPC prediction and cost (thesis §5.2.4, eq. 5.22–5.27).

Decision variable ΔU = [Δu(k), …, Δu(k+Nc−1)]: increments of the linearised input u (joint
accelerations), held after Nc. The output over the prediction horizon is

    Y = Φ x(k) + Υ u(k−1) + Θ ΔU                                       (eq. 5.24)

with Φ's rows C A^i, Υ's rows Σ_{l<i} C A^l B, and Θ's block (i, j) = Σ_{l<i−j} C A^l B
(eq. 5.25). With ε = R − Φx − Υu(k−1) (eq. 5.26) the cost ‖ΘΔU − ε‖²_Q + ‖ΔU‖²_T (eq. 5.27) is
the QP ½ ΔUᵀ P ΔU + qᵀ ΔU with P = 2(ΘᵀQΘ + T) and q = −2ΘᵀQε (ProxQP's convention; eq. 5.28
writes ΔUᵀMΔU + ϑᵀΔU with M = ΘᵀQΘ + T, ϑ = −2ΘᵀQε: the same minimiser).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from racoon_obdh.control.model import DoubleIntegrator


@dataclass(frozen=True)
class Prediction:
    phi: np.ndarray  # (Np·2n) × 2n
    upsilon: np.ndarray  # (Np·2n) × n
    theta: np.ndarray  # (Np·2n) × (Nc·n)
    horizon: int  # Np
    control_horizon: int  # Nc
    n: int

    @classmethod
    def build(cls, plant: DoubleIntegrator, horizon: int, control_horizon: int) -> Prediction:
        if not 1 <= control_horizon <= horizon:
            raise ValueError(f"need 1 ≤ Nc ≤ Np, got Nc = {control_horizon}, Np = {horizon}")
        a, b, c = plant.a, plant.b, plant.c
        n, ny = plant.n, c.shape[0]
        powers = [np.eye(a.shape[0])]
        for _ in range(horizon):
            powers.append(powers[-1] @ a)
        # S_i = Σ_{l<i} C A^l B: the output i steps after a unit input held from now.
        sums = [np.zeros((ny, n))]
        for i in range(1, horizon + 1):
            sums.append(sums[-1] + c @ powers[i - 1] @ b)
        phi = np.vstack([c @ powers[i] for i in range(1, horizon + 1)])
        upsilon = np.vstack([sums[i] for i in range(1, horizon + 1)])
        theta = np.zeros((horizon * ny, control_horizon * n))
        for i in range(1, horizon + 1):
            for j in range(min(i, control_horizon)):
                theta[(i - 1) * ny : i * ny, j * n : (j + 1) * n] = sums[i - j]
        return cls(phi, upsilon, theta, horizon, control_horizon, n)

    def free_response(self, state: np.ndarray, last_input: np.ndarray) -> np.ndarray:
        """Y_p = Φ x(k) + Υ u(k−1): the outputs with ΔU = 0."""
        return self.phi @ state + self.upsilon @ last_input

    def cost(
        self,
        state: np.ndarray,
        last_input: np.ndarray,
        reference: np.ndarray,
        output_weight: np.ndarray,
        input_weight: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """P and q of eq. 5.27 for the stacked reference R (Np·2n) and weights Q (per step), T (per step)."""
        hessian, gradient_map = self.cost_matrices(output_weight, input_weight)
        return hessian, gradient_map @ (reference - self.free_response(state, last_input))

    def cost_matrices(self, output_weight: np.ndarray, input_weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The constant parts of eq. 5.27: P = 2(ΘᵀQΘ + T) and the map ε ↦ q = −2ΘᵀQ ε."""
        q_big = np.kron(np.eye(self.horizon), output_weight)
        t_big = np.kron(np.eye(self.control_horizon), input_weight)
        weighted = self.theta.T @ q_big
        return 2.0 * (weighted @ self.theta + t_big), -2.0 * weighted

    @cached_property
    def output_rows(self) -> np.ndarray:
        """[Θ; −Θ]: the constant rows of the output limits (eq. 5.37)."""
        return np.vstack([self.theta, -self.theta])

    @cached_property
    def sum_pattern(self) -> np.ndarray:
        """Nc × Nc lower-triangular ones: which increments Δu(k+j) make up u(k+i) (``input_sum``)."""
        pattern = np.tril(np.ones((self.control_horizon, self.control_horizon)))
        pattern.flags.writeable = False  # shared by every period's torque rows
        return pattern

    @cached_property
    def _input_sum(self) -> np.ndarray:
        return np.kron(self.sum_pattern, np.eye(self.n))

    def input_sum(self) -> np.ndarray:
        """Ψ of eq. 5.36: u(k+i) = u(k−1) + Σ_{j≤i} Δu(k+j) for i < Nc (constant: computed once; a copy)."""
        return self._input_sum.copy()
