"""The RacoonSim multibody core: free-floating servicer, 7-DOF arm, tumbling target (thesis §2.3.1).

No rclpy here; the ``dynamics`` node only feeds commands in and publishes what ``Simulator`` holds.

Equations of motion: eq. 3.17,

    [H_b  H_bm; H_bmᵀ H_m] q̈ + [c_b; c_m] = [f_b; τ] + Σ J_cᵀ f_c,

solved by Pinocchio's ABA on the free-flyer model (gravity zero). f_b is the base wrench allowed by
the flying mode (§2.1): none (free-floating), torque only (free-flying), force and torque
(auto-flying).

Integration: classical RK4 at 1 kHz on the configuration Lie group (``pinocchio.integrate``). It was
chosen by measurement (``bench/dynamics`` prints the comparison): semi-implicit Euler drifts the
kinetic energy by ~1e-4 relative in 60 s, RK4 by ~1e-12. Whatever the integrator leaves, the
momentum map is restored after every step in free-floating mode: the base velocity is re-solved
from A(q) v = h₀ (A: Pinocchio's centroidal map), which is exact for internal torques and so keeps
linear and angular momentum at round-off.

The target is a separate torque-free rigid body (``rigid_body.py``) until a grasp attaches it to
the last link; then a combined Pinocchio model (servicer + target inertia on joint 7) integrates
as one. The grasp is perfectly inelastic: the post-grasp velocity is the kinetic-energy-metric
projection of the pre-grasp velocity onto the rigid-attachment constraint (Gauss's principle), so
the grasp impulse is internal and the total momentum does not change.

Contact (``contact.py``): the external forces f_c of eq. 3.17 come from every monitored pair that
penetrates (``collision.py``'s pairs; the held target's grasp pairs are exempt). They are applied at
the start of each physics step as impulses f_c·dt, equal and opposite at one point: Δv = H⁻¹ J_cᵀ f_c dt
on the servicer, Δv_cm = f dt / m and ΔL = (p − c) × f dt on the free target. So the total momentum of
servicer + target is unchanged by a contact, to round-off (test_contact.py). A period that starts with
every pair farther apart than ``gate_distance`` plus what the fastest points can close within it is not
checked within it, so contact costs nothing far from the target.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from racoon_dynamics.collision import CollisionMonitor
from racoon_dynamics.contact import Contact, ContactParameters, contact_force, limit_friction
from racoon_dynamics.models import NQ_BASE, NV_BASE, ServicerModel, TargetModel
from racoon_dynamics.rigid_body import TorqueFreeBody
from racoon_dynamics.spatial import cross, norm, skew, symmetric_from_upper


class FlyingMode(enum.IntEnum):
    """Thesis §2.1; values match racoon_msgs/ServicerState."""

    FREE_FLOATING = 0
    FREE_FLYING = 1
    AUTO_FLYING = 2


class Gripper(enum.IntEnum):
    OPEN = 0
    CLOSED = 1


@dataclass
class CaptureTolerance:
    """When closing the gripper attaches the target (all must hold)."""

    position_m: float = 0.01
    orientation_deg: float = 5.0
    relative_speed_mps: float = 0.02
    relative_rate_deg_s: float = 2.0


@dataclass
class GraspResult:
    captured: bool
    reason: str
    position_error_m: float
    orientation_error_deg: float
    relative_speed_mps: float
    relative_rate_deg_s: float


@dataclass
class SimulatorConfig:
    physics_dt: float = 0.001  # [s] integration step (1 kHz)
    flying_mode: FlyingMode = FlyingMode.FREE_FLOATING
    base_force_limit: float = 20.0  # [N] per axis, auto-flying thrusters
    base_torque_limit: float = 2.0  # [N·m] per axis, reaction wheels
    momentum_projection: bool = True  # restore the momentum map each step (free-floating)
    capture: CaptureTolerance = field(default_factory=CaptureTolerance)
    # None: bodies pass through each other (a bare simulator; the lab's DynamicsCore turns contact on).
    contact: ContactParameters | None = None


@dataclass
class AppliedCommand:
    """What the last step applied, after saturation and flying-mode filtering."""

    joint_torque: np.ndarray
    saturated: np.ndarray
    base_wrench: np.ndarray  # [force(3), torque(3)] in the base frame


def _extent(shape: object) -> float:
    """The largest distance from a coal shape's centre to its surface (box, capsule, sphere, cylinder)."""
    if hasattr(shape, "halfSide"):
        return norm(shape.halfSide)
    radius = float(getattr(shape, "radius", 0.0))
    return radius + float(getattr(shape, "halfLength", 0.0))


