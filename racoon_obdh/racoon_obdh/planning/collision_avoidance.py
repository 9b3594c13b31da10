"""Collision avoidance with one or two control points (thesis §4.3).

Control points come from coal: each link is a capsule, each obstacle a coal primitive. For a
link and an obstacle, coal gives the nearest pair (P1 on the link, P1' on the obstacle) at
distance d1, with the escape normal n1 = (P1 − P1')/‖P1 − P1'‖. The **maximum-projection-distance
point** P2 is the link's point farthest from the obstacle, with its distance d2. Table 4.1 finds
it by clipping the link into the Voronoi regions of the obstacle's features and taking the
largest of the per-region distances (``min_max``); distance to a convex obstacle is convex along
a segment, so that maximum is at one of the link's ends, and here P2 is the end of the link's axis
with the larger coal distance (a sphere of the link's radius at each end). This replaces Table
4.1's segment–segment and segment–triangle clipping on coal's primitives. When a link turns past
an obstacle's face its nearest point jumps from one end to the other (the obstacle is not
strictly convex); P1 and P2 then swap roles, and the blend of eq. 4.32, symmetric in the two,
moves the control point P0 continuously.

Velocities (eq. 4.33–4.37): the primary task by J_e⁺ (weighted by α_e, which cancels it inside the
unsafe distance), plus for each control point within the influence distance a one-dimensional
escape in the null space of J_e along n0 = n1, weighted by α_d and w_i, with the escape rate
α_c v_o. The control points are either the closest link's for each obstacle (``control_point``)
or one for every link inside the influence distance (``control_points_inside``: eq. 4.36–4.37
summed over link–obstacle pairs, as §5.3.2 does for the NMPC's dampers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import coal
import numpy as np
import pinocchio as pin

from racoon_dynamics.spatial import cross, norm
from racoon_obdh.planning.task_priority import pseudo_inverse


@dataclass(frozen=True)
class AvoidanceParameters:
    """Thesis §4.3.3: d_if = 0.1 m, d_sr = 0.05 m, d_uf = 0.02 m, v_o = 5 m/s."""

    influence: float = 0.10
    security: float = 0.05
    unsafe: float = 0.02
    nominal_speed: float = 5.0


def alpha_c(distance: float, p: AvoidanceParameters) -> float:
    """Eq. 4.33: the escape gain, zero at the security distance, growing as the link closes in."""
    return (p.security / distance) ** 2 - 1.0 if distance < p.security else 0.0


def alpha_d(distance: float, p: AvoidanceParameters) -> float:
    """Eq. 4.35: how much of the homogeneous (null-space) solution acts; a cosine ramp d_if → d_sr.

    The thesis prints the ramp's interval as d_if ≤ d1 < d_sr; it is d_sr < d1 < d_if.
    """
    if distance >= p.influence:
        return 0.0
    if distance <= p.security:
        return 1.0
    return 0.5 * (1.0 + math.cos(math.pi * (distance - p.security) / (p.influence - p.security)))


def alpha_e(distance: float, p: AvoidanceParameters) -> float:
    """The primary task is cancelled when the link is within the unsafe distance (§4.3.2)."""
    return 0.0 if distance <= p.unsafe else 1.0


def blend_control_points(
    point_1: np.ndarray, distance_1: float, point_2: np.ndarray, distance_2: float, influence: float
) -> np.ndarray:
    """Eq. 4.32: P0 = ((d_if − d1) P1 + (d_if − d2) P2) / (2 d_if − d1 − d2).

    Weights are clamped at zero: a point beyond the influence distance does not pull P0 (the
    printed formula would give it a negative weight).
    """
    weight_1 = max(influence - distance_1, 0.0)
    weight_2 = max(influence - distance_2, 0.0)
    if weight_1 + weight_2 == 0.0:
        return point_1.copy()
    return (weight_1 * point_1 + weight_2 * point_2) / (weight_1 + weight_2)


@dataclass(frozen=True)
class ControlPoint:
    """Where and how a link must escape one obstacle."""

    link: int
    point: np.ndarray  # P0 (P1 for the one-point method), world [m]
    normal: np.ndarray  # n0 = n1, unit, obstacle → link
    distance: float  # d1 [m]
    nearest: np.ndarray  # P1
    mpd: np.ndarray | None  # P2, the maximum-projection-distance point (two-point method, inside d_if)
    mpd_distance: float | None  # d2 [m]
    on_obstacle: np.ndarray | None = None  # coal's nearest point on the obstacle, world [m]


@dataclass(frozen=True)
class Capsule:
    """A link: the segment ``start``–``end`` swept by a sphere of ``radius``."""

    start: np.ndarray
    end: np.ndarray
    radius: float


_IDENTITY = np.eye(3)
_REQUEST = coal.DistanceRequest()  # read-only, so shared; a DistanceResult is made per call


def _transform(position: np.ndarray, rotation: np.ndarray | None = None) -> coal.Transform3s:
    return coal.Transform3s(_IDENTITY if rotation is None else rotation, position)


def capsule_placement(link: Capsule) -> tuple[coal.Capsule, coal.Transform3s]:
    """coal's capsule lies along its local z: rotate z onto the link's axis."""
    axis = link.end - link.start
    length = norm(axis)
    z = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = cross(helper, z)
    x /= np.linalg.norm(x)
    rotation = np.column_stack([x, cross(z, x), z])
    return coal.Capsule(link.radius, length), _transform(0.5 * (link.start + link.end), rotation)


@dataclass(frozen=True)
class Obstacle:
    name: str
    shape: coal.CollisionGeometry
    placement: coal.Transform3s


def distance_pair(
    shape_a: coal.CollisionGeometry, placement_a: coal.Transform3s, obstacle: Obstacle
) -> tuple[float, np.ndarray, np.ndarray]:
    result = coal.DistanceResult()
    coal.distance(shape_a, placement_a, obstacle.shape, obstacle.placement, _REQUEST, result)
    return float(result.min_distance), np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())


def distance_to(shape_a: coal.CollisionGeometry, placement_a: coal.Transform3s, obstacle: Obstacle) -> float:
    """Only the distance (the nearest points are not copied out)."""
    result = coal.DistanceResult()
    return float(coal.distance(shape_a, placement_a, obstacle.shape, obstacle.placement, _REQUEST, result))


class BodyShape(Protocol):
    """A shape fixed on a moving body (racoon_dynamics.models.TargetObstacle): its placement in the body's frame."""

    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3


