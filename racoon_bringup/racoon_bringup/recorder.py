"""The ``record`` node: every topic of both domains into one rosbag2/MCAP bag (``bag.py``).

It joins both domains (``run_bridge``, like the relay), looks for new topics every
``discovery_period_s`` and subscribes to each with the QoS its publishers offer (reliable where
they are reliable, so nothing the lab delivers reliably is dropped; transient local where offered,
so the current mission and link status are in the bag even when they were published before the
recorder came up). Messages are written serialized, as received, stamped with the wall-clock
receive time like ``ros2 bag record``; the simulated time is in the bag as ``/space/clock``.
Every ``flush_period_s`` the open chunk goes to the disk.

Parameters: ``bag_path`` (required; must not exist), ``discovery_period_s`` (0.5),
``flush_period_s`` (1.0), ``exclude`` (topic names not to record; default: none).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from racoon_bringup.bag import BagWriter, OfferedQos, bag_topic, message_class
from racoon_common.nodes import run_bridge
from racoon_common.parameters import check_known

DEPTH = 1000  # keep-last depth of the recorder's subscriptions: bursts are absorbed, not dropped


def offered_of(info: object) -> OfferedQos:
    profile = info.qos_profile  # type: ignore[attr-defined]
    return OfferedQos(reliability=int(profile.reliability), durability=int(profile.durability),
                      history=int(profile.history), depth=int(profile.depth),
                      deadline_ns=int(profile.deadline.nanoseconds), lifespan_ns=int(profile.lifespan.nanoseconds),
                      liveliness=int(profile.liveliness),
                      liveliness_lease_ns=int(profile.liveliness_lease_duration.nanoseconds))  # fmt: skip


def subscription_qos(offered: Sequence[OfferedQos], depth: int = DEPTH) -> QoSProfile:
    """What matches every offer and loses the least: reliable only if all offer it, transient local likewise.

    The replay publishes with the same choice, so it offers what the recorded publishers did.
    """
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    durable = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE,
    )


class Recorder:
    def __init__(self, ground: Node, space: Node) -> None:
        self.nodes = {"ground": ground, "space": space}
        defaults = {"bag_path": "", "discovery_period_s": 0.5, "flush_period_s": 1.0, "exclude": [""]}
        for name, value in defaults.items():
            space.declare_parameter(name, value)
        check_known(space._parameter_overrides, space._parameters, "recorder")
        bag_path = str(space.get_parameter("bag_path").value)
        discovery = float(space.get_parameter("discovery_period_s").value)
        flush = float(space.get_parameter("flush_period_s").value)
        self.exclude = {t for t in space.get_parameter("exclude").value if t}
        if not bag_path:
            raise ValueError("parameter bag_path must name the bag to write")
        if Path(bag_path).exists():
            raise ValueError(f"bag_path {bag_path} exists already; the recorder never overwrites a bag")
        if not (discovery > 0 and flush > 0):
            raise ValueError("discovery_period_s and flush_period_s must be > 0")
        self.writer = BagWriter(Path(bag_path))
        self.subscribed: set[str] = set()
        self.refused: set[str] = set()
        self.stopped = False
        # Both domains' executors run discover() from their own threads: one at a time, or a topic
        # seen by both at once would get two subscriptions and every message twice.
        self.discovering = threading.Lock()
        for node in self.nodes.values():
            node.create_timer(discovery, self.discover)
        space.create_timer(flush, self.writer.flush)
        space.get_logger().info(f"recorder up: {bag_path}")
        self.discover()

    def discover(self) -> None:
        with self.discovering:
            self._discover()

    def _discover(self) -> None:
        for segment, node in self.nodes.items():
            for topic, types in node.get_topic_names_and_types():
                name = bag_topic(segment, topic)
                if name in self.subscribed or name in self.refused or topic in self.exclude:
                    continue
                msgtype = types[0]
                offered = [offered_of(i) for i in node.get_publishers_info_by_topic(topic)]
                if not offered:
                    continue  # only subscribers so far: wait for a publisher and its QoS
                if not self.writer.knows(msgtype):
                    node.get_logger().error(f"not recording {name}: type {msgtype} unknown to the lab's typestore")
                    self.refused.add(name)
                    continue
                self.writer.add_topic(name, msgtype, offered)
                profile = subscription_qos(offered)
                node.create_subscription(message_class(msgtype), topic, self._writer_of(name), profile, raw=True)
                self.subscribed.add(name)

    def _writer_of(self, name: str):  # noqa: ANN202
        def write(data: bytes) -> None:
            if not self.stopped:
                self.writer.write(name, time.time_ns(), data)

        return write

    def stop(self) -> None:
        self.stopped = True
        self.writer.close()
        total = sum(self.writer.counts.values())
        self.nodes["space"].get_logger().info(
            f"recorder closed: {total} messages on {len(self.writer.counts)} topics in {self.writer.path}"
        )


def main(args: Sequence[str] | None = None) -> int:
    return run_bridge(Recorder, "recorder", args)
