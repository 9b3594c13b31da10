"""The OBDH in closed loop with the simulator, in process (racoon_bringup.runner): from the folded arm to the
grasp and the detumble, and what the operator and the guards do to it (manual mode, a lost track, failed grasps)."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pinocchio as pin
import pytest

from racoon_bringup.runner import START_TO_APPROACH_S, MissionRunner, RunnerConfig
from racoon_bringup.scenario import load
from racoon_dynamics.simulator import Simulator
from racoon_obdh import amm
from racoon_obdh.onboard import OnboardConfig
from racoon_obdh.planning.capture_planning import Rehearsal
from racoon_obdh.planning.evasion import AT_REST_RAD_S
from racoon_obdh.teleop import TeleopTwist


def capture_run(*overrides: str, start_s: float | None = 0.0) -> MissionRunner:
    """The capture scenario in process (racoon_bringup.runner), with ``--set`` overrides; the start sent at
    ``start_s`` executes on board START_TO_APPROACH_S later."""
    return MissionRunner(load("capture", overrides), start_s)


def target_rate_deg_s(run: MissionRunner) -> float:
    return math.degrees(float(np.linalg.norm(run.simulator.target_twist_world()[3:])))


@pytest.fixture(scope="module")
def mission() -> MissionRunner:
    run = capture_run()
    run.run_until(run.in_state(amm.STABILISATION), 40.0)
    run.capture_time = run.time
    run.run_until(lambda: run.time > run.capture_time + 60.0 or target_rate_deg_s(run) < 0.05, 60.0)
    run.stabilised_after = run.time - run.capture_time
    run.run_until(run.in_state(amm.COMPLETE), 60.0)
    return run


def test_the_mission_runs_approach_align_close_in_capture_stabilisation_complete(mission: MissionRunner) -> None:
    states = [t.target for t in mission.computer.mission.history]
    assert states == [amm.APPROACH, amm.WAIT, amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE, amm.STABILISATION, amm.COMPLETE]
    assert all(t.reason for t in mission.computer.mission.history)
    assert mission.simulator.attached and mission.core.last_grasp.captured


def test_the_grasp_meets_the_capture_tolerances_from_estimated_state(mission: MissionRunner) -> None:
    # Measured by the simulator (ground truth) while the OBDH saw only noisy, dropping sensors.
    assert mission.core.last_grasp.position_error_m <= 0.005
    assert mission.core.last_grasp.orientation_error_deg <= 1.0
    assert mission.core.last_grasp.relative_speed_mps <= 0.005


def test_no_torque_saturation_and_no_contact(mission: MissionRunner) -> None:
    assert mission.loop.saturated_periods == 0  # the NMPC (and the compound hold) kept every request in the limits
    assert mission.record.min_distance >= 0.02  # d_uf: links, servicer bus, target bus and panels never closer


def test_the_compound_is_detumbled_within_60_s_of_the_capture(mission: MissionRunner) -> None:
    assert mission.stabilised_after < 60.0
    assert target_rate_deg_s(mission) < 0.05
    assert np.abs(mission.simulator.joint_velocity).max() < 1e-3  # held as one body


def test_the_compound_hold_without_the_target_model_would_not_detumble() -> None:
    """The hold's feedback linearisation must know the target is on the wrist: give it the bare arm instead."""
    run = capture_run()
    run.run_until(run.in_state(amm.STABILISATION), 40.0)
    run.computer.compound = run.computer.servicer.model
    run.computer.compound_data = run.computer.servicer.model.createData()
    start = run.time
    run.run_until(lambda: run.time > start + 15.0, 20.0)
    assert target_rate_deg_s(run) > 0.05 or run.loop.saturated_periods > 0


@pytest.fixture(scope="module")
def tracking() -> MissionRunner:
    run = capture_run()
    run.run_until(run.in_state(amm.ALIGN), 10.0)
    return run


def test_manual_mode_moves_the_tool_by_the_operators_twist_then_stops(tracking: MissionRunner) -> None:
    run, computer = tracking, tracking.computer
    assert computer.telecommand("set_mode", {"mode": "manual"}, run.time).accepted
    refused = computer.telecommand("teleop", {"linear": "0.2,0,0"}, run.time)
    assert not refused.accepted and refused.refusal == "arguments" and "exceeds the manual-mode limit" in refused.reason
    start = run.simulator.tool_pose().translation.copy()
    backward = TeleopTwist(np.array([0.0, 0.0, -0.03]), np.zeros(3), "tool", 1.0)
    assert computer.telecommand("teleop", dict(a.split("=") for a in backward.arguments()), run.time).accepted
    axis = run.simulator.tool_pose().rotation[:, 2]
    run.run_until(lambda: run.time > computer.teleop_until + 1.0, 5.0)
    moved = run.simulator.tool_pose().translation - start
    assert moved @ axis == pytest.approx(-0.03, abs=0.008)  # 3 cm/s for 1 s, back along the approach axis
    assert np.linalg.norm(moved - (moved @ axis) * axis) < 0.01  # and little else
    assert np.linalg.norm(run.simulator.tool_twist_world()[:3]) < 0.002  # the dead man: no twist, no motion
    assert computer.mission.state == amm.ALIGN  # autonomous progress no longer moves the sub-states


def test_a_manual_stroke_with_a_joint_at_its_limit_goes_where_the_operator_pushed() -> None:
    """Issue 17: backing the tool along its z from where that drives joint 6 into its limit (+120°) after
    0.3 s. The NMPC's joint limits hold joint 6 and the other joints kept their shares of the twist: the
    stroke went sideways by a third of its travel (0.34 measured; 0.5–0.6 in the console test's close-in
    pose). The planner now leaves joint 6's share to the other joints: ≤ 10 % sideways, ±15 % travel."""
    pose = tuple(np.radians([-20.0, 50.0, 20.0, 80.0, -15.0, 119.0, 0.0]))
    scenario = load("capture")
    configured = RunnerConfig.from_scenario(scenario)
    run = MissionRunner(scenario, 0.0, dataclasses.replace(configured, onboard=OnboardConfig(unfolded_pose=pose)))
    run.run_until(run.in_state(amm.WAIT), 10.0)  # no capture from there (joint 6 at its limit): the operator's
    computer = run.computer
    assert computer.telecommand("set_mode", {"mode": "manual"}, run.time).accepted
    start = run.simulator.tool_pose().copy()
    back = TeleopTwist(np.array([0.0, 0.0, -0.03]), np.zeros(3), "tool", 1.0)
    assert computer.telecommand("teleop", dict(a.split("=") for a in back.arguments()), run.time).accepted
    run.run_until(lambda: run.time > computer.teleop_until + 1.0, 5.0)
    upper = run.core.servicer.position_upper[5]
    assert math.degrees(upper - run.simulator.joint_position[5]) < 0.1  # the premise: joint 6 ran into its limit
    moved = run.simulator.tool_pose().translation - start.translation
    along = float(moved @ start.rotation[:, 2])
    assert -0.03 * 1.15 <= along <= -0.03 * 0.85  # the commanded travel: 0.03 m/s for the twist's 1 s
    assert np.linalg.norm(moved - along * start.rotation[:, 2]) <= 0.1 * abs(along)
    assert np.linalg.norm(run.simulator.tool_twist_world()[:3]) < 0.002


