"""The ``dynamics`` node: owns simulated time and publishes the simulated world (docs/architecture.md §5).

Thin by design: parameters → ``DynamicsConfig``, ``JointCommand`` → ``validate_command`` →
``DynamicsCore``, ``PeriodResult`` → messages. Physics runs at 1 kHz inside the core; everything is
published once per control period (default 100 Hz).

Pacing (parameter ``pacing``):
- ``realtime``: one control period per ``period / real_time_factor`` of wall time;
- ``lockstep``: the next period is simulated only when a command stamped with the current
  simulated time has arrived, or ``lockstep_timeout_s`` of wall time passed (then the command
  watchdog decides: held command within its deadline, else the safe command). Until the first
  command after start or reset, time holds at zero and the state is re-sent every timeout, so a run
  starts identically however long the controller takes to be discovered.

Runs on the space segment's domain (``RACOON_SPACE_DOMAIN``, default 22). Topics: ``/clock``,
``/servicer/state``, ``/servicer/joint_states``,
``/target/state``, ``/servicer/collisions``, ``/sensors/joint_encoders``, ``/sensors/base_imu``,
``/sensors/target_relative_pose`` (none while the target is not lit), ``/sensors/gripper``,
``/sensors/sun`` (geometry_msgs/Vector3Stamped: the unit sun direction in the base frame, the zero
vector in eclipse; racoon_dynamics.lighting); subscribes ``/servicer/joint_command``; services
``/dynamics/reset`` and ``/dynamics/start`` (std_srvs/Trigger).

``hold_at_start`` (false): time holds at zero, in either pacing, until ``/dynamics/start`` is
called — the lab's bringup releases it once every node is up and matched, so a scenario starts at
t = 0 however long discovery took (the default tumble is captured at once from a start before
~0.8 s, after a 60-s synchronisation from one at 0.8–2.2 s).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from geometry_msgs.msg import PoseWithCovarianceStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from racoon_common import qos
from racoon_common.conversions import point_msg, pose_msg, seconds_of, stamp_of, twist_msg
from racoon_common.nodes import run_node
from racoon_common.parameters import check_known
from racoon_common.rotations import quaternion_of
from racoon_dynamics.commands import CommandError, validate_command
from racoon_dynamics.core import DynamicsConfig, DynamicsCore, PeriodResult
from racoon_msgs.msg import CollisionStatus, ContactSensing, GripperState, JointCommand, ServicerState, TargetState

NODE_PARAMETERS = ("pacing", "real_time_factor", "lockstep_timeout_s")


class DynamicsNode(Node):
    def __init__(self) -> None:
        super().__init__("dynamics")
        defaults = DynamicsConfig()
        # dynamic typing: a YAML list of integers must still override a list of doubles.
        loose = ParameterDescriptor(dynamic_typing=True)
        for name, value in vars(defaults).items():
            self.declare_parameter(name, list(value) if isinstance(value, tuple) else value, loose)
        self.declare_parameter("pacing", "realtime")
        self.declare_parameter("real_time_factor", 1.0)
        self.declare_parameter("lockstep_timeout_s", 0.5)
        self.declare_parameter("hold_at_start", False)
        # rclpy keeps overrides and declarations in private dicts; there is no public accessor.
        check_known(self._parameter_overrides, self._parameters, "dynamics")
        values = {name: self.get_parameter(name).value for name in vars(defaults)}
        self.config = DynamicsConfig.from_mapping(values)  # ValueError names a bad parameter
        self.pacing = str(self.get_parameter("pacing").value)
        self.real_time_factor = float(self.get_parameter("real_time_factor").value)
        self.lockstep_timeout = float(self.get_parameter("lockstep_timeout_s").value)
        self.held = bool(self.get_parameter("hold_at_start").value)
        if self.pacing not in ("realtime", "lockstep"):
            raise ValueError(f"parameter pacing must be 'realtime' or 'lockstep', got {self.pacing!r}")
        if not self.real_time_factor > 0 or not self.lockstep_timeout > 0:
            raise ValueError("real_time_factor and lockstep_timeout_s must be > 0")
        self.core = DynamicsCore(self.config)
        period = self.config.control_period

        self.clock_pub = self.create_publisher(Clock, "/clock", qos.clock())
        offered = qos.state(period, publisher=True)  # reliable for the recorder; the control loop takes best effort
        self.state_pub = self.create_publisher(ServicerState, "/servicer/state", offered)
        self.joint_state_pub = self.create_publisher(JointState, "/servicer/joint_states", offered)
        self.target_pub = self.create_publisher(TargetState, "/target/state", offered)
        self.collision_pub = self.create_publisher(CollisionStatus, "/servicer/collisions", offered)
        self.encoder_pub = self.create_publisher(JointState, "/sensors/joint_encoders", offered)
        self.imu_pub = self.create_publisher(Imu, "/sensors/base_imu", offered)
        self.gripper_pub = self.create_publisher(GripperState, "/sensors/gripper", offered)
        self.contact_pub = self.create_publisher(ContactSensing, "/sensors/contact", offered)
        self.sun_pub = self.create_publisher(Vector3Stamped, "/sensors/sun", offered)
        nav_period = 1.0 / self.config.navigation_rate_hz
        self.nav_pub = self.create_publisher(
            PoseWithCovarianceStamped, "/sensors/target_relative_pose", qos.state(nav_period, publisher=True)
        )
        self.command_sub = self.create_subscription(
            JointCommand,
            "/servicer/joint_command",
            self.on_command,
            qos.joint_command(period),
            event_callbacks=qos.subscription_events(
                self.get_logger(), "/servicer/joint_command", on_deadline_missed=self.on_command_deadline
            ),
        )
        self.reset_srv = self.create_service(Trigger, "/dynamics/reset", self.on_reset)
        self.start_srv = self.create_service(Trigger, "/dynamics/start", self.on_start)
        self.last_command_stamp = -1.0
        self.applied_command_stamp = -1.0  # the last command's when the period published was simulated (none: -1)
        self.waiting_for_first_command = True
        self.period_published_at = time.monotonic()
        self.last_state_reason = ""
        self.publish(self.core.initial_result)
        if self.pacing == "realtime":
            self.timer = self.create_timer(period / self.real_time_factor, self.tick)
        else:
            # The command's arrival advances the period (on_command); the timer only catches timeouts.
            self.timer = self.create_timer(min(0.01, self.lockstep_timeout / 10), self.lockstep_poll)
        self.get_logger().info(
            f"dynamics up: {self.pacing} pacing, {self.config.physics_rate_hz:g} Hz physics, "
            f"{self.config.control_rate_hz:g} Hz control, {self.config.flying_mode}"
            + (", held at t=0 until /dynamics/start" if self.held else "")
        )

    # --- commands ------------------------------------------------------------------------------

    def on_command(self, msg: JointCommand) -> None:
        try:
            command = validate_command(
                list(msg.joint_names), list(msg.joint_torque), int(msg.gripper), bool(msg.apply_base_wrench),
                [msg.base_wrench.force.x, msg.base_wrench.force.y, msg.base_wrench.force.z,
                 msg.base_wrench.torque.x, msg.base_wrench.torque.y, msg.base_wrench.torque.z],
                self.core.joint_names, self.core.servicer.torque_limit, self.config.reject_ratio,
            )  # fmt: skip
        except CommandError as error:
            self.get_logger().warning(f"joint command {msg.sequence} rejected: {error}")
            self.core.reject_command(f"command {msg.sequence} rejected: {error}")
        else:
            self.core.receive_command(command)
        self.last_command_stamp = seconds_of(msg.header.stamp)
        if self.pacing == "lockstep":
            self.lockstep_poll()

    def on_command_deadline(self, info: object) -> None:
        if self.pacing == "lockstep":
            return  # wall-clock deadlines mean nothing in lockstep: its own timeout decides (lockstep_poll)
        self.get_logger().warning(
            f"joint command deadline missed ({info.total_count} in all): the watchdog applies the safe command"
        )

    def on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.core.reset()
        self.last_command_stamp = self.applied_command_stamp = -1.0
        self.waiting_for_first_command = True
        self.publish(self.core.initial_result)
        response.success = True
        response.message = "dynamics reset to the scenario's initial state"
        self.get_logger().info(response.message)
        return response

    def on_start(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = self.held
        response.message = "simulated time released at t=0" if self.held else "already running"
        self.held = False
        self.get_logger().info(response.message)
        if self.pacing == "lockstep":
            self.lockstep_poll()
        return response

    # --- pacing --------------------------------------------------------------------------------

    def tick(self) -> None:
        if self.held:
            self.publish(self.core.initial_result)  # time holds at zero; the state goes on for late joiners
            return
        self.advance()

    def lockstep_poll(self) -> None:
        if self.held:
            if time.monotonic() - self.period_published_at >= self.lockstep_timeout:
                self.publish(self.core.initial_result)
            return
        now = self.core.simulator.time
        arrived = self.last_command_stamp >= now - 1e-9
        timed_out = time.monotonic() - self.period_published_at >= self.lockstep_timeout
        if arrived:
            self.waiting_for_first_command = False
            self.advance()
        elif timed_out and self.waiting_for_first_command:
            self.publish(self.core.initial_result)  # hold at the start; re-send the state for late joiners
        elif timed_out:
            self.advance()

    def advance(self) -> None:
        """One period simulated with the command received last, and published with that command's stamp."""
        self.applied_command_stamp = self.last_command_stamp  # (-1: none received yet)
        self.publish(self.core.advance_period())

    # --- publishing ----------------------------------------------------------------------------

    def publish(self, result: PeriodResult) -> None:
        sim = self.core.simulator
        stamp = stamp_of(sim.time)
        self.clock_pub.publish(Clock(clock=stamp))
        command_state = result.command_state
        command_reason = result.command_reason
        if command_reason != self.last_state_reason and command_reason:
            self.get_logger().warning(f"safe command: {command_reason}")
        self.last_state_reason = command_reason

        state = ServicerState()
        state.header.stamp = stamp
        state.header.frame_id = "world"
        state.base_pose = pose_msg(sim.base_pose())
        state.base_twist = twist_msg(sim.base_twist_world())
        state.joint_names = list(self.core.joint_names)
        state.joint_position = sim.joint_position.tolist()
        state.joint_velocity = sim.joint_velocity.tolist()
        state.joint_torque = sim.applied.joint_torque.tolist()
        state.torque_saturated = [bool(x) for x in sim.applied.saturated]
        state.gripper = int(sim.gripper)
        state.end_effector_pose = pose_msg(sim.tool_pose())
        state.end_effector_twist = twist_msg(sim.tool_twist_world())
        momentum = sim.servicer_momentum()  # servicer, plus the target once it is held
        state.linear_momentum.x, state.linear_momentum.y, state.linear_momentum.z = (float(x) for x in momentum[:3])
        state.angular_momentum.x, state.angular_momentum.y, state.angular_momentum.z = (float(x) for x in momentum[3:])
        state.flying_mode = int(sim.config.flying_mode)
        state.target_attached = sim.attached
        state.command_state = command_state
        state.command_reason = command_reason
        state.applied_command_stamp = stamp_of(self.applied_command_stamp)
        state.grasp_attempts = self.core.grasp_attempts
        grasp = self.core.last_grasp
        state.grasp_result = "" if grasp is None else ("captured" if grasp.captured else f"failed: {grasp.reason}")
        self.state_pub.publish(state)
        if result.grasp is not None:
            level = self.get_logger().info if result.grasp.captured else self.get_logger().warning
            level(f"grasp attempt {self.core.grasp_attempts}: {state.grasp_result}")

        encoders = JointState()
        encoders.header.stamp = stamp
        encoders.name = list(self.core.joint_names)
        encoders.position = result.joints.position.tolist()
        encoders.velocity = result.joints.velocity.tolist()
        self.encoder_pub.publish(encoders)
        imu = Imu()
        imu.header.stamp = stamp
        imu.header.frame_id = "base"
        x, y, z, w = quaternion_of(result.attitude.rotation).coeffs()
        imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = (
            float(x), float(y), float(z), float(w),
        )  # fmt: skip
        rate = result.attitude.rate_body
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = (float(v) for v in rate)
        imu.linear_acceleration_covariance[0] = -1.0  # no accelerometer (REP 145)
        self.imu_pub.publish(imu)
        gripper = GripperState()
        gripper.header.stamp = stamp
        gripper.fingers = int(sim.gripper)
        gripper.latched = bool(sim.attached)  # the latch switch closes on the fixture only
        self.gripper_pub.publish(gripper)
        felt = ContactSensing()
        felt.header.stamp = stamp
        felt.bodies = [body for body, _ in result.felt]
        felt.force = [float(force) for _, force in result.felt]
        self.contact_pub.publish(felt)
        sun = Vector3Stamped()
        sun.header.stamp = stamp
        sun.header.frame_id = "base"
        if result.sun_in_base is not None:  # the zero vector in the Earth's shadow
            sun.vector.x, sun.vector.y, sun.vector.z = (float(v) for v in result.sun_in_base)
        self.sun_pub.publish(sun)
        if result.navigation is not None:
            nav = PoseWithCovarianceStamped()
            nav.header.stamp = stamp
            nav.header.frame_id = "base"
            nav.pose.pose = pose_msg(result.navigation.pose_in_base)
            nav.pose.covariance = result.navigation.covariance.flatten().tolist()
            self.nav_pub.publish(nav)
        # Last, the truth the OBDH does not read (for the recorder, the dashboard and the tests): in lockstep
        # the OBDH starts its period on the sensors above while these go out (bench/profile: a publish is ~0.1 ms).
        joints = JointState()
        joints.header.stamp = stamp
        joints.name = list(self.core.joint_names)
        joints.position = state.joint_position
        joints.velocity = state.joint_velocity
        joints.effort = state.joint_torque
        self.joint_state_pub.publish(joints)

        target = TargetState()
        target.header.stamp = stamp
        target.header.frame_id = "world"
        target.pose = pose_msg(sim.target_pose())
        target_twist = sim.target_twist_world()
        target.twist = twist_msg(target_twist)
        target.capture_point_pose = pose_msg(sim.capture_point_pose())
        target.capture_point_twist = twist_msg(sim.capture_point_twist_world())
        target.attached = sim.attached
        target.estimated = False
        self.target_pub.publish(target)

        report = result.collisions
        collisions = CollisionStatus()
        collisions.header.stamp = stamp
        collisions.header.frame_id = "world"
        pairs = report.pairs
        collisions.name_a = [p.name_a for p in pairs]
        collisions.name_b = [p.name_b for p in pairs]
        collisions.distance = [p.distance for p in pairs]
        collisions.point_a = [point_msg(p.point_a) for p in pairs]
        collisions.point_b = [point_msg(p.point_b) for p in pairs]
        closest = report.closest
        collisions.min_distance = closest.distance
        collisions.min_pair = f"{closest.name_a}/{closest.name_b}"
        collisions.contact = report.contact
        collisions.contacts = [f"{p.name_a}/{p.name_b}" for p in report.contacts]
        collisions.touched = [contact.pair for contact in result.contacts]
        collisions.touched_depth = [contact.depth for contact in result.contacts]
        collisions.touched_force = [contact.force_magnitude for contact in result.contacts]
        collisions.contact_events = self.core.contact_events
        collisions.deepest_contact = self.core.deepest_contact
        self.collision_pub.publish(collisions)

        self.period_published_at = time.monotonic()


def main(args: Sequence[str] | None = None) -> int:
    return run_node(DynamicsNode, "dynamics", "space", args)  # on RACOON_SPACE_DOMAIN: docs/architecture.md §2
