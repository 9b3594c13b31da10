"""Test program: the space end of the link without an OBDH.

Publishes ``/clock`` (real time, 100 Hz) unless ``--no-clock``, a Telemetry frame at 10 Hz stamped
with simulated time on ``/obdh/telemetry``, and reports every telecommand that arrives on
``/obdh/telecommand`` with its simulated arrival time (JSON lines). Runs until Ctrl-C (the test
stops it once the ground end has seen what it waits for), or for ``--duration`` simulated seconds.
"""

from __future__ import annotations

import argparse
import contextlib
import time

from _common import emit, ros_node
from rosgraph_msgs.msg import Clock

from racoon_common import qos
from racoon_common.conversions import seconds_of, stamp_of
from racoon_msgs.msg import Telecommand, Telemetry


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--duration", type=float, default=0.0, help="simulated seconds (0: until Ctrl-C)")
    parser.add_argument("--topic", default="/obdh/telecommand", help="where telecommands are listened for")
    args = parser.parse_args()
    with ros_node("racoon_test_space_probe", args.domain_id) as (node, executor):
        clock = node.create_publisher(Clock, "/clock", qos.clock())
        telemetry = node.create_publisher(Telemetry, "/obdh/telemetry", qos.telemetry(1.0))
        now = {"sim": 0.0}

        def on_telecommand(msg: Telecommand) -> None:
            emit("telecommand", sequence=msg.sequence, command=msg.command, sim_time=now["sim"],
                 time_tag=seconds_of(msg.time_tag), tag=[int(x) for x in msg.auth_tag],
                 arguments=list(msg.arguments))  # fmt: skip

        node.create_subscription(Telecommand, args.topic, on_telecommand, qos.telecommand())
        # Time starts once the relay listens to both: a clock that ran during discovery would leave
        # the ground too short a window to see anything.
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and min(clock.get_subscription_count(),
                                                  telemetry.get_subscription_count()) == 0:  # fmt: skip
            executor.spin_once(timeout_sec=0.05)
        emit("ready")
        start = time.monotonic()
        counter = 0
        with contextlib.suppress(KeyboardInterrupt):  # its own Context: rclpy leaves SIGINT to Python
            while not args.duration or now["sim"] < args.duration:
                executor.spin_once(timeout_sec=0.001)
                sim = round((time.monotonic() - start) / 0.01) * 0.01
                if sim > now["sim"]:
                    now["sim"] = sim
                    clock.publish(Clock(clock=stamp_of(sim)))
                    if round(sim * 100) % 10 == 0:
                        counter += 1
                        frame = Telemetry(frame_counter=counter)
                        frame.header.stamp = stamp_of(sim)
                        telemetry.publish(frame)
        emit("done", sim_time=now["sim"], frames=counter)


if __name__ == "__main__":
    main()
