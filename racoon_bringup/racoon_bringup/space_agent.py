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
from rclpy.node import Node
from rclpy.task import Future
from std_srvs.srv import Trigger

from racoon_common.nodes import run_node

RELEASE_RETRY_S = 2.0  # wall seconds without an answer before /dynamics/start is called again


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


class SpaceAgent(Node):
    """Announces the expected pairs' matches on each change; releases time when told (a timer, no blocking)."""

    def __init__(self, expected: Sequence[Sequence[str]], release_timeout_s: float = 10.0) -> None:
        super().__init__("lab_space")
        self.expected = expected
        self.client = self.create_client(Trigger, "/dynamics/start")
        self.commands: list[str] = []
        self.release_deadline: float | None = None
        self.release_calls, self.next_call = 0, 0.0
        self.release_timeout_s = release_timeout_s
        self.last: list[int] | None = None
        self.create_timer(0.05, self.tick)
        threading.Thread(target=self.read_commands, name="stdin", daemon=True).start()
        say("up")

    def read_commands(self) -> None:
        for line in sys.stdin:
            self.commands.append(line.strip())
        rclpy.try_shutdown(context=self.context)  # the lab closed its end: the agent's work is over

    def tick(self) -> None:
        pairs = matched_pairs(self, self.expected)
        if pairs != self.last:
            say("matched", pairs=pairs)
            self.last = pairs
        while self.commands:
            if self.commands.pop(0) == "release":
                self.release_deadline = time.monotonic() + self.release_timeout_s
                self.release_calls, self.next_call = 0, 0.0
        if self.release_deadline is None:
            return
        now = time.monotonic()
        if now > self.release_deadline:
            self.release_deadline = None
            what = "did not answer" if self.release_calls else "did not appear"
            say("error", message=f"the dynamics' /dynamics/start service {what} in {self.release_timeout_s:g} s")
        elif self.client.service_is_ready() and now >= self.next_call:
            # Called again while unanswered: a request or its response sent just after the match can be
            # lost (as telecommands can, racoon_mcc.verification); a second call answers "already running".
            self.release_calls += 1
            self.next_call = now + RELEASE_RETRY_S
            self.client.call_async(Trigger.Request()).add_done_callback(self.on_released)

    def on_released(self, future: Future) -> None:
        if self.release_deadline is None:
            return  # an earlier call's answer came first
        self.release_deadline = None
        response = future.result()
        message = str(response.message)
        if not response.success and self.release_calls > 1:
            message = "simulated time released at t=0 (the answer to an earlier call was lost)"
        say("released", message=message)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="space_agent", description=__doc__.splitlines()[0])
    parser.add_argument("--expect", default="[]", help="JSON list of [topic, publisher node, subscriber node]")
    args, ros_args = parser.parse_known_args(argv)
    try:
        expected = json.loads(args.expect)
        if not all(isinstance(e, list) and len(e) == 3 and all(isinstance(x, str) for x in e) for e in expected):
            raise ValueError("each expectation is [topic, publisher node, subscriber node]")
    except ValueError as error:
        print(f"space_agent: --expect: {error}", file=sys.stderr)
        return 2
    return run_node(lambda: SpaceAgent(expected), "space_agent", "space", ros_args)


if __name__ == "__main__":
    sys.exit(main())
