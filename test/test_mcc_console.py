"""The operator console (`./racoon mcc`) drives the mission through the relay: every command acknowledged."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from racoon_common.telecommand_auth import write_key
from racoon_obdh.planning.servicer_ik import ServicerIK
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_relay.link import ChannelConfig, Link, LinkConfig, LossConfig
from racoon_testing import ProcessGroup, executable, start_relay, start_space_segment, wait_for_uplink, wait_until

pytestmark = pytest.mark.system


def console(processes: ProcessGroup, key: Path, *arguments: str, timeout: float = 60.0) -> tuple[int, str]:
    process = processes.racoon("mcc", *arguments, "--key", str(key), "--timeout", str(timeout))
    code = process.wait(timeout + 30)
    return code, process.output


def test_a_mission_from_the_console_start_soft_stop_resume_abort(processes: ProcessGroup, tmp_path: Path) -> None:
    key = tmp_path / "telecommand.key"
    write_key(key)
    # The console starts the mission seconds into the run, when discovery allows: against the default tumble that
    # start decides the mission (a window at once, a 60-s synchronisation, or a decline at 30 s when the target comes
    # through the waiting servicer), and CI saw each. This test is about the console's commands, so the target is
    # held still: the mission's course is then the same from any start (a base approach, a reposition, the capture
    # 36 simulated seconds after the start), and the pause comes on an event (the arm unfolded, tracking), not after
    # a console's start-up, whose wall seconds lockstep turns into any simulated time.
    start_space_segment(processes, key, dynamics_parameters=("target_omega_deg_s:=[0.0, 0.0, 0.0]",))
    wait_for_uplink(start_relay(processes))
    code, output = console(processes, key, "start")
    assert code == 0, output
    # (Which phase the reply shows depends on how far lockstep got meanwhile: the approach, or the wait after it.)
    assert "'start': ACCEPTED (obdh)" in output and "phase: robotic_operations." in output, output
    assert "link:  up, one-way delay 270 ms" in output
    code, output = console(processes, key, "soft-stop", "--wait", "tracking", timeout=120)
    assert code == 0 and "'soft_stop': ACCEPTED" in output and "phase: paused" in output, output
    code, output = console(processes, key, "status", "--wait", "paused")
    assert code == 0 and "phase: paused" in output and "link:  up" in output, output
    # In-flight parameters, the mission paused in it (the still target's capture meets 0.1° anyway: ~0.08°).
    code, output = console(processes, key, "set", "capture_angle_deg=0.1", "max_grasp_retries=3")
    assert code == 0 and "parameters set: capture_angle_deg=0.1, max_grasp_retries=3" in output, output
    code, output = console(processes, key, "set", "unfold_duration=1")  # not an in-flight parameter
    assert code == 1 and "NACK_MALFORMED" in output and "cannot be set in flight" in output, output
    code, output = console(processes, key, "resume")  # the capture still 30 simulated seconds away
    assert code == 0 and "'resume': ACCEPTED" in output and "phase: robotic_operations" in output, output
    code, output = console(processes, key, "abort")
    assert code == 0 and "'abort': ACCEPTED" in output, output
    assert "phase: aborting" in output or "phase: safe_hold" in output
    code, output = console(processes, key, "resume")  # nothing to resume after an abort
    assert code == 1 and "'resume': NACK_STATE (obdh)" in output, output


def test_console_usage_errors_are_clear(processes: ProcessGroup, tmp_path: Path) -> None:
    code, output = console(processes, tmp_path / "missing.key", "start", timeout=1)
    assert code == 2 and "cannot read the telecommand key file" in output
    key = tmp_path / "telecommand.key"
    write_key(key)
    code, output = console(processes, key, "teleop", "--linear", "1,0,0", timeout=1)
    assert code == 2 and "exceeds the manual-mode limit" in output
    code, output = console(processes, key, "start", timeout=2)  # no relay, no clock
    assert code == 3 and "no /clock on the ground domain" in output


def seed_losing_the_first_uplink_frame_only(probability: float) -> int:
    """A relay seed whose loss model drops the first telecommand's one attempt and passes the second's,
    found with the relay's own link model."""
    for seed in range(1000):
        link = Link(LinkConfig(seed=seed, uplink=ChannelConfig(loss=LossConfig("independent", probability),
                                                               max_attempts=1)))  # fmt: skip
        fates = []
        for frame in ("first", "copy"):
            link.uplink.offer(frame, 100, "telecommand", 0.0)
            _, refused = link.uplink.advance(0.0)
            fates.append(bool(refused))
        if fates == [True, False]:
            return seed
    raise AssertionError("no seed in 0..999 loses only the first frame")


