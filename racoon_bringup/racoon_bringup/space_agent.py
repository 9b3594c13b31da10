"""The lab's hands on the space segment: readiness and the release of simulated time, from the space host.

The lab itself lives on the ground side (its operator console on the ground domain); the space
segment's graph and the dynamics' ``/dynamics/start`` service are on the space domain — with
``--hosts netns`` on another host that only the relay's host can reach. Fast DDS picks a process's
network interfaces once, so one process cannot hold participants on two namespaces: this agent runs
on the space host as its own process (``space_agent``), and talks to the lab by lines of JSON:

- stdout: ``{"event": "up"}`` once, then ``{"event": "matched", "pairs": [i, ...]}`` whenever the
  set of expected publisher/subscriber pairs (``--expect``, a JSON list of
  ``[topic, publisher node, subscriber node]``) that are matched changes, ``{"event": "released",
  "message": ...}`` or ``{"event": "error", "message": ...}`` after a release;
- stdin: ``release`` — call ``/dynamics/start``. End of input ends the agent.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from collections.abc import Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

from racoon_common.domains import segment_domain


def say(event: str, **fields: object) -> None:
    print(json.dumps({"event": event, **fields}), flush=True)


def matched_pairs(node: Node, expected: Sequence[Sequence[str]]) -> list[int]:
    """Indices of the expected (topic, publisher, subscriber) node-name pairs both present on the graph."""
    found = []
    for index, (topic, publisher, subscriber) in enumerate(expected):
        publishers = {i.node_name for i in node.get_publishers_info_by_topic(topic)}
        subscribers = {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}
        if publisher in publishers and subscriber in subscribers:
            found.append(index)
    return found


def release(node: Node, client: rclpy.client.Client, timeout_s: float) -> None:
    if not client.wait_for_service(timeout_sec=timeout_s):
        say("error", message="the dynamics' /dynamics/start service did not appear")
        return
    future = client.call_async(Trigger.Request())
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    if future.done():
        say("released", message=str(future.result().message))
    else:
        say("error", message="/dynamics/start did not answer")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="space_agent", description=__doc__.splitlines()[0])
    parser.add_argument("--expect", default="[]", help="JSON list of [topic, publisher node, subscriber node]")
    args = parser.parse_args(argv)
    try:
        expected = json.loads(args.expect)
        if not all(isinstance(e, list) and len(e) == 3 and all(isinstance(x, str) for x in e) for e in expected):
            raise ValueError("each expectation is [topic, publisher node, subscriber node]")
    except ValueError as error:
        print(f"space_agent: --expect: {error}", file=sys.stderr)
        return 2
    rclpy.init(domain_id=segment_domain("space"))
    node = Node("lab_space")
    client = node.create_client(Trigger, "/dynamics/start")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    commands: list[str] = []
    done = threading.Event()

    def read_commands() -> None:
        for line in sys.stdin:
            commands.append(line.strip())
        done.set()

    threading.Thread(target=read_commands, daemon=True).start()
    say("up")
    last: list[int] | None = None
    try:
        while not done.is_set():
            pairs = matched_pairs(node, expected)
            if pairs != last:
                say("matched", pairs=pairs)
                last = pairs
            while commands:
                if commands.pop(0) == "release":
                    release(node, client, 10.0)
            time.sleep(0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