def test_manual_mode_keeps_the_anti_collision_constraints(tracking: MissionRunner) -> None:
    run, computer = tracking, tracking.computer
    computer.telecommand("set_mode", {"mode": "manual"}, run.time)
    forward = {"linear": "0,0,0.05", "frame": "tool", "duration": "2"}  # straight at the target's bus
    for _ in range(3):
        assert computer.telecommand("teleop", forward, run.time).accepted
        run.run_until(lambda: run.time > computer.teleop_until - 0.01, 3.0)
    assert run.record.min_distance >= 0.02  # 30 cm asked for; the dampers stopped the arm short of d_uf
    assert not run.simulator.attached


def force_a_window(run: MissionRunner) -> None:
    """Go from the wait at once, whatever the planner would say (the wait's entry action first: it clears any
    window)."""
    run.step()
    run.computer.window, run.computer.rehearsing = Rehearsal(True, "forced open by the test", run.time), None


@pytest.mark.parametrize("wave_offs", [1, 0])
def test_a_fixture_tumbling_out_of_reach_aborts_and_is_waved_off_to_the_same_wait_or_ends_in_safe_hold(
    wave_offs: int,
) -> None:
    """The guard behind the capture planner, for a prediction that proves wrong: started 3 s late, the default
    tumble carries the fixture towards a joint's limit while the arm tracks it. The planner would not go (its
    rehearsal runs joint 1 into the limit as well): the window is forced open here. The abort backs off and
    retreats; then, a wave-off left (``max_wave_offs``), the approach again to the same wait, its clock running;
    none left, safe hold."""
    run = capture_run(f"obdh.max_wave_offs={wave_offs}", start_s=3.04 - START_TO_APPROACH_S)
    computer = run.computer
    run.run_until(run.in_state(amm.WAIT), 10.0)
    force_a_window(run)
    waiting_since = computer.waiting_since
    run.run_until(run.in_state(amm.ABORTING), 25.0)
    last = computer.mission.history[-1]
    assert last.event == "out_of_reach" and last.source in (amm.ALIGN, amm.CLOSE_IN)
    assert re.match(r"capture point out of reach: joint \d within [\d.]+ deg of its limit", last.reason), last.reason
    # First straight back from the fixture, by the whole back-off distance (speed × duration: 0.2 m) even with
    # joint 1 near its limit, then the retreat.
    start = run.simulator.tool_pose().copy()
    away = -start.rotation[:, computer.config.capture_gains.approach_axis]
    run.run_until(lambda: computer.backoff_until == -math.inf, 2 * computer.config.backoff_duration + 0.1)
    backed = float((run.simulator.tool_pose().translation - start.translation) @ away)
    assert backed >= computer.config.backoff_speed_mps * computer.config.backoff_duration, backed
    if wave_offs:
        run.run_until(run.in_state(amm.WAIT), 25.0)
        events = [t.event for t in computer.mission.history]
        assert events[-2:] == ["waved_off", "unfolded"], events
        assert computer.waiting_since == waiting_since  # the same wait: its bound is not renewed
    else:
        run.run_until(run.in_state(amm.SAFE_HOLD), 15.0)
        assert computer.mission.history[-1].event == "retreated"
    assert run.record.min_distance > 0.02


def test_the_obdh_waits_for_a_capture_window_then_captures() -> None:
    """The default tumble with the start 6 s late, no other pose allowed and no flight (the mechanism under test
    is the wait; with them the OBDH synchronises at once, a 60-s blend): from the unfolded pose the fixture is
    out of the arm's reach (the rehearsals run a joint into its limit or near a singularity) until the tumble
    brings it back; the OBDH waits there, then captures — a window whose joints keep only 2° from their limits,
    taken here with the rehearsal's reach allowance off. With the default allowance (6°: `near` run 63 was
    rehearsed 3° from a limit and flown into it), the same wait declines with the joint margin as its reason."""
    alone = ("obdh.max_repositions=0", "obdh.max_base_approaches=0", "obdh.max_synchronisations=0")
    marginal = capture_run(*alone, "obdh.rehearsal_reach_allowance_deg=0.001", start_s=6.0).run()
    summary = marginal.summary
    assert marginal.success, marginal.checks
    wait = next(p for p in summary["phases"] if p["name"] == amm.WAIT)
    assert wait["end"] - wait["start"] > 3.0  # not the first rehearsal's: a window that came
    align = next(p for p in summary["phases"] if p["name"] == amm.ALIGN)
    assert re.match(r"capture window rehearsed: aligned in .*; joints at least [2-7] deg from their limits",
                    align["reason"]), align["reason"]  # fmt: skip
    declined = capture_run(*alone, start_s=6.0).run()
    assert not declined.success
    assert not any(p["name"] == amm.ALIGN for p in declined.summary["phases"])
    assert declined.summary["unplanned_contacts"] == 0 and declined.summary["min_distance_m"] >= 0.02


def test_with_no_window_from_here_the_arm_flies_to_a_standoff_that_has_one_then_captures() -> None:
    """The same start, the OBDH's default: no window from the unfolded pose, one from the standoff a joint path
    reaches in 4 s (the planner's IK onto the fixture's approach axis where the fixture will be then). The arm
    goes there (the AMM's approach again), the capture rehearsed from there holds, and it captures ~1 s sooner
    than by waiting."""
    result = capture_run(start_s=6.0).run()
    summary = result.summary
    assert result.success, result.checks
    names = [p["name"] for p in summary["phases"]]
    assert names[1:5] == [amm.APPROACH, amm.WAIT, amm.APPROACH, amm.WAIT], names
    reposition = summary["phases"][3]
    assert reposition["reason"].startswith("capture window rehearsed from another pose: a 4-s joint path to the ")
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02


