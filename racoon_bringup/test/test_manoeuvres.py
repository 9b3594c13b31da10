"""The arm's test manoeuvres flown by the OBDH on the simulator, in process (racoon_bringup.runner; thesis
§5.5.2–5.5.3):
the unfold from the folded arm, the ring past its keep-out volumes, the line into the singularity, and
what a pause does to them. The reproductions (test_control_core) show the same paths fail without
the dampers; here they run inside the AMM, from the estimated state."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from racoon_bringup.runner import MissionRunner
from racoon_bringup.scenario import load
from racoon_obdh import amm
from racoon_obdh.control.constraints import DamperParameters
from racoon_obdh.onboard import THETA_1
from racoon_obdh.planning import manoeuvres
from racoon_obdh.planning.servicer_ik import ServicerIK
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics

FAR_TARGET = (-0.2, 8.0, 1.8)  # a checkout before the rendezvous: the target is far off
DAMPERS = DamperParameters()


def loop_at(joints: np.ndarray | None = None) -> MissionRunner:
    """The target far off, the mission never started (a checkout), the arm folded or at ``joints``."""
    overrides = [f"target.position={list(FAR_TARGET)}"]
    if joints is not None:
        overrides.append(f"dynamics.initial_joint_position={[float(x) for x in joints]}")
    loop = MissionRunner(load("capture", tuple(overrides)), None)
    loop.step()  # the OBDH knows the arm's pose from its first sensor frame
    return loop


def true_keep_out_distance(loop: MissionRunner, ik: ServicerIK, kinematics: ServicerKinematics) -> float:
    """The simulated arm's distance to the manoeuvre's keep-out volumes, which live in the OBDH's frame
    (the inertial frame at the system's centre of mass): the simulator's state shifted by its CoM."""
    q = loop.simulator.q.copy()
    q[:3] -= pin.centerOfMass(kinematics.model, kinematics.model.createData(), loop.simulator.q)
    kinematics.update(q)
    return min(point.distance for point in ik.control_points())


def fly(loop: MissionRunner, path: str, limit_s: float = 25.0) -> dict[str, list[float]]:
    decision = loop.computer.telecommand("manoeuvre", {"path": path}, loop.time)
    assert decision.accepted, decision.reason
    assert loop.computer.mission.state == amm.MANOEUVRE
    while loop.computer.manoeuvre is None:  # planned a few steps a period, the arm held
        loop.step()
        assert loop.computer.mission.state == amm.MANOEUVRE
    seen: dict[str, list[float]] = {"distance": [], "sigma": [], "error": [], "true_distance": []}
    kinematics = ServicerKinematics(loop.core.servicer)
    truth = ServicerIK(kinematics, loop.computer.manoeuvre.keep_out)
    end = loop.time + limit_s
    while loop.computer.mission.state == amm.MANOEUVRE:
        assert loop.time < end, f"the {path} manoeuvre did not end within {limit_s} s"
        loop.step()
        assert loop.report is not None
        seen["distance"].append(loop.report.min_distance_m)
        seen["sigma"].append(loop.report.min_singular_value)
        seen["error"].append(loop.report.position_error_m)
        if truth.obstacles:
            seen["true_distance"].append(true_keep_out_distance(loop, truth, kinematics))
    return seen


def test_unfold_from_the_folded_arm_ends_at_rest_at_the_unfolded_pose_in_station_keeping() -> None:
    loop = loop_at()
    fly(loop, "unfold")
    assert loop.computer.mission.state == amm.STATION_KEEPING
    last = loop.computer.mission.history[-1]
    assert last.event == "manoeuvre_done" and "unfold done" in last.reason
    assert np.degrees(np.abs(loop.simulator.joint_position - THETA_1).max()) < 0.5
    assert np.abs(loop.simulator.joint_velocity).max() < 0.01
    assert loop.loop.saturated_periods == 0


def test_the_ring_keeps_the_arm_off_its_keep_out_volumes() -> None:
    loop = loop_at(THETA_1)
    seen = fly(loop, "ring")
    assert [o.name for o in loop.computer.manoeuvre.keep_out] == ["sphere_A", "sphere_B", "cylinder_C"]
    # d_uf is the requirement (1e-6: numerical); the reference itself passes 5 mm into the volumes.
    assert min(seen["distance"]) >= DAMPERS.distance_unsafe - 1e-6
    assert min(seen["true_distance"]) >= DAMPERS.distance_unsafe - 1e-6  # the simulator's truth too
    assert loop.computer.mission.state == amm.STATION_KEEPING
    assert np.median(seen["error"]) < 0.1  # it followed the figure eight, not just stood still
    assert max(seen["error"][: len(seen["error"]) // 2]) > 0.005  # … and the dampers pushed it off the path


def test_the_line_into_the_singularity_keeps_the_smallest_singular_value_at_its_bound() -> None:
    loop = loop_at(THETA_1)
    seen = fly(loop, "line")
    sigmas = [s for s in seen["sigma"] if math.isfinite(s)]
    assert min(sigmas) >= DAMPERS.sigma_unsafe - 1e-6  # σ_uf, the requirement (1e-6: numerical)
    assert min(sigmas) < DAMPERS.sigma_influence  # the line did reach the influence zone
    assert loop.computer.mission.state == amm.STATION_KEEPING


def test_a_soft_stop_freezes_the_manoeuvre_and_the_resume_continues_it() -> None:
    loop = loop_at(THETA_1)
    assert loop.computer.telecommand("manoeuvre", {"path": "line"}, loop.time).accepted
    loop.run_until(lambda: loop.computer.manoeuvre_elapsed > 3.0, 5.0)
    assert loop.computer.telecommand("soft_stop", {}, loop.time).accepted
    frozen = loop.computer.manoeuvre_elapsed
    paused_at = loop.time
    loop.run_until(lambda: loop.time > paused_at + 2.0, 3.0)
    assert loop.computer.mission.state == amm.PAUSED and loop.computer.manoeuvre_elapsed == frozen
    assert np.abs(loop.simulator.joint_velocity).max() < 0.02  # held in place
    assert loop.computer.telecommand("resume", {}, loop.time).accepted
    loop.step()
    loop.step()
    assert loop.computer.mission.state == amm.MANOEUVRE
    assert frozen < loop.computer.manoeuvre_elapsed < frozen + 0.05  # on from where it stopped, not from 0
    loop.run_until(loop.in_state(amm.STATION_KEEPING), 15.0)


@pytest.mark.parametrize(("arguments", "reason"), [
    ({"path": "spiral"}, "manoeuvre needs path=unfold|ring|line"),
    ({}, "got nothing"),
    ({"path": "ring", "speed": "2"}, "and nothing else"),
])  # fmt: skip
def test_bad_manoeuvre_arguments_are_refused_with_the_reason(arguments: dict, reason: str) -> None:
    loop = loop_at()
    decision = loop.computer.telecommand("manoeuvre", arguments, loop.time)
    assert not decision.accepted and decision.refusal == "arguments" and reason in decision.reason
    assert loop.computer.mission.state == amm.STATION_KEEPING


def test_a_manoeuvre_is_refused_during_a_capture_and_before_any_sensor_frame() -> None:
    loop = MissionRunner(load("capture"), 0.0)
    loop.run_until(lambda: loop.computer.mission.state == amm.APPROACH, 1.0)  # the capture mission, started
    decision = loop.computer.telecommand("manoeuvre", {"path": "ring"}, loop.time)
    assert not decision.accepted and decision.refusal == "state" and "approach" in decision.reason
    fresh = MissionRunner(load("capture"), None)
    decision = fresh.computer.telecommand("manoeuvre", {"path": "ring"}, 0.0)
    assert not decision.accepted and "no sensor frame yet" in decision.reason


def test_every_manoeuvre_starts_where_the_arm_is() -> None:
    kinematics = ServicerKinematics()
    loop = loop_at(THETA_1)
    start = loop.computer.last_q
    for name in manoeuvres.MANOEUVRES:
        planned = manoeuvres.plan(name, kinematics, start, THETA_1, 4.0, 0.01)
        assert np.allclose(planned.reference.q[0], start)
        assert planned.reference.window(len(planned.reference.t) - 1, 20)[:, 7:].max() == 0.0  # at rest at the end


def test_the_plan_is_made_a_few_steps_a_period_with_the_arm_held() -> None:
    """No period carries the whole plan: planned at once, a ring's ~0.1 s would be ten late periods."""
    loop = loop_at(THETA_1)
    start = loop.computer.last_q.copy()
    steps = sum(1 for _ in manoeuvres.planning("ring", ServicerKinematics(), start, THETA_1, 4.0, 0.01))
    per_period = loop.computer.config.planning_steps_per_period
    periods = math.ceil((steps + 1) / per_period)  # the last step is the one that returns the manoeuvre
    assert periods > 10
    assert loop.computer.telecommand("manoeuvre", {"path": "ring"}, loop.time).accepted
    assert loop.computer.manoeuvre is None and loop.computer.planning is not None  # nothing planned yet
    for _ in range(periods - 1):
        loop.step()
        assert loop.computer.mission.state == amm.MANOEUVRE and loop.computer.manoeuvre is None
        assert np.abs(loop.simulator.joint_velocity).max() < 0.01  # held where the plan starts
    loop.step()
    planned = loop.computer.manoeuvre
    assert planned is not None and loop.computer.planning is None
    assert np.allclose(planned.reference.q[0], start)
    assert [o.name for o in loop.computer.keep_out.obstacles] == [o.name for o in planned.keep_out] != []
    loop.step()
    assert loop.computer.manoeuvre_elapsed == pytest.approx(0.0)  # flown from its start, the period after


KNOWN_KEYS = ("path", "mode", "linear", "angular", "frame", "duration", "capture_position_m", "link_timeout_s",
              "max_grasp_retries")  # fmt: skip
FUZZ_LOOP: list[MissionRunner] = []


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    command=st.one_of(st.sampled_from(amm.TELECOMMANDS), st.text(max_size=20)),
    arguments=st.dictionaries(st.one_of(st.sampled_from(KNOWN_KEYS), st.text(max_size=12)),
                              st.one_of(st.sampled_from(["ring", "line", "unfold", "manual", "tool", "0.3", "nan",
                                                         "1e309", "-1", "0,0,0.01", ""]), st.text(max_size=30)),
                              max_size=4),
)  # fmt: skip
def test_verified_telecommands_with_fuzzed_names_and_arguments_are_executed_or_refused_with_a_reason(
    command: str, arguments: dict[str, str]
) -> None:
    """Past the signature check (test_telecommands fuzzes that), what the operator may send reaches the
    OBDH's decoder and the AMM: every outcome is an accepted decision or a refusal with its reason, the
    state stays one of the AMM's, and the next control period still commands the arm."""
    if not FUZZ_LOOP:
        FUZZ_LOOP.append(loop_at(THETA_1))
    loop = FUZZ_LOOP[0]
    decision = loop.computer.telecommand(command, arguments, loop.time)
    assert decision.reason
    assert decision.accepted or decision.refusal in ("unknown", "arguments", "state")
    assert loop.computer.mission.state in amm.STATES
    loop.step()
    assert loop.report is not None and np.all(np.isfinite(loop.simulator.joint_position))
