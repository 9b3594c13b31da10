"""Telecommand verification: signing, forgery, alteration, replay, expiry, malformed input, key files."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from racoon_common import telecommand_auth as auth
from racoon_obdh import telecommands as tc

KEY = bytes(range(32))
NOW = 100.0


def signed(sequence=1, command="start", arguments=None, time_s=NOW - 0.3, key=KEY):
    arguments = arguments or []
    time_ns = round(time_s * 1e9)
    return sequence, time_ns, command, arguments, auth.sign(key, sequence, time_ns, command, arguments)


def test_a_signed_command_verifies_once() -> None:
    verifier = tc.TelecommandVerifier(KEY)
    verdict = verifier.verify(*signed(arguments=["mode=manual"]), now_s=NOW)
    assert verdict.accepted and verdict.arguments == {"mode": "manual"}
    replay = verifier.verify(*signed(arguments=["mode=manual"]), now_s=NOW + 1)
    assert replay.status == tc.NACK_REPLAY and "already executed" in replay.reason


def test_forged_and_altered_commands_are_refused() -> None:
    verifier = tc.TelecommandVerifier(KEY)
    assert verifier.verify(*signed(key=bytes(32)), now_s=NOW).status == tc.NACK_AUTH  # another key
    sequence, time_ns, command, arguments, tag = signed(command="soft_stop")
    assert verifier.verify(sequence, time_ns, "abort", arguments, tag, NOW).status == tc.NACK_AUTH  # altered
    assert verifier.verify(sequence + 1, time_ns, command, arguments, tag, NOW).status == tc.NACK_AUTH
    assert verifier.verify(sequence, time_ns, command, ["x=1"], tag, NOW).status == tc.NACK_AUTH
    assert verifier.newest == -1  # nothing refused was recorded as executed


def test_expired_future_and_out_of_window_commands() -> None:
    verifier = tc.TelecommandVerifier(KEY, max_age_s=30.0, replay_window=10)
    assert verifier.verify(*signed(time_s=NOW - 31.0), now_s=NOW).status == tc.NACK_EXPIRED
    assert "in the future" in verifier.verify(*signed(time_s=NOW + 5.0), now_s=NOW).reason
    assert verifier.verify(*signed(sequence=50), now_s=NOW).accepted
    old = verifier.verify(*signed(sequence=39), now_s=NOW)
    assert old.status == tc.NACK_REPLAY and "replay window" in old.reason
    assert verifier.verify(*signed(sequence=45), now_s=NOW).accepted  # late but inside the window


@pytest.mark.parametrize(
    ("command", "arguments", "reason"),
    [
        ("", [], "1..64 bytes"),
        ("x" * 65, [], "1..64 bytes"),
        ("rm -rf", [], "characters other than"),
        ("start", ["novalue"], "not name=value"),
        ("start", ["a=1", "a=2"], "repeats"),
        ("start", ["a=" + "x" * 300], "longer than 256"),
        ("start", [f"a{i}=1" for i in range(33)], "at most 32"),
    ],
)
def test_malformed_commands_name_the_problem(command, arguments, reason) -> None:
    verdict = tc.TelecommandVerifier(KEY).verify(1, round((NOW - 1) * 1e9), command, arguments, bytes(32), NOW)
    assert verdict.status == tc.NACK_MALFORMED and reason in verdict.reason


def test_a_short_tag_is_malformed() -> None:
    verdict = tc.TelecommandVerifier(KEY).verify(1, 0, "start", [], bytes(31), NOW)
    assert verdict.status == tc.NACK_MALFORMED and "31 bytes" in verdict.reason


def test_the_encoding_is_unambiguous() -> None:
    assert auth.canonical_encoding(1, 2, "ab", ["c=d"]) != auth.canonical_encoding(1, 2, "a", ["bc=d"])
    assert auth.canonical_encoding(1, 2, "a", []) != auth.canonical_encoding(1, 2, "a", [""])


@settings(max_examples=300, deadline=None)
@given(
    sequence=st.integers(0, 2**64 - 1),
    time_ns=st.integers(0, 2**64 - 1),
    command=st.text(max_size=80),
    arguments=st.lists(st.text(max_size=300), max_size=40),
    tag=st.binary(max_size=40),
)
def test_fuzzed_telecommands_never_crash_and_are_never_accepted(sequence, time_ns, command, arguments, tag) -> None:
    verdict = tc.TelecommandVerifier(KEY).verify(sequence, time_ns, command, arguments, tag, NOW)
    assert verdict.status != tc.ACCEPTED  # no random tag verifies
    assert verdict.reason


def test_key_files(tmp_path) -> None:
    path = tmp_path / "tc.key"
    key = auth.write_key(path)
    assert auth.load_key(path) == key and (path.stat().st_mode & 0o777) == 0o600
    path.chmod(0o644)
    with pytest.raises(auth.TelecommandKeyError, match="readable by others"):
        auth.load_key(path)
    short = tmp_path / "short.key"
    auth.write_key(short, b"abc")
    with pytest.raises(auth.TelecommandKeyError, match="at least 16"):
        auth.load_key(short)
    with pytest.raises(auth.TelecommandKeyError, match="cannot read"):
        auth.load_key(tmp_path / "missing.key")
