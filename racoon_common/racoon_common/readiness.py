"""Readiness: when a sample written now will reach its readers. One rule for the lab, the tools and
the system tests.

Two facts of DDS set the rule:

- The ROS graph (node names per topic) is learnt before the endpoints themselves match, so a sample
  written in between reaches nobody.
- A reliable, volatile reader also drops samples that were written before *it* matched the writer
  (eProsima/Fast-DDS#2641), even when the writer had already matched the reader.

So a writer is ready when all of these hold:

1. At the DDS level, it has matched every reader that the graph shows for its topic, and at least
   ``minimum`` of them (``writer_matched``).
2. At the DDS level, its readers have matched it. A reader says so itself (``ReaderReport``: a log
   line whenever its count of matched writers changes, read back by ``reader_ready``); the lab waits
   for the telecommand readers' lines before it releases time: a start sent again (a second later,
   racoon_mcc.verification) starts the mission a second later in the tumble. Stop 34's CI had its
   start sent twice, landing at 1.36 s, not 0.30 s; the default tumble then takes a 60-s
   synchronisation, not an 18-s capture.
3. Where a lost sample matters, a first sample was received or acknowledged. Telecommands are sent
   again until answered. A test waits for the receiver's own report of a first sample (a log line,
   an acknowledgement) before it sends what it measures.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable

from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription


def writer_matched(node: Node, publisher: Publisher, minimum: int = 1) -> bool:
    """Whether ``publisher`` has matched every subscriber of its topic that the graph shows, and at least
    ``minimum`` of them."""
    readers = len(node.get_subscriptions_info_by_topic(publisher.topic_name))
    matched = publisher.get_subscription_count()
    return matched >= max(minimum, readers)


def subscribed_by(node: Node, topic: str, subscriber: str) -> bool:
    """Whether the node named ``subscriber`` subscribes ``topic`` on the graph: a count would also see
    the recorder."""
    return any(info.node_name == subscriber for info in node.get_subscriptions_info_by_topic(topic))


def ready_for(node: Node, publisher: Publisher, subscriber: str) -> bool:
    """The node named ``subscriber`` is on the graph for the topic, and the writer has matched every
    reader of it at the DDS level."""
    return subscribed_by(node, publisher.topic_name, subscriber) and writer_matched(node, publisher)


class ReaderReport:
    """Logs ``reader TOPIC: M of N writers matched`` (M: the writers ``subscription`` has matched at the DDS
    level; N: the publishers the graph shows for its topic) whenever either changes; ``check`` from a timer."""

    def __init__(self, node: Node, subscription: Subscription) -> None:
        self.node, self.subscription = node, subscription
        self.counts: tuple[int, int] | None = None

    def check(self) -> None:
        topic = self.subscription.topic_name
        counts = (self.subscription.get_publisher_count(), len(self.node.get_publishers_info_by_topic(topic)))
        if counts != self.counts:
            self.counts = counts
            self.node.get_logger().info(f"reader {topic}: {counts[0]} of {counts[1]} writers matched")


READER_LINE = re.compile(r"reader (\S+): (\d+) of (\d+) writers matched")


def reader_ready(log: str, topic: str, writers: int = 1) -> bool:
    """Whether the last ``ReaderReport`` line for ``topic`` in ``log`` has the reader matched with every writer
    its graph shows, and with at least ``writers`` of them (those the asker knows of)."""
    last = [m for m in READER_LINE.finditer(log) if m.group(1) == topic]
    if not last:
        return False
    matched, shown = int(last[-1].group(2)), int(last[-1].group(3))
    return matched >= max(shown, writers, 1)


def spin_until(executor: Executor, condition: Callable[[], bool], timeout_s: float, step_s: float = 0.02) -> bool:
    """Spin ``executor`` until ``condition()`` holds; False if ``timeout_s`` passes first (a bound for a
    hung peer, not a wait for an event)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step_s)
    return True
