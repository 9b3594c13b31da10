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
from racoon_obdh.onboard import THETA_1, OnboardConfig
from racoon_obdh.planning.capture_planning import CapturePlanner, Rehearsal, RehearsalLimits
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.trajectories import Quintic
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
                             estimator.fixture_sigma_m() if with_uncertainty else None)  # fmt: skip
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
