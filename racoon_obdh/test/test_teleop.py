"""The operator's twist in a teleop telecommand: what is accepted, what is refused and why."""

from __future__ import annotations

import numpy as np
import pytest

from racoon_obdh.teleop import MAX_DURATION_S, TeleopError, TeleopTwist, parse_teleop


def test_a_twist_round_trips_through_its_arguments() -> None:
    twist = TeleopTwist(np.array([0.01, -0.02, 0.0]), np.array([0.0, 0.05, 0.0]), "world", 1.5)
    parsed = parse_teleop(dict(argument.split("=", 1) for argument in twist.arguments()))
    assert np.allclose(parsed.linear, twist.linear) and np.allclose(parsed.angular, twist.angular)
    assert (parsed.frame, parsed.duration_s) == ("world", 1.5)


def test_defaults_are_a_short_still_twist_in_the_tool_frame() -> None:
    parsed = parse_teleop({})
    assert not parsed.linear.any() and not parsed.angular.any()
    assert parsed.frame == "tool" and 0 < parsed.duration_s <= MAX_DURATION_S


def test_the_tool_frame_is_rotated_into_world_axes() -> None:
    twist = parse_teleop({"linear": "0,0,0.01"})
    quarter_turn_about_x = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    assert np.allclose(twist.in_world(quarter_turn_about_x)[:3], [0.0, -0.01, 0.0])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"linear": "0.1,0,0"}, "exceeds the manual-mode limit"),
        ({"angular": "0,0,1"}, "exceeds the manual-mode limit"),
        ({"linear": "nan,0,0"}, "three finite numbers"),
        ({"linear": "1,2"}, "three finite numbers"),
        ({"linear": "a,b,c"}, "is not three numbers"),
        ({"frame": "camera"}, "frame must be tool or world"),
        ({"duration": "10"}, "duration must be in"),
        ({"duration": "-1"}, "duration must be in"),
        ({"duration": "soon"}, "is not a number"),
        ({"speed": "1"}, "unknown teleop argument"),
    ],
)
def test_bad_arguments_are_refused_with_the_reason(arguments: dict[str, str], message: str) -> None:
    with pytest.raises(TeleopError, match=message):
        parse_teleop(arguments)
