"""``./racoon lab [SCENARIO] [--set key=value …]``: the whole lab in one command (thesis Fig. 2.5/2.6).

Every node is its own process on its segment's domain, configured by ``config/NODE.yaml`` and the
scenario's overrides; each writes its log to ``RUN/logs/NODE.log``. The lab then:

1. waits until every node is up and every expected publisher/subscriber pair is matched, by node
   name, on both domains (the readiness check) — simulated time is held at zero meanwhile
   (the dynamics' ``hold_at_start``), so a scenario starts at t = 0 however slow discovery is;
2. releases time and plays the scenario's script as the operator: signed telecommands from the
   ground through the relay (``racoon_mcc.console``), and Joy strokes for tele-operation;
3. ends at the scenario's ``until``, a failure state (safe hold), a dead node, ``max_sim_s`` or
   ``timeout_s``; shuts every process down (SIGINT to its process group, SIGKILL after 10 s; the
   recorder last, so the bag holds the end); and
4. writes ``RUN/summary.json`` from the bag (``summary.py``), the phase-timeline figure, and a
   one-screen summary.

A dead node: a space node (dynamics, obdh) or the relay ends the run as a failure, reported with
its exit code and its log's last lines; the remaining nodes are stopped through their own safe
paths (the dynamics applies its safe command when the OBDH's commands stop; the OBDH holds when
the link goes). A dead dashboard or mcc is reported and the run goes on. SIGINT/SIGTERM of the
lab: the same shutdown, the summary marked interrupted; no process is left behind.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy

from racoon_bringup import scenario as scenarios
from racoon_bringup.hosts import Hosts, HostsUnavailableError, three_hosts
from racoon_bringup.space_agent import matched_pairs
from racoon_bringup.summary import evaluate, read_run, summarise
from racoon_common import qos
from racoon_common.conversions import seconds_of
from racoon_common.domains import segment_domain
from racoon_common.processes import cpu_seconds, stop_group
from racoon_common.readiness import reader_ready, writer_matched
from racoon_common.scheduling import SCHEDULED_ENVIRONMENT, SCHEDULING_VARIABLE, lab_scheduling
from racoon_common.telecommand_auth import write_key
from racoon_mcc.console import Console
from racoon_mcc.dashboard import recording_files
from racoon_mcc.messages import telecommand_msg
from racoon_mcc.verification import Outcome, Verification
from racoon_mcc.web_check import find_browser, free_port, scene_pixels, screenshot, viewer_url
from racoon_msgs.msg import MissionStatus, Telecommand, TelecommandAck

EXIT_SUCCESS, EXIT_FAILED, EXIT_BAD_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
CRITICAL = ("dynamics", "obdh", "relay", "recorder")
STOP_ORDER_LAST = "recorder"  # stopped last: the bag holds everything up to the end
# A critical node's death → the survivor whose safe reaction the lab waits for, and the log line that says it.
SAFE_REACTIONS = {"obdh": ("dynamics", "safe command"), "dynamics": ("obdh", "no sensor data")}
# Which segment's host each process runs on with --hosts netns. The recorder, like the relay, needs
# both domains, and the relay's host is the one that has both links.
HOSTS = {"recorder": "relay", "relay": "relay", "dashboard": "ground", "mcc": "ground", "dynamics": "space",
         "obdh": "space"}  # fmt: skip


def install_prefix() -> Path:
    """The colcon install folder this package runs from (``install/``)."""
    from ament_index_python.packages import get_package_prefix  # noqa: PLC0415

    return Path(get_package_prefix("racoon_bringup")).parent


def executable(package: str, name: str) -> str:
    return str(install_prefix() / package / "lib" / package / name)


@dataclass
class LabProcess:
    name: str
    command: list[str]
    log: Path
    critical: bool
    host: str  # the segment's host it runs on: ground, relay or space (racoon_bringup.hosts)
    environment: dict[str, str] = field(default_factory=dict)  # its own variables (its scheduling)
    popen: subprocess.Popen | None = None
    reported: bool = False

    def start(self, env: dict[str, str]) -> None:
        self.log.parent.mkdir(parents=True, exist_ok=True)
        handle = self.log.open("w")
        # Its own process group: SIGINT reaches the node and anything it spawned (the rerun viewer).
        self.popen = subprocess.Popen(self.command, stdout=handle, stderr=subprocess.STDOUT,
                                      env={**env, **self.environment}, start_new_session=True)  # fmt: skip
        handle.close()

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def tail(self, lines: int = 8) -> str:
        return "\n".join(self.text().splitlines()[-lines:])

    def cpu_seconds(self) -> float | None:
        """User + system CPU time so far, None once the process is gone."""
        return None if self.popen is None else cpu_seconds(self.popen.pid)

    def stop(self, timeout_s: float = 10.0) -> None:
        if self.popen is not None:
            stop_group(self.popen, timeout_s)


@dataclass
class Expectation:
    """On ``segment``'s domain, ``topic`` must have ``publisher`` and ``subscriber`` (node names) matched."""

    segment: str
    topic: str
    publisher: str
    subscriber: str


