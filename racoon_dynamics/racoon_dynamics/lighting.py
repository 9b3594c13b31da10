"""Lighting: the sun, the Earth's shadow, and whether the servicer's camera sees the target lit.

The thesis lists the lighting condition among the conditions the AMM switches on (§2.3.2), beside
the link: relative navigation is vision-based, and a target in the Earth's shadow, or seen against
the sun, gives no pose. The model:

- the sun: a fixed direction in the world frame (over a capture of minutes the servicer's orbit
  turns it by a degree or two, which does not change what is lit);
- the Earth's shadow: eclipse windows in simulated time (``"start:end, ..."``), as the relay's
  outages are given; a scenario sets them (a GEO eclipse lasts up to 72 min around the equinoxes,
  a LEO one about a third of each orbit);
- the camera (the relative-navigation sensor, at the servicer's base) sees the target lit when the
  sun is up and the phase angle — between the directions from the target to the sun and from the
  target to the camera — is at most ``max_phase_angle_deg``: the face it looks at is in sunlight, and
  the sun is not in its field of view behind the target.

The dynamics drops relative-navigation fixes while the target is not lit, and gives the OBDH a
sun sensor (the sun's direction in the base frame; the zero vector in eclipse).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from racoon_dynamics.spatial import norm


@dataclass(frozen=True)
class LightingConfig:
    sun_direction: tuple[float, float, float] = (0.0, -0.5, -1.0)  # world, towards the sun: behind the servicer
    eclipses: tuple[tuple[float, float], ...] = ()  # [start, end) simulated seconds in the Earth's shadow
    max_phase_angle_deg: float = 90.0

    def __post_init__(self) -> None:
        if len(self.sun_direction) != 3 or not all(math.isfinite(x) for x in self.sun_direction):
            raise ValueError(f"sun_direction must be 3 finite numbers, got {list(self.sun_direction)!r}")
        if float(np.linalg.norm(self.sun_direction)) < 1e-9:  # (a sequence, as configured)
            raise ValueError("sun_direction must not be the zero vector")
        for start, end in self.eclipses:
            if not end > start:
                raise ValueError(f"an eclipse must end after it starts, got [{start}, {end})")
        if not 0.0 < self.max_phase_angle_deg <= 180.0:
            raise ValueError(f"max_phase_angle_deg must be within (0, 180], got {self.max_phase_angle_deg}")


def phase_angle_deg(sun_world: np.ndarray, camera: np.ndarray, target: np.ndarray) -> float:
    """The angle at the target between the sun's direction and the camera's [deg]."""
    to_camera = camera - target
    distance = norm(to_camera)
    if distance < 1e-9:
        return 0.0
    cosine = float(np.dot(sun_world, to_camera)) / (norm(sun_world) * distance)
    return math.degrees(math.acos(max(-1.0, min(1.0, cosine))))


class Lighting:
    def __init__(self, config: LightingConfig | None = None) -> None:
        self.config = config or LightingConfig()
        direction = np.asarray(self.config.sun_direction, dtype=float)
        self.sun_world = direction / np.linalg.norm(direction)

    def sunlit(self, time: float) -> bool:
        return not any(start <= time < end for start, end in self.config.eclipses)

    def sun_in_base(self, time: float, base_rotation: np.ndarray) -> np.ndarray:
        """What a sun sensor on the base reads: the unit sun direction in the base frame; zero in eclipse."""
        return base_rotation.T @ self.sun_world if self.sunlit(time) else np.zeros(3)

    def target_lit(self, time: float, camera: np.ndarray, target: np.ndarray) -> bool:
        """Whether the camera at ``camera`` sees the target at ``target`` (world positions) lit."""
        if not self.sunlit(time):
            return False
        return phase_angle_deg(self.sun_world, camera, target) <= self.config.max_phase_angle_deg