def obstacles_at(shapes: Sequence[BodyShape], body: pin.SE3) -> list[Obstacle]:
    """The body's shapes as obstacles in the world, the body at ``body`` (the target where it is, or predicted)."""
    obstacles = []
    for shape in shapes:
        world = body * shape.placement
        obstacles.append(Obstacle(shape.name, shape.shape, coal.Transform3s(world.rotation, world.translation)))
    return obstacles


def clearances(shape: coal.CollisionGeometry, placement: coal.Transform3s, obstacles: Sequence[Obstacle]
               ) -> list[tuple[float, np.ndarray, np.ndarray]]:  # fmt: skip
    """``shape`` at ``placement`` against each obstacle: (coal's signed distance, the nearest point on the
    shape, the unit normal away from the obstacle). Overlapping, coal's nearest points cross over, so the
    normal is taken the other way; touching (no direction between them), away from the obstacle's centre."""
    result = []
    centre = np.asarray(placement.getTranslation())
    for obstacle in obstacles:
        gap, on_shape, on_obstacle = distance_pair(shape, placement, obstacle)
        away = on_shape - on_obstacle if gap >= 0.0 else on_obstacle - on_shape
        if norm(away) < 1e-9:
            away = centre - np.asarray(obstacle.placement.getTranslation())
        result.append((gap, on_shape, away / max(norm(away), 1e-12)))
    return result


NearestPair = tuple[float, np.ndarray, np.ndarray]  # coal's distance, the nearest point on the link, on the obstacle


def nearest_pairs(links: Sequence[Capsule], obstacle: Obstacle) -> list[NearestPair]:
    """Each link's coal distance and nearest points to ``obstacle``."""
    return [distance_pair(*capsule_placement(link), obstacle) for link in links]


def control_point(links: Sequence[Capsule], obstacle: Obstacle, two_points: bool, influence: float,
                  pairs: Sequence[NearestPair] | None = None) -> ControlPoint:  # fmt: skip
    """The control point of the link closest to ``obstacle`` (one- or two-point method); ``pairs``:
    ``nearest_pairs(links, obstacle)`` when the caller has them already."""
    pairs = pairs or nearest_pairs(links, obstacle)
    index = min(range(len(links)), key=lambda k: pairs[k][0])
    return control_point_from_nearest(links[index], index, obstacle, *pairs[index], two_points, influence)


def control_points_inside(
    links: Sequence[Capsule],
    obstacle: Obstacle,
    two_points: bool,
    influence: float,
    pairs: Sequence[NearestPair] | None = None,
) -> list[ControlPoint]:
    """A control point for every link within the influence distance of ``obstacle`` (eq. 4.36 over pairs).

    Links that lie along a face at nearly equal distances each keep their own point, so the
    escape does not jump from link to link as the closest one changes.
    """
    pairs = pairs or nearest_pairs(links, obstacle)
    return [
        control_point_from_nearest(link, index, obstacle, *pair, two_points, influence)
        for index, (link, pair) in enumerate(zip(links, pairs, strict=True))
        if pair[0] < influence
    ]