def test_a_target_turned_out_of_the_arms_reach_is_captured_after_a_base_approach() -> None:
    """A near-static target turned ~25° from the default (`near`, seed 3, run 3): no window from the unfolded pose
    nor from a standoff a joint path reaches. The thrusters and wheels turn and carry the whole servicer (the arm
    held, in the wait) until the joint path to the capture pose after it will leave the tool on the fixture's
    approach axis; it comes to rest there, flies the path, and the capture rehearsed from there holds. The
    dynamics moved the servicer's centre of mass by what the OBDH dead-reckoned (≤ 1 mm: the dead reckoning is the
    OBDH's world) and turned its base onto the flight's attitude (≤ 0.05°), and it ends at rest."""
    run = capture_run(*TURNED_TARGET, start_s=1.48)
    simulator, computer = run.simulator, run.computer
    model, data = simulator.model, simulator.model.createData()
    start = pin.centerOfMass(model, data, simulator.q).copy()
    run.run_until(lambda: computer.base_flight is not None, 40.0)
    flight = computer.base_flight
    assert math.degrees(float(np.linalg.norm(flight.turn))) > 10.0
    run.run_until(lambda: computer.base_flight is None, flight.path.duration + 10.0)
    assert run.time >= flight.end_s
    flown = pin.centerOfMass(model, data, simulator.q) - start
    assert float(np.linalg.norm(flown)) > 0.2
    np.testing.assert_allclose(flown, computer.centre.position, atol=1e-3)
    attitude = pin.XYZQUATToSE3(simulator.q[:7]).rotation
    assert math.degrees(float(np.linalg.norm(pin.log3(flight.rotation(flight.end_s) @ attitude.T)))) < 0.05
    assert float(np.linalg.norm(simulator.servicer_momentum()[:3])) / 522.0 < 1e-4  # at rest [m/s]
    assert turning_rate(simulator) < STILL_RAD_S  # and not turning [rad/s]
    result = run.run()
    summary = result.summary
    assert result.success, result.checks
    reasons = [p["reason"] for p in summary["phases"] if p["name"] == amm.WAIT]
    approach = r"capture window rehearsed after a base approach: a [\d.]+-m, \d+-deg base flight in [\d.]+ s and a "
    assert any(re.match(approach + r"6-s joint path to the capture pose, then aligned", r) for r in reasons), reasons
    assert computer.base_approaches == 1
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["torque_saturated_periods"] == 0


def turning_rate(simulator: Simulator) -> float:
    """The servicer's turning rate [rad/s], arm held: its angular momentum about its centre of mass through its
    centroidal inertia (Pinocchio)."""
    model, data = simulator.model, simulator.model.createData()
    momentum = simulator.servicer_momentum()  # [p, L about the world origin]
    pin.ccrba(model, data, simulator.q, simulator.v)
    about_centre = momentum[3:] - np.cross(data.com[0], momentum[:3])
    return float(np.linalg.norm(np.linalg.solve(data.Ig.inertia, about_centre)))


# The OBDH judges the turn over on the gyro (AT_REST_RAD_S); the true rate then is within 3σ of its noise.
STILL_RAD_S = AT_REST_RAD_S + 3.0 * math.radians(0.001) * math.sqrt(3.0)


TURNED_TARGET = (
    "target.omega_deg_s=[-0.1301169253492289, 0.014526012127390318, -0.10215178871417586]",
    "target.orientation_rpy_deg=[-172.65697064333503, 4.473630085319329, 114.08958798658672]",
)


def test_an_abort_during_a_base_approach_brakes_the_base_to_rest_before_the_arm_retreats() -> None:
    """The flight was checked for the wait, the arm held: an abort 3 s into it cuts it short. The base is braked to
    rest (the evasion's velocity loop, and the servicer's angular momentum damped), short of the planned shift, the
    arm held meanwhile; only then the retreat is planned and flown, and nothing comes within d_uf."""
    run = capture_run(*TURNED_TARGET, start_s=1.48)
    simulator, computer = run.simulator, run.computer
    model, data = simulator.model, simulator.model.createData()
    start = pin.centerOfMass(model, data, simulator.q).copy()
    run.run_until(lambda: computer.base_flight is not None, 40.0)
    flight = computer.base_flight
    run.run_until(lambda: run.time >= flight.start_s + 3.0, 5.0)
    assert computer.telecommand("abort", {}, run.time).accepted
    run.step()
    assert computer.base_flight is None and computer.braking
    speed = float(np.linalg.norm(simulator.servicer_momentum()[:3])) / 522.0
    assert speed > 0.01  # flying when cut short
    run.run_until(lambda: computer.retreat_searching is not None or computer.trajectory_start > flight.start_s, 10.0)
    assert not computer.braking  # the retreat starts from rest, in translation and rotation
    assert float(np.linalg.norm(simulator.servicer_momentum()[:3])) / 522.0 < 1e-3
    assert math.degrees(float(np.linalg.norm(flight.turn))) > 10.0  # (it was turning when cut short)
    assert turning_rate(simulator) < STILL_RAD_S
    flown = pin.centerOfMass(model, data, simulator.q) - start
    assert float(np.linalg.norm(flown)) < float(np.linalg.norm(flight.shift)) - 0.02  # stopped short
    np.testing.assert_allclose(flown, computer.centre.position, atol=1e-3)
    run.run_until(run.in_state(amm.SAFE_HOLD), 20.0)
    assert run.record.min_distance > 0.02 and not run.record.contacts


# `near` seed 1, run 82: a panel sweeps the waiting gripper 15 s into the wait, and the stowed pose is blocked.
SWEPT_AND_BLOCKED = (
    "target.omega_deg_s=[-0.7220736262239474, -0.6625613708853517, -2.605974289191318]",
    "target.orientation_rpy_deg=[167.047102143165, 14.418385648525469, 80.70230980633]",
    "dynamics.sensor_seed=129099466", "max_sim_s=200",
)  # fmt: skip


