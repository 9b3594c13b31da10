"""The ``obdh`` node: the servicer's on-board computer (thesis §2.3) on the space segment's domain.

Thin by design: sensor messages → ``Readings`` → ``OnboardComputer.step`` → ``JointCommand``;
``Telecommand`` → ``TelecommandVerifier`` → ``OnboardComputer.telecommand`` → ``TelecommandAck``.

Threads (docs/architecture.md §8). The executor's callbacks only store what arrives; the control step — AMM,
planner, NMPC, a few milliseconds — runs in its own thread, fed one period at a time, so the
``/clock`` subscription and the sensor callbacks are never starved behind it. Only that thread
touches the ``OnboardComputer``: telecommands wait in an inbox and are executed at the next period
boundary (or within 50 ms of wall time while no period comes), so commands and control steps
interleave deterministically in lockstep, with no locks. A period is complete when the joint
encoders and the IMU of one stamp are in; it is stepped with that stamp, and the command carries
it (what the dynamics' lockstep waits for). When the step falls behind in real time, the newest
period replaces a waiting one (counted and logged as an overrun). A single-threaded executor
serves the callbacks: rclpy's multi-threaded one spun a whole core here for nothing.

Time. The OBDH's time is its sensors' time tag (simulated time); before the first measurement,
``/clock`` (the node always runs with ``use_sim_time``). Telecommand time tags are checked against it.

Subscribes: ``/sensors/joint_encoders``, ``/sensors/base_imu``, ``/sensors/target_relative_pose``,
``/sensors/gripper``, ``/sensors/sun``, ``/obdh/telecommand``, ``/link/status``. Publishes: ``/servicer/joint_command``,
``/obdh/mission_status`` (transient local), ``/obdh/controller_status``, ``/obdh/telemetry`` (the
downlink frame: servicer and target as estimated on board, mission, controller),
``/obdh/telecommand_ack``.
"""

from __future__ import annotations

import contextlib
import math
import queue
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import PoseWithCovarianceStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as WallClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState

from racoon_common import qos
from racoon_common.conversions import (
    nanoseconds_of,
    placement_of,
    point_msg,
    pose_msg,
    seconds_of,
    stamp_of,
    twist_msg,
)
from racoon_common.nodes import run_node
from racoon_common.parameters import check_known, from_parameters, scalar_fields
from racoon_common.readiness import ReaderReport
from racoon_common.telecommand_auth import load_key
from racoon_dynamics.models import load_servicer, load_target
from racoon_msgs.msg import (
    ContactSensing,
    ControllerStatus,
    GripperState,
    JointCommand,
    LinkStatus,
    MissionStatus,
    ServicerState,
    TargetState,
    Telecommand,
    TelecommandAck,
    Telemetry,
)
from racoon_obdh import amm, telecommands
from racoon_obdh.control.qp import qp_outcome
from racoon_obdh.onboard import Command, OnboardComputer, OnboardConfig, PeriodReport, Readings, safe_command

QP_OUTCOME_STATUS = {  # racoon_obdh.control.qp.QP_OUTCOMES as ControllerStatus's constants
    "solved": ControllerStatus.QP_SOLVED,
    "relaxed": ControllerStatus.QP_SOLVED_RELAXED,
    "max_iterations": ControllerStatus.QP_MAX_ITERATIONS,  # the solver gave up; a point meeting the hard rows
    "failed": ControllerStatus.QP_FAILED,
    "not_used": ControllerStatus.QP_NOT_USED,
}
REFUSAL_STATUS = {
    "unknown": TelecommandAck.NACK_UNKNOWN,
    "arguments": TelecommandAck.NACK_MALFORMED,
    "state": TelecommandAck.NACK_STATE,
}


@dataclass
class Period:
    stamp: float
    readings: Readings


