"""Capture planning for any tumble: rehearse the whole capture on the predicted fixture path before flying it.

The thesis's capture (§5.5.4) tracks the capture point from wherever the arm is: align (eq. 5.56),
then close in (eq. 5.57). On a tumble the arm cannot follow, that chases the fixture into a joint limit, a
singularity or the target. Here the OBDH waits at the unfolded pose (the AMM's ``tracking.wait``) and
rehearses the capture first: kinematically, a rehearsal step every ``step_s``, through the same subtasks
and the same IK the OBDH flies (racoon_obdh.planning.servicer_ik: STR on the generalized Jacobian,
eq. 5.6 and 4.14, collision avoidance in its null space, eq. 4.32–4.37), against the fixture and the
target's bus and panels where the target estimator predicts them (the torque-free Euler equations
from its state). The joints follow the IK's rates within their velocity limits (the NMPC's
constraints, eq. 5.37); the torque that takes is the reduced dynamics' τ = H* θ̈ + c* (eq. 5.7, 5.12).

The rehearsal goes — the capture window is open — when, from the start through the grasp and
``grasp_hold_s`` after it, every joint keeps ``reach_margin_deg`` from its limits (the margin whose loss
makes the AMM abort: ``out_of_reach``), the tool's σ_min stays at least ``min_singular_value`` (STR's
influence level σ_if, eq. 4.11: the thesis's planner would start bending the task there), every link
and the gripper keep ``clearance_m`` plus three standard deviations of the predicted position of the
target's point nearest it from the bus and panels (the fixture itself is no obstacle), following the
fixture near it (closer than ``near_fixture_m`` in the close-in, and while the gripper closes) takes at most
``torque_fraction`` of each joint's torque, and each subtask meets its tolerance within its time.
Anything else is the reason it does not, with where and when.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Generator, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from racoon_dynamics.models import ServicerModel
from racoon_dynamics.spatial import norm
from racoon_obdh.control.model import reduced_dynamics
from racoon_obdh.planning.collision_avoidance import BodyShape, ControlPoint, Obstacle, distance_pair, obstacles_at
from racoon_obdh.planning.servicer_ik import ServicerIK
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.trajectories import CaptureErrors, CaptureGains, Quintic, capture_point_twist

if TYPE_CHECKING:
    from racoon_obdh.planning.synchronisation import Synchronisation

Motion = tuple[pin.SE3, np.ndarray]  # a pose and its twist [v, ω], world axes
PredictMotion = Callable[[Sequence[float]], Iterable[Motion]]  # the target's, at increasing times (lazily)
CaptureMotion = Callable[[pin.SE3, np.ndarray], Motion]  # the capture point's, from the target's
TargetSigma = Callable[[float, float], float]  # [m] σ of a target's point predicted at a time, a lever from its centre


class Closest(NamedTuple):
    """The arm's closest pair with the target: the gap [m], the link (or the gripper), the target's part, and
    how far from the target's centre its nearest point is (the lever of its uncertainty) [m]."""

    gap: float
    link: str
    part: str
    lever: float


def binding(pairs: Sequence[Closest], margin: Callable[[float], float] | None = None) -> Closest:
    """The closest of ``pairs``, or with ``margin`` (the clearance needed at a lever) the one whose gap falls
    shortest of it: a panel's tip far out may need more than the closer bus."""
    if margin is None:
        return min(pairs, key=lambda pair: pair.gap)
    return min(pairs, key=lambda pair: pair.gap - margin(pair.lever))


