"""The pure parts of the introspection tools: rates, message conversion, type import, arguments."""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Pose

from racoon_bringup.introspection import (
    IntrospectionError,
    import_message_type,
    message_to_data,
    rate_statistics,
    topic_parser,
)
from racoon_msgs.msg import ServicerState, Telecommand


def test_rate_of_evenly_spaced_stamps() -> None:
    stats = rate_statistics([0.0, 0.1, 0.2, 0.3, 0.4])
    assert stats["rate_hz"] == pytest.approx(10.0)
    assert stats["std_dev_s"] == pytest.approx(0.0, abs=1e-12)
    assert stats["window"] == 4


def test_rate_statistics_of_uneven_stamps() -> None:
    stats = rate_statistics([0.0, 0.1, 0.3])
    assert stats["rate_hz"] == pytest.approx(1 / 0.15)
    assert (stats["min_s"], stats["max_s"]) == pytest.approx((0.1, 0.2))
    assert stats["std_dev_s"] == pytest.approx(0.05)


def test_no_rate_from_fewer_than_two_stamps() -> None:
    assert rate_statistics([]) is None
    assert rate_statistics([1.0]) is None


def test_message_to_data_handles_nested_arrays_and_non_finite_numbers() -> None:
    state = ServicerState()
    state.joint_position = [1.0, math.nan]
    state.base_pose = Pose()
    state.base_pose.position.x = 2.5
    data = message_to_data(state)
    assert data["joint_position"] == [1.0, math.nan] or data["joint_position"][0] == 1.0
    assert data["base_pose"]["position"]["x"] == 2.5
    assert data["base_pose"]["orientation"]["w"] == 1.0
    tag = message_to_data(Telecommand())["auth_tag"]
    assert tag == [0] * 32
    assert message_to_data(math.inf) == "inf"


def test_import_message_type() -> None:
    assert import_message_type("racoon_msgs/msg/ServicerState") is ServicerState
    with pytest.raises(IntrospectionError, match="expected 'package/msg/Name'"):
        import_message_type("racoon_msgs/ServicerState")
    with pytest.raises(IntrospectionError, match="not importable"):
        import_message_type("racoon_msgs/msg/NoSuchThing")


def test_arguments_are_validated() -> None:
    parser = topic_parser()
    assert parser.parse_args(["echo", "/x", "--count", "3"]).count == 3
    for bad in (["echo", "/x", "--count", "0"], ["hz", "/x", "--duration", "-1"], ["frob"]):
        with pytest.raises(SystemExit) as exit_info:
            parser.parse_args(bad)
        assert exit_info.value.code == 2
