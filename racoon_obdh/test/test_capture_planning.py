"""The capture planner (racoon_obdh.planning.capture_planning): a capture rehearsed on the predicted fixture path
goes only when it keeps every limit, and says which one it would break, where and when."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Generator

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.core import DynamicsConfig
from racoon_dynamics.models import ServicerModel, TargetModel, load_servicer, load_target
from racoon_obdh.onboard import THETA_1, THETA_CAPTURE, OnboardConfig
from racoon_obdh.planning.capture_planning import (
    BaseApproachLimits,
    BaseFlight,
    CapturePlanner,
    Closest,
    Rehearsal,
    RehearsalLimits,
    binding,
    plan_base_approach,
)
from racoon_obdh.planning.evasion import CentreOfMass
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.trajectories import CaptureErrors, Quintic
from racoon_obdh.target_estimation import TargetEstimator


@pytest.fixture(scope="module")
def servicer() -> ServicerModel:
    return load_servicer()


@pytest.fixture(scope="module")
def target() -> TargetModel:
    return load_target()


def unfolded(servicer: ServicerModel) -> np.ndarray:
    """The arm after the approach (θ0 → θ1 along the 4-s quintic, eq. 5.55; the base turns ~7.5° with it at zero
    momentum, eq. 5.5), in the OBDH's world: the servicer's centre of mass at the origin."""
    model, data = servicer.model, servicer.model.createData()
    kinematics = ServicerKinematics(servicer)
    q = pin.neutral(model)
    q[7:] = DynamicsConfig().initial_joint_position
    unfolding, dt = Quintic.between(q[7:].copy(), THETA_1, 4.0), 0.005
    for k in range(800):
        q[:3] -= pin.centerOfMass(model, data, q)
        kinematics.update(q)
        rate = unfolding(k * dt)[1]
        q = pin.integrate(model, q, np.concatenate([kinematics.base_velocity_map @ rate, rate]) * dt)
    q[7:] = THETA_1
    q[:3] -= pin.centerOfMass(model, data, q)
    return q


APPROACH_END_S = 4.3  # the default mission's wait begins then (start at 0.29 s, the 4-s unfolding)


def estimator_of(servicer: ServicerModel, target: TargetModel, omega_deg_s: tuple[float, float, float],
                 rpy_deg: tuple[float, float, float] | None = None) -> TargetEstimator:  # fmt: skip
    """An estimate that is the default scenario's target at t = 0 (the OBDH's world: the simulator's shifted to the
    servicer's centre of mass, the folded arm's), tumbling at ``omega_deg_s`` (body frame), almost certain."""
    config = DynamicsConfig()
    folded = pin.neutral(servicer.model)
    folded[7:] = config.initial_joint_position
    com = pin.centerOfMass(servicer.model, servicer.model.createData(), folded)
    rotation = pin.rpy.rpyToMatrix(*np.radians(rpy_deg or config.target_orientation_rpy_deg))
    estimator = TargetEstimator(target.capture_point, target.inertia)
    estimator.initialise(pin.SE3(rotation, np.array(config.target_position) - com), 0.0)
    estimator.filter.x[9:] = np.radians(omega_deg_s)
    estimator.filter.P = np.eye(12) * 1e-10
    return estimator


def rehearse(planner: CapturePlanner, q: np.ndarray, start_s: float, estimator: TargetEstimator,
             with_uncertainty: bool = False) -> tuple[Rehearsal, int]:  # fmt: skip
    """The whole rehearsal, and how many ``next`` it took."""
    steps = planner.rehearse(q, start_s, estimator.predict_motion, estimator.capture_motion,
                             estimator.target_sigma_m() if with_uncertainty else None)  # fmt: skip
    return run_to_the_end(steps)


def run_to_the_end(steps: Generator[None, None, Rehearsal]) -> tuple[Rehearsal, int]:
    calls = 0
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value, calls
        calls += 1


def planner_with(servicer: ServicerModel, target: TargetModel, **limits: float) -> CapturePlanner:
    return CapturePlanner(servicer, target.obstacles, OnboardConfig().capture_gains, RehearsalLimits(**limits))


DEFAULT_TUMBLE = DynamicsConfig().target_omega_deg_s


def test_the_default_tumble_rehearses_a_capture_that_keeps_every_limit(servicer, target) -> None:
    planner = planner_with(servicer, target)
    rehearsal, calls = rehearse(
        planner, unfolded(servicer), APPROACH_END_S, estimator_of(servicer, target, DEFAULT_TUMBLE)
    )
    assert rehearsal.capturable, rehearsal.reason
    assert rehearsal.reason.startswith("aligned in")
    limits = planner.limits
    # The flown capture of this tumble aligns in ~2.6 s and closes in in ~4.2 s (test_closed_loop).
    assert 1.0 < rehearsal.align_s < limits.align_within_s and 1.0 < rehearsal.close_in_s < limits.close_in_within_s
    assert rehearsal.min_margin_deg >= limits.reach_margin_deg
    assert rehearsal.min_singular_value >= limits.min_singular_value
    assert rehearsal.min_clearance_m >= limits.clearance_m
    assert 0.0 < rehearsal.max_torque_ratio <= limits.torque_fraction
    # A step per call after the prediction, up to the grasp's hold: bounded work for each ``next``.
    assert calls == rehearsal.steps + 1 < limits.steps + 1


@pytest.mark.parametrize(
    ("limit", "value", "reason"),
    [
        ("reach_margin_deg", 30.0, "would come within"),  # joints pass within 30 deg of a limit (24 deg measured)
        ("min_singular_value", 0.2, "would near a singularity"),  # sigma_min 0.12 on the way
        ("clearance_m", 0.3, "would pass"),  # a link passes ~170 mm from the bus
        ("align_within_s", 1.0, "not aligned within 1 s"),
        ("close_in_within_s", 1.0, "not within the capture tolerance within 1 s"),
        ("torque_fraction", 0.05, "of its torque limit"),  # ~24 % near the fixture
    ],
)
def test_each_limit_refuses_a_capture_that_would_break_it(servicer, target, limit: str, value: float,
                                                          reason: str) -> None:  # fmt: skip
    planner = planner_with(servicer, target, **{limit: value})
    rehearsal, _ = rehearse(planner, unfolded(servicer), APPROACH_END_S, estimator_of(servicer, target, DEFAULT_TUMBLE))
    assert not rehearsal.capturable
    assert reason in rehearsal.reason, rehearsal.reason
    assert " s into the " in rehearsal.reason or "within 1 s" in rehearsal.reason  # it says when


def test_the_fixture_leaving_reach_later_in_the_tumble_is_refused(servicer, target) -> None:
    """The default tumble, the capture started ~6 s late: the window has passed (rehearsed from the same pose every
    2 s: capturable from 2 to 6 s, not from 8 to 14; the flown capture runs joint 1 into its limit)."""
    planner = planner_with(servicer, target)
    rehearsal, _ = rehearse(planner, unfolded(servicer), 10.0, estimator_of(servicer, target, DEFAULT_TUMBLE))
    assert not rehearsal.capturable
    assert rehearsal.start_s == 10.0


def test_a_tumble_the_arm_cannot_follow_is_refused(servicer, target) -> None:
    fast = tuple(6.0 * np.array(DEFAULT_TUMBLE) / np.linalg.norm(DEFAULT_TUMBLE))  # 6 deg/s about the default axis
    rehearsal, _ = rehearse(planner_with(servicer, target), unfolded(servicer), APPROACH_END_S,
                            estimator_of(servicer, target, fast))  # fmt: skip
    assert not rehearsal.capturable
    assert re.fullmatch(r"joint \d would come within [\d.]+ deg of its limit [\d.]+ s into the align", rehearsal.reason)


def test_an_uncertain_prediction_needs_more_clearance(servicer, target) -> None:
    estimator = estimator_of(servicer, target, DEFAULT_TUMBLE)
    planner = planner_with(servicer, target)
    certain, _ = rehearse(planner, unfolded(servicer), APPROACH_END_S, estimator, with_uncertainty=True)
    assert certain.capturable, certain.reason
    estimator.filter.P[9:, 9:] = np.eye(3) * math.radians(1.0) ** 2  # the rate known to 1 deg/s
    uncertain, _ = rehearse(planner, unfolded(servicer), APPROACH_END_S, estimator, with_uncertainty=True)
    assert not uncertain.capturable and "would pass" in uncertain.reason, uncertain.reason


def test_the_clearance_needed_is_the_uncertainty_of_the_targets_point_nearest_the_arm(servicer, target) -> None:
    # σ by the lever of that point: none beyond the target's reach (2.6 m) lets the capture go (its clearance is
    # 170 mm at least); 100 mm a metre of lever stops it — any point of the bus or a panel is ≥ 0.4 m from the
    # target's centre, 3σ ≥ 120 mm more.
    estimator = estimator_of(servicer, target, DEFAULT_TUMBLE)
    planner = planner_with(servicer, target)

    def rehearsed(sigma_m):
        steps = planner.rehearse(unfolded(servicer), APPROACH_END_S, estimator.predict_motion, estimator.capture_motion,
                                 sigma_m)  # fmt: skip
        return run_to_the_end(steps)[0]

    levers: list[float] = []
    beyond = rehearsed(lambda _time, lever: levers.append(lever) or 0.03 * max(0.0, lever - 2.6))
    assert beyond.capturable, beyond.reason
    assert min(levers) > 0.4 and max(levers) < 2.6
    near = rehearsed(lambda _time, lever: 0.1 * lever)
    assert not near.capturable and "would pass" in near.reason, near.reason


def test_limits_are_checked(servicer, target) -> None:
    with pytest.raises(ValueError, match="step_s"):
        RehearsalLimits(step_s=0.0)
    with pytest.raises(ValueError, match="torque_fraction"):
        RehearsalLimits(torque_fraction=1.5)
    assert dataclasses.replace(RehearsalLimits(), step_s=0.1).steps == math.ceil(14.5 / 0.1 - 1e-9)


def test_a_window_closed_from_here_opens_from_a_standoff_a_joint_path_reaches(servicer, target) -> None:
    """At 12 s the default tumble has no window from the unfolded pose (rehearsed every second from 8 to 14 s: none);
    the planner's IK finds the joints at the standoff where the fixture will be 4 s later, the quintic there clears
    the target, and the capture rehearsed from there holds (from 11 s on; at 8–10 s joint 1 would near its limit)."""
    planner, q = planner_with(servicer, target), unfolded(servicer)
    estimator = estimator_of(servicer, target, DEFAULT_TUMBLE)
    here, _ = rehearse(planner, q, 12.0, estimator)
    assert not here.capturable
    there, _ = run_to_the_end(planner.reposition(q, 12.0, estimator.predict_motion, estimator.capture_motion))
    assert there.capturable, there.reason
    assert there.reason.startswith("a 4-s joint path to the standoff, then aligned in ")
    assert there.start_s == 12.0 and there.reposition is not None and there.reposition.duration == 4.0
    np.testing.assert_allclose(there.reposition(0.0)[0], q[7:], atol=1e-12)  # from where the arm waits
    assert there.align_s < 1.0  # the path ends on the approach axis: little left to align


def test_a_fixture_on_the_far_side_has_no_standoff_in_reach(servicer, target) -> None:
    rpy = np.add(DynamicsConfig().target_orientation_rpy_deg, (0.0, 0.0, 180.0))  # the fixture faces away
    estimator = estimator_of(servicer, target, (0.0, 0.0, 0.0), tuple(rpy))
    planner = planner_with(servicer, target)
    there, _ = run_to_the_end(planner.reposition(unfolded(servicer), APPROACH_END_S, estimator.predict_motion,
                                                 estimator.capture_motion))  # fmt: skip
    assert not there.capturable and there.reposition is None
    assert there.reason == "no joints put the tool at the standoff"  # the IK stalls, the arm stretched


# A near-static target turned ~25° from the default (a `near` campaign sample, seed 3, run 3): its fixture's
# approach axis is 69° from the waiting tool's, and neither the unfolded pose nor a joint path to the standoff
# reaches it (σ_min 0.02 on the way; the IK stalls).
TURNED_RPY = (-172.65697064333503, 4.473630085319329, 114.08958798658672)
TURNED_TUMBLE = (-0.1301169253492289, 0.014526012127390318, -0.10215178871417586)
SLOW_ACCELERATION = 0.8 * 20.0 / 522.0  # 80 % of 20 N on the 522-kg servicer
SLOW_TURN = 0.5 * 2.0 / 155.0  # half the wheels' 2 N·m on its largest inertia [rad/s²]


def base_approach(servicer: ServicerModel, planner: CapturePlanner, q: np.ndarray, start_s: float,
                  estimator: TargetEstimator, arrive_after_s: float = 0.0, **limits: float
                  ) -> BaseFlight | str:  # fmt: skip
    planner.kinematics.update(q)
    centre = pin.centerOfMass(servicer.model, servicer.model.createData(), q)
    flight, _ = run_to_the_end(plan_base_approach(planner.kinematics.tool_pose().copy(), centre,
                                                  pin.XYZQUATToSE3(q[:7]).rotation, start_s,
                                                  estimator.predict_motion, estimator.capture_motion,
                                                  OnboardConfig().capture_gains, SLOW_ACCELERATION, SLOW_TURN,
                                                  BaseApproachLimits(**limits), arrive_after_s))  # fmt: skip
    return flight


def carried(servicer: ServicerModel, q: np.ndarray, flight: BaseFlight) -> np.ndarray:
    """``q`` moved as the whole servicer by the flight: turned about its centre of mass, that carried by the shift."""
    model, data = servicer.model, servicer.model.createData()
    centre = pin.centerOfMass(model, data, q).copy()
    moved = q.copy()
    moved[3:7] = pin.Quaternion(pin.exp3(flight.turn) @ pin.XYZQUATToSE3(q[:7]).rotation).coeffs()
    moved[:3] = 0.0
    moved[:3] = centre + flight.shift - pin.centerOfMass(model, data, moved)
    return moved


def test_a_base_approach_lands_the_tool_on_the_fixtures_approach_axis(servicer, target) -> None:
    """The whole servicer turned and carried, the arm held: where the flight ends (the prediction exact here), the
    waiting tool's approach axis is the fixture's and the tool is on it, between the standoff and 0.3 m beyond
    (≤ 1e-6 m, 1e-5 deg); rest to rest in both quintics, within the accelerations it was planned for."""
    planner, q = planner_with(servicer, target), unfolded(servicer)
    estimator = estimator_of(servicer, target, TURNED_TUMBLE, TURNED_RPY)
    flight = base_approach(servicer, planner, q, APPROACH_END_S, estimator)
    assert isinstance(flight, BaseFlight), flight
    assert math.degrees(float(np.linalg.norm(flight.turn))) > 10.0
    for quintic, limit in ((flight.path, SLOW_ACCELERATION), (flight.spin, SLOW_TURN)):
        _, start_rate, start_acceleration = quintic(0.0)
        _, end_rate, end_acceleration = quintic(quintic.duration)
        assert np.abs(np.concatenate([start_rate, start_acceleration, end_rate, end_acceleration])).max() < 1e-9
        peak = max(np.linalg.norm(quintic(t)[2]) for t in np.linspace(0.0, quintic.duration, 2001))
        assert peak <= limit * (1 + 1e-6)
    planner.kinematics.update(carried(servicer, q, flight))
    tool = planner.kinematics.tool_pose()
    ((pose, twist),) = estimator.predict_motion([flight.end_s])
    capture, _ = estimator.capture_motion(pose, twist)
    errors = CaptureErrors.of(tool, capture, OnboardConfig().capture_gains.approach_axis)
    assert errors.lateral < 1e-6 and errors.axis_angle_deg < 1e-5  # (acos near 1 resolves ~1e-6 deg in float64)
    assert 0.15 - 1e-6 <= -errors.offset[2] <= 0.45 + 1e-6


def test_a_base_approach_then_a_joint_path_to_the_capture_pose_opens_a_window_no_pose_of_the_arm_has(
        servicer, target) -> None:  # fmt: skip
    """The OBDH's base approach: the flight planned for the tool where the joint path to the capture pose after it
    leaves it (zero momentum: the path moves the servicer the same wherever it flew), and the capture from there
    holds, well conditioned, where neither the unfolded arm nor a joint path alone has one."""
    planner, q = planner_with(servicer, target), unfolded(servicer)
    estimator = estimator_of(servicer, target, TURNED_TUMBLE, TURNED_RPY)
    here, _ = rehearse(planner, q, APPROACH_END_S, estimator)
    assert not here.capturable and "singularity" in here.reason
    there, _ = run_to_the_end(planner.reposition(q, APPROACH_END_S, estimator.predict_motion,
                                                 estimator.capture_motion))  # fmt: skip
    assert not there.capturable
    path, dt = Quintic.between(q[7:].copy(), THETA_CAPTURE, 6.0), 0.05
    posed = q.copy()
    for k in range(120):
        posed = planner.advance(posed, path((k + 0.5) * dt)[1], dt)
    posed[7:] = THETA_CAPTURE
    flight = base_approach(servicer, planner, posed, APPROACH_END_S, estimator, arrive_after_s=6.0)
    assert isinstance(flight, BaseFlight), flight
    # The OBDH flies first, then the path: the same configuration (zero momentum is invariant under the rigid
    # motion; ≤ 1e-9 m and rad, round-off).
    flown = carried(servicer, q, flight)
    for k in range(120):
        flown = planner.advance(flown, path((k + 0.5) * dt)[1], dt)
    flown[7:] = THETA_CAPTURE
    expected = carried(servicer, posed, flight)
    np.testing.assert_allclose(flown[:3], expected[:3], atol=1e-9)
    error = pin.log3(pin.XYZQUATToSE3(flown[:7]).rotation.T @ pin.XYZQUATToSE3(expected[:7]).rotation)
    assert float(np.linalg.norm(error)) < 1e-9
    after, _ = rehearse(planner, expected, flight.end_s + 6.0, estimator)
    assert after.capturable, after.reason
    assert after.min_singular_value >= 0.1 and after.min_margin_deg >= 20.0


def test_a_base_flight_flown_period_by_period_ends_at_rest_where_it_was_planned(servicer, target) -> None:
    """The force held each 10-ms period (``BaseFlight.force``) is what the dynamics applies and the OBDH
    dead-reckons (``CentreOfMass``): the centre of mass ends ``shift`` away (≤ 1e-6 m) and at rest (≤ 1e-9 m/s).
    The torque (``BaseFlight.torque``) turns a rigid body of the servicer's inertia, from the attitude and rate it
    has, onto the turn: within 1e-3 deg and 1e-5 rad/s 2 s after the end, within 80 % of the wheels' 2 N·m."""
    planner = planner_with(servicer, target)
    estimator = estimator_of(servicer, target, TURNED_TUMBLE, TURNED_RPY)
    flight = base_approach(servicer, planner, unfolded(servicer), APPROACH_END_S, estimator)
    assert isinstance(flight, BaseFlight)
    centre, dt = CentreOfMass(522.0), 0.01
    for k in range(math.ceil(flight.path.duration / dt - 1e-9)):
        force = flight.force(flight.start_s + k * dt, dt, centre.mass, centre.velocity)
        assert np.linalg.norm(force) <= 0.8 * 20.0 * (1 + 1e-6)
        centre.advance(force, dt)
    np.testing.assert_allclose(centre.position, flight.shift, atol=1e-6)
    np.testing.assert_allclose(centre.velocity, 0.0, atol=1e-9)
    # A period the thrust missed (a late command: the dynamics applies none) is made up by the next: at rest all
    # the same, short of the shift by what the missed velocity change would have moved it (< 1 mm).
    centre = CentreOfMass(522.0)
    for k in range(math.ceil(flight.path.duration / dt - 1e-9)):
        force = flight.force(flight.start_s + k * dt, dt, centre.mass, centre.velocity)
        centre.advance(np.zeros(3) if k == 200 else force, dt)
    np.testing.assert_allclose(centre.velocity, 0.0, atol=1e-9)
    assert 1e-7 < float(np.linalg.norm(centre.position - flight.shift)) < 1e-3
    inertia = np.diag([154.3, 154.8, 120.5])  # the servicer's, arm unfolded [kg·m²]
    rotation, rate, peak = flight.start_rotation.copy(), np.zeros(3), 0.0
    for k in range(math.ceil((flight.path.duration + 2.0) / dt)):
        torque = flight.torque(flight.start_s + k * dt, inertia, rotation, rate)
        peak = max(peak, float(np.abs(torque).max()))
        for _ in range(10):  # the torque held over the period, 1-ms steps
            rate = rate + np.linalg.solve(inertia, torque - np.cross(rate, inertia @ rate)) * 1e-3
            rotation = pin.exp3(rate * 1e-3) @ rotation
    assert peak <= 0.8 * 2.0
    error = pin.log3(flight.rotation(flight.end_s) @ rotation.T)
    assert math.degrees(float(np.linalg.norm(error))) < 1e-3 and float(np.linalg.norm(rate)) < 1e-5


