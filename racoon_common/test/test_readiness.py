"""writer_matched / ready_for on a real participant: the graph and the DDS-level match both count."""

from __future__ import annotations

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from racoon_common import qos
from racoon_common.domains import lease_domain_pair
from racoon_common.readiness import ready_for, spin_until, subscribed_by, writer_matched


def test_a_writer_is_ready_once_it_matched_every_reader_the_graph_shows() -> None:
    with lease_domain_pair() as lease:
        context = Context()
        rclpy.init(context=context, domain_id=lease.space)
        try:
            writer_node = Node("racoon_test_writer", context=context)
            reader_node = Node("racoon_test_reader", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(writer_node)
            executor.add_node(reader_node)
            publisher = writer_node.create_publisher(String, "/racoon_test/ready", qos.telecommand())
            assert not writer_matched(writer_node, publisher)  # nobody reads: not ready (minimum 1)
            assert writer_matched(writer_node, publisher, minimum=0)  # … unless none is expected
            received: list[str] = []
            reader_node.create_subscription(String, "/racoon_test/ready", lambda m: received.append(m.data),
                                            qos.telecommand())  # fmt: skip
            assert spin_until(executor, lambda: ready_for(writer_node, publisher, "racoon_test_reader"), 30.0)
            assert subscribed_by(writer_node, "/racoon_test/ready", "racoon_test_reader")
            assert not subscribed_by(writer_node, "/racoon_test/ready", "someone_else")
            publisher.publish(String(data="first"))
            assert spin_until(executor, lambda: received == ["first"], 30.0)
            assert not spin_until(executor, lambda: False, 0.05)  # a timeout says so
        finally:
            executor.shutdown()
            rclpy.shutdown(context=context)
