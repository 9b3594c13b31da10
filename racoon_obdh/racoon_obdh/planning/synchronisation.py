"""Beyond the thesis (issue 18): synchronise the servicer with a tumble its arm alone cannot follow.

The thesis captures from a free-floating servicer (§5.5.4): the arm follows the fixture. Above ~1 °/s the
fixture moves on faster than a rest-to-rest base flight can meet it, and the target's 2.5-m panels sweep
the place the servicer waits at within seconds (the `near` campaign's collision courses). A synchronised
servicer flies (thrusters and wheels: auto-flying, thesis §2.1) into a pose fixed in the target's body
frame and holds it there as the target tumbles: to the arm the fixture stands still, and nothing of the
target sweeps anything of the servicer.

The pose held is the one that puts the waiting arm's tool at the fixture's standoff, its frame the capture
frame's (a roll of 0, 90, 180 or 270 deg about the approach axis: the least turn from where the servicer
is). The servicer gets there along a blend that starts at rest where it is and ends moving with the
target: with s(t) a rest-to-rest quintic from 0 to 1 (eq. 5.55's profile), the goal c*(t) = p_T + R_T c_rel
and R*(t) = R_T R_rel (the target's pose (p_T, R_T) where the estimator has it each period),

    c(t) = p_T + ((1 − s) ρ₀ + s ρ* + 4 s (1 − s) b) exp(s θ n) u₀,    R(t) = exp(s log(R*(t) R₀ᵀ)) R₀,

the centre of mass c going round the target, not through it: ρ and u its distance from the target's centre
and its direction from it, u₀ → u* along the great circle θ n (each rotation vector continued through half a
turn, ``unwrapped``); b a bulge (0, or ``BULGES_M``' others: a blend that would pass too close to a panel
mid-way flies that much wider at its middle, none at either end). Its force is m (c̈ + PD) and its torque
I (ω̇ + PD) + ω × Iω about the centre of mass, the reference's accelerations from differences of the predicted
target's motion fed forward.

Its exit (``plan_exit``) is the same blend flown backwards: s from 1 to 0, from moving with the target to
rest at a point straight out from the target's centre, beyond its reach, turned as the servicer was held
(after a decline, an abort: a servicer must not stay on thrust next to a client it no longer captures).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_dynamics.spatial import cross, cross_rows, exp3_rows, log3_rows, norm, row_norms
from racoon_obdh.planning.capture_planning import ATTITUDE_BANDWIDTH, Motion

TRANSLATION_BANDWIDTH = 0.5  # [rad/s] the centre of mass's loop on the reference (critically damped)
POSES_PER_STEP = 25  # a blend's poses evaluated per ``next`` of its search (``poses``: ~0.2 ms for the 25)
ROLLS_DEG = (0.0, 90.0, 180.0, 270.0)  # the tool's roll about the approach axis a synchronised pose may take
BULGES_M = (0.0, 0.5)  # [m] how much wider than the straight blend its middle may go round the target (b)


def blend(elapsed: float, duration: float) -> tuple[float, float, float]:
    """The rest-to-rest quintic s(t) from 0 to 1 over ``duration`` [s], its rate and acceleration (eq. 5.55)."""
    if elapsed <= 0.0:
        return 0.0, 0.0, 0.0
    if elapsed >= duration:
        return 1.0, 0.0, 0.0
    x = elapsed / duration
    return (x**3 * (10.0 - 15.0 * x + 6.0 * x * x), 30.0 * x * x * (1.0 - x) ** 2 / duration,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / duration**2)  # fmt: skip


@dataclass(frozen=True)
class Reference:
    """Where a synchronisation has the servicer at an instant (world): its centre of mass and base attitude."""

    centre: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    rotation: np.ndarray
    rate: np.ndarray
    angular_acceleration: np.ndarray


TargetAt = Callable[[float], pin.SE3]  # the target's pose at a time (the estimator's prediction)
Turns = tuple[np.ndarray, np.ndarray]  # a blend's two rotation vectors at an instant: the direction's, the attitude's


def unwrapped(turn: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """The rotation vector of ``turn``'s rotation nearest to ``previous`` (θn or (θ − 2π)n): a blend's turn to a
    goal turning with the target stays continuous through half a turn, where the principal one flips."""
    return unwrapped_rows(np.asarray(turn, dtype=float)[None], previous)[0]


def unwrapped_rows(turns: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """``unwrapped`` along a run of instants: each row of ``turns`` (m × 3) continued from the row chosen before it,
    the first from ``previous``."""
    angles = row_norms(turns)
    scales = np.where(angles >= 1e-9, (angles - 2.0 * math.pi) / np.maximum(angles, 1e-9), 1.0)
    chosen = turns.copy()
    last = None if previous is None else tuple(float(value) for value in previous)
    for k, (turn, scale) in enumerate(zip(turns.tolist(), scales.tolist(), strict=True)):
        pick = turn
        if last is not None and scale != 1.0:
            (x, y, z), (a, b, c) = turn, last
            ox, oy, oz = x * scale, y * scale, z * scale
            if (ox - a) ** 2 + (oy - b) ** 2 + (oz - c) ** 2 < (x - a) ** 2 + (y - b) ** 2 + (z - c) ** 2:
                chosen[k] = pick = (ox, oy, oz)
        last = pick
    return chosen


def step_turns(rotations: np.ndarray) -> np.ndarray:
    """The rotation vectors (world axes) from each of a run of attitudes (m × 3 × 3) to the next: log(Rₖ₊₁ Rₖᵀ)."""
    return log3_rows(rotations[1:] @ rotations[:-1].transpose(0, 2, 1))


@dataclass(frozen=True)
class TargetPath:
    """The target's poses at a run of instants, as arrays: ``translations`` (m × 3), ``rotations`` (m × 3 × 3)."""

    translations: np.ndarray
    rotations: np.ndarray

    @classmethod
    def of(cls, poses: Iterable[pin.SE3]) -> TargetPath:
        listed = list(poses)
        return cls(np.array([pose.translation for pose in listed]).reshape(len(listed), 3),
                   np.array([pose.rotation for pose in listed]).reshape(len(listed), 3, 3))  # fmt: skip

    @classmethod
    def of_motion(cls, motion: Iterable[Motion]) -> TargetPath:
        return cls.of(pose for pose, _ in motion)

    def __len__(self) -> int:
        return len(self.translations)

    def __getitem__(self, rows: slice) -> TargetPath:
        return TargetPath(self.translations[rows], self.rotations[rows])