def test_a_telecommand_lost_on_the_uplink_is_sent_again_and_executed_once(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    key = tmp_path / "telecommand.key"
    write_key(key)
    start_space_segment(processes, key, obdh_parameters=("reach_periods:=1000000",))
    seed = seed_losing_the_first_uplink_frame_only(0.5)
    relay = start_relay(processes, "uplink.loss.model:=independent", "uplink.loss.probability:=0.5",
                        "uplink.max_attempts:=1", f"seed:={seed}")  # fmt: skip
    wait_for_uplink(relay)
    code, output = console(processes, key, "start")
    assert code == 0, output
    assert "sent again (2 of 5)" in output and "'start': ACCEPTED (obdh)" in output, output
    assert "phase: robotic_operations.approach" in output
    relay.wait_for(lambda line: "telecommand 1 'start' not delivered: lost on the uplink 1 times" in line, 5)


def joystick(processes: ProcessGroup, *strokes: dict) -> list[dict]:
    joy = processes.program("joy", "--domain-id", str(processes.lease.ground), "--script", json.dumps(list(strokes)))
    assert joy.wait(60) == 0, joy.output
    return joy.events()


TOOL_AXES = ((2, -1.0), (0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0))  # back first; towards the target last


def a_free_tool_axis(configuration: list[float], speed: float, duration: float) -> tuple[int, float]:
    """The first tool axis (of TOOL_AXES) along which the arm, at rest in ``configuration``, has room for a
    ``duration``-long stroke at ``speed`` within its joint limits (the OBDH's IK, flown free-floating).

    Manual mode is entered once tracking, wherever the approach left the arm: in CI runs its elbow was
    1.5° from its limit, where backing the tool runs the elbow into it and the stroke stops short (as it
    must: racoon_obdh/test/test_servicer_ik.py). An operator strokes where the arm can go; this test is
    about the chain from the stick to the tool, so it does too."""
    kinematics = ServicerKinematics()
    ik = ServicerIK(kinematics)
    for axis, sign in TOOL_AXES:
        q = np.array(configuration)
        kinematics.update(q)
        start = kinematics.tool_pose().translation.copy()
        for _ in range(round(duration / 0.01)):
            kinematics.update(q)
            twist = np.concatenate([sign * speed * kinematics.tool_pose().rotation[:, axis], np.zeros(3)])
            rate = ik.step(q, twist, limit_horizon_s=0.2).joint_rate
            q = pin.integrate(kinematics.model, q, np.concatenate([kinematics.base_velocity_map @ rate, rate]) * 0.01)
        kinematics.update(q)
        if np.linalg.norm(kinematics.tool_pose().translation - start) >= 0.95 * speed * duration:
            return axis, sign
    raise AssertionError(f"no tool axis with room for a {speed * duration * 1000:.0f}-mm stroke at {configuration}")


def test_joy_input_through_the_relay_moves_the_tool_as_commanded_and_stops(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    key = tmp_path / "telecommand.key"
    write_key(key)
    # Lockstep keeps the run deterministic on this 2-core machine; the joystick's strokes are timed in
    # simulated seconds (test/programs/joy.py), and what they should do is reckoned from the simulated
    # time each one spanned. A quarter of the default tumble: the strokes come 20–40 s into the run, and by 45 s the
    # default's left panel comes within ~20 mm of the servicer's bus: the OBDH's look-out would fly the base away
    # 15 s before (issue 18's evasion), in manual mode too. This test is about the operator's strokes.
    start_space_segment(processes, key, dynamics_parameters=("target_omega_deg_s:=[0.125,0.5,0.25]",))
    wait_for_uplink(start_relay(processes))
    mcc = processes.start("mcc", [str(executable("racoon_mcc", "mcc")), "--ros-args", "-p", f"key_file:={key}"])
    mcc.wait_for(lambda line: "mcc up" in line, 30)
    # The mcc discovers the relay's ground side on its own time: strokes before its first /clock are held back.
    mcc.wait_for(lambda line: "on-board clock received" in line, 30)
    observer = processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key), "--script", "[]",
        "--until", "time:100000", "--timeout", "300", "--sample-period", "0.05",
    )  # fmt: skip
    # Before the mission (and in autonomous mode) the OBDH refuses the operator's twist.
    joystick(processes, {"at": 0.2, "axes": [0, 0, -1, 0, 0, 0], "for": 0.6})
    mcc.wait_for(lambda line: "'teleop': NACK_STATE (obdh)" in line and "station_keeping" in line, 10)
    code, output = console(processes, key, "start")
    assert code == 0, output
    # Manual mode once the arm is unfolded and tracking (the wait's entry, or align's when a window comes at once),
    # well off the target: sent on the event (the ground sees it), not after a console's start-up, whose wall
    # seconds lockstep turns into any simulated time (a CI run sent it at t = 16.7 s, when the late-started mission
    # had aborted: the fixture out of reach). In manual mode the autonomous wait stops: no window is waited for.
    code, output = console(processes, key, "mode", "manual", "--wait", "tracking", timeout=120)
    assert code == 0 and "mode set to manual" in output, output

    def samples() -> list[dict]:
        return [e for e in observer.events() if e["event"] == "sample"]

    # The arm at rest in manual mode (its last tracking motion damped out) before a stroke is chosen and made.
    switched = len(samples())

    def at_rest() -> bool:
        recent = samples()[switched:][-11:]
        return len(recent) == 11 and np.ptp([s["tool_position"] for s in recent], axis=0).max() < 2e-4

    wait_until(at_rest, 120, "the tool at rest in manual mode (11 samples within 0.2 mm)")
    axis, sign = a_free_tool_axis(samples()[-1]["configuration"], 0.03, 2.0)  # room for both strokes
    stick = [0.0] * 6
    stick[axis] = sign
    # Both strokes from one joystick: a fresh Joy participant's first second or more can be lost before the
    # mcc's reader has matched it (a CI run saw 1.7 mm of a 1-s stroke), even once its writer has matched.
    strokes = joystick(processes, {"at": 1.0, "axes": stick, "for": 1.0, "then": "zero"},
                       {"at": 5.5, "axes": stick, "for": 1.0, "then": "silence"})  # fmt: skip
    starts = [k for k, e in enumerate(strokes) if e["event"] == "stroke_start"]
    assert len(starts) == 2, strokes
    back, cut = strokes[: starts[1]], strokes[starts[1] :]
    # Until the observer has sampled the tool at rest after the second stroke's Joy stream stopped: the dead man
    # (0.5 s of the mcc's wall time, then its zero twist through the link) ends it, in simulated time whatever
    # lockstep's pace was meanwhile (a loaded CI run was still at 20 mm/s 1.6 simulated seconds after the stop).
    silenced = next(e["sim_time"] for e in cut if e["event"] == "stroke_end")

    def rest_after(t: float, recorded: list[dict]) -> float | None:
        """The first simulated time after ``t`` from which the tool moved less than 3 mm/s over the next 0.5 s."""
        later = [s for s in recorded if s["sim_time"] > t]
        end = 0
        for first in later:
            while end < len(later) and later[end]["sim_time"] < first["sim_time"] + 0.5:
                end += 1
            if end == len(later):
                return None
            if np.linalg.norm(np.subtract(later[end]["tool_position"], first["tool_position"])) < 0.003 * 0.5:
                return float(first["sim_time"])
        return None

    wait_until(lambda: rest_after(silenced, samples()) is not None and
               any(s["sim_time"] >= back[-1]["sim_time"] + 1.75 for s in samples()), 120,
               "the tool at rest after the second stroke's Joy stream stopped")  # fmt: skip
    observer.stop()
    tool_samples = samples()
    # The teleop twists the OBDH executed (its acks, stamped on board): the last of stroke 2 is the dead man's zero.
    executed = [e for e in observer.events() if e["event"] == "ack" and e["command"] == "teleop" and e["status"] == 0]
    twists = [e["sim_time"] for e in executed if e["sim_time"] > silenced]

    def tool_at(t: float) -> dict:
        return min(tool_samples, key=lambda s: abs(s["sim_time"] - t))

    def speed_around(t: float) -> float:
        a, b = tool_at(t - 0.25), tool_at(t + 0.25)
        return float(np.linalg.norm(np.subtract(b["tool_position"], a["tool_position"]))) / 0.5

    # Stroke 1: full deflection along one tool axis. The mcc sends 0.03 m/s while the stick is held and a zero
    # twist at its release, both through the same link delay: the commanded travel is 0.03 m/s × the simulated
    # time the stick was held (the mcc's 0.2-s period is wall time, each twist's 0.4-s hold on-board time: this
    # holds while lockstep runs below 2× real time, ~0.7× here, else the holds would leave gaps).
    start, release, end = (next(e["sim_time"] for e in back if e["event"] == kind)
                           for kind in ("stroke_start", "stroke_release", "stroke_end"))  # fmt: skip
    before, after = tool_at(start), tool_at(end + 1.0)
    moved = np.subtract(after["tool_position"], before["tool_position"])
    direction = sign * np.array(before["tool_rotation"])[:, axis]
    along = float(moved @ direction)
    expected = 0.03 * (release - start)
    sideways = float(np.linalg.norm(moved - along * direction))
    context = {"moved": moved, "direction": direction, "expected": expected, "axis": (axis, sign),
               "configuration": before["configuration"]}  # fmt: skip
    # What the operator expects: the commanded travel within ±15 %, at most 10 % of it sideways. (A joint running
    # into its limit during the stroke bent it by up to 0.6 of its travel, issue 17: test_closed_loop.py.)
    assert 0.85 * expected <= along <= 1.15 * expected, context
    assert sideways <= 0.1 * abs(along), context
    assert speed_around(end + 1.5) < 0.003  # the stick sprang back: the arm stopped
    # Stroke 2: the Joy stream stops mid-stroke, no zero twist from the stick; the dead man stops the arm. Without
    # it the mcc would send the last deflection on and on: the tool would run the 2 s of room and more.
    first = next(e["sim_time"] for e in cut if e["event"] == "stroke_start")
    stopped = rest_after(silenced, tool_samples)
    assert stopped is not None
    travel = float(np.linalg.norm(np.subtract(tool_at(stopped)["tool_position"], tool_at(first)["tool_position"])))
    # It moved (0.03 m/s for 1 s would be 30 mm), then stood still once the dead man's zero twist was on board:
    # within the arm's settling (0.8 s). The dead man waits 0.5 s of the mcc's wall time, which lockstep turns into
    # any simulated time (two CI runs: 1.6 and 2.8 s from the stream's stop to rest), so the bound starts at the
    # zero's execution on board, an event, not at the stream's stop.
    assert travel > 0.003, mcc.output[-3000:]
    assert twists, "no teleop twist executed after the Joy stream stopped: the dead man's zero never came"
    assert stopped - twists[-1] <= 0.8, (stopped, twists[-1], silenced)
