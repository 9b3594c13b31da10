"""The OBDH's period loop on the simulator, no ROS: from the folded arm to the grasp and the detumble,
and what the operator and the guards do to it (manual mode, a lost track, failed grasps)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.commands import ValidCommand
from racoon_dynamics.core import DynamicsConfig, DynamicsCore, PeriodResult
from racoon_obdh import amm
from racoon_obdh.onboard import OnboardComputer, OnboardConfig, PeriodReport, Readings
from racoon_obdh.teleop import TeleopTwist


class Loop:
    """The simulator and the OBDH, one control period at a time (what the two nodes do over DDS)."""

    def __init__(self, dynamics: DynamicsConfig | None = None, start_at: float | None = 0.0,
                 config: OnboardConfig | None = None) -> None:  # fmt: skip
        """``start_at``: when the operator's start telecommand comes (None: never)."""
        self.core = DynamicsCore(dynamics or DynamicsConfig(flying_mode="free_flying"))
        self.sim = self.core.simulator
        self.computer = OnboardComputer(self.core.servicer, self.core.target, config)
        self.result = self.core.advance_period()
        self.report: PeriodReport | None = None
        self.navigation_blocked = False
        self.saturated = 0
        self.min_distance = math.inf
        self.grasp = None
        self.start_at = start_at
        self.started = False
        self._start_when_due()

    def _start_when_due(self) -> None:
        if not self.started and self.start_at is not None and self.sim.time >= self.start_at - 1e-9:
            self.computer.start(self.sim.time)
            self.started = True

    def readings(self, result: PeriodResult) -> Readings:
        navigation = None if result.navigation is None or self.navigation_blocked else result.navigation.pose_in_base
        return Readings(result.joints.position, result.joints.velocity, result.attitude.rotation,
                        result.attitude.rate_body, navigation, self.sim.attached,
                        sun_in_base=result.sun_in_base)  # fmt: skip

    def step(self) -> None:
        self._start_when_due()
        command, self.report = self.computer.step(self.sim.time, self.readings(self.result))
        self.core.receive_command(ValidCommand(command.joint_torque, command.gripper, command.base_wrench))
        self.result = self.core.advance_period()
        self.saturated += int(np.any(self.sim.applied.saturated))
        if not self.sim.attached:
            self.min_distance = min(self.min_distance, self.result.collisions.min_distance)
        if self.result.grasp is not None and self.result.grasp.captured:
            self.grasp = self.result.grasp

    def run_until(self, done: Callable[[], bool], limit_s: float) -> None:
        end = self.sim.time + limit_s
        while not done():
            assert self.sim.time < end, f"not done within {limit_s} s; state {self.computer.mission.state}"
            self.step()

    def in_state(self, state: str) -> Callable[[], bool]:
        return lambda: self.computer.mission.state == state

    @property
    def target_rate_deg_s(self) -> float:
        return math.degrees(float(np.linalg.norm(self.sim.target_twist_world()[3:])))


@pytest.fixture(scope="module")
def mission() -> Loop:
    loop = Loop()
    loop.run_until(loop.in_state(amm.STABILISATION), 40.0)
    loop.capture_time = loop.sim.time
    loop.run_until(lambda: loop.sim.time > loop.capture_time + 60.0 or loop.target_rate_deg_s < 0.05, 60.0)
    loop.stabilised_after = loop.sim.time - loop.capture_time
    loop.run_until(loop.in_state(amm.COMPLETE), 60.0)
    return loop


def test_the_mission_runs_approach_align_close_in_capture_stabilisation_complete(mission: Loop) -> None:
    states = [t.target for t in mission.computer.mission.history]
    assert states == [amm.APPROACH, amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE, amm.STABILISATION, amm.COMPLETE]
    assert all(t.reason for t in mission.computer.mission.history)
    assert mission.sim.attached and mission.grasp is not None


def test_the_grasp_meets_the_capture_tolerances_from_estimated_state(mission: Loop) -> None:
    # Measured by the simulator (ground truth) while the OBDH saw only noisy, dropping sensors.
    assert mission.grasp.position_error_m <= 0.005
    assert mission.grasp.orientation_error_deg <= 1.0
    assert mission.grasp.relative_speed_mps <= 0.005


def test_no_torque_saturation_and_no_contact(mission: Loop) -> None:
    assert mission.saturated == 0  # the NMPC (and the compound hold) kept every request inside the limits
    assert mission.min_distance >= 0.02  # d_uf: links, servicer bus, target bus and panels never closer


def test_the_compound_is_detumbled_within_60_s_of_the_capture(mission: Loop) -> None:
    assert mission.stabilised_after < 60.0
    assert mission.target_rate_deg_s < 0.05
    assert np.abs(mission.sim.joint_velocity).max() < 1e-3  # held as one body