class SpaceAgent:
    """racoon_bringup.space_agent on the space host: which of the space segment's expected pairs are
    matched, and the release of simulated time (the lab's own participants are on the ground side)."""

    def __init__(self, expectations: list[Expectation], env: dict[str, str], log: Path,
                 hosts: Hosts | None = None) -> None:  # fmt: skip
        self.expectations = expectations
        command = [executable("racoon_bringup", "space_agent"), "--expect",
                   json.dumps([[e.topic, e.publisher, e.subscriber] for e in expectations])]  # fmt: skip
        if hosts is not None:
            command, env = hosts.command("space", command), {**env, **hosts.environment("space")}
        log.parent.mkdir(parents=True, exist_ok=True)
        with log.open("w") as errors:
            self.popen = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=errors,
                                          text=True, env=env, start_new_session=True)  # fmt: skip
        self.matched: set[int] = set()
        self.replies: queue.Queue[dict[str, Any]] = queue.Queue()
        threading.Thread(target=self._read, name="space-agent", daemon=True).start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            try:
                event = json.loads(line)
            except ValueError:
                continue
            if event.get("event") == "matched":
                self.matched = set(event["pairs"])
            elif event.get("event") in ("released", "error"):
                self.replies.put(event)

    def is_matched(self, expectation: Expectation) -> bool:
        return self.expectations.index(expectation) in self.matched

    def release(self, timeout_s: float = 15.0) -> str:
        assert self.popen.stdin is not None
        self.popen.stdin.write("release\n")
        self.popen.stdin.flush()
        try:
            reply = self.replies.get(timeout=timeout_s)
        except queue.Empty:
            raise RuntimeError("the space agent did not answer the release of time") from None
        if reply["event"] == "error":
            raise RuntimeError(reply["message"])
        return str(reply["message"])

    def stop(self) -> None:
        with contextlib.suppress(OSError):
            if self.popen.stdin is not None:
                self.popen.stdin.close()  # its end of input: the agent ends by itself
        try:
            self.popen.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            stop_group(self.popen, 5.0)


UPLINK_HOPS = (("relay", "/mcc/telecommand"), ("obdh", "/obdh/telecommand"))  # a telecommand's readers, in order


def unready_readers(logs: dict[str, str], ground_writers: int) -> list[str]:
    """The telecommand readers of the uplink's two hops (``UPLINK_HOPS``: each process's log) not yet matched, at
    the DDS level, with every writer: on the ground at least ``ground_writers`` (the lab's own among them), in space
    the relay. A reliable, volatile reader drops what was written before it matched (racoon_common.readiness), and
    a start sent again a second later starts the mission a second later in the tumble."""
    needed = (ground_writers, 1)
    return [f"{name}'s reader of {topic}" for (name, topic), writers in zip(UPLINK_HOPS, needed, strict=True)
            if not reader_ready(logs.get(name, ""), topic, writers)]  # fmt: skip


