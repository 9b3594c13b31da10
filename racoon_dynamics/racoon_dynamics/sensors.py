"""Sensor models: joint encoders, base attitude and rate, relative navigation to the target.

Seeded and reproducible: one ``numpy.random.Generator`` per sensor, derived from one seed, so
adding a sensor does not change another's noise sequence. Noise is white Gaussian; the encoders
also quantise. The relative-navigation sensor (a camera/lidar pose estimator on the servicer) gives
the target's pose in the servicer's base frame at ``rate_hz`` (10–30 Hz), and drops measurements
in bursts (a two-state Gilbert–Elliott chain: good ↔ lost).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_dynamics.contact import Contact


@dataclass
class SensorConfig:
    seed: int = 7
    encoder_resolution_rad: float = 2.0 * math.pi / 2**19  # 19-bit absolute encoders
    encoder_noise_rad: float = 1e-5
    encoder_rate_noise_rad_s: float = 1e-4
    attitude_noise_rad: float = math.radians(0.005)  # star tracker, per axis
    gyro_noise_rad_s: float = math.radians(0.001)
    navigation_rate_hz: float = 20.0
    navigation_position_noise_m: float = 0.005
    navigation_attitude_noise_rad: float = math.radians(0.5)
    navigation_loss_probability: float = 0.02  # good → lost per sample
    navigation_recovery_probability: float = 0.5  # lost → good per sample


@dataclass(frozen=True)
class JointMeasurement:
    position: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True)
class AttitudeMeasurement:
    rotation: np.ndarray  # base → world, measured
    rate_body: np.ndarray  # base angular rate in the base frame [rad/s]


@dataclass(frozen=True)
class NavigationMeasurement:
    pose_in_base: pin.SE3  # target body frame in the servicer base frame
    covariance: np.ndarray  # 6x6 (x, y, z, rot_x, rot_y, rot_z) [m², rad²]


class SensorSuite:
    def __init__(self, config: SensorConfig | None = None) -> None:
        self.config = config or SensorConfig()
        seeds = np.random.SeedSequence(self.config.seed).spawn(3)
        self._encoder_rng, self._attitude_rng, self._navigation_rng = (np.random.default_rng(s) for s in seeds)
        self._navigation_lost = False
        self._next_navigation_time = 0.0

    def joints(self, position: np.ndarray, velocity: np.ndarray) -> JointMeasurement:
        c = self.config
        noisy = position + self._encoder_rng.normal(0.0, c.encoder_noise_rad, position.shape)
        quantised = np.round(noisy / c.encoder_resolution_rad) * c.encoder_resolution_rad
        rate = velocity + self._encoder_rng.normal(0.0, c.encoder_rate_noise_rad_s, velocity.shape)
        return JointMeasurement(quantised, rate)

    def attitude(self, rotation: np.ndarray, rate_body: np.ndarray) -> AttitudeMeasurement:
        c = self.config
        error = pin.exp3(self._attitude_rng.normal(0.0, c.attitude_noise_rad, 3))
        rate = rate_body + self._attitude_rng.normal(0.0, c.gyro_noise_rad_s, 3)
        return AttitudeMeasurement(rotation @ error, rate)

    def navigation(self, time: float, base_pose: pin.SE3, target_pose: pin.SE3) -> NavigationMeasurement | None:
        """A measurement when one is due at ``time`` and not lost, else None."""
        c = self.config
        if time + 1e-9 < self._next_navigation_time:
            return None
        self._next_navigation_time += 1.0 / c.navigation_rate_hz
        rng = self._navigation_rng
        switch = rng.random()
        self._navigation_lost = (
            switch >= c.navigation_recovery_probability
            if self._navigation_lost
            else switch < c.navigation_loss_probability
        )
        position_noise = rng.normal(0.0, c.navigation_position_noise_m, 3)
        attitude_noise = rng.normal(0.0, c.navigation_attitude_noise_rad, 3)
        if self._navigation_lost:
            return None
        true = base_pose.actInv(target_pose)
        measured = pin.SE3(true.rotation @ pin.exp3(attitude_noise), true.translation + position_noise)
        covariance = np.diag([c.navigation_position_noise_m**2] * 3 + [c.navigation_attitude_noise_rad**2] * 3)
        return NavigationMeasurement(measured, covariance)


def contact_sensors(contacts: Iterable[Contact], threshold_n: float) -> tuple[tuple[str, float], ...]:
    """The servicer's contact skin (every arm link, the gripper, the bus): each body that felt more than
    ``threshold_n`` this period, with the force [N], the largest first. No noise: a skin's threshold is
    what it is; below it a touch goes unfelt (0.2 N is 4 µm into the default contact spring)."""
    felt: dict[str, float] = {}
    for contact in contacts:
        force = contact.force_magnitude
        if force <= threshold_n:
            continue
        for body in (contact.name_a, contact.name_b):
            if not body.startswith("target"):
                felt[body] = max(felt.get(body, 0.0), force)
    return tuple(sorted(felt.items(), key=lambda item: -item[1]))
