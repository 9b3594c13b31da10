"""The link geometry over one day against an independent computation: spherical trigonometry on sub-satellite points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from racoon_relay.geometry import (
    EARTH_RADIUS,
    EARTH_RATE,
    GEO_RADIUS,
    LIGHT_SPEED,
    GeometryConfig,
    LinkGeometry,
)

DAY = 86_400.0
CONFIG = GeometryConfig(leo_inclination_deg=51.6, leo_raan_deg=30.0, leo_phase_deg=10.0)


def independent(t: float, c: GeometryConfig) -> tuple[float, bool]:
    """GEO–LEO range and visibility from the sub-satellite points (law of cosines, limb angles)."""
    i, raan = math.radians(c.leo_inclination_deg), math.radians(c.leo_raan_deg)
    r_leo = EARTH_RADIUS + c.leo_altitude_km * 1e3
    u = math.radians(c.leo_phase_deg) + math.sqrt(3.986004418e14 / r_leo**3) * t
    latitude = math.asin(math.sin(i) * math.sin(u))
    longitude = math.atan2(math.cos(i) * math.sin(u), math.cos(u)) + raan - EARTH_RATE * t  # Earth-fixed
    separation = math.acos(math.cos(latitude) * math.cos(longitude - math.radians(c.geo_longitude_deg)))
    distance = math.sqrt(GEO_RADIUS**2 + r_leo**2 - 2 * GEO_RADIUS * r_leo * math.cos(separation))
    grazing = EARTH_RADIUS + c.grazing_altitude_km * 1e3
    visible = separation < math.acos(grazing / r_leo) + math.acos(grazing / GEO_RADIUS)
    return distance, visible


def test_one_day_of_ranges_and_windows_agrees_with_spherical_trigonometry() -> None:
    geometry = LinkGeometry(CONFIG)
    times = np.arange(0.0, DAY, 30.0)
    ours = [(geometry.space_range(t), geometry.space_visible(t)) for t in times]
    theirs = [independent(t, CONFIG) for t in times]
    ranges = np.array([[a[0], b[0]] for a, b in zip(ours, theirs, strict=True)])
    assert np.abs(ranges[:, 0] - ranges[:, 1]).max() < 1.0  # [m]
    disagree = [t for t, a, b in zip(times, ours, theirs, strict=True) if a[1] != b[1]]
    assert len(disagree) <= 2  # only a sample right at a window's edge may differ
    visible = np.array([v for _, v in theirs])
    windows = np.count_nonzero(np.diff(visible.astype(int)) == -1)
    assert 10 <= windows <= 16  # ~15 orbits a day, occulted once each for most of them
    assert 0.4 < visible.mean() < 0.8


def test_delays_are_those_of_a_geo_relay() -> None:
    geometry = LinkGeometry(CONFIG)
    times = [t for t in np.arange(0.0, DAY, 60.0) if geometry.up(t)]
    delays = np.array([geometry.one_way_delay(t) for t in times])
    assert delays.min() > 0.24 and delays.max() < 0.31  # ≈ 0.25–0.3 s one way (thesis §2.2.1)
    first = geometry.one_way_delay(times[0])
    expected = (geometry.ground_range + independent(times[0], CONFIG)[0]) / LIGHT_SPEED + CONFIG.processing_delay_s
    assert first == pytest.approx(expected, abs=1e-8)
    assert 2 * delays.mean() == pytest.approx(0.56, abs=0.04)  # the ~0.6 s round trip measured at TUM


def test_the_relay_stays_above_the_garching_horizon() -> None:
    geometry = LinkGeometry(CONFIG)
    assert geometry.geo_elevation_deg == pytest.approx(34.5, abs=0.5)  # 48.3° N, relay 1.3° east
    assert not LinkGeometry(GeometryConfig(geo_longitude_deg=120.0)).up(0.0)  # below that horizon


def test_the_next_window_change_is_found_to_the_millisecond() -> None:
    geometry = LinkGeometry(CONFIG)
    t = 1234.0
    change = geometry.next_change(t)
    assert change is not None and change > 0
    state = geometry.up(t)
    assert geometry.up(t + change - 0.002) == state
    assert geometry.up(t + change + 0.002) != state


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(ValueError, match="ground_latitude_deg"):
        GeometryConfig(ground_latitude_deg=100.0)
    with pytest.raises(ValueError, match="leo_altitude_km"):
        GeometryConfig(leo_altitude_km=50.0)
