"""A run's summary, computed from its bag alone (no rclpy): what happened, how well, and was it a success.

Truth comes from the simulator's own topics in the bag (``/space/servicer/state``,
``/space/target/state``, ``/space/servicer/collisions``); the OBDH's view from
``/space/obdh/mission_status`` and ``/space/obdh/controller_status`` (its ``min_distance`` is the
planner's, keep-out volumes included: the simulator knows only the target); the link as the ground saw
it from ``/ground/link/status``. The capture errors are the simulator's at the stamp of the AMM's
``capture`` transition: tool against fixture position, the angle between their frames, and their
relative speed — the quantities the dynamics' latch checks (racoon_dynamics.simulator.grasp_errors).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from racoon_bringup.bag import read_messages
from racoon_dynamics.collision import involves_target
from racoon_obdh.control.controllers import NMPCConfig
from racoon_obdh.control.qp import QP_OUTCOMES

COMMAND_TOPIC = "/space/servicer/joint_command"  # the OBDH's command for the period whose state it answers
TOPICS = ("/space/obdh/mission_status", "/space/servicer/state", "/space/target/state", "/space/servicer/collisions",
          "/space/obdh/controller_status", "/ground/link/status", COMMAND_TOPIC)  # fmt: skip


DECLINES = ("not_capturable", "collision_course")  # the AMM events that decline a capture
CONTROL_PERIOD_MS = 1000.0 * NMPCConfig().sample_time  # the OBDH's period (thesis Ts)


def seconds(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def position(pose: Any) -> np.ndarray:
    return np.array([pose.position.x, pose.position.y, pose.position.z])


def rotation(pose: Any) -> np.ndarray:
    x, y, z, w = pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])  # fmt: skip


def vector(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


@dataclass
class Phase:
    name: str
    start: float
    end: float | None
    reason: str
    event: str = ""  # the AMM event that entered it (MissionStatus.event)
    arguments: tuple[str, ...] = ()  # the telecommand's, when one did


@dataclass(frozen=True)
class ServicerSample:
    """The simulator's servicer at one period (/servicer/state): what the summary reads of it."""

    tool_position: np.ndarray
    tool_rotation: np.ndarray
    tool_velocity: np.ndarray  # world [m/s]
    joint_torque: np.ndarray  # applied, after saturation [N·m]
    joint_velocity: np.ndarray
    saturated: bool = False  # a commanded torque was beyond its limit and clipped this period


@dataclass(frozen=True)
class TargetSample:
    """The simulator's target at one period (/target/state)."""

    fixture_position: np.ndarray
    fixture_rotation: np.ndarray
    fixture_velocity: np.ndarray  # world [m/s]
    angular_velocity: np.ndarray  # world [rad/s]


@dataclass
class RunRecord:
    """What a run did, by simulated time: read from a lab's bag (``read_run``) or kept by the in-process
    mission runner (racoon_bringup.runner) as it goes, so that both are summarised by the same code."""

    phases: list[Phase] = field(default_factory=list)
    servicer: dict[float, ServicerSample] = field(default_factory=dict)
    target: dict[float, TargetSample] = field(default_factory=dict)
    min_distance: float = math.inf
    target_clearance: float = math.inf  # of those pairs, the servicer against the target's bus and panels
    contacts: int = 0  # contact events (the dynamics' count): a pair that began to touch
    deepest_contact: float = 0.0  # [m] the deepest penetration of the run
    planner_min_distance: float = math.inf  # what the OBDH's planner saw: the target estimate, keep-out volumes
    sigmas: list[float] = field(default_factory=list)
    solve_ms: list[float] = field(default_factory=list)
    qp_outcomes: dict[str, int] = field(default_factory=dict)
    link_delays: list[float] = field(default_factory=list)
    link_losses: list[float] = field(default_factory=list)
    # The recorder's first receive time [ns, wall] of the servicer state and of the joint command stamped t (a lab's
    # bag only: the in-process runner has no wall clock between the two).
    state_received: dict[float, int] = field(default_factory=dict)
    command_received: dict[float, int] = field(default_factory=dict)
    applied_commands: dict[float, float] = field(default_factory=dict)  # state stamp → the command's it was flown with

    def add_phase(self, name: str, start: float, reason: str, event: str = "", arguments: tuple[str, ...] = ()
                  ) -> None:  # fmt: skip
        if self.phases:
            self.phases[-1].end = start
        self.phases.append(Phase(name, start, None, reason, event, arguments))

    def add_controller(
        self, min_distance_m: float, min_singular_value: float, solve_time_ms: float, qp_outcome: str
    ) -> None:
        """One ControllerStatus: the planner's distance, the tool task's σ_min (NaN: no tool task), the solve
        and what its QP gave (one of ``QP_OUTCOMES``)."""
        if min_singular_value > 0:  # NaN when the phase has no tool task
            self.sigmas.append(float(min_singular_value))
        if math.isfinite(min_distance_m):
            self.planner_min_distance = min(self.planner_min_distance, float(min_distance_m))
        self.solve_ms.append(float(solve_time_ms))
        self.qp_outcomes[qp_outcome] = self.qp_outcomes.get(qp_outcome, 0) + 1


