"""racoon_common.scheduling: RACOON_SCHEDULING's text, the lab's choice, and SCHED_FIFO applied to a process (in a
child process: never to the test's own)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from racoon_common import nodes
from racoon_common.scheduling import SCHEDULING_VARIABLE, Scheduling, fifo_permitted, lab_scheduling, parse


@pytest.mark.parametrize("text", ["normal", "fifo:50", "fifo:1@0", "fifo:99@0,1"])
def test_a_scheduling_reads_back_as_its_text(text: str) -> None:
    assert str(parse(text)) == text


def test_unset_is_the_default_scheduler() -> None:
    assert parse("") == parse("normal") == Scheduling()


@pytest.mark.parametrize(
    ("text", "why"),
    [("rr:5", "not normal, fifo:PRIORITY"), ("fifo:", "not normal"), ("fifo:x", "integers"), ("fifo:5@a", "integers"),
     ("fifo:0", "1–99, not 0"), ("fifo:100", "1–99, not 100"), ("fifo:5@-1", "distinct numbers from 0"),
     ("fifo:5@0,0", "distinct numbers from 0"), ("fifo:5@99999999999", "distinct numbers from 0 to 4095")],
)  # fmt: skip
def test_a_bad_scheduling_is_refused_with_what_is_wrong(text: str, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        parse(text)


def test_the_lab_gives_the_dynamics_and_the_obdh_fifo_each_on_a_core_of_its_own() -> None:
    assert lab_scheduling("normal", (0, 1)) == {}
    assert lab_scheduling("fifo", (0, 1)) == {
        "dynamics": Scheduling("fifo", 50, (0,)),
        "obdh": Scheduling("fifo", 49, (1,)),
    }
    assert lab_scheduling("fifo", (2, 5, 7))["obdh"].cpus == (7,)
    assert lab_scheduling("fifo", (3,)) == {"dynamics": Scheduling("fifo", 50), "obdh": Scheduling("fifo", 49)}
    with pytest.raises(ValueError, match="scheduling must be one of normal, fifo"):
        lab_scheduling("deadline", (0, 1))


def scheduled_child(text: str) -> dict:
    """``from_environment`` in a child process with RACOON_SCHEDULING=text, a thread of its already running (as
    numpy's OpenBLAS pool is in a node): what it said, and each thread's policy and CPUs."""
    program = (
        "import json, os, threading\n"
        "from racoon_common import scheduling\n"
        "started, done = threading.Event(), threading.Event()\n"
        "worker = threading.Thread(target=lambda: (started.set(), done.wait()), daemon=True)\n"
        "worker.start()\n"
        "started.wait()\n"
        "try:\n"
        "    said = scheduling.from_environment()\n"
        "except ValueError as error:\n"
        "    said = 'ValueError: ' + str(error)\n"
        "threads = [(os.sched_getscheduler(t), sorted(os.sched_getaffinity(t))) for t in scheduling.threads()]\n"
        "print(json.dumps({'said': said, 'threads': threads}))\n"
    )  # fmt: skip
    env = {**os.environ, SCHEDULING_VARIABLE: text}
    result = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_fifo_is_applied_to_every_thread_where_the_machine_permits_it_and_said_where_it_does_not() -> None:
    cpu = min(os.sched_getaffinity(0))
    everywhere = sorted(os.sched_getaffinity(0))
    child = scheduled_child(f"fifo:10@{cpu}")
    assert len(child["threads"]) >= 2
    if fifo_permitted():
        assert child["said"] == f"SCHED_FIFO at priority 10 on CPU {cpu}"
        assert child["threads"] == [[os.SCHED_FIFO, [cpu]]] * len(child["threads"])  # the worker's thread too
    else:  # refused: nothing changed, the CPUs neither
        assert "not applied" in child["said"] and "the default time-sharing scheduler" in child["said"]
        assert child["threads"] == [[os.SCHED_OTHER, everywhere]] * len(child["threads"])
    normal = scheduled_child("normal")
    assert normal["said"] == "the default time-sharing scheduler"
    assert normal["threads"] == [[os.SCHED_OTHER, everywhere]] * len(normal["threads"])


def test_a_cpu_the_machine_lacks_is_a_bad_configuration() -> None:
    child = scheduled_child("fifo:10@4095")
    if fifo_permitted():  # (refused: the scheduler is, before the CPU is tried)
        assert child["said"].startswith(f"ValueError: {SCHEDULING_VARIABLE}=fifo:10@4095: ")
        assert "this machine's CPUs" in child["said"]


@pytest.mark.parametrize("runner", ["node", "bridge"])
def test_a_node_with_a_bad_scheduling_exits_with_its_reason_before_rclpy_starts(
    runner: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(SCHEDULING_VARIABLE, "fifo:0")

    def never(*_nodes: object) -> None:
        raise AssertionError("the node was built")

    code = nodes.run_node(never, "probe", "space", []) if runner == "node" else nodes.run_bridge(never, "probe", [])
    assert code == nodes.EXIT_BAD_CONFIGURATION
    assert f"probe: bad configuration: {SCHEDULING_VARIABLE}='fifo:0': a SCHED_FIFO priority" in capsys.readouterr().err
