"""The in-process mission runner: the lab's simulator, onboard computer and link model in one process, no DDS.

Each control period it does what the nodes do over DDS in lockstep (docs/architecture.md §5), in
their order, on racoon_obdh.closed_loop (which hands the OBDH its readings as its node builds them
and runs the dynamics' period on its command):

1. the scenario's script (racoon_bringup.scenario) sends what is due from the ground, signed, onto
   the uplink's link model (racoon_relay.link);
2. what the uplink delivered by now is verified as on board (HMAC, time tag, replay window:
   racoon_obdh.telecommands) and executed, then the OBDH steps (racoon_obdh.onboard) with the
   link's state;
3. the dynamics' period on its command (racoon_dynamics.core);
4. the AMM's transitions go back to the ground through the downlink's link model.

The run is kept as a ``RunRecord`` and summarised by the same code as a lab's bag
(racoon_bringup.summary), its success judged by the scenario's own checks. Deterministic for a
scenario (its seeds included) and a start time, but for ProxQP's last-bit roundoff (test_runner.py):
nothing here reads a clock but for the solve times. The lab's configuration files and ``--set``
overrides apply as they do to the nodes.
"""

from __future__ import annotations

import math
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from racoon_bringup import scenario as scenarios
from racoon_bringup.summary import RunRecord, ServicerSample, TargetSample, evaluate, summarise
from racoon_common.parameters import from_parameters, parse_windows, scalar_fields
from racoon_common.telecommand_auth import sign
from racoon_dynamics.core import DynamicsConfig, DynamicsCore, PeriodResult
from racoon_dynamics.simulator import Simulator
from racoon_obdh import amm
from racoon_obdh.closed_loop import ClosedLoop
from racoon_obdh.control.qp import qp_outcome
from racoon_obdh.onboard import Command, OnboardComputer, OnboardConfig, PeriodReport, Readings, safe_command
from racoon_obdh.telecommands import TelecommandVerifier
from racoon_relay.link import Link, LinkConfig

# Frame sizes for the link's bandwidth: a signed telecommand serialises to 84–118 bytes (start,
# set_parameter with one argument), plus its source and key id; a MissionStatus with its reason.
TELECOMMAND_BYTES = 128
STATUS_BYTES = 256
# The obdh node's telecommand checks (its own parameters, not OnboardConfig's) → TelecommandVerifier's fields.
VERIFIER_PARAMETERS = {"telecommand_max_age_s": "max_age_s", "telecommand_max_future_s": "max_future_s",
                       "replay_window": "replay_window"}  # fmt: skip
# A start sent at t executes on board in the first period after t + 0.27 s (the default link's delay) + 16 ms
# (its bytes at 64 kbit/s): 0.29 s later on the 10-ms grid.
START_TO_APPROACH_S = 0.29


class RunnerError(ValueError):
    """A scenario the runner cannot fly (it says which part), or bad inputs."""


@dataclass(frozen=True)
class RunnerConfig:
    """The three nodes' configurations, as the lab would give them (config/NODE.yaml + the scenario)."""

    dynamics: DynamicsConfig
    onboard: OnboardConfig
    link: LinkConfig
    verifier: dict[str, float | int] = field(default_factory=dict)  # the obdh node's telecommand checks

    @classmethod
    def from_scenario(cls, scenario: scenarios.Scenario) -> RunnerConfig:
        def values(node: str, names: set[str]) -> dict[str, Any]:
            merged = {**scenarios.flatten(scenarios.node_defaults(node)), **scenario.node_parameters(node)}
            return {name: value for name, value in merged.items() if name in names}  # the rest is the node's own

        dynamics = DynamicsConfig.from_mapping(values("dynamics", set(vars(DynamicsConfig()))))
        onboard = from_parameters(OnboardConfig, values("obdh", set(scalar_fields(OnboardConfig))), "obdh")
        relay = {**scenarios.flatten(scenarios.node_defaults("relay")), **scenario.node_parameters("relay")}
        outages = parse_windows(str(relay.get("outages", "")), "outages")
        link = from_parameters(LinkConfig(outages=outages), values("relay", set(scalar_fields(LinkConfig))), "relay")
        node = values("obdh", set(VERIFIER_PARAMETERS))  # its parameter names → TelecommandVerifier's fields
        verifier = {field_name: node[name] for name, field_name in VERIFIER_PARAMETERS.items() if name in node}
        return cls(dynamics, onboard, link, verifier)


@dataclass
class Uplinked:
    """A signed telecommand on its way up."""

    sequence: int
    time_tag_ns: int
    command: str
    arguments: list[str]
    tag: bytes