def read_run(bag: Path) -> RunRecord:
    run = RunRecord()
    seen_transitions: set[int] = set()
    for topic, received_ns, msg in read_messages(bag, TOPICS):
        if topic == "/space/obdh/mission_status":
            if msg.transition_count in seen_transitions:
                continue  # transient local: the recorder may get the current status twice
            seen_transitions.add(msg.transition_count)
            name = ".".join(filter(None, (msg.phase, msg.sub_state)))
            event, arguments = getattr(msg, "event", ""), tuple(getattr(msg, "arguments", ()))  # older bags: none
            run.add_phase(name, seconds(msg.header.stamp), msg.reason, event, arguments)
        elif topic == COMMAND_TOPIC:
            run.command_received.setdefault(round(seconds(msg.header.stamp), 6), received_ns)
        elif topic == "/space/servicer/state":
            tool, twist = msg.end_effector_pose, msg.end_effector_twist
            run.state_received.setdefault(round(seconds(msg.header.stamp), 6), received_ns)
            if hasattr(msg, "applied_command_stamp"):  # (older bags: none)
                run.applied_commands.setdefault(round(seconds(msg.header.stamp), 6), seconds(msg.applied_command_stamp))
            run.servicer[round(seconds(msg.header.stamp), 6)] = ServicerSample(
                position(tool), rotation(tool), vector(twist.linear), np.array(msg.joint_torque),
                np.array(msg.joint_velocity), bool(any(msg.torque_saturated)),
            )  # fmt: skip
        elif topic == "/space/target/state":
            fixture = msg.capture_point_pose
            run.target[round(seconds(msg.header.stamp), 6)] = TargetSample(
                position(fixture), rotation(fixture), vector(msg.capture_point_twist.linear), vector(msg.twist.angular)
            )
        elif topic == "/space/servicer/collisions":
            run.min_distance = min(run.min_distance, float(msg.min_distance))
            to_target = [
                d for a, b, d in zip(msg.name_a, msg.name_b, msg.distance, strict=True) if involves_target(a, b)
            ]
            run.target_clearance = min([run.target_clearance, *to_target])
            if hasattr(msg, "contact_events"):  # cumulative since the reset: a dropped message loses nothing
                run.contacts = max(run.contacts, int(msg.contact_events))
                run.deepest_contact = max(run.deepest_contact, float(msg.deepest_contact))
        elif topic == "/space/obdh/controller_status":
            outcome = QP_OUTCOMES[msg.qp_status] if msg.qp_status < len(QP_OUTCOMES) else "max_iterations"
            run.add_controller(msg.min_distance, msg.min_singular_value, msg.solve_time_ms, outcome)
        elif topic == "/ground/link/status":
            run.link_delays.append(float(msg.downlink_delay_s))
            run.link_losses.append(max(float(msg.uplink_loss), float(msg.downlink_loss)))
    return run


def capture_errors(servicer: ServicerSample, target: TargetSample) -> dict[str, float]:
    relative = servicer.tool_rotation.T @ target.fixture_rotation
    angle = math.degrees(math.acos(float(np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0))))
    speed = np.linalg.norm(servicer.tool_velocity - target.fixture_velocity)
    return {"position_error_m": float(np.linalg.norm(servicer.tool_position - target.fixture_position)),
            "orientation_error_deg": angle, "relative_speed_mps": float(speed)}  # fmt: skip


def manoeuvres(phases: list[Phase]) -> list[dict[str, Any]]:
    """The arm's test manoeuvres the run flew: path, start, end, and whether it completed (the AMM's
    ``manoeuvre_done`` event, whose reason says how close to its end it came)."""
    flown = []
    for index, phase in enumerate(phases):
        if phase.event != "manoeuvre":
            continue  # a resume after a pause re-enters the state: the same manoeuvre, not a new one
        after = next((p for p in phases[index + 1 :] if p.name != "robotic_operations.manoeuvre" and p.name not in (
            "paused", "hold")), None)  # fmt: skip
        done = after is not None and after.event == "manoeuvre_done"
        path = dict(argument.split("=", 1) for argument in phase.arguments).get("path", "")
        end, reason = (after.start, after.reason) if after is not None else (None, "")
        flown.append({"path": path, "start": phase.start, "end": end, "done": done, "reason": reason})
    return flown


