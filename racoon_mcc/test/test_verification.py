"""Ground verification of telecommands: what is unanswered is sent again, the same frame, a bounded number of times."""

from __future__ import annotations

from pathlib import Path

import pytest

from racoon_common.telecommand_auth import load_key, write_key
from racoon_mcc.console import Console, SignedCommand
from racoon_mcc.verification import ACCEPTED, NACK_LINK, NACK_REPLAY, Verification
from racoon_obdh.telecommands import TelecommandVerifier


@pytest.fixture
def console(tmp_path: Path) -> Console:
    write_key(tmp_path / "tc.key")
    return Console(tmp_path / "tc.key")


def on_board(verifier: TelecommandVerifier, signed: SignedCommand, now: float) -> tuple[int, str]:
    verdict = verifier.verify(signed.sequence, signed.time_tag_ns, signed.command, list(signed.arguments),
                              signed.tag, now)  # fmt: skip
    return verdict.status, verdict.reason


def test_an_unanswered_telecommand_is_sent_again_unchanged_and_the_onboard_answer_settles_it(
    console: Console, tmp_path: Path
) -> None:
    verification = Verification(timeout_s=2.0, max_transmissions=3)
    assert (Verification().timeout_s, Verification().max_transmissions) == (1.0, 5)  # the defaults
    signed = console.telecommand("start", [], 0.0)
    verification.sent(signed, 0.0)
    assert verification.due(1.9) == ([], [])  # not yet: the round trip may still be under way
    again, given_up = verification.due(2.0)  # the first copy was lost on the way up
    assert again == [signed] and not given_up
    assert verification.resent(signed) == "telecommand 1 'start': no answer in 2 s; sent again (2 of 3)"
    verifier = TelecommandVerifier(load_key(tmp_path / "tc.key"))
    status, reason = on_board(verifier, again[0], 2.3)  # the copy verifies: the very frame that was signed
    assert status == ACCEPTED
    outcome = verification.answer(signed.sequence, "start", status, reason, "obdh", 2.6)
    assert outcome is not None and outcome.accepted and outcome.transmissions == 2
    assert (outcome.sent_s, outcome.answered_s) == (0.0, 2.6)
    assert verification.answer(signed.sequence, "start", NACK_REPLAY, "already executed", "obdh", 2.7) is None
    assert verification.due(10.0) == ([], [])  # settled: nothing more is sent


def test_a_replay_answer_to_a_copy_means_an_earlier_copy_arrived_and_its_answer_was_lost(
    console: Console, tmp_path: Path
) -> None:
    verification = Verification(timeout_s=2.0)
    signed = console.telecommand("soft_stop", [], 5.0)
    verification.sent(signed, 5.0)
    verifier = TelecommandVerifier(load_key(tmp_path / "tc.key"))
    assert on_board(verifier, signed, 5.3)[0] == ACCEPTED  # executed; its ack never reaches the ground
    (copy,), _ = verification.due(7.0)
    status, reason = on_board(verifier, copy, 7.3)
    assert status == NACK_REPLAY
    outcome = verification.answer(signed.sequence, "soft_stop", status, reason, "obdh", 7.6)
    assert outcome is not None and outcome.replay_of_lost_answer and outcome.received_on_board
    assert not outcome.accepted and "earlier copy" in outcome.text


def test_a_replay_answer_to_a_frame_sent_once_is_a_refusal(console: Console) -> None:
    verification = Verification()
    signed = console.telecommand("start", [], 0.0)
    verification.sent(signed, 0.0)
    outcome = verification.answer(signed.sequence, "start", NACK_REPLAY, "sequence 1 already executed", "obdh", 0.6)
    assert outcome is not None and not outcome.replay_of_lost_answer and not outcome.accepted


def test_a_link_nack_sends_the_frame_again_at_once_until_the_last_transmission(console: Console) -> None:
    verification = Verification(timeout_s=2.0, max_transmissions=2)
    signed = console.telecommand("start", [], 0.0)
    verification.sent(signed, 0.0)
    assert verification.answer(signed.sequence, "start", NACK_LINK, "lost 5 times", "relay", 0.5) is None
    again, _ = verification.due(0.5)  # not after the timeout: the relay said it gave the frame up
    assert again == [signed]
    assert verification.resent(signed).endswith("the relay gave it up (lost 5 times); sent again (2 of 2)")
    outcome = verification.answer(signed.sequence, "start", NACK_LINK, "lost 5 times", "relay", 1.0)
    assert outcome is not None and outcome.status == NACK_LINK and not outcome.received_on_board


def test_a_link_nack_of_one_copy_while_another_is_under_way_waits_for_that_one(console: Console) -> None:
    verification = Verification(timeout_s=2.0, max_transmissions=2)
    signed = console.telecommand("start", [], 0.0)
    verification.sent(signed, 0.0)
    assert verification.due(2.0)[0] == [signed]  # the relay is still retrying the first copy on its link
    assert verification.answer(1, "start", NACK_LINK, "lost 5 times", "relay", 5.0) is None  # the first copy's
    assert verification.due(3.0) == ([], [])  # the second copy may still arrive
    outcome = verification.answer(1, "start", ACCEPTED, "telecommand start", "obdh", 3.4)
    assert outcome is not None and outcome.accepted


def test_without_any_answer_the_telecommand_is_given_up_after_the_last_transmission(console: Console) -> None:
    verification = Verification(timeout_s=1.0, max_transmissions=3)
    signed = console.telecommand("start", [], 0.0)
    verification.sent(signed, 0.0)
    sent = [len(verification.due(t)[0]) for t in (1.0, 1.5, 2.0)]
    assert sent == [1, 0, 1]
    again, (given_up,) = verification.due(3.0)
    assert not again and given_up.status is None and given_up.transmissions == 3
    assert "no answer after 3 transmission(s)" in given_up.text
    assert not verification.pending


def test_answers_to_telecommands_it_did_not_send_are_ignored(console: Console) -> None:
    verification = Verification()
    assert verification.answer(41, "teleop", ACCEPTED, "", "obdh", 1.0) is None  # another console's


@pytest.mark.parametrize(("timeout_s", "transmissions"), [(0.0, 3), (-1.0, 3), (2.0, 0)])
def test_a_bad_verification_setting_is_refused(timeout_s: float, transmissions: int) -> None:
    with pytest.raises(ValueError, match="timeout_s must be > 0"):
        Verification(timeout_s, transmissions)
