"""The operator console's core (thesis §2.2.1): signed, sequence-numbered, time-tagged telecommands.

``Console.telecommand`` fills a racoon_msgs/Telecommand's fields: the next sequence number of the
key (kept in a file beside the key, under a lock, so that every console and the tele-operation node
that share a key never reuse one — the OBDH refuses a reused sequence as a replay), the on-board
time the command is issued at, and the HMAC tag (racoon_common.telecommand_auth). The console
names the operator's commands as the operator types them (``soft-stop``); the wire names are the
AMM's (``soft_stop``).
"""

from __future__ import annotations

import fcntl
import os
from dataclasses import dataclass
from pathlib import Path

from racoon_common.telecommand_auth import load_key, sign

COMMANDS = {
    "start": "start",
    "soft-stop": "soft_stop",
    "resume": "resume",
    "hard-stop": "hard_stop",
    "abort": "abort",
    "grasp": "grasp",
    "mode": "set_mode",
    "teleop": "teleop",
    "set": "set_parameter",
    "manoeuvre": "manoeuvre",
}
STATUS_NAMES = ("ACCEPTED", "NACK_MALFORMED", "NACK_AUTH", "NACK_REPLAY", "NACK_EXPIRED", "NACK_STATE",
                "NACK_UNKNOWN", "NACK_LINK")  # fmt: skip


class SequenceCounter:
    """A strictly increasing sequence per key, persisted in ``path`` (flock-ed, written atomically)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def next(self) -> int:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            text = os.read(fd, 64).decode("ascii", "replace").strip()
            try:
                last = int(text) if text else 0
            except ValueError:
                raise ValueError(f"sequence file {self.path} is corrupt ({text[:20]!r}); remove it") from None
            current = last + 1
            os.lseek(fd, 0, os.SEEK_SET)
            os.ftruncate(fd, 0)
            os.write(fd, f"{current}\n".encode())
            os.fsync(fd)
            return current
        finally:
            os.close(fd)


@dataclass(frozen=True)
class SignedCommand:
    sequence: int
    time_tag_ns: int
    command: str
    arguments: tuple[str, ...]
    tag: bytes


class Console:
    def __init__(self, key_file: str | Path, source: str = "mcc", key_id: str = "operations") -> None:
        self.key = load_key(key_file)
        self.sequences = SequenceCounter(f"{key_file}.sequence")
        self.source, self.key_id = source, key_id

    def telecommand(self, command: str, arguments: list[str], onboard_time_s: float) -> SignedCommand:
        """Sign ``command`` (an AMM command name) for the on-board time it is issued at."""
        sequence = self.sequences.next()
        time_tag_ns = max(0, round(onboard_time_s * 1e9))
        tag = sign(self.key, sequence, time_tag_ns, command, list(arguments))
        return SignedCommand(sequence, time_tag_ns, command, tuple(arguments), tag)


def describe_ack(sequence: int, command: str, status: int, reason: str, origin: str) -> str:
    name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"status {status}"
    return f"telecommand {sequence} {command!r}: {name} ({origin}) — {reason}"
