"""run_node / run_bridge: a bad configuration ends the process with its reason; the heap is set up first; a
native crash leaves the Python stacks in the log."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.node import Node

from racoon_common import nodes
from racoon_common.domains import lease_domain_pair


def refuse(*_nodes: Node) -> Node:
    raise ValueError("parameter speed must be > 0")


@pytest.fixture
def heap_setups(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    calls: list[str] = []
    monkeypatch.setattr(nodes, "fix_mmap_threshold", lambda: calls.append("fixed") or True)
    return calls


@pytest.mark.parametrize("runner", ["node", "bridge"])
def test_a_bad_configuration_exits_with_its_reason_and_the_heap_was_fixed_first(
    runner: str, heap_setups: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    with lease_domain_pair() as lease:
        for name, value in lease.environment().items():
            monkeypatch.setenv(name, value)
        if runner == "node":
            code = nodes.run_node(refuse, "probe", "space", [])
        else:
            code = nodes.run_bridge(refuse, "probe", [])
    assert code == nodes.EXIT_BAD_CONFIGURATION
    assert "probe: bad configuration: parameter speed must be > 0" in capsys.readouterr().err
    assert heap_setups == ["fixed"]


def test_a_native_crash_in_a_node_process_prints_where_every_thread_was() -> None:
    """What ``run_node`` and ``run_bridge`` set up first: a SIGSEGV leaves the Python stacks in the log."""
    program = (
        "import faulthandler, threading, time\n"
        "from racoon_common.nodes import report_native_crashes\n"
        "report_native_crashes()\n"
        "threading.Thread(target=time.sleep, args=(30,), name='worker', daemon=True).start()\n"
        "faulthandler._sigsegv()\n"
    )
    result = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, timeout=60)
    assert result.returncode == -signal.SIGSEGV
    assert "Fatal Python error: Segmentation fault" in result.stderr
    assert result.stderr.lower().count("thread 0x") >= 2, result.stderr  # the worker's stack too


def test_native_crash_reports_leave_an_existing_handler_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    enabled: list[object] = []
    monkeypatch.setattr(nodes.faulthandler, "is_enabled", lambda: True)
    monkeypatch.setattr(nodes.faulthandler, "enable", lambda **kwargs: enabled.append(kwargs))
    nodes.report_native_crashes()
    assert enabled == []


@pytest.mark.parametrize("runner", ["node", "bridge"])
def test_an_unknown_executor_exits_with_the_choices(
    runner: str, heap_setups: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(nodes.EXECUTOR_VARIABLE, "multi")
    with lease_domain_pair() as lease:
        for name, value in lease.environment().items():
            monkeypatch.setenv(name, value)
        code = nodes.run_node(Node, "probe", "space", []) if runner == "node" else nodes.run_bridge(refuse, "probe", [])
    assert code == nodes.EXIT_BAD_CONFIGURATION
    assert "RACOON_EXECUTOR='multi': not an executor (one of single, events)" in capsys.readouterr().err


@pytest.mark.parametrize("executor", sorted(nodes.EXECUTORS))
def test_spin_fires_a_nodes_timers_on_each_executor_until_shutdown(executor: str) -> None:
    """``spin`` on each executor a lab process may use: a 20-Hz timer fires, and shutting the context down ends
    the spin (the wheels' EventsExecutor fires no timer from its own ``spin()``: this hangs there)."""
    context = rclpy.Context()
    with lease_domain_pair() as lease:
        rclpy.init(context=context, domain_id=lease.space)
        try:
            node = Node("spin_probe", context=context)
            fired: list[float] = []

            def tick() -> None:
                fired.append(time.monotonic())
                if len(fired) == 5:
                    rclpy.try_shutdown(context=context)

            node.create_timer(0.05, tick)
            spun = nodes.EXECUTORS[executor](context)
            spun.add_node(node)
            spinning = threading.Thread(target=nodes.spin, args=(spun, context), daemon=True)
            spinning.start()
            spinning.join(timeout=30.0)
            assert not spinning.is_alive(), f"{executor}: the spin did not end ({len(fired)} ticks)"
            assert len(fired) == 5
            spun.shutdown()
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("executor", sorted(nodes.EXECUTORS))
def test_spin_ends_when_its_executor_is_shut_down_from_another_thread(executor: str) -> None:
    """As ``run_bridge`` ends its ground thread: ``stopping`` set, the executor shut down, the context still up —
    the spin returns (the EventsExecutor's ``spin_once`` returns at once once shut down: a loop on the context
    alone would spin flat out)."""
    context = rclpy.Context()
    with lease_domain_pair() as lease:
        rclpy.init(context=context, domain_id=lease.space)
        try:
            node = Node("stop_probe", context=context)
            spun = nodes.EXECUTORS[executor](context)
            spun.add_node(node)
            stopping = threading.Event()
            spinning = threading.Thread(target=nodes.spin, args=(spun, context, stopping), daemon=True)
            spinning.start()
            stopping.set()
            spun.shutdown()
            spinning.join(timeout=30.0)
            assert not spinning.is_alive(), f"{executor}: the spin went on after its executor's shutdown"
            assert context.ok()  # (it ended on the executor, not the context)
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