def test_a_sweeps_standby_with_its_stowed_pose_blocked_is_flown_out_of_reach_and_unfolds_again_there() -> None:
    """The sweep's standby holds the arm unfolded where the target blocks the stowed pose; the look-out then finds
    the panel on a collision course with that arm and the base flies out of the target's reach (``evade``, in the
    standby). Out there the arm stays unfolded, as an evasion's standby holds it: no decline for the blocked stowed
    pose; once the unfolded arm would keep clear it waits again, and nothing comes within d_uf meanwhile."""
    run = capture_run(*SWEPT_AND_BLOCKED, start_s=13.87)
    computer = run.computer
    run.run_until(run.in_state(amm.STANDBY), 40.0)
    run.run_until(lambda: computer.mission.state != amm.STANDBY, 40.0)
    events = [(t.source, t.event, t.target) for t in computer.mission.history]
    standby = events.index((amm.WAIT, "target_sweeps", amm.STANDBY))
    during = events[standby + 1 :]
    blocked = events.index((amm.STANDBY, "retreat_blocked", amm.STANDBY))
    assert computer.mission.history[blocked].reason.startswith("retreat to the unfolded pose instead")
    assert (amm.STANDBY, "evade", amm.STANDBY) in during and (amm.STANDBY, "retreated", amm.STANDBY) in during
    assert during[-1] == (amm.STANDBY, "swept_by", amm.APPROACH), computer.mission.history[-1].reason
    run.run_until(run.in_state(amm.WAIT), 10.0)
    assert run.record.min_distance > 0.02 and not run.record.contacts


def test_a_standby_unfolds_again_once_the_target_would_keep_clear_and_stops_the_waits_clock() -> None:
    """The standby's own mechanics, entered on purpose 0.5 s into the wait of the near-static turned target (no
    panel sweeps there): the arm stows along the checked retreat, the unfolding flown ahead and the unfolded arm
    are found clear, it unfolds again (``swept_by``) and waits on the same bound, moved on by the standby and the
    unfolding after it (no window can be looked for meanwhile), and captures. A standby has a bound of its own
    (``standby_max_s``), and a capture at most ``max_standbys`` of them: past either, it declines there."""
    run = capture_run(*TURNED_TARGET, start_s=1.48)
    computer = run.computer
    run.run_until(run.in_state(amm.WAIT), 20.0)
    run.run_until(lambda: run.time >= computer.waiting_since + 0.5, 2.0)
    began = computer.waiting_since
    assert computer.mission.event("target_sweeps", run.time, "a sweep, told by the test").target == amm.STANDBY
    stood_by = run.time
    run.run_until(lambda: computer.stowed, 10.0)
    assert computer.retreat_goal == "stowed"
    run.run_until(run.in_state(amm.APPROACH), 5.0)
    assert computer.mission.history[-1].event == "swept_by"
    run.run_until(run.in_state(amm.WAIT), 10.0)
    waiting_again = computer.mission.history[-1].time
    run.step()
    # (to a period: a transition's entry acts at the next control step)
    assert computer.waiting_since == pytest.approx(began + (waiting_again - stood_by), abs=0.011)
    assert computer.waiting_since > began + 8.0  # the stowing, the hold, the unfolding: not the wait's
    assert computer.standbys == 1 and math.isnan(computer.wait_stopped_at)
    result = run.run()
    assert result.success, result.checks
    assert result.summary["unplanned_contacts"] == 0 and result.summary["min_distance_m"] >= 0.02
    # Its own bound: 1 s of standby, over once the arm is stowed.
    bounded = capture_run(*TURNED_TARGET, "obdh.standby_max_s=1.0", start_s=1.48)
    computer = bounded.computer
    bounded.run_until(bounded.in_state(amm.WAIT), 20.0)
    bounded.step()
    computer.mission.event("target_sweeps", bounded.time, "a sweep, told by the test")
    bounded.run_until(bounded.in_state(amm.ABORTING), 10.0)
    decline = computer.mission.history[-1]
    assert decline.source == amm.STANDBY and decline.event == "not_capturable"
    assert decline.reason.startswith("not capturable from here: the unfolded arm still not clear of the target after")
    stowed = computer.mission.history[-2]
    assert stowed.event == "retreated" and decline.time == pytest.approx(stowed.time, abs=0.011)
    # At most max_standbys: here one, during the first unfolding (the wait then begins when the arm waits: no
    # clock left stopped), and a second from the wait declines once stowed.
    counted = capture_run(*TURNED_TARGET, "obdh.max_standbys=1", start_s=1.48)
    computer = counted.computer
    counted.run_until(counted.in_state(amm.APPROACH), 10.0)
    counted.step()
    assert computer.mission.event("target_sweeps", counted.time, "a sweep of the unfolding").target == amm.STANDBY
    counted.run_until(counted.in_state(amm.WAIT), 30.0)
    counted.step()
    assert computer.mission.history[-2].event == "swept_by" and computer.standbys == 1
    assert math.isnan(computer.wait_stopped_at)
    assert computer.waiting_since == pytest.approx(computer.mission.history[-1].time, abs=0.011)  # from now
    computer.mission.event("target_sweeps", counted.time, "a second sweep")
    counted.run_until(counted.in_state(amm.ABORTING), 10.0)
    decline = computer.mission.history[-1]
    assert decline.source == amm.STANDBY and decline.event == "not_capturable" and computer.standbys == 2
    assert decline.reason.startswith("not capturable from here: a standby again after 1 (the most")


def test_a_panel_sweeping_the_waiting_arm_stows_it_and_one_coming_through_the_servicer_is_evaded() -> None:
    """`near`, seed 3, run 7 (1.37 °/s): 14 s into the wait a panel would pass the waiting arm. The arm stows
    (standby) along the abort's checked retreat; the look-out finds the panel coming through the stowed servicer
    and the base flies out of its reach. Without a synchronisation to fly from out there (``max_synchronisations``
    0): declined; nothing touched."""
    result = capture_run("target.omega_deg_s=[0.46296019833939267, -0.23873140278810676, 1.2659178754517129]",
                         "target.orientation_rpy_deg=[155.5975809726952, -15.8817058868412, 85.74155026204693]",
                         "safe_hold_watch_s=30.0", "max_sim_s=120", "obdh.max_synchronisations=0",
                         start_s=13.07).run()  # fmt: skip
    summary = result.summary
    phases = [(p["name"], p["reason"]) for p in summary["phases"]]
    standby = [reason for name, reason in phases if name == amm.STANDBY]
    assert standby[0].endswith("the arm stows until it has gone by"), phases
    assert re.match(r"the target's panel \w+ would pass \d+ mm from the waiting \w+ in [\d.]+ s", standby[0])
    assert standby[1].startswith("retreated: ") and standby[1].endswith("from the stowed pose"), standby
    assert summary["decline_reason"].startswith("not capturable from here: the target's panel left would pass ")
    assert "(its arm stowed)" in summary["decline_reason"]  # where the standby holds it
    assert summary["final_state"] == amm.SAFE_HOLD
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02


