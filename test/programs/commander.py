"""Test program: a deterministic joint commander for the dynamics node in lockstep.

Resets the dynamics once it is discovered (in lockstep it then holds at t = 0 until the first
command), then answers every new ServicerState at time t with a
JointCommand stamped t whose torques are a fixed function of t. Reports every state as a JSON
line with its floats in hex, so two runs can be compared bit for bit. ``--bad KIND --bad-at N``
sends one invalid command (nan, short, huge) in place of the N-th answer. ``--collisions`` also
reports every pair that touched in a period (``/servicer/collisions``), its reader matched before
the reset.
"""

from __future__ import annotations

import argparse
import math
import time

from _common import emit, ros_node
from std_srvs.srv import Trigger

from racoon_common import qos
from racoon_common.conversions import seconds_of
from racoon_common.readiness import spin_until, writer_matched
from racoon_msgs.msg import CollisionStatus, JointCommand, ServicerState

LIMITS = [5.0, 5.0, 2.2, 2.2, 1.0, 1.0, 0.5]


def torque_at(t: float, scale: float) -> list[float]:
    return [scale * limit * math.sin(2 * math.pi * 0.5 * t + i) for i, limit in enumerate(LIMITS)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, required=True)
    parser.add_argument("--periods", type=int, default=50, help="answer this many states, then go silent")
    parser.add_argument("--observe", type=int, default=80, help="report this many states, then exit")
    parser.add_argument("--scale", type=float, default=0.3)
    parser.add_argument("--bad", choices=["nan", "short", "huge"])
    parser.add_argument("--bad-at", type=int, default=10)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--collisions", action="store_true", help="report the contacts of each period too")
    args = parser.parse_args()

    with ros_node("racoon_test_commander", args.domain_id) as (node, executor):
        publisher = node.create_publisher(JointCommand, "/servicer/joint_command", qos.joint_command(0.01))
        reset = node.create_client(Trigger, "/dynamics/reset")
        reset_done = False
        last_seen = -1.0
        answered = 0
        observed = 0

        def on_state(state: ServicerState) -> None:
            nonlocal last_seen, answered, observed
            stamp = state.header.stamp
            t = stamp.sec + stamp.nanosec * 1e-9
            if not reset_done or t <= last_seen:
                return  # from before the reset, or a repeat of a state already answered
            last_seen = t
            observed += 1
            emit(
                "state", sim_time=t, command_state=state.command_state, reason=state.command_reason,
                q=[float(x).hex() for x in state.joint_position],
                base=[float(x).hex() for x in (state.base_pose.position.x, state.base_pose.position.y,
                                               state.base_pose.position.z, state.base_pose.orientation.x)],
                torque=list(state.joint_torque),
            )  # fmt: skip
            if answered >= args.periods:
                return
            command = JointCommand()
            command.header.stamp = stamp
            command.sequence = answered
            command.joint_torque = torque_at(t, args.scale)
            if args.bad and answered == args.bad_at:
                if args.bad == "nan":
                    command.joint_torque[1] = math.nan
                elif args.bad == "short":
                    command.joint_torque = command.joint_torque[:5]
                else:
                    command.joint_torque[0] = 1e6
                emit("sent_bad", kind=args.bad, sim_time=t)
            publisher.publish(command)
            answered += 1

        node.create_subscription(ServicerState, "/servicer/state", on_state, qos.state(0.01))

        def on_collisions(msg: CollisionStatus) -> None:
            if reset_done and msg.touched:
                emit("contact", sim_time=seconds_of(msg.header.stamp), pairs=list(msg.touched),
                     depth=list(msg.touched_depth), force=list(msg.touched_force))  # fmt: skip

        collisions = node.create_subscription(CollisionStatus, "/servicer/collisions", on_collisions, qos.state(0.01))
        deadline = time.monotonic() + args.timeout
        while not reset.wait_for_service(timeout_sec=0.1):
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                emit("error", reason="no /dynamics/reset service")
                return
        if not spin_until(executor, lambda: writer_matched(node, publisher), max(0.0, deadline - time.monotonic())):
            emit("error", reason="the joint-command writer never matched the dynamics")
            return
        if args.collisions and not spin_until(executor, lambda: collisions.get_publisher_count() > 0,
                                              max(0.0, deadline - time.monotonic())):  # fmt: skip
            emit("error", reason="the collision reader never matched the dynamics")
            return
        future = reset.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        reset_done = True
        emit("reset", success=bool(future.result() and future.result().success))
        while observed < args.observe and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        emit("done", observed=observed, answered=answered)


if __name__ == "__main__":
    main()
