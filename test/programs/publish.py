"""Test program: publish a message at a fixed period with one of the lab's QoS profiles.

Stops publishing after ``--count`` messages or ``--duration`` seconds (neither: at Ctrl-C), then
stays alive ``--linger`` seconds (so a subscriber sees a silent but live publisher), then exits.
Ctrl-C ends it cleanly (exit 0) at any point: the tests stop it once they have seen what they wait for.
"""

from __future__ import annotations

import contextlib
import time

from _common import base_parser, emit, message_class, ros_node

from racoon_common import qos
from racoon_common.readiness import spin_until, writer_matched


def main() -> None:
    parser = base_parser(__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=0, help="messages to publish (0: use --duration)")
    parser.add_argument("--duration", type=float, default=0.0, help="seconds (0: until Ctrl-C)")
    parser.add_argument("--linger", type=float, default=0.0)
    parser.add_argument("--tag", default="racoon-test", help="written to header.frame_id")
    parser.add_argument("--wait-for-subscriber", type=float, default=0.0, help="seconds to wait for a match")
    args = parser.parse_args()

    with ros_node("racoon_test_publisher", args.domain_id) as (node, executor):
        period = args.period if qos.SPECS[args.qos_kind].deadline_periods is not None else None
        publisher = node.create_publisher(message_class(args.type), args.topic, qos.profile(args.qos_kind, period))
        emit("ready", topic=args.topic)

        if args.wait_for_subscriber and not spin_until(
            executor, lambda: writer_matched(node, publisher), args.wait_for_subscriber, 0.05
        ):
            emit("error", reason="no subscriber matched")
            raise SystemExit(1)
        emit("matched", subscribers=publisher.get_subscription_count())

        message = message_class(args.type)()
        message.header.frame_id = args.tag
        sent = 0
        start = time.monotonic()
        next_send = start

        def publishing() -> bool:
            if args.count:
                return sent < args.count
            return not args.duration or time.monotonic() - start < args.duration

        with contextlib.suppress(KeyboardInterrupt):  # its own Context: rclpy leaves SIGINT to Python
            while publishing():
                message.header.stamp = node.get_clock().now().to_msg()
                publisher.publish(message)
                sent += 1
                next_send += args.period
                executor.spin_once(timeout_sec=max(0.0, next_send - time.monotonic()))
            emit("stopped_publishing", sent=sent)
            linger_until = time.monotonic() + args.linger
            while time.monotonic() < linger_until:
                executor.spin_once(timeout_sec=0.05)
        emit("exit", sent=sent)


if __name__ == "__main__":
    main()