def test_a_fast_capture_is_held_and_the_compound_settles() -> None:
    """`near`, seed 3, run 5 (2.78 °/s): captured, then the compound hold (1 rad/s) keeps the joints and the wheels
    detumble it well within the run (at 2 rad/s the demanded torque was 20–80 times the limits, the scaled hold let
    the arm float, and it had not settled 94 s after the grasp)."""
    result = capture_run("target.omega_deg_s=[-2.6705641209052944, 0.42246330211121025, 0.6480253372869397]",
                         "target.orientation_rpy_deg=[-175.83582727446804, -16.34230181580961, 74.02901574014614]",
                         "max_sim_s=120", start_s=10.77).run()  # fmt: skip
    summary = result.summary
    assert result.success, result.checks
    settled = next(p for p in summary["phases"] if p["name"] == amm.COMPLETE)
    grasped = next(p for p in summary["phases"] if p["name"] == amm.STABILISATION)
    assert settled["start"] - grasped["start"] < 60.0, summary["phases"]


def test_no_capture_window_within_the_wait_is_declined_with_the_last_rehearsals_reason() -> None:
    """Waiting only (no other pose), 3 s: the window does not come in time. The AMM declines, retreats, holds."""
    result = capture_run("obdh.capture_wait_s=3.0", "obdh.max_repositions=0", "obdh.max_base_approaches=0",
                         "obdh.max_synchronisations=0", start_s=6.0).run()  # fmt: skip
    summary = result.summary
    assert summary["final_state"] == amm.SAFE_HOLD
    reason = summary["decline_reason"]
    assert reason.startswith("not capturable from here: no capture window in 3 s of waiting; the last rehearsal: ")
    assert " s into the " in reason  # where the rehearsal broke a limit
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["torque_saturated_periods"] == 0


def test_a_pause_in_the_wait_does_not_count_against_its_bound() -> None:
    """Paused 1.5 s after 1 s of waiting: the wait's bound (``capture_wait_s`` from its start) moves on by the pause."""
    run = capture_run("obdh.max_repositions=0", "obdh.max_base_approaches=0", start_s=6.0)
    computer = run.computer
    run.run_until(run.in_state(amm.WAIT), 15.0)
    run.step()  # the wait's entry action: its start
    began = computer.waiting_since
    run.run_until(lambda: run.time >= began + 1.0, 2.0)
    paused = run.time
    assert computer.telecommand("soft_stop", {}, run.time).accepted
    run.run_until(lambda: run.time >= paused + 1.5, 2.0)
    assert computer.telecommand("resume", {}, run.time).accepted
    resumed = run.time
    run.step()
    assert computer.mission.state == amm.WAIT
    assert computer.waiting_since == pytest.approx(began + (resumed - paused), abs=0.011)


def test_manual_mode_in_the_wait_hands_over_the_arm_and_the_wait_starts_again_from_where_it_was_left() -> None:
    run = capture_run()
    computer = run.computer
    run.run_until(run.in_state(amm.WAIT), 10.0)
    assert computer.telecommand("set_mode", {"mode": "manual"}, run.time).accepted
    back = TeleopTwist(np.array([0.0, 0.0, -0.03]), np.zeros(3), "tool", 1.0)
    assert computer.telecommand("teleop", dict(a.split("=") for a in back.arguments()), run.time).accepted
    run.run_until(lambda: run.time > computer.teleop_until + 1.0, 5.0)
    assert computer.mission.state == amm.WAIT and computer.window is None  # no autonomous search meanwhile
    left = run.simulator.joint_position.copy()
    assert computer.telecommand("set_mode", {"mode": "autonomous"}, run.time).accepted
    switched = run.time
    run.step()
    assert computer.waiting_since == pytest.approx(switched, abs=0.011)  # the wait's bound from now
    np.testing.assert_allclose(computer.hold_position, left, atol=1e-3)  # held where the operator left it


def test_a_new_start_after_an_abort_on_the_way_to_a_standoff_unfolds_afresh() -> None:
    """An abort during the reposition's joint path, a safe hold, a new start: the arm unfolds from where it is,
    the old window's path is not flown again."""
    run = capture_run(start_s=6.0)
    computer = run.computer
    run.run_until(lambda: computer.repositions == 1, 20.0)
    assert computer.telecommand("abort", {}, run.time).accepted
    run.run_until(run.in_state(amm.SAFE_HOLD), 20.0)
    assert computer.telecommand("start", {}, run.time).accepted
    run.step()
    assert computer.mission.state == amm.APPROACH and computer.repositions == 0
    assert computer.trajectory is not None
    np.testing.assert_allclose(
        computer.trajectory(computer.trajectory.duration)[0], computer.config.unfolded_pose, atol=1e-12
    )
    assert math.isnan(computer.waiting_since) and computer.reposition_goal is None


