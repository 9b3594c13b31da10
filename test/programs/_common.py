"""Shared by the test programs: argument parsing, message types and JSON event lines."""

from __future__ import annotations

import argparse
import importlib
import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


def emit(event: str, **fields: Any) -> None:
    """One event as a JSON line on stdout (the tests read these)."""
    print(json.dumps({"event": event, "t": time.monotonic(), **fields}), flush=True)


def message_class(type_name: str) -> type:
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def base_parser(description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--topic", default="/racoon_test/state")
    parser.add_argument("--type", default="racoon_msgs/msg/ServicerState")
    parser.add_argument("--qos-kind", default="state", help="a kind of racoon_common.qos")
    parser.add_argument("--period", type=float, default=0.01, help="publication period [s]")
    return parser


@contextmanager
def ros_node(name: str, domain_id: int) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """A node on its own context and domain, with an executor; shut down on exit."""
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
