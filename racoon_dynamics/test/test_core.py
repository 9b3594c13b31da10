"""One control period: the command watchdog, invalid commands, the grasp, configuration, reset."""

from __future__ import annotations

import numpy as np
import pytest

from racoon_dynamics.commands import GRIPPER_CLOSE, ValidCommand
from racoon_dynamics.core import (
    COMMAND_NOMINAL,
    COMMAND_SAFE_DEADLINE,
    COMMAND_SAFE_INVALID,
    DynamicsConfig,
    DynamicsCore,
)


@pytest.fixture
def core(servicer, target) -> DynamicsCore:
    return DynamicsCore(DynamicsConfig(), servicer, target)


def command(torque: float = 0.3, gripper: int = 0) -> ValidCommand:
    return ValidCommand(np.full(7, torque), gripper, None)


def test_without_commands_the_safe_command_applies(core) -> None:
    result = core.advance_period()
    assert result.command_state == COMMAND_SAFE_DEADLINE
    assert result.command_reason == "no joint command received yet"


def test_a_missed_deadline_triggers_the_safe_command_within_two_periods(core) -> None:
    core.receive_command(command())
    states = [core.advance_period().command_state for _ in range(4)]
    # The command answers the state at t; it is held while younger than 2 periods (20 ms).
    assert states == [COMMAND_NOMINAL, COMMAND_NOMINAL, COMMAND_NOMINAL, COMMAND_SAFE_DEADLINE]
    velocity = core.simulator.joint_velocity.copy()
    assert core.advance_period().command_state == COMMAND_SAFE_DEADLINE
    limit = core.servicer.torque_limit
    assert np.array_equal(core.simulator.applied.joint_torque, np.clip(-2.0 * velocity, -limit, limit))


def test_an_invalid_command_applies_the_safe_command_until_a_valid_one(core) -> None:
    core.receive_command(command())
    core.advance_period()
    core.reject_command("command 7 rejected: non-finite torque on ['joint_2']")
    result = core.advance_period()
    assert result.command_state == COMMAND_SAFE_INVALID and "non-finite" in result.command_reason
    core.receive_command(command())
    assert core.advance_period().command_state == COMMAND_NOMINAL
    assert core.rejected_commands == 1


def test_closing_far_from_the_target_is_a_failed_grasp(core) -> None:
    core.receive_command(command(0.0, GRIPPER_CLOSE))
    result = core.advance_period()
    assert result.grasp is not None and not result.grasp.captured
    assert "position error" in result.grasp.reason
    assert core.grasp_attempts == 1 and not core.simulator.attached


def test_reset_restores_the_initial_state(core) -> None:
    initial = core.simulator.q.copy()
    core.receive_command(command(2.0))
    for _ in range(20):
        core.advance_period()
    assert not np.array_equal(core.simulator.q, initial)
    core.reset()
    assert np.array_equal(core.simulator.q, initial) and core.simulator.time == 0.0


def test_configuration_from_parameters() -> None:
    config = DynamicsConfig.from_mapping({"control_rate_hz": 50, "target_omega_deg_s": [1, 2, 3]})
    assert config.steps_per_period == 20 and config.target_omega_deg_s == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match=r"unknown dynamics parameters \['gravity'\]"):
        DynamicsConfig.from_mapping({"gravity": 9.81})
    with pytest.raises(ValueError, match="whole number"):
        DynamicsConfig.from_mapping({"control_rate_hz": 300})
    with pytest.raises(ValueError, match="flying_mode"):
        DynamicsConfig.from_mapping({"flying_mode": "hovering"})
    with pytest.raises(ValueError, match="initial_joint_position must be 7 finite numbers"):
        DynamicsConfig.from_mapping({"initial_joint_position": [0.0] * 6})
    with pytest.raises(ValueError, match="control_rate_hz must be a finite number > 0"):
        DynamicsConfig.from_mapping({"control_rate_hz": float("nan")})


def test_contacts_are_counted_since_the_reset_once_per_onset() -> None:
    """The target 1 cm from the folded arm's shoulder, closing at 5 cm/s: one contact event (link 1), however
    many periods it lasts, its depth kept; a reset starts the count again."""
    core = DynamicsCore(DynamicsConfig(target_position=(-0.2, 0.5638, 1.5082), target_velocity=(0.0, -0.0399, -0.0301),
                                       target_omega_deg_s=(0.0, 0.0, 0.0)))  # fmt: skip
    touching = [bool(core.advance_period().contacts) for _ in range(150)]
    assert sum(touching) > 1 and not touching[-1]  # several periods of contact, then apart
    assert core.contact_events >= 1 and 0.0 < core.deepest_contact < 0.005
    onsets = sum(1 for before, now in zip([False, *touching], touching, strict=False) if now and not before)
    assert core.contact_events == onsets
    core.reset()
    assert core.contact_events == 0 and core.deepest_contact == 0.0
