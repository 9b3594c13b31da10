"""``./racoon replay BAG [--rate R] [--start T] [--loop] [--delay S] [--topics …]``: a recorded run, played back.

Each message goes out on the domain it was recorded on (``/space/…`` on the space domain,
``/ground/…`` on the ground one, under its original name), serialized as recorded, with the
reliability and durability its publishers offered, at its recorded time (scaled by ``--rate``).
The bag holds both ``/clock`` streams, so the dashboard and any ROS tool with ``use_sim_time`` see
the run's own simulated time again. ``/rosout`` and ``/parameter_events`` are left out unless
named in ``--topics``.

Pause and resume: the space bar when run in a terminal, or SIGUSR1. ``--loop`` starts over at the
end; simulated time jumps back, which the lab's nodes take as a new run (the dashboard draws on,
its timers are wall-clock ones). Replay into idle domains: a live lab on the same ids would get the
recorded commands too (set ``RACOON_GROUND_DOMAIN``/``RACOON_SPACE_DOMAIN`` to others).
"""

from __future__ import annotations

import argparse
import select
import signal
import sys
import termios
import threading
import time
import tty
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile

from racoon_bringup.bag import BagError, OfferedQos, mcap_file, message_class, offered_from_yaml, records, split_topic
from racoon_bringup.recorder import subscription_qos
from racoon_common.nodes import run_bridge

NOISE = ("/rosout", "/parameter_events")


@dataclass(frozen=True)
class Recorded:
    topic: str  # in the bag, with its domain prefix
    log_time_ns: int
    data: bytes


def load(bag: Path, topics: Sequence[str] | None) -> tuple[list[Recorded], dict[str, tuple[str, QoSProfile]]]:
    """The bag's messages in recorded order, and per topic its type and a QoS matching what was offered."""
    messages: list[Recorded] = []
    channels: dict[str, tuple[str, QoSProfile]] = {}
    wanted = set(topics) if topics else None
    for schema, channel, message in records(bag):
        _, name = split_topic(channel.topic)
        if (wanted is not None and channel.topic not in wanted) or (wanted is None and name in NOISE):
            continue
        if channel.topic not in channels:
            offered = offered_from_yaml(channel.metadata.get("offered_qos_profiles", ""))
            channels[channel.topic] = (schema.name, publisher_qos(offered))
        messages.append(Recorded(channel.topic, message.log_time, bytes(message.data)))
    messages.sort(key=lambda m: m.log_time_ns)
    return messages, channels


def publisher_qos(offered: Sequence[OfferedQos]) -> QoSProfile:
    """What the recorded publishers offered: reliability, durability and the tightest deadline (a
    subscriber asking for a deadline matches only a publisher offering one at least as tight)."""
    profile = subscription_qos(offered, depth=100)
    deadlines = [q.deadline_ns for q in offered if q.deadline_ns > 0]
    if deadlines:
        profile.deadline = Duration(nanoseconds=min(deadlines))
    return profile


