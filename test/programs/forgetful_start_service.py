"""A ``/dynamics/start`` (std_srvs/Trigger) server that releases time on the first call and loses that answer.

What a caller sees when the response is lost on the way back: no answer, and "already running" to
any later call — the dynamics' own replies (racoon_dynamics.node.on_start). Prints ``{"event": "call"}``
per request.
"""

from __future__ import annotations

from _common import base_parser, emit, ros_node
from std_srvs.srv import Trigger


class AnswerLostError(Exception):
    """Raised in the service callback: rclpy then sends no response."""


def main() -> None:
    args = base_parser(__doc__.splitlines()[0]).parse_args()
    calls = 0

    def on_start(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        nonlocal calls
        calls += 1
        emit("call", number=calls)
        if calls == 1:
            raise AnswerLostError
        response.success, response.message = False, "already running"
        return response

    with ros_node("forgetful_dynamics", args.domain_id) as (node, executor):
        node.create_service(Trigger, "/dynamics/start", on_start)
        emit("up")
        while True:
            try:
                executor.spin_once(timeout_sec=0.1)
            except AnswerLostError:
                emit("answer_lost")


if __name__ == "__main__":
    main()
