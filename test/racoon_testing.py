"""Helpers for RACOON's system tests: real processes on leased DDS domains, read line by line."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from racoon_common.domains import DomainLease
from racoon_common.processes import stop_group

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "test" / "programs"
RACOON = ROOT / "racoon"


def ros_environment(lease: DomainLease, **extra: str) -> dict[str, str]:
    """The environment of a child process on the lease's domains, discovering on this host only."""
    env = dict(os.environ)
    env.update(lease.environment())
    env["ROS_DOMAIN_ID"] = str(lease.space)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


def simulated_time(line: str) -> float:
    """The simulated time of a ``[lab] t=  4.03 s  …`` progress line, −1 for any other line."""
    match = re.match(r"\[lab\] t=\s*([0-9.]+) s\s", line)
    return float(match.group(1)) if match else -1.0


def wait_until(condition: Callable[[], bool], timeout_s: float, what: str, poll_s: float = 0.2) -> None:
    """Until ``condition()`` holds (a file holds N records, a sample with a stamp ≥ t arrived …);
    fails the test saying ``what`` was awaited. The timeout only bounds a hung run."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout_s} s: {what}")
        time.sleep(poll_s)


class ManagedProcess:
    """A child process whose merged stdout/stderr is collected line by line in the background."""

    def __init__(self, name: str, command: Sequence[str], env: dict[str, str]) -> None:
        self.name = name
        self.command = list(command)
        self.lines: list[str] = []
        self._changed = threading.Condition()
        self.popen = subprocess.Popen(
            self.command,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,  # its own process group: stop() reaches its children too
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            with self._changed:
                self.lines.append(line.rstrip("\n"))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    @property
    def output(self) -> str:
        with self._changed:
            return "\n".join(self.lines)

    def events(self) -> list[dict[str, Any]]:
        """The lines that are JSON objects (the test programs report events that way)."""
        found = []
        with self._changed:
            lines = list(self.lines)
        for line in lines:
            if line.startswith("{"):
                try:
                    found.append(json.loads(line))
                except ValueError:
                    continue
        return found

    def wait_for(self, predicate: Callable[[str], bool], timeout_s: float) -> str:
        """The first output line satisfying ``predicate``; fails the test with the output on timeout."""
        deadline = time.monotonic() + timeout_s
        checked = 0
        with self._changed:
            while True:
                for line in self.lines[checked:]:
                    if predicate(line):
                        return line
                checked = len(self.lines)
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (self.popen.poll() is not None and not self._reader.is_alive()):
                    break
                self._changed.wait(timeout=min(remaining, 0.1))
        raise AssertionError(f"{self.name}: no matching line within {timeout_s} s; output:\n{self.output}")

    def wait_for_event(self, event: str, timeout_s: float) -> dict[str, Any]:
        line = self.wait_for(lambda text: text.startswith("{") and f'"event": "{event}"' in text, timeout_s)
        return json.loads(line)

    def wait_for_simulated_time(self, t: float, timeout_s: float = 120.0) -> str:
        """The lab's first progress line at simulated time ≥ ``t``: an event of the mission, not a wall
        duration (a loaded machine's lockstep may run far behind the wall clock)."""
        return self.wait_for(lambda line: simulated_time(line) >= t, timeout_s)

    def wait(self, timeout_s: float) -> int:
        try:
            code = self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{self.name} still running after {timeout_s} s; output:\n{self.output}") from None
        self._reader.join(timeout=5)
        return code

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGINT to the process group, then SIGKILL if it does not end."""
        code = stop_group(self.popen, timeout_s)
        self._reader.join(timeout=5)
        return code


class ProcessGroup:
    """The processes of one test; all are stopped when the test ends, whatever its outcome."""

    def __init__(self, lease: DomainLease) -> None:
        self.lease = lease
        self.processes: list[ManagedProcess] = []

    def start(self, name: str, command: Sequence[str], **env: str) -> ManagedProcess:
        process = ManagedProcess(name, command, ros_environment(self.lease, **env))
        self.processes.append(process)
        return process

    def program(self, name: str, *args: str, **env: str) -> ManagedProcess:
        """Start one of the small programs kept in ``test/programs``."""
        return self.start(name, [sys.executable, str(PROGRAMS / f"{name}.py"), *args], **env)

    def racoon(self, *args: str, **env: str) -> ManagedProcess:
        return self.start(f"racoon {' '.join(args[:2])}", [str(RACOON), *args], **env)

    def stop_all(self) -> None:
        for process in reversed(self.processes):
            process.stop()


CONFIG = ROOT / "racoon_bringup" / "config"


def executable(package: str, name: str) -> Path:
    """An installed entry point, where ``ros2 run package name`` finds it."""
    return ROOT / "install" / package / "lib" / package / name


def start_space_segment(
    processes: ProcessGroup,
    key: Path,
    obdh_parameters: Sequence[str] = (),
    pacing: str = "lockstep",
    dynamics_parameters: Sequence[str] = (),
) -> ManagedProcess:
    """The dynamics and the OBDH with the lab's configuration (``name:=value`` overrides) and the given
    key; returns the OBDH.

    In lockstep the dynamics never advances without the OBDH's command, so the run is deterministic.
    """
    processes.start("dynamics", [
        str(executable("racoon_dynamics", "dynamics")), "--ros-args", "--params-file", str(CONFIG / "dynamics.yaml"),
        "-p", f"pacing:={pacing}", "-p", "lockstep_timeout_s:=5.0",
        *(p for name in dynamics_parameters for p in ("-p", name)),
    ])  # fmt: skip
    parameters = [p for name in obdh_parameters for p in ("-p", name)]
    obdh = processes.start("obdh", [
        str(executable("racoon_obdh", "obdh")), "--ros-args", "--params-file", str(CONFIG / "obdh.yaml"),
        "-p", f"key_file:={key}", *parameters,
    ])  # fmt: skip
    obdh.wait_for(lambda line: "obdh up" in line, 60)
    return obdh


def start_relay(processes: ProcessGroup, *parameters: str) -> ManagedProcess:
    """The relay with the lab's configuration (``name:=value`` overrides), once it is up."""
    arguments = [p for parameter in parameters for p in ("-p", parameter)]
    relay = processes.start("relay", [
        str(executable("racoon_relay", "relay")), "--ros-args", "--params-file", str(CONFIG / "relay.yaml"), *arguments,
    ])  # fmt: skip
    relay.wait_for(lambda line: "relay up" in line, 30)
    return relay


def wait_for_uplink(relay: ManagedProcess) -> None:
    """Until the relay sees the OBDH's telecommand subscriber (else it nacks telecommands: nobody to take them)."""
    relay.wait_for(lambda line: "route to space /obdh/telecommand: subscribed" in line, 30)


def dashboard_frames_recorded(dashboard: ManagedProcess) -> int:
    """The dashboard's own count at shutdown ("dashboard down: N telemetry frames recorded")."""
    line = dashboard.wait_for(lambda text: "dashboard down:" in text, 1)
    return int(line.split("dashboard down: ")[1].split()[0])
