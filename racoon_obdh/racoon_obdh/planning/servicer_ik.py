"""One velocity-level IK step of the 7-DOF servicer arm: STR on the tool task, collision avoidance in its null space.

The tool task uses the generalized Jacobian (eq. 5.6) so the base's reaction is accounted for;
STR (eq. 4.14) reshapes it near singularities; the two-control-point avoidance (eq. 4.32–4.37)
against coal obstacles acts in the tool task's null space. The arm's links are the coal capsules of
racoon_dynamics' model. This is what the planner runs each control period (and what
``bench/planning`` times).

Joint limits (``step``'s ``limit_horizon_s``). The thesis's planner leaves them to the NMPC's
output constraints (eq. 5.37), which hold a joint at its limit and let the others follow their
references: near a limit the tool then moves off the commanded direction, for good when nothing
feeds the tool's pose back (a tele-operated stroke went sideways by half its travel with joint 6 at
its limit). Given a horizon, the step keeps each joint's rate within its rate limit and within what
reaches its position limit no sooner than that (the NMPC's whole prediction horizon, so the joint
reference the NMPC gets never crosses a limit), and a joint held there leaves its share
of the tool twist to the others (``saturate_in_null_space``, SNS): the tool keeps its direction, and
slows only where the free joints cannot take it all (or would take it only near a singularity, their
σ_min below STR's σ_uf: the elbow at its limit; then the tool slows to a stop on its line). A link
inside the influence distance keeps its escape (its distance rate, eq. 4.35) at least at the tool's
share (``saturate_keeping_escape``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from racoon_dynamics.models import ARM_LINKS
from racoon_obdh.planning.collision_avoidance import (
    AvoidanceParameters,
    Capsule,
    ControlPoint,
    Obstacle,
    avoidance_velocities,
    control_point_from_nearest,
)
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.task_priority import (
    STRParameters,
    Task,
    prioritized_velocities,
    saturate_in_null_space,
    saturate_keeping_escape,
)


@dataclass(frozen=True)
class IKResult:
    joint_rate: np.ndarray
    sigma_min: float
    reconstructed: bool
    control_points: tuple[ControlPoint, ...]
    task_scale: float = 1.0  # the share of the tool twist realised within the joint limits (1: all of it)
    limited: tuple[int, ...] = ()  # joints (0-based) held at their limit's rate bound


class ServicerIK:
    def __init__(
        self,
        kinematics: ServicerKinematics,
        obstacles: Sequence[Obstacle] = (),
        str_parameters: STRParameters | None = None,
        avoidance: AvoidanceParameters | None = None,
        two_points: bool = True,
    ) -> None:
        self.kinematics = kinematics
        self.probe = ServicerKinematics(kinematics.servicer)  # for STR's look-ahead, leaves the main one intact
        self.str_parameters = str_parameters or STRParameters()
        self.avoidance = avoidance or AvoidanceParameters()
        self.two_points = two_points
        geometry = kinematics.servicer.geometry
        ids = kinematics.servicer.link_geometry_ids
        self.link_names = [name for name in ARM_LINKS if name != "gripper"]  # the gripper's motion is the task
        self.link_objects = [geometry.geometryObjects[ids[name]] for name in self.link_names]
        self.set_obstacles(obstacles)

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Links × obstacles as one Pinocchio geometry model: coal's distances in one C++ loop."""
        self.obstacles = list(obstacles)
        self.geometry = pin.GeometryModel()
        for obj in self.link_objects:
            self.geometry.addGeometryObject(pin.GeometryObject(obj))
        n_links = len(self.link_objects)
        for obstacle in self.obstacles:
            placement = pin.SE3(obstacle.placement.getRotation(), obstacle.placement.getTranslation())
            index = self.geometry.addGeometryObject(pin.GeometryObject(obstacle.name, 0, 0, placement, obstacle.shape))
            for link in range(n_links):
                self.geometry.addCollisionPair(pin.CollisionPair(link, index))
        self.geometry_data = pin.GeometryData(self.geometry)

    def link_capsule(self, link: int) -> Capsule:
        """Link ``link``'s capsule as a world segment, from the current configuration."""
        obj = self.link_objects[link]
        placement = self.geometry_data.oMg[link]  # placed by the last control_points()
        half = placement.rotation[:, 2] * obj.geometry.halfLength
        centre = placement.translation
        return Capsule(centre - half, centre + half, obj.geometry.radius)

    def move_obstacles(self, placements: Sequence[pin.SE3]) -> None:
        """New world placements for the obstacles (a moving target), same order as set_obstacles."""
        first = len(self.link_objects)
        for index, placement in enumerate(placements):
            self.geometry.geometryObjects[first + index].placement = placement
        self.obstacles = [
            Obstacle(o.name, o.shape, coal.Transform3s(p.rotation, p.translation))
            for o, p in zip(self.obstacles, placements, strict=True)
        ]

    def control_points(self) -> list[ControlPoint]:
        """One control point per obstacle, on the link closest to it (kinematics already updated)."""
        pin.updateGeometryPlacements(self.kinematics.model, self.kinematics.data, self.geometry, self.geometry_data)
        pin.computeDistances(self.geometry, self.geometry_data)
        results = self.geometry_data.distanceResults
        n_links = len(self.link_objects)
        points = []
        for k, obstacle in enumerate(self.obstacles):
            first = k * n_links  # indexing, not slicing: a slice copies the results vector
            distances = [results[first + link].min_distance for link in range(n_links)]
            link = min(range(n_links), key=distances.__getitem__)  # (np.argmin's first smallest, without an array)
            nearest = results[first + link]
            points.append(control_point_from_nearest(
                self.link_capsule(link), link, obstacle, float(distances[link]), nearest.getNearestPoint1(),
                nearest.getNearestPoint2(), self.two_points, self.avoidance.influence,
            ))  # fmt: skip
        return points

    def step(self, q: np.ndarray, tool_rate: np.ndarray, limit_horizon_s: float | None = None) -> IKResult:
        """Joint rates for a commanded tool twist ``tool_rate`` [v, ω] (world axes) at configuration q;
        with ``limit_horizon_s``, rates that reach no joint limit within it (the module docstring)."""
        if limit_horizon_s is not None and not limit_horizon_s > 0:
            raise ValueError(f"limit_horizon_s must be > 0, got {limit_horizon_s!r}")
        kinematics = self.kinematics
        kinematics.update(q)
        jacobian = kinematics.tool_jacobian()
        base = q[:7]

        def jacobian_at(theta: np.ndarray) -> np.ndarray:
            if np.array_equal(theta, q[7:]):
                return jacobian
            self.probe.update(np.concatenate([base, theta]))
            return self.probe.tool_jacobian()

        solution = prioritized_velocities(q[7:], [Task(jacobian_at, tool_rate)], "str", self.str_parameters)
        points = self.control_points() if self.obstacles else []
        joint_rate = solution.joint_rate
        distance_jacobians = []  # J_d = n0ᵀ J_P0 of each control point inside d_if (eq. 4.35)
        if any(p.distance < self.avoidance.influence for p in points):
            point_jacobians = [
                kinematics.point_jacobian(self.link_objects[p.link].parentJoint, p.point) for p in points
            ]
            joint_rate = avoidance_velocities(
                jacobian, tool_rate, point_jacobians, points, self.avoidance, solution.joint_rate, solution.null_space
            )
            distance_jacobians = [p.normal @ j for p, j in zip(points, point_jacobians, strict=True)
                                  if p.distance < self.avoidance.influence]  # fmt: skip
        level = solution.levels[0]
        scale, limited = 1.0, ()
        if limit_horizon_s is not None:
            lower, upper = self.rate_bounds(q[7:], limit_horizon_s)
            saturated = saturate_in_null_space(
                jacobian, joint_rate, lower, upper, min_singular_value=self.str_parameters.sigma_unsafe
            )
            if distance_jacobians:
                # SNS of the tool task alone moves its null space, where the escape lives, at will: it turned the
                # escape back towards the obstacle in 98 of 207 random cases tried (bench-free: the docstring of
                # saturate_keeping_escape). Each link must escape by at least the tool's share of its planned rate.
                escape = np.array(distance_jacobians)
                if np.any(escape @ saturated.joint_rate < saturated.scale * (escape @ joint_rate) - 1e-12):
                    saturated = saturate_keeping_escape(jacobian, escape, joint_rate, lower, upper)
            joint_rate, scale, limited = saturated.joint_rate, saturated.scale, saturated.saturated
        return IKResult(joint_rate, level.sigma_min, level.reconstructed, tuple(points), scale, limited)

    def rate_bounds(self, joints: np.ndarray, horizon_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint-rate bounds that reach no position limit within ``horizon_s`` and keep the rate limits; a joint
        at or past a position limit may stand still or move back, never further out."""
        servicer = self.kinematics.servicer
        limit = servicer.velocity_limit
        lower = np.clip((servicer.position_lower - joints) / horizon_s, -limit, 0.0)
        upper = np.clip((servicer.position_upper - joints) / horizon_s, 0.0, limit)
        return lower, upper


def sphere(name: str, centre: Sequence[float], radius: float) -> Obstacle:
    return Obstacle(name, coal.Sphere(radius), coal.Transform3s(np.eye(3), np.asarray(centre, dtype=float)))
