"""racoon_msgs: every field documented with its unit and frame; every type builds and round-trips."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message

import racoon_msgs.msg as racoon
from racoon_testing import ROOT

MSG_DIR = ROOT / "racoon_msgs" / "msg"
MESSAGE_FILES = sorted(MSG_DIR.glob("*.msg"))
NUMERIC = re.compile(r"^float(32|64)")
GEOMETRIC = re.compile(r"^geometry_msgs/(Pose|Twist|Vector3|Point|Wrench)")
FRAMES = ("world", "base", "target", "capture_point", "tool")


def field_lines(path: Path) -> list[tuple[str, str, str]]:
    """(type, name, comment) of every field and constant line."""
    rows = []
    for line in path.read_text().splitlines():
        code, _, comment = line.partition("#")
        if code.strip():
            field_type, name = code.split()[:2]
            rows.append((field_type, name, comment.strip()))
    return rows


def test_the_design_set_exists() -> None:
    names = {p.stem for p in MESSAGE_FILES}
    assert names == {
        "ServicerState", "TargetState", "JointCommand", "Telecommand", "TelecommandAck", "Telemetry",
        "MissionStatus", "ControllerStatus", "LinkStatus", "CollisionStatus", "GripperState", "ContactSensing",
    }  # fmt: skip
    cmake = (ROOT / "racoon_msgs" / "CMakeLists.txt").read_text()
    for name in names:
        assert f'"msg/{name}.msg"' in cmake


@pytest.mark.parametrize("path", MESSAGE_FILES, ids=lambda p: p.stem)
def test_every_field_is_commented_with_unit_and_frame(path: Path) -> None:
    for field_type, name, comment in field_lines(path):
        assert comment, f"{path.name}: field {name} has no comment"
        if NUMERIC.match(field_type) and "=" not in name:
            assert "[" in comment, f"{path.name}: {name} ({field_type}) needs a unit in [brackets]"
        if GEOMETRIC.match(field_type):
            assert "[" in comment, f"{path.name}: {name} needs a unit"
            assert any(frame in comment for frame in FRAMES), f"{path.name}: {name} needs its frame"


@pytest.mark.parametrize("path", MESSAGE_FILES, ids=lambda p: p.stem)
def test_every_type_round_trips_through_cdr(path: Path) -> None:
    message_type = getattr(racoon, path.stem)
    message = message_type()
    if hasattr(message, "header"):
        message.header.frame_id = "world"
        message.header.stamp.sec = 12
    assert deserialize_message(serialize_message(message), message_type) == message


def test_a_filled_servicer_state_round_trips() -> None:
    state = racoon.ServicerState()
    state.joint_names = [f"joint_{i}" for i in range(1, 8)]
    state.joint_position = [0.1 * i for i in range(7)]
    state.torque_saturated = [False] * 6 + [True]
    state.flying_mode = racoon.ServicerState.FREE_FLYING
    state.command_state = racoon.ServicerState.COMMAND_SAFE_DEADLINE
    state.command_reason = "no joint command for 20 ms"
    decoded = deserialize_message(serialize_message(state), racoon.ServicerState)
    assert decoded == state
    assert list(decoded.joint_position) == pytest.approx([0.1 * i for i in range(7)])


def test_telecommand_tag_is_exactly_32_bytes() -> None:
    command = racoon.Telecommand()
    # The generated setter takes a list of ints; a `bytes` object fails in numpy
    # (rosidl_generator_py 0.22), so signers must assign `list(digest)`.
    command.auth_tag = list(range(32))
    assert bytes(command.auth_tag.tolist()) == bytes(range(32))
    # Field checks are off unless ROS_PYTHON_CHECK_FIELDS=1 (a 31-byte tag then serialises
    # silently): the message layer does not validate, every receiving node must.
    checked = racoon.Telecommand(check_fields=True)
    with pytest.raises(AssertionError):
        checked.auth_tag = [0] * 31