def test_the_compound_hold_without_the_target_model_would_not_detumble() -> None:
    """The hold's feedback linearisation must know the target is on the wrist: give it the bare arm instead."""
    loop = Loop()
    loop.run_until(loop.in_state(amm.STABILISATION), 40.0)
    loop.computer.compound = loop.computer.servicer.model
    loop.computer.compound_data = loop.computer.servicer.model.createData()
    start = loop.sim.time
    loop.run_until(lambda: loop.sim.time > start + 15.0, 20.0)
    assert loop.target_rate_deg_s > 0.05 or loop.saturated > 0


@pytest.fixture(scope="module")
def tracking() -> Loop:
    loop = Loop()
    loop.run_until(loop.in_state(amm.ALIGN), 10.0)
    return loop


def test_manual_mode_moves_the_tool_by_the_operators_twist_then_stops(tracking: Loop) -> None:
    loop, computer = tracking, tracking.computer
    assert computer.telecommand("set_mode", {"mode": "manual"}, loop.sim.time).accepted
    refused = computer.telecommand("teleop", {"linear": "0.2,0,0"}, loop.sim.time)
    assert not refused.accepted and refused.refusal == "arguments" and "exceeds the manual-mode limit" in refused.reason
    start = loop.sim.tool_pose().translation.copy()
    backward = TeleopTwist(np.array([0.0, 0.0, -0.03]), np.zeros(3), "tool", 1.0)
    assert computer.telecommand("teleop", dict(a.split("=") for a in backward.arguments()), loop.sim.time).accepted
    axis = loop.sim.tool_pose().rotation[:, 2]
    loop.run_until(lambda: loop.sim.time > computer.teleop_until + 1.0, 5.0)
    moved = loop.sim.tool_pose().translation - start
    assert moved @ axis == pytest.approx(-0.03, abs=0.008)  # 3 cm/s for 1 s, back along the approach axis
    assert np.linalg.norm(moved - (moved @ axis) * axis) < 0.01  # and little else
    assert np.linalg.norm(loop.sim.tool_twist_world()[:3]) < 0.002  # the dead man: no twist, no motion
    assert computer.mission.state == amm.ALIGN  # autonomous progress no longer moves the sub-states


def test_a_manual_stroke_with_a_joint_at_its_limit_goes_where_the_operator_pushed() -> None:
    """Issue 17: backing the tool along its z from where that drives joint 6 into its limit (+120°) after
    0.3 s. The NMPC's joint limits hold joint 6 and the other joints kept their shares of the twist: the
    stroke went sideways by a third of its travel (0.34 measured; 0.5–0.6 in the console test's close-in
    pose). The planner now leaves joint 6's share to the other joints: ≤ 10 % sideways, ±15 % travel."""
    pose = tuple(np.radians([-20.0, 50.0, 20.0, 80.0, -15.0, 119.0, 0.0]))
    loop = Loop(config=OnboardConfig(unfolded_pose=pose))
    loop.run_until(loop.in_state(amm.ALIGN), 10.0)
    computer = loop.computer
    assert computer.telecommand("set_mode", {"mode": "manual"}, loop.sim.time).accepted
    start = loop.sim.tool_pose().copy()
    back = TeleopTwist(np.array([0.0, 0.0, -0.03]), np.zeros(3), "tool", 1.0)
    assert computer.telecommand("teleop", dict(a.split("=") for a in back.arguments()), loop.sim.time).accepted
    loop.run_until(lambda: loop.sim.time > computer.teleop_until + 1.0, 5.0)
    upper = loop.core.servicer.position_upper[5]
    assert math.degrees(upper - loop.sim.joint_position[5]) < 0.1  # the premise: joint 6 ran into its limit
    moved = loop.sim.tool_pose().translation - start.translation
    along = float(moved @ start.rotation[:, 2])
    assert -0.03 * 1.15 <= along <= -0.03 * 0.85  # the commanded travel: 0.03 m/s for the twist's 1 s
    assert np.linalg.norm(moved - along * start.rotation[:, 2]) <= 0.1 * abs(along)
    assert np.linalg.norm(loop.sim.tool_twist_world()[:3]) < 0.002


def test_manual_mode_keeps_the_anti_collision_constraints(tracking: Loop) -> None:
    loop, computer = tracking, tracking.computer
    computer.telecommand("set_mode", {"mode": "manual"}, loop.sim.time)
    forward = {"linear": "0,0,0.05", "frame": "tool", "duration": "2"}  # straight at the target's bus
    for _ in range(3):
        assert computer.telecommand("teleop", forward, loop.sim.time).accepted
        loop.run_until(lambda: loop.sim.time > computer.teleop_until - 0.01, 3.0)
    assert loop.min_distance >= 0.02  # 30 cm asked for; the dampers stopped the arm short of d_uf
    assert not loop.sim.attached


