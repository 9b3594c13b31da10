"""Validation of joint commands at the dynamics' boundary, and the safe command.

A command is rejected, with its reason, when a value is NaN or infinite, when its length or joint
names do not match the arm, when the gripper code is unknown, or when a torque exceeds
``reject_ratio`` times its limit (that is garbage, not a saturating request: torques between the
limit and that bound are saturated and flagged by the simulator). Rejected commands and missed
deadlines are answered by the safe command: joint damping τ = −K_d θ̇, zero base wrench.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

GRIPPER_KEEP, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2


@dataclass(frozen=True)
class ValidCommand:
    joint_torque: np.ndarray
    gripper: int
    base_wrench: np.ndarray | None


class CommandError(ValueError):
    """A joint command that must not be applied; the message says why."""


def validate_command(
    joint_names: Sequence[str],
    joint_torque: Sequence[float],
    gripper: int,
    apply_base_wrench: bool,
    base_wrench: Sequence[float],
    model_joint_names: Sequence[str],
    torque_limit: np.ndarray,
    reject_ratio: float = 10.0,
) -> ValidCommand:
    """The command in the model's joint order, or ``CommandError`` with the reason."""
    n = len(model_joint_names)
    torque = np.asarray(joint_torque, dtype=float)
    if torque.shape != (n,):
        raise CommandError(f"joint_torque has {torque.size} values, the arm has {n} joints")
    if len(joint_names) not in (0, n):
        raise CommandError(f"joint_names has {len(joint_names)} names, the arm has {n} joints")
    if joint_names:
        unknown = [name for name in joint_names if name not in model_joint_names]
        if unknown:
            raise CommandError(f"unknown joint names {unknown}")
        if len(set(joint_names)) != n:
            raise CommandError("joint_names repeats a joint")
        order = [list(joint_names).index(name) for name in model_joint_names]
        torque = torque[order]
    if not np.all(np.isfinite(torque)):
        bad = [model_joint_names[i] for i in np.flatnonzero(~np.isfinite(torque))]
        raise CommandError(f"non-finite torque on {bad}")
    over = np.abs(torque) > reject_ratio * torque_limit
    if np.any(over):
        worst = int(np.argmax(np.abs(torque) / torque_limit))
        raise CommandError(
            f"torque {torque[worst]:.3g} N·m on {model_joint_names[worst]} is beyond {reject_ratio:g}x its "
            f"limit {torque_limit[worst]:g} N·m"
        )
    if gripper not in (GRIPPER_KEEP, GRIPPER_OPEN, GRIPPER_CLOSE):
        raise CommandError(f"unknown gripper code {gripper}")
    wrench = None
    if apply_base_wrench:
        wrench = np.asarray(base_wrench, dtype=float)
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise CommandError("base_wrench must be six finite numbers")
    return ValidCommand(torque, int(gripper), wrench)


def safe_torque(joint_velocity: np.ndarray, damping: float, torque_limit: np.ndarray) -> np.ndarray:
    """Joint damping τ = −K_d θ̇ within the limits: brings the arm to rest without a reference."""
    if not math.isfinite(damping) or damping < 0.0:
        raise ValueError(f"safe-command damping must be finite and ≥ 0, got {damping}")
    return np.clip(-damping * joint_velocity, -torque_limit, torque_limit)