def mission_status_msg(mission: amm.MissionManager, stamp: float) -> MissionStatus:
    msg = MissionStatus()
    msg.header.stamp = stamp_of(stamp)
    msg.phase = mission.phase
    msg.sub_state = mission.state.partition(".")[2]
    last = mission.history[-1] if mission.history else None
    msg.previous = "" if last is None else last.source
    msg.reason = amm.STARTED if last is None else last.reason
    if last is not None:
        msg.event, msg.arguments = last.event, list(last.arguments)
    msg.mode = int(mission.mode)
    msg.transition_count = mission.transition_count
    msg.paused = mission.state == amm.PAUSED
    return msg


def transition_msg(transition: amm.Transition, number: int, mode: amm.Mode) -> MissionStatus:
    msg = MissionStatus()
    msg.header.stamp = stamp_of(transition.time)
    msg.phase = transition.target.split(".")[0]
    msg.sub_state = transition.target.partition(".")[2]
    msg.previous = transition.source
    msg.reason = transition.reason
    msg.event, msg.arguments = transition.event, list(transition.arguments)
    msg.mode = int(mode)
    msg.transition_count = number
    msg.paused = transition.target == amm.PAUSED
    return msg


def controller_status_msg(report: PeriodReport, stamp: float, tool_path: list[np.ndarray]) -> ControllerStatus:
    msg = ControllerStatus()
    msg.header.stamp = stamp_of(stamp)
    msg.min_distance = float(report.min_distance_m)
    msg.min_singular_value = float(report.min_singular_value)
    diagnostics = report.diagnostics
    if diagnostics is None:
        msg.controller = "compound_hold"
        msg.qp_status = ControllerStatus.QP_NOT_USED
        return msg
    msg.controller = diagnostics.controller
    msg.solve_time_ms = diagnostics.solve_time_ms
    msg.model_time_ms = diagnostics.model_time_ms
    msg.condense_time_ms = diagnostics.condense_time_ms
    msg.constraints_time_ms = diagnostics.constraints_time_ms
    msg.qp_time_ms = diagnostics.qp_time_ms
    msg.qp_iterations = int(diagnostics.qp_iterations)
    msg.qp_status = QP_OUTCOME_STATUS[qp_outcome(diagnostics.qp_status)]
    classes = sorted(set(diagnostics.active) | set(diagnostics.softened))
    msg.constraint_classes = classes
    msg.constraint_active = [int(diagnostics.active.get(name, 0)) for name in classes]
    msg.constraint_softened = [int(diagnostics.softened.get(name, 0)) for name in classes]
    msg.predicted_end_effector_path = [point_msg(p) for p in tool_path]
    return msg


