"""Sensors: seeded and reproducible, noise of the configured size, bursty navigation dropouts."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin

from racoon_dynamics.sensors import SensorConfig, SensorSuite


def navigation_run(config: SensorConfig, seconds: float = 200.0) -> list:
    suite = SensorSuite(config)
    base = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0.0, 0.0]))
    target = pin.SE3(np.eye(3), np.array([-1.0, 0.0, 2.35]))
    return [suite.navigation(k * 0.01, base, target) for k in range(int(seconds / 0.01))], base.actInv(target)


def test_same_seed_same_measurements_other_seed_other_noise() -> None:
    position, velocity = np.linspace(-1, 1, 7), np.full(7, 0.1)
    first = SensorSuite(SensorConfig(seed=3)).joints(position, velocity)
    again = SensorSuite(SensorConfig(seed=3)).joints(position, velocity)
    other = SensorSuite(SensorConfig(seed=4)).joints(position, velocity)
    assert np.array_equal(first.position, again.position) and np.array_equal(first.velocity, again.velocity)
    assert not np.array_equal(first.velocity, other.velocity)


def test_encoders_quantise_and_add_small_noise() -> None:
    config = SensorConfig()
    suite = SensorSuite(config)
    true = np.full(7, 0.123456789)
    readings = np.array([suite.joints(true, np.zeros(7)).position for _ in range(2000)])
    steps = readings / config.encoder_resolution_rad
    assert np.allclose(steps, np.round(steps), atol=1e-6)
    assert abs(readings.mean() - 0.123456789) < 2e-6
    assert 0.5 * config.encoder_noise_rad < readings.std() < 2.0 * config.encoder_noise_rad


def test_navigation_rate_noise_and_bursty_dropouts() -> None:
    config = SensorConfig(navigation_rate_hz=20.0, navigation_loss_probability=0.05)
    measurements, truth = navigation_run(config)
    due = 200.0 * 20.0
    received = [m for m in measurements if m is not None]
    lost = due - len(received)
    assert 0.03 * due < lost < 0.25 * due  # stationary loss = 0.05 / (0.05 + 0.5) ≈ 9 %
    errors = np.array([m.pose_in_base.translation - truth.translation for m in received])
    assert np.allclose(errors.std(axis=0), config.navigation_position_noise_m, rtol=0.15)
    assert np.abs(errors.mean(axis=0)).max() < 5e-4
    # Bursts: after a loss the next sample is lost too about half the time (recovery 0.5), far more
    # often than independent losses at the same rate would give.
    slots = [m is None for m in measurements[::5]]
    after_loss = [b for a, b in itertools.pairwise(slots) if a]
    assert 0.3 < sum(after_loss) / len(after_loss) < 0.7


def test_no_dropouts_when_loss_is_zero() -> None:
    measurements, _ = navigation_run(SensorConfig(navigation_loss_probability=0.0), seconds=10.0)
    assert sum(m is not None for m in measurements) == 200  # 20 Hz for 10 s