@dataclass
class Operator:
    """The lab's own view and voice on the ground domain (an rclpy context spun in a thread), and its
    hands on the space segment through the space agent."""

    key: Path
    agent: SpaceAgent | None = None  # started with the nodes
    state: str = ""
    clock: float | None = None
    verification: Verification = field(default_factory=Verification)
    outcomes: list[Outcome] = field(default_factory=list)  # each telecommand's end: answered, or given up
    transitions: list[dict[str, Any]] = field(default_factory=list)

    def open(self, hosts: Hosts | None = None) -> None:
        if hosts is None:
            self._join()
        else:  # the participant on the ground host: a thread moved there creates it
            saved = dict(os.environ)
            os.environ.update(hosts.environment("ground"))
            joiner = threading.Thread(target=self._join, args=(hosts,), name="join-ground")
            joiner.start()
            joiner.join()
            os.environ.clear()
            os.environ.update(saved)
            if not hasattr(self, "node"):
                raise RuntimeError("the lab could not join the ground host's DDS domain")
        ground = self.node
        self.console = Console(self.key, source="lab")
        self.telecommands = ground.create_publisher(Telecommand, "/mcc/telecommand", qos.telecommand())
        self.joy = ground.create_publisher(Joy, "/joy", 10)
        ground.create_subscription(Clock, "/clock", self._on_clock, qos.clock())
        ground.create_subscription(MissionStatus, "/mcc/mission_status", self._on_status, qos.status())
        ground.create_subscription(TelecommandAck, "/mcc/telecommand_ack", self._on_ack, qos.telecommand())
        self.lock = threading.Lock()
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(ground)
        threading.Thread(target=self.executor.spin, name="lab-ground", daemon=True).start()

    def _join(self, hosts: Hosts | None = None) -> None:
        if hosts is not None:
            hosts.enter("ground")
        self.context = Context()
        rclpy.init(context=self.context, domain_id=segment_domain("ground"))
        self.node = Node("lab_ground", context=self.context)

    def close(self) -> None:
        if hasattr(self, "executor"):
            self.executor.shutdown()
            self.node.destroy_node()
        if hasattr(self, "context"):
            rclpy.try_shutdown(context=self.context)
        if self.agent is not None:
            self.agent.stop()

    def _on_clock(self, msg: Clock) -> None:
        self.clock = seconds_of(msg.clock)

    def _on_status(self, msg: MissionStatus) -> None:
        with self.lock:
            if any(t["count"] == msg.transition_count for t in self.transitions):
                return  # the transient-local copy of one already seen
            self.state = ".".join(filter(None, (msg.phase, msg.sub_state)))
            self.transitions.append({"count": msg.transition_count, "state": self.state, "t": seconds_of(
                msg.header.stamp), "reason": msg.reason})  # fmt: skip

    def _on_ack(self, msg: TelecommandAck) -> None:
        with self.lock:
            outcome = self.verification.answer(msg.sequence, msg.command, msg.status, msg.reason, msg.origin,
                                               self.clock or 0.0)  # fmt: skip
            if outcome is not None:
                self.outcomes.append(outcome)

    def matched(self, expectation: Expectation) -> bool:
        if expectation.segment == "space":
            return self.agent is not None and self.agent.is_matched(expectation)
        return bool(matched_pairs(self.node, [(expectation.topic, expectation.publisher, expectation.subscriber)]))

    def writers_matched(self) -> bool:
        """Whether the lab's own writers are matched, at the DDS level, with every subscriber the graph shows.

        The graph (node names, above) is learnt before the endpoints match: a telecommand published
        in between is lost on a volatile topic — a CI run saw the start vanish that way. A writer's
        matched count is the endpoints' own handshake.
        """
        return all(writer_matched(self.node, publisher, minimum=0) for publisher in (self.telecommands, self.joy))

    def release_time(self) -> str:
        if self.agent is None:
            raise RuntimeError("no space agent: time cannot be released")
        return self.agent.release()

    def send(self, command: str, arguments: list[str]) -> int:
        now = self.clock or 0.0
        signed = self.console.telecommand(command, arguments, now)
        with self.lock:
            self.verification.sent(signed, now)
        self.telecommands.publish(telecommand_msg(self.console, signed))
        return signed.sequence

    def retransmit(self) -> list[str]:
        """Send again what is unanswered (racoon_mcc.verification); a line for each, saying why."""
        verification = self.verification
        with self.lock:
            again, given_up = verification.due(self.clock or 0.0)
            self.outcomes.extend(given_up)
            lines = [verification.resent(signed) for signed in again]
        for signed in again:
            self.telecommands.publish(telecommand_msg(self.console, signed))
        return lines

    def telecommand_log(self) -> list[dict[str, Any]]:
        """Every telecommand the lab sent: how it ended, or that its answer was still awaited."""
        with self.lock:
            entries = [o.as_dict() for o in self.outcomes] + [p.as_dict() for p in self.verification.pending.values()]
        return sorted(entries, key=lambda entry: entry["sequence"])

    def outcome(self, sequence: int) -> Outcome | None:
        with self.lock:
            return next((o for o in self.outcomes if o.sequence == sequence), None)

    def stick(self, axes: Sequence[float]) -> None:
        self.joy.publish(Joy(axes=[float(a) for a in axes], buttons=[0, 0]))