def percentile(values: Iterable[float], q: float) -> float | None:
    values = list(values)
    return float(np.percentile(values, q)) if values else None


def command_timing(run: RunRecord) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """Issue 19's ``deadline_misses`` and ``command_latency_ms`` of a lab's run (None in process: no DDS; and the
    misses None from a bag older than ``ServicerState.applied_command_stamp``).

    A period missed its deadline when the dynamics simulated it with a command older than the period's start (its
    state's ``applied_command_stamp``: the held command, or the safe one after the watchdog's deadline, or none):
    the periods from the OBDH's first recorded command to its last (the lab stops the OBDH first: the dynamics'
    periods after that are no misses of the run), each the one period before a recorded state, so that a state the
    recorder lost loses that period only. The latency of period t: the recorder's receive time of the command
    stamped t less that of the state stamped t (both wall time, the recorder's)."""
    if not run.command_received:
        return None, None
    first, last = min(run.command_received), max(run.command_received)
    period_s = CONTROL_PERIOD_MS / 1000.0
    deadline_misses = None
    if run.applied_commands:
        ends = [t for t in sorted(run.applied_commands) if first - 1e-9 <= t - period_s <= last + 1e-9]
        missed = sum(1 for t in ends if run.applied_commands[t] < t - period_s - 1e-9)
        deadline_misses = {"count": missed, "periods": len(ends), "fraction": missed / len(ends) if ends else None}
    latencies = [
        (run.command_received[t] - received) / 1e6
        for t, received in run.state_received.items()
        if t > 0.0 and t in run.command_received
    ]  # fmt: skip (t = 0: held until released, sent again)
    return deadline_misses, {"median": percentile(latencies, 50), "p99": percentile(latencies, 99)}


def summarise(run: RunRecord, scenario: str, torque_limit: np.ndarray, wall_s: float) -> dict[str, Any]:
    """The run's numbers (``summary.json`` before the success checks)."""
    stamps = sorted(run.servicer)
    deadline_misses, command_latency_ms = command_timing(run)
    capture = next((p for p in run.phases if p.name.startswith("robotic_operations.capture")), None)
    # The abort that ended the run: the last that began from another state (a wave-off's retreat is followed by a
    # wait again, which may decline).
    aborts = [p for before, p in zip([None, *run.phases], run.phases, strict=False)
              if p.name == "aborting" and (before is None or before.name != "aborting")]  # fmt: skip
    last_abort = aborts[-1] if aborts else None
    summary: dict[str, Any] = {
        "scenario": scenario,
        "phases": [{"name": p.name, "start": p.start, "end": p.end, "reason": p.reason} for p in run.phases],
        "final_state": run.phases[-1].name if run.phases else None,
        "simulated_s": stamps[-1] if stamps else 0.0,
        "capture": None,
        "stabilisation": None,
        "min_distance_m": None if math.isinf(run.min_distance) else run.min_distance,
        # The same, the servicer against the target only (the arm's own pairs aside: stowed, link 5 is 71 mm from
        # the gripper, closer than most runs come to the target).
        "target_clearance_m": None if math.isinf(run.target_clearance) else run.target_clearance,
        # Every contact is unplanned: the grasp's own pairs are not monitored once the target is held.
        "unplanned_contacts": run.contacts,
        "deepest_contact_m": run.deepest_contact,
        # The AMM declined the capture (no capture window rehearsed in its bounded wait, or the target on a collision
        # course with the servicer) in the abort that ended the run: why; None if it did not — if something else
        # made that abort (a collision course seen later, in safe hold, is no decline of the capture).
        "decline_reason": last_abort.reason if last_abort is not None and last_abort.event in DECLINES else None,
        "planner_min_distance_m": None if math.isinf(run.planner_min_distance) else run.planner_min_distance,
        "min_sigma": min(run.sigmas) if run.sigmas else None,
        "max_torque_ratio": None,  # of the applied torques: at most 1, the simulator clips
        "torque_saturated_periods": sum(1 for sample in run.servicer.values() if sample.saturated),
        "nmpc_solve_ms": {"median": percentile(run.solve_ms, 50), "p99": percentile(run.solve_ms, 99)},
        # Control steps longer than the period (wall time: the machine's, not the mission's), and what each
        # step's QP gave: a relaxation, a solver that gave up (a point meeting the hard rows), a fallback.
        "nmpc_overruns": sum(1 for ms in run.solve_ms if ms > CONTROL_PERIOD_MS),
        "qp_outcomes": {name: run.qp_outcomes.get(name, 0) for name in QP_OUTCOMES},
        # The lab's control loop over DDS (wall time, from the bag; None in process): periods the dynamics went on
        # without their command, and how long a command took after its state.
        "deadline_misses": deadline_misses,
        "command_latency_ms": command_latency_ms,
        "link": {
            "mean_delay_s": float(np.mean(run.link_delays)) if run.link_delays else None,
            "loss": max(run.link_losses) if run.link_losses else None,
        },
        "real_time_factor": (stamps[-1] / wall_s) if stamps and wall_s > 0 else None,
        "teleop": None,
        "manoeuvres": manoeuvres(run.phases),
        "final_joint_speed_rad_s": None,
    }
    if stamps:
        torques = np.array([np.abs(run.servicer[t].joint_torque) for t in stamps])
        summary["max_torque_ratio"] = float(np.max(torques / np.asarray(torque_limit)))
        summary["final_joint_speed_rad_s"] = float(np.max(np.abs(run.servicer[stamps[-1]].joint_velocity)))
    manual = next((p for p in run.phases if "mode set to manual" in p.reason), None)
    if manual is not None and stamps:
        window = [t for t in stamps if t >= manual.start]
        tool = np.array([run.servicer[t].tool_position for t in window])
        last = run.servicer[window[-1]]
        summary["teleop"] = {
            "manual_from_s": manual.start,
            "tool_travel_m": float(np.sum(np.linalg.norm(np.diff(tool, axis=0), axis=1))),
            "final_tool_speed_mps": float(np.linalg.norm(last.tool_velocity)),
        }
    if capture is not None:
        at = max((t for t in stamps if t <= capture.start + 1e-9 and t in run.target), default=None)
        if at is not None:
            summary["capture"] = {"time_s": capture.start, **capture_errors(run.servicer[at], run.target[at])}
    if capture is not None and run.target:
        last = run.target[max(run.target)]
        rate = math.degrees(float(np.linalg.norm(last.angular_velocity)))
        summary["stabilisation"] = {"final_target_rate_deg_s": rate}
    return summary


