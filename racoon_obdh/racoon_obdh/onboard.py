"""The OBDH's per-period work without ROS: estimation, the AMM, planning and the NMPC together.

Each control period ``OnboardComputer.step`` takes the servicer's sensor readings (joint
encoders, base attitude and rate, the relative-navigation pose of the target when one came, the
gripper's contact) and returns the joint torques, the gripper command and the base wrench.

Frames. The OBDH's world is the inertial frame at the system's centre of mass: with zero momentum
that point does not move, so the base position follows from the joint angles and the base
attitude (c = 0). Base velocity follows from zero momentum too (eq. 5.5). The target's estimate
lives in the same frame, from the base pose and the relative measurement.

Phases (racoon_obdh.amm): approach — the thesis's unfolding, a quintic in joint space (eq. 5.55);
tracking — the capture-point subtasks align (eq. 5.56) and close in (eq. 5.57), turned into joint
rates by the planner (STR on the generalized Jacobian) and into a joint reference over the horizon
for the NMPC; capture — the gripper closes when position, orientation and relative speed are all
within tolerance; stabilisation — joints held, the compound detumbled by the base's reaction
wheels (free-flying mode). The target's bus and panels, placed from the estimate, give the NMPC its
anti-collision dampers in every phase.

Measured on the default scenario (``test_onboard.py``): capture at 10.7 s with 1.2 mm, 0.76° and
1.2 mm/s at the grasp (the simulator's truth; the OBDH saw only its sensors), closest approach
7 cm, no torque saturation. Not yet right: the stabilisation leaves the target turning at
~0.07 °/s after 60 s whatever the wheels' gain (200–1500 N·m·s/rad): the residual is the target
turning on the wrist, whose roll joints (limits 1 and 0.5 N·m) give way. Manual mode, the
``obdh`` node and the telecommands' path come next (issue 6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from racoon_dynamics.models import ServicerModel, TargetModel
from racoon_obdh import amm
from racoon_obdh.control.constraints import DamperParameters, VelocityDamper, collision_damper
from racoon_obdh.control.controllers import NMPC, NMPCConfig
from racoon_obdh.control.model import DoubleIntegrator
from racoon_obdh.control.observer import JointKalmanFilter
from racoon_obdh.planning.collision_avoidance import Obstacle
from racoon_obdh.planning.servicer_ik import ServicerIK
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.trajectories import CaptureGains, Quintic, capture_point_twist
from racoon_obdh.target_estimation import TargetEstimator

THETA_1 = np.array([0.0, math.pi / 4, 0.0, 2 * math.pi / 5, 0.0, -math.pi / 6, 0.0])
GRIPPER_KEEP, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2


@dataclass(frozen=True)
class OnboardConfig:
    sample_time: float = 0.01
    unfold_duration: float = 4.0
    unfolded_pose: tuple[float, ...] = tuple(THETA_1)
    capture_gains: CaptureGains = field(default_factory=lambda: CaptureGains(2.0, 2.0, 2, 0.15))
    aligned_position_m: float = 0.005
    aligned_angle_deg: float = 1.0
    capture_position_m: float = 0.005
    capture_angle_deg: float = 1.0
    capture_speed_mps: float = 0.005
    settle_periods: int = 20  # a condition must hold this many periods
    stabilised_rate_deg_s: float = 0.05
    detumble_gain: float = 500.0  # [N·m·s/rad] base torque per rate of the compound (~1000 kg·m²)
    base_torque_limit: float = 2.0
    hold_stiffness: float = 100.0  # [N·m/rad] joints held where the grasp left them …
    hold_damping: float = 15.0  # [N·m·s/rad] … so that servicer and target turn as one body


@dataclass
class Readings:
    joint_position: np.ndarray
    joint_velocity: np.ndarray
    base_rotation: np.ndarray  # from the star tracker
    base_rate: np.ndarray  # base frame [rad/s], gyro
    target_in_base: pin.SE3 | None  # relative navigation, None on a dropout
    holding: bool = False  # gripper contact: the target is held


@dataclass
class Command:
    joint_torque: np.ndarray
    gripper: int = GRIPPER_KEEP
    base_wrench: np.ndarray | None = None


@dataclass
class Telemetry:
    """What one period tells the ground (MissionStatus, ControllerStatus, the capture errors)."""

    state: str
    position_error_m: float = math.nan
    angle_error_deg: float = math.nan
    relative_speed_mps: float = math.nan
    solve_time_ms: float = 0.0
    reason: str = ""


class OnboardComputer:
    def __init__(self, servicer: ServicerModel, target: TargetModel, config: OnboardConfig | None = None) -> None:
        self.config = config or OnboardConfig()
        self.servicer = servicer
        self.kinematics = ServicerKinematics(servicer)
        self.ik = ServicerIK(self.kinematics)
        c = self.config
        self.nmpc = NMPC(servicer.model, servicer.torque_limit, servicer.position_lower, servicer.position_upper,
                         servicer.velocity_limit, NMPCConfig(sample_time=c.sample_time))  # fmt: skip
        self.observer = JointKalmanFilter(DoubleIntegrator(7, c.sample_time), 1e-5, 1e-4, 0.5)
        self.estimator = TargetEstimator(target.capture_point, target.inertia)
        self.mission = amm.MissionManager()
        self.unfold: Quintic | None = None
        self.unfold_start = 0.0
        self.settled = 0
        self.hold_position: np.ndarray | None = None
        # The target's bus and panels, placed each period from the estimate: passive constraints.
        self.target_shapes = target.obstacles
        self.dampers = DamperParameters()
        self.ik.set_obstacles([
            Obstacle(f"target_{o.name}", o.shape, coal.Transform3s(np.eye(3), np.zeros(3))) for o in target.obstacles
        ])  # fmt: skip
        self.data = servicer.model.createData()

    # --- state estimation ----------------------------------------------------------------------

    def configuration(self, readings: Readings) -> tuple[np.ndarray, np.ndarray]:
        """Full q, v in the OBDH's world (origin at the system's centre of mass)."""
        joints = self.observer.update(readings.joint_position, readings.joint_velocity, self.nmpc.last_input)
        model, data = self.servicer.model, self.data
        q = pin.neutral(model)
        q[3:7] = pin.Quaternion(readings.base_rotation).coeffs()
        q[7:] = joints[:7]
        com = pin.centerOfMass(model, data, q)  # base at the origin: the CoM's offset from the base
        q[:3] = -com
        self.kinematics.update(q)
        v = np.concatenate([self.kinematics.base_velocity_map @ joints[7:], joints[7:]])
        v[3:6] = readings.base_rate  # the gyro, in the base frame
        return q, v

    # --- one period --------------------------------------------------------------------------------

    def step(self, time: float, readings: Readings) -> tuple[Command, Telemetry]:
        q, v = self.configuration(readings)
        base = pin.XYZQUATToSE3(q[:7])
        self.estimator.step(time, base, readings.target_in_base)
        state = self.mission.state
        telemetry = Telemetry(state)
        if state == amm.APPROACH:
            return self._approach(time, q, v), telemetry
        if state in (amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE) and self.estimator.initialised:
            return self._track(time, q, v, readings, telemetry)
        if state == amm.STABILISATION:
            return self._stabilise(time, q, v, readings), telemetry
        return self._hold(q, v), telemetry

    def collision_dampers(self, time: float) -> list[VelocityDamper]:
        """Anti-collision dampers (eq. 5.41) between the arm and the estimated target, two points per obstacle."""
        if not self.estimator.initialised:
            return []
        target, _, _, _ = self.estimator.predict(time)
        self.ik.move_obstacles([target * shape.placement for shape in self.target_shapes])
        dampers = []
        for point in self.ik.control_points():
            joint = self.ik.link_objects[point.link].parentJoint
            candidates = [(point.nearest, point.distance)]
            if point.mpd is not None and point.mpd_distance is not None:
                candidates.append((point.mpd, point.mpd_distance))
            for location, gap in candidates:
                jacobian = self.kinematics.point_jacobian(joint, location)
                damper = collision_damper(point.normal, jacobian, gap, self.dampers)
                if damper is not None:
                    dampers.append(damper)
        return dampers

    def start(self, time: float) -> None:
        decision = self.mission.command("start", now=time)
        if not decision.accepted:
            raise RuntimeError(decision.reason)

    def _reference_hold(self, position: np.ndarray) -> np.ndarray:
        return np.tile(np.concatenate([position, np.zeros(7)]), (self.nmpc.config.horizon, 1))

    def _hold(self, q: np.ndarray, v: np.ndarray) -> Command:
        torque, _ = self.nmpc.step(q, v, self._reference_hold(q[7:]))
        return Command(torque)

    def _approach(self, time: float, q: np.ndarray, v: np.ndarray) -> Command:
        c = self.config
        if self.unfold is None:
            self.unfold = Quintic.between(q[7:].copy(), np.array(c.unfolded_pose), c.unfold_duration)
            self.unfold_start = time
        elapsed = time - self.unfold_start
        ts = c.sample_time
        reference = np.array([np.concatenate(self.unfold(elapsed + i * ts)[:2]) for i in range(1, 21)])
        torque, _ = self.nmpc.step(q, v, reference, self.collision_dampers(time))
        # Done when the arm has come to rest after the path: at θ1, or where the target's bus stopped it.
        if elapsed > c.unfold_duration and np.abs(v[6:]).max() < 0.01:
            error = np.degrees(np.abs(q[7:] - np.array(c.unfolded_pose)).max())
            self.mission.event("unfolded", time, f"arm unfolded ({error:.1f} deg from θ1)")
        return Command(torque, GRIPPER_OPEN if elapsed < ts else GRIPPER_KEEP)

    def _track(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings, telemetry: Telemetry
               ) -> tuple[Command, Telemetry]:  # fmt: skip
        c = self.config
        tool = self.kinematics.tool_pose().copy()
        tool_twist = self.kinematics.tool_jacobian() @ v[6:]
        _, _, capture, capture_twist = self.estimator.predict(time)
        phase = "align" if self.mission.state == amm.ALIGN else "close_in"
        twist = capture_point_twist(tool, capture, capture_twist, phase, c.capture_gains)
        result = self.ik.step(q, twist)
        ts = c.sample_time
        position = q[7:] + np.outer(np.arange(1, 21) * ts, result.joint_rate)
        reference = np.hstack([position, np.tile(result.joint_rate, (20, 1))])
        torque, diagnostics = self.nmpc.step(q, v, reference, self.collision_dampers(time))
        # Capture errors in the capture frame.
        axis = c.capture_gains.approach_axis
        offset = capture.rotation.T @ (tool.translation - capture.translation)
        lateral = float(np.linalg.norm(np.delete(offset, axis)))
        angle = math.degrees(float(np.linalg.norm(pin.log3(tool.rotation.T @ capture.rotation))))
        distance = float(np.linalg.norm(offset))
        speed = float(np.linalg.norm(tool_twist[:3] - capture_twist[:3]))
        telemetry.position_error_m, telemetry.angle_error_deg, telemetry.relative_speed_mps = distance, angle, speed
        telemetry.solve_time_ms = diagnostics.solve_time_ms
        gripper = GRIPPER_KEEP
        state = self.mission.state
        if state == amm.ALIGN:
            axis_angle = math.degrees(math.acos(np.clip(tool.rotation[:, axis] @ capture.rotation[:, axis], -1, 1)))
            done = lateral < c.aligned_position_m and axis_angle < c.aligned_angle_deg
            if self._held(done):
                reason = f"on the approach axis: {lateral * 1000:.1f} mm, {axis_angle:.2f} deg"
                self.mission.event("aligned", time, reason)
        elif state == amm.CLOSE_IN:
            done = distance < c.capture_position_m and angle < c.capture_angle_deg and speed < c.capture_speed_mps
            if self._held(done):
                reason = f"within capture tolerance: {distance * 1000:.1f} mm, {angle:.2f} deg, {speed * 1000:.1f} mm/s"
                self.mission.event("within_capture_tolerance", time, reason)
                telemetry.reason = reason
                gripper = GRIPPER_CLOSE
        elif state == amm.CAPTURE:
            if readings.holding:
                self.mission.event("grasp_succeeded", time, "gripper closed on the fixture: target held")
            else:
                self.mission.event("grasp_failed", time, "gripper closed on nothing")
                gripper = GRIPPER_OPEN
        return Command(torque, gripper), telemetry

    def _held(self, condition: bool) -> bool:
        self.settled = self.settled + 1 if condition else 0
        if self.settled >= self.config.settle_periods:
            self.settled = 0
            return True
        return False

    def _stabilise(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings) -> Command:
        """Hold the joints (the compound moves as one) and brake the base rotation with its wheels.

        The NMPC's model does not hold the 200 kg target, so the joints are held by a stiff PD
        within the torque limits; the thesis leaves this phase to future work.
        """
        c = self.config
        if self.hold_position is None:
            self.hold_position = q[7:].copy()
        torque = c.hold_stiffness * (self.hold_position - q[7:]) - c.hold_damping * v[6:]
        # Scale the whole vector into the limits rather than clipping joint by joint: clipped
        # neighbours with unequal limits (joints 5 and 7) pump a counter-rotation of the wrist.
        torque = torque * min(1.0, float(np.min(self.servicer.torque_limit / np.maximum(np.abs(torque), 1e-12))))
        base_torque = np.clip(-c.detumble_gain * readings.base_rate, -c.base_torque_limit, c.base_torque_limit)
        rate_deg = math.degrees(float(np.linalg.norm(readings.base_rate)))
        if self._held(rate_deg < c.stabilised_rate_deg_s and np.abs(v[6:]).max() < 1e-3):
            self.mission.event("stabilised", time, f"compound rate {rate_deg:.3f} deg/s")
        return Command(torque, GRIPPER_KEEP, np.concatenate([np.zeros(3), base_torque]))
