"""Shared by the test programs: argument parsing, message types and JSON event lines."""

from __future__ import annotations

import argparse
import importlib
import json
import time
from typing import Any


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