class Simulator:
    """Servicer + target state and their integration. All vectors in SI units, world frame unless said."""

    def __init__(self, servicer: ServicerModel, target: TargetModel, config: SimulatorConfig | None = None) -> None:
        self.servicer = servicer
        self.target_model = target
        self.config = config or SimulatorConfig()
        self.target_body = TorqueFreeBody(target.mass, target.inertia)
        self.model = servicer.model  # the model being integrated: servicer, or servicer + captured target
        self.data = self.model.createData()
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.model.nv)
        self.target = self.target_body.state_from_rate(np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
        self.time = 0.0
        self.steps = 0
        self.gripper = Gripper.OPEN
        self.attached = False
        self.attachment: pin.SE3 | None = None  # target body frame in the joint-7 frame while attached
        n = servicer.n_joints
        self.applied = AppliedCommand(np.zeros(n), np.zeros(n, dtype=bool), np.zeros(6))
        self.momentum_reference = np.zeros(6)
        self.joint_limit_hits = 0
        self._lowest_limit = float(servicer.position_lower.max())
        self._highest_limit = float(servicer.position_upper.min())
        self.contact_monitor = CollisionMonitor(servicer, target) if self.config.contact is not None else None
        # How far a material point lies from its body's joint (servicer) or centre of mass (target), at most:
        # with the bodies' rates, a bound on how fast any pair can close (the contact gate).
        self._servicer_reach = max(_extent(obj.geometry) + norm(obj.placement.translation)
                                   for obj in servicer.geometry.geometryObjects)  # fmt: skip
        self._target_reach = max(_extent(o.shape) + norm(o.placement.translation)
                                 for o in target.obstacles)  # fmt: skip
        self.period_contacts: dict[str, Contact] = {}  # the deepest contact of each pair in the last step() call

    # --- state set-up ------------------------------------------------------------------------

    def set_state(
        self,
        joint_position: np.ndarray,
        joint_velocity: np.ndarray | None = None,
        base_pose: pin.SE3 | None = None,
        base_velocity: np.ndarray | None = None,
        zero_momentum: bool = True,
    ) -> None:
        """Place the servicer. With ``zero_momentum`` the base velocity is solved for h = 0."""
        self.q = pin.neutral(self.model)
        if base_pose is not None:
            self.q[:NQ_BASE] = pin.SE3ToXYZQUAT(base_pose)
        self.q[NQ_BASE:] = joint_position
        self.v = np.zeros(self.model.nv)
        if joint_velocity is not None:
            self.v[NV_BASE:] = joint_velocity
        if base_velocity is not None:
            self.v[:NV_BASE] = base_velocity
        elif zero_momentum:
            self.v[:NV_BASE] = self._base_velocity_for(self.q, self.v[NV_BASE:], np.zeros(6))
        self.momentum_reference = self.servicer_momentum()

    def set_target(
        self, position: np.ndarray, rotation: np.ndarray, velocity: np.ndarray, omega_world: np.ndarray
    ) -> None:
        self.target = self.target_body.state_from_rate(position, rotation, velocity, omega_world)

    # --- kinematics and momenta --------------------------------------------------------------

    @property
    def joint_position(self) -> np.ndarray:
        return self.q[NQ_BASE:]

    @property
    def joint_velocity(self) -> np.ndarray:
        return self.v[NV_BASE:]

    def base_pose(self) -> pin.SE3:
        return pin.XYZQUATToSE3(self.q[:NQ_BASE])

    def base_twist_world(self) -> np.ndarray:
        """[linear, angular] of the base frame origin, in world axes."""
        rotation = self.base_pose().rotation
        return np.concatenate([rotation @ self.v[:3], rotation @ self.v[3:6]])

    def frame_pose(self, frame_id: int) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return self.data.oMf[frame_id].copy()

    def tool_pose(self) -> pin.SE3:
        return self.frame_pose(self.servicer.tool_frame_id)

    def tool_twist_world(self) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, self.q, self.v)
        pin.updateFramePlacements(self.model, self.data)
        twist = pin.getFrameVelocity(self.model, self.data, self.servicer.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return np.concatenate([twist.linear, twist.angular])

    def _centroidal(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """[p, L_O]: linear momentum and angular momentum about the world origin, world axes."""
        momentum = pin.computeCentroidalMomentum(model, data, q, v)
        com = data.com[0]
        return np.concatenate([momentum.linear, momentum.angular + cross(com, momentum.linear)])

    def servicer_momentum(self) -> np.ndarray:
        return self._centroidal(self.model, self.data, self.q, self.v)

    def target_momentum(self) -> np.ndarray:
        if self.attached:
            return np.zeros(6)
        linear = self.target_body.mass * self.target.velocity
        return np.concatenate([linear, self.target.angular_momentum + cross(self.target.position, linear)])

    def total_momentum(self) -> np.ndarray:
        """Linear [N·s] and angular momentum about the world origin [N·m·s] of everything simulated."""
        return self.servicer_momentum() + self.target_momentum()

    def kinetic_energy(self) -> float:
        energy = float(pin.computeKineticEnergy(self.model, self.data, self.q, self.v))
        return energy if self.attached else energy + self.target_body.kinetic_energy(self.target)

    def _base_velocity_for(self, q: np.ndarray, joint_velocity: np.ndarray, momentum: np.ndarray) -> np.ndarray:
        """Base velocity that gives the system ``momentum`` (about the world origin) for these joint rates."""
        centroidal_map = pin.computeCentroidalMap(self.model, self.data, q)
        com = self.data.com[0]
        # The centroidal map gives momentum about the CoM; shift the wanted one there.
        wanted = momentum.copy()
        wanted[3:] -= cross(com, momentum[:3])
        rhs = wanted - centroidal_map[:, NV_BASE:] @ joint_velocity
        return np.linalg.solve(centroidal_map[:, :NV_BASE], rhs)

    # --- the command ---------------------------------------------------------------------------

    def apply_command(self, joint_torque: np.ndarray, base_wrench: np.ndarray | None = None) -> AppliedCommand:
        """Saturate the torques at the limits (flagging each clipped joint) and filter the base wrench."""
        limit = self.servicer.torque_limit
        torque = np.clip(joint_torque, -limit, limit)
        saturated = np.abs(joint_torque) > limit
        wrench = np.zeros(6) if base_wrench is None else np.asarray(base_wrench, dtype=float).copy()
        mode = self.config.flying_mode
        if mode == FlyingMode.FREE_FLOATING:
            wrench[:] = 0.0
        elif mode == FlyingMode.FREE_FLYING:
            wrench[:3] = 0.0
        wrench[:3] = np.clip(wrench[:3], -self.config.base_force_limit, self.config.base_force_limit)
        wrench[3:] = np.clip(wrench[3:], -self.config.base_torque_limit, self.config.base_torque_limit)
        self.applied = AppliedCommand(torque, saturated, wrench)
        return self.applied

    # --- integration -----------------------------------------------------------------------------

    def step(self, steps: int = 1) -> None:
        """Advance ``steps`` physics steps with the applied command held."""
        dt = self.config.physics_dt
        tau = np.concatenate([self.applied.base_wrench, self.applied.joint_torque])
        model = self.model
        conserving = not np.any(self.applied.base_wrench)
        half, sixth = 0.5 * dt, dt / 6.0
        integrate, aba, data = pin.integrate, pin.aba, self.data
        self.period_contacts = {}
        touching = self._contact_possible(steps * dt)
        for _ in range(steps):
            if touching and self._apply_contacts(dt) and conserving:
                self.momentum_reference = self.servicer_momentum()  # the contact's impulse is external
            q, v = self.q, self.v
            a1 = aba(model, data, q, v, tau).copy()
            v2 = v + half * a1
            a2 = aba(model, data, integrate(model, q, half * v), v2, tau).copy()
            v3 = v + half * a2
            a3 = aba(model, data, integrate(model, q, half * v2), v3, tau).copy()
            v4 = v + dt * a3
            a4 = aba(model, data, integrate(model, q, dt * v3), v4, tau)
            self.q = integrate(model, q, sixth * (v + v4 + 2.0 * (v2 + v3)))
            self.v = v + sixth * (a1 + a4 + 2.0 * (a2 + a3))
            if self._enforce_joint_limits() and conserving:
                self._restore_momentum()  # the clamp moved the configuration: re-impose h₀ at once
            self.steps += 1
            self.time = self.steps * dt
            if touching and not self.attached:
                self.target = self.target_body.step(self.target, dt)  # step by step: its contacts move it
        if conserving:
            self._restore_momentum()
        else:
            self.momentum_reference = self.servicer_momentum()
        if not touching and not self.attached:
            self.target = self.target_body.step(self.target, steps * dt)

    # --- contact --------------------------------------------------------------------------------

    def _check_distances(self) -> float:
        assert self.contact_monitor is not None
        target_pose = None if self.attached else pin.SE3(self.target.rotation, self.target.position)
        return self.contact_monitor.check(self.model, self.data, self.q, target_pose).min_distance

    def _contact_possible(self, period: float) -> bool:
        """Whether any pair can touch within the coming ``period``: closer than the gate distance plus what
        the fastest material points of both bodies can close in that time."""
        if self.config.contact is None or self.contact_monitor is None:
            return False
        pin.forwardKinematics(self.model, self.data, self.q, self.v)
        servicer = max(norm(v.linear) + norm(v.angular) * self._servicer_reach
                       for v in self.data.v[1:])  # fmt: skip
        target = 0.0
        if not self.attached:
            target = norm(self.target.velocity) + float(
                np.linalg.norm(self.target_body.world_rate(self.target))) * self._target_reach  # fmt: skip
        gate = self.config.contact.gate_distance + period * (servicer + target)
        return self._check_distances() <= gate

    def _point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        """3 × nv: the world velocity of ``point`` on joint ``joint``'s body (joint Jacobians computed)."""
        jacobian = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
        return jacobian[:3] - skew(point - self.data.oMi[joint].translation) @ jacobian[3:]

    def _apply_contacts(self, dt: float) -> bool:
        """The impulses f·dt of every penetrating pair, on both of its bodies; True if there was any."""
        assert self.config.contact is not None and self.contact_monitor is not None
        if self._check_distances() >= 0.0:
            return False
        monitor, model, data = self.contact_monitor, self.model, self.data
        pin.forwardKinematics(model, data, self.q, self.v)
        pin.computeJointJacobians(model, data, self.q)
        inertia_inverse = np.linalg.inv(symmetric_from_upper(pin.crba(model, data, self.q)))
        target_inertia_inverse = self.target.rotation @ self.target_body.inertia_inv @ self.target.rotation.T
        generalized = np.zeros(model.nv)
        target_wrench = np.zeros(6)  # [force, torque about the centre of mass]
        for (a, b), (name_a, name_b), result in zip(monitor.pair_indices, monitor.pair_names,
                                                     monitor.data.distanceResults, strict=True):  # fmt: skip
            if result.min_distance >= 0.0:
                continue
            normal = np.array(result.normal)
            point = 0.5 * (result.getNearestPoint1() + result.getNearestPoint2())
            relative = self._point_velocity(b, point) - self._point_velocity(a, point)
            force = contact_force(-result.min_distance, normal, relative, self.config.contact)
            # The inverse effective mass of the relative motion along the slip, for the friction cap.
            joints = [monitor.geometry.geometryObjects[index].parentJoint for index in (a, b)]
            jacobians = [None if joint == 0 else self._point_jacobian(joint, point) for joint in joints]
            servicer_jacobian = np.zeros((3, model.nv))
            slip = relative - float(relative @ normal) * normal
            direction = slip / max(norm(slip), 1e-12)
            inverse_mass = 0.0
            for jacobian, sign in zip(jacobians, (-1.0, 1.0), strict=True):
                if jacobian is None:  # the free target
                    arm = cross(point - self.target.position, direction)
                    inverse_mass += 1.0 / self.target_body.mass + float(arm @ target_inertia_inverse @ arm)
                else:
                    servicer_jacobian += sign * jacobian
            along = direction @ servicer_jacobian
            inverse_mass += float(along @ inertia_inverse @ along)
            force = limit_friction(force, normal, relative, inverse_mass, dt)
            contact = Contact(name_a, name_b, -result.min_distance, point, normal, force)
            known = self.period_contacts.get(contact.pair)
            if known is None or contact.depth > known.depth:
                self.period_contacts[contact.pair] = contact
            for jacobian, push in zip(jacobians, (-force, force), strict=True):
                if jacobian is None:
                    target_wrench += np.concatenate([push, cross(point - self.target.position, push)])
                else:
                    generalized += jacobian.T @ push
        if np.any(generalized):
            self.v = self.v + inertia_inverse @ (generalized * dt)
        if np.any(target_wrench):
            self.target.velocity = self.target.velocity + target_wrench[:3] * dt / self.target_body.mass
            self.target.angular_momentum = self.target.angular_momentum + target_wrench[3:] * dt
        return True

    def _point_velocity(self, geometry_index: int, point: np.ndarray) -> np.ndarray:
        """World velocity of the material point at ``point`` of the body carrying geometry ``geometry_index``
        (kinematics with velocities already computed)."""
        assert self.contact_monitor is not None
        joint = self.contact_monitor.geometry.geometryObjects[geometry_index].parentJoint
        if joint == 0:
            omega = self.target_body.world_rate(self.target)
            return self.target.velocity + cross(omega, point - self.target.position)
        placement, velocity = self.data.oMi[joint], self.data.v[joint]
        omega = placement.rotation @ velocity.angular
        return placement.rotation @ velocity.linear + cross(omega, point - placement.translation)

    def _restore_momentum(self) -> None:
        """Re-solve the base velocity from the momentum map A(q) v = h₀ (no external wrench acted).

        RK4 alone drifts ~1e-14 N·s per control period here; the projection makes the
        conservation law hold to round-off whatever the step size, joint stops included.
        """
        if self.config.momentum_projection:
            self.v[:NV_BASE] = self._base_velocity_for(self.q, self.v[NV_BASE:], self.momentum_reference)

    def _enforce_joint_limits(self) -> bool:
        """A joint at its stop: clamp it and cancel its outward rate by an internal (momentum-free) impulse.

        The impulse solves H Δv = Sᵀ λ with S Δv = −S v for the blocked joints: the stop pushes on
        the two bodies it joins, so the base reacts and the total momentum is unchanged.
        """
        position = self.q[NQ_BASE:]
        low = self.servicer.position_lower
        high = self.servicer.position_upper
        if position.min() > self._lowest_limit and position.max() < self._highest_limit:
            return False  # the cheap test first: most steps are far from every stop
        rate = self.v[NV_BASE:]
        blocked = np.flatnonzero(((position <= low) & (rate < 0.0)) | ((position >= high) & (rate > 0.0)))
        if blocked.size == 0:
            return False
        self.joint_limit_hits += 1
        self.q[NQ_BASE:] = np.clip(position, low, high)
        inertia = symmetric_from_upper(pin.crba(self.model, self.data, self.q))
        selector = np.zeros((blocked.size, self.model.nv))
        selector[np.arange(blocked.size), NV_BASE + blocked] = 1.0
        inertia_inv_st = np.linalg.solve(inertia, selector.T)
        multiplier = np.linalg.solve(selector @ inertia_inv_st, -selector @ self.v)
        self.v = self.v + inertia_inv_st @ multiplier
        return True

    # --- the grasp -------------------------------------------------------------------------------

    def capture_point_pose(self) -> pin.SE3:
        return self.target_pose() * self.target_model.capture_point

    def target_pose(self) -> pin.SE3:
        if self.attached:
            assert self.attachment is not None
            pin.forwardKinematics(self.model, self.data, self.q)
            return self.data.oMi[self.servicer.last_joint_id] * self.attachment
        return pin.SE3(self.target.rotation, self.target.position)

    def target_twist_world(self) -> np.ndarray:
        """[linear velocity of the centre of mass, angular velocity], world axes."""
        if not self.attached:
            return np.concatenate([self.target.velocity, self.target_body.world_rate(self.target)])
        pin.forwardKinematics(self.model, self.data, self.q, self.v)
        joint_velocity = pin.getVelocity(self.model, self.data, self.servicer.last_joint_id, pin.LOCAL_WORLD_ALIGNED)
        offset = self.target_pose().translation - self.data.oMi[self.servicer.last_joint_id].translation
        return np.concatenate([joint_velocity.linear + cross(joint_velocity.angular, offset), joint_velocity.angular])

    def capture_point_twist_world(self) -> np.ndarray:
        """[linear, angular] velocity of the capture point, world axes."""
        twist = self.target_twist_world()
        offset = self.capture_point_pose().translation - self.target_pose().translation
        return np.concatenate([twist[:3] + cross(twist[3:], offset), twist[3:]])

    def grasp_errors(self) -> GraspResult:
        """Tool frame vs capture point: pose error and relative motion, and whether they allow a grasp."""
        tool = self.tool_pose()
        capture = self.capture_point_pose()
        position_error = norm(tool.translation - capture.translation)
        orientation_error = math.degrees(norm(pin.log3(tool.rotation.T @ capture.rotation)))
        tool_twist = self.tool_twist_world()
        capture_twist = self.capture_point_twist_world()
        relative_speed = norm(capture_twist[:3] - tool_twist[:3])
        relative_rate = math.degrees(norm(capture_twist[3:] - tool_twist[3:]))
        tol = self.config.capture
        failures = []
        if position_error > tol.position_m:
            failures.append(f"position error {position_error:.4f} m > {tol.position_m} m")
        if orientation_error > tol.orientation_deg:
            failures.append(f"orientation error {orientation_error:.2f} deg > {tol.orientation_deg} deg")
        if relative_speed > tol.relative_speed_mps:
            failures.append(f"relative speed {relative_speed:.4f} m/s > {tol.relative_speed_mps} m/s")
        if relative_rate > tol.relative_rate_deg_s:
            failures.append(f"relative rate {relative_rate:.2f} deg/s > {tol.relative_rate_deg_s} deg/s")
        return GraspResult(
            captured=not failures,
            reason="; ".join(failures) if failures else "within tolerance",
            position_error_m=position_error,
            orientation_error_deg=orientation_error,
            relative_speed_mps=relative_speed,
            relative_rate_deg_s=relative_rate,
        )

    def close_gripper(self) -> GraspResult:
        """Close the gripper; attach the target if the capture tolerances hold (else a failed grasp)."""
        if self.attached:
            return GraspResult(True, "already holding the target", 0.0, 0.0, 0.0, 0.0)
        result = self.grasp_errors()
        self.gripper = Gripper.CLOSED
        if result.captured:
            self._attach()
        return result

    def open_gripper(self) -> None:
        """Open the gripper; a held target is released with the velocity it has."""
        self.gripper = Gripper.OPEN
        if self.attached:
            self._release()

    def _attach(self) -> None:
        """Rigid attachment of the target to joint 7 by a perfectly inelastic (momentum-conserving) grasp."""
        servicer_model = self.model
        data = self.data
        q, v = self.q, self.v
        joint = self.servicer.last_joint_id
        pin.forwardKinematics(servicer_model, data, q)
        joint_pose = data.oMi[joint].copy()
        target_pose = pin.SE3(self.target.rotation, self.target.position)
        # Augmented velocity u = [v_servicer, v_cm, ω_target] with the kinetic-energy metric.
        inertia_servicer = symmetric_from_upper(pin.crba(servicer_model, data, q))
        rotation = self.target.rotation
        inertia_target_world = rotation @ self.target_model.inertia @ rotation.T
        nv = servicer_model.nv
        metric = np.zeros((nv + 6, nv + 6))
        metric[:nv, :nv] = inertia_servicer
        metric[nv : nv + 3, nv : nv + 3] = self.target_model.mass * np.eye(3)
        metric[nv + 3 :, nv + 3 :] = inertia_target_world
        u = np.concatenate([v, self.target.velocity, self.target_body.world_rate(self.target)])
        # Constraint: the target's centre of mass and rotation move with joint 7.
        pin.computeJointJacobians(servicer_model, data, q)
        jacobian = pin.getJointJacobian(servicer_model, data, joint, pin.LOCAL_WORLD_ALIGNED)
        offset = target_pose.translation - joint_pose.translation
        point_jacobian = jacobian[:3] - skew(offset) @ jacobian[3:]  # v_p = v_j + ω × r = v_j - S(r) ω
        constraint = np.zeros((6, nv + 6))
        constraint[:3, :nv] = point_jacobian
        constraint[3:, :nv] = jacobian[3:]
        constraint[:, nv:] = -np.eye(6)
        metric_inv_gt = np.linalg.solve(metric, constraint.T)
        impulse = np.linalg.solve(constraint @ metric_inv_gt, -constraint @ u)
        u_after = u + metric_inv_gt @ impulse
        # The combined model: the target's inertia appended to joint 7 at its grasp placement.
        self.attachment = joint_pose.actInv(target_pose)
        combined = pin.Model(servicer_model)
        combined.appendBodyToJoint(
            joint, pin.Inertia(self.target_model.mass, np.zeros(3), self.target_model.inertia), self.attachment
        )
        self.model = combined
        self.data = combined.createData()
        self.v = u_after[:nv]
        self.attached = True
        self.momentum_reference = self.servicer_momentum()
        if self.contact_monitor is not None:  # held: its shapes ride on joint 7, the grasp pairs are exempt
            self.contact_monitor.set_target_held(self.attachment)

    def _release(self) -> None:
        pose = self.target_pose()
        twist = self.target_twist_world()
        self.model = self.servicer.model
        self.data = self.model.createData()
        self.attached = False
        self.attachment = None
        self.target = self.target_body.state_from_rate(pose.translation, pose.rotation, twist[:3], twist[3:])
        self.momentum_reference = self.servicer_momentum()
        if self.contact_monitor is not None:
            self.contact_monitor.set_target_held(None)

    # --- snapshots for deterministic tests and resets --------------------------------------------

    def snapshot(self) -> dict[str, object]:
        return {
            "q": self.q.copy(), "v": self.v.copy(), "target": self.target.copy(), "time": self.time,
            "steps": self.steps, "gripper": self.gripper, "attached": self.attached,
            "attachment": None if self.attachment is None else self.attachment.copy(), "model": self.model,
            "momentum_reference": self.momentum_reference.copy(),
        }  # fmt: skip

    def restore(self, snapshot: dict[str, object]) -> None:
        self.model = snapshot["model"]  # type: ignore[assignment]
        self.data = self.model.createData()
        self.q = snapshot["q"].copy()  # type: ignore[union-attr]
        self.v = snapshot["v"].copy()  # type: ignore[union-attr]
        self.target = snapshot["target"].copy()  # type: ignore[union-attr]
        self.time = float(snapshot["time"])  # type: ignore[arg-type]
        self.steps = int(snapshot["steps"])  # type: ignore[call-overload]
        self.gripper = snapshot["gripper"]  # type: ignore[assignment]
        self.attached = bool(snapshot["attached"])
        self.attachment = snapshot["attachment"]  # type: ignore[assignment]
        self.momentum_reference = snapshot["momentum_reference"].copy()  # type: ignore[union-attr]
        if self.contact_monitor is not None:
            self.contact_monitor.set_target_held(self.attachment if self.attached else None)
        n = self.servicer.n_joints
        self.applied = AppliedCommand(np.zeros(n), np.zeros(n, dtype=bool), np.zeros(6))
