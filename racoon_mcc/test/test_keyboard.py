"""Keyboard tele-operation: keys → Joy axes, held while the terminal repeats the key, zero after."""

from __future__ import annotations

import subprocess
import sys

import pytest

from racoon_mcc.joy import JoyMapping
from racoon_mcc.keyboard import KeyboardJoy


def test_a_key_deflects_its_axis_for_the_hold_time_and_repeats_renew_it() -> None:
    keys = KeyboardJoy(hold_s=0.6)
    assert keys.press("w", 0.0) and keys.press("F", 0.0)  # +x, and -z (either case)
    assert keys.axes(0.1) == [1.0, 0.0, -1.0, 0.0, 0.0, 0.0]
    keys.press("w", 0.5)  # the terminal's repeat
    assert keys.axes(0.9) == [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # -z expired at 0.6, +x renewed to 1.1
    assert keys.axes(1.1) == [0.0] * 6
    keys.press("u", 2.0)
    assert keys.press(" ", 2.1) and keys.axes(2.2) == [0.0] * 6  # space stops everything at once
    assert not keys.press("x", 3.0) and keys.axes(3.0) == [0.0] * 6
    with pytest.raises(ValueError, match="hold_s"):
        KeyboardJoy(hold_s=0.0)


def test_keys_map_through_the_space_mouse_mapping_to_the_tool_axes() -> None:
    keys = KeyboardJoy()
    keys.press("a", 0.0)
    keys.press("o", 0.0)
    linear, angular = JoyMapping().twist(keys.axes(0.1))
    assert list(linear) == [0.0, 0.03, 0.0] and list(angular) == [0.0, 0.0, -0.05]


def test_without_a_terminal_it_says_so() -> None:
    result = subprocess.run([sys.executable, "-m", "racoon_mcc.keyboard"], stdin=subprocess.DEVNULL,
                            capture_output=True, text=True, timeout=60)  # fmt: skip
    assert result.returncode == 2 and "stdin is not a terminal" in result.stderr
