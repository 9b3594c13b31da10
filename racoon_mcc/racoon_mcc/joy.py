"""Tele-operation from a joystick or a 3D space mouse (sensor_msgs/Joy): axes → a tool twist.

A YAML mapping (``config/joy_*.yaml``) names the Joy axis of each twist component, the scale at
full deflection, a dead zone and a dead-man button. ``JoyTeleop`` turns the latest input into
``teleop`` telecommands (racoon_obdh.teleop) at most every ``period_s``: each twist holds for
``2 × period_s`` on board, so a steady stick moves the tool smoothly through the link's jitter.
No input for ``deadman_timeout_s``, or the dead-man button released, sends one zero twist and then
nothing — and the OBDH's own hold time stops the arm even if that zero twist is lost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from racoon_obdh.teleop import MAX_ANGULAR_RAD_S, MAX_LINEAR_MPS, TeleopTwist


@dataclass(frozen=True)
class JoyMapping:
    linear_axes: tuple[int, int, int] = (0, 1, 2)  # Joy axis per tool x, y, z; -1: not mapped
    angular_axes: tuple[int, int, int] = (3, 4, 5)
    linear_scale: float = 0.03  # [m/s] at full deflection
    angular_scale: float = 0.05  # [rad/s] at full deflection
    deadzone: float = 0.1  # |axis| below this reads as zero
    deadman_button: int = -1  # Joy button that must be held; -1: none
    frame: str = "tool"

    def __post_init__(self) -> None:
        if self.frame not in ("tool", "world"):
            raise ValueError(f"joy mapping frame must be tool or world, got {self.frame!r}")
        if not (0.0 <= self.deadzone < 1.0 and self.linear_scale >= 0 and self.angular_scale >= 0):
            raise ValueError("joy mapping needs 0 ≤ deadzone < 1 and scales ≥ 0")

    @classmethod
    def from_yaml(cls, path: str | Path) -> JoyMapping:
        try:
            document = yaml.safe_load(Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError) as error:
            raise ValueError(f"cannot read the joy mapping {path}: {error}") from None
        unknown = sorted(set(document) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"joy mapping {path}: unknown keys {unknown}")
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in document.items()}
        return cls(**values)

    def twist(self, axes: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        def read(indices: tuple[int, int, int], scale: float) -> np.ndarray:
            values = np.array([axes[i] if 0 <= i < len(axes) else 0.0 for i in indices], dtype=float)
            values[~np.isfinite(values)] = 0.0
            values[np.abs(values) < self.deadzone] = 0.0
            return np.clip(values, -1.0, 1.0) * scale

        return read(self.linear_axes, self.linear_scale), read(self.angular_axes, self.angular_scale)


def _limited(vector: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector if norm <= limit else vector * (limit / norm)


class JoyTeleop:
    def __init__(self, mapping: JoyMapping, period_s: float = 0.2, deadman_timeout_s: float = 0.5) -> None:
        self.mapping, self.period, self.timeout = mapping, period_s, deadman_timeout_s
        self.input: tuple[float, np.ndarray, np.ndarray] | None = None  # (time, linear, angular)
        self.last_sent = -math.inf
        self.moving = False

    def update(self, now: float, axes: Sequence[float], buttons: Sequence[int]) -> None:
        button = self.mapping.deadman_button
        held = button < 0 or (button < len(buttons) and bool(buttons[button]))
        linear, angular = self.mapping.twist(axes) if held else (np.zeros(3), np.zeros(3))
        self.input = (now, linear, angular)

    def poll(self, now: float) -> TeleopTwist | None:
        """The twist to send now, or None (rate limit, or nothing to say)."""
        active = self.input is not None and now - self.input[0] <= self.timeout
        linear, angular = (self.input[1], self.input[2]) if active and self.input else (np.zeros(3), np.zeros(3))
        if not (np.any(linear) or np.any(angular)):
            if self.moving:  # released or timed out: say "stop" once, at once
                self.moving = False
                self.last_sent = now
                return TeleopTwist(np.zeros(3), np.zeros(3), self.mapping.frame, self.period)
            return None
        if now - self.last_sent < self.period - 1e-9:
            return None
        self.moving = True
        self.last_sent = now
        return TeleopTwist(_limited(linear, MAX_LINEAR_MPS), _limited(angular, MAX_ANGULAR_RAD_S), self.mapping.frame,
                           2 * self.period)  # fmt: skip
