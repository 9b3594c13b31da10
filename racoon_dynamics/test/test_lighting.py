"""Lighting: the Earth's shadow, the phase angle the camera sees the target at, the sun sensor, and
relative navigation going dark with the target."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_dynamics.lighting import Lighting, LightingConfig, phase_angle_deg


def test_eclipse_windows_are_half_open() -> None:
    lighting = Lighting(LightingConfig(eclipses=((10.0, 20.0), (30.0, 31.0))))
    times = (9.99, 10.0, 19.99, 20.0, 30.5, 31.0)
    assert [lighting.sunlit(t) for t in times] == [True, False, False, True, False, True]


def test_the_phase_angle_is_measured_at_the_target_between_sun_and_camera() -> None:
    camera, target = np.zeros(3), np.array([0.0, 0.0, 2.0])
    assert phase_angle_deg(np.array([0.0, 0.0, -1.0]), camera, target) == pytest.approx(0.0)  # sun behind the camera
    assert phase_angle_deg(np.array([1.0, 0.0, 0.0]), camera, target) == pytest.approx(90.0)  # side-lit
    assert phase_angle_deg(np.array([0.0, 0.0, 1.0]), camera, target) == pytest.approx(180.0)  # into the sun
    lighting = Lighting(LightingConfig(sun_direction=(1.0, 0.0, -1.0), max_phase_angle_deg=60.0))
    assert lighting.target_lit(0.0, camera, target)  # 45°
    assert not Lighting(LightingConfig(sun_direction=(1.0, 0.0, 0.2))).target_lit(0.0, camera, target)  # 101°


def test_the_sun_sensor_reads_the_sun_in_the_base_frame_and_zero_in_the_shadow() -> None:
    lighting = Lighting(LightingConfig(sun_direction=(0.0, 3.0, 0.0), eclipses=((1.0, 2.0),)))
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, math.pi / 2)  # base yawed 90°: world y is base −x
    np.testing.assert_allclose(lighting.sun_in_base(0.0, rotation), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(lighting.sun_in_base(1.5, rotation), np.zeros(3))


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"eclipses": "5:2"}, "an eclipse must end after it starts"),
        ({"eclipses": "noon"}, "eclipses: 'noon' is not start:end"),
        ({"sun_direction": (0.0, 0.0, 0.0)}, "must not be the zero vector"),
        ({"sun_direction": (0.0, float("nan"), 1.0)}, "3 finite numbers"),
        ({"max_phase_angle_deg": 190.0}, r"within \(0, 180\]"),
    ],
)
def test_bad_lighting_parameters_are_refused_with_the_reason(config: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        DynamicsConfig(**config).validate()


def fixes(config: DynamicsConfig, periods: int) -> dict[float, np.ndarray]:
    core = DynamicsCore(config)
    found = {}
    for _ in range(periods):
        result = core.advance_period()
        if result.navigation is not None:
            found[round(result.time, 6)] = result.navigation.pose_in_base.translation
    return found


def test_relative_navigation_goes_dark_in_the_shadow_and_comes_back_with_the_same_noise() -> None:
    lit = fixes(DynamicsConfig(), 300)
    dark = fixes(DynamicsConfig(eclipses="1:2"), 300)
    assert not [t for t in dark if 1.0 <= t < 2.0]
    assert [t for t in lit if 1.0 <= t < 2.0]  # the camera's fixes the shadow took away
    after = [t for t in lit if t >= 2.0]
    assert after and all(np.array_equal(lit[t], dark[t]) for t in after)  # the noise sequence did not shift


def test_the_sun_behind_the_target_blinds_relative_navigation() -> None:
    config = DynamicsConfig()
    toward_target = tuple(config.target_position)  # the servicer's camera at the origin looks into the sun
    assert fixes(DynamicsConfig(sun_direction=toward_target), 100) == {}  # type: ignore[arg-type]
    assert len(fixes(config, 100)) > 10
