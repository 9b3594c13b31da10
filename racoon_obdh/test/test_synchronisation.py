"""Synchronising the servicer with a tumble (racoon_obdh.planning.synchronisation): the blend from rest into the pose
held in the target's frame, its reference and wrench, and the search for the quickest one the thrusters and wheels
can fly."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Generator

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.models import TargetModel, load_target
from racoon_obdh.planning.capture_planning import Motion
from racoon_obdh.planning.synchronisation import (
    POSES_PER_STEP,
    ROLLS_DEG,
    Synchronisation,
    SynchronisationLimits,
    TargetPath,
    blend,
    exit_pose,
    peak_accelerations,
    plan_exit,
    plan_synchronisation,
    pose_chunks,
    synchronised_pose,
    unwrapped,
)

TOLERANCE = 1e-9  # [m], [rad]: the same rigid motions composed two ways


@pytest.fixture(scope="module")
def target() -> TargetModel:
    return load_target()


def spinning(rate_deg_s: float, axis: np.ndarray, at: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
    """A target at ``at`` spinning about a fixed world ``axis`` (a principal axis: no nutation), as (pose at t=0,
    twist)."""
    omega = math.radians(rate_deg_s) * np.asarray(axis, dtype=float) / float(np.linalg.norm(axis))
    return pin.SE3(np.eye(3), np.asarray(at, dtype=float)), np.concatenate([np.zeros(3), omega])


def pose_at(start: pin.SE3, twist: np.ndarray, time: float) -> pin.SE3:
    return pin.SE3(pin.exp3(twist[3:] * time) @ start.rotation, start.translation + twist[:3] * time)


def drain(generator: Generator[None, None, object]) -> object:
    while True:
        try:
            next(generator)
        except StopIteration as done:
            return done.value


def test_the_blend_is_a_rest_to_rest_quintic_from_0_to_1() -> None:
    duration = 12.0
    assert blend(-1.0, duration) == (0.0, 0.0, 0.0) and blend(duration + 1.0, duration) == (1.0, 0.0, 0.0)
    samples = np.linspace(0.0, duration, 241)
    values = np.array([blend(t, duration) for t in samples])
    assert np.all(np.diff(values[:, 0]) >= 0.0)
    np.testing.assert_allclose(values[[0, -1]], [[0, 0, 0], [1, 0, 0]], atol=TOLERANCE)
    # Its rate and acceleration are the derivatives of its value (central differences, 1e-6 of the peak).
    h = 1e-5
    for t in (1.0, 4.5, 6.0, 10.0):
        np.testing.assert_allclose((blend(t + h, duration)[0] - blend(t - h, duration)[0]) / (2 * h),
                                   blend(t, duration)[1], atol=1e-6)  # fmt: skip
        np.testing.assert_allclose((blend(t + h, duration)[1] - blend(t - h, duration)[1]) / (2 * h),
                                   blend(t, duration)[2], atol=1e-6)  # fmt: skip


def test_the_synchronised_pose_puts_the_tool_at_the_standoff_in_the_capture_frame(target: TargetModel) -> None:
    tool_in_base = pin.SE3(pin.exp3(np.array([0.3, -0.2, 0.5])), np.array([0.4, 0.1, 1.2]))
    centre_in_base = np.array([0.01, -0.02, 0.05])
    for roll in ROLLS_DEG:
        centre, rotation = synchronised_pose(target.capture_point, tool_in_base, centre_in_base, 0.15, 2, roll)
        base = pin.SE3(rotation, centre - rotation @ centre_in_base)
        tool = base * tool_in_base  # target frame
        capture = target.capture_point
        offset = capture.rotation.T @ (tool.translation - capture.translation)
        np.testing.assert_allclose(offset, [0.0, 0.0, -0.15], atol=TOLERANCE)  # on the approach axis, in front
        relative = capture.rotation.T @ tool.rotation
        np.testing.assert_allclose(relative[:, 2], [0.0, 0.0, 1.0], atol=TOLERANCE)  # the approach axes matched
        assert math.isclose(math.degrees(math.atan2(relative[1, 0], relative[0, 0])) % 360.0, roll, abs_tol=1e-6)


def flight_for(target: TargetModel, start: pin.SE3, duration: float = 20.0) -> Synchronisation:
    centre_in_target, rotation_in_target = synchronised_pose(
        target.capture_point, pin.SE3(np.eye(3), np.array([0.0, 1.0, 1.0])), np.zeros(3), 0.15, 2, 0.0
    )
    return Synchronisation(1.0, duration, np.array([0.3, -2.4, 0.2]), pin.exp3(np.array([0.0, 0.0, 0.4])),
                           centre_in_target, rotation_in_target, 0.0)  # fmt: skip


def test_the_blend_starts_where_the_servicer_is_and_ends_held_in_the_targets_frame(target: TargetModel) -> None:
    start, twist = spinning(2.5, np.array([0.2, 0.1, 1.0]), np.array([0.0, 0.3, 0.0]))
    flight = flight_for(target, start)
    centre, rotation, _ = flight.pose(flight.start_s, pose_at(start, twist, flight.start_s))
    np.testing.assert_allclose(centre, flight.start_centre, atol=TOLERANCE)
    np.testing.assert_allclose(rotation, flight.start_rotation, atol=TOLERANCE)
    for after in (0.0, 3.0, 30.0):  # from its end on, the pose turns with the target
        body = pose_at(start, twist, flight.end_s + after)
        centre, rotation, _ = flight.pose(flight.end_s + after, body)
        np.testing.assert_allclose(body.rotation.T @ (centre - body.translation), flight.centre_in_target,
                                   atol=TOLERANCE)  # fmt: skip
        np.testing.assert_allclose(body.rotation.T @ rotation, flight.rotation_in_target, atol=TOLERANCE)


def test_a_blends_poses_at_once_are_its_poses_an_instant_at_a_time(target: TargetModel) -> None:
    """``poses`` over a whole run of instants (the search's) gives what ``pose`` gives continued instant by instant,
    through the half turn where a turn's principal rotation vector flips (``unwrapped``)."""
    start, twist = spinning(3.0, np.array([0.3, -0.2, 1.0]), np.array([0.0, 0.3, 0.0]))
    flight = flight_for(target, start, duration=30.0)
    times = flight.start_s + 0.1 * np.arange(1200)  # 120 s: the goal's direction turns by a whole turn
    bodies = [pose_at(start, twist, float(t)) for t in times]
    centres, rotations, turns = flight.poses(times, TargetPath.of(bodies))
    previous = None
    flipped = False
    for k, (t, body) in enumerate(zip(times, bodies, strict=True)):
        centre, rotation, previous = flight.pose(float(t), body, previous)
        np.testing.assert_allclose(centres[k], centre, atol=1e-12)
        np.testing.assert_allclose(rotations[k], rotation, atol=1e-12)
        np.testing.assert_allclose(turns[k], np.stack(previous), atol=1e-12)
        flipped |= float(np.linalg.norm(previous[1])) > math.pi  # continued past the principal branch
    assert flipped


def test_a_blends_poses_by_chunks_continue_its_turns_from_chunk_to_chunk(target: TargetModel) -> None:
    """``pose_chunks`` (the search's ``POSES_PER_STEP`` at a time) gives ``poses``' rows, the turns carried over
    each chunk's end through the half turn; ``peak_accelerations`` yields once a chunk and once at its end."""
    start, twist = spinning(3.0, np.array([0.3, -0.2, 1.0]), np.array([0.0, 0.3, 0.0]))
    flight = dataclasses.replace(flight_for(target, start, duration=30.0), leaving=True)
    times = flight.start_s + 0.1 * np.arange(1200)
    path = TargetPath.of([pose_at(start, twist, float(t)) for t in times])
    centres, rotations, _ = flight.poses(times, path)
    chunks = list(pose_chunks(flight, times, path, None))
    assert [len(c) for c, _ in chunks] == [POSES_PER_STEP] * (1200 // POSES_PER_STEP)
    np.testing.assert_array_equal(np.concatenate([c for c, _ in chunks]), centres)
    np.testing.assert_array_equal(np.concatenate([r for _, r in chunks]), rotations)
    for count in (3, POSES_PER_STEP - 1, POSES_PER_STEP, POSES_PER_STEP + 1, 2 * POSES_PER_STEP + 1):
        yields = sum(1 for _ in peak_accelerations(flight, path[:count], 0.1))
        assert yields == count // POSES_PER_STEP + 1
    with pytest.raises(ValueError, match="3 instants, but the target's path has 1 poses"):
        flight.poses(times[:3], path[:1])


def test_the_blend_goes_round_the_target_not_through_it(target: TargetModel) -> None:
    """The goal on the far side of the target from the start: the centre's distance from the target's centre
    blends between the two ends', never nearer (a straight chord would pass through the target)."""
    start = pin.SE3.Identity()
    flight = flight_for(target, start)
    far_side = -flight.centre_in_target / np.linalg.norm(flight.centre_in_target) * np.linalg.norm(flight.start_centre)
    flight = Synchronisation(flight.start_s, flight.duration_s, far_side + np.array([0.0, 0.05, 0.0]),
                             flight.start_rotation, flight.centre_in_target, flight.rotation_in_target,
                             0.0)  # fmt: skip
    nearest = min(float(np.linalg.norm(flight.centre_in_target)), float(np.linalg.norm(flight.start_centre)))
    turns = None
    for t in np.linspace(flight.start_s, flight.end_s, 201):
        centre, _, turns = flight.pose(float(t), start, turns)
        assert float(np.linalg.norm(centre)) >= nearest - TOLERANCE


def test_a_wider_blend_bulges_by_its_bulge_at_its_middle_and_keeps_both_ends(target: TargetModel) -> None:
    """b = 0.5 m: the centre's distance from the target's centre is the straight blend's plus 4 s (1 − s) b — all
    of b half-way in s, none at either end — along the same directions."""
    start, twist = spinning(2.5, np.array([0.2, 0.1, 1.0]), np.array([0.0, 0.3, 0.0]))
    straight = flight_for(target, start)
    wider = dataclasses.replace(straight, bulge_m=0.5)
    turns_straight = turns_wider = None
    for t in np.linspace(straight.start_s, straight.end_s + 2.0, 121):
        body = pose_at(start, twist, float(t))
        c_straight, r_straight, turns_straight = straight.pose(float(t), body, turns_straight)
        c_wider, r_wider, turns_wider = wider.pose(float(t), body, turns_wider)
        s = straight.progress(float(t))
        offset_straight, offset_wider = c_straight - body.translation, c_wider - body.translation
        assert np.linalg.norm(offset_wider) == pytest.approx(np.linalg.norm(offset_straight) + 2.0 * s * (1 - s),
                                                             abs=TOLERANCE)  # fmt: skip
        np.testing.assert_allclose(offset_wider / np.linalg.norm(offset_wider),
                                   offset_straight / np.linalg.norm(offset_straight), atol=TOLERANCE)  # fmt: skip
        np.testing.assert_allclose(r_wider, r_straight, atol=TOLERANCE)
    middle = straight.start_s + 0.5 * straight.duration_s  # s = 1/2: the whole bulge
    body = pose_at(start, twist, middle)
    gap = np.linalg.norm(wider.pose(middle, body)[0] - body.translation)
    assert gap == pytest.approx(np.linalg.norm(straight.pose(middle, body)[0] - body.translation) + 0.5, abs=TOLERANCE)


def test_the_world_fixed_share_grows_with_the_bulge_and_is_one_minus_s_closing_in(target: TargetModel) -> None:
    """The part of a prediction error the blend's pose keeps: 1 − s for a blend closing in on the target (its
    distance D(s) ≤ ρ₀), (1 − s) D(s)/ρ₀ for one that goes wider than it started."""
    start = pin.SE3.Identity()
    straight = flight_for(target, start)  # starts 2.4 m out, ends nearer: D(s) ≤ ρ₀
    assert np.linalg.norm(straight.centre_in_target) < np.linalg.norm(straight.start_centre)
    wider = dataclasses.replace(straight, bulge_m=0.5)
    start_distance = float(np.linalg.norm(straight.start_centre))
    for t in np.linspace(straight.start_s, straight.end_s, 41):
        s = straight.progress(float(t))
        assert straight.world_fixed_share(float(t), start) == pytest.approx(1.0 - s, abs=TOLERANCE)
        distance = float(np.linalg.norm(wider.pose(float(t), start)[0]))
        expected = (1.0 - s) * max(1.0, distance / start_distance)
        assert wider.world_fixed_share(float(t), start) == pytest.approx(expected, abs=1e-9)
    middle = straight.start_s + 0.5 * straight.duration_s
    assert wider.world_fixed_share(middle, start) > straight.world_fixed_share(middle, start)


def test_a_roll_is_tried_wider_only_after_its_check_refused_it() -> None:
    """Each roll straight, then 0.5 m wider — unless the straight one was refused for the thrust."""
    from racoon_obdh.onboard import OnboardComputer

    thrust_refused: list[bool] = []
    tried = []
    outcomes = iter([False, False, True, False, True])  # roll 0: check, check; 90: thrust; 180: check, thrust
    for candidate in OnboardComputer._synchronisation_candidates([0.0, 90.0, 180.0], thrust_refused):
        tried.append(candidate)
        thrust_refused.append(next(outcomes))
    assert tried == [(0.0, 0.0), (0.0, 0.5), (90.0, 0.0), (180.0, 0.0), (180.0, 0.5)]


def test_a_turn_through_half_a_revolution_stays_continuous() -> None:
    axis = np.array([0.0, 0.6, 0.8])
    previous = None
    for angle in np.linspace(3.0, 3.3, 31):  # the rotation through π about a fixed axis
        principal = pin.log3(pin.exp3(angle * axis))
        turn = unwrapped(principal, previous)
        np.testing.assert_allclose(pin.exp3(turn), pin.exp3(principal), atol=TOLERANCE)  # the same rotation …
        if previous is not None:
            assert float(np.linalg.norm(turn - previous)) < 0.02  # … without the principal vector's flip
        previous = turn


def test_the_reference_moves_with_the_target_once_held(target: TargetModel) -> None:
    """Held (past the blend), the reference's velocity is ω × r, its acceleration ω × (ω × r), its rate ω, its
    angular acceleration zero (a principal-axis spin): the forward differences to 1e-6 of them."""
    start, twist = spinning(3.0, np.array([0.0, 0.0, 1.0]), np.zeros(3))
    flight = flight_for(target, start, duration=10.0)
    time = flight.end_s + 5.0
    reference, _ = flight.reference(time, lambda t: pose_at(start, twist, t))
    omega = twist[3:]
    lever = reference.centre - pose_at(start, twist, time).translation
    np.testing.assert_allclose(reference.velocity, np.cross(omega, lever), atol=1e-6)
    np.testing.assert_allclose(reference.acceleration, np.cross(omega, np.cross(omega, lever)), atol=1e-6)
    np.testing.assert_allclose(reference.rate, omega, atol=1e-6)
    np.testing.assert_allclose(reference.angular_acceleration, np.zeros(3), atol=1e-6)


def test_on_its_reference_the_wrench_is_the_feed_forward_alone(target: TargetModel) -> None:
    start, twist = spinning(2.0, np.array([0.3, 0.0, 1.0]), np.zeros(3))
    flight = flight_for(target, start)
    reference, _ = flight.reference(flight.start_s + 7.0, lambda t: pose_at(start, twist, t))
    inertia = np.diag([120.0, 150.0, 155.0])
    force, torque = flight.wrench(reference, 522.0, inertia, reference.centre, reference.velocity, reference.rotation,
                                  reference.rate)  # fmt: skip
    np.testing.assert_allclose(force, 522.0 * reference.acceleration, atol=1e-9)
    expected = inertia @ reference.angular_acceleration + np.cross(reference.rate, inertia @ reference.rate)
    np.testing.assert_allclose(torque, expected, atol=1e-9)
    # Off it, the loops pull back: 1 cm short along x gives a force along +x.
    pulled, _ = flight.wrench(reference, 522.0, inertia, reference.centre - [0.01, 0, 0], reference.velocity,
                              reference.rotation, reference.rate)  # fmt: skip
    assert (pulled - force)[0] > 0.0 and np.allclose((pulled - force)[1:], 0.0, atol=1e-9)


def motion(start: pin.SE3, twist: np.ndarray, start_s: float, count: int, dt: float) -> list[Motion]:
    return [(pose_at(start, twist, start_s + k * dt), twist) for k in range(count)]


def test_the_search_takes_the_quickest_blend_within_the_accelerations(target: TargetModel) -> None:
    start, twist = spinning(2.0, np.array([0.2, -0.4, 1.0]), np.array([0.0, 2.0, 1.5]))
    limits = SynchronisationLimits()
    dt = limits.check_interval_s
    predicted = motion(start, twist, 0.0, math.ceil(limits.max_duration_s / dt) + 2, dt)
    tool_in_base = pin.SE3(np.eye(3), np.array([0.0, 0.9, 1.3]))
    linear, angular = 0.022, 0.0065  # the unfolded servicer's (OnboardComputer.base_acceleration_limits)
    flight = drain(plan_synchronisation(np.zeros(3), np.eye(3), tool_in_base, np.zeros(3), 0.0, predicted,
                                        target.capture_point, 0.15, 2, linear, angular, 0.0, limits))  # fmt: skip
    assert isinstance(flight, Synchronisation), flight
    stride = limits.peak_stride
    count = math.ceil(flight.duration_s / dt) + 2
    peaks = drain(peak_accelerations(flight, TargetPath.of_motion(predicted[:count:stride]), dt * stride))
    assert peaks[0] <= linear and peaks[1] <= angular
    if flight.duration_s > limits.min_duration_s:  # the grid's duration before it needs more
        quicker = Synchronisation(
            0.0,
            flight.duration_s - limits.duration_step_s,
            flight.start_centre,
            flight.start_rotation,
            flight.centre_in_target,
            flight.rotation_in_target,
            0.0,
        )
        shorter = math.ceil(quicker.duration_s / dt) + 2
        faster = drain(peak_accelerations(quicker, TargetPath.of_motion(predicted[:shorter:stride]), dt * stride))
        assert faster[0] > linear or faster[1] > angular
    # Wheels ten times weaker: none within the longest blend, and the reason says by how much.
    refused = drain(
        plan_synchronisation(
            np.zeros(3),
            np.eye(3),
            tool_in_base,
            np.zeros(3),
            0.0,
            predicted,
            target.capture_point,
            0.15,
            2,
            linear,
            angular / 100.0,
            0.0,
            limits,
        )
    )
    assert isinstance(refused, str) and refused.startswith("no synchronisation within 60 s: at best its blend needs")


def test_the_exit_leaves_the_targets_frame_for_rest_straight_out_beyond_its_reach(target: TargetModel) -> None:
    """The blend backwards: at its start the pose held in the target's frame (no jump from the synchronisation),
    at its end at rest ``distance`` from the target's centre, straight out from where it was held; within the
    accelerations at every instant, the quickest such."""
    start, twist = spinning(2.5, np.array([0.2, -0.4, 1.0]), np.array([0.0, 0.3, 0.0]))
    held = flight_for(target, start)
    limits = SynchronisationLimits()
    dt = limits.check_interval_s
    leave_at = held.end_s + 4.0
    predicted = motion(start, twist, leave_at, math.ceil(limits.max_duration_s / dt) + 3, dt)
    linear, angular = 0.022, 0.0065
    distance = 5.0
    flight = drain(plan_exit(held, leave_at, predicted, distance, linear, angular, limits))
    assert isinstance(flight, Synchronisation) and flight.leaving, flight
    body = pose_at(start, twist, leave_at)
    joined = held.pose(leave_at, body)
    left = flight.pose(leave_at, body, flight.start_turns)
    np.testing.assert_allclose(left[0], joined[0], atol=TOLERANCE)
    np.testing.assert_allclose(left[1], joined[1], atol=TOLERANCE)
    centre, rotation = exit_pose(held, body, distance)
    assert math.isclose(float(np.linalg.norm(centre - body.translation)), distance, abs_tol=TOLERANCE)
    out = (centre - body.translation) @ (joined[0] - body.translation)
    assert out > 0.0 and math.isclose(out, distance * float(np.linalg.norm(joined[0] - body.translation)),
                                      rel_tol=1e-9)  # straight out: the same direction  # fmt: skip
    for after in (0.0, 5.0):  # at rest there from the end on, whatever the target does
        later = flight.end_s + after
        end_centre, end_rotation, _ = flight.pose(later, pose_at(start, twist, later))
        np.testing.assert_allclose(end_centre, centre, atol=TOLERANCE)
        np.testing.assert_allclose(end_rotation, rotation, atol=TOLERANCE)
    reference, _ = flight.reference(flight.end_s, lambda t: pose_at(start, twist, t))
    np.testing.assert_allclose(reference.velocity, np.zeros(3), atol=1e-9)
    np.testing.assert_allclose(reference.rate, np.zeros(3), atol=1e-9)
    count = math.ceil(flight.duration_s / dt) + 3
    peaks = drain(
        peak_accelerations(
            flight, TargetPath.of_motion(predicted[: count : limits.peak_stride]), dt * limits.peak_stride
        )
    )
    assert peaks[0] <= linear and peaks[1] <= angular
    refused = drain(plan_exit(held, leave_at, predicted, distance, linear, angular / 100.0, limits))
    assert isinstance(refused, str) and refused.startswith("no exit within 60 s: at best its blend needs")
