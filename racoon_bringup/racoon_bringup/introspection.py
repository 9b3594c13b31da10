"""``topic list|echo|hz`` and ``node list``: the first tools a ROS user reaches for.

The PyPI Jazzy wheels ship no ``ros2`` command, so these stand in for ``ros2 topic`` and
``ros2 node``, built on rclpy's graph API. Every command takes ``--domain ground|space|N``
(default: ``ROS_DOMAIN_ID`` when set, otherwise the space segment).
"""

from __future__ import annotations

import argparse
import importlib
import itertools
import json
import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from racoon_common.domains import DomainError, resolve_domain

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


class IntrospectionError(RuntimeError):
    """A failure the user should read (missing topic, unknown type); printed without a traceback."""


def default_domain() -> str:
    return os.environ.get("ROS_DOMAIN_ID") or "space"


def import_message_type(type_name: str) -> type:
    """``pkg/msg/Name`` → the generated Python class (what rosidl_runtime_py would give)."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise IntrospectionError(f"cannot import message type {type_name!r}: expected 'package/msg/Name'")
    package, _, name = parts
    try:
        module = importlib.import_module(f"{package}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError) as error:
        raise IntrospectionError(
            f"message type {type_name} is not importable here ({error}); is its package built and sourced?"
        ) from None


def message_to_data(message: Any) -> Any:
    """A ROS message as plain Python data (dicts, lists, numbers, strings) for YAML or JSON."""
    if hasattr(message, "get_fields_and_field_types"):
        return {field: message_to_data(getattr(message, field)) for field in message.get_fields_and_field_types()}
    if isinstance(message, (list, tuple)):
        return [message_to_data(item) for item in message]
    if hasattr(message, "tolist"):  # numpy arrays (fixed-size arrays) and array.array (sequences)
        return message.tolist()
    if isinstance(message, bytes):
        return list(message)
    if isinstance(message, float) and not math.isfinite(message):
        return str(message)
    return message


def subscription_qos(node: Node, topic: str) -> QoSProfile:
    """A QoS that matches every current publisher of ``topic``, as ``ros2 topic echo`` adapts it.

    Reliable only when all publishers are reliable, transient local only when all are; no
    deadline (a requested deadline shorter than the offered one would refuse the match).
    """
    publishers = node.get_publishers_info_by_topic(topic)
    reliable = bool(publishers) and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = bool(publishers) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class GraphTool:
    """A hidden node on one domain, with its own context and executor."""

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        # A leading underscore hides the node from `node list`, as in ROS 2.
        self.node = Node(f"_racoon_introspection_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Spin for up to ``seconds``; stop early (returning True) once ``until()`` holds."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if until is not None and until():
                return True
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
        return until is not None and until()

    def topic_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def wait_for_topic(self, topic: str, timeout_s: float) -> str:
        """The single type of ``topic`` once a publisher of it is discovered."""
        found = self.spin_for(
            timeout_s, until=lambda: topic in self.topic_types() and self.node.count_publishers(topic) > 0
        )
        if not found:
            raise IntrospectionError(
                f"topic {topic} has no publisher on domain {self.domain_id} within {timeout_s:g} s"
            )
        types = self.topic_types()[topic]
        if len(types) != 1:
            raise IntrospectionError(f"topic {topic} has several types {types}; cannot choose one")
        return types[0]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def full_topic_name(topic: str) -> str:
    return topic if topic.startswith("/") else f"/{topic}"


def discover(tool: GraphTool, args: argparse.Namespace, seen: Callable[[], set[str]], kind: str) -> bool:
    """Spin for the discovery time, or only until every ``--expect``ed name is seen (an event, not a duration:
    discovery between fresh participants took 0.02–2.6 s here). Says which were not seen in time."""
    expected = {full_topic_name(name) for name in args.expect}
    if not expected:
        tool.spin_for(args.discovery_time)
        return True
    if tool.spin_for(args.discovery_time, lambda: expected <= seen()):
        return True
    missing = ", ".join(sorted(expected - seen()))
    print(f"error: {kind} {missing} not discovered on domain {tool.domain_id} within {args.discovery_time:g} s",
          file=sys.stderr)  # fmt: skip
    return False


def cmd_topic_list(tool: GraphTool, args: argparse.Namespace) -> int:
    found = discover(tool, args, lambda: set(tool.topic_types()), "topic")
    for name, types in sorted(tool.topic_types().items()):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return EXIT_OK if found else EXIT_FAILURE


def cmd_topic_echo(tool: GraphTool, args: argparse.Namespace) -> int:
    topic = full_topic_name(args.topic)
    message_type = import_message_type(tool.wait_for_topic(topic, args.timeout))
    received = 0
    limit = 1 if args.once else args.count

    def on_message(message: Any) -> None:
        nonlocal received
        if limit is not None and received >= limit:
            return
        received += 1
        data = message_to_data(message)
        if args.json:
            print(json.dumps(data), flush=True)
        else:
            print(yaml.safe_dump(data, sort_keys=False, default_flow_style=None).rstrip(), flush=True)
            print("---", flush=True)

    tool.node.create_subscription(message_type, topic, on_message, subscription_qos(tool.node, topic))
    duration = math.inf if args.duration is None else args.duration
    if limit is None:
        tool.spin_for(duration)
        return EXIT_OK
    tool.spin_for(duration if math.isfinite(duration) else args.timeout, until=lambda: received >= limit)
    if received < limit:
        print(f"error: received {received} of {limit} messages on {topic}", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def rate_statistics(stamps: Sequence[float]) -> dict[str, float] | None:
    """Rate and inter-arrival statistics of receive times ``stamps`` [s], as ``ros2 topic hz``."""
    if len(stamps) < 2:
        return None
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    mean = sum(gaps) / len(gaps)
    variance = sum((g - mean) ** 2 for g in gaps) / len(gaps)
    return {
        "rate_hz": 1.0 / mean if mean > 0 else math.inf,
        "min_s": min(gaps),
        "max_s": max(gaps),
        "std_dev_s": math.sqrt(variance),
        "window": float(len(gaps)),
    }


def cmd_topic_hz(tool: GraphTool, args: argparse.Namespace) -> int:
    topic = full_topic_name(args.topic)
    message_type = import_message_type(tool.wait_for_topic(topic, args.timeout))
    stamps: deque[float] = deque(maxlen=args.window + 1)
    tool.node.create_subscription(
        message_type, topic, lambda _msg: stamps.append(time.monotonic()), subscription_qos(tool.node, topic)
    )
    end = math.inf if args.duration is None else time.monotonic() + args.duration
    reported = False
    while time.monotonic() < end:
        tool.spin_for(min(1.0, end - time.monotonic()))
        stats = rate_statistics(list(stamps))
        if stats is None:
            print(f"no new messages on {topic}", flush=True)
            continue
        reported = True
        print(
            f"average rate: {stats['rate_hz']:.3f}\n"
            f"\tmin: {stats['min_s']:.3f}s max: {stats['max_s']:.3f}s "
            f"std dev: {stats['std_dev_s']:.5f}s window: {int(stats['window'])}",
            flush=True,
        )
    if not reported:
        print(f"error: fewer than two messages on {topic}: no rate", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def cmd_node_list(tool: GraphTool, args: argparse.Namespace) -> int:
    def names() -> set[str]:
        return {
            f"{namespace.rstrip('/')}/{name}"
            for name, namespace in tool.node.get_node_names_and_namespaces()
            if args.all or not name.startswith("_")
        }

    found = discover(tool, args, names, "node")
    for name in sorted(names()):
        print(name)
    return EXIT_OK if found else EXIT_FAILURE


def _discovery(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--discovery-time", type=_positive, default=3.0, help="seconds to discover (3)")
    parser.add_argument(
        "--expect",
        action="append",
        default=[],
        metavar="NAME",
        help="list once NAME is discovered (repeatable); exit 1 if not within the discovery time",
    )


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--domain",
        default=default_domain(),
        help="ground, space or a domain id (default: $ROS_DOMAIN_ID, else space)",
    )


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def topic_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="topic", description="Inspect topics (stands in for `ros2 topic`).")
    verbs = parser.add_subparsers(dest="verb", required=True)

    listing = verbs.add_parser("list", help="list the topics on a domain")
    _common(listing)
    listing.add_argument("-t", "--show-types", action="store_true", help="show each topic's type")
    _discovery(listing)
    listing.set_defaults(handler=cmd_topic_list)

    echo = verbs.add_parser("echo", help="print the messages of a topic")
    _common(echo)
    echo.add_argument("topic")
    echo.add_argument("--once", action="store_true", help="print one message, then exit")
    echo.add_argument("--count", type=_positive_int, help="print N messages, then exit")
    echo.add_argument("--json", action="store_true", help="one JSON object a line instead of YAML")
    echo.add_argument("--timeout", type=_positive, default=5.0, help="seconds to wait for the topic (5)")
    echo.add_argument("--duration", type=_positive, help="stop after this many seconds")
    echo.set_defaults(handler=cmd_topic_echo)

    hz = verbs.add_parser("hz", help="measure the publication rate of a topic")
    _common(hz)
    hz.add_argument("topic")
    hz.add_argument("--window", type=_positive_int, default=10000, help="messages in the window (10000)")
    hz.add_argument("--timeout", type=_positive, default=5.0, help="seconds to wait for the topic (5)")
    hz.add_argument("--duration", type=_positive, help="stop after this many seconds")
    hz.set_defaults(handler=cmd_topic_hz)
    return parser


def node_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="node", description="Inspect nodes (stands in for `ros2 node`).")
    verbs = parser.add_subparsers(dest="verb", required=True)
    listing = verbs.add_parser("list", help="list the nodes on a domain")
    _common(listing)
    listing.add_argument("-a", "--all", action="store_true", help="include hidden nodes (names starting with _)")
    _discovery(listing)
    listing.set_defaults(handler=cmd_node_list)
    return parser


def run(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    args = parser.parse_args(argv)
    try:
        domain_id = resolve_domain(str(args.domain))
    except DomainError as error:
        parser.error(str(error))
    tool = GraphTool(domain_id)
    try:
        return args.handler(tool, args)
    except IntrospectionError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        return EXIT_OK
    finally:
        tool.close()


def topic_main(argv: Sequence[str] | None = None) -> int:
    return run(topic_parser(), argv)


def node_main(argv: Sequence[str] | None = None) -> int:
    return run(node_parser(), argv)
