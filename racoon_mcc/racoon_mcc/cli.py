"""``./racoon mcc VERB``: the operator console on the ground domain, one command per call.

    ./racoon mcc start | soft-stop | resume | hard-stop | abort | grasp     [--key FILE]
    ./racoon mcc mode manual|autonomous
    ./racoon mcc set capture_speed_mps=0.004 [name=value ...]   (the in-flight parameters the OBDH allows)
    ./racoon mcc teleop --linear 0,0,0.02 [--angular 0,0,0] [--frame tool] [--duration 0.5]
    ./racoon mcc status [--wait close_in] [--timeout 60]

A command is signed with the key (``--key``, or ``RACOON_TC_KEY``), tagged with the on-board time
(the ``/clock`` the relay forwards), sent on ``/mcc/telecommand`` and answered by its ack or nack
through the relay; the console prints the ack, the mission phase and the link. Unanswered (or lost
on the link), the same frame is sent again (racoon_mcc.verification). Exit codes: 0 accepted, 1
refused (nack), 2 bad usage or configuration, 3 no answer in time (or only a replay answer to a
copy sent again: an earlier copy arrived, and what the AMM decided is in the phase printed).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from racoon_common import qos
from racoon_common.conversions import seconds_of
from racoon_common.domains import segment_domain
from racoon_common.readiness import ready_for, spin_until
from racoon_common.telecommand_auth import TelecommandKeyError
from racoon_mcc.console import COMMANDS, Console
from racoon_mcc.messages import telecommand_msg
from racoon_mcc.verification import Outcome, Verification
from racoon_msgs.msg import LinkStatus, MissionStatus, Telecommand, TelecommandAck
from racoon_obdh.teleop import TeleopError, parse_teleop

EXIT_ACCEPTED, EXIT_REFUSED, EXIT_USAGE, EXIT_NO_ANSWER = 0, 1, 2, 3


RELAY_GROUND_NODE = "relay_ground"  # the relay's node on the ground domain (racoon_common.nodes.run_bridge)


def parser() -> argparse.ArgumentParser:
    root = argparse.ArgumentParser(prog="./racoon mcc", description="RACOON operator console (ground segment)")
    root.add_argument("verb", choices=[*COMMANDS, "status"])
    values_help = "mode: manual | autonomous; set: name=value ...; manoeuvre: unfold | ring | line"
    root.add_argument("values", nargs="*", help=values_help)
    root.add_argument("--key", default=os.environ.get("RACOON_TC_KEY", ""), help="telecommand key file")
    root.add_argument("--timeout", type=float, default=15.0, help="wall seconds to wait for the answer")
    root.add_argument("--wait", default="", help="wait until the AMM state contains this (then send the command)")
    root.add_argument("--linear", default="0,0,0", help="teleop: tool linear velocity vx,vy,vz [m/s]")
    root.add_argument("--angular", default="0,0,0", help="teleop: angular velocity wx,wy,wz [rad/s]")
    root.add_argument("--frame", default="tool", help="teleop: tool | world")
    root.add_argument("--duration", default="0.5", help="teleop: seconds the twist holds")
    return root


def arguments_of(args: argparse.Namespace) -> list[str]:
    if args.verb == "mode":
        if args.values not in (["manual"], ["autonomous"]):
            raise ValueError("mode needs manual or autonomous")
        return [f"mode={args.values[0]}"]
    if args.verb == "set":
        if not args.values or not all("=" in v and v.partition("=")[0] for v in args.values):
            raise ValueError("set needs name=value pairs, e.g. set capture_speed_mps=0.004")
        return list(args.values)  # the OBDH checks names and ranges (NACK_MALFORMED with the reason)
    if args.verb == "manoeuvre":
        if len(args.values) != 1:
            raise ValueError("manoeuvre needs one path: unfold, ring or line")
        return [f"path={args.values[0]}"]  # the OBDH checks the name (NACK_MALFORMED with the reason)
    if args.verb == "teleop":
        raw = {"linear": args.linear, "angular": args.angular, "frame": args.frame, "duration": args.duration}
        return parse_teleop(raw).arguments()  # the limits checked here too, before the uplink
    return []


TRANSITION_WAIT_S = 2.0  # [s] wall: how long an answered command waits for the transition it may cause
LINK_WAIT_S = 5.0  # [s] wall: how long a reply waits for the link's status once it has the mission's


class Session:
    """A ground node that watches the mission status, the link and the acks."""

    def __init__(self, context: Context) -> None:
        self.node = Node("mcc_console", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.clock: float | None = None
        self.status: MissionStatus | None = None
        self.link: LinkStatus | None = None
        self.acks: list[TelecommandAck] = []
        self.node.create_subscription(Clock, "/clock", self.on_clock, qos.clock())
        self.node.create_subscription(MissionStatus, "/mcc/mission_status", self.on_status, qos.status())
        self.node.create_subscription(LinkStatus, "/link/status", self.on_link, qos.status())
        self.node.create_subscription(TelecommandAck, "/mcc/telecommand_ack", self.acks.append, qos.telecommand())
        self.publisher = self.node.create_publisher(Telecommand, "/mcc/telecommand", qos.telecommand())

    def on_clock(self, msg: Clock) -> None:
        self.clock = seconds_of(msg.clock)

    def on_status(self, msg: MissionStatus) -> None:
        if self.status is None or msg.transition_count >= self.status.transition_count:
            self.status = msg

    def on_link(self, msg: LinkStatus) -> None:
        self.link = msg

    def await_outcome(self, console: Console, verification: Verification, deadline: float) -> Outcome | None:
        """Spin until the telecommand sent is answered or given up, sending it again when due."""
        read = 0
        while time.monotonic() < deadline:
            now = self.clock or 0.0
            for ack in self.acks[read:]:
                outcome = verification.answer(ack.sequence, ack.command, ack.status, ack.reason, ack.origin, now)
                if outcome is not None:
                    return outcome
            read = len(self.acks)
            again, given_up = verification.due(now)
            if given_up:
                return given_up[0]
            for signed in again:
                self.publisher.publish(telecommand_msg(console, signed))
                print(verification.resent(signed))
            self.executor.spin_once(timeout_sec=0.02)
        return None

    def state(self) -> str:
        if self.status is None:
            return "unknown (no mission status received yet)"
        s = self.status
        name = ".".join(filter(None, (s.phase, s.sub_state)))
        mode = "manual" if s.mode == MissionStatus.MODE_MANUAL else "autonomous"
        return f"{name} (mode {mode}) — {s.reason}"

    def link_text(self) -> str:
        if self.link is None:
            return "unknown (no link status received yet)"
        state = "up" if self.link.up else "DOWN"
        change = self.link.time_to_next_change_s
        window = "" if change < 0 else f", next change in {change:.0f} s"
        return f"{state}, one-way delay {self.link.uplink_delay_s * 1000:.0f} ms{window}"


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        arguments = [] if args.verb == "status" else arguments_of(args)
        console = None if args.verb == "status" else Console(args.key)
    except (ValueError, TeleopError, TelecommandKeyError) as error:
        print(f"mcc: {error}", file=sys.stderr)
        return EXIT_USAGE
    context = Context()
    rclpy.init(context=context, domain_id=segment_domain("ground"))
    session = Session(context)
    try:
        return run(session, console, args, arguments)
    finally:
        session.executor.shutdown()
        session.node.destroy_node()
        rclpy.try_shutdown(context=context)


def wait_for_link(session: Session, deadline: float) -> None:
    """Spin until the link's status has come too (``LINK_WAIT_S`` at most, and not past ``deadline``): both statuses
    are transient local, but their writers match a moment apart — a reply printed on the mission's alone said
    "link: unknown" in CI."""
    spin_until(
        session.executor, lambda: session.link is not None, min(LINK_WAIT_S, max(0.0, deadline - time.monotonic()))
    )


def run(session: Session, console: Console | None, args: argparse.Namespace, arguments: list[str]) -> int:
    deadline = time.monotonic() + args.timeout
    if not spin_until(session.executor, lambda: session.clock is not None, deadline - time.monotonic()):
        print("mcc: no /clock on the ground domain within the timeout: is the relay running?", file=sys.stderr)
        return EXIT_NO_ANSWER
    wanted = args.wait
    reached = spin_until(
        session.executor,
        lambda: session.status is not None and (not wanted or wanted in session.state().split(" ")[0]),
        deadline - time.monotonic(),
    )
    if console is None:  # status
        wait_for_link(session, deadline)
        print(f"phase: {session.state()}\nlink:  {session.link_text()}")
        return EXIT_ACCEPTED if reached else EXIT_NO_ANSWER
    if wanted and not reached:  # a command sent on an event: the event, as the ground sees it, first
        print(f"mcc: the AMM never entered a state with {wanted!r} within the timeout (now: {session.state()}); "
              "nothing sent", file=sys.stderr)  # fmt: skip
        return EXIT_NO_ANSWER
    if not spin_until(
        session.executor,
        lambda: ready_for(session.node, session.publisher, RELAY_GROUND_NODE),
        deadline - time.monotonic(),
    ):
        print(
            "mcc: the relay does not subscribe /mcc/telecommand on the ground domain: is it running?", file=sys.stderr
        )
        return EXIT_NO_ANSWER
    verification = Verification()
    signed = console.telecommand(COMMANDS[args.verb], arguments, session.clock or 0.0)
    verification.sent(signed, session.clock or 0.0)
    session.publisher.publish(telecommand_msg(console, signed))
    print(
        f"sent telecommand {signed.sequence} {signed.command!r} {' '.join(signed.arguments)} at t={session.clock:.2f} s"
    )
    outcome = session.await_outcome(console, verification, deadline)
    if outcome is None:
        print(f"mcc: no answer to telecommand {signed.sequence} within {args.timeout:g} s", file=sys.stderr)
        return EXIT_NO_ANSWER
    # A transition the command caused is published after its ack, over the same link: wait for it (a command
    # that causes none, e.g. set, waits the bound; a paused or aborted mission is then reported as it is).
    count = -1 if session.status is None else session.status.transition_count
    spin_until(session.executor, lambda: session.status is not None and session.status.transition_count > count,
               TRANSITION_WAIT_S)  # fmt: skip
    print(outcome.text)
    wait_for_link(session, deadline)
    print(f"phase: {session.state()}\nlink:  {session.link_text()}")
    if outcome.accepted:
        return EXIT_ACCEPTED
    # Unanswered, or only a replay answer to a copy: what the AMM decided is not known (the phase says).
    return EXIT_NO_ANSWER if outcome.status is None or outcome.replay_of_lost_answer else EXIT_REFUSED


if __name__ == "__main__":
    sys.exit(main())
