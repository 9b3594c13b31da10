"""The base's evasion (racoon_obdh.planning.evasion): dead reckoning, the flight to rest, the look ahead."""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.models import load_target
from racoon_obdh.planning.evasion import (
    CentreOfMass,
    Course,
    base_wrench,
    bounding_radius,
    collision_course,
    evasion_force,
    evasion_goal,
    target_radius,
)
from racoon_obdh.target_estimation import PointUncertainty

MASS = 522.0  # [kg] the servicer
FORCE_LIMIT = 20.0  # [N]


def test_dead_reckoning_is_exact_for_a_constant_force() -> None:
    centre = CentreOfMass(MASS, np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.1, 0.0]))
    force = np.array([5.0, -2.0, 1.0])
    for _ in range(100):
        centre.advance(force, 0.01)
    acceleration = force / MASS
    np.testing.assert_allclose(centre.position, np.array([1.0, 0.1, 0.0]) + 0.5 * acceleration, atol=1e-12)
    np.testing.assert_allclose(centre.velocity, np.array([0.0, 0.1, 0.0]) + acceleration, atol=1e-12)


@pytest.mark.parametrize("start_velocity", [np.zeros(3), np.array([0.05, -0.02, 0.0])])
def test_the_evasion_flies_the_centre_of_mass_to_rest_at_its_goal_within_the_thrust(start_velocity) -> None:
    goal = np.array([-1.2, 1.6, 0.5])
    centre = CentreOfMass(MASS, np.zeros(3), start_velocity.copy())
    overshoot, largest = 0.0, 0.0
    direction = goal / np.linalg.norm(goal)
    for _ in range(6000):  # 60 s at the control period
        force = evasion_force(goal - centre.position, centre.velocity, MASS, FORCE_LIMIT, 0.5)
        largest = max(largest, float(np.linalg.norm(force)))
        centre.advance(force, 0.01)
        overshoot = max(overshoot, float((centre.position - goal) @ direction))
    assert largest <= FORCE_LIMIT + 1e-9  # no axis of the base's thrusters is ever clipped
    np.testing.assert_allclose(centre.position, goal, atol=0.01)
    assert np.linalg.norm(centre.velocity) < 1e-3 and overshoot < 0.01


def test_the_wrench_pushes_the_centre_of_mass_without_turning_the_servicer() -> None:
    rotation = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)
    centre_in_base = np.array([0.02, -0.05, 0.04])
    wrench, applied = base_wrench(np.array([12.0, -9.0, 4.0]), rotation, centre_in_base, 2.0)
    force, torque = wrench[:3], wrench[3:]
    np.testing.assert_allclose(torque - np.cross(centre_in_base, force), 0.0, atol=1e-12)  # none about the CoM
    np.testing.assert_allclose(rotation @ force, applied, atol=1e-12)
    # Far from the centre of mass the torque it takes is scaled into the wheels' limit, force and torque as one.
    wrench, applied = base_wrench(np.array([20.0, 0.0, 0.0]), np.eye(3), np.array([0.0, 0.5, 0.0]), 2.0)
    assert np.abs(wrench[3:]).max() == pytest.approx(2.0) and applied[0] == pytest.approx(4.0)


def test_the_goal_is_out_of_the_bounding_spheres_reach_straight_away_from_the_target() -> None:
    goal = evasion_goal(np.array([0.0, 0.0, 0.0]), np.array([0.0, 1.0, 2.0]), 3.8, 0.3)
    assert np.linalg.norm(goal - [0.0, 1.0, 2.0]) == pytest.approx(4.1)
    np.testing.assert_allclose(np.cross(goal, [0.0, 1.0, 2.0]), 0.0, atol=1e-12)  # along the line of centres
    far = np.array([0.0, -5.0, 0.0])
    np.testing.assert_allclose(evasion_goal(far, np.zeros(3), 3.8, 0.3), far)  # out of reach already: stay


def test_the_target_reaches_as_far_as_its_panels_corners() -> None:
    # Panels 0.8 × 2.0 m, centred 1.5 m out: their far corners at √(0.4² + 2.5² + 0.01²) = 2.53 m, within the bound.
    reach = target_radius(load_target().obstacles)
    assert 2.53 < reach < 2.6
    box = coal.Box(1.0, 1.0, 1.0)
    assert bounding_radius([(box, pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.0])))], np.zeros(3)) == pytest.approx(
        2.0 + np.sqrt(3) / 2
    )


@dataclass(frozen=True)
class Shape:
    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3