@dataclass(frozen=True)
class RehearsalLimits:
    """What a capture must keep to be flown, and the subtasks' tolerances (the OBDH's own)."""

    reach_margin_deg: float = 2.0
    min_singular_value: float = 0.05
    clearance_m: float = 0.02  # d_uf
    align_within_s: float = 6.0
    close_in_within_s: float = 8.0
    grasp_hold_s: float = 0.5
    settle_s: float = 0.2  # a condition must hold this long (the OBDH's settle_periods)
    aligned_position_m: float = 0.005
    aligned_angle_deg: float = 1.0
    capture_position_m: float = 0.005
    capture_angle_deg: float = 1.0
    capture_speed_mps: float = 0.005
    torque_fraction: float = 0.8  # of each joint's limit, near the fixture (the rest for the feedback)
    near_fixture_m: float = 0.05  # closer than this in the close-in, the torque is checked
    step_s: float = 0.05

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"rehearsal limit {name} must be a finite number > 0, got {value!r}")
        if self.torque_fraction > 1.0:
            raise ValueError(f"rehearsal limit torque_fraction must be ≤ 1, got {self.torque_fraction!r}")

    @property
    def duration_s(self) -> float:
        """The longest a rehearsal flies: both subtasks at their time limits, then the hold after the grasp."""
        return self.align_within_s + self.close_in_within_s + self.grasp_hold_s

    @property
    def steps(self) -> int:
        return math.ceil(self.duration_s / self.step_s - 1e-9)


@dataclass(frozen=True)
class Rehearsal:
    """A rehearsed capture: ``capturable`` or not, and why; what it kept (its worst along the way)."""

    capturable: bool
    reason: str
    start_s: float
    align_s: float = math.nan  # time to aligned, from the start
    close_in_s: float = math.nan  # time to the capture tolerance, from aligned
    min_margin_deg: float = math.inf
    min_singular_value: float = math.inf
    min_clearance_m: float = math.inf
    max_torque_ratio: float = 0.0  # near the fixture
    steps: int = 0
    reposition: Quintic | None = None  # first this joint path from the start (``reposition``), then the capture
    base_flight: BaseFlight | None = None  # first the base flown there (``plan_base_approach``), then the capture
    synchronisation: Synchronisation | None = None  # first the servicer synchronised with the tumble, then the capture


@dataclass(frozen=True)
class RepositionLimits:
    """Where to wait instead (``CapturePlanner.reposition``): an IK solution at the standoff, reached in joint space."""

    duration_s: float = 4.0  # the joint quintic there (the thesis's unfolding takes 4 s)
    solve_steps: int = 200  # closed-loop IK steps onto the standoff (0.05 s each; ~190 seen through a singularity)
    path_samples: int = 16  # instants of the quintic checked against the predicted target


