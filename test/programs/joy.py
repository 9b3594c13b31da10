"""Test program: a scripted joystick on the ground domain (sensor_msgs/Joy at 50 Hz).

``--script`` is a JSON list of strokes ``{"at": 1.0, "axes": [0, 0, -1, 0, 0, 0], "for": 1.0,
"then": "zero" | "silence"}``: ``at`` simulated seconds after the first /clock this program sees
(the relay forwards it to the ground) the axes
are held for ``for`` simulated seconds, then the stick springs back (``zero``: zeros are published for
0.5 simulated seconds) or the cable is pulled (``silence``: nothing more is published). Messages go
out every 20 ms of wall time, as a real stick's driver sends them. Reports each stroke's start and
end in simulated time.
"""

from __future__ import annotations

import argparse
import json
import time

from _common import emit, ros_node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy

from racoon_common import qos
from racoon_common.conversions import seconds_of
from racoon_common.readiness import spin_until, writer_matched


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--script", required=True)
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args()
    strokes = json.loads(args.script)
    with ros_node("racoon_test_joy", args.domain_id) as (node, executor):
        publisher = node.create_publisher(Joy, "/joy", 10)
        now = {"sim": None}
        node.create_subscription(Clock, "/clock", lambda m: now.update(sim=seconds_of(m.clock)), qos.clock())
        deadline = time.monotonic() + args.timeout
        # The clock (the relay) and a subscriber of /joy (the mcc node) first: discovery takes seconds.
        if not spin_until(executor, lambda: now["sim"] is not None and writer_matched(node, publisher), args.timeout):
            emit("error", reason="no /clock or no matched /joy reader")
            raise SystemExit(1)
        origin = now["sim"] or 0.0
        for stroke in strokes:
            while time.monotonic() < deadline and now["sim"] < origin + stroke["at"]:
                executor.spin_once(timeout_sec=0.01)
            emit("stroke_start", sim_time=now["sim"], axes=stroke["axes"])
            phases = [(stroke["axes"], stroke["for"])]
            if stroke.get("then", "zero") == "zero":
                phases.append(([0.0] * len(stroke["axes"]), 0.5))
            for index, (axes, duration) in enumerate(phases):
                end = now["sim"] + duration  # simulated time: a lockstep lab may run at any pace
                next_message = time.monotonic()
                while now["sim"] < end and time.monotonic() < deadline:
                    if time.monotonic() >= next_message:
                        publisher.publish(Joy(axes=[float(a) for a in axes], buttons=[0, 0]))
                        next_message += 0.02
                    executor.spin_once(timeout_sec=max(0.0, next_message - time.monotonic()))
                if index == 0:
                    emit("stroke_release", sim_time=now["sim"])  # the last deflected message
            emit("stroke_end", sim_time=now["sim"])
        emit("done")


if __name__ == "__main__":
    main()
