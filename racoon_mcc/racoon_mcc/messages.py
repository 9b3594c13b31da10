"""A signed telecommand (``console.py``) as the ``racoon_msgs/Telecommand`` the relay carries up."""

from __future__ import annotations

from racoon_common.conversions import stamp_of_nanoseconds
from racoon_mcc.console import Console, SignedCommand
from racoon_msgs.msg import Telecommand


def telecommand_msg(console: Console, signed: SignedCommand) -> Telecommand:
    msg = Telecommand(sequence=signed.sequence, source=console.source, key_id=console.key_id, command=signed.command,
                      time_tag=stamp_of_nanoseconds(signed.time_tag_ns))  # fmt: skip
    msg.arguments = list(signed.arguments)
    msg.auth_tag = list(signed.tag)
    return msg