def test_a_base_approach_beyond_its_bounds_is_refused(servicer, target) -> None:
    rpy = np.add(DynamicsConfig().target_orientation_rpy_deg, (0.0, 0.0, 180.0))  # the fixture faces away
    estimator = estimator_of(servicer, target, (0.0, 0.0, 0.0), tuple(rpy))
    planner = planner_with(servicer, target)
    flight = base_approach(servicer, planner, unfolded(servicer), APPROACH_END_S, estimator)
    assert isinstance(flight, str), flight
    match = re.match(
        r"the base would have to fly ([\d.]+) m and turn (\d+) deg at least, in [\d.]+ s at most \(> 2.5 m or 90 deg",
        flight,
    )
    assert match is not None and (float(match.group(1)) > 2.5 or int(match.group(2)) > 90), flight


def test_a_rehearsal_keeps_the_centre_of_mass_where_it_is(servicer, target) -> None:
    """Servicer and target moved together (the base flown before): the same capture, the same verdict."""
    planner, q = planner_with(servicer, target), unfolded(servicer)
    estimator = estimator_of(servicer, target, DEFAULT_TUMBLE)
    here, _ = rehearse(planner, q, APPROACH_END_S, estimator)
    offset = np.array([0.4, -0.3, 0.2])
    moved = q.copy()
    moved[:3] += offset
    estimator.filter.x[:3] += offset
    there, _ = rehearse(planner, moved, APPROACH_END_S, estimator)
    assert here.capturable and there.capturable
    assert there.align_s == here.align_s and there.close_in_s == here.close_in_s
    assert abs(there.min_clearance_m - here.min_clearance_m) < 1e-6


def test_the_pair_checked_is_the_one_that_misses_its_margin_most_not_the_closest() -> None:
    # The gripper 60 mm from the bus, 0.6 m from the target's centre; a link 70 mm from a panel's tip 2.6 m out. At
    # 30 mm and 10 mm a metre of lever the link needs 56 mm (14 to spare), the gripper 36 mm (24 to spare).
    pairs = [Closest(0.060, "gripper", "bus", 0.6), Closest(0.070, "link_4", "panel left", 2.6)]
    assert binding(pairs).link == "gripper"
    assert binding(pairs, lambda lever: 0.03 + 0.01 * lever).link == "link_4"
