"""One control period of the lab's physics: command watchdog, grasp, 1 kHz integration, sensors, collisions.

This is what the ``dynamics`` node runs each period, with no rclpy: the node only turns ROS
parameters into ``DynamicsConfig``, messages into ``receive_command``/``reject_command`` calls, and
``PeriodResult`` back into messages.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_common.parameters import from_parameters, parse_windows
from racoon_dynamics.collision import CollisionMonitor, CollisionReport
from racoon_dynamics.commands import GRIPPER_CLOSE, GRIPPER_OPEN, ValidCommand, safe_torque
from racoon_dynamics.contact import Contact, ContactParameters
from racoon_dynamics.lighting import Lighting, LightingConfig
from racoon_dynamics.models import ServicerModel, TargetModel, load_servicer, load_target
from racoon_dynamics.sensors import (
    AttitudeMeasurement,
    JointMeasurement,
    NavigationMeasurement,
    SensorConfig,
    SensorSuite,
    contact_sensors,
)
from racoon_dynamics.simulator import CaptureTolerance, FlyingMode, GraspResult, Simulator, SimulatorConfig

# Thesis scenario 1 (ch. 5.5.2): the folded arm θ0.
FOLDED_ARM = (0.0, -math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0)

COMMAND_NOMINAL, COMMAND_SAFE_DEADLINE, COMMAND_SAFE_INVALID = 0, 1, 2


@dataclass
class DynamicsConfig:
    """Every number of the simulation; the node's ROS parameters carry the same names."""

    control_rate_hz: float = 100.0
    physics_rate_hz: float = 1000.0
    flying_mode: str = "free_floating"
    base_force_limit: float = 20.0
    base_torque_limit: float = 2.0
    initial_joint_position: tuple[float, ...] = FOLDED_ARM
    # Target placement: beside the plane the arm unfolds in, so the unfolding sweeps clear of it
    # (7 cm at worst, the arm's own wrist), with the capture point at (−0.2, 0.35, 1.8) m facing −y:
    # 0.93 m from the shoulder, inside the arm's 1.07 m reach; its panels lie along world x.
    target_position: tuple[float, float, float] = (-0.2, 0.95, 1.8)
    target_orientation_rpy_deg: tuple[float, float, float] = (180.0, 0.0, 90.0)
    target_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target_omega_deg_s: tuple[float, float, float] = (0.5, 2.0, 1.0)  # body frame, docs/architecture.md §6
    deadline_periods: float = 2.0
    safe_damping: float = 2.0  # [N·m·s/rad]
    reject_ratio: float = 10.0
    capture_position_m: float = 0.01
    capture_orientation_deg: float = 5.0
    capture_relative_speed_mps: float = 0.02
    capture_relative_rate_deg_s: float = 2.0
    contact_margin: float = 0.0
    # Contact physics (racoon_dynamics.contact): a penetrating pair pushes both bodies apart.
    contact_physics: bool = True  # false: bodies pass through each other (the contact is only reported)
    contact_stiffness: float = 5.0e4  # [N/m]
    contact_dissipation: float = 0.5  # Hunt–Crossley α [s/m]
    contact_friction: float = 0.3  # Coulomb μ
    contact_slip_speed: float = 1e-3  # [m/s] Coulomb's law regularised below it
    contact_gate_distance: float = 0.02  # [m] a period starting farther apart than this skips the checks
    contact_sensor_threshold_n: float = 0.2  # [N] the servicer's contact skin feels a touch above this
    sensor_seed: int = 7
    navigation_rate_hz: float = 20.0
    navigation_position_noise_m: float = 0.005
    navigation_attitude_noise_deg: float = 0.5
    navigation_loss_probability: float = 0.02
    navigation_recovery_probability: float = 0.5
    # Lighting (racoon_dynamics.lighting): the sun behind the servicer lights the target's near side.
    sun_direction: tuple[float, float, float] = (0.0, -0.5, -1.0)
    eclipses: str = ""  # "start:end, ..." simulated seconds in the Earth's shadow
    max_phase_angle_deg: float = 90.0

    def contact(self) -> ContactParameters | None:
        if not self.contact_physics:
            return None
        return ContactParameters(self.contact_stiffness, self.contact_dissipation, self.contact_friction,
                                 self.contact_slip_speed, self.contact_gate_distance)  # fmt: skip

    def lighting(self) -> LightingConfig:
        sun = tuple(float(x) for x in self.sun_direction)
        return LightingConfig(sun, parse_windows(self.eclipses, "eclipses"), self.max_phase_angle_deg)  # type: ignore[arg-type]

    @property
    def control_period(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def steps_per_period(self) -> int:
        return round(self.physics_rate_hz / self.control_rate_hz)

    def validate(self) -> None:
        """Raise ValueError naming the first bad parameter."""

        def positive(name: str) -> None:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"parameter {name} must be a finite number > 0, got {value!r}")

        for name in ("control_rate_hz", "physics_rate_hz", "deadline_periods", "reject_ratio", "navigation_rate_hz"):
            positive(name)
        for name in ("capture_position_m", "capture_orientation_deg", "capture_relative_speed_mps"):
            positive(name)
        ratio = self.physics_rate_hz / self.control_rate_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"physics_rate_hz / control_rate_hz must be a whole number, got {ratio:g}")
        if self.flying_mode not in {mode.name.lower() for mode in FlyingMode}:
            raise ValueError(f"flying_mode must be free_floating, free_flying or auto_flying, got {self.flying_mode!r}")
        for name, size in (
            ("initial_joint_position", 7), ("target_position", 3), ("target_orientation_rpy_deg", 3),
            ("target_velocity", 3), ("target_omega_deg_s", 3),
        ):  # fmt: skip
            values = getattr(self, name)
            if len(values) != size or not all(math.isfinite(float(x)) for x in values):
                raise ValueError(f"parameter {name} must be {size} finite numbers, got {list(values)!r}")
        for name in ("safe_damping", "contact_margin", "base_force_limit", "base_torque_limit",
                     "contact_sensor_threshold_n"):  # fmt: skip
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"parameter {name} must be finite and ≥ 0, got {value!r}")
        for name in ("navigation_loss_probability", "navigation_recovery_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"parameter {name} must be within [0, 1]")
        self.lighting()  # its own checks: a direction, eclipse windows, a phase angle
        if not isinstance(self.contact_physics, bool):
            raise ValueError(f"parameter contact_physics must be true or false, got {self.contact_physics!r}")
        contact = self.contact()
        if contact is not None:
            contact.validate()

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> DynamicsConfig:
        """Build from parameter names → values; unknown names are an error, not ignored."""
        config = from_parameters(cls, values, "dynamics")
        config.validate()
        return config


@dataclass(frozen=True)
class PeriodResult:
    """What one control period produced (the node publishes it)."""

    time: float
    command_state: int
    command_reason: str
    grasp: GraspResult | None
    collisions: CollisionReport
    joints: JointMeasurement
    attitude: AttitudeMeasurement
    navigation: NavigationMeasurement | None  # None: none due, lost, or the target not lit
    sun_in_base: np.ndarray | None = None  # the sun sensor: unit direction in the base frame; zero in eclipse
    contacts: tuple[Contact, ...] = ()  # the pairs that touched during the period, each at its deepest
    felt: tuple[tuple[str, float], ...] = ()  # the contact skin: servicer bodies that felt a touch, force [N]


class DynamicsCore:
    def __init__(
        self,
        config: DynamicsConfig | None = None,
        servicer: ServicerModel | None = None,
        target: TargetModel | None = None,
    ) -> None:
        self.config = config or DynamicsConfig()
        self.config.validate()
        self.servicer = servicer or load_servicer()
        self.target = target or load_target()
        self.reset()

    def reset(self) -> None:
        """Restore the scenario's initial state (and the sensors' noise sequences)."""
        c = self.config
        simulator_config = SimulatorConfig(
            physics_dt=1.0 / c.physics_rate_hz,
            flying_mode=FlyingMode[c.flying_mode.upper()],
            base_force_limit=c.base_force_limit,
            base_torque_limit=c.base_torque_limit,
            capture=CaptureTolerance(
                c.capture_position_m, c.capture_orientation_deg, c.capture_relative_speed_mps,
                c.capture_relative_rate_deg_s,
            ),
            contact=c.contact(),
        )  # fmt: skip
        self.simulator = Simulator(self.servicer, self.target, simulator_config)
        self.simulator.set_state(np.array(c.initial_joint_position))
        rotation = pin.rpy.rpyToMatrix(*np.radians(c.target_orientation_rpy_deg))
        omega_world = rotation @ np.radians(c.target_omega_deg_s)
        self.simulator.set_target(np.array(c.target_position), rotation, np.array(c.target_velocity), omega_world)
        # The simulator's own monitor when it has one: its check at a period's start is then this one's at the
        # last period's end, answered without a second pass of coal (``CollisionMonitor.check``).
        self.collisions = self.simulator.contact_monitor or CollisionMonitor(self.servicer, self.target)
        self.collisions.contact_margin = c.contact_margin
        self.lighting = Lighting(c.lighting())
        self.sensors = SensorSuite(
            SensorConfig(
                seed=c.sensor_seed,
                navigation_rate_hz=c.navigation_rate_hz,
                navigation_position_noise_m=c.navigation_position_noise_m,
                navigation_attitude_noise_rad=math.radians(c.navigation_attitude_noise_deg),
                navigation_loss_probability=c.navigation_loss_probability,
                navigation_recovery_probability=c.navigation_recovery_probability,
            )
        )
        self.command: ValidCommand | None = None
        self.command_time = -math.inf
        self.command_error: str | None = None
        self.grasp_attempts = 0
        self.last_grasp: GraspResult | None = None
        self.pending_gripper: int | None = None
        self.rejected_commands = 0
        # Since the reset, for /servicer/collisions: counted here, so a reader that drops a message loses nothing.
        self.contact_events = 0  # a pair that touches in a period after one it did not touch in
        self.deepest_contact = 0.0  # [m]
        self._touching: set[str] = set()
        # What the controller sees before the first period: sampled once, so re-sending it is identical.
        self.initial_result = self._observe(COMMAND_SAFE_DEADLINE, "no joint command received yet")

    # --- commands ------------------------------------------------------------------------------

    def receive_command(self, command: ValidCommand) -> None:
        """A validated command, taking effect from the next period."""
        self.command = command
        self.command_time = self.simulator.time
        self.command_error = None
        if command.gripper in (GRIPPER_OPEN, GRIPPER_CLOSE):
            self.pending_gripper = command.gripper

    def reject_command(self, reason: str) -> None:
        """An invalid command: the safe command applies until a valid one arrives."""
        self.command = None
        self.command_error = reason
        self.rejected_commands += 1

    def _choose_torque(self) -> tuple[np.ndarray, np.ndarray | None, int, str]:
        c = self.config
        limit = self.servicer.torque_limit
        velocity = self.simulator.joint_velocity
        if self.command_error is not None:
            return safe_torque(velocity, c.safe_damping, limit), None, COMMAND_SAFE_INVALID, self.command_error
        age = self.simulator.time - self.command_time
        deadline = c.deadline_periods * c.control_period
        if self.command is None or age > deadline + 1e-9:
            reason = (
                "no joint command received yet"
                if self.command is None
                else f"no joint command for {age * 1000:.0f} ms (deadline {deadline * 1000:.0f} ms)"
            )
            return safe_torque(velocity, c.safe_damping, limit), None, COMMAND_SAFE_DEADLINE, reason
        return self.command.joint_torque, self.command.base_wrench, COMMAND_NOMINAL, ""

    # --- one period ----------------------------------------------------------------------------

    def advance_period(self) -> PeriodResult:
        sim = self.simulator
        grasp = None
        if self.pending_gripper == GRIPPER_CLOSE:
            grasp = sim.close_gripper()
            self.grasp_attempts += 1
            self.last_grasp = grasp
            if grasp.captured and self.collisions is not sim.contact_monitor:  # (the simulator moves its own)
                self.collisions.set_target_held(sim.attachment)
        elif self.pending_gripper == GRIPPER_OPEN:
            was_held = sim.attached
            sim.open_gripper()
            if was_held and self.collisions is not sim.contact_monitor:
                self.collisions.set_target_held(None)
        self.pending_gripper = None
        torque, wrench, state, reason = self._choose_torque()
        sim.apply_command(torque, wrench)
        sim.step(self.config.steps_per_period)
        touching = set(sim.period_contacts)
        self.contact_events += len(touching - self._touching)
        self._touching = touching
        self.deepest_contact = max([self.deepest_contact, *(c.depth for c in sim.period_contacts.values())])
        return self._observe(state, reason, grasp)

    def _observe(self, command_state: int, command_reason: str, grasp: GraspResult | None = None) -> PeriodResult:
        """The period's outcome at the simulator's current time: collisions and one sample of every sensor."""
        sim = self.simulator
        base, target = sim.base_pose(), sim.target_pose()
        fix = self.sensors.navigation(sim.time, base, target)  # drawn even in the dark: the noise keeps its sequence
        if fix is not None and not self.lighting.target_lit(sim.time, base.translation, target.translation):
            fix = None  # the camera sees the target in shadow, or against the sun
        return PeriodResult(
            time=sim.time,
            command_state=command_state,
            command_reason=command_reason,
            grasp=grasp,
            collisions=self.check_collisions(),
            joints=self.sensors.joints(sim.joint_position, sim.joint_velocity),
            attitude=self.sensors.attitude(base.rotation, sim.v[3:6]),
            navigation=fix,
            sun_in_base=self.lighting.sun_in_base(sim.time, base.rotation),
            contacts=tuple(sim.period_contacts.values()),
            felt=contact_sensors(sim.period_contacts.values(), self.config.contact_sensor_threshold_n),
        )

    def check_collisions(self) -> CollisionReport:
        sim = self.simulator
        target_pose = None if sim.attached else sim.target_pose()
        return self.collisions.check(sim.model, sim.data, sim.q, target_pose)

    @property
    def joint_names(self) -> Sequence[str]:
        return self.servicer.joint_names