def test_the_look_ahead_finds_the_first_instant_a_part_comes_too_close_one_instant_a_step() -> None:
    # A 1-m cube (the servicer) at the origin; a 0.2-m cube (the target) flying at it along x from 3 m, 0.1 m/s.
    servicer = [(coal.Box(1.0, 1.0, 1.0), pin.SE3.Identity(), "base")]
    target = [Shape("panel_left", coal.Box(0.2, 0.2, 0.2), pin.SE3.Identity())]
    times = np.arange(0.5, 30.01, 0.5)
    poses = [pin.SE3(np.eye(3), np.array([3.0 - 0.1 * t, 0.0, 0.0])) for t in times]
    look = collision_course(servicer, target, iter(poses), list(times), 0.06)
    steps = 0
    with pytest.raises(StopIteration) as done:
        while True:
            next(look)
            steps += 1
    # The gap is 3 − 0.1 t − 0.6: below 60 mm first at t = 23.5 s (50 mm), the 47th instant.
    course: Course = done.value.value
    assert course.time == pytest.approx(23.5) and course.gap_m == pytest.approx(0.05, abs=1e-6)
    assert (course.body, course.part) == ("base", "panel left") and steps == 46
    # Passing 0.5 m beside it instead: no course.
    beside = [pin.SE3(np.eye(3), np.array([3.0 - 0.1 * t, 1.1, 0.0])) for t in times]
    look = collision_course(servicer, target, iter(beside), list(times), 0.03)
    with pytest.raises(StopIteration) as done:
        while True:
            next(look)
    assert done.value.value is None


def test_the_clearance_may_grow_with_the_lever_of_the_targets_point_nearest_the_servicer() -> None:
    # A 1-m cube (the servicer) at the origin; a target whose only part, a 0.2-m cube, sits 2 m from its centre:
    # the centre 2.65 m out along x, the part's near face at 0.55 m, 50 mm from the cube's, 2.1 m from the centre.
    servicer = [(coal.Box(1.0, 1.0, 1.0), pin.SE3.Identity(), "base")]
    target = [Shape("panel_left", coal.Box(0.2, 0.2, 0.2), pin.SE3(np.eye(3), np.array([-2.0, 0.0, 0.0])))]
    pose = pin.SE3(np.eye(3), np.array([2.65, 0.0, 0.0]))  # the part's centre at 0.65 m: its near face 50 mm away
    levers: list[float] = []

    def clearance(lever: float) -> float:  # 30 mm and 10 mm a metre of lever
        levers.append(lever)
        return 0.03 + 0.01 * lever

    def course_of(clearance_m):
        look = collision_course(servicer, target, iter([pose]), [1.0], clearance_m)
        with pytest.raises(StopIteration) as done:
            while True:
                next(look)
        return done.value.value

    assert course_of(0.03) is None  # 50 mm ≥ 30 mm
    course = course_of(clearance)  # the nearest point on the part, 2.1 m from the target's centre: 51 mm needed
    assert course is not None and course.gap_m == pytest.approx(0.05, abs=1e-6)
    assert levers[-1] == pytest.approx(2.1, abs=0.15)  # (coal's nearest point: somewhere on the near face)
    assert 2.1 <= levers[-1] <= np.hypot(2.1, np.hypot(0.1, 0.1)) + 1e-9
    assert course_of(lambda lever: 0.03 + 0.001 * lever) is None  # 32 mm at that lever: clear


def test_the_look_ahead_measures_a_pair_whose_spheres_clear_the_margin_at_the_parts_centre_but_not_its_far_side(
) -> None:  # fmt: skip
    # A 0.1-m cube (the servicer) at the origin; the target's 0.2-m cube part 2 m from its centre, 0.65 m out: the
    # faces 0.5 m apart, the bounding spheres 0.39 m, the near face's lever 2.1 m. The margin grows steeply with the
    # lever (0.3 m at the part's centre, 0.8 m at the near face): a prefilter at the part's centre would skip it.
    servicer = [(coal.Box(0.1, 0.1, 0.1), pin.SE3.Identity(), "base")]
    target = [Shape("panel_left", coal.Box(0.2, 0.2, 0.2), pin.SE3(np.eye(3), np.array([-2.0, 0.0, 0.0])))]
    look = collision_course(servicer, target, iter([pin.SE3(np.eye(3), np.array([2.65, 0.0, 0.0]))]), [1.0],
                            lambda lever: 0.3 + 5.0 * (lever - 2.0))  # fmt: skip
    with pytest.raises(StopIteration) as done:
        while True:
            next(look)
    course = done.value.value
    assert course is not None and course.gap_m == pytest.approx(0.5, abs=1e-6)
    assert course.needed_m == pytest.approx(0.8, abs=0.05)  # (coal's nearest point: on the near face)


def test_an_unknown_uncertainty_needs_more_than_any_clearance() -> None:
    unknown = PointUncertainty(math.inf, 0.0, 0.0, 0.0, fixed_at=10.0)
    assert unknown.predicted(10.0, 0.6) == math.inf  # not inf · 0 = NaN, which every comparison would pass
    assert unknown.followed(10.0, 0.6, 0.0, 0.0) == math.inf
