"""Telecommand verification on the ground: every telecommand is answered, or sent again.

The operator's side of the loop the thesis draws between the MCC and the OBDH (§2.2.1): a
telecommand counts as delivered only when an answer comes back (the OBDH's ack or nack, or the
relay's NACK_LINK). Without an answer within ``timeout_s`` of simulated time, or with the relay's
NACK_LINK (the link gave the frame up), the *same* signed frame is sent again, at most
``max_transmissions`` times in all (1 s and 5 by default) — the retransmission of a CCSDS COP-1
sender, one level above the relay's own (racoon_relay.link retransmits across the simulated link;
this covers every hop, DDS included).

Why DDS needs it: a reliable volatile reader drops a sample written before it has matched the
writer, even though the writer had matched the reader (eProsima/Fast-DDS#2641). A lab run lost
its first telecommand that way, and its mission never started; with this, a later CI run's start
went again after the timeout and the mission completed.

Sending the identical frame again is safe. The OBDH executes a sequence once and answers every
later copy with NACK_REPLAY. An answer like that, to a frame sent more than once, means that an earlier copy
was received on board and its own answer was lost: it was delivered, but what the AMM decided is
not known from this answer alone (the mission status says it).
"""

from __future__ import annotations

from dataclasses import dataclass

from racoon_mcc.console import STATUS_NAMES, SignedCommand, describe_ack

ACCEPTED = STATUS_NAMES.index("ACCEPTED")
NACK_REPLAY = STATUS_NAMES.index("NACK_REPLAY")
NACK_LINK = STATUS_NAMES.index("NACK_LINK")


@dataclass
class Pending:
    signed: SignedCommand
    first_sent_s: float
    last_sent_s: float
    transmissions: int = 1
    link_refusals: int = 0  # copies the relay gave up (the copies are identical: only their count tells)
    why_again: str = ""  # why the next (or the last) copy is sent

    def as_dict(self) -> dict[str, object]:
        """Like ``Outcome.as_dict``, for one still waiting for its answer."""
        signed = self.signed
        return {"sequence": signed.sequence, "command": signed.command, "status": None,
                "text": f"telecommand {signed.sequence} {signed.command!r}: no answer yet",
                "transmissions": self.transmissions, "t": self.first_sent_s, "answered_t": None}  # fmt: skip


@dataclass(frozen=True)
class Outcome:
    """How a telecommand ended: answered (``status``, an ack code) or not (``status`` None)."""

    sequence: int
    command: str
    status: int | None
    text: str
    transmissions: int
    sent_s: float
    answered_s: float | None

    @property
    def accepted(self) -> bool:
        return self.status == ACCEPTED

    @property
    def received_on_board(self) -> bool:
        """Accepted, refused by the OBDH, or a replay answer to a frame sent again (an earlier copy arrived)."""
        return self.status is not None and self.status != NACK_LINK

    @property
    def replay_of_lost_answer(self) -> bool:
        return self.status == NACK_REPLAY and self.transmissions > 1

    def as_dict(self) -> dict[str, object]:
        return {"sequence": self.sequence, "command": self.command, "status": self.status, "text": self.text,
                "transmissions": self.transmissions, "t": self.sent_s, "answered_t": self.answered_s}  # fmt: skip


class Verification:
    """The telecommands waiting for an answer; what to send again, and how each ended."""

    def __init__(self, timeout_s: float = 1.0, max_transmissions: int = 5) -> None:
        """1 s: twice the GEO relay's one-way 0.27 s, plus the OBDH's period and margin; a lost start then
        costs the capture 1 s of its ~3-s window in reach (a CI run that waited 2 s still captured).
        5 copies span 5 s, what the relay's own retransmission takes at worst (5 attempts, 1 s apart)."""
        if not (timeout_s > 0 and max_transmissions >= 1):
            raise ValueError(f"timeout_s must be > 0 and max_transmissions ≥ 1, got {timeout_s}, {max_transmissions}")
        self.timeout_s = timeout_s
        self.max_transmissions = max_transmissions
        self.pending: dict[int, Pending] = {}

    def sent(self, signed: SignedCommand, now_s: float) -> None:
        self.pending[signed.sequence] = Pending(signed, now_s, now_s)

    def answer(self, sequence: int, command: str, status: int, reason: str, origin: str,
               now_s: float) -> Outcome | None:  # fmt: skip
        """The outcome this answer settles; None for an answer to nothing pending (a later copy's, or
        another console's), and for a NACK_LINK while a copy is still on its way or transmissions are
        left (``due`` then sends it again at once)."""
        pending = self.pending.get(sequence)
        if pending is None:
            return None
        text = describe_ack(sequence, command, status, reason, origin)
        if status == NACK_LINK:
            pending.link_refusals += 1
            if pending.link_refusals < pending.transmissions:
                return None  # another copy is still on its way
            if pending.transmissions < self.max_transmissions:
                pending.last_sent_s = -float("inf")  # every copy was given up: due at once
                pending.why_again = f"the relay gave it up ({reason})"
                return None
        del self.pending[sequence]
        if status == NACK_REPLAY and pending.transmissions > 1:
            text += " (received on board from an earlier copy, whose answer was lost)"
        return Outcome(sequence, pending.signed.command, status, text, pending.transmissions,
                       pending.first_sent_s, now_s)  # fmt: skip

    def resent(self, signed: SignedCommand) -> str:
        """A line for the operator: a frame ``due`` returned, why it went again, and which transmission."""
        pending = self.pending[signed.sequence]
        return (f"telecommand {signed.sequence} {signed.command!r}: {pending.why_again}; "
                f"sent again ({pending.transmissions} of {self.max_transmissions})")  # fmt: skip

    def due(self, now_s: float) -> tuple[list[SignedCommand], list[Outcome]]:
        """The frames to send again now (counted as sent), and those given up: unanswered after the last."""
        again, given_up = [], []
        for sequence, pending in list(self.pending.items()):
            if now_s < pending.last_sent_s + self.timeout_s:
                continue
            if pending.transmissions >= self.max_transmissions:
                del self.pending[sequence]
                text = (f"telecommand {sequence} {pending.signed.command!r}: no answer after "
                        f"{pending.transmissions} transmission(s), {self.timeout_s:g} s apart")  # fmt: skip
                given_up.append(Outcome(sequence, pending.signed.command, None, text, pending.transmissions,
                                        pending.first_sent_s, None))  # fmt: skip
                continue
            if pending.last_sent_s > -float("inf"):
                pending.why_again = f"no answer in {self.timeout_s:g} s"
            pending.transmissions += 1
            pending.last_sent_s = now_s
            again.append(pending.signed)  # ``resent`` says why
        return again, given_up
