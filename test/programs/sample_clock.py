"""Test program: report /clock against the wall clock for a while (JSON lines)."""

from __future__ import annotations

import argparse
import time

from _common import emit, ros_node
from rosgraph_msgs.msg import Clock

from racoon_common import qos


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--ticks", type=int, default=300, help="how many /clock samples to report")
    parser.add_argument("--timeout", type=float, default=30.0)
    args = parser.parse_args()
    with ros_node("racoon_test_clock_sampler", args.domain_id) as (node, executor):
        ticks: list[float] = []

        def on_clock(msg: Clock) -> None:
            now = time.monotonic()
            ticks.append(now)
            emit("tick", wall=now, sim=msg.clock.sec + msg.clock.nanosec * 1e-9)

        node.create_subscription(Clock, "/clock", on_clock, qos.clock())
        deadline = time.monotonic() + args.timeout
        while time.monotonic() < deadline and len(ticks) < args.ticks:
            executor.spin_once(timeout_sec=0.05)
        emit("done")


if __name__ == "__main__":
    main()
