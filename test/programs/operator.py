"""Test program: an operator on the space domain who signs telecommands and watches the mission.

Follows a script (JSON list) of telecommands, each sent once when its trigger first holds:
``start`` (once the OBDH is discovered), ``state:close_in`` (the AMM's state contains the text),
``time:12.5`` (simulated time), ``ack:3`` (after the 3rd ack), ``after:1.5`` (simulated seconds
after the previous step), ``telemetry:10`` (10 telemetry frames received), ``frame:8.5`` (a telemetry
frame stamped at or after 8.5 s received), ``link:1`` (a LinkStatus received); ``a&b`` holds when
both do. A step may ``tamper`` with its command: ``forged`` (a tag from another
key), ``altered`` (argument changed after signing), ``replay`` (the previous message again),
``expired`` (a time tag 100 s old, or 0), ``future`` (50 s ahead), ``malformed`` (a 31-byte tag).

Reports JSON lines: every MissionStatus and ack; the truth at the grasp (the last state before the
target is attached); samples every ``--sample-period`` of simulated time (target rate, closest distance,
saturation); the relative-navigation error of the telemetry's target estimate against the truth.
Exits when ``--until`` holds (plus ``--linger`` simulated seconds), or at ``--timeout`` with exit code 3.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time

import numpy as np
import pinocchio as pin
from _common import emit, ros_node
from rosgraph_msgs.msg import Clock

from racoon_common import qos
from racoon_common.conversions import placement_of, seconds_of, stamp_of
from racoon_common.readiness import ready_for
from racoon_common.telecommand_auth import load_key, sign
from racoon_msgs.msg import (
    CollisionStatus,
    LinkStatus,
    MissionStatus,
    ServicerState,
    TargetState,
    Telecommand,
    TelecommandAck,
    Telemetry,
)

EXIT_UNTIL_NEVER_HELD = 3


def fuzzed(rng: random.Random) -> dict:
    """A random malformed telecommand: garbage names, huge or broken arguments, random tags."""
    msg = Telecommand()
    alphabet = "abcdefghijklmnopqrstuvwxyz_;:/\\ \t{}$é€\x00"
    choice = rng.randrange(4)
    msg.command = "".join(rng.choice(alphabet) for _ in range(rng.randrange(0, 300)))
    if choice == 1:
        msg.command = "start"
        msg.arguments = ["x" * rng.randrange(257, 1000) + "=1"]
    elif choice == 2:
        msg.command = rng.choice(["abort", "start", "hard_stop"])
        msg.arguments = [f"a{k}={k}" for k in range(rng.randrange(33, 200))]
    elif choice == 3:
        msg.command = "set_mode"
        msg.arguments = ["mode"]  # not name=value
    msg.time_tag = stamp_of(rng.uniform(0.0, 5.0))
    msg.auth_tag = [rng.randrange(256) for _ in range(32)]
    return {"tamper": "fuzz", "message": msg}


def angle_deg(a: pin.SE3, b: pin.SE3) -> float:
    return math.degrees(float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--key-file", required=True)
    parser.add_argument("--script", default="[]", help="JSON list of steps")
    parser.add_argument("--until", default="state:complete", help="a trigger, as in the script")
    parser.add_argument("--linger", type=float, default=0.0, help="simulated seconds to watch after --until")
    parser.add_argument("--timeout", type=float, default=240.0, help="wall seconds")
    parser.add_argument("--side", choices=["space", "ground"], default="space",
                        help="space: the OBDH's own topics; ground: the relay's (/mcc/...)")  # fmt: skip
    parser.add_argument("--sample-period", type=float, default=0.5, help="simulated seconds between samples")
    parser.add_argument("--fuzz", type=int, default=0, help="send this many random malformed telecommands first")
    args = parser.parse_args()
    key = load_key(args.key_file)
    steps = json.loads(args.script)

    with ros_node("racoon_test_operator", args.domain_id) as (node, executor):
        prefix = "/obdh" if args.side == "space" else "/mcc"
        publisher = node.create_publisher(Telecommand, f"{prefix}/telecommand", qos.telecommand())
        uplink_node = "obdh" if args.side == "space" else "relay_ground"  # who must hear it (not a recorder)
        state = {"sub_state": "", "phase": "", "sim": 0.0, "acks": 0, "attached": False, "done_at": None,
                 "last_sent": 0.0}  # fmt: skip
        truth_by_stamp: dict[float, TargetState] = {}
        servicer_by_stamp: dict[float, ServicerState] = {}
        last_servicer: list[ServicerState] = []
        sent: list[Telecommand] = []
        estimate_errors: list[tuple[float, float, float]] = []
        samples = {"next": 0.0, "min_distance": math.inf, "saturated": 0, "contacts": 0}
        received = {"telemetry": 0, "link": 0, "latest_frame": -math.inf}

        def triggered(trigger: str) -> bool:
            if "&" in trigger:
                return all(triggered(part) for part in trigger.split("&"))
            kind, _, value = trigger.partition(":")
            if kind == "start":
                return ready_for(node, publisher, uplink_node)
            if kind == "state":
                return value in f"{state['phase']}.{state['sub_state']}"
            if kind == "time":
                return state["sim"] >= float(value)
            if kind == "ack":
                return state["acks"] >= int(value)
            if kind == "after":  # simulated seconds after the previous step was sent
                return state["sim"] >= state["last_sent"] + float(value)
            if kind in ("telemetry", "link"):
                return received[kind] >= int(value)
            if kind == "frame":
                return received["latest_frame"] >= float(value)
            raise ValueError(f"unknown trigger {trigger!r}")

        def send(step: dict) -> None:
            tamper = step.get("tamper")
            if tamper == "replay":
                msg = sent[-1]
            elif tamper == "fuzz":
                msg = step["message"]
                msg.sequence = len(sent) + 1
            else:
                msg = Telecommand()
                msg.sequence = len(sent) + 1
                offset = {"expired": -100.0, "future": 50.0}.get(tamper or "", 0.0)
                msg.time_tag = stamp_of(max(state["sim"] + offset, 0.0))
                msg.source = "test-operator"
                msg.key_id = "test"
                msg.command = step["command"]
                msg.arguments = list(step.get("arguments", []))
                signing_key = b"another key entirely, 32 bytes!!" if tamper == "forged" else key
                tag = sign(signing_key, msg.sequence, msg.time_tag.sec * 10**9 + msg.time_tag.nanosec, msg.command,
                           list(msg.arguments))  # fmt: skip
                msg.auth_tag = list(tag)
                if tamper == "altered":
                    msg.arguments = [*msg.arguments[:-1], msg.arguments[-1] + "0"] if msg.arguments else ["x=1"]
                if tamper == "malformed":
                    msg.auth_tag = [*tag[:31], 0]
                    msg.command = "start; rm -rf /"
            publisher.publish(msg)
            sent.append(msg)
            state["last_sent"] = state["sim"]
            emit("sent", sequence=msg.sequence, command=msg.command, tamper=tamper, sim_time=state["sim"])

        def on_status(msg: MissionStatus) -> None:
            state["phase"], state["sub_state"] = msg.phase, msg.sub_state
            emit("status", phase=msg.phase, sub_state=msg.sub_state, previous=msg.previous, reason=msg.reason,
                 mode=msg.mode, paused=msg.paused, count=msg.transition_count,
                 sim_time=seconds_of(msg.header.stamp))  # fmt: skip

        def on_ack(msg: TelecommandAck) -> None:
            state["acks"] += 1
            emit("ack", sequence=msg.sequence, command=msg.command, status=msg.status, reason=msg.reason,
                 origin=msg.origin, sim_time=seconds_of(msg.header.stamp))  # fmt: skip

        def on_target(msg: TargetState) -> None:
            t = round(seconds_of(msg.header.stamp), 6)
            truth_by_stamp[t] = msg
            if len(truth_by_stamp) > 400:
                del truth_by_stamp[min(truth_by_stamp)]

        def on_servicer(msg: ServicerState) -> None:
            t = seconds_of(msg.header.stamp)
            state["sim"] = max(state["sim"], t)
            servicer_by_stamp[round(t, 6)] = msg
            if len(servicer_by_stamp) > 400:
                del servicer_by_stamp[min(servicer_by_stamp)]
            samples["saturated"] += int(any(msg.torque_saturated))
            if msg.target_attached and not state["attached"] and last_servicer:
                before = last_servicer[-1]
                target = truth_by_stamp.get(round(seconds_of(before.header.stamp), 6))
                if target is not None:
                    tool, capture = placement_of(before.end_effector_pose), placement_of(target.capture_point_pose)
                    tv, cv = before.end_effector_twist.linear, target.capture_point_twist.linear
                    speed = math.dist((tv.x, tv.y, tv.z), (cv.x, cv.y, cv.z))
                    emit("grasp", sim_time=seconds_of(before.header.stamp),
                         position_error_m=float(np.linalg.norm(tool.translation - capture.translation)),
                         orientation_error_deg=angle_deg(tool, capture), relative_speed_mps=speed)  # fmt: skip
            state["attached"] = state["attached"] or msg.target_attached
            last_servicer[:] = [msg]
            target = truth_by_stamp.get(round(t, 6))
            if t >= samples["next"] and target is not None:
                samples["next"] = t + args.sample_period
                tool = placement_of(msg.end_effector_pose)
                w = target.twist.angular
                emit("sample", sim_time=t, target_rate_deg_s=math.degrees(math.sqrt(w.x**2 + w.y**2 + w.z**2)),
                     min_distance=samples["min_distance"], saturated=samples["saturated"],
                     contacts=samples["contacts"], attached=bool(msg.target_attached), gripper=msg.gripper,
                     joint_position=list(msg.joint_position), tool_position=tool.translation.tolist(),
                     tool_rotation=tool.rotation.tolist(),
                     configuration=[*pin.SE3ToXYZQUAT(placement_of(msg.base_pose)), *msg.joint_position])  # fmt: skip

        def on_collisions(msg: CollisionStatus) -> None:
            # Arm and gripper against the target's bodies (the servicer's own bus is a separate guard).
            distances = [d for a, b, d in zip(msg.name_a, msg.name_b, msg.distance, strict=True)
                         if "target" in a or "target" in b]  # fmt: skip
            if distances and not state["attached"]:
                samples["min_distance"] = min(samples["min_distance"], *distances)
            samples["contacts"] += int(msg.contact and not state["attached"])

        def on_telemetry(frame: Telemetry) -> None:
            """Relative navigation's error: the capture point in the base frame, estimated vs true."""
            t = round(seconds_of(frame.header.stamp), 6)
            received["telemetry"] += 1
            received["latest_frame"] = max(received["latest_frame"], t)
            if args.side == "ground":
                emit("telemetry", stamp=t, sim_time=state["sim"], counter=frame.frame_counter)
            target, servicer = truth_by_stamp.get(t), servicer_by_stamp.get(t)
            if target is None or servicer is None or frame.target.attached or frame.target.pose_covariance[0] < 0:
                return
            estimate = placement_of(frame.servicer.base_pose).actInv(placement_of(frame.target.capture_point_pose))
            actual = placement_of(servicer.base_pose).actInv(placement_of(target.capture_point_pose))
            position = float(np.linalg.norm(estimate.translation - actual.translation))
            estimate_errors.append((t, position, angle_deg(estimate, actual)))

        def on_clock(msg: Clock) -> None:
            state["sim"] = max(state["sim"], seconds_of(msg.clock))

        def on_telemetry_deadline(info: object) -> None:
            emit("telemetry_deadline_missed", sim_time=state["sim"], total=info.total_count)

        def on_link(msg: LinkStatus) -> None:
            received["link"] += 1
            emit("link", up=msg.up, delay=msg.uplink_delay_s, next_change=msg.time_to_next_change_s,
                 uplink_queue=msg.uplink_queue, sim_time=seconds_of(msg.header.stamp))  # fmt: skip

        node.create_subscription(Clock, "/clock", on_clock, qos.clock())
        node.create_subscription(LinkStatus, "/link/status", on_link, qos.status())
        node.create_subscription(MissionStatus, f"{prefix}/mission_status", on_status, qos.status())
        node.create_subscription(TelecommandAck, f"{prefix}/telecommand_ack", on_ack, qos.telecommand())
        node.create_subscription(TargetState, "/target/state", on_target, qos.state(0.01))
        node.create_subscription(ServicerState, "/servicer/state", on_servicer, qos.state(0.01))
        node.create_subscription(CollisionStatus, "/servicer/collisions", on_collisions, qos.state(0.01))
        events = qos.subscription_events(node.get_logger(), "telemetry", on_deadline_missed=on_telemetry_deadline)
        node.create_subscription(Telemetry, f"{prefix}/telemetry", on_telemetry, qos.telemetry(1.0),
                                 event_callbacks=events)  # fmt: skip

        deadline = time.monotonic() + args.timeout
        # The relay's uplink subscription first: time triggers would otherwise fire into the void.
        while (args.side == "ground" or args.fuzz) and not ready_for(node, publisher, uplink_node) \
                and time.monotonic() < deadline:  # fmt: skip
            executor.spin_once(timeout_sec=0.05)
        rng = random.Random(5)
        for _ in range(args.fuzz):
            send(fuzzed(rng))
        pending = list(steps)
        finished = False
        while time.monotonic() < deadline and not finished:
            executor.spin_once(timeout_sec=0.01)
            while pending and triggered(pending[0]["on"]):
                send(pending.pop(0))
            if state["done_at"] is None and not pending and triggered(args.until):
                state["done_at"] = state["sim"]
                emit("until", sim_time=state["sim"])
            finished = state["done_at"] is not None and state["sim"] >= state["done_at"] + args.linger
        if estimate_errors:
            errors = np.array(estimate_errors)
            emit("estimation", samples=len(errors), position_rms_m=float(np.sqrt(np.mean(errors[:, 1] ** 2))),
                 position_max_m=float(errors[:, 1].max()), angle_rms_deg=float(np.sqrt(np.mean(errors[:, 2] ** 2))),
                 angle_max_deg=float(errors[:, 2].max()), series=errors[::5].tolist())  # fmt: skip
        emit("done", finished=finished, sim_time=state["sim"], pending=len(pending))
    if not finished:
        raise SystemExit(EXIT_UNTIL_NEVER_HELD)


if __name__ == "__main__":
    main()
