"""The console's telecommands: sequences never reused, tags the OBDH verifies, and the Joy tele-operation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from racoon_common.telecommand_auth import write_key
from racoon_mcc.console import Console, SequenceCounter, describe_ack
from racoon_mcc.joy import JoyMapping, JoyTeleop
from racoon_obdh.telecommands import ACCEPTED, NACK_AUTH, TelecommandVerifier
from racoon_obdh.teleop import MAX_LINEAR_MPS, parse_teleop


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    path = tmp_path / "tc.key"
    write_key(path)
    return path


def test_sequences_increase_across_consoles_sharing_a_key(key_file: Path) -> None:
    first, second = Console(key_file), Console(key_file)
    numbers = [c.telecommand("start", [], 1.0).sequence for c in (first, second, first, second)]
    assert numbers == [1, 2, 3, 4]
    assert Path(f"{key_file}.sequence").read_text().strip() == "4"  # survives a restart


def test_a_corrupt_sequence_file_is_an_error_not_a_reset(tmp_path: Path) -> None:
    path = tmp_path / "tc.key.sequence"
    path.write_text("banana")
    with pytest.raises(ValueError, match="is corrupt"):
        SequenceCounter(path).next()


def test_the_obdh_verifies_what_the_console_signs(key_file: Path) -> None:
    signed = Console(key_file).telecommand("set_mode", ["mode=manual"], 12.5)
    verifier = TelecommandVerifier(bytes.fromhex(key_file.read_text().strip()))
    verdict = verifier.verify(signed.sequence, signed.time_tag_ns, signed.command, list(signed.arguments),
                              signed.tag, now_s=12.8)  # fmt: skip
    assert verdict.status == ACCEPTED and verdict.arguments == {"mode": "manual"}
    other = TelecommandVerifier(b"k" * 32)
    assert other.verify(signed.sequence, signed.time_tag_ns, signed.command, list(signed.arguments), signed.tag,
                        now_s=12.8).status == NACK_AUTH  # fmt: skip


def test_acks_read_as_the_operator_expects() -> None:
    text = describe_ack(7, "resume", 5, "command 'resume' is not allowed in state 'safe_hold'", "obdh")
    assert text == "telecommand 7 'resume': NACK_STATE (obdh) — command 'resume' is not allowed in state 'safe_hold'"


MAPPING = JoyMapping(linear_axes=(0, 1, 2), angular_axes=(3, -1, -1), linear_scale=0.03, deadzone=0.1,
                     deadman_button=0)  # fmt: skip


def test_axes_scale_with_a_dead_zone_and_the_dead_man_button() -> None:
    teleop = JoyTeleop(MAPPING, period_s=0.2)
    teleop.update(0.0, [0.5, 0.05, -1.0, 0.2], [1])
    twist = teleop.poll(0.0)
    assert twist is not None
    assert np.allclose(twist.linear, [0.015, 0.0, -0.03]) and np.allclose(twist.angular, [0.01, 0, 0])
    assert twist.duration_s == pytest.approx(0.4) and twist.frame == "tool"
    assert parse_teleop(dict(a.split("=") for a in twist.arguments())).linear == pytest.approx(twist.linear)
    teleop.update(0.1, [0.5, 0.0, 0.0, 0.0], [0])  # button released: stop at once
    stop = teleop.poll(0.1)
    assert stop is not None and not stop.linear.any()
    assert teleop.poll(0.2) is None  # and then silence


def test_the_rate_is_limited_and_silence_stops_the_arm() -> None:
    teleop = JoyTeleop(JoyMapping(deadman_button=-1), period_s=0.2, deadman_timeout_s=0.5)
    sent = []
    for k in range(60):  # a steady stick at 50 Hz for 0.4 s, then no input at all
        now = k * 0.02
        if now < 0.4:
            teleop.update(now, [1.0, 0, 0, 0, 0, 0], [])
        twist = teleop.poll(now)
        if twist is not None:
            sent.append((now, twist))
    moving = [t for t, twist in sent if twist.linear.any()]
    assert moving == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8])  # ≤ 5 per second, the last input held 0.5 s
    stops = [t for t, twist in sent if not twist.linear.any()]
    assert stops and 0.38 + 0.5 <= stops[0] <= 0.38 + 0.5 + 0.03  # the dead-man timeout after the last input


def test_magnitudes_are_capped_at_the_manual_mode_limits() -> None:
    teleop = JoyTeleop(JoyMapping(linear_scale=1.0), period_s=0.2)
    teleop.update(0.0, [1.0, 1.0, 1.0, 0, 0, 0], [])
    twist = teleop.poll(0.0)
    assert twist is not None and np.linalg.norm(twist.linear) == pytest.approx(MAX_LINEAR_MPS)


def test_mapping_files_are_checked(tmp_path: Path) -> None:
    path = tmp_path / "joy.yaml"
    path.write_text("linear_axes: [0, 1, 2]\nspeed: 3\n")
    with pytest.raises(ValueError, match="unknown keys"):
        JoyMapping.from_yaml(path)
    path.write_text("frame: camera\n")
    with pytest.raises(ValueError, match="frame must be tool or world"):
        JoyMapping.from_yaml(path)
    shipped = Path(__file__).resolve().parent.parent / "config"
    for mapping in shipped.glob("joy_*.yaml"):
        JoyMapping.from_yaml(mapping)
