"""Keeping the servicer out of the tumbling target's way: the base's collision course and its evasion.

Beyond the thesis (issue 18): its servicer is free-floating until the capture, so nothing but the arm
moves. But the default target's panels reach 2.53 m from its centre, and the servicer's centre of mass
sits 2.05 m from it with the fixture in the arm's reach: about some tumble axes a panel comes through
the servicer's bus, which no arm motion prevents (two of twelve ``near`` campaign runs were hit so, 22
and 44 s into the run). The OBDH therefore looks ahead (racoon_obdh.onboard, the ``evade_*`` parameters):
the target where its estimator predicts it every half second over ``evade_lookahead_s`` against the
servicer with its arm stowed (what is left once the arm has retreated), and where that comes closer
than ``evade_clearance_m`` within ``evade_lead_s``, the base flies out of the target's reach with its
thrusters (the auto-flying mode, thesis §2.1): straight away from the target's centre until the two
bounding spheres are ``evade_margin_m`` apart, where no attitude of the target reaches it, then at rest.

The base is driven by the force f_b of eq. 3.17 alone, so the servicer's centre of mass follows
c̈ = f_b / m exactly; the OBDH dead-reckons it from the force it commands (``CentreOfMass``), and its
world stays the inertial frame where the centre of mass was at rest at the start. A torque r × f_b
(r: the centre of mass from the base origin) goes with the force, so that the thrust does not turn the
servicer: the angular momentum about the centre of mass stays zero (eq. 5.5 keeps holding).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Iterable, Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from racoon_dynamics.spatial import cross, norm
from racoon_obdh.planning.capture_planning import part_name
from racoon_obdh.planning.collision_avoidance import BodyShape, distance_pair, obstacles_at


def bounding_radius(shapes: Iterable[tuple[coal.CollisionGeometry, pin.SE3]], centre: np.ndarray) -> float:
    """The radius about ``centre`` of a sphere holding every shape at its placement (coal's AABB radius; each
    shape's local AABB is computed, as coal does before a query)."""
    radius = 0.0
    for shape, placement in shapes:
        shape.computeLocalAABB()
        middle = placement.act(np.asarray(shape.aabb_center))
        radius = max(radius, norm(middle - centre) + float(shape.aabb_radius))
    return radius


def target_radius(target_shapes: Sequence[BodyShape]) -> float:
    """How far from its centre of mass any part of the target reaches, whatever its attitude."""
    return bounding_radius(((s.shape, s.placement) for s in target_shapes), np.zeros(3))


@dataclass
class CentreOfMass:
    """The servicer's centre of mass in the OBDH's world, dead-reckoned from the commanded base force."""

    mass: float
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def advance(self, force_world: np.ndarray, dt: float) -> None:
        """A constant force over ``dt``: c̈ = f / m, integrated exactly."""
        acceleration = np.asarray(force_world, dtype=float) / self.mass
        self.position = self.position + self.velocity * dt + 0.5 * acceleration * dt**2
        self.velocity = self.velocity + acceleration * dt


def evasion_goal(servicer_centre: np.ndarray, target_centre: np.ndarray, reach_m: float, margin_m: float
                 ) -> np.ndarray:  # fmt: skip
    """Where the servicer's centre of mass is out of the target's reach: straight away from the target's centre
    until they are ``reach_m`` (the two bounding radii) plus ``margin_m`` apart."""
    away = servicer_centre - target_centre
    distance = norm(away)
    direction = away / distance if distance > 1e-9 else np.array([0.0, 0.0, 1.0])
    return target_centre + direction * max(distance, reach_m + margin_m)


AT_REST_M, AT_REST_MPS = 0.01, 0.001  # an evasion is over this close to its goal, this slow
AT_REST_RAD_S = 1e-4  # a base flight's turn is over this slow (the gyro's noise: 1.7e-5 rad/s an axis)


def at_rest(offset: np.ndarray, velocity: np.ndarray) -> bool:
    """Whether the centre of mass is at the evasion's goal (``offset`` from it) and at rest."""
    return norm(offset) < AT_REST_M and norm(velocity) < AT_REST_MPS


def evasion_force(offset: np.ndarray, velocity: np.ndarray, mass: float, force_limit: float, speed_gain: float
                  ) -> np.ndarray:  # fmt: skip
    """The force [N, world] that brings the centre of mass to rest ``offset`` ahead: a velocity loop on the
    braking curve v = √(2·a·d) with half the thrusters' acceleration a (the rest is the loop's), at most
    ``force_limit`` in magnitude (so that no axis of the base is clipped)."""
    distance = norm(offset)
    braking = 0.5 * force_limit / mass
    speed = min(math.sqrt(2.0 * braking * distance), speed_gain * distance)
    wanted = offset / distance * speed if distance > 1e-9 else np.zeros(3)
    force = mass * 4.0 * speed_gain * (wanted - velocity)
    size = norm(force)
    return force * (force_limit / size) if size > force_limit else force


def base_wrench(force_world: np.ndarray, base_rotation: np.ndarray, centre_in_base: np.ndarray,
                torque_limit: float, torque_world: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The base-frame wrench [f, n] that pushes the centre of mass with ``force_world`` and turns the servicer
    about it with ``torque_world`` (none: not at all; n = r × f + τ), within the wheels' torque limit on every
    axis: the force scaled as a whole until its r × f fits, then the turn's torque scaled as a whole into what is
    left (a turn's transient never throttles the thrust); and the force it applies, in the world."""
    force = base_rotation.T @ np.asarray(force_world, dtype=float)
    lever = cross(centre_in_base, force)
    scale = min(1.0, torque_limit / max(float(np.abs(lever).max()), 1e-12))
    force, lever = scale * force, scale * lever
    torque = lever
    if torque_world is not None:
        turn = base_rotation.T @ np.asarray(torque_world, dtype=float)
        room = torque_limit - np.abs(lever)
        needed = np.abs(turn)
        fits = min([1.0] + [float(r / n) for r, n in zip(room, needed, strict=True) if n > 1e-12])
        torque = lever + max(fits, 0.0) * turn
    return np.concatenate([force, torque]), base_rotation @ force


@dataclass(frozen=True)
class Course:
    """A collision course: when the target would come closest to the stowed servicer, how close, what with what."""

    time: float
    gap_m: float
    body: str  # the servicer's
    part: str  # the target's
    needed_m: float = math.nan  # the clearance it needed there


def collision_course(servicer_shapes: Sequence[tuple[coal.CollisionGeometry, pin.SE3, str]],
                     target_shapes: Sequence[BodyShape], motion: Iterable[pin.SE3], times: Sequence[float],
                     clearance_m: float | Callable[[float], float]
                     ) -> Generator[None, None, Course | None]:  # fmt: skip
    """The first predicted instant the target comes closer than ``clearance_m`` to the servicer's shapes (its
    bus and stowed arm, where they are now), or None; one instant per ``next``, so that no control period
    pays for the whole look ahead. ``clearance_m`` may be a function of the lever: how far from the target's
    centre its point nearest the servicer is (its prediction's uncertainty grows with it:
    racoon_obdh.target_estimation.PointUncertainty), growing with it: pairs whose bounding spheres stay apart
    by the clearance at the part's farthest lever are not measured. (The nearest point's lever, not the
    largest a point nearly as near has: on a panel seen edge-on, a point a little farther and farther out may
    need a few millimetres more.)"""
    needed = clearance_m if callable(clearance_m) else (lambda _lever: clearance_m)
    placed = []
    for shape, at, name in servicer_shapes:
        radius = bounding_radius([(shape, at)], at.translation)
        placed.append((shape, coal.Transform3s(at.rotation, at.translation), name, at.translation.copy(), radius))
    spheres = [bounding_radius([(s.shape, pin.SE3.Identity())], np.zeros(3)) for s in target_shapes]
    levers = [norm(s.placement.translation) + reach for s, reach in zip(target_shapes, spheres, strict=True)]
    for time, target in zip(times, motion, strict=False):
        obstacles = obstacles_at(target_shapes, target)
        centres = [target.act(s.placement.translation) for s in target_shapes]
        for shape, at, name, centre, radius in placed:
            for obstacle, middle, reach, lever in zip(obstacles, centres, spheres, levers, strict=True):
                if norm(middle - centre) - radius - reach >= needed(lever):
                    continue
                gap, _, on_target = distance_pair(shape, at, obstacle)
                clearance = needed(norm(on_target - target.translation))
                if not gap >= clearance:  # (NaN: no clearance is enough)
                    return Course(float(time), float(gap), name, part_name(obstacle.name), clearance)
        yield
    return None
