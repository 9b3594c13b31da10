"""Joint-command validation: every bad input gets a reason; valid ones come back in model order."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from racoon_dynamics.commands import CommandError, safe_torque, validate_command

NAMES = tuple(f"joint_{i}" for i in range(1, 8))
LIMIT = np.array([5.0, 5.0, 2.2, 2.2, 1.0, 1.0, 0.5])
ZERO_WRENCH = [0.0] * 6


def check(torque, names=(), gripper=0, apply_wrench=False, wrench=ZERO_WRENCH):
    return validate_command(list(names), list(torque), gripper, apply_wrench, list(wrench), NAMES, LIMIT)


def test_a_valid_command_in_canonical_order() -> None:
    command = check([1.0] * 7, gripper=2)
    assert command.joint_torque.tolist() == [1.0] * 7 and command.gripper == 2 and command.base_wrench is None


def test_named_joints_are_reordered() -> None:
    names = list(reversed(NAMES))
    command = check([0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1], names=names)
    assert command.joint_torque.tolist() == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        ({"torque": [0.0] * 6}, "joint_torque has 6 values, the arm has 7 joints"),
        ({"torque": [0.0] * 7, "names": NAMES[:6]}, "joint_names has 6 names"),
        ({"torque": [0.0] * 7, "names": (*NAMES[:6], "elbow")}, "unknown joint names ['elbow']"),
        ({"torque": [0.0] * 7, "names": (*NAMES[:6], "joint_1")}, "repeats a joint"),
        ({"torque": [0.0, math.nan, 0, 0, 0, 0, 0]}, "non-finite torque on ['joint_2']"),
        ({"torque": [0.0, 0, 0, 0, 0, 0, math.inf]}, "non-finite torque on ['joint_7']"),
        ({"torque": [60.0, 0, 0, 0, 0, 0, 0]}, "beyond 10x its limit 5 N·m"),
        ({"torque": [0.0] * 7, "gripper": 9}, "unknown gripper code 9"),
        ({"torque": [0.0] * 7, "apply_wrench": True, "wrench": [0, 0, math.nan, 0, 0, 0]}, "six finite numbers"),
    ],
)
def test_bad_commands_are_rejected_with_their_reason(kwargs, reason) -> None:
    with pytest.raises(CommandError) as error:
        check(**kwargs)
    assert reason in str(error.value)


def test_torques_beyond_the_limit_but_within_the_bound_pass_for_saturation() -> None:
    assert check([9.0, 0, 0, 0, 0, 0, 0]).joint_torque[0] == 9.0


def test_safe_torque_damps_within_the_limits() -> None:
    velocity = np.array([1.0, -1.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    assert safe_torque(velocity, 2.0, LIMIT).tolist() == [-2.0, 2.0, 0.0, -2.2, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="damping"):
        safe_torque(velocity, -1.0, LIMIT)


# Fuzzing (issue 10): whatever arrives on /servicer/joint_command, validation either returns a
# finite, in-bound command in model order or raises CommandError with a reason — nothing else.
FUZZ_EXAMPLES = 2000
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(
    names=st.lists(st.sampled_from([*NAMES, "elbow", "", "joint_8"]), max_size=9),
    torque=st.lists(floats, max_size=9),
    gripper=st.integers(min_value=-(2**31), max_value=2**31),
    apply_wrench=st.booleans(),
    wrench=st.lists(floats, max_size=8),
)
def test_fuzzed_joint_commands_are_valid_or_refused_with_a_reason(names, torque, gripper, apply_wrench, wrench) -> None:
    try:
        command = validate_command(names, torque, gripper, apply_wrench, wrench, NAMES, LIMIT)
    except CommandError as error:
        assert str(error)  # a reason, always
        return
    assert command.joint_torque.shape == (7,) and np.all(np.isfinite(command.joint_torque))
    assert np.all(np.abs(command.joint_torque) <= 10 * LIMIT)
    assert command.base_wrench is None or np.all(np.isfinite(command.base_wrench))