def test_issue_18s_first_tumble_is_evaded_then_captured_after_synchronising_without_contact() -> None:
    """Issue 18's first tumble, [1.5, -1.0, 2.5] deg/s (3.1 deg/s, past the `near` envelope): the gripper sat 12 mm
    inside the bus, the retreat drove links 1–2 22 mm into a panel. Now, 7 s into the wait, the look-out finds the
    left panel coming within 30 mm of the servicer's bus 15 s later: the arm stows and the base flies out of reach
    (a standby, to synchronise from there); out there, a synchronisation keeps its clearance, lighting and
    accelerations (sessions before 18 found none: the margin grew as if no fix would come), and the capture after
    it is stabilised. Nothing touches, nothing within d_uf."""
    result = capture_run("target.omega_deg_s=[1.5,-1.0,2.5]", "max_sim_s=200", "obdh.max_synchronisations=1").run()
    summary = result.summary
    phases = [(p["name"], p["reason"]) for p in summary["phases"]]
    evaded = next(reason for name, reason in phases if name == amm.STANDBY)
    assert re.match(r"the target's panel left would pass \d+ mm from the servicer's base \(its arm stowed\) in "
                    r"[\d.]+ s \(< 30 mm\); the base flies [\d.]+ m away, out of its reach, to synchronise with the "
                    r"tumble from there", evaded), phases  # fmt: skip
    assert result.success, result.checks
    assert any(reason.startswith("capture window rehearsed after synchronising with the tumble: ")
               for _, reason in phases), phases  # fmt: skip
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["torque_saturated_periods"] == 0


def test_a_tumble_twice_the_envelopes_fastest_is_declined_without_contact() -> None:
    """6.2 deg/s ([3, -2, 5]): the panel would come through the stowed arm 13 s after the start, the base flies out
    of reach; out there no synchronisation is within the thrust, the wheels and the lighting, and no pose or base
    approach has a window: the wait's bound declines it with every reason, and the arm is stowed in safe hold.
    Nothing touches, nothing within d_uf, no torque beyond its limit."""
    result = capture_run("target.omega_deg_s=[3.0,-2.0,5.0]", "max_sim_s=120", "obdh.max_synchronisations=1").run()
    summary = result.summary
    phases = [(p["name"], p["reason"]) for p in summary["phases"]]
    evaded = [reason for name, reason in phases if name == amm.STANDBY]
    assert evaded and evaded[0].startswith("the target's panel left would pass "), phases
    assert summary["final_state"] == amm.SAFE_HOLD
    reason = summary["decline_reason"]
    assert reason.startswith("not capturable from here: no capture window in 60 s of waiting"), reason
    assert "synchronised with the tumble: the tool's roll " in reason, reason
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["torque_saturated_periods"] == 0


def test_a_tumble_the_arm_alone_cannot_follow_is_captured_after_synchronising_with_it() -> None:
    """`near`, seed 1, run 6 (2.37 deg/s, 26 deg from the default attitude), declined before: 1.3 s into the wait a
    panel would come through the servicer. The base flies out of the target's reach while the arm stows; out there
    the arm unfolds again, and the servicer synchronises with the tumble (racoon_obdh.planning.synchronisation):
    flown from rest, round the target, into the pose in its frame that puts the waiting tool at the standoff, then
    moving with it, so that the fixture stands still to the arm. The capture rehearsed there is flown; the wheels
    detumble the compound. Nothing comes within d_uf."""
    run = capture_run("target.omega_deg_s=[2.22781686082004, -0.735747108657228, -0.339933343214745]",
                      "target.orientation_rpy_deg=[177.20235833224427, 25.865574056735994, 93.38501121594294]",
                      "dynamics.sensor_seed=572722435", "max_sim_s=200", "obdh.max_synchronisations=1",
                      start_s=6.432099574238559)  # fmt: skip
    run.run_until(run.in_state(amm.STABILISATION), 200.0)
    # At the grasp the servicer turned with the target (2.37 deg/s): the synchronisation, not the arm, followed it.
    base_rate = run.simulator.base_twist_world()[3:]
    target_rate = run.simulator.target_twist_world()[3:]
    assert math.degrees(float(np.linalg.norm(base_rate - target_rate))) < 0.1 * math.degrees(
        float(np.linalg.norm(target_rate)))  # fmt: skip
    result = run.run()
    summary = result.summary
    assert result.success, result.checks
    phases = [(p["name"], p["reason"]) for p in summary["phases"]]
    names = [name for name, _ in phases]
    assert names.index(amm.STANDBY) < names.index(amm.ALIGN), phases  # evaded first, then captured from out there
    window = next(reason for name, reason in phases if name == amm.ALIGN)
    assert re.match(r"capture window rehearsed: a [\d.]+-s synchronisation \([\d.]+ m, \d+ deg, the tool's roll \d+ "
                    r"deg\), then aligned in", window), window  # fmt: skip
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["torque_saturated_periods"] == 0


def test_an_abort_while_synchronised_leaves_the_synchronisation_for_rest_out_of_the_targets_reach() -> None:
    """Run 6 again, aborted once synchronised: the arm retreats (checked against the target held still), and in
    safe hold the servicer does not stay on thrust next to the client: its exit, the blend backwards checked
    against the predicted target, brings it to rest beyond the target's reach. A start sent during the exit waits
    for its end with the arm held (the exit was checked with it there), then unfolds. Nothing comes within d_uf."""
    run = capture_run("target.omega_deg_s=[2.22781686082004, -0.735747108657228, -0.339933343214745]",
                      "target.orientation_rpy_deg=[177.20235833224427, 25.865574056735994, 93.38501121594294]",
                      "dynamics.sensor_seed=572722435", "max_sim_s=300", "obdh.max_synchronisations=1",
                      start_s=6.432099574238559)  # fmt: skip
    computer, simulator = run.computer, run.simulator
    run.run_until(lambda: computer.synchronised and computer.mission.state in (amm.WAIT, amm.ALIGN), 200.0)
    assert computer.telecommand("abort", {}, run.time).accepted
    run.run_until(run.in_state(amm.SAFE_HOLD), 60.0)
    assert computer.synchronised  # the arm retreated while the servicer kept moving with the target
    run.run_until(lambda: computer.synchronisation is not None and computer.synchronisation.leaving, 30.0)
    exit_flight = computer.synchronisation
    assert computer.telecommand("start", {}, run.time).accepted
    held, moved = simulator.joint_position.copy(), 0.0
    while computer.synchronisation is not None and run.time < exit_flight.end_s + 1.0:
        run.step()
        moved = max(moved, float(np.abs(simulator.joint_position - held).max()))
    assert computer.synchronisation is None and math.degrees(moved) < 0.5  # held through the exit, in approach
    assert [n for _, n in computer.notices if "synchronisation" in n][-1].startswith("left the synchronisation")
    model, data = simulator.model, simulator.model.createData()
    centre = pin.centerOfMass(model, data, simulator.q)
    distance = float(np.linalg.norm(centre - simulator.target_pose().translation))
    assert distance > computer.target_reach_m + 1.0  # beyond any attitude of the target (and the bus's size)
    run.run_until(lambda: not computer.braking, 30.0)  # the exit's residual braked: at rest out there
    assert float(np.linalg.norm(simulator.servicer_momentum()[:3])) / 522.0 < 1e-3
    assert computer.mission.state == amm.APPROACH
    run.run_until(run.in_state(amm.WAIT), 30.0)  # then the start's unfolding is flown (the retreat left it unfolded)
    assert run.record.min_distance > 0.02 and not run.record.contacts