# A rest-to-rest quintic over T peaks at |s̈| = (10 / √3) d / T² (at t = T/2 ∓ T/(2√3)).
QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class BaseFlight:
    """The servicer carried by its base's thrusters and wheels (auto-flying, thesis §2.1) as one rigid body, the
    arm held: its centre of mass by ``shift`` [m, world] and its attitude turned about it by ``turn`` [rad, a
    rotation vector in world axes], rest to rest along quintics (eq. 5.55) from ``start_s``."""

    start_s: float
    path: Quintic  # the centre of mass's displacement from where it was at the start
    spin: Quintic  # the rotation vector, world axes, from 0 to ``turn`` (one axis: ω = its rate)
    start_rotation: np.ndarray  # the base's attitude at the start (world)

    @property
    def shift(self) -> np.ndarray:
        return self.path(self.path.duration)[0]

    @property
    def turn(self) -> np.ndarray:
        return self.spin(self.spin.duration)[0]

    @property
    def end_s(self) -> float:
        return self.start_s + self.path.duration

    def rotation(self, time: float) -> np.ndarray:
        """The base's attitude the flight has at ``time`` (world)."""
        return pin.exp3(self.spin(time - self.start_s)[0]) @ self.start_rotation

    def force(self, time: float, dt: float, mass: float, velocity: np.ndarray) -> np.ndarray:
        """The force [N, world] to hold over [time, time + dt] that takes the centre of mass from ``velocity`` to
        the path's velocity at its end: flown period by period, the flight ends at rest ``shift`` away, and a
        period the thrust missed (a late command) is made up by the next."""
        wanted = self.path(time + dt - self.start_s)[1]
        return mass * (wanted - np.asarray(velocity, dtype=float)) / dt

    def torque(self, time: float, inertia: np.ndarray, rotation: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """The torque [N·m, world, about the centre of mass] that turns the servicer (locked ``inertia``, world axes)
        along the flight from its measured attitude ``rotation`` and rate ``rate`` [rad/s, world]: the path's
        angular acceleration fed forward and a PD loop on the attitude error (``ATTITUDE_BANDWIDTH``, critically
        damped; the gyroscopic term ω × Iω is below 1e-3 N·m at these rates)."""
        turned, turning, accelerating = self.spin(time - self.start_s)
        error = pin.log3(pin.exp3(turned) @ self.start_rotation @ np.asarray(rotation).T)  # world axes
        gain = ATTITUDE_BANDWIDTH
        wanted = accelerating + 2.0 * gain * (turning - np.asarray(rate)) + gain**2 * error
        return np.asarray(inertia) @ wanted


ATTITUDE_BANDWIDTH = 1.0  # [rad/s] the base flight's attitude loop (BaseFlight.torque)


@dataclass(frozen=True)
class BaseApproachLimits:
    """How far and how fast a base approach flies."""

    max_shift_m: float = 2.5  # the servicer's centre of mass moved farther than this: no approach
    max_turn_deg: float = 90.0  # … or the servicer turned more than this
    max_extra_standoff_m: float = 0.3  # the tool ends on the approach axis, up to this much beyond the standoff
    min_duration_s: float = 4.0  # the quickest flight
    duration_step_s: float = 0.25  # the flight's durations tried, this far apart
    check_interval_s: float = 0.1  # the flight checked against the predicted target at instants this far apart

    def longest_s(self, acceleration_limit: float, angular_acceleration_limit: float) -> float:
        """The longest flight a base approach tries: what its largest shift or turn needs at those accelerations."""
        return max(self.min_duration_s, quintic_duration_s(self.max_shift_m, acceleration_limit),
                   quintic_duration_s(math.radians(self.max_turn_deg), angular_acceleration_limit))  # fmt: skip


def quintic_duration_s(size: float, acceleration: float) -> float:
    """The shortest rest-to-rest quintic over ``size`` whose peak acceleration is ``acceleration``."""
    return math.sqrt(QUINTIC_PEAK_ACCELERATION * size / acceleration)


def plan_base_approach(tool: pin.SE3, centre: np.ndarray, rotation: np.ndarray, start_s: float,
                       predict: PredictMotion, capture_of: CaptureMotion, gains: CaptureGains,
                       acceleration_limit: float, angular_acceleration_limit: float,
                       limits: BaseApproachLimits | None = None, arrive_after_s: float = 0.0
                       ) -> Generator[None, None, BaseFlight | str]:  # fmt: skip
    """Beyond the thesis (issue 18): the base flight from ``start_s`` after which the waiting arm's tool (at
    ``tool``, world; the servicer's centre of mass at ``centre``, its base's attitude ``rotation``) is aligned
    with the fixture — on its approach axis, ``standoff`` to ``standoff + max_extra_standoff_m`` in front of the
    capture point (the nearest to where it is), the approach axes matched (what the align subtask, eq. 5.56,
    asks; the roll about the axis is the close-in's) — ``arrive_after_s`` after the flight ends (the tool given
    where the arm's motion after the flight will have taken it); or why there is none. The whole servicer
    moves, the arm held: turned about its centre of mass the shortest way that matches the approach axes, then
    carried. From there the capture is the one an arm flies against a fixture placed for it (8 of 8 tumbles up
    to 2.9 °/s captured so, the target placed in front of the unfolded tool), where a tool only carried there
    must still turn up to 90° through the arm's singular region (σ_min 0.02, most of the `near` campaign's
    windows that never came). The flight's size and duration depend on each other (the arrival moves the fixture; the
    peak accelerations bound the duration): the quickest whose peak acceleration stays within
    ``acceleration_limit`` and angular acceleration within ``angular_acceleration_limit``. A duration tried per
    ``next`` (the prediction pulled lazily): no control period pays for the whole search."""
    approach = limits or BaseApproachLimits()
    axis = gains.approach_axis
    centre = np.asarray(centre, dtype=float)
    max_turn = math.radians(approach.max_turn_deg)
    needed_s = quintic_duration_s
    # The quickest flight: the first duration, on a grid up to what the largest one needs, whose own motion can
    # be flown in it (the fixture moves on meanwhile: a longer flight meets it elsewhere).
    longest = approach.longest_s(acceleration_limit, angular_acceleration_limit)
    durations = np.arange(approach.min_duration_s, longest + approach.duration_step_s, approach.duration_step_s)
    shortest, least = math.inf, math.inf
    for duration, (target, target_twist) in zip(durations, predict(start_s + durations + arrive_after_s), strict=True):
        capture, _ = capture_of(target, target_twist)
        approach_axis = capture.rotation[:, axis]
        rotation_by = pin.Quaternion.FromTwoVectors(tool.rotation[:, axis], approach_axis).matrix()
        turned = centre + rotation_by @ (tool.translation - centre)  # the tool, the servicer turned about c
        ahead = float((capture.translation - turned) @ approach_axis)  # how far in front of the capture point
        distance = min(max(ahead, gains.standoff), gains.standoff + approach.max_extra_standoff_m)
        shift = capture.translation - distance * approach_axis - turned
        turn = pin.log3(rotation_by)
        length, angle = float(np.linalg.norm(shift)), float(np.linalg.norm(turn))
        shortest, least = min(shortest, length), min(least, angle)
        fits = length <= approach.max_shift_m and angle <= max_turn
        if fits and max(needed_s(length, acceleration_limit), needed_s(angle, angular_acceleration_limit)) <= \
                duration + 1e-9:  # fmt: skip
            return BaseFlight(
                start_s,
                Quintic.between(np.zeros(3), shift, float(duration)),
                Quintic.between(np.zeros(3), turn, float(duration)),
                np.array(rotation, dtype=float),
            )
        yield
    return (f"the base would have to fly {shortest:.2f} m and turn {math.degrees(least):.0f} deg at least, in "
            f"{durations[-1]:.1f} s at most (> {approach.max_shift_m:g} m or {approach.max_turn_deg:g} deg a base "
            "approach flies, or slower than its accelerations)")  # fmt: skip


class CapturePlanner:
    """Rehearses captures (``rehearse``) on its own kinematics: the OBDH's period is left untouched."""

    def __init__(self, servicer: ServicerModel, target_shapes: Sequence[BodyShape], gains: CaptureGains,
                 limits: RehearsalLimits | None = None) -> None:  # fmt: skip
        self.servicer = servicer
        self.target_shapes = tuple(target_shapes)
        self.gains = gains
        self.limits = limits or RehearsalLimits()
        self.kinematics = ServicerKinematics(servicer)
        origin = coal.Transform3s(np.eye(3), np.zeros(3))
        self.ik = ServicerIK(self.kinematics, [Obstacle(f"target_{s.name}", s.shape, origin) for s in target_shapes])
        self.gripper = servicer.geometry.geometryObjects[servicer.link_geometry_ids["gripper"]]
        self.dynamics_data = servicer.model.createData()

    def clearance(self, q: np.ndarray, target: pin.SE3, margin: Callable[[float], float] | None = None) -> Closest:
        """The arm at ``q`` and the target at ``target``: the pair of a link or the gripper and the bus or a panel
        (the fixture is no obstacle) with the smallest distance — with ``margin`` (the clearance a pair needs by
        its lever), the one it misses most (``binding``)."""
        self.kinematics.update(q)
        obstacles = self._place_target(target)
        return binding(self._pairs(self.ik.control_points(), obstacles, target), margin)

    def _place_target(self, target: pin.SE3) -> list[Obstacle]:
        self.ik.move_obstacles([target * shape.placement for shape in self.target_shapes])
        return obstacles_at(self.target_shapes, target)

    def _pairs(self, points: Sequence[ControlPoint], obstacles: Sequence[Obstacle], target: pin.SE3
               ) -> list[Closest]:  # fmt: skip
        """The links' control points (the kinematics at their configuration) and the gripper against each part,
        the target at ``target``."""
        pairs = [(p.distance, self.ik.link_names[p.link], obstacles[k].name, p.on_obstacle)
                 for k, p in enumerate(points)]  # fmt: skip
        placement = self.kinematics.data.oMi[self.gripper.parentJoint] * self.gripper.placement
        gripper_at = coal.Transform3s(placement.rotation, placement.translation)
        for obstacle in obstacles:
            gap, _, on_obstacle = distance_pair(self.gripper.geometry, gripper_at, obstacle)
            pairs.append((gap, "gripper", obstacle.name, on_obstacle))
        return [Closest(gap, link, part_name(name), norm(point - target.translation))
                for gap, link, name, point in pairs]  # fmt: skip

    def reposition(self, q: np.ndarray, start_s: float, predict: PredictMotion, capture_of: CaptureMotion,
                   target_sigma_m: TargetSigma | None = None,
                   limits: RepositionLimits | None = None) -> Generator[None, None, Rehearsal]:  # fmt: skip
        """Where to close in from, when not from here: the joints that put the tool on the fixture's approach axis
        at the standoff where the fixture will be ``duration_s`` after ``start_s`` (closed-loop IK on the align
        subtask, eq. 5.56, against the fixture frozen there: the planner, not the arm, goes through whatever
        singular region lies between), a joint quintic there (eq. 5.55; the base turns with it at zero momentum,
        eq. 5.5), checked against the predicted target; then the capture rehearsed from where the arm arrives.
        A singularity on the way from here is what a Jacobian servo cannot cross and a joint path can."""
        reposition = limits or RepositionLimits()
        servicer = self.servicer
        arrive_s = start_s + reposition.duration_s
        ((target, target_twist),) = predict([arrive_s])
        capture, _ = capture_of(target, target_twist)
        self._place_target(target)
        solved = np.array(q, dtype=float)
        dt, tolerance = self.limits.step_s, self.limits
        for _ in range(reposition.solve_steps):
            self.kinematics.update(solved)
            tool = self.kinematics.tool_pose()
            axis = self.gains.approach_axis
            errors = CaptureErrors.of(tool, capture, axis)
            offset = errors.offset
            standoff_error = abs(float(-offset[axis]) - self.gains.standoff)
            # Near enough (the align after the path takes the rest): half the aligned tolerances, 5 mm of standoff.
            near = errors.lateral < 0.5 * tolerance.aligned_position_m and standoff_error < 0.005
            if near and errors.axis_angle_deg < 0.5 * tolerance.aligned_angle_deg:
                break
            twist = capture_point_twist(tool, capture, np.zeros(6), "align", self.gains)
            twist[:3] += self.gains.position * (-offset[axis] - self.gains.standoff) * capture.rotation[:, axis]
            rate = self.ik.step(solved, twist).joint_rate
            solved = self.advance(solved, rate, dt)
            yield
        else:
            return Rehearsal(False, "no joints put the tool at the standoff", start_s)
        goal = solved[7:].copy()
        margins = servicer.limit_margins_deg(goal)
        if not margins.min() >= self.limits.reach_margin_deg:
            joint = int(np.argmin(margins))
            return Rehearsal(False, f"the standoff needs joint {joint + 1} within {margins[joint]:.1f} deg of its "
                             "limit", start_s)  # fmt: skip
        path = Quintic.between(np.array(q[7:], dtype=float), goal, reposition.duration_s)
        instants = np.linspace(0.0, reposition.duration_s, reposition.path_samples + 1)
        poses = list(predict(start_s + instants))
        flown, previous = np.array(q, dtype=float), 0.0
        for when, (pose, _) in zip(instants[1:], poses[1:], strict=True):
            for t in np.arange(previous, when - 1e-9, dt):  # the base's zero-momentum turn along the path
                flown = self.advance(flown, path(t + 0.5 * dt)[1], dt)
            previous = when

            def needed_at(lever: float, now: float = start_s + when) -> float:
                sigma = 0.0 if target_sigma_m is None else target_sigma_m(now, lever)
                return self.limits.clearance_m + 3.0 * sigma

            gap, link, part, lever = self.clearance(flown, pose, needed_at)
            needed = needed_at(lever)
            if not gap >= needed:
                why = (f"the path to the standoff would take the {link} {gap * 1000:.0f} mm from the target's {part} "
                       f"{when:.1f} s into it (< {needed * 1000:.0f} mm)")  # fmt: skip
                return Rehearsal(False, why, start_s)
            yield
        flown[7:] = goal
        capture_flown = yield from self.rehearse(flown, arrive_s, predict, capture_of, target_sigma_m)
        if not capture_flown.capturable:
            return dataclasses.replace(capture_flown, reason=f"from the standoff: {capture_flown.reason}",
                                       start_s=start_s)  # fmt: skip
        return dataclasses.replace(capture_flown, start_s=start_s, reposition=path,
                                   reason=f"a {reposition.duration_s:g}-s joint path to the standoff, then "
                                   f"{capture_flown.reason}")  # fmt: skip

    def advance(self, q: np.ndarray, joint_rate: np.ndarray, dt: float) -> np.ndarray:
        """q after ``dt`` at ``joint_rate``, the base moving with the arm at zero momentum (eq. 5.5; the kinematics
        updated at q), the centre of mass kept where it is."""
        model = self.servicer.model
        centre = pin.centerOfMass(model, self.dynamics_data, q).copy()
        self.kinematics.update(q)
        v = np.concatenate([self.kinematics.base_velocity_map @ joint_rate, joint_rate])
        moved = pin.integrate(model, q, v * dt)
        moved[:3] -= pin.centerOfMass(model, self.dynamics_data, moved) - centre
        return moved

    def rehearse(
        self,
        q: np.ndarray,
        start_s: float,
        predict: PredictMotion,
        capture_of: CaptureMotion,
        target_sigma_m: TargetSigma | None = None,
    ) -> Generator[None, None, Rehearsal]:
        """The capture flown from configuration ``q`` (the arm at rest) at ``start_s``, a step per ``next``; its
        ``Rehearsal`` is the generator's value. ``predict``: the target's motion at given times (the estimator's
        ``predict_motion``); ``capture_of``: the capture point's on it; ``target_sigma_m(t, lever)``: one
        standard deviation of the predicted position at time t of the target's point ``lever`` [m] from its
        centre (the estimator's ``target_sigma_m``), at the target's point nearest the arm; none: the prediction
        is taken as exact."""
        limits, servicer, gains = self.limits, self.servicer, self.gains
        dt = limits.step_s
        times = start_s + dt * np.arange(limits.steps + 1)
        motion = predict(times)
        yield
        model = servicer.model
        settle_steps = math.ceil(limits.settle_s / dt - 1e-9)
        q = np.array(q, dtype=float)
        centre = pin.centerOfMass(model, self.dynamics_data, q).copy()  # where zero momentum keeps it
        rate = np.zeros(servicer.model.nv - 6)
        phase, phase_start, settled = "align", start_s, 0
        align_s, capture_at = math.nan, math.nan
        worst_margin, worst_sigma, worst_clearance, worst_torque = math.inf, math.inf, math.inf, 0.0

        def verdict(capturable: bool, reason: str, step: int) -> Rehearsal:
            close_in_s = capture_at - start_s - align_s if math.isfinite(capture_at) else math.nan
            return Rehearsal(capturable, reason, start_s, align_s, close_in_s, worst_margin, worst_sigma,
                             worst_clearance, worst_torque, step)  # fmt: skip

        for step, (now, (target, target_twist)) in enumerate(zip(times, motion, strict=True)):
            into = f"{now - phase_start:.1f} s into the {phase.replace('_', '-')}"
            capture, capture_twist = capture_of(target, target_twist)
            self.kinematics.update(q)
            tool = self.kinematics.tool_pose().copy()
            obstacles = self._place_target(target)
            subtask = "align" if phase == "align" else "close_in"  # the grasp: the tool stays on the fixture
            result = self.ik.step(q, capture_point_twist(tool, capture, capture_twist, subtask, gains))
            # What the capture must keep, at this instant of it.
            margins = servicer.limit_margins_deg(q[7:])
            joint = int(np.argmin(margins))
            worst_margin = min(worst_margin, float(margins[joint]))
            if not margins[joint] >= limits.reach_margin_deg:  # (NaN fails too)
                return verdict(False, f"joint {joint + 1} would come within {margins[joint]:.1f} deg of its limit "
                               f"{into}", step)  # fmt: skip
            worst_sigma = min(worst_sigma, result.sigma_min)
            if not result.sigma_min >= limits.min_singular_value:
                return verdict(False, f"the arm would near a singularity (sigma_min {result.sigma_min:.3f} < "
                               f"{limits.min_singular_value:g}) {into}", step)  # fmt: skip

            def needed_at(lever: float, now: float = now) -> float:
                return limits.clearance_m + (0.0 if target_sigma_m is None else 3.0 * target_sigma_m(now, lever))

            pairs = self._pairs(result.control_points, obstacles, target)
            worst_clearance = min(worst_clearance, binding(pairs).gap)
            gap, link, shape, lever = binding(pairs, needed_at)
            needed = needed_at(lever)
            if not gap >= needed:
                return verdict(False, f"the {link} would pass {gap * 1000:.0f} mm from the target's {shape} {into} "
                               f"(< {needed * 1000:.0f} mm)", step)  # fmt: skip
            # The subtasks' progress, as the OBDH judges it.
            errors = CaptureErrors.of(tool, capture, gains.approach_axis)
            if phase == "align":
                done = errors.lateral < limits.aligned_position_m and errors.axis_angle_deg < limits.aligned_angle_deg
                limit_s = limits.align_within_s
            elif phase == "close_in":
                speed = float(np.linalg.norm(self.kinematics.tool_jacobian()[:3] @ rate - capture_twist[:3]))
                done = (errors.distance < limits.capture_position_m and errors.angle_deg < limits.capture_angle_deg
                        and speed < limits.capture_speed_mps)  # fmt: skip
                limit_s = limits.close_in_within_s
            else:  # the gripper closing, then holding on: the arm must keep following the fixture
                done, limit_s = now - phase_start >= limits.grasp_hold_s - 1e-9, math.inf
            settled = settled + 1 if done else 0
            if phase == "grasp" and done:
                return verdict(True, f"aligned in {align_s:.1f} s, within tolerance "
                               f"{capture_at - start_s - align_s:.1f} s later; joints at least {worst_margin:.0f} deg "
                               f"from their limits, sigma_min at least {worst_sigma:.2f}, clearance at least "
                               f"{worst_clearance * 1000:.0f} mm, torque near the fixture at most {worst_torque:.0%} "
                               "of a limit", step)  # fmt: skip
            if phase != "grasp" and settled >= settle_steps:
                if phase == "align":
                    align_s, phase = now - start_s, "close_in"
                else:
                    capture_at, phase = now, "grasp"
                phase_start, settled = now, 0
            elif now - phase_start > limit_s:
                what = "aligned" if phase == "align" else "within the capture tolerance"
                return verdict(False, f"not {what} within {limit_s:g} s of the {phase.replace('_', '-')}", step)
            # The arm's next instant: the IK's rate within the velocity limits (the NMPC follows it closely: the
            # default capture's align and close-in took 2.6 and 4.2 s flown, 2.7 and 4.1 s rehearsed). The step into
            # each subtask asks for more torque than there is, which the NMPC spreads over its first periods; near
            # the fixture the torque is what following it takes, and that must be there.
            new_rate = np.clip(result.joint_rate, -servicer.velocity_limit, servicer.velocity_limit)
            if phase == "grasp" or (phase == "close_in" and errors.distance < limits.near_fixture_m):
                v = np.concatenate([self.kinematics.base_velocity_map @ rate, rate])
                dynamics = reduced_dynamics(model, self.dynamics_data, q, v)
                demand = np.abs(dynamics.torque((new_rate - rate) / dt)) / servicer.torque_limit
                joint = int(np.argmax(demand))
                worst_torque = max(worst_torque, float(demand[joint]))
                if not demand[joint] <= limits.torque_fraction:
                    return verdict(False, f"joint {joint + 1} would need {demand[joint]:.0%} of its torque limit "
                                   f"{into} (> {limits.torque_fraction:.0%})", step)  # fmt: skip
            rate = new_rate
            v = np.concatenate([self.kinematics.base_velocity_map @ rate, rate])
            q = pin.integrate(model, q, v * dt)
            q[:3] -= pin.centerOfMass(model, self.dynamics_data, q) - centre  # zero momentum: it stays put
            yield
        return verdict(False, "the rehearsal ran out of time", limits.steps)


def part_name(shape: str) -> str:
    """The target's part a shape is (its bus is the body's own shape, named after it)."""
    return "bus" if shape == "target" else shape.replace("_", " ")