def control_point_from_nearest(
    link: Capsule,
    index: int,
    obstacle: Obstacle,
    distance: float,
    on_link: np.ndarray,
    on_obstacle: np.ndarray,
    two_points: bool,
    influence: float,
) -> ControlPoint:
    """The control point, given coal's nearest pair between ``link`` and ``obstacle``."""
    gap = on_link - on_obstacle
    length = norm(gap)
    if length > 1e-12:
        # coal's nearest points cross over once the shapes overlap (signed distance < 0): p1 − p2 then points
        # into the obstacle, and a damper along it would push the link deeper.
        normal = gap / length if distance >= 0.0 else -gap / length
    else:  # touching: escape from the obstacle's centre
        normal = on_link - np.array(obstacle.placement.getTranslation())
        normal /= max(norm(normal), 1e-12)
    # The nearest point on the link's axis (coal's point is on the capsule's surface).
    axis = link.end - link.start
    s = float(np.clip((on_link - link.start) @ axis / (axis @ axis), 0.0, 1.0))
    nearest = link.start + s * axis
    if not two_points or distance >= influence:
        # (Beyond d_if the farther point is not sought: d2 ≥ d1 ≥ d_if, so eq. 4.32's clamped weights give P0 = P1
        # and no damper acts at either point.)
        return ControlPoint(index, nearest, normal, distance, nearest, None, None, np.array(on_obstacle))
    # P2: Table 4.1's maximum over the Voronoi-clipped pieces, which is the farther end of the axis.
    end_sphere = coal.Sphere(link.radius)
    start_distance = distance_to(end_sphere, _transform(link.start), obstacle)
    end_distance = distance_to(end_sphere, _transform(link.end), obstacle)
    mpd, mpd_distance = (link.start, start_distance) if start_distance >= end_distance else (link.end, end_distance)
    blended = blend_control_points(nearest, distance, mpd, mpd_distance, influence)
    return ControlPoint(index, blended, normal, distance, nearest, mpd.copy(), mpd_distance, np.array(on_obstacle))


def avoidance_velocities(
    end_effector_jacobian: np.ndarray,
    end_effector_rate: np.ndarray,
    point_jacobians: Sequence[np.ndarray],
    points: Sequence[ControlPoint],
    p: AvoidanceParameters,
    primary_rate: np.ndarray | None = None,
    null_space: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 4.36–4.37: θ̇ = α_e J_e⁺ ẋ_e + Σ_i w_i α_di (J_di N_e)⁺ (α_ci v_o − J_di θ̇_e).

    ``point_jacobians[i]`` is the positional Jacobian of ``points[i].point`` on its link;
    J_di = n_iᵀ J_Pi, N_e = E − J_e⁺J_e. θ̇_e is the primary motion actually commanded
    (α_e J_e⁺ ẋ_e); the thesis writes J_di J_e⁺ ẋ_d, its feed-forward part. ``primary_rate``
    replaces J_e⁺ ẋ_e by a joint rate already solved for the primary task (for example by STR), and
    ``null_space`` N_e when that solver has it (both skip an SVD of J_e).
    """
    if primary_rate is None or null_space is None:
        inverse = pseudo_inverse(end_effector_jacobian)
        null_space = np.eye(end_effector_jacobian.shape[1]) - inverse @ end_effector_jacobian
        if primary_rate is None:
            primary_rate = inverse @ end_effector_rate
    active = [(point, jacobian) for point, jacobian in zip(points, point_jacobians, strict=True)
              if point.distance < p.influence]  # fmt: skip
    closest = min((point.distance for point, _ in active), default=math.inf)
    primary = alpha_e(closest, p) * primary_rate
    rate = primary.copy()
    total = sum(p.influence - point.distance for point, _ in active)
    for point, jacobian in active:
        weight = (p.influence - point.distance) / total  # eq. 4.37
        distance_jacobian = point.normal @ jacobian  # J_d = n0ᵀ J_P0, 1 × n
        projected = distance_jacobian @ null_space
        norm2 = float(projected @ projected)
        if norm2 < 1e-12:
            continue  # no redundancy left to move this point without the primary task
        projected_inverse = projected / norm2  # eq. 4.30: a scalar to invert
        escape = alpha_c(point.distance, p) * p.nominal_speed - float(distance_jacobian @ primary)
        rate = rate + weight * alpha_d(point.distance, p) * projected_inverse * escape
    return rate
