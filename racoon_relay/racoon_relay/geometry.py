"""Where the ground station, the GEO relay and the servicer are, and what that does to the link (thesis §2.2.1).

Frames: an Earth-centred inertial frame whose x axis is the Greenwich meridian at t = 0; the Earth
turns at ``EARTH_RATE`` about z. Spherical Earth. The servicer flies a circular LEO orbit (two-body:
the circular special case of Kepler's problem, with its altitude, inclination, RAAN and phase); the
relay is geostationary at a longitude; the ground station turns with the Earth.

The TM/TC path is ground ↔ GEO ↔ LEO. Its one-way delay is the light time over the two ranges
plus a processing delay (thesis Fig. 2.5; ≈ 0.25–0.3 s one way, ≈ 0.6 s round trip measured at
TUM). The link is up when the relay is above the ground station's minimum elevation and the GEO–LEO
line of sight clears the Earth (plus a grazing margin for the atmosphere).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EARTH_MU = 3.986004418e14  # [m³/s²]
EARTH_RADIUS = 6_378_137.0  # [m], equatorial
EARTH_RATE = 7.2921150e-5  # [rad/s], sidereal
LIGHT_SPEED = 299_792_458.0  # [m/s]
GEO_RADIUS = (EARTH_MU / EARTH_RATE**2) ** (1.0 / 3.0)  # [m] ≈ 42 164 km


@dataclass(frozen=True)
class GeometryConfig:
    ground_latitude_deg: float = 48.265  # Garching (TUM)
    ground_longitude_deg: float = 11.670
    geo_longitude_deg: float = 13.0  # a data-relay satellite over Europe
    leo_altitude_km: float = 500.0
    leo_inclination_deg: float = 51.6
    leo_raan_deg: float = 0.0
    leo_phase_deg: float = 0.0  # argument of latitude at t = 0
    min_elevation_deg: float = 5.0  # of the relay above the ground station's horizon
    grazing_altitude_km: float = 100.0  # the GEO–LEO ray must pass at least this high
    processing_delay_s: float = 0.02  # one way: ground station, relay transponder and on-board stack

    def __post_init__(self) -> None:
        if not -90.0 <= self.ground_latitude_deg <= 90.0:
            raise ValueError(f"ground_latitude_deg must be within ±90, got {self.ground_latitude_deg}")
        if not self.leo_altitude_km > self.grazing_altitude_km >= 0.0:
            raise ValueError("leo_altitude_km must be above grazing_altitude_km, which must be ≥ 0")
        if not self.processing_delay_s >= 0.0:
            raise ValueError(f"processing_delay_s must be ≥ 0, got {self.processing_delay_s}")


def rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


class LinkGeometry:
    def __init__(self, config: GeometryConfig | None = None) -> None:
        self.config = c = config or GeometryConfig()
        lat, lon = math.radians(c.ground_latitude_deg), math.radians(c.ground_longitude_deg)
        self.ground_fixed = EARTH_RADIUS * np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon),
                                                     math.sin(lat)])  # fmt: skip
        geo = math.radians(c.geo_longitude_deg)
        self.geo_fixed = GEO_RADIUS * np.array([math.cos(geo), math.sin(geo), 0.0])
        self.leo_radius = EARTH_RADIUS + c.leo_altitude_km * 1e3
        self.leo_rate = math.sqrt(EARTH_MU / self.leo_radius**3)  # mean motion [rad/s]
        self.orbit_plane = rotation_z(math.radians(c.leo_raan_deg)) @ rotation_x(math.radians(c.leo_inclination_deg))
        # Both ends of the first hop turn with the Earth: its range and elevation never change.
        self.ground_range = float(np.linalg.norm(self.geo_fixed - self.ground_fixed))
        line = (self.geo_fixed - self.ground_fixed) / self.ground_range
        self.geo_elevation_deg = math.degrees(math.asin(float(line @ self.ground_fixed) / EARTH_RADIUS))

    @property
    def orbit_period_s(self) -> float:
        return 2.0 * math.pi / self.leo_rate

    def servicer_position(self, t: float) -> np.ndarray:
        """The servicer in the inertial frame [m]: a circular orbit, u = phase + n t."""
        u = math.radians(self.config.leo_phase_deg) + self.leo_rate * t
        return self.orbit_plane @ (self.leo_radius * np.array([math.cos(u), math.sin(u), 0.0]))

    def relay_position(self, t: float) -> np.ndarray:
        return rotation_z(EARTH_RATE * t) @ self.geo_fixed

    def ground_position(self, t: float) -> np.ndarray:
        return rotation_z(EARTH_RATE * t) @ self.ground_fixed

    def space_range(self, t: float) -> float:
        """GEO–LEO distance [m]."""
        return float(np.linalg.norm(self.relay_position(t) - self.servicer_position(t)))

    def space_visible(self, t: float) -> bool:
        """Whether the GEO–LEO segment clears the Earth's limb (plus the grazing margin)."""
        a, b = self.relay_position(t), self.servicer_position(t)
        d = b - a
        s = float(np.clip(-(a @ d) / (d @ d), 0.0, 1.0))  # closest point of the segment to the centre
        return float(np.linalg.norm(a + s * d)) > EARTH_RADIUS + self.config.grazing_altitude_km * 1e3

    def up(self, t: float) -> bool:
        return self.geo_elevation_deg >= self.config.min_elevation_deg and self.space_visible(t)

    def one_way_delay(self, t: float) -> float:
        """Light time over ground–GEO and GEO–LEO plus processing [s] (the same both ways)."""
        return (self.ground_range + self.space_range(t)) / LIGHT_SPEED + self.config.processing_delay_s

    def next_change(self, t: float, horizon_s: float | None = None, step_s: float = 10.0) -> float | None:
        """Time from t until the link next opens or closes [s], to 1 ms; None if not within the horizon."""
        horizon = 2.0 * self.orbit_period_s if horizon_s is None else horizon_s
        now = self.up(t)
        previous = t
        while previous < t + horizon:
            probe = min(previous + step_s, t + horizon)
            if self.up(probe) != now:
                low, high = previous, probe
                while high - low > 1e-3:
                    middle = 0.5 * (low + high)
                    low, high = (middle, high) if self.up(middle) == now else (low, middle)
                return high - t
            previous = probe
        return None