def test_a_fixture_tumbling_out_of_reach_aborts_the_mission_with_the_reason() -> None:
    # Started 3 s late, the default tumble carries the fixture towards joint 1's limit during close-in.
    loop = Loop(start_at=3.04)
    loop.run_until(loop.in_state(amm.ABORTING), 25.0)
    computer = loop.computer
    last = computer.mission.history[-1]
    assert last.event == "out_of_reach" and last.source == amm.CLOSE_IN
    assert "capture point out of reach: joint 1 within" in last.reason
    # First straight back from the fixture, by the whole back-off distance (speed × duration: 0.2 m) even with
    # joint 1 near its limit, then the retreat to the stowed pose, then safe hold.
    start = loop.sim.tool_pose().copy()
    away = -start.rotation[:, computer.config.capture_gains.approach_axis]
    loop.run_until(lambda: computer.backoff_until == -math.inf, 2 * computer.config.backoff_duration + 0.1)
    backed = float((loop.sim.tool_pose().translation - start.translation) @ away)
    assert backed >= computer.config.backoff_speed_mps * computer.config.backoff_duration, backed
    loop.run_until(loop.in_state(amm.SAFE_HOLD), 15.0)
    assert loop.min_distance > 0.02


def test_a_lost_track_holds_and_the_track_coming_back_resumes() -> None:
    loop = Loop()
    loop.run_until(loop.in_state(amm.ALIGN), 10.0)
    loop.navigation_blocked = True
    loop.run_until(loop.in_state(amm.HOLD), 3.0)
    assert loop.computer.mission.history[-1].reason == "target track lost"
    loop.navigation_blocked = False
    loop.run_until(lambda: loop.computer.mission.state in (amm.ALIGN, amm.CLOSE_IN), 2.0)
    assert loop.computer.mission.history[-1].event == "guards_clear"


def test_an_eclipse_while_tracking_holds_with_the_reason_and_sunlight_resumes() -> None:
    # Align starts at 4 s (the unfolding's end); the Earth's shadow from 4.5 to 6.5 s.
    loop = Loop(DynamicsConfig(flying_mode="free_flying", eclipses="4.5:6.5"))
    loop.run_until(loop.in_state(amm.HOLD), 6.0)
    hold = loop.computer.mission.history[-1]
    assert hold.source == amm.ALIGN and hold.reason == "target not lit: the servicer is in the Earth's shadow"
    assert 4.5 <= hold.time < 4.6  # the first dark period, not the track timeout 2 s later
    loop.run_until(lambda: loop.computer.mission.state in (amm.ALIGN, amm.CLOSE_IN), 3.0)
    resumed = loop.computer.mission.history[-1]
    assert resumed.event == "guards_clear" and 6.5 <= resumed.time < 6.7


def test_the_sun_behind_the_target_is_a_lighting_problem_only_while_tracking(tracking: Loop) -> None:
    loop, computer = tracking, tracking.computer
    base = pin.XYZQUATToSE3(computer.last_q[:7])
    target = computer.target_estimate(loop.sim.time)[0].translation
    behind = base.rotation.T @ (target - base.translation) / np.linalg.norm(target - base.translation)
    problem = computer.lighting_problem(loop.sim.time, base, behind)  # the camera would look into the sun
    assert problem is not None and problem.startswith("the sun at a phase angle of 180 deg (> 90)")
    assert computer.lighting_problem(loop.sim.time, base, -behind) is None  # the sun behind the camera
    assert computer.lighting_problem(loop.sim.time, base, None) is None  # no sun sensor: not judged


def test_a_link_lost_past_its_timeout_holds_until_it_is_back(tracking: Loop) -> None:
    loop, computer = tracking, tracking.computer
    computer.set_link(False, 4.0)  # within the 5 s timeout: carry on
    loop.step()
    assert computer.mission.state != amm.HOLD
    computer.set_link(False, 5.5)
    loop.step()
    assert computer.mission.state == amm.HOLD
    assert "link lost for 5.5 s" in computer.mission.history[-1].reason
    computer.set_link(True, 0.0)
    loop.step()
    assert computer.mission.state in (amm.ALIGN, amm.CLOSE_IN)


def test_failed_grasps_are_retried_then_the_mission_ends_in_safe_hold() -> None:
    # A simulator whose fixture can never latch (tolerance 1 µm): every closing is a miss.
    loop = Loop(DynamicsConfig(flying_mode="free_flying", capture_position_m=1e-6))
    loop.run_until(loop.in_state(amm.SAFE_HOLD), 60.0)
    events = [t.event for t in loop.computer.mission.history]
    assert events.count("grasp_failed") == 3  # the first try and two retries
    assert "3 failed grasps (> 2 retries)" in loop.computer.mission.history[-1].reason
    assert loop.core.grasp_attempts == 3 and not loop.sim.attached
    assert loop.min_distance >= 0.02


def test_configuration_values_are_checked() -> None:
    with pytest.raises(ValueError, match="track_timeout_s must be a finite number > 0"):
        OnboardConfig(track_timeout_s=0.0)
    with pytest.raises(ValueError, match="unfolded_pose must be 7 finite joint angles"):
        OnboardConfig(unfolded_pose=(0.0, 1.0))
    with pytest.raises(ValueError, match="max_grasp_retries must be ≥ 0"):
        OnboardConfig(max_grasp_retries=-1)


def test_in_flight_parameters_are_checked_then_applied(tracking: Loop) -> None:
    computer, now = tracking.computer, tracking.sim.time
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