def test_a_synchronised_capture_holds_the_compound_as_one_body_while_the_wheels_detumble_it() -> None:
    """`near`, seed 1, run 30 (2.66 deg/s): captured after a synchronisation, so the compound turns with the
    servicer's orbit in its momentum. The wheels brake only as hard as the held joints can pass on to the target
    (racoon_obdh.onboard, _compound_hold): before, they stopped the servicer alone, the target's momentum drove
    the joints 140 deg round, and its bus came onto the servicer's 96 s later."""
    run = capture_run(
        "target.omega_deg_s=[2.5741888517188065, -0.6290464537778012, -0.225347188593551]",
        "target.orientation_rpy_deg=[-174.5093209856647, 8.495605896799459, 95.14432401265162]",
        "dynamics.sensor_seed=1374952447",
        "max_sim_s=200",
        "safe_hold_watch_s=30",
        start_s=8.444707644310643,
    )  # fmt: skip (synchronisation on by default)
    run.run_until(run.in_state(amm.STABILISATION), 200.0)
    assert run.computer.synchronisations == 1  # captured after synchronising
    held = run.simulator.joint_position.copy()
    worst = 0.0
    while run.computer.mission.state == amm.STABILISATION and run.time < 200.0:
        run.step()
        worst = max(worst, float(np.abs(run.simulator.joint_position - held).max()))
    assert run.computer.mission.state == amm.COMPLETE, run.computer.mission.history[-1]
    assert math.degrees(worst) < 1.0  # held as one body (the hold's own settling on the target's load)
    summary = run.run().summary
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["torque_saturated_periods"] == 0


def test_a_tumble_bringing_a_panel_through_the_servicer_makes_the_base_fly_out_of_its_reach() -> None:
    """The near campaign's run 2 (seed 3): a panel hit the servicer's bus 44 s into the run; nothing the arm does
    prevents that. Now the look-out sees the panel coming through the stowed servicer within 15 s, the base flies
    out of the target's reach while the arm retreats, and the run, watched 30 s on in safe hold, has no contact.
    The OBDH dead-reckoned the flight from its thrust: it knows where the servicer is. (No synchronisation from
    out there: ``max_synchronisations`` 0, the decline this tests.)"""
    run = capture_run("target.omega_deg_s=[-1.4314,-1.0373,-0.5897]", "safe_hold_watch_s=30", "max_sim_s=120",
                      "target.orientation_rpy_deg=[179.556,-21.954,96.654]", "obdh.max_synchronisations=0",
                      start_s=5.99)  # fmt: skip
    simulator = run.simulator
    model, data = simulator.model, simulator.model.createData()
    started_at = pin.centerOfMass(model, data, simulator.q).copy()
    result = run.run()
    summary = result.summary
    course = next(t for t in run.computer.mission.history if t.event == "collision_course")
    assert course.reason.startswith("not capturable from here: the target's panel")
    assert "the base flies" in course.reason
    assert summary["decline_reason"] == course.reason and summary["final_state"] == amm.SAFE_HOLD
    assert summary["unplanned_contacts"] == 0 and summary["torque_saturated_periods"] == 0
    # The run was watched its 30 s in safe hold (past the instant the panel would have come through), not cut short.
    safe_hold = next(p for p in summary["phases"] if p["name"] == amm.SAFE_HOLD)
    assert result.failure == "the AMM ended in safe_hold" and summary["simulated_s"] >= safe_hold["start"] + 30.0 - 0.01
    flown = pin.centerOfMass(model, data, simulator.q) - started_at
    assert np.linalg.norm(flown) > 1.0  # the base flew …
    np.testing.assert_allclose(run.computer.centre.position, flown, atol=0.01)  # … as the OBDH reckoned it …
    separation = np.linalg.norm(simulator.target.position - started_at - flown)
    assert separation > run.computer.course_reach_m + 0.3 - 0.01  # … out of the target's reach …
    # … without turning the servicer: the torque r × f that went with the thrust (a wrong sign spins it ~9 deg/s).
    assert math.degrees(float(np.linalg.norm(simulator.base_twist_world()[3:]))) < 0.1


def test_a_lost_track_holds_and_the_track_coming_back_resumes() -> None:
    run = capture_run()
    run.run_until(run.in_state(amm.ALIGN), 10.0)
    run.loop.camera_blocked = True
    run.run_until(run.in_state(amm.HOLD), 3.0)
    assert run.computer.mission.history[-1].reason == "target track lost"
    run.loop.camera_blocked = False
    run.run_until(lambda: run.computer.mission.state in (amm.ALIGN, amm.CLOSE_IN), 2.0)
    assert run.computer.mission.history[-1].event == "guards_clear"


def test_an_eclipse_while_tracking_holds_with_the_reason_and_sunlight_resumes() -> None:
    # The wait for a capture window starts at 4.3 s (the unfolding's end); the Earth's shadow from 4.5 to 6.5 s.
    run = capture_run("dynamics.eclipses='4.5:6.5'", "obdh.max_synchronisations=0")  # (a 58-s blend comes first)
    run.run_until(run.in_state(amm.HOLD), 6.0)
    hold = run.computer.mission.history[-1]
    assert hold.source == amm.WAIT and hold.reason == "target not lit: the servicer is in the Earth's shadow"
    assert 4.5 <= hold.time < 4.6  # the first dark period, not the track timeout 2 s later
    run.run_until(lambda: run.computer.mission.state != amm.HOLD, 3.0)
    resumed = run.computer.mission.history[-1]
    assert resumed.event == "guards_clear" and resumed.target == amm.WAIT and 6.5 <= resumed.time < 6.7
    # A window rehearsed from there — here from a standoff a joint path reaches: the one from the unfolded pose keeps
    # only 3° from a joint limit, less than the rehearsal's allowance, and flown it failed — and the capture goes on.
    result = run.run()
    assert result.success, result.checks
    assert any(p["name"] == amm.ALIGN and p["start"] > resumed.time for p in result.summary["phases"])