class Player:
    """Plays ``messages`` on the two domains' nodes, in a thread of its own."""

    def __init__(self, ground: Node, space: Node, options: argparse.Namespace) -> None:
        self.options = options
        self.messages, channels = options.loaded
        if not self.messages:
            raise ValueError(f"{options.bag}: nothing to play (topics {options.topics or 'all'})")
        nodes = {"ground": ground, "space": space}
        self.publishers: dict[str, Publisher] = {}
        for topic, (msgtype, profile) in channels.items():
            segment, name = split_topic(topic)
            self.publishers[topic] = nodes[segment].create_publisher(message_class(msgtype), name, profile)
        self.logger = space.get_logger()
        self.context = space.context  # shut down when the bag has played: the process ends
        self.paused = threading.Event()
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self.play, name="replay", daemon=True)
        signal.signal(signal.SIGUSR1, lambda *_: self.toggle())
        duration = (self.messages[-1].log_time_ns - self.messages[0].log_time_ns) * 1e-9
        looping = ", looping" if options.loop else ""
        self.logger.info(f"replay up: {len(self.messages)} messages on {len(self.publishers)} topics, "
                         f"{duration:.1f} s recorded, rate {options.rate:g}{looping}")  # fmt: skip
        self.thread.start()

    def toggle(self) -> None:
        if self.paused.is_set():
            self.paused.clear()
            self.logger.info("resumed")
        else:
            self.paused.set()
            self.logger.info("paused")

    def play(self) -> None:
        if self.stopping.wait(self.options.delay):
            return
        origin_ns = self.messages[0].log_time_ns + int(self.options.start * 1e9)
        loops = 0
        while not self.stopping.is_set():
            start_wall = time.monotonic()
            paused_for = 0.0
            for message in self.messages:
                if message.log_time_ns < origin_ns:
                    continue
                due = start_wall + paused_for + (message.log_time_ns - origin_ns) * 1e-9 / self.options.rate
                while not self.stopping.is_set():
                    if self.paused.is_set():
                        began = time.monotonic()
                        while self.paused.is_set() and not self.stopping.is_set():
                            time.sleep(0.02)
                        paused_for += time.monotonic() - began
                        due = start_wall + paused_for + (message.log_time_ns - origin_ns) * 1e-9 / self.options.rate
                    wait = due - time.monotonic()
                    if wait <= 0:
                        break
                    time.sleep(min(wait, 0.05))
                if self.stopping.is_set() or not self.context.ok():
                    return  # Ctrl-C: rclpy shuts the contexts down before stop() is called
                try:
                    self.publishers[message.topic].publish(message.data)
                except RuntimeError:  # rclpy's RCLError (a RuntimeError; its module is private): shut down meanwhile
                    if self.context.ok():
                        raise
                    return
            loops += 1
            self.logger.info(f"replay: end of the bag (pass {loops})")
            if not self.options.loop:
                self.logger.info("replay done")
                self.context.try_shutdown()
                return

    def stop(self) -> None:
        self.stopping.set()
        self.thread.join(timeout=5.0)


def keyboard_pause(player_holder: dict) -> None:
    """The space bar toggles the pause when stdin is a terminal."""
    if not sys.stdin.isatty():
        return
    saved = termios.tcgetattr(sys.stdin)

    def read() -> None:
        try:
            tty.setcbreak(sys.stdin.fileno())
            while True:
                ready, _, _ = select.select([sys.stdin], [], [], 0.2)
                if ready and sys.stdin.read(1) == " " and "player" in player_holder:
                    player_holder["player"].toggle()
        finally:
            termios.tcsetattr(sys.stdin, termios.TCSADRAIN, saved)

    threading.Thread(target=read, daemon=True).start()


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./racoon replay", description=__doc__.splitlines()[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="speed against the recorded time")
    parser.add_argument("--start", type=float, default=0.0, help="seconds into the bag to start at")
    parser.add_argument("--loop", action="store_true")
    parser.add_argument(
        "--delay",
        type=float,
        default=0.0,
        help="seconds to wait before playing: subscribers need up to ~3 s to discover the publishers",
    )
    parser.add_argument("--topics", nargs="+", default=None, help="bag topics to play (/space/…, /ground/…)")
    args, ros_args = parser.parse_known_args(argv)
    if not args.rate > 0 or args.start < 0 or args.delay < 0:
        print("replay: --rate must be > 0, --start and --delay >= 0", file=sys.stderr)
        return 2
    try:
        mcap_file(args.bag)
        args.loaded = load(args.bag, args.topics)  # read here: a corrupt bag is refused before any node starts
    except (BagError, ValueError) as error:
        print(f"replay: {error}", file=sys.stderr)
        return 2
    holder: dict = {}

    def make(ground: Node, space: Node) -> Player:
        holder["player"] = Player(ground, space, args)
        return holder["player"]

    keyboard_pause(holder)
    return run_bridge(make, "replay", ros_args or None)
