"""writer_matched / ready_for / ReaderReport on a real participant and on a stubbed graph: the graph and the
DDS-level match both count, on either end."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from types import SimpleNamespace

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from racoon_common import qos
from racoon_common.domains import lease_domain_pair
from racoon_common.readiness import ReaderReport, reader_ready, ready_for, spin_until, subscribed_by, writer_matched


@contextlib.contextmanager
def writer_and_reader_nodes() -> Iterator[tuple[Node, Node, SingleThreadedExecutor]]:
    """A writer's node and a reader's on a leased domain, spun by one executor."""
    with lease_domain_pair() as lease:
        context = Context()
        rclpy.init(context=context, domain_id=lease.space)
        executor = SingleThreadedExecutor(context=context)
        try:
            nodes = Node("racoon_test_writer", context=context), Node("racoon_test_reader", context=context)
            for node in nodes:
                executor.add_node(node)
            yield *nodes, executor
        finally:
            executor.shutdown()
            rclpy.shutdown(context=context)


def test_a_writer_is_ready_once_it_matched_every_reader_the_graph_shows() -> None:
    with writer_and_reader_nodes() as (writer_node, reader_node, executor):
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


class LoggerStub:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def info(self, text: str) -> None:
        self.lines.append(f"[INFO] [1.0] [obdh]: {text}")


def test_a_reader_reports_its_matched_writers_on_each_change_and_the_last_report_decides() -> None:
    with writer_and_reader_nodes() as (writer_node, reader_node, executor):
        subscription = reader_node.create_subscription(String, "/racoon_test/ready", lambda m: None,
                                                       qos.telecommand())  # fmt: skip
        report = ReaderReport(reader_node, subscription)
        logger = LoggerStub()
        reader_node.get_logger = lambda: logger  # type: ignore[method-assign] — the lines, to read back
        report.check()
        report.check()  # unchanged: said once
        assert logger.lines == ["[INFO] [1.0] [obdh]: reader /racoon_test/ready: 0 of 0 writers matched"]
        assert not reader_ready("\n".join(logger.lines), "/racoon_test/ready")  # nobody writes yet
        writer_node.create_publisher(String, "/racoon_test/ready", qos.telecommand())

        def matched() -> bool:
            report.check()
            return reader_ready("\n".join(logger.lines), "/racoon_test/ready")

        assert spin_until(executor, matched, 30.0)
        assert logger.lines[-1].endswith("reader /racoon_test/ready: 1 of 1 writers matched")
        assert not reader_ready("\n".join(logger.lines), "/racoon_test/ready", writers=2)  # one the asker knows
        assert not reader_ready("\n".join(logger.lines), "/racoon_test/other")  # no line for that topic


def test_the_last_reader_line_for_the_topic_decides_and_the_graph_count_binds() -> None:
    log = "\n".join([
        "[INFO] [1.0] [relay_ground]: reader /mcc/telecommand: 1 of 1 writers matched",
        "[INFO] [1.1] [relay_ground]: reader /other: 0 of 3 writers matched",
        "[INFO] [1.2] [relay_ground]: reader /mcc/telecommand: 1 of 2 writers matched",  # a writer not matched yet
    ])  # fmt: skip
    assert reader_ready(log.split("\n")[0], "/mcc/telecommand")
    assert not reader_ready(log, "/mcc/telecommand")  # the graph shows two now
    assert reader_ready(log + "\n[INFO] [1.3] [relay_ground]: reader /mcc/telecommand: 2 of 2 writers matched",
                        "/mcc/telecommand", writers=2)  # fmt: skip
    assert not reader_ready(log, "/other")