def test_the_sun_behind_the_target_is_a_lighting_problem_only_while_tracking(tracking: MissionRunner) -> None:
    run, computer = tracking, tracking.computer
    base = pin.XYZQUATToSE3(computer.last_q[:7])
    target = computer.target_estimate(run.time)[0].translation
    behind = base.rotation.T @ (target - base.translation) / np.linalg.norm(target - base.translation)
    problem = computer.lighting_problem(run.time, base, behind)  # the camera would look into the sun
    assert problem is not None and problem.startswith("the sun at a phase angle of 180 deg (> 90)")
    assert computer.lighting_problem(run.time, base, -behind) is None  # the sun behind the camera
    assert computer.lighting_problem(run.time, base, None) is None  # no sun sensor: not judged


def test_a_link_lost_past_its_timeout_holds_until_it_is_back() -> None:
    """An outage of the relay's link from 5 s (close-in) to 12 s: within the 5-s timeout the mission carries on,
    past it the AMM holds, and the link coming back resumes it."""
    run = capture_run("relay.outages='5.0:12.0'")
    computer = run.computer
    run.run_until(lambda: run.time >= 9.9, 10.0)
    assert computer.mission.state in (amm.ALIGN, amm.CLOSE_IN)
    run.run_until(run.in_state(amm.HOLD), 1.0)
    assert "link lost for 5.0" in computer.mission.history[-1].reason
    run.run_until(lambda: computer.mission.state != amm.HOLD, 3.0)
    assert computer.mission.state in (amm.ALIGN, amm.CLOSE_IN) and run.time == pytest.approx(12.0, abs=0.011)


def test_failed_grasps_are_retried_then_the_mission_ends_in_safe_hold() -> None:
    # A simulator whose fixture can never latch (tolerance 1 µm): every closing is a miss.
    run = capture_run("dynamics.capture_position_m=1e-6")
    run.run_until(run.in_state(amm.SAFE_HOLD), 60.0)
    events = [t.event for t in run.computer.mission.history]
    assert events.count("grasp_failed") == 3  # the first try and two retries
    assert "3 failed grasps (> 2 retries)" in run.computer.mission.history[-1].reason
    assert run.core.grasp_attempts == 3 and not run.simulator.attached
    assert run.record.min_distance >= 0.02


def test_configuration_values_are_checked() -> None:
    with pytest.raises(ValueError, match="track_timeout_s must be a finite number > 0"):
        OnboardConfig(track_timeout_s=0.0)
    with pytest.raises(ValueError, match="unfolded_pose must be 7 finite joint angles"):
        OnboardConfig(unfolded_pose=(0.0, 1.0))
    with pytest.raises(ValueError, match="max_grasp_retries must be ≥ 0"):
        OnboardConfig(max_grasp_retries=-1)


def test_in_flight_parameters_are_checked_then_applied(tracking: MissionRunner) -> None:
    computer, now = tracking.computer, tracking.time
    accepted = computer.telecommand("set_parameter", {"capture_speed_mps": "0.004", "max_grasp_retries": "3"}, now)
    assert accepted.accepted and computer.config.capture_speed_mps == 0.004
    assert computer.mission.max_grasp_retries == 3
    for arguments, message in (
        ({"unfold_duration": "1"}, "cannot be set in flight"),
        ({"capture_speed_mps": "0.5"}, "outside"),
        ({"max_grasp_retries": "1.5"}, "whole number"),
        ({"detumble_gain": "lots"}, "is not a number"),
        ({}, "needs name=value"),
    ):
        refused = computer.telecommand("set_parameter", arguments, now)
        assert not refused.accepted and refused.refusal == "arguments" and message in refused.reason
    assert computer.config.capture_speed_mps == 0.004  # a refused command changes nothing


def test_an_unplanned_contact_stops_the_arm_within_two_periods_and_says_what_touched() -> None:
    """Issue 18: the target drifting at 0.1 m/s into the unfolding arm (more than the dampers, which see the
    target as it is each period, can flee), in manual mode: nothing watches the approach ahead (autonomous, the
    approach's watch sees the drift coming and stands by). The contact skin feels it; the AMM aborts on it from
    whatever it was doing, within two control periods, and the arm is held where it felt it before any
    retreat."""
    run = capture_run("target.velocity=[0.0,-0.1,0.0]")
    run.run_until(run.in_state(amm.APPROACH), 2.0)
    assert run.computer.telecommand("set_mode", {"mode": "manual"}, run.time).accepted
    run.run_until(lambda: run.core.contact_events > 0, 10.0)
    touched = run.time  # the end of the period in which the simulator's bodies first touched
    period = run.computer.config.sample_time
    run.run_until(lambda: run.computer.mission.state == amm.ABORTING, 2 * period + 1e-9)
    fault = next(t for t in run.computer.mission.history if t.event == "unplanned_contact")
    assert fault.time <= touched + 2 * period + 1e-9 and fault.target == amm.ABORTING
    assert fault.reason.startswith("unplanned contact: the link_4 touched; stop")
    assert run.computer.contact_stop_until > run.time  # held where it was felt, the retreat after


def test_a_retreat_flies_only_a_path_checked_against_the_predicted_target() -> None:
    """An abort sent the instant close-in begins (no link delay): straight back 0.2 m, then the path to the
    stowed pose would take the gripper 12 mm from where the target will be 2 s into it (< 30 mm). The OBDH
    says so and retreats to the unfolded pose instead; nothing comes within d_uf, nothing touches."""
    scenario = load("capture", ("until=state:safe_hold", "relay.fixed_delay_s=0.0"))
    scenario.script.append({"when": "state:close_in", "command": "abort"})
    result = MissionRunner(scenario, 0.0).run()
    reasons = [p["reason"] for p in result.summary["phases"]]
    instead = next(r for r in reasons if r.startswith("retreat to the "))
    refused = "retreat to the unfolded pose instead: the path to the stowed pose: the gripper "
    assert instead.startswith(refused), instead
    assert result.summary["final_state"] == "safe_hold" and reasons[-1].endswith("from the unfolded pose")
    assert result.summary["min_distance_m"] >= 0.02 and result.summary["unplanned_contacts"] == 0
