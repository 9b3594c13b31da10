"""How every lab node's ``main`` runs: its segment's domain, a clear exit on bad configuration, a clean shutdown."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from racoon_common.domains import segment_domain

EXIT_BAD_CONFIGURATION = 2


def run_node(make_node: Callable[[], Node], name: str, segment: str, args: Sequence[str] | None = None) -> int:
    """Build the node on the ``segment``'s DDS domain (DESIGN §2) and spin it until Ctrl-C or shutdown.

    A ValueError or TypeError while building it (a bad parameter, a missing key file) ends the
    process with ``EXIT_BAD_CONFIGURATION`` and the reason on stderr, never a traceback.
    """
    rclpy.init(args=args, domain_id=segment_domain(segment))
    try:
        node = make_node()
    except (ValueError, TypeError) as error:
        print(f"{name}: bad configuration: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_CONFIGURATION
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
