"""How every lab node's ``main`` runs: its segment's domain, a clear exit on bad configuration, a clean shutdown."""

from __future__ import annotations

import contextlib
import faulthandler
import os
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Protocol

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions, install_signal_handlers

from racoon_common import scheduling
from racoon_common.domains import segment_domain
from racoon_common.processes import fix_mmap_threshold

EXIT_BAD_CONFIGURATION = 2
EXECUTOR_VARIABLE = "RACOON_EXECUTOR"  # the rclpy executor run_node and run_bridge spin (issue 19: bench/lab)
EXECUTORS: dict[str, Callable[[Context | None], Executor]] = {
    "single": lambda context: SingleThreadedExecutor(context=context),
    "events": lambda context: EventsExecutor(context=context),  # rclpy.experimental: C++ dispatch, no wait set
}


def spin(executor: Executor, context: Context, stopping: threading.Event | None = None) -> None:
    """``executor``'s callbacks until ``context`` shuts down, or ``stopping`` is set: the SingleThreadedExecutor's own
    ``spin``; the EventsExecutor's ``spin_once`` in a loop — the Jazzy wheels' EventsExecutor fires no timer from
    its ``spin()`` (0 in 1 s of a 20-Hz timer; its ``spin_once`` fires them all), and once shut down its
    ``spin_once`` returns at once (so set ``stopping`` before shutting it down from another thread)."""
    with contextlib.suppress(ExternalShutdownException):  # (the context shut down mid-wait: the end, too)
        if isinstance(executor, SingleThreadedExecutor):
            executor.spin()
            return
        while context.ok() and not (stopping is not None and stopping.is_set()):
            executor.spin_once(timeout_sec=0.5)


DEFAULT_EXECUTOR = "events"  # bench/lab, 2026-12-18: lockstep ×1.57, real-time CPU ×0.66, deadline misses 58 % → 14 %


def executor_name() -> str:
    """``RACOON_EXECUTOR``'s executor (``EXECUTORS``; unset: ``DEFAULT_EXECUTOR``), or a ValueError naming the
    choices."""
    name = os.environ.get(EXECUTOR_VARIABLE, DEFAULT_EXECUTOR)
    if name not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_VARIABLE}={name!r}: not an executor (one of {', '.join(EXECUTORS)})")
    return name


def _scheduled(name: str) -> str | int | None:
    """``RACOON_SCHEDULING`` applied to this process (racoon_common.scheduling): what it is now, None if unset, or
    ``EXIT_BAD_CONFIGURATION`` with the reason on stderr."""
    try:
        return scheduling.from_environment()
    except ValueError as error:
        print(f"{name}: bad configuration: {error}", file=sys.stderr)
        return EXIT_BAD_CONFIGURATION


def report_native_crashes() -> None:
    """A crash in native code (a SIGSEGV in a DDS, Rerun or Pinocchio thread) prints every thread's
    Python stack to the process's real stderr before it dies, so the log says where it was.

    Left alone when something already handles it (pytest's faulthandler plugin) or when stderr is not a
    file descriptor (a captured stream).
    """
    if faulthandler.is_enabled():
        return
    with contextlib.suppress(AttributeError, ValueError, OSError):
        faulthandler.enable(file=sys.__stderr__, all_threads=True)


def run_node(make_node: Callable[[], Node], name: str, segment: str, args: Sequence[str] | None = None) -> int:
    """Build the node on the ``segment``'s DDS domain (docs/architecture.md §2) and spin it until Ctrl-C or shutdown.

    A ValueError or TypeError while building it (a bad parameter, a missing key file) ends the
    process with ``EXIT_BAD_CONFIGURATION`` and the reason on stderr, never a traceback. The heap's
    mmap threshold is fixed first, so a node that runs for hours does not creep (``fix_mmap_threshold``),
    and a native crash prints the Python stacks (``report_native_crashes``).
    """
    fix_mmap_threshold()
    report_native_crashes()
    scheduled = _scheduled(name)  # before rclpy: the threads it starts inherit the scheduling
    if isinstance(scheduled, int):
        return scheduled
    rclpy.init(args=args, domain_id=segment_domain(segment))
    try:
        spun_by = executor_name()
        node = make_node()
    except (ValueError, TypeError) as error:
        print(f"{name}: bad configuration: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_CONFIGURATION
    executor = EXECUTORS[spun_by](None)
    executor.add_node(node)
    node.get_logger().info(f"spinning on the {spun_by} executor" + (f"; scheduled: {scheduled}" if scheduled else ""))
    try:
        spin(executor, node.context)
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


class Bridge(Protocol):
    def stop(self) -> None: ...


def run_bridge(make_bridge: Callable[[Node, Node], Bridge], name: str, args: Sequence[str] | None = None) -> int:
    """A process in both segments (relay, recorder, replay): one Context and node per domain (docs/architecture.md §2).

    The space node is ``name`` (it holds the parameters), the ground one ``name_ground`` (two loggers
    of one name would collide). ``make_bridge(ground, space)`` builds the work; its ``stop()`` runs
    before the nodes go. The ground executor spins in a thread, the space one here. The heap's mmap
    threshold is fixed first, as in ``run_node``.
    """
    fix_mmap_threshold()
    report_native_crashes()
    scheduled = _scheduled(name)
    if isinstance(scheduled, int):
        return scheduled
    contexts = {segment: Context() for segment in ("ground", "space")}
    for segment, context in contexts.items():
        rclpy.init(args=args, context=context, domain_id=segment_domain(segment))
    # rclpy installs its SIGINT/SIGTERM handlers only for the default context; without them a process of
    # two explicit contexts ignores Ctrl-C and is killed instead (a recorder then never closes its bag).
    install_signal_handlers(SignalHandlerOptions.ALL)
    nodes = {segment: Node(name if segment == "space" else f"{name}_ground", context=context)
             for segment, context in contexts.items()}  # fmt: skip
    try:
        spun_by = executor_name()
        bridge = make_bridge(nodes["ground"], nodes["space"])
    except (ValueError, TypeError) as error:
        print(f"{name}: bad configuration: {error}", file=sys.stderr)
        for context in contexts.values():
            rclpy.try_shutdown(context=context)
        return EXIT_BAD_CONFIGURATION
    executors = {segment: EXECUTORS[spun_by](contexts[segment]) for segment in contexts}
    for segment, executor in executors.items():
        executor.add_node(nodes[segment])

    stopping = threading.Event()  # (set before the executors shut down: the ground thread's spin ends)

    def spin_ground() -> None:
        spin(executors["ground"], contexts["ground"], stopping)

    nodes["space"].get_logger().info(f"spinning on the {spun_by} executor"
                                     + (f"; scheduled: {scheduled}" if scheduled else ""))  # fmt: skip
    ground_thread = threading.Thread(target=spin_ground, name=f"{name}-ground", daemon=True)
    ground_thread.start()
    try:
        spin(executors["space"], contexts["space"])
    except KeyboardInterrupt:
        pass
    finally:
        bridge.stop()
        stopping.set()
        for executor in executors.values():
            executor.shutdown()
        # The ground executor's thread must be out of rclpy before the nodes go: a thread still inside
        # it at interpreter exit ends the process in std::terminate (seen once: exit -6 after Ctrl-C).
        ground_thread.join(timeout=5.0)
        for segment, node in nodes.items():
            node.destroy_node()
            rclpy.try_shutdown(context=contexts[segment])
    return 0