# A success bound is the requirement itself (1°, d_uf = σ_uf = 0.02 …); a comparison allows only this much
# floating-point noise on either side of it, never more. The tests compare with the same constant.
NUMERICAL_TOLERANCE = 1e-6


def at_most(value: float, bound: float) -> bool:
    return value <= bound + NUMERICAL_TOLERANCE


def at_least(value: float, bound: float) -> bool:
    return value >= bound - NUMERICAL_TOLERANCE


CHECKS = {  # success key → (summary value, comparison)
    "final_state": (lambda s: s["final_state"], lambda value, wanted: value == wanted),
    "max_capture_position_error_m": (lambda s: (s["capture"] or {}).get("position_error_m"), at_most),
    "max_capture_orientation_error_deg": (lambda s: (s["capture"] or {}).get("orientation_error_deg"),
                                          at_most),
    "max_capture_relative_speed_mps": (lambda s: (s["capture"] or {}).get("relative_speed_mps"), at_most),
    "max_final_target_rate_deg_s": (lambda s: (s["stabilisation"] or {}).get("final_target_rate_deg_s"),
                                    at_most),
    "min_distance_m": (lambda s: s["min_distance_m"], at_least),
    "max_unplanned_contacts": (lambda s: s["unplanned_contacts"], lambda value, wanted: value <= wanted),
    "max_torque_ratio": (lambda s: s["max_torque_ratio"], at_most),
    "min_manual_tool_travel_m": (lambda s: (s["teleop"] or {}).get("tool_travel_m"), at_least),
    "max_final_tool_speed_mps": (lambda s: (s["teleop"] or {}).get("final_tool_speed_mps"), at_most),
    "manoeuvres_done": (lambda s: [m["path"] for m in s["manoeuvres"] if m["done"]], lambda v, w: v == list(w)),
    "min_planner_distance_m": (lambda s: s["planner_min_distance_m"], at_least),
    "min_sigma": (lambda s: s["min_sigma"], at_least),
    "max_final_joint_speed_rad_s": (lambda s: s["final_joint_speed_rad_s"], at_most),
    # The AMM held for each of these reasons (a fragment of a hold's reason) at least once, e.g. "target not lit".
    "held_for": (lambda s: [p["reason"] for p in s["phases"] if p["name"] == "hold"],
                 lambda v, w: all(any(fragment in reason for reason in v) for fragment in w)),
}  # fmt: skip


def evaluate(summary: dict[str, Any], criteria: dict[str, Any]) -> list[dict[str, Any]]:
    """Each success criterion with the run's value and whether it held (a missing value fails)."""
    checks = []
    for name, wanted in criteria.items():
        read, holds = CHECKS[name]
        value = read(summary)
        checks.append(
            {"check": name, "wanted": wanted, "value": value, "ok": value is not None and holds(value, wanted)}
        )
    return checks
