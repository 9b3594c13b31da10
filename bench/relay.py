"""Benchmark of the relay (racoon_relay): the latency it adds beyond the modelled delay, and its CPU.

The relay runs as its own process on the wall clock (``time_source: wall``), fixed delay 50 ms.
This process is both ends: on the space domain it publishes Telemetry frames at the lab's rate
(10 Hz, filled like the OBDH's) and receives the uplink; on the ground domain it sends signed-size
Telecommands at 10 Hz and receives the downlink. Added latency = arrival − send − (modelled delay
+ the frame's transmission time at the configured bandwidth). Baseline, measured in the same run:
the plain DDS latency of the same frames between two participants of one domain, no relay. A
relayed frame makes two such hops (into the relay, out of it), so the relay's own share is the
added latency minus twice the baseline. Goal: p99 added latency ≤ 2 ms. CPU: the relay's user +
system time over the run's wall time.

Writes ``bench/results/relay.json``.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message

from racoon_common import qos
from racoon_common.conversions import stamp_of
from racoon_common.domains import lease_domain_pair
from racoon_common.processes import cpu_seconds
from racoon_msgs.msg import Telecommand, Telemetry

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results" / "relay.json"
RELAY = ROOT / "install" / "racoon_relay" / "lib" / "racoon_relay" / "relay"
DELAY = 0.05
UPLINK_BPS, DOWNLINK_BPS = 64_000.0, 256_000.0
RATE_HZ = 10.0
DURATION_S = 30.0


def telemetry_frame(counter: int) -> Telemetry:
    frame = Telemetry(frame_counter=counter)
    frame.servicer.joint_names = [f"joint_{i}" for i in range(1, 8)]
    frame.servicer.joint_position = [0.1 * i for i in range(7)]
    frame.servicer.joint_velocity = [0.0] * 7
    frame.servicer.joint_torque = [0.0] * 7
    frame.servicer.torque_saturated = [False] * 7
    frame.controller.constraint_classes = ["collision", "joint_limits", "torque"]
    frame.controller.constraint_active = [1, 0, 2]
    frame.controller.constraint_softened = [0, 0, 0]
    frame.mission.phase = "robotic_operations"
    frame.mission.sub_state = "tracking.close_in"
    frame.mission.reason = "on the approach axis: 0.5 mm, 0.59 deg"
    return frame


def telecommand(sequence: int) -> Telecommand:
    msg = Telecommand(sequence=sequence, source="bench", key_id="bench", command="teleop")
    msg.arguments = ["linear=0.01,0,0", "angular=0,0,0", "frame=tool", "duration=0.5"]
    msg.auth_tag = list(range(32))
    return msg


def percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(fraction * (len(ordered) - 1)))]


def summary(values: list[float]) -> dict[str, float]:
    return {
        "samples": len(values),
        "median_ms": statistics.median(values) * 1e3,
        "p99_ms": percentile(values, 0.99) * 1e3,
    }


def main() -> int:
    with lease_domain_pair() as lease:
        env = dict(os.environ, **lease.environment(), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        relay = subprocess.Popen(
            [str(RELAY), "--ros-args", "-p", "time_source:=wall", "-p", f"fixed_delay_s:={DELAY}"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
        )  # fmt: skip
        try:
            result = measure(lease.ground, lease.space, relay.pid)
        finally:
            relay.terminate()
            relay.wait(10)
    result.update(
        benchmark="relay", date=datetime.now(UTC).isoformat(timespec="seconds"), machine=platform.node(),
        python=platform.python_version(), goal="relay p99 added latency <= 2 ms",
    )  # fmt: skip
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    down, up, base = result["downlink_added"], result["uplink_added"], result["baseline_dds"]
    print(f"relay added latency, downlink telemetry: median {down['median_ms']:.2f} ms, p99 {down['p99_ms']:.2f} ms")
    print(f"relay added latency, uplink telecommands: median {up['median_ms']:.2f} ms, p99 {up['p99_ms']:.2f} ms")
    print(f"baseline (plain DDS, same frames):        median {base['median_ms']:.2f} ms, p99 {base['p99_ms']:.2f} ms")
    print(f"ratio relay-added / plain DDS (p99): downlink {down['p99_ms'] / base['p99_ms']:.1f}x, "
          f"uplink {up['p99_ms'] / base['p99_ms']:.1f}x")  # fmt: skip
    own = down["median_ms"] - 2 * base["median_ms"]
    print(f"relay's own share (added minus the two DDS hops it makes, medians): {own:.2f} ms")
    print(f"relay CPU at {RATE_HZ:g} Hz telemetry + {RATE_HZ:g} Hz telecommands: {result['relay_cpu_percent']:.1f} %")
    print(f"goal p99 <= 2 ms: {'met' if max(down['p99_ms'], up['p99_ms']) <= 2.0 else 'NOT met'}; wrote {RESULTS}")
    return 0


def measure(ground_domain: int, space_domain: int, relay_pid: int) -> dict:
    contexts, nodes, executors = [], [], []
    for name, domain in (("bench_ground", ground_domain), ("bench_space", space_domain)):
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        node = Node(name, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        contexts.append(context)
        nodes.append(node)
        executors.append(executor)
    ground, space = nodes
    sent: dict[tuple[str, int], float] = {}
    arrivals: dict[str, list[float]] = {"down": [], "up": [], "base": []}
    lock = threading.Lock()

    def arrived(kind: str, key: int, size: int, bandwidth: float, modelled: float) -> None:
        now = time.monotonic()
        with lock:
            start = sent.pop((kind, key), None)
        if start is not None:
            arrivals[kind].append(now - start - modelled - (size * 8.0 / bandwidth if bandwidth else 0.0))

    tm_size = len(serialize_message(telemetry_frame(1)))
    tc_size = len(serialize_message(telecommand(1)))
    telemetry_pub = space.create_publisher(Telemetry, "/obdh/telemetry", qos.telemetry(1.0))
    telecommand_pub = ground.create_publisher(Telecommand, "/mcc/telecommand", qos.telecommand())
    baseline_pub = ground.create_publisher(Telemetry, "/bench/baseline", qos.telemetry(1.0))
    ground.create_subscription(Telemetry, "/mcc/telemetry",
                               lambda m: arrived("down", m.frame_counter, tm_size, DOWNLINK_BPS, DELAY),
                               qos.telemetry(1.0))  # fmt: skip
    space.create_subscription(Telecommand, "/obdh/telecommand",
                              lambda m: arrived("up", m.sequence, tc_size, UPLINK_BPS, DELAY),
                              qos.telecommand())  # fmt: skip
    baseline_node = Node("bench_baseline", context=contexts[0])
    executors[0].add_node(baseline_node)
    baseline_node.create_subscription(Telemetry, "/bench/baseline",
                                      lambda m: arrived("base", m.frame_counter, tm_size, 0.0, 0.0),
                                      qos.telemetry(1.0))  # fmt: skip
    threads = [threading.Thread(target=e.spin, daemon=True) for e in executors]
    for thread in threads:
        thread.start()
    deadline = time.monotonic() + 30.0  # discovery: every route matched before measuring
    while time.monotonic() < deadline and (telemetry_pub.get_subscription_count() == 0
                                           or telecommand_pub.get_subscription_count() == 0
                                           or baseline_pub.get_subscription_count() == 0):  # fmt: skip
        time.sleep(0.05)
    time.sleep(1.0)
    cpu_start, wall_start = cpu_seconds(relay_pid), time.monotonic()
    count = int(DURATION_S * RATE_HZ)
    for k in range(1, count + 1):
        frame, command = telemetry_frame(k), telecommand(k)
        frame.header.stamp = stamp_of(time.monotonic())
        with lock:
            sent[("down", k)] = sent[("base", k)] = sent[("up", k)] = time.monotonic()
        telemetry_pub.publish(frame)
        baseline_pub.publish(frame)
        telecommand_pub.publish(command)
        if k % 50 == 0:
            print(f"{k}/{count} frames sent", flush=True, file=sys.stderr)
        time.sleep(1.0 / RATE_HZ)
    time.sleep(DELAY + 0.5)
    cpu = (cpu_seconds(relay_pid) - cpu_start) / (time.monotonic() - wall_start) * 100.0
    for executor, node, context in zip(executors, nodes, contexts, strict=True):
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    return {
        "modelled_delay_s": DELAY, "telemetry_bytes": tm_size, "telecommand_bytes": tc_size,
        "downlink_added": summary(arrivals["down"]), "uplink_added": summary(arrivals["up"]),
        "baseline_dds": summary(arrivals["base"]), "relay_cpu_percent": cpu,
    }  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
