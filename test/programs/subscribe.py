"""Test program: subscribe with one of the lab's QoS profiles; report messages and QoS events."""

from __future__ import annotations

import time

from _common import base_parser, emit, message_class, ros_node

from racoon_common import qos


def main() -> None:
    parser = base_parser(__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="seconds to listen at most")
    parser.add_argument("--messages", type=int, default=0, help="stop once this many arrived (0: listen --duration)")
    args = parser.parse_args()

    with ros_node("racoon_test_subscriber", args.domain_id) as (node, executor):
        counts = {"messages": 0, "deadline_missed": 0}

        def on_message(message: object) -> None:
            counts["messages"] += 1
            emit("message", frame_id=message.header.frame_id, index=counts["messages"])

        def on_deadline(info: object) -> None:
            counts["deadline_missed"] = info.total_count
            emit("deadline_missed", total_count=info.total_count, total_count_change=info.total_count_change)

        period = args.period if qos.SPECS[args.qos_kind].deadline_periods is not None else None
        node.create_subscription(
            message_class(args.type),
            args.topic,
            on_message,
            qos.profile(args.qos_kind, period),
            event_callbacks=qos.subscription_events(node.get_logger(), args.topic, on_deadline_missed=on_deadline),
        )
        emit("ready", topic=args.topic)
        end = time.monotonic() + args.duration
        while time.monotonic() < end and not (args.messages and counts["messages"] >= args.messages):
            executor.spin_once(timeout_sec=0.05)
        emit("summary", **counts)


if __name__ == "__main__":
    main()
