"""writer_matched / ready_for on a real participant and on a stubbed graph: the graph and the DDS-level match
both count."""

from __future__ import annotations

from types import SimpleNamespace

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


class GraphStub:
    """What writer_matched reads: the graph's readers of a topic, and the writer's DDS-level match count."""

    def __init__(self, graph_readers: int, matched: int, readers: tuple[str, ...] = ()) -> None:
        self.topic_name = "/racoon_test/ready"
        self.graph_readers, self.matched = graph_readers, matched
        self.names = readers or tuple(f"reader_{k}" for k in range(graph_readers))

    def get_subscriptions_info_by_topic(self, topic: str) -> list[SimpleNamespace]:
        assert topic == self.topic_name
        return [SimpleNamespace(node_name=name) for name in self.names[: self.graph_readers]]

    def get_subscription_count(self) -> int:
        return self.matched


def test_a_reader_the_graph_shows_but_dds_has_not_matched_keeps_the_writer_waiting() -> None:
    """The window the rule is for: two readers on the graph, one matched endpoint — a sample now misses one."""
    stub = GraphStub(graph_readers=2, matched=1)
    assert not writer_matched(stub, stub)
    assert not ready_for(stub, stub, "reader_0")  # the one it waits for is on the graph, the other not matched
    stub.matched = 2
    assert writer_matched(stub, stub) and ready_for(stub, stub, "reader_0")
    assert not ready_for(stub, stub, "relay_ground")  # matched everyone, but not the node it is for
    # Matched before the graph shows the reader (endpoints can come first): matched, and ready by the count.
    early = GraphStub(graph_readers=0, matched=1)
    assert writer_matched(early, early) and not writer_matched(early, early, minimum=2)
