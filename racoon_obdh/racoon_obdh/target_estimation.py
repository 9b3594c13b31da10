"""Estimating the tumbling target's motion from the relative-navigation measurement (thesis §5.5.4).

The target is un-cooperative — it does not help — but its design may be known. With its inertia
(``inertia``, the target model's) the filter propagates the torque-free Euler equations
ω̇ = I⁻¹(−ω × Iω); without it, a constant body rate driven by process noise, which lags an
asymmetric tumbler (measured: 0.15–0.25 °/s rate error at 2.3 °/s, against < 0.05 °/s with the
inertia). An unscented Kalman filter (filterpy) runs on
the error state x = [p, v, φ, ω]: position and velocity of the centre in world, a small rotation φ
with R = R_ref exp(φ), and the body rate ω. After each step the rotation is folded into R_ref and φ
reset to zero (a multiplicative, error-state filter), so φ never nears the rotation vector's
singularity. A measurement is the target pose in the servicer's base frame (racoon_dynamics
sensors), taken to world with the base pose; dropouts simply skip the update.

``predict(t)`` gives the pose and twist of the target and of its capture point t seconds ahead:
the end-effector reference over the MPC horizon comes from it, not from ground truth.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from racoon_dynamics.spatial import cross, cross_rows

PREDICT_STEP_S = 0.01  # [s] ``predict``'s integration step (``predict_motion``'s default)
PREDICT_CURSORS = 8  # ``predict`` keeps where its model got to for this many of its latest predictions

Prediction = tuple[pin.SE3, np.ndarray, pin.SE3, np.ndarray]  # target pose, twist [v, ω]; capture point's, world


class _RowwiseUKF(UnscentedKalmanFilter):
    """filterpy's UKF whose process model takes all sigma points at once (``fx(sigmas, dt)``, one row each)."""

    def compute_process_sigmas(self, dt: float, fx: Callable | None = None, **fx_args: object) -> None:
        fx = self.fx if fx is None else fx
        self.sigmas_f = fx(self.points_fn.sigma_points(self.x, self.P), dt, **fx_args)