@dataclass
class RunResult:
    """A finished run: the summary (``summary.json``'s numbers and checks) and how it ended."""

    summary: dict[str, Any]
    checks: list[dict[str, Any]]
    failure: str | None  # why the run ended early (safe hold, max_sim_s, a refused telecommand), or None
    start_s: float | None  # when the script's start telecommand left the ground (None: never)
    wall_s: float

    @property
    def success(self) -> bool:
        return self.failure is None and all(check["ok"] for check in self.checks)


@dataclass
class Ground:
    """The operator's side: what it has seen of the AMM (through the downlink) and its script."""

    play: scenarios.Playback
    state: str = ""
    transitions: int = 0
    sequence: int = 0


class MissionRunner:
    """One run of a scenario, a control period at a time (``step``), or to its end (``run``).

    ``start_s``: when the script's ``start`` trigger fires on the ground (the lab fires it once every
    node is ready: t ≈ 0; None: never). ``config``: the nodes' configurations (default: the scenario's).
    ``loop`` (racoon_obdh.closed_loop) has the periods' results and the faults to inject."""

    def __init__(self, scenario: scenarios.Scenario, start_s: float | None = 0.0,
                 config: RunnerConfig | None = None) -> None:  # fmt: skip
        if scenario.joy:
            raise RunnerError(f"scenario {scenario.name}: the runner flies no Joy strokes; run it in the lab")
        if start_s is not None and not (math.isfinite(start_s) and start_s >= 0.0):
            raise RunnerError(f"start_s must be a finite time ≥ 0 or None, got {start_s!r}")
        self.scenario = scenario
        self.start_s = start_s
        self.config = config or RunnerConfig.from_scenario(scenario)
        self.core = DynamicsCore(self.config.dynamics)
        self.computer = OnboardComputer(self.core.servicer, self.core.target, self.config.onboard)
        self.loop = ClosedLoop(self.core, self._on_board, self._record_period)
        self.link = Link(self.config.link)
        self.key = secrets.token_bytes(32)  # per run: nothing outside this process signs for it
        self.verifier = TelecommandVerifier(self.key, **self.config.verifier)
        self.ground = Ground(scenarios.Playback(list(scenario.script), []))
        self.record = RunRecord()
        self.transitions_sent = 0
        self.link_down_since = math.inf
        self.failure: str | None = None
        self.report: PeriodReport | None = None  # the OBDH's report of the last period flown
        self.step_errors: list[str] = []  # steps that raised (the node logs them), each answered by the safe command
        self.wall_s = 0.0
        self.record.add_phase(self.computer.mission.state, 0.0, amm.STARTED)  # the node's first MissionStatus
        self._record_period(self.loop.result)

    @property
    def simulator(self) -> Simulator:
        return self.core.simulator

    @property
    def time(self) -> float:
        return self.core.simulator.time

    def in_state(self, state: str) -> Callable[[], bool]:
        return lambda: self.computer.mission.state == state

    def step(self) -> None:
        """One control period (the module docstring's 1–4)."""
        self.loop.step()

    def run_until(self, done: Callable[[], bool], limit_s: float) -> None:
        """Step until ``done()`` holds; TimeLimitError if it does not within ``limit_s`` simulated seconds."""
        self.loop.run_until(done, limit_s)

    def _on_board(self, t: float, readings: Readings) -> Command:
        """The ground's due telecommands, the uplink, the OBDH's step, the downlink (1, 2 and 4)."""
        self._send_due_steps(t)
        self._uplink(t)
        up = self.link.state.up(t)
        if up:
            self.link_down_since = math.inf
        elif math.isinf(self.link_down_since):
            self.link_down_since = t
        self.computer.set_link(up, 0.0 if up else t - self.link_down_since)
        try:
            command, report = self.computer.step(t, readings)
        except Exception as error:  # as the node: the safe command, and the mission goes on
            self.step_errors.append(f"control step failed at t={t:.2f} s: {error!r}")
            self._downlink(t)
            return safe_command(readings)
        self.report = report
        diagnostics = report.diagnostics
        self.record.add_controller(report.min_distance_m, report.min_singular_value,
                                   diagnostics.solve_time_ms if diagnostics else 0.0,
                                   qp_outcome(diagnostics.qp_status) if diagnostics else "not_used")  # fmt: skip
        self._downlink(t)
        return command

    def run(self, progress: Callable[[float, str], None] | None = None) -> RunResult:
        """Until the scenario ends (its ``until``, a failure state, ``max_sim_s``), then its summary."""
        started = time.perf_counter()
        while True:
            t, ground = self.time, self.ground
            ended, failure = scenarios.run_end(self.scenario, ground.play, t, ground.state, ground.transitions)
            self.failure = self.failure or failure
            if ended or self.failure:
                break
            self.step()
            if progress is not None:
                progress(t, self.computer.mission.state)
        self.wall_s += time.perf_counter() - started
        summary = summarise(self.record, self.scenario.name, self.core.servicer.torque_limit, self.wall_s)
        return RunResult(summary, evaluate(summary, self.scenario.success), self.failure, self.start_s, self.wall_s)

    # --- the ground and the link -------------------------------------------------------------------------------

    def _send_due_steps(self, t: float) -> None:
        ground = self.ground
        play = ground.play
        while play.steps and play.due(play.steps[0]["when"], ground.state, t, ground.transitions):
            if play.steps[0]["when"] == "start" and (self.start_s is None or t < self.start_s - 1e-9):
                return
            step = play.steps.pop(0)
            self.send(step["command"], [str(a) for a in step.get("arguments", [])], t)
            play.last_sent_at, play.transitions_at_send = t, ground.transitions

    def send(self, command: str, arguments: list[str], t: float) -> int:
        """A signed telecommand from the ground at simulated time ``t``, onto the uplink; its sequence."""
        self.ground.sequence += 1
        sequence, tag_ns = self.ground.sequence, round(t * 1e9)
        frame = Uplinked(sequence, tag_ns, command, arguments, sign(self.key, sequence, tag_ns, command, arguments))
        refusal = self.link.uplink.offer(frame, TELECOMMAND_BYTES, "telecommand", t)
        if refusal is not None:
            self.failure = self.failure or f"telecommand {sequence} {command!r} refused by the link: {refusal.reason}"
        return sequence

    def _uplink(self, t: float) -> None:
        delivered, refused = self.link.uplink.advance(t)
        for refusal in refused:
            frame = refusal.payload
            self.failure = self.failure or f"telecommand {frame.sequence} {frame.command!r} not delivered: " \
                                           f"{refusal.reason}"  # fmt: skip
        for frame in delivered:
            verdict = self.verifier.verify(frame.sequence, frame.time_tag_ns, frame.command, frame.arguments,
                                           frame.tag, t)  # fmt: skip
            decision = self.computer.telecommand(frame.command, verdict.arguments, t) if verdict.accepted else None
            if decision is None or not decision.accepted:
                reason = verdict.reason if decision is None else decision.reason
                self.failure = self.failure or f"a script telecommand failed: {frame.command!r}: {reason}"

    def _downlink(self, t: float) -> None:
        """The AMM's new transitions onto the downlink (status), and what the ground has received by now."""
        mission = self.computer.mission
        new = mission.transition_count - self.transitions_sent
        if new > 0:
            for number, transition in enumerate(list(mission.history)[-new:], start=self.transitions_sent + 1):
                # An AMM state's name is the summary's phase name (MissionStatus's phase and sub-state, dotted).
                self.record.add_phase(transition.target, transition.time, transition.reason, transition.event,
                                      tuple(transition.arguments))  # fmt: skip
                self.link.downlink.offer((number, transition.target), STATUS_BYTES, "status", t)
            self.transitions_sent = mission.transition_count
        delivered, _ = self.link.downlink.advance(t)
        for number, state in delivered:
            self.ground.state, self.ground.transitions = state, number
        self.record.link_delays.append(self.link.state.delay(t))

    # --- the record ---------------------------------------------------------------------------------------------

    def _record_period(self, result: PeriodResult) -> None:
        """What the dynamics node publishes of the truth each period (/servicer/state, /target/state,
        /servicer/collisions), as the summary reads it."""
        sim, stamp = self.core.simulator, round(result.time, 6)
        tool = sim.tool_pose()
        self.record.servicer[stamp] = ServicerSample(
            tool.translation.copy(), tool.rotation.copy(), np.array(sim.tool_twist_world()[:3]),
            np.array(sim.applied.joint_torque), sim.joint_velocity.copy(), bool(np.any(sim.applied.saturated)),
        )  # fmt: skip
        fixture = sim.capture_point_pose()
        self.record.target[stamp] = TargetSample(
            fixture.translation.copy(), fixture.rotation.copy(), np.array(sim.capture_point_twist_world()[:3]),
            np.array(sim.target_twist_world()[3:]),
        )  # fmt: skip
        self.record.min_distance = min(self.record.min_distance, result.collisions.min_distance)
        self.record.target_clearance = min(self.record.target_clearance, result.collisions.target_distance)
        self.record.contacts = self.core.contact_events
        self.record.deepest_contact = self.core.deepest_contact


def run_scenario(name_or_path: str, overrides: tuple[str, ...] = (), start_s: float = 0.0) -> RunResult:
    """A scenario file with ``--set`` overrides, run in process from ``start_s`` (the campaign's unit of work)."""
    return MissionRunner(scenarios.load(name_or_path, overrides), start_s).run()
