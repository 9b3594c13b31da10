"""The ``dashboard`` node: the ground's Rerun dashboard (``dashboard.py``), fed by what the relay delivers.

Thin: /mcc/telemetry, /mcc/mission_status, /mcc/telecommand(_ack) and /link/status on the ground
domain become calls of ``Dashboard``. Where the recording goes:

``viewer`` — ``serve`` (default: a gRPC server on ``grpc_port`` and the web viewer on ``web_port``,
for remote operators: open ``http://HOST:web_port``), ``spawn`` (a native viewer on this machine),
``connect`` (stream to ``connect_url``, a viewer already running), or ``none``; ``rrd_path`` also
saves every run to that file (empty: no file). ``prediction`` (true) draws the predicted present,
forward-simulated at ``prediction_rate_hz`` over each frame's age (the ground's /clock minus the
frame's stamp). ``batch_frames`` (10) telemetry frames of HUD scalars go out in one batch.

``rrd_segment_s`` (300): with ``viewer:=none``, the file is cut into segments of that many simulated
seconds — ``dashboard.rrd``, ``dashboard.001.rrd``, … each with the scene, readable alone, and read
together by ``read_recording``. Why: rerun's file sink keeps an index entry of every chunk it wrote
in memory for the file's footer, so one file of a long run grows the process by ~10 MB a minute at
10 Hz telemetry (bench/soak). A new segment closes the old footer and frees that index. With a live
viewer the sinks cannot be swapped without dropping its connection, so there is one file (0: always).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from racoon_common import qos
from racoon_common.conversions import placement_of, seconds_of
from racoon_common.nodes import run_node
from racoon_common.parameters import check_known
from racoon_dynamics.models import load_servicer, load_target
from racoon_mcc.console import describe_ack
from racoon_mcc.dashboard import Dashboard, TelemetryFrame, segment_path
from racoon_mcc.prediction import DelayedState, PredictiveDisplay
from racoon_msgs.msg import LinkStatus, MissionStatus, Telecommand, TelecommandAck, Telemetry

VIEWERS = ("serve", "spawn", "connect", "none")


class DashboardNode(Node):
    def __init__(self) -> None:
        super().__init__("dashboard")
        defaults = {"viewer": "serve", "rrd_path": "", "connect_url": "rerun+http://127.0.0.1:9876/proxy",
                    "grpc_port": 9876, "web_port": 9090, "prediction": True, "prediction_rate_hz": 250.0,
                    "batch_frames": 10, "near_collision_m": 0.05, "link_lost_after_s": 2.0,
                    "rrd_segment_s": 300.0}  # fmt: skip
        for name, value in defaults.items():
            self.declare_parameter(name, value)
        check_known(self._parameter_overrides, self._parameters, "dashboard")
        p = {name: self.get_parameter(name).value for name in defaults}
        if p["viewer"] not in VIEWERS:
            raise ValueError(f"parameter viewer must be one of {', '.join(VIEWERS)}, not {p['viewer']!r}")
        if not (p["prediction_rate_hz"] > 0 and p["near_collision_m"] > 0 and p["link_lost_after_s"] > 0):
            raise ValueError("prediction_rate_hz, near_collision_m and link_lost_after_s must be > 0")
        if not p["rrd_segment_s"] >= 0:
            raise ValueError(f"parameter rrd_segment_s must be ≥ 0 (0: one file), not {p['rrd_segment_s']!r}")
        servicer, target = load_servicer(), load_target()
        self.recording = rr.RecordingStream("racoon_dashboard")
        where = self._open_sinks(p)
        predictor = PredictiveDisplay(servicer, target, p["prediction_rate_hz"]) if p["prediction"] else None
        self.dashboard = Dashboard(self.recording, servicer, target, prediction=predictor,
                                   batch_frames=int(p["batch_frames"]),
                                   near_collision_m=p["near_collision_m"])  # fmt: skip
        self.dashboard.log_scene()
        self.rrd_path = p["rrd_path"]
        self.segment_s = float(p["rrd_segment_s"]) if p["viewer"] == "none" and p["rrd_path"] else 0.0
        self.segment = 0
        self.segment_started: float | None = None
        self.joint_names = servicer.joint_names
        self.onboard_time: float | None = None
        self.link_delay_s = 0.0
        self.telemetry_lost = False
        link_lost = qos.subscription_events(self.get_logger(), "telemetry", on_deadline_missed=self.on_telemetry_lost)
        self.create_subscription(Telemetry, "/mcc/telemetry", self.on_telemetry, qos.telemetry(p["link_lost_after_s"]),
                                 event_callbacks=link_lost)  # fmt: skip
        self.create_subscription(Clock, "/clock", self.on_clock, qos.clock())
        self.create_subscription(MissionStatus, "/mcc/mission_status", self.on_status, qos.status())
        self.create_subscription(Telecommand, "/mcc/telecommand", self.on_telecommand, qos.telecommand())
        self.create_subscription(TelecommandAck, "/mcc/telecommand_ack", self.on_ack, qos.telecommand())
        self.create_subscription(LinkStatus, "/link/status", self.on_link, qos.status())
        self.get_logger().info(f"dashboard up: {where}")

    def _open_sinks(self, p: dict) -> str:
        sinks: list[rr.LogSinkLike] = []
        where = []
        if p["viewer"] == "spawn":
            rr.spawn(port=int(p["grpc_port"]), connect=False, recording=self.recording)
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{int(p['grpc_port'])}/proxy"))
            where.append("a spawned viewer")
        elif p["viewer"] == "connect":
            sinks.append(rr.GrpcSink(p["connect_url"]))
            where.append(f"the viewer at {p['connect_url']}")
        elif p["viewer"] == "serve":
            sinks.append(rr.GrpcServerSink(port=int(p["grpc_port"])))
        if p["rrd_path"]:
            sinks.append(rr.FileSink(p["rrd_path"]))
            where.append(f"saved to {p['rrd_path']}")
        if sinks:
            self.recording.set_sinks(*sinks)
        if p["viewer"] == "serve":
            url = f"rerun+http://127.0.0.1:{int(p['grpc_port'])}/proxy"
            rr.serve_web_viewer(web_port=int(p["web_port"]), open_browser=False, connect_to=url)
            where.insert(0, f"web viewer on http://localhost:{int(p['web_port'])} (gRPC {url})")
        return ", ".join(where) or "no viewer, no file (viewer:=none without rrd_path)"

    def on_clock(self, msg: Clock) -> None:
        self.onboard_time = seconds_of(msg.clock)

    def on_telemetry(self, msg: Telemetry) -> None:
        servicer, target, controller = msg.servicer, msg.target, msg.controller
        if len(servicer.joint_position) != len(self.joint_names) or len(servicer.joint_torque) != len(self.joint_names):
            self.get_logger().warning("telemetry frame with the wrong number of joints dropped",
                                      throttle_duration_sec=5.0)  # fmt: skip
            return
        stamp = seconds_of(msg.header.stamp)
        estimated = target.pose_covariance[0] >= 0.0  # REP 145: [0] = -1 means no estimate yet
        target_twist = np.array([*_vector(target.twist.linear), *_vector(target.twist.angular)])
        state = DelayedState(
            base_pose=placement_of(servicer.base_pose), joint_position=np.array(servicer.joint_position),
            joint_velocity=np.array(servicer.joint_velocity), joint_torque=np.array(servicer.joint_torque),
            target_pose=placement_of(target.pose) if estimated else None,
            target_twist=target_twist if estimated else None,
        )  # fmt: skip
        frame = TelemetryFrame(
            stamp=stamp, state=state, tool_pose=placement_of(servicer.end_effector_pose),
            capture_point_pose=placement_of(target.capture_point_pose) if estimated else None,
            target_attached=servicer.target_attached, min_distance=controller.min_distance,
            min_singular_value=controller.min_singular_value, solve_time_ms=controller.solve_time_ms,
            predicted_path=np.array([[p.x, p.y, p.z] for p in controller.predicted_end_effector_path]).reshape(-1, 3),
        )  # fmt: skip
        if not all(np.all(np.isfinite(a)) for a in (state.joint_position, state.joint_torque, frame.predicted_path)):
            self.get_logger().warning("telemetry frame with non-finite values dropped", throttle_duration_sec=5.0)
            return
        self.telemetry_lost = False
        age = self.link_delay_s if self.onboard_time is None else max(self.onboard_time - stamp, 0.0)
        self.dashboard.telemetry(frame, age)
        self._next_segment_if_due(stamp)

    def _next_segment_if_due(self, stamp: float) -> None:
        if not self.segment_s:
            return
        if self.segment_started is None or stamp < self.segment_started:  # the first frame, or a replay looping
            self.segment_started = stamp
        if stamp < self.segment_started + self.segment_s:
            return
        self.dashboard.flush()
        self.segment += 1
        self.segment_started = stamp
        path = segment_path(self.rrd_path, self.segment)
        self.recording.set_sinks(rr.FileSink(str(path)))  # the old file gets its footer, its index is freed
        self.dashboard.log_scene()  # each segment stands alone: the scene, the blueprint
        self.get_logger().info(f"recording segment {self.segment}: {path} from t={stamp:.1f} s")

    def on_telemetry_lost(self, _info: object) -> None:
        if self.onboard_time is not None and not self.telemetry_lost:  # once per loss, not every deadline
            self.dashboard.event(self.onboard_time, "telemetry lost: no frame within the deadline", "WARN")
            self.telemetry_lost = True

    def on_status(self, msg: MissionStatus) -> None:
        state = ".".join(filter(None, (msg.phase, msg.sub_state)))
        mode = "manual" if msg.mode == MissionStatus.MODE_MANUAL else "autonomous"
        self.dashboard.mission(seconds_of(msg.header.stamp), state + (" (paused)" if msg.paused else ""),
                               msg.previous, mode, msg.reason)  # fmt: skip

    def on_link(self, msg: LinkStatus) -> None:
        self.link_delay_s = msg.downlink_delay_s
        self.dashboard.link(seconds_of(msg.header.stamp), msg.up, msg.uplink_delay_s, msg.time_to_next_change_s)

    def on_telecommand(self, msg: Telecommand) -> None:
        self.dashboard.telecommand(seconds_of(msg.time_tag), msg.sequence, msg.command, list(msg.arguments))

    def on_ack(self, msg: TelecommandAck) -> None:
        text = describe_ack(msg.sequence, msg.command, msg.status, msg.reason, msg.origin)
        stamp = seconds_of(msg.header.stamp)
        self.dashboard.ack(stamp, text, msg.status == TelecommandAck.ACCEPTED)

    def destroy_node(self) -> None:
        self.dashboard.flush()  # the last partial batch: nothing logged is lost at shutdown
        self.get_logger().info(f"dashboard down: {self.dashboard.frames_recorded} telemetry frames recorded")
        # The subscriptions go before Rerun drains: at Ctrl-C rclpy's context is already shut down, and two CI
        # runs took a SIGSEGV in a native thread while the main one waited in Rerun's flush (issue 17).
        super().destroy_node()
        self.recording.flush(timeout_sec=10.0)
        self.recording.disconnect()
        # Rerun's own threads end here, while the interpreter is whole; its atexit hook would otherwise stop
        # them during finalisation.
        rr.rerun_shutdown()


def _vector(v: object) -> list[float]:
    return [v.x, v.y, v.z]  # type: ignore[attr-defined]


def main(args: Sequence[str] | None = None) -> int:
    return run_node(DashboardNode, "dashboard", "ground", args)  # a ground-segment node (docs/architecture.md §2)