class TargetEstimator:
    def __init__(
        self,
        capture_point: pin.SE3,
        inertia: np.ndarray | None = None,
        position_noise: float = 0.005,
        attitude_noise: float = np.radians(0.5),
        # Process noise on the centre's velocity [m/s²] and on the body rate [rad/s²] (without the inertia use
        # ~3e-3: ω drifts ~ω²). The torque-free model with the design's inertia (the simulator's: a wrong one is
        # not tried) leaves little to absorb: at 3e-5 the rate and the velocity are 2.4 times as accurate as at
        # 1e-4 (0.006 deg/s and 0.07 mm/s rms), and at either the covariance still says about twice their error
        # (NEES 0.9 and 0.6 of 3; the attitude's 2.6–2.8 at 3e-5) (test).
        acceleration_noise: float = 3e-5,
        angular_acceleration_noise: float = 3e-5,
    ) -> None:
        self.capture_point = capture_point
        self.inertia = None if inertia is None else np.asarray(inertia, dtype=float)
        self.inertia_inv = None if inertia is None else np.linalg.inv(self.inertia)
        self.reference_rotation = np.eye(3)
        points = MerweScaledSigmaPoints(12, alpha=1e-3, beta=2.0, kappa=0.0)
        self.filter = _RowwiseUKF(12, 6, 1.0, hx=self._measure, fx=self._transitions, points=points)
        self.filter.R = np.diag([position_noise**2] * 3 + [attitude_noise**2] * 3)
        self.acceleration_noise = acceleration_noise
        self.angular_acceleration_noise = angular_acceleration_noise
        self.initialised = False
        self.time = 0.0
        # ``predict``'s model, integrated on from the estimate in whole steps: where it got to (the estimate it
        # started from, the time reached, the state), the latest few — a prediction further on from one of them
        # goes on from there instead of from the estimate. Without a fix for long (the target unlit), every period
        # would integrate the whole gap again, several times.
        self._cursors: collections.deque[tuple[np.ndarray, float, float, np.ndarray]] = collections.deque(
            maxlen=PREDICT_CURSORS
        )  # (the estimate's state and reference attitude, flattened; its time; where it got)
        # ``predict``'s latest answers, each with the estimate it came from (its state, its time) and its instant.
        self._predictions: collections.deque[tuple[np.ndarray, float, float, Prediction]] = collections.deque(
            maxlen=PREDICT_CURSORS
        )

    def _rate_derivative(self, omega: np.ndarray) -> np.ndarray:
        if self.inertia is None:
            return np.zeros(3)
        return -cross(omega, omega @ self.inertia.T) @ self.inertia_inv.T  # (``_rate_derivatives``' order of terms)

    def _transition(self, x: np.ndarray, dt: float) -> np.ndarray:
        p, v, phi, omega = x[:3], x[3:6], x[6:9], x[9:]
        midpoint = omega + 0.5 * dt * self._rate_derivative(omega)  # Euler's equations, midpoint rule
        new_omega = omega + dt * self._rate_derivative(midpoint)
        rotated = pin.log3(pin.exp3(phi) @ pin.exp3(midpoint * dt))  # R exp(ω dt), relative to R_ref
        return np.concatenate([p + v * dt, v, rotated, new_omega])

    def _transitions(self, states: np.ndarray, dt: float) -> np.ndarray:
        """``_transition`` of each row of ``states`` (the UKF's 25 sigma points) at once: the same arithmetic, the
        same numbers to the bit (test), in a quarter of the time of 25 calls."""
        result = np.empty_like(states)
        result[:, :3] = states[:, :3] + states[:, 3:6] * dt
        result[:, 3:6] = states[:, 3:6]
        omega = states[:, 9:]
        midpoint = omega + 0.5 * dt * self._rate_derivatives(omega)
        result[:, 9:] = omega + dt * self._rate_derivatives(midpoint)
        for row, phi, turn in zip(result, states[:, 6:9], midpoint * dt, strict=True):
            row[6:9] = pin.log3(pin.exp3(phi) @ pin.exp3(turn))
        return result

    def _rate_derivatives(self, omegas: np.ndarray) -> np.ndarray:
        """``_rate_derivative`` of each row."""
        if self.inertia is None:
            return np.zeros_like(omegas)
        momenta = omegas @ self.inertia.T
        return -cross_rows(omegas, momenta) @ self.inertia_inv.T

    @staticmethod
    def _measure(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[:3], x[6:9]])

    def _process_noise(self, dt: float) -> np.ndarray:
        q = np.zeros((12, 12))
        for block, sigma in ((0, self.acceleration_noise), (6, self.angular_acceleration_noise)):
            # Discrete white-acceleration model for (position, rate) pairs.
            for axis in range(3):
                i, j = block + axis, block + 3 + axis
                q[i, i] = sigma**2 * dt**3 / 3
                q[i, j] = q[j, i] = sigma**2 * dt**2 / 2
                q[j, j] = sigma**2 * dt
        return q

    def initialise(self, pose_world: pin.SE3, time: float) -> None:
        self.reference_rotation = pose_world.rotation.copy()
        self.filter.x = np.concatenate([pose_world.translation, np.zeros(9)])
        self.filter.P = np.diag([1e-4] * 3 + [1e-4] * 3 + [1e-4] * 3 + [1e-4] * 3)
        self.time = time
        self.initialised = True

    def _fold(self) -> None:
        """Move the estimated small rotation into R_ref (the error-state reset)."""
        self.reference_rotation = self.reference_rotation @ pin.exp3(self.filter.x[6:9])
        self.filter.x[6:9] = 0.0

    def step(self, time: float, base_pose: pin.SE3, measurement_in_base: pin.SE3 | None) -> None:
        """Take a measurement made at ``time`` (None: a dropout, nothing to do).

        The filter runs at the sensor's rate; between measurements ``predict`` extrapolates its
        mean, which is all the controller needs each period (the UKF step costs milliseconds here).
        """
        if measurement_in_base is None:
            return
        if not self.initialised:
            self.initialise(base_pose * measurement_in_base, time)
            return
        dt = time - self.time
        if dt > 0.0:
            self.filter.Q = self._process_noise(dt)
            self.filter.predict(dt=dt)
            # Not folded yet: the update compares the fix with the sigma points that ``predict`` left (their φ
            # turned on by ω dt from this R_ref), so z must be taken from the same R_ref. Folded in between, z
            # came from the turned reference while the sigma points still carried the turn: every update took
            # ω dt back, and the attitude lagged the truth by ~70 ms (0.2 deg at 2.7 deg/s, 3× its σ).
            self.time = time
        else:  # a second fix of the same instant: no prediction, so the sigma points drawn afresh around the
            # folded estimate (``predict``'s still carry the turn its update took back: the lag again)
            self.filter.sigmas_f = self.filter.points_fn.sigma_points(self.filter.x, self.filter.P)
        pose = base_pose * measurement_in_base
        z = np.concatenate([pose.translation, pin.log3(self.reference_rotation.T @ pose.rotation)])
        self.filter.update(z)
        self._fold()

    def predict_motion(self, times: Sequence[float], step: float = PREDICT_STEP_S) -> list[tuple[pin.SE3, np.ndarray]]:
        """The target's pose and twist [v, ω] (world axes) at each of the increasing ``times`` (``motion_along``)."""
        return list(self.motion_along(times, step))

    def motion_along(
        self, times: Sequence[float], step: float = PREDICT_STEP_S
    ) -> Iterator[tuple[pin.SE3, np.ndarray]]:
        """``predict_motion`` one time at a time, from the estimate when it was called (a planner pulls an instant
        per step, so that no period pays for the whole path): along the model in one pass from the last
        measurement's estimate (a time before it: the estimate itself); ``step``: the model's integration step
        [s] (its own steps keep Euler's equations accurate)."""
        state, now, reference = self.filter.x.copy(), self.time, self.reference_rotation.copy()
        return self._motion(state, now, reference, times, step)

    def _motion(self, state: np.ndarray, now: float, reference: np.ndarray, times: Sequence[float], step: float
                ) -> Iterator[tuple[pin.SE3, np.ndarray]]:  # fmt: skip
        for time in times:
            while time - now > 1e-12:
                dt = min(step, time - now)
                state = self._transition(state, dt)
                now += dt
            rotation = reference @ pin.exp3(state[6:9])
            yield pin.SE3(rotation, state[:3].copy()), np.concatenate([state[3:6], rotation @ state[9:]])

    def predict_path(self, times: Sequence[float], step: float = PREDICT_STEP_S) -> list[pin.SE3]:
        """The target's pose at each of the increasing ``times`` (``predict_motion``'s poses)."""
        return [pose for pose, _ in self.predict_motion(times, step)]

    def capture_motion(self, target: pin.SE3, twist: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
        """The capture point's pose and twist [v, ω] (world axes) on the target at ``target`` moving with ``twist``."""
        capture = target * self.capture_point
        offset = capture.translation - target.translation
        return capture, np.concatenate([twist[:3] + cross(twist[3:], offset), twist[3:]])

    def predict(self, time: float) -> Prediction:
        """(target pose, target twist [v, ω] world, capture-point pose, capture-point twist) at ``time``,
        extrapolated from the last measurement's estimate along the model (used over the MPC horizon): the same
        numbers as ``predict_motion([time])``, whole steps taken on from the nearest cursor before ``time``; an
        instant asked for again, from the same estimate, is answered from the answers kept (copied)."""
        step = PREDICT_STEP_S
        estimate = np.concatenate([self.filter.x, self.reference_rotation.ravel()])
        for key, fixed_at, at, prediction in self._predictions:  # a period asks for its instant several times
            if at == time and fixed_at == self.time and np.array_equal(key, estimate):
                target, twist, capture, capture_twist = prediction
                return target.copy(), twist.copy(), capture.copy(), capture_twist.copy()
        now, state = self.time, self.filter.x
        for key, fixed_at, reached, propagated in self._cursors:
            # (ahead by a whole step at least: from the estimate the model passes through the cursor's instant too)
            if fixed_at == self.time and now < reached and time - reached >= step and np.array_equal(key, estimate):
                now, state = reached, propagated
        started = now
        while time - now >= step:  # (``_motion``'s whole steps: the same arithmetic)
            state = self._transition(state, step)
            now += step
        if now > started:
            self._cursors.append((estimate, self.time, now, state))
        ((target, twist),) = self._motion(state, now, self.reference_rotation, [time], step)
        prediction = (target, twist, *self.capture_motion(target, twist))
        self._predictions.append((estimate, self.time, time, tuple(p.copy() for p in prediction)))
        return prediction

    def uncertainty(self) -> PointUncertainty:
        """One standard deviation of each block of the filter's covariance now (``PointUncertainty``)."""
        covariance = self.filter.P

        def sigma(block: int) -> float:
            eigenvalues = np.linalg.eigvalsh(covariance[block : block + 3, block : block + 3])
            largest = float(eigenvalues.max())
            if math.isnan(largest):
                return math.inf  # an unknown covariance: no clearance is enough
            return math.sqrt(max(largest, 0.0))

        return PointUncertainty(sigma(0), sigma(6), sigma(3), sigma(9), self.time)

    def target_sigma_m(self) -> Callable[[float, float], float]:
        """One standard deviation of the predicted position at a time of the target's point a lever [m] from its
        centre (``PointUncertainty.predicted``, from the covariance now): ``sigma(time, lever)``."""
        return self.uncertainty().predicted


@dataclass(frozen=True)
class PointUncertainty:
    """How far off a point of the target is, one standard deviation, a ``lever`` [m] from its centre: the
    largest eigenvalue of each block of the filter's covariance at its last fix (``fixed_at``), first order —
    the centre's position and velocity, the attitude and the rate on the lever arm (a panel's tip 2.6 m out is
    four times as uncertain as the fixture 0.6 m out, from the attitude alone)."""

    position_m: float
    attitude_rad: float
    velocity_m_s: float
    rate_rad_s: float
    fixed_at: float

    def at_fix(self, lever: float) -> float:
        return self.position_m + lever * self.attitude_rad

    def growth(self, lever: float) -> float:
        """[m/s] how fast the prediction's σ grows without a fix."""
        return self.velocity_m_s + lever * self.rate_rad_s

    def predicted(self, time: float, lever: float) -> float:
        """The prediction's σ at ``time``, no fix after the last: what a flight fixed in the world meets."""
        age = time - self.fixed_at
        return self.at_fix(lever) + (self.growth(lever) * age if age > 0.0 else 0.0)  # (an unknown σ stays unknown)

    def followed(self, time: float, lever: float, world_fixed: float, track_timeout_s: float) -> float:
        """The σ of the target against a servicer that follows the *live* estimate at ``time``: a synchronisation
        (racoon_obdh.planning.synchronisation) puts the servicer at (1 − s) a pose fixed in the world and s one
        fixed in the target's frame, both placed on the estimate of that period. The part fixed in the target's
        frame moves with the estimate, so only the estimate's own error counts, at most ``track_timeout_s`` old
        (older, the AMM's track guard holds — but a synchronisation under way flies on, on the prediction: a
        limit of this margin); the part fixed in the world (``world_fixed`` = 1 − s) meets the prediction's
        error since the last fix as well."""
        age = track_timeout_s + world_fixed * max(0.0, time - self.fixed_at)
        return self.at_fix(lever) + self.growth(lever) * age
