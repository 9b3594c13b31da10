"""The state observer of the NMPC (thesis §5.2.3, eq. 5.14–5.21): a Kalman filter on the joints.

The feedback-linearised arm is a bank of double integrators x = [θ, θ̇] driven by u = θ̈
(eq. 5.13–5.14). The encoders measure θ and θ̇ with noise Γ; the model is disturbed by w with
covariance Λ (unmodelled dynamics, torque saturation). ``JointKalmanFilter`` runs filterpy's
``KalmanFilter`` (eq. 5.16–5.18); ``steady_state_gain`` solves the discrete Riccati equation
(eq. 5.20) with scipy and gives K_ob(∞) (eq. 5.21), which the filter may use in place of the
time-varying gain. The time-varying gain converges to it within a second (75 periods at the OBDH's noise
figures): from when it agrees to ``GAIN_CONVERGED`` on, the filter steps with K_ob(∞) — the same numbers to
that tolerance, without a covariance update each period.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import solve_discrete_are

from racoon_obdh.control.model import DoubleIntegrator

GAIN_CONVERGED = 1e-12  # relative: the time-varying gain has become K_ob(∞) (eq. 5.21) to this


def steady_state_gain(
    a: np.ndarray, c: np.ndarray, process: np.ndarray, measurement: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """P(∞) of eq. 5.20 (the a-priori covariance) and K_ob(∞) of eq. 5.21."""
    covariance = solve_discrete_are(a.T, c.T, process, measurement)
    gain = covariance @ c.T @ np.linalg.inv(c @ covariance @ c.T + measurement)
    return covariance, gain


class JointKalmanFilter:
    def __init__(
        self,
        plant: DoubleIntegrator,
        position_noise: float,
        rate_noise: float,
        acceleration_noise: float,
        steady_state: bool = False,
    ) -> None:
        n = plant.n
        self.plant = plant
        self.filter = KalmanFilter(dim_x=2 * n, dim_z=2 * n, dim_u=n)
        self.filter.F = plant.a
        self.filter.B = plant.b
        self.filter.H = plant.c
        self.filter.R = np.diag([position_noise**2] * n + [rate_noise**2] * n)  # Γ
        # Λ: an acceleration disturbance of the given spread, through the input matrix.
        self.filter.Q = plant.b @ plant.b.T * acceleration_noise**2 + 1e-12 * np.eye(2 * n)
        self.filter.P = np.eye(2 * n) * 1e-2  # P(0), eq. 5.19
        self.steady_state = steady_state
        self.steady_covariance, self.steady_gain = steady_state_gain(plant.a, plant.c, self.filter.Q, self.filter.R)
        self.converged = False  # the time-varying gain has settled on K_ob(∞)
        self.initialised = False

    def reset(self, position: np.ndarray, rate: np.ndarray) -> None:
        self.filter.x = np.concatenate([position, rate])
        self.initialised = True

    def update(self, position: np.ndarray, rate: np.ndarray, last_input: np.ndarray) -> np.ndarray:
        """One step of eq. 5.16: predict with u(k−1), correct with y(k); returns x̂(k|k)."""
        measurement = np.concatenate([position, rate])
        if not self.initialised:
            self.reset(position, rate)
            return self.filter.x.copy()
        if self.steady_state or self.converged:
            f = self.filter
            predicted = f.F @ f.x + f.B @ last_input  # (filterpy's predict of x; P stays P(∞))
            f.x = predicted + self.steady_gain @ (measurement - f.H @ predicted)
            return f.x.copy()
        self.filter.predict(u=last_input)
        self.filter.update(measurement)
        difference = float(np.max(np.abs(self.filter.K - self.steady_gain)))
        self.converged = difference <= GAIN_CONVERGED * float(np.max(np.abs(self.steady_gain)))
        return self.filter.x.copy()

    @property
    def covariance(self) -> np.ndarray:
        return self.filter.P