class Lab:
    def __init__(self, scenario: scenarios.Scenario, run: Path, viewer: str = "none", quiet: bool = False,
                 screenshot: bool = False, hosts: Hosts | None = None) -> None:  # fmt: skip
        self.scenario = scenario
        self.hosts = hosts  # None: every process on this host; else each on its segment's network namespace
        self.run = run
        self.screenshot = screenshot and scenario.dashboard
        self.viewer = "serve" if self.screenshot else viewer
        self.ports = (free_port(), free_port()) if self.viewer == "serve" else (9876, 9090)
        self.screenshot_result: dict[str, Any] = {}
        self.quiet = quiet
        self.processes: list[LabProcess] = []
        self.stop_requested: str | None = None
        self.failure: str | None = None
        self.events: list[str] = []
        self.cpu_percent: dict[str, float] = {}
        self.manual_sequence: int | None = None  # the set_mode telecommand the Joy strokes wait for
        self.outcomes_seen = 0  # the operator's telecommand outcomes reported so far
        self.log_marks: dict[str, int] = {}  # each process's log length when a critical one died

    # --- processes -----------------------------------------------------------------------------------------
    def _plan(self, key: Path) -> list[LabProcess]:
        config = scenarios.config_file("dynamics").parent

        def overrides(node: str) -> list[str]:
            return [a for n, v in self.scenario.node_parameters(node).items() for a in ("-p", f"{n}:={json.dumps(v)}")]

        scheduled = lab_scheduling(self.scenario.scheduling, tuple(sorted(os.sched_getaffinity(0))))

        def process(name: str, package: str, ros_args: list[str], critical: bool, program: str = "") -> LabProcess:
            command = [executable(package, program or name), "--ros-args", *ros_args]
            host = HOSTS[name]
            if self.hosts is not None:
                command = self.hosts.command(host, command)
            environment = (
                {SCHEDULING_VARIABLE: str(scheduled[name]), **SCHEDULED_ENVIRONMENT} if name in scheduled else {}
            )
            return LabProcess(name, command, self.run / "logs" / f"{name}.log", critical, host, environment)

        def params_file(node: str) -> list[str]:
            return ["--params-file", str(config / f"{node}.yaml"), *overrides(node)]

        plan = []
        if self.scenario.record:
            plan.append(process("recorder", "racoon_bringup", ["-p", f"bag_path:={self.run / 'bag'}"], True, "record"))
        plan.append(process("relay", "racoon_relay", params_file("relay"), True))
        if self.scenario.dashboard:
            rrd = ["-p", f"viewer:={self.viewer}", "-p", f"rrd_path:={self.run / 'dashboard.rrd'}",
                   "-p", f"grpc_port:={self.ports[0]}", "-p", f"web_port:={self.ports[1]}"]  # fmt: skip
            plan.append(process("dashboard", "racoon_mcc", [*rrd, *overrides("dashboard")], False))
        if self.scenario.joy:
            plan.append(process("mcc", "racoon_mcc", ["-p", f"key_file:={key}"], False))
        plan.append(
            process("dynamics", "racoon_dynamics", [*params_file("dynamics"), "-p", "hold_at_start:=true"], True)
        )
        plan.append(process("obdh", "racoon_obdh", [*params_file("obdh"), "-p", f"key_file:={key}"], True))
        return plan

    def expectations(self) -> list[Expectation]:
        wanted = [
            Expectation("space", "/servicer/joint_command", "obdh", "dynamics"),
            Expectation("space", "/sensors/joint_encoders", "dynamics", "obdh"),
            Expectation("space", "/clock", "dynamics", "relay"),
            Expectation("space", "/obdh/telecommand", "relay", "obdh"),
            Expectation("space", "/obdh/telemetry", "obdh", "relay"),
            Expectation("ground", "/mcc/telecommand", "lab_ground", "relay_ground"),
            Expectation("ground", "/mcc/mission_status", "relay_ground", "lab_ground"),
            Expectation("ground", "/mcc/telecommand_ack", "relay_ground", "lab_ground"),
        ]
        if self.scenario.record:
            wanted += [Expectation("space", "/servicer/state", "dynamics", "recorder"),
                       Expectation("space", "/obdh/mission_status", "obdh", "recorder"),
                       Expectation("ground", "/mcc/telemetry", "relay_ground", "recorder_ground")]  # fmt: skip
        if self.scenario.dashboard:
            wanted.append(Expectation("ground", "/mcc/telemetry", "relay_ground", "dashboard"))
        if self.scenario.joy:
            wanted.append(Expectation("ground", "/joy", "lab_ground", "mcc"))
        return wanted

    def say(self, text: str) -> None:
        self.events.append(text)
        if not self.quiet:
            print(f"[lab] {text}", flush=True)

    def check_processes(self) -> None:
        for process in self.processes:
            if process.popen is not None and not process.alive() and not process.reported:
                process.reported = True
                code = process.popen.returncode
                self.say(f"{process.name} exited with code {code}; its log ends:\n{process.tail()}")
                if process.critical and self.failure is None:
                    self.failure = f"{process.name} died (exit code {code})"
                    # Where each survivor's log stood at the death: its safe reaction is what follows.
                    self.log_marks = {p.name: len(p.text()) for p in self.processes}

    # --- the run -----------------------------------------------------------------------------------------
    def execute(self) -> dict[str, Any]:
        self.run.mkdir(parents=True, exist_ok=True)
        key = self.run / "telecommand.key"
        write_key(key)
        (self.run / "scenario.json").write_text(json.dumps(self.scenario.source, indent=2) + "\n")
        # (The scheduling is each process's own, from the scenario: never one the lab was started with.)
        env = {**{k: v for k, v in os.environ.items() if k != SCHEDULING_VARIABLE}, "PYTHONUNBUFFERED": "1"}
        operator = Operator(key)
        wall_start = time.monotonic()
        released_at: float | None = None
        try:
            self.processes = self._plan(key)
            for process in self.processes:
                process.start(env if self.hosts is None else {**env, **self.hosts.environment(process.host)})
            space = [e for e in self.expectations() if e.segment == "space"]
            operator.agent = SpaceAgent(space, env, self.run / "logs" / "space_agent.log", self.hosts)
            pids = {p.name: p.popen.pid for p in self.processes} | {"space_agent": operator.agent.popen.pid}
            written = self.run / "pids.json.part"  # (renamed whole: a reader never sees half of it)
            written.write_text(json.dumps(pids) + "\n")
            written.replace(self.run / "pids.json")
            self.say(f"started {', '.join(p.name for p in self.processes)} (logs in {self.run / 'logs'})")
            operator.open(self.hosts)
            self._wait_ready(operator)
            self.say(operator.release_time())
            released_at = time.monotonic()
            cpu_at_release = {p.name: p.cpu_seconds() for p in self.processes}
            browser = threading.Thread(target=self._take_screenshot, daemon=True) if self.screenshot else None
            if browser is not None:
                browser.start()
            self._play(operator)
            if self.failure and "died" in self.failure:
                self._await_safe_states()
            if browser is not None:
                self.say("waiting for the browser's screenshot of the web viewer")
                browser.join(timeout=120.0)
        except RuntimeError as error:
            self.failure = self.failure or str(error)
            self.say(f"the lab could not run: {self.failure}")
        finally:
            wall = time.monotonic() - (released_at or wall_start)
            if released_at is not None:  # each node's share of a core over the run, before they stop
                for process in self.processes:
                    now, then = process.cpu_seconds(), cpu_at_release.get(process.name)
                    if now is not None and then is not None and wall > 0:
                        self.cpu_percent[process.name] = round(100.0 * (now - then) / wall, 1)
            self._shutdown()
            operator.close()
        return self._summarise(operator, wall)

    def _await_safe_states(self, grace_s: float = 15.0, settle_s: float = 2.0) -> None:
        """After a node died: wait (wall time, at most ``grace_s``) until the survivors log their safe
        reactions (``SAFE_REACTIONS``), then ``settle_s`` for the recorder to write them; say which did.
        A fixed wait was too short on a loaded machine: in lockstep each period without a command
        costs the dynamics a lockstep timeout, and the recorder lags behind."""
        dead = {p.name for p in self.processes if p.popen is not None and not p.alive()}
        wanted = {survivor: line for name, (survivor, line) in SAFE_REACTIONS.items()
                  if name in dead and survivor not in dead}  # fmt: skip
        self.say(f"waiting for the remaining nodes' safe states (at most {grace_s:.0f} s)")
        deadline = time.monotonic() + grace_s
        found: dict[str, str] = {}
        while time.monotonic() < deadline and len(found) < len(wanted):
            for survivor, line in wanted.items():
                after = self._process(survivor).text()[self.log_marks.get(survivor, 0) :]
                lines = [text for text in after.splitlines() if line in text]
                if lines:
                    found[survivor] = lines[-1].split("]: ", 1)[-1]
            time.sleep(0.1)
        for survivor, line in wanted.items():
            self.say(f"{survivor}: {found.get(survivor, f'no {line!r} within {grace_s:.0f} s')}")
        time.sleep(settle_s)

    def _take_screenshot(self) -> None:
        """The served web viewer in headless Chromium, as a remote operator sees it (racoon_mcc.web_check)."""
        out = self.run / "dashboard.png"
        grpc_url = f"rerun+http://127.0.0.1:{self.ports[0]}/proxy"
        try:
            screenshot(find_browser(), viewer_url(self.ports[1], grpc_url), out, wait_s=30.0)
        except RuntimeError as error:
            self.screenshot_result = {"screenshot": None, "error": str(error)}
            self.say(f"no screenshot: {error}")
            return
        pixels = scene_pixels(out)
        self.screenshot_result = {"screenshot": str(out), "scene_pixels": pixels}
        self.say(f"screenshot of the web viewer: {out} (scene pixels {pixels})")

    def _wait_ready(self, operator: Operator) -> None:
        deadline = time.monotonic() + 90.0
        ups = {p.name: f"{p.name} up" for p in self.processes}
        pending = list(self.expectations())
        while time.monotonic() < deadline:
            self.check_processes()
            if self.failure or self.stop_requested:
                raise RuntimeError(self.failure or self.stop_requested)
            waiting = [name for name, line in ups.items() if line not in self._process(name).text()]
            pending = [e for e in pending if not operator.matched(e)]
            readers = self._unready_readers(operator)
            if not waiting and not pending and not readers and operator.writers_matched():
                self.say(f"ready: {len(ups)} nodes up, {len(self.expectations())} publisher/subscriber pairs matched")
                return
            time.sleep(0.1)
        missing = [f"{e.segment} {e.topic} {e.publisher}→{e.subscriber}" for e in pending] + readers
        if not operator.writers_matched():
            missing.append("the lab's own telecommand/Joy writers not matched with every subscriber")
        raise RuntimeError(f"not ready after 90 s: nodes not up {waiting}, unmatched {missing}")

    def _unready_readers(self, operator: Operator) -> list[str]:
        ground_writers = len(operator.node.get_publishers_info_by_topic(UPLINK_HOPS[0][1]))
        return unready_readers({name: self._process(name).text() for name, _ in UPLINK_HOPS}, ground_writers)

    def _process(self, name: str) -> LabProcess:
        return next(p for p in self.processes if p.name == name)

    def _play(self, operator: Operator) -> None:
        """Run the scenario's script until it ends (its ``until``) or fails; ``self.failure`` says why."""
        play = scenarios.Playback(list(self.scenario.script), list(self.scenario.joy))
        started = time.monotonic()
        last_progress = started  # the first line after a period: a rate over nothing means nothing
        while True:
            self.check_processes()
            t = operator.clock or 0.0
            with operator.lock:  # the OBDH's count of transitions: 0 in the state it starts in
                state = operator.state
                transitions = max((entry["count"] for entry in operator.transitions), default=0)
            if self._finished(play, t, state, transitions, time.monotonic() - started):
                return
            self._send_due_steps(operator, play, t, state, transitions)
            self._verify(operator, t)
            waiting_for_manual = play.strokes and play.joy_origin is None and self.manual_sequence is not None
            if waiting_for_manual and not self._manual_mode_acknowledged(operator, play, t):
                return
            if play.strokes and play.joy_origin is not None:
                play.joy_done_at = self._joy(operator, play.strokes, play.joy_origin, t, play.joy_done_at)
            if time.monotonic() - last_progress >= (1.0 if sys.stdout.isatty() else 5.0) and not self.quiet:
                self._progress(t, state, time.monotonic() - started)
                last_progress = time.monotonic()
            time.sleep(0.01)

    def _finished(self, play: scenarios.Playback, t: float, state: str, transitions: int, wall_s: float) -> bool:
        scenario = self.scenario
        if self.failure or self.stop_requested:
            return True
        if wall_s > scenario.timeout_s:
            self.failure = f"timeout: {scenario.timeout_s:.0f} wall seconds"
            return True
        ended, failure = scenarios.run_end(scenario, play, t, state, transitions)
        self.failure = self.failure or failure
        return ended

    def _send_due_steps(
        self, operator: Operator, play: scenarios.Playback, t: float, state: str, transitions: int
    ) -> None:
        while play.steps and play.due(play.steps[0]["when"], state, t, transitions):
            step = play.steps.pop(0)
            arguments = [str(a) for a in step.get("arguments", [])]
            sequence = operator.send(step["command"], arguments)
            play.last_sent_at, play.transitions_at_send = t, transitions
            self.say(f"t={t:.2f} s: telecommand {sequence} {step['command']} {' '.join(arguments)}")
            if step["command"] == "set_mode" and play.strokes:
                self.manual_sequence = sequence  # the strokes start once this is acknowledged

    def _verify(self, operator: Operator, t: float) -> None:
        """Send again what went unanswered; a script telecommand refused or never answered fails the run."""
        for line in operator.retransmit():
            self.say(f"t={t:.2f} s: {line}")
        with operator.lock:
            new = operator.outcomes[self.outcomes_seen :]
            self.outcomes_seen = len(operator.outcomes)
        for outcome in new:
            self.say(f"t={t:.2f} s: {outcome.text}")
            if not (outcome.accepted or outcome.replay_of_lost_answer) and self.failure is None:
                self.failure = f"a script telecommand failed: {outcome.text}"

    def _manual_mode_acknowledged(self, operator: Operator, play: scenarios.Playback, t: float) -> bool:
        """Start the Joy strokes' clock at the manual-mode ack; False (a failure) if it was refused."""
        outcome = operator.outcome(self.manual_sequence) if self.manual_sequence is not None else None
        if outcome is None:
            return True
        if not (outcome.accepted or outcome.replay_of_lost_answer):
            self.failure = f"manual mode refused: {outcome.text}"
            return False
        play.joy_origin = t
        return True

    def _progress(self, t: float, state: str, wall_s: float) -> None:
        line = f"t={t:6.2f} s  {state or '—':42s} real-time factor {t / max(wall_s, 1e-9):4.2f}"
        tty = sys.stdout.isatty()
        print(f"\r[lab] {line}" if tty else f"[lab] {line}", end="" if tty else "\n", flush=True)

    def _joy(
        self, operator: Operator, strokes: list[dict], origin: float, t: float, done: float | None
    ) -> float | None:
        """Publish the stroke in progress; the simulated time the last one ended, once it has."""
        for stroke in strokes:
            start = origin + float(stroke["at"])
            release = start + float(stroke["for"])
            spring = release + (0.5 if stroke.get("then", "zero") == "zero" else 0.0)
            if start <= t < release:
                operator.stick(stroke["axes"])
                return None
            if release <= t < spring:
                operator.stick([0.0] * len(stroke["axes"]))
                return None
        last = max(origin + float(s["at"]) + float(s["for"]) for s in strokes)
        return last if t >= last else None

    def _shutdown(self) -> None:
        order = [p for p in reversed(self.processes) if p.name != STOP_ORDER_LAST]
        order += [p for p in self.processes if p.name == STOP_ORDER_LAST]
        for process in order:
            process.stop()

    # --- the summary ---------------------------------------------------------------------------------------
    def _summarise(self, operator: Operator, wall_s: float) -> dict[str, Any]:
        from racoon_dynamics.models import load_servicer  # noqa: PLC0415

        bag = self.run / "bag"
        if bag.exists():
            summary = summarise(read_run(bag), self.scenario.name, load_servicer().torque_limit, wall_s)
        else:
            summary = {"scenario": self.scenario.name, "phases": operator.transitions, "final_state": operator.state}
        checks = evaluate(summary, self.scenario.success) if bag.exists() else []
        summary.update({
            "success": self.failure is None and self.stop_requested is None and all(c["ok"] for c in checks),
            "checks": checks, "failure": self.failure, "interrupted": self.stop_requested,
            "telecommands": operator.telecommand_log(), "wall_s": wall_s, "cpu_percent": self.cpu_percent,
            "bag": str(bag) if bag.exists() else None,
            "rrd": str(self.run / "dashboard.rrd") if (self.run / "dashboard.rrd").exists() else None,
            "rrd_files": [str(f) for f in recording_files(self.run / "dashboard.rrd")]
            if (self.run / "dashboard.rrd").exists() else [],
            "logs": str(self.run / "logs"),
            "hosts": None if self.hosts is None else {p.name: self.hosts.names[p.host] for p in self.processes},
            **self.screenshot_result,
        })  # fmt: skip
        if summary.get("phases"):
            summary["timeline_png"] = str(self._timeline(summary))
        (self.run / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
        return summary

    def _timeline(self, summary: dict[str, Any]) -> Path:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415

        phases = summary["phases"]
        end = summary.get("simulated_s") or max(p["start"] for p in phases)
        figure, axis = plt.subplots(figsize=(10, 2.8))
        colours = plt.get_cmap("tab10")
        for index, phase in enumerate(phases):
            stop = phase["end"] if phase["end"] is not None else end
            axis.barh(0, max(stop - phase["start"], end / 400), left=phase["start"], color=colours(index % 10))
            axis.text(phase["start"], 0.45 + 0.22 * (index % 2), phase["name"].replace("robotic_operations.", ""),
                      fontsize=8, rotation=0)  # fmt: skip
        capture = summary.get("capture")
        if capture:
            axis.axvline(capture["time_s"], color="k", linestyle="--")
            axis.text(capture["time_s"], -0.6, f" grasp: {capture['position_error_m'] * 1000:.1f} mm, "
                      f"{capture['orientation_error_deg']:.2f}°", fontsize=8)  # fmt: skip
        axis.set_ylim(-0.8, 1.0)
        axis.set_yticks([])
        axis.set_xlabel("simulated time [s]")
        axis.set_title(
            f"RACOON lab — {summary['scenario']}: AMM phases ({'success' if summary.get('success') else 'FAILED'})"
        )
        figure.tight_layout()
        path = self.run / "phases.png"
        figure.savefig(path, dpi=120)
        plt.close(figure)
        return path


def print_summary(summary: dict[str, Any]) -> None:
    ok = summary["success"]
    print(f"\n{'=' * 78}\nRACOON lab — scenario {summary['scenario']}: {'SUCCESS' if ok else 'FAILED'}"
          + (f" ({summary['failure']})" if summary.get("failure") else ""))  # fmt: skip
    for phase in summary.get("phases", []):
        end = phase.get("end")
        print(f"  {phase.get('start', phase.get('t', 0)):6.2f} – {'' if end is None else f'{end:6.2f}':>6s} s  "
              f"{phase.get('name', phase.get('state', '')):40s} {phase.get('reason', '')[:40]}")  # fmt: skip
    teleop = summary.get("teleop")
    if teleop:
        print(f"  manual from {teleop['manual_from_s']:.2f} s: tool moved {teleop['tool_travel_m'] * 1000:.1f} mm, "
              f"final speed {teleop['final_tool_speed_mps'] * 1000:.2f} mm/s")  # fmt: skip
    capture = summary.get("capture")
    if capture:
        print(
            f"  capture at {capture['time_s']:.2f} s: {capture['position_error_m'] * 1000:.2f} mm, "
            f"{capture['orientation_error_deg']:.2f}°, {capture['relative_speed_mps'] * 1000:.2f} mm/s"
        )
    if summary.get("stabilisation"):
        print(f"  final target rate {summary['stabilisation']['final_target_rate_deg_s']:.4f} °/s")
    for manoeuvre in summary.get("manoeuvres") or []:
        outcome = "done" if manoeuvre["done"] else "NOT done"
        print(f"  manoeuvre {manoeuvre['path']:6s} from {manoeuvre['start']:.2f} s: {outcome} — "
              f"{manoeuvre['reason'].split(': ', 1)[-1][:50]}")  # fmt: skip
    for telecommand in summary.get("telecommands") or []:
        repeats = telecommand["transmissions"] - 1
        print(f"  {telecommand['text'][:70]}" + (f" [sent {repeats} more time(s)]" if repeats else ""))
    quantities = (("min_distance_m", "mm", 1000), ("planner_min_distance_m", "mm", 1000), ("min_sigma", "", 1),
                  ("max_torque_ratio", "", 1))  # fmt: skip
    for name, unit, scale in quantities:
        if summary.get(name) is not None:
            print(f"  {name:22s} {summary[name] * scale:.3f} {unit}")
    solve = summary.get("nmpc_solve_ms") or {}
    if solve.get("median") is not None:
        print(f"  NMPC step              median {solve['median']:.2f} ms, p99 {solve['p99']:.2f} ms")
    misses, latency = summary.get("deadline_misses"), summary.get("command_latency_ms") or {}
    if misses is not None:
        print(f"  deadline misses        {misses['count']} of {misses['periods']} periods "
              f"({100 * misses['fraction']:.2f} %)")  # fmt: skip
    if latency.get("median") is not None:
        print(f"  command latency        median {latency['median']:.2f} ms, p99 {latency['p99']:.2f} ms")
    if summary.get("real_time_factor"):
        print(
            f"  real-time factor       {summary['real_time_factor']:.2f} (simulated {summary['simulated_s']:.1f} s "
            f"in {summary['wall_s']:.1f} s wall)"
        )
    if summary.get("cpu_percent"):
        shares = ", ".join(f"{name} {share:.0f} %" for name, share in summary["cpu_percent"].items())
        print(f"  CPU                    {sum(summary['cpu_percent'].values()) / 100:.2f} cores ({shares})")
    for check in summary.get("checks", []):
        print(f"  [{'ok' if check['ok'] else 'FAIL'}] {check['check']}: {check['value']} (wanted {check['wanted']})")
    for label in ("bag", "rrd", "timeline_png", "screenshot", "logs"):
        if summary.get(label):
            print(f"  {label:13s} {summary[label]}")
    if summary.get("rrd"):
        print(f"  open it:      .venv/bin/rerun {summary['rrd']}")
    if summary.get("bag"):
        print(f"  replay it:    ./racoon replay {summary['bag']}   (the dashboard: ./racoon exec racoon_mcc dashboard)")
    print("=" * 78)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="./racoon lab", description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default="capture", help=f"a name ({', '.join(scenarios.available())}) "
                   "or a YAML file")  # fmt: skip
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario entry or node parameter by dotted path (repeatable)",
    )
    p.add_argument("--out", type=Path, default=None, help="the run folder (default runs/<timestamp>-<scenario>)")
    p.add_argument(
        "--viewer",
        choices=("none", "serve", "spawn"),
        default="none",
        help="the dashboard's live viewer; the .rrd is saved in any case",
    )
    p.add_argument(
        "--screenshot",
        action="store_true",
        help="serve the web viewer and keep a headless-Chromium screenshot of it (RUN/dashboard.png)",
    )
    p.add_argument(
        "--hosts",
        choices=("one", "netns"),
        default="one",
        help="one: every node on this host; netns: ground, relay and space as three network namespaces "
        "joined only through the relay's host (needs root; racoon_bringup.hosts)",
    )
    p.add_argument("--quiet", action="store_true")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        scenario = scenarios.load(args.scenario, args.overrides)
    except scenarios.ScenarioError as error:
        print(f"lab: {error}", file=sys.stderr)
        return EXIT_BAD_USAGE
    run = args.out or Path.cwd() / "runs" / f"{datetime.now().strftime('%Y%m%d-%H%M%S')}-{scenario.name}"
    if run.exists() and any(run.iterdir()):
        print(f"lab: the run folder {run} is not empty", file=sys.stderr)
        return EXIT_BAD_USAGE
    if args.hosts == "netns" and (args.screenshot or args.viewer != "none"):
        print("lab: with --hosts netns the viewer would live on the ground host, out of this host's reach; "
              "open the .rrd afterwards", file=sys.stderr)  # fmt: skip
        return EXIT_BAD_USAGE
    with ExitStack() as stack:
        try:
            hosts = stack.enter_context(three_hosts()) if args.hosts == "netns" else None
        except HostsUnavailableError as error:
            print(f"lab: --hosts netns: {error}", file=sys.stderr)
            return EXIT_BAD_USAGE
        lab = Lab(scenario, run, args.viewer, args.quiet, args.screenshot, hosts)

        def stop(signum: int, _frame: object) -> None:
            lab.stop_requested = f"stopped by {signal.Signals(signum).name}"

        signal.signal(signal.SIGINT, stop)
        signal.signal(signal.SIGTERM, stop)
        where = "" if hosts is None else f"; hosts {', '.join(hosts.names.values())}"
        lab.say(f"scenario {scenario.name}: {scenario.description}; {scenario.pacing} pacing; run folder {run}{where}")
        summary = lab.execute()
    print_summary(summary)
    if lab.stop_requested:
        return EXIT_INTERRUPTED
    return EXIT_SUCCESS if summary["success"] else EXIT_FAILED
