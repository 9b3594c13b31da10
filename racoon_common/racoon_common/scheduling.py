"""Real-time scheduling of a lab process (issue 19, item 7): SCHED_FIFO at a priority, pinned to CPUs, where the
machine permits it (root, or CAP_SYS_NICE); off by default.

A node takes its scheduling from ``RACOON_SCHEDULING`` before rclpy starts (``from_environment``), so that every
thread it creates afterwards — the DDS's, the executor's — inherits it: ``fifo:PRIORITY`` or
``fifo:PRIORITY@CPU[,CPU…]``; unset or ``normal``: Linux's default time-sharing scheduler. The lab sets it for the
dynamics and the OBDH when a scenario says ``scheduling: fifo`` (``lab_scheduling``): the two processes that make
the 10-ms period then preempt the recorder, the dashboard and the relay instead of queueing behind them.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

SCHEDULING_VARIABLE = "RACOON_SCHEDULING"
POLICIES = ("normal", "fifo")
FIFO_PRIORITIES = range(1, 100)  # Linux's SCHED_FIFO priorities (sched_get_priority_min/max)
MAX_CPUS = 4096  # CPU numbers below this (the kernel's largest NR_CPUS default): larger ones overflow cpu_set_t
# ``scheduling: fifo`` in the lab: the dynamics (the clock and the physics) one above the OBDH, each on a core of its
# own where there are two; everything else stays time-shared, on whichever core is free.
LAB_PRIORITIES = {"dynamics": 50, "obdh": 49}
# … and no thread pools of numpy's BLAS in them: pinned to one core at one SCHED_FIFO priority, a thread that spins
# waiting for its pool's worker never lets the worker run (the OBDH never came up so: its OpenBLAS pool beside it).
SCHEDULED_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


@dataclass(frozen=True)
class Scheduling:
    policy: str = "normal"
    priority: int = 0  # SCHED_FIFO's, 1–99 (normal: 0)
    cpus: tuple[int, ...] = ()  # the CPUs the process may run on (none: any)

    def __str__(self) -> str:
        """The ``RACOON_SCHEDULING`` text of this scheduling (``parse``'s inverse)."""
        if self.policy == "normal":
            return "normal"
        return f"fifo:{self.priority}" + (f"@{','.join(str(cpu) for cpu in self.cpus)}" if self.cpus else "")


def parse(text: str) -> Scheduling:
    """``normal``, ``fifo:PRIORITY`` or ``fifo:PRIORITY@CPU[,CPU…]``; a ValueError saying what is wrong."""
    form = "normal, fifo:PRIORITY or fifo:PRIORITY@CPU[,CPU...]"
    text = text.strip()
    if text in ("", "normal"):
        return Scheduling()
    policy, _, rest = text.partition(":")
    if policy != "fifo" or not rest:
        raise ValueError(f"{SCHEDULING_VARIABLE}={text!r}: not {form}")
    priority_text, at, cpus_text = rest.partition("@")
    try:
        priority = int(priority_text)
        cpus = tuple(int(cpu) for cpu in cpus_text.split(",")) if at else ()
    except ValueError:
        raise ValueError(f"{SCHEDULING_VARIABLE}={text!r}: not {form} (integers)") from None
    if priority not in FIFO_PRIORITIES:
        raise ValueError(f"{SCHEDULING_VARIABLE}={text!r}: a SCHED_FIFO priority is 1–99, not {priority}")
    if at and (not cpus or min(cpus) < 0 or max(cpus) >= MAX_CPUS or len(set(cpus)) != len(cpus)):
        raise ValueError(f"{SCHEDULING_VARIABLE}={text!r}: the CPUs must be distinct numbers from 0 to {MAX_CPUS - 1}")
    return Scheduling("fifo", priority, cpus)


def threads() -> list[int]:
    """This process's threads (Linux: /proc/self/task). Linux schedules threads, not processes: a policy set on
    the process's id reaches only its main thread and the threads it starts later, not those already running
    (OpenBLAS's pool, started by importing numpy)."""
    return sorted(int(task.name) for task in Path("/proc/self/task").iterdir())


def apply(scheduling: Scheduling) -> str:
    """Schedule every thread of this process so; what it now is, for the log. PermissionError without root or
    CAP_SYS_NICE (nothing changed); OSError for a CPU the machine does not have."""
    policy = os.SCHED_OTHER if scheduling.policy == "normal" else os.SCHED_FIFO
    for thread in threads():  # the scheduler first: refused, the CPUs are left as they were too
        os.sched_setscheduler(thread, policy, os.sched_param(scheduling.priority))
    if scheduling.cpus:
        for thread in threads():
            os.sched_setaffinity(thread, scheduling.cpus)
    if scheduling.policy == "normal":
        return "the default time-sharing scheduler"
    where = f" on CPU {','.join(str(cpu) for cpu in scheduling.cpus)}" if scheduling.cpus else ""
    return f"SCHED_FIFO at priority {scheduling.priority}{where}"


def from_environment() -> str | None:
    """``RACOON_SCHEDULING``'s scheduling applied to this process: what it is now (None: the variable is unset). A
    machine that does not permit it leaves the default scheduler, and the text says why; a bad value or a CPU
    the machine lacks is a ValueError (a node's bad configuration)."""
    text = os.environ.get(SCHEDULING_VARIABLE)
    if text is None:
        return None
    scheduling = parse(text)
    try:
        return apply(scheduling)
    except PermissionError as error:
        return (f"{SCHEDULING_VARIABLE}={text} not applied ({error.strerror}: SCHED_FIFO needs root or CAP_SYS_NICE); "
                "the default time-sharing scheduler")  # fmt: skip
    except OSError as error:  # (the scheduler already set: the node exits on this bad configuration)
        raise ValueError(f"{SCHEDULING_VARIABLE}={text}: {error.strerror} (this machine's CPUs: "
                         f"{sorted(os.sched_getaffinity(0))})") from None  # fmt: skip


def fifo_permitted() -> bool:
    """Whether this machine lets a process take SCHED_FIFO (root or CAP_SYS_NICE, and a real-time budget), asked of
    a child process (this one is left as it is)."""
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=60, check=False).returncode == 0


def lab_scheduling(policy: str, cpus: tuple[int, ...]) -> dict[str, Scheduling]:
    """The scheduling of each lab process that gets one under the scenario's ``policy``, on a machine whose usable
    ``cpus`` are these: ``fifo`` gives the dynamics the first and the OBDH the last (one CPU: both unpinned)."""
    if policy not in POLICIES:
        raise ValueError(f"scheduling must be one of {', '.join(POLICIES)}, not {policy!r}")
    if policy == "normal":
        return {}
    pinned = len(cpus) >= 2
    return {
        "dynamics": Scheduling("fifo", LAB_PRIORITIES["dynamics"], (cpus[0],) if pinned else ()),
        "obdh": Scheduling("fifo", LAB_PRIORITIES["obdh"], (cpus[-1],) if pinned else ()),
    }
