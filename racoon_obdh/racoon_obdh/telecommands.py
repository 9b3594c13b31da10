"""Telecommand security on board: canonical encoding, HMAC-SHA256, replay window, expiry, validation.

A telecommand (racoon_msgs/Telecommand) is signed on the ground over a canonical byte encoding of
(sequence, time tag, command, arguments) with a shared key; the relay holds no key. On board,
``TelecommandVerifier.verify`` checks, in order: the fields' shape and size (malformed), the tag
(auth), the time tag against the on-board clock (expired or from the future), the sequence against
the replay window (replay), then hands the command to the AMM, which may still refuse it in the
current state. Every outcome is one of racoon_msgs/TelecommandAck's codes with a reason.

Signing, the canonical encoding and key files are in racoon_common.telecommand_auth (the ground
signs with the same code).
"""

from __future__ import annotations

import hmac
from dataclasses import dataclass, field

from racoon_common.telecommand_auth import TAG_BYTES, sign

ACCEPTED, NACK_MALFORMED, NACK_AUTH, NACK_REPLAY, NACK_EXPIRED, NACK_STATE, NACK_UNKNOWN, NACK_LINK = range(8)
MAX_COMMAND_BYTES = 64
MAX_ARGUMENT_BYTES = 256
MAX_ARGUMENTS = 32


@dataclass(frozen=True)
class Verdict:
    status: int
    reason: str
    arguments: dict[str, str] = field(default_factory=dict)

    @property
    def accepted(self) -> bool:
        return self.status == ACCEPTED


@dataclass
class TelecommandVerifier:
    key: bytes
    max_age_s: float = 30.0  # older time tags are expired (the link's delay is well below)
    max_future_s: float = 2.0  # clocks disagree a little; beyond that a tag is refused
    replay_window: int = 64  # sequences older than the newest by more than this are refused
    newest: int = -1
    seen: set[int] = field(default_factory=set)

    def verify(self, sequence: int, time_tag_ns: int, command: str, arguments: list[str], tag: bytes,
               now_s: float) -> Verdict:  # fmt: skip
        """Everything but the mission state: the AMM decides that (NACK_STATE)."""
        problem = self._malformed(command, arguments, tag)
        if problem:
            return Verdict(NACK_MALFORMED, problem)
        expected = sign(self.key, sequence, time_tag_ns, command, arguments)
        if not hmac.compare_digest(expected, bytes(tag)):
            return Verdict(NACK_AUTH, "authentication tag does not verify")
        age = now_s - time_tag_ns * 1e-9
        if age > self.max_age_s:
            return Verdict(NACK_EXPIRED, f"time tag {age:.1f} s old (> {self.max_age_s:g} s)")
        if age < -self.max_future_s:
            return Verdict(NACK_EXPIRED, f"time tag {-age:.1f} s in the future")
        if sequence in self.seen:
            return Verdict(NACK_REPLAY, f"sequence {sequence} already executed")
        if sequence <= self.newest - self.replay_window:
            return Verdict(NACK_REPLAY, f"sequence {sequence} is older than the replay window ({self.replay_window})")
        parsed = dict(argument.split("=", 1) for argument in arguments)
        self.seen.add(sequence)
        self.newest = max(self.newest, sequence)
        self.seen = {s for s in self.seen if s > self.newest - self.replay_window}
        return Verdict(ACCEPTED, "verified", parsed)

    @staticmethod
    def _malformed(command: str, arguments: list[str], tag: bytes) -> str | None:
        if len(tag) != TAG_BYTES:
            return f"authentication tag has {len(tag)} bytes, not {TAG_BYTES}"
        if not command or len(command.encode("utf-8")) > MAX_COMMAND_BYTES:
            return f"command name must be 1..{MAX_COMMAND_BYTES} bytes"
        if not command.replace("_", "").isalnum():
            return f"command name {command!r} has characters other than letters, digits and _"
        if len(arguments) > MAX_ARGUMENTS:
            return f"{len(arguments)} arguments (at most {MAX_ARGUMENTS})"
        names = []
        for argument in arguments:
            if len(argument.encode("utf-8")) > MAX_ARGUMENT_BYTES:
                return f"an argument is longer than {MAX_ARGUMENT_BYTES} bytes"
            name, separator, _ = argument.partition("=")
            if not separator or not name:
                return f"argument {argument[:40]!r} is not name=value"
            names.append(name)
        if len(set(names)) != len(names):
            return "an argument name repeats"
        return None
