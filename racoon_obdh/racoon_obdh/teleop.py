"""Manual mode: the operator's end-effector twist, as it travels in a ``teleop`` telecommand.

In manual mode (thesis §2.3.2) the operator commands the tool's twist; the OBDH turns it into joint
rates with the same planner (STR, collision avoidance) and the same NMPC constraints as the
autonomous sequence, so no limit is lifted. A twist is a dead-man command: it holds for
``duration`` seconds of on-board time and then decays to zero, so a lost link or a silent
operator leaves the arm still, never drifting.

Arguments (all ``name=value``, signed with the telecommand):

- ``linear=vx,vy,vz`` [m/s] and ``angular=wx,wy,wz`` [rad/s] — each optional, default zero;
- ``frame=tool|world`` — axes of the twist (default ``tool``: the hand controller sees the tool camera);
- ``duration=s`` — how long the twist holds (default 0.5 s, at most ``MAX_DURATION_S``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

MAX_LINEAR_MPS = 0.05
MAX_ANGULAR_RAD_S = 0.1
MAX_DURATION_S = 2.0
DEFAULT_DURATION_S = 0.5
KNOWN_ARGUMENTS = ("linear", "angular", "frame", "duration")


class TeleopError(ValueError):
    """A teleop telecommand whose arguments cannot be executed (the OBDH nacks it as malformed)."""


@dataclass(frozen=True)
class TeleopTwist:
    linear: np.ndarray  # [m/s]
    angular: np.ndarray  # [rad/s]
    frame: str  # "tool" or "world"
    duration_s: float

    def in_world(self, tool_rotation: np.ndarray) -> np.ndarray:
        """The twist [v, ω] in world axes (the planner's), given the tool's orientation."""
        if self.frame == "world":
            return np.concatenate([self.linear, self.angular])
        return np.concatenate([tool_rotation @ self.linear, tool_rotation @ self.angular])

    def arguments(self) -> list[str]:
        """The telecommand arguments that encode this twist (what the console signs)."""
        return [
            "linear=" + ",".join(f"{x:.6g}" for x in self.linear),
            "angular=" + ",".join(f"{x:.6g}" for x in self.angular),
            f"frame={self.frame}",
            f"duration={self.duration_s:.6g}",
        ]


def _vector(text: str, name: str, limit: float, unit: str) -> np.ndarray:
    try:
        values = np.array([float(part) for part in text.split(",")])
    except ValueError:
        raise TeleopError(f"{name}={text[:40]!r} is not three numbers") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise TeleopError(f"{name} needs three finite numbers, got {text[:40]!r}")
    norm = float(np.linalg.norm(values))
    if norm > limit:
        raise TeleopError(f"{name} {norm:.3g} {unit} exceeds the manual-mode limit {limit:g} {unit}")
    return values


def parse_teleop(arguments: Mapping[str, str]) -> TeleopTwist:
    """Validate a teleop telecommand's arguments; ``TeleopError`` says what is wrong."""
    unknown = sorted(set(arguments) - set(KNOWN_ARGUMENTS))
    if unknown:
        raise TeleopError(f"unknown teleop argument(s) {', '.join(unknown)}; known: {', '.join(KNOWN_ARGUMENTS)}")
    linear = _vector(arguments.get("linear", "0,0,0"), "linear", MAX_LINEAR_MPS, "m/s")
    angular = _vector(arguments.get("angular", "0,0,0"), "angular", MAX_ANGULAR_RAD_S, "rad/s")
    frame = arguments.get("frame", "tool")
    if frame not in ("tool", "world"):
        raise TeleopError(f"frame must be tool or world, got {frame[:20]!r}")
    try:
        duration = float(arguments.get("duration", str(DEFAULT_DURATION_S)))
    except ValueError:
        raise TeleopError(f"duration={arguments['duration'][:20]!r} is not a number") from None
    if not (math.isfinite(duration) and 0.0 < duration <= MAX_DURATION_S):
        raise TeleopError(f"duration must be in (0, {MAX_DURATION_S:g}] s, got {duration:g}")
    return TeleopTwist(linear, angular, frame, duration)