class ObdhNode(Node):
    def __init__(self) -> None:
        super().__init__("obdh", parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        loose = ParameterDescriptor(dynamic_typing=True)
        onboard_defaults = scalar_fields(OnboardConfig)
        for name, value in onboard_defaults.items():
            self.declare_parameter(name, list(value) if isinstance(value, tuple) else value, loose)
        self.declare_parameter("key_file", "")
        self.declare_parameter("telemetry_rate_hz", 10.0)
        self.declare_parameter("telemetry_deadline_s", 1.0)
        self.declare_parameter("telecommand_max_age_s", 30.0)
        self.declare_parameter("telecommand_max_future_s", 2.0)
        self.declare_parameter("replay_window", 64)
        self.declare_parameter("sensor_timeout_s", 2.0)
        # rclpy keeps overrides and declarations in private dicts; there is no public accessor.
        check_known(self._parameter_overrides, self._parameters, "obdh")
        config = from_parameters(
            OnboardConfig, {name: self.get_parameter(name).value for name in onboard_defaults}, "obdh"
        )
        key_file = str(self.get_parameter("key_file").value)
        if not key_file:
            raise ValueError("parameter key_file must name the telecommand key file (see racoon_obdh/README.md)")
        key = load_key(key_file)
        self.verifier = telecommands.TelecommandVerifier(
            key,
            max_age_s=float(self.get_parameter("telecommand_max_age_s").value),
            max_future_s=float(self.get_parameter("telecommand_max_future_s").value),
            replay_window=int(self.get_parameter("replay_window").value),
        )
        self.telemetry_period = 1.0 / float(self.get_parameter("telemetry_rate_hz").value)
        telemetry_deadline = float(self.get_parameter("telemetry_deadline_s").value)
        self.sensor_timeout = float(self.get_parameter("sensor_timeout_s").value)
        if not self.sensor_timeout > 0:
            raise ValueError("sensor_timeout_s must be > 0")
        if not (math.isfinite(self.telemetry_period) and self.telemetry_period > 0 and telemetry_deadline > 0):
            raise ValueError("telemetry_rate_hz and telemetry_deadline_s must be > 0")

        servicer, target = load_servicer(), load_target()
        self.joint_names = list(servicer.joint_names)
        self.computer = OnboardComputer(servicer, target, config)
        period = config.sample_time
        logger = self.get_logger()
        self.inbox: queue.Queue[Telecommand] = queue.Queue()  # verified and executed by the control thread

        def sensor(msg_type: type, topic: str, callback: object, topic_period: float) -> None:
            events = qos.subscription_events(logger, topic)
            self.create_subscription(msg_type, topic, callback, qos.state(topic_period), event_callbacks=events)

        sensor(JointState, "/sensors/joint_encoders", self.on_encoders, period)
        sensor(Imu, "/sensors/base_imu", self.on_imu, period)
        sensor(GripperState, "/sensors/gripper", self.on_gripper, period)
        sensor(ContactSensing, "/sensors/contact", self.on_contact, period)
        sensor(PoseWithCovarianceStamped, "/sensors/target_relative_pose", self.on_navigation, 0.05)
        sensor(Vector3Stamped, "/sensors/sun", self.on_sun, period)
        uplink = self.create_subscription(Telecommand, "/obdh/telecommand", self.inbox.put, qos.telecommand())
        self.uplink_reader = ReaderReport(self, uplink)  # says when it matched the relay (the lab's readiness)
        self.create_subscription(LinkStatus, "/link/status", self.on_link_status, qos.status())
        self.command_pub = self.create_publisher(JointCommand, "/servicer/joint_command", qos.joint_command(period))
        self.mission_pub = self.create_publisher(MissionStatus, "/obdh/mission_status", qos.status())
        self.controller_pub = self.create_publisher(ControllerStatus, "/obdh/controller_status", qos.diagnostics())
        self.telemetry_pub = self.create_publisher(Telemetry, "/obdh/telemetry", qos.telemetry(telemetry_deadline))
        self.ack_pub = self.create_publisher(TelecommandAck, "/obdh/telecommand_ack", qos.telecommand())

        self.encoders: tuple[float, np.ndarray, np.ndarray] | None = None
        self.imu: tuple[float, np.ndarray, np.ndarray] | None = None
        self.navigation: tuple[float, pin.SE3] | None = None
        self.sun: np.ndarray | None = None  # the latest sun-sensor reading (None: none yet, lighting not judged)
        self.latched = False
        self.felt: tuple[str, ...] = ()  # the contact skin's latest reading: bodies touching
        self.stepped_until = -math.inf
        self.onboard_time: float | None = None
        self.link_up, self.link_down_since = True, 0.0
        self.sequence = 0
        self.frame_counter = 0
        self.next_telemetry = 0.0
        self.published_transitions = 0
        self.logged_notices = 0  # the OBDH's notices logged so far (OnboardComputer.notices)
        self.overruns = 0
        self.last_command = Command(np.zeros(7))
        self.last_sensor_wall = time.monotonic()
        self.sensors_lost = False
        # Wall clock: with the dynamics gone, simulated time stops too, and so would a sim-time timer.
        self.sensor_watchdog = self.create_timer(
            0.5, self.watch_sensors, clock=WallClock(clock_type=ClockType.STEADY_TIME)
        )
        self.periods: queue.Queue[Period] = queue.Queue(maxsize=1)
        self.stopping = threading.Event()
        self.worker = threading.Thread(target=self.control_loop, name="obdh-control", daemon=True)
        self.mission_pub.publish(mission_status_msg(self.computer.mission, 0.0))
        self.worker.start()
        logger.info(
            f"obdh up: {1 / period:g} Hz control, NMPC + AMM, state {self.computer.mission.state}, key {key_file}"
        )

    # --- sensors (executor thread: store, then hand a complete period to the control thread) -------

    def watch_sensors(self) -> None:
        """The OBDH steps only on sensor frames: without them it sends no command. Say so, once. (And the
        telecommand reader's matches, on this wall-clock timer: simulated time is held until the lab is ready.)"""
        self.uplink_reader.check()
        silent = time.monotonic() - self.last_sensor_wall
        if silent > self.sensor_timeout and not self.sensors_lost:
            self.sensors_lost = True
            self.get_logger().error(f"no sensor data for {silent:.1f} s (wall): the dynamics is gone or stalled; "
                                    f"no joint command is sent until it is back")  # fmt: skip
        elif silent <= self.sensor_timeout and self.sensors_lost:
            self.sensors_lost = False
            self.get_logger().info("sensor data back: control resumes")

    def on_encoders(self, msg: JointState) -> None:
        self.last_sensor_wall = time.monotonic()
        try:
            order = [list(msg.name).index(name) for name in self.joint_names] if msg.name else list(range(7))
            position = np.array([msg.position[i] for i in order], dtype=float)
            velocity = np.array([msg.velocity[i] for i in order], dtype=float)
        except (ValueError, IndexError):
            self.get_logger().error(
                f"joint encoders rejected: need {self.joint_names} with positions and velocities, got {list(msg.name)}",
                throttle_duration_sec=5.0,
            )
            return
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(velocity))):
            self.get_logger().error("joint encoders rejected: non-finite values", throttle_duration_sec=5.0)
            return
        self.encoders = (seconds_of(msg.header.stamp), position, velocity)
        self.dispatch()

    def on_imu(self, msg: Imu) -> None:
        o, w = msg.orientation, msg.angular_velocity
        quaternion = np.array([o.w, o.x, o.y, o.z])
        rate = np.array([w.x, w.y, w.z])
        norm = float(np.linalg.norm(quaternion))
        if not (np.all(np.isfinite(quaternion)) and np.all(np.isfinite(rate)) and abs(norm - 1.0) < 1e-3):
            self.get_logger().error("base IMU rejected: non-finite or non-unit attitude", throttle_duration_sec=5.0)
            return
        rotation = pin.Quaternion(*(quaternion / norm)).toRotationMatrix()
        self.imu = (seconds_of(msg.header.stamp), rotation, rate)
        self.dispatch()

    def on_gripper(self, msg: GripperState) -> None:
        self.latched = bool(msg.latched)

    def on_contact(self, msg: ContactSensing) -> None:
        self.felt = tuple(str(body) for body in msg.bodies)

    def on_navigation(self, msg: PoseWithCovarianceStamped) -> None:
        try:
            self.navigation = (seconds_of(msg.header.stamp), placement_of(msg.pose.pose))
        except ValueError as error:
            self.get_logger().error(f"relative navigation rejected: {error}", throttle_duration_sec=5.0)

    def on_sun(self, msg: Vector3Stamped) -> None:
        vector = np.array([msg.vector.x, msg.vector.y, msg.vector.z])
        norm = float(np.linalg.norm(vector))
        if not (np.all(np.isfinite(vector)) and (norm < 1e-6 or abs(norm - 1.0) < 1e-3)):
            self.get_logger().error("sun sensor rejected: neither a unit vector nor zero (eclipse)",
                                    throttle_duration_sec=5.0)  # fmt: skip
            return
        self.sun = vector

    def on_link_status(self, msg: LinkStatus) -> None:
        now = self.now_s()
        if self.link_up and not msg.up:
            self.link_down_since = now
        self.link_up = bool(msg.up)

    def dispatch(self) -> None:
        if self.encoders is None or self.imu is None:
            return
        stamp = self.encoders[0]
        if abs(self.imu[0] - stamp) > 1e-9 or stamp <= self.stepped_until + 1e-9:
            return  # the period is not complete yet, or was stepped already
        self.stepped_until = stamp
        fix = self.navigation
        self.navigation = None
        readings = Readings(
            self.encoders[1], self.encoders[2], self.imu[1], self.imu[2],
            None if fix is None else fix[1], self.latched, None if fix is None else fix[0], self.sun, self.felt,
        )  # fmt: skip
        period = Period(stamp, readings)
        try:
            self.periods.put_nowait(period)
        except queue.Full:
            with contextlib.suppress(queue.Empty):  # the control thread took it meanwhile
                self.periods.get_nowait()
            self.periods.put_nowait(period)
            self.overruns += 1
            self.get_logger().warning(
                f"control step overrun: a period was skipped ({self.overruns} in all)", throttle_duration_sec=5.0
            )

    # --- the control thread ----------------------------------------------------------------------

    def control_loop(self) -> None:
        while not self.stopping.is_set():
            try:
                period: Period | None = self.periods.get(timeout=0.05)
            except queue.Empty:
                period = None
            while not self.inbox.empty():
                self.execute(self.inbox.get_nowait())
            if period is not None:
                self.control(period)

    def control(self, period: Period) -> None:
        stamp = period.stamp
        try:
            self.onboard_time = stamp
            down_for = 0.0 if self.link_up else stamp - self.link_down_since
            self.computer.set_link(self.link_up, down_for)
            command, report = self.computer.step(stamp, period.readings)
            tool_path = self.tool_path(report)
        except Exception as error:  # a bug in the step must not leave the arm without a command
            self.get_logger().error(f"control step failed at t={stamp:.2f} s: {error!r}; safe command sent")
            self.publish_command(stamp, safe_command(period.readings))
            return
        self.publish_command(stamp, command)
        self.controller_pub.publish(controller_status_msg(report, stamp, tool_path))
        self.publish_mission_status()
        if stamp >= self.next_telemetry - 1e-9:
            self.next_telemetry = stamp + self.telemetry_period
            self.publish_telemetry(stamp, command, report, tool_path)

    def tool_path(self, report: PeriodReport) -> list[np.ndarray]:
        """The tool positions along the NMPC's predicted joint path (base held where it is now)."""
        diagnostics = report.diagnostics
        if diagnostics is None or diagnostics.predicted_positions is None:
            return []
        kinematics = self.computer.kinematics
        q = self.computer.last_q.copy()
        path = []
        for joints in diagnostics.predicted_positions[4::5]:  # every 5th of Np: enough to draw
            q[7:] = joints
            kinematics.update(q)
            path.append(kinematics.tool_pose().translation.copy())
        kinematics.update(self.computer.last_q)
        return path

    def publish_command(self, stamp: float, command: Command) -> None:
        msg = JointCommand()
        msg.header.stamp = stamp_of(stamp)
        self.sequence += 1
        msg.sequence = self.sequence
        msg.joint_names = self.joint_names
        msg.joint_torque = [float(x) for x in command.joint_torque]
        msg.gripper = int(command.gripper)
        msg.apply_base_wrench = command.base_wrench is not None
        if command.base_wrench is not None:
            f, t = command.base_wrench[:3], command.base_wrench[3:]
            msg.base_wrench.force.x, msg.base_wrench.force.y, msg.base_wrench.force.z = (float(x) for x in f)
            msg.base_wrench.torque.x, msg.base_wrench.torque.y, msg.base_wrench.torque.z = (float(x) for x in t)
        self.command_pub.publish(msg)
        self.last_command = command

    def publish_mission_status(self) -> None:
        """One MissionStatus per AMM transition not yet published."""
        mission = self.computer.mission
        first = self.published_transitions
        self.published_transitions = mission.transition_count
        new = list(mission.history)[max(0, len(mission.history) - (mission.transition_count - first)) :]
        for number, transition in enumerate(new, start=mission.transition_count - len(new) + 1):
            self.get_logger().info(
                f"AMM {transition.source} → {transition.target} ({transition.event}): {transition.reason}"
            )
            self.mission_pub.publish(transition_msg(transition, number, mission.mode))
        notices = self.computer.notices
        for when, notice in notices[self.logged_notices :]:  # what the OBDH did that no transition says
            self.get_logger().info(f"t={when:.2f} s: {notice}")
        self.logged_notices = len(notices)

    def publish_telemetry(self, stamp: float, command: Command, report: PeriodReport, tool_path: list) -> None:
        frame = Telemetry()
        frame.header.stamp = stamp_of(stamp)
        self.frame_counter += 1
        frame.frame_counter = self.frame_counter
        computer = self.computer
        q = computer.last_q
        state = ServicerState()
        state.header.stamp = frame.header.stamp
        state.header.frame_id = "world"
        state.base_pose = pose_msg(pin.XYZQUATToSE3(q[:7]))
        state.joint_names = self.joint_names
        state.joint_position = [float(x) for x in q[7:]]
        state.joint_velocity = [float(x) for x in computer.observer.filter.x[7:]]
        state.joint_torque = [float(x) for x in command.joint_torque]
        state.torque_saturated = [False] * 7  # the OBDH commands within the limits (the NMPC's hard set)
        state.gripper = ServicerState.GRIPPER_CLOSED if self.latched else ServicerState.GRIPPER_OPEN
        state.end_effector_pose = pose_msg(computer.kinematics.tool_pose())
        state.target_attached = computer.mission.holding_target
        wrench = command.base_wrench
        if wrench is None:
            state.flying_mode = ServicerState.FREE_FLOATING
        else:  # thrust (an evasion) or the wheels' torque only (the detumble)
            state.flying_mode = ServicerState.AUTO_FLYING if np.any(wrench[:3]) else ServicerState.FREE_FLYING
        frame.servicer = state
        frame.target = self.target_estimate_msg(stamp)
        frame.mission = mission_status_msg(computer.mission, stamp)
        frame.controller = controller_status_msg(report, stamp, tool_path)
        self.telemetry_pub.publish(frame)

    def target_estimate_msg(self, stamp: float) -> TargetState:
        msg = TargetState()
        msg.header.stamp = stamp_of(stamp)
        msg.header.frame_id = "world"
        msg.estimated = True
        msg.attached = self.computer.mission.holding_target
        estimate = self.computer.target_estimate(stamp)
        if estimate is None:
            msg.pose_covariance[0] = -1.0  # no estimate yet (REP 145)
            return msg
        pose, twist, capture, capture_twist = estimate
        msg.pose, msg.twist = pose_msg(pose), twist_msg(twist)
        msg.capture_point_pose, msg.capture_point_twist = pose_msg(capture), twist_msg(capture_twist)
        covariance = self.computer.estimator.filter.P
        msg.pose_covariance = [float(x) for x in covariance[np.ix_([0, 1, 2, 6, 7, 8], [0, 1, 2, 6, 7, 8])].flatten()]
        return msg

    # --- telecommands (control thread, between periods) -----------------------------------------------

    def now_s(self) -> float:
        return self.onboard_time if self.onboard_time is not None else self.get_clock().now().nanoseconds * 1e-9

    def execute(self, msg: Telecommand) -> None:
        now = self.now_s()
        ack = TelecommandAck()
        ack.header.stamp = stamp_of(now)
        ack.sequence = msg.sequence
        ack.command = msg.command[:64]
        ack.origin = "obdh"
        verdict = self.verifier.verify(
            msg.sequence, nanoseconds_of(msg.time_tag), msg.command, list(msg.arguments), bytes(msg.auth_tag), now
        )
        if verdict.accepted:
            decision = self.computer.telecommand(msg.command, verdict.arguments, now)
            ack.status = TelecommandAck.ACCEPTED if decision.accepted else REFUSAL_STATUS[decision.refusal]
            ack.reason = decision.reason
        else:
            ack.status, ack.reason = verdict.status, verdict.reason
        if ack.status == TelecommandAck.ACCEPTED:
            self.get_logger().info(f"telecommand {msg.sequence} {msg.command!r} accepted: {ack.reason}")
        else:
            self.get_logger().warning(f"telecommand {msg.sequence} {msg.command[:64]!r} refused: {ack.reason}")
        self.ack_pub.publish(ack)
        self.publish_mission_status()

    def destroy_node(self) -> None:
        self.stopping.set()
        self.worker.join(timeout=2.0)
        super().destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ObdhNode, "obdh", "space", args)  # on RACOON_SPACE_DOMAIN: docs/architecture.md §2