DIFFERENCE_S = 0.05  # [s] the reference's rates and accelerations: central differences this far apart


@dataclass(frozen=True)
class Synchronisation:
    """The servicer flown from rest at ``start_s`` into the pose fixed in the target's frame (``centre_in_target``,
    ``rotation_in_target``: its centre of mass and base attitude there) over ``duration_s``, then held in it — or,
    ``leaving``, the other way: from that pose at ``start_s`` to rest at ``start_centre`` and ``start_rotation``.

    The centre goes round the target, not through it: its distance from the target's centre and its direction
    from it each blend from where it started (fixed in the world) to the goal's (turning with the target),
    the direction along the great circle between them, the distance ``bulge_m`` more at the middle (the
    module's b; an exit is planned straight, b = 0); the attitude turns along exp(s log(R* R₀ᵀ)) R₀."""

    start_s: float
    duration_s: float
    start_centre: np.ndarray  # the centre of mass at the start [m, world]
    start_rotation: np.ndarray  # the base's attitude at the start (world)
    centre_in_target: np.ndarray  # [m, target frame]
    rotation_in_target: np.ndarray
    roll_deg: float  # the tool's roll about the approach axis there
    start_turns: Turns | None = None  # the blend's turns at its start, as planned (the flight continues from them)
    bulge_m: float = 0.0  # b: the blend's distance from the target's centre this much more at its middle
    # An exit: from moving with the target at ``start_s`` to rest at ``start_centre`` and ``start_rotation`` at
    # ``end_s`` (the blend backwards: s from 1 to 0).
    leaving: bool = False

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def progress(self, time: float) -> float:
        """s at ``time``: 0 at rest (``start_centre``, ``start_rotation``), 1 moving with the target."""
        s, _, _ = blend(time - self.start_s, self.duration_s)
        return 1.0 - s if self.leaving else s

    def progress_at(self, times: np.ndarray) -> np.ndarray:
        """``progress`` at each of ``times``."""
        return np.array([self.progress(float(time)) for time in times])

    def distance(self, s: float, start_distance: float, goal_distance: float) -> float:
        """D(s) = (1 − s) ρ₀ + s ρ* + 4 s (1 − s) b: the centre's distance from the target's centre at progress s."""
        return (1.0 - s) * start_distance + s * goal_distance + 4.0 * s * (1.0 - s) * self.bulge_m

    def world_fixed_share(self, time: float, target: pin.SE3) -> float:
        """How much of an error in the target's position the servicer's pose at ``time`` keeps (the target at
        ``target``): the part of the blend still fixed in the world, 1 − s — its distance's, and its direction's,
        which the error turns by about δ/ρ₀ at the distance D(s) the blend has there; a wider blend (D > ρ₀)
        keeps more, a blend closing in less, counted as 1 − s (conservative)."""
        s = self.progress(time)
        start_distance = norm(self.start_centre - target.translation)
        goal_distance = norm(self.centre_in_target)
        distance = self.distance(s, start_distance, goal_distance)
        return (1.0 - s) * max(1.0, distance / max(start_distance, 1e-9))

    def pose(self, time: float, target: pin.SE3, previous: Turns | None = None
             ) -> tuple[np.ndarray, np.ndarray, Turns]:  # fmt: skip
        """The servicer's centre of mass and base attitude (world) at ``time``, the target at ``target``, and the
        blend's turns there (each continued from ``previous``, the turns an instant before: ``unwrapped``)."""
        centres, rotations, turns = self.poses(np.array([time]), TargetPath.of([target]), previous)
        return centres[0], rotations[0], (turns[0, 0], turns[0, 1])

    def poses(self, times: np.ndarray, path: TargetPath, previous: Turns | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """``pose`` at each of ``times`` (increasing), the target at ``path``'s poses: the centres (N × 3), the
        attitudes (N × 3 × 3) and the turns (N × 2 × 3: the direction's, the attitude's), each instant's turns
        continued from the one's before (the first's from ``previous``). The module's formulas, a row an instant."""
        if len(times) != len(path):
            raise ValueError(f"poses: {len(times)} instants, but the target's path has {len(path)} poses")
        s = self.progress_at(times)
        start = self.start_centre - path.translations
        goal = path.rotations @ self.centre_in_target
        start_distance, goal_distance = row_norms(start), row_norms(goal)
        start_direction, goal_direction = start / start_distance[:, None], goal / goal_distance[:, None]
        axis = cross_rows(start_direction, goal_direction)
        axis_length = row_norms(axis)
        angle = np.arctan2(axis_length, np.einsum("ij,ij->i", start_direction, goal_direction))
        for k in np.flatnonzero(axis_length < 1e-9):  # opposite (or the same) directions: any axis across them
            across = np.eye(3)[int(np.argmin(np.abs(start_direction[k])))]
            axis[k] = cross(start_direction[k], across)
            axis_length[k] = norm(axis[k])
        raw_turn = axis / np.maximum(axis_length, 1e-12)[:, None] * angle[:, None]
        turn = unwrapped_rows(raw_turn, None if previous is None else previous[0])
        direction = np.einsum("nij,nj->ni", exp3_rows(s[:, None] * turn), start_direction)
        distance = self.distance(s, start_distance, goal_distance)
        centres = path.translations + distance[:, None] * direction
        to_goal = path.rotations @ self.rotation_in_target @ self.start_rotation.T
        attitude_turn = unwrapped_rows(log3_rows(to_goal), None if previous is None else previous[1])  # world axes
        rotations = exp3_rows(s[:, None] * attitude_turn) @ self.start_rotation
        return centres, rotations, np.stack([turn, attitude_turn], axis=1)

    def reference(self, time: float, target_at: TargetAt, previous: Turns | None = None) -> tuple[Reference, Turns]:
        """The pose at ``time`` with its rates and accelerations, the target where ``target_at`` has it: one-sided
        differences ``DIFFERENCE_S`` apart forward, to second order (the estimator predicts forward of its last fix
        only); and the turns at ``time`` (``pose``'s, for the next)."""
        h = DIFFERENCE_S
        times = time + h * np.arange(4.0)
        centres, rotations, turns = self.poses(times, TargetPath.of(target_at(t) for t in times), previous)
        c0, c1, c2, c3 = centres
        r01, r12, r23 = step_turns(rotations)
        return Reference(c0, (4.0 * c1 - 3.0 * c0 - c2) / (2.0 * h), (2.0 * c0 - 5.0 * c1 + 4.0 * c2 - c3) / h**2,
                         rotations[0], (3.0 * r01 - r12) / (2.0 * h), (3.0 * r12 - 2.0 * r01 - r23) / h**2
                         ), (turns[0, 0], turns[0, 1])  # fmt: skip

    def wrench(self, reference: Reference, mass: float, inertia: np.ndarray, centre: np.ndarray,
               velocity: np.ndarray, rotation: np.ndarray, rate: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """The force [N] and torque about the centre of mass [N·m] (world) that keep the servicer (``mass``, locked
        ``inertia`` in world axes; its centre ``centre`` moving at ``velocity``, its attitude ``rotation`` turning
        at ``rate``) on ``reference``: critically damped loops at ``TRANSLATION_BANDWIDTH`` and
        ``ATTITUDE_BANDWIDTH`` around the reference's accelerations, and the gyroscopic ω × Iω."""
        k, g = TRANSLATION_BANDWIDTH, ATTITUDE_BANDWIDTH
        pull = reference.acceleration + 2.0 * k * (reference.velocity - velocity) + k * k * (reference.centre - centre)
        error = pin.log3(reference.rotation @ np.asarray(rotation).T)  # world axes
        turn = reference.angular_acceleration + 2.0 * g * (reference.rate - rate) + g * g * error
        inertia = np.asarray(inertia)
        return mass * pull, inertia @ turn + cross(rate, inertia @ rate)


@dataclass(frozen=True)
class SynchronisationLimits:
    """How long a synchronisation's blend may take, and how it is searched and checked."""

    min_duration_s: float = 8.0
    max_duration_s: float = 60.0
    duration_step_s: float = 2.0
    check_interval_s: float = 0.1  # the blend's clearances checked at instants this far apart …
    peak_stride: int = 2  # … its accelerations at every second of them


def synchronised_pose(capture_point: pin.SE3, tool_in_base: pin.SE3, centre_in_base: np.ndarray,
                      standoff: float, approach_axis: int, roll_deg: float
                      ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The servicer's centre of mass and base attitude in the target's frame that put the tool (``tool_in_base``
    with the arm held) at ``standoff`` in front of ``capture_point`` (target frame) on its approach axis, the
    tool's frame the capture frame's turned by ``roll_deg`` about that axis."""
    axis = np.eye(3)[approach_axis]
    roll = pin.SE3(pin.exp3(math.radians(roll_deg) * axis), np.zeros(3))
    tool = capture_point * roll * pin.SE3(np.eye(3), -standoff * axis)
    base = tool * tool_in_base.inverse()
    return base.act(np.asarray(centre_in_base, dtype=float)), base.rotation.copy()


def plan_synchronisation(centre: np.ndarray, rotation: np.ndarray, tool_in_base: pin.SE3, centre_in_base: np.ndarray,
                         start_s: float, predict_at: Sequence[Motion], capture_point: pin.SE3,
                         standoff: float, approach_axis: int, acceleration_limit: float,
                         angular_acceleration_limit: float, roll_deg: float,
                         limits: SynchronisationLimits | None = None, bulge_m: float = 0.0
                         ) -> Generator[None, None, Synchronisation | str]:  # fmt: skip
    """The quickest synchronisation from ``start_s`` (the servicer at rest, its centre of mass at ``centre``, its
    base's attitude ``rotation``) whose reference keeps within ``acceleration_limit`` [m/s²] and
    ``angular_acceleration_limit`` [rad/s²] at every instant of its blend, or why there is none. ``predict_at``:
    the target's predicted motion at ``start_s + k · check_interval_s`` for k = 0 … the longest blend; ``roll_deg``:
    the tool's roll about the approach axis there (``synchronised_pose``); ``bulge_m``: the blend's bulge b. A
    duration tried per ``next``."""
    centre_in_target, rotation_in_target = synchronised_pose(capture_point, tool_in_base, centre_in_base, standoff,
                                                             approach_axis, roll_deg)  # fmt: skip

    def joining(duration: float) -> Synchronisation:
        return Synchronisation(start_s, duration, np.array(centre, dtype=float), np.array(rotation, dtype=float),
                               centre_in_target, rotation_in_target, roll_deg, bulge_m=bulge_m)  # fmt: skip

    # Over the blend and then held as long as the prediction goes (the capture after it): a nutating tumble's hold
    # asks for a changing acceleration too.
    return (yield from quickest_blend(joining, predict_at, acceleration_limit, angular_acceleration_limit,
                                      limits or SynchronisationLimits(), held=True))  # fmt: skip


def exit_pose(sync: Synchronisation, target: pin.SE3, distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Where an exit from ``sync`` at the target's pose ``target`` brings the servicer to rest: its centre of mass
    ``distance_m`` from the target's centre straight out along where it is held, its attitude as held there."""
    held = target.rotation @ sync.centre_in_target
    return (target.translation + distance_m * held / max(norm(held), 1e-12),
            target.rotation @ sync.rotation_in_target)  # fmt: skip


def plan_exit(sync: Synchronisation, start_s: float, predict_at: Sequence[Motion], distance_m: float,
              acceleration_limit: float, angular_acceleration_limit: float, limits: SynchronisationLimits | None = None
              ) -> Generator[None, None, Synchronisation | str]:  # fmt: skip
    """The quickest exit from ``sync`` at ``start_s``: the blend backwards to rest at ``exit_pose`` (the target
    where ``predict_at[0]`` has it), within the acceleration limits at every instant, or why there is none;
    ``predict_at`` as ``plan_synchronisation``'s."""
    centre, rotation = exit_pose(sync, predict_at[0][0], distance_m)

    def leaving(duration: float) -> Synchronisation:
        return Synchronisation(start_s, duration, centre, rotation, sync.centre_in_target, sync.rotation_in_target,
                               sync.roll_deg, leaving=True)  # fmt: skip

    return (yield from quickest_blend(leaving, predict_at, acceleration_limit, angular_acceleration_limit,
                                      limits or SynchronisationLimits(), held=False))  # fmt: skip


def quickest_blend(flight_of: Callable[[float], Synchronisation], predict_at: Sequence[Motion],
                   acceleration_limit: float, angular_acceleration_limit: float, limits: SynchronisationLimits,
                   held: bool) -> Generator[None, None, Synchronisation | str]:  # fmt: skip
    """The shortest of ``flight_of(duration)`` (``limits``' durations) whose pose keeps within the limits at every
    instant of ``predict_at`` (``check_interval_s`` apart from its start) over its blend (``held``: and on as
    long as the prediction goes), or why there is none. A duration tried per ``next``."""
    dt = limits.check_interval_s
    worst = (math.inf, math.inf)
    path = TargetPath.of_motion(predict_at)  # every duration's blend is checked against the same prediction
    for duration in np.arange(limits.min_duration_s, limits.max_duration_s + 1e-9, limits.duration_step_s):
        count = math.ceil(duration / dt - 1e-9)
        if count + 2 > len(predict_at):
            break
        flight = flight_of(float(duration))
        flight = dataclasses.replace(flight, start_turns=flight.pose(flight.start_s, predict_at[0][0])[2])
        motion = path if held else path[: count + 3]  # (at rest after an exit's blend)
        linear, angular = yield from peak_accelerations(flight, motion[:: limits.peak_stride], dt * limits.peak_stride)
        if linear <= acceleration_limit and angular <= angular_acceleration_limit:
            return flight
        worst = min(worst, (linear / acceleration_limit, angular / angular_acceleration_limit), key=max)
    return (f"no {'synchronisation' if held else 'exit'} within {limits.max_duration_s:g} s: at best its blend needs "
            f"{worst[0]:.0%} of the thrust and {worst[1]:.0%} of the wheels' torque it may take")  # fmt: skip


def rolls_by_turn(capture_point: pin.SE3, tool_in_base: pin.SE3, target: pin.SE3, rotation: np.ndarray,
                  approach_axis: int) -> list[float]:  # fmt: skip
    """``ROLLS_DEG``, the least turn from the base's attitude ``rotation`` to its synchronised one (the target at
    ``target``) first."""

    def turn(roll: float) -> float:
        _, in_target = synchronised_pose(capture_point, tool_in_base, np.zeros(3), 0.0, approach_axis, roll)
        return norm(pin.log3(target.rotation @ in_target @ np.asarray(rotation).T))

    return sorted(ROLLS_DEG, key=turn)


def pose_chunks(flight: Synchronisation, times: np.ndarray, path: TargetPath, turns: Turns | None
                ) -> Iterator[tuple[np.ndarray, np.ndarray]]:  # fmt: skip
    """``flight.poses`` at ``times``, the target at ``path``'s poses, ``POSES_PER_STEP`` instants at a time (its
    centres and attitudes), each chunk's turns continued from the chunk's before (the first's from ``turns``)."""
    for first in range(0, len(times), POSES_PER_STEP):
        rows = slice(first, first + POSES_PER_STEP)
        centres, rotations, chunk_turns = flight.poses(times[rows], path[rows], turns)
        turns = (chunk_turns[-1, 0], chunk_turns[-1, 1])
        yield centres, rotations


def peak_accelerations(flight: Synchronisation, motion: TargetPath, dt: float
                       ) -> Generator[None, None, tuple[float, float]]:  # fmt: skip
    """The largest linear and angular acceleration of ``flight``'s pose, the target at ``motion``'s poses at
    ``flight.start_s + k dt``: second differences of its centre and attitude; ``POSES_PER_STEP`` poses per
    ``next``."""
    centres, rotations = [], []
    times = flight.start_s + dt * np.arange(len(motion))
    for chunk_centres, chunk_rotations in pose_chunks(flight, times, motion, flight.start_turns):
        centres.append(chunk_centres)
        rotations.append(chunk_rotations)
        if len(chunk_centres) == POSES_PER_STEP:
            yield
    centre, rotation = np.concatenate(centres), np.concatenate(rotations)
    velocities = np.diff(centre, axis=0) / dt
    rates = step_turns(rotation) / dt
    linear = float(np.max(row_norms(np.diff(velocities, axis=0)))) / dt
    angular = float(np.max(row_norms(np.diff(rates, axis=0)))) / dt
    yield
    return linear, angular
