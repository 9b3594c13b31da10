"""The ``mcc`` node: mission control on the ground domain — tele-operation from Joy, and the console's log.

Thin by design: ``sensor_msgs/Joy`` → ``JoyTeleop`` → signed ``teleop`` telecommands (``Console``)
on ``/mcc/telecommand``; the mission status, the acks and the link status that come down through
the relay are logged as the operator's event log. The telecommands of ``./racoon mcc`` share the
key and its sequence file with this node.

Parameters: ``key_file`` (required), ``joy_mapping_file`` (default: the installed space-mouse
mapping), ``teleop_period_s`` (0.2: at most 5 teleop telecommands per second on the uplink),
``deadman_timeout_s`` (0.5).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy

from racoon_common import qos
from racoon_common.conversions import seconds_of
from racoon_common.nodes import run_node
from racoon_common.parameters import check_known
from racoon_mcc.console import Console, describe_ack
from racoon_mcc.joy import JoyMapping, JoyTeleop
from racoon_mcc.messages import telecommand_msg
from racoon_msgs.msg import LinkStatus, MissionStatus, Telecommand, TelecommandAck


class MccNode(Node):
    def __init__(self) -> None:
        super().__init__("mcc")
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        default_mapping = f"{get_package_share_directory('racoon_mcc')}/config/joy_spacemouse.yaml"
        self.declare_parameter("key_file", "")
        self.declare_parameter("joy_mapping_file", default_mapping)
        self.declare_parameter("teleop_period_s", 0.2)
        self.declare_parameter("deadman_timeout_s", 0.5)
        check_known(self._parameter_overrides, self._parameters, "mcc")  # rclpy keeps both privately
        key_file = str(self.get_parameter("key_file").value)
        if not key_file:
            raise ValueError("parameter key_file must name the telecommand key file")
        self.console = Console(key_file, source="mcc-teleop")
        mapping = JoyMapping.from_yaml(str(self.get_parameter("joy_mapping_file").value))
        period = float(self.get_parameter("teleop_period_s").value)
        timeout = float(self.get_parameter("deadman_timeout_s").value)
        if not (period > 0 and timeout > 0):
            raise ValueError("teleop_period_s and deadman_timeout_s must be > 0")
        self.teleop = JoyTeleop(mapping, period, timeout)
        self.onboard_time: float | None = None
        self.sent: dict[int, str] = {}
        self.publisher = self.create_publisher(Telecommand, "/mcc/telecommand", qos.telecommand())
        self.create_subscription(Joy, "/joy", self.on_joy, 10)
        self.create_subscription(Clock, "/clock", self.on_clock, qos.clock())
        self.create_subscription(MissionStatus, "/mcc/mission_status", self.on_status, qos.status())
        self.create_subscription(TelecommandAck, "/mcc/telecommand_ack", self.on_ack, qos.telecommand())
        self.create_subscription(LinkStatus, "/link/status", self.on_link, qos.status())
        self.link_up: bool | None = None
        self.timer = self.create_timer(0.02, self.poll)  # wall clock: the operator's hand is in real time
        self.get_logger().info(f"mcc up: teleop from /joy ({mapping.frame} frame), key {key_file}")

    def on_clock(self, msg: Clock) -> None:
        if self.onboard_time is None:
            self.get_logger().info(f"on-board clock received: t={seconds_of(msg.clock):.2f} s; teleop enabled")
        self.onboard_time = seconds_of(msg.clock)

    def on_joy(self, msg: Joy) -> None:
        self.teleop.update(time.monotonic(), list(msg.axes), list(msg.buttons))

    def poll(self) -> None:
        twist = self.teleop.poll(time.monotonic())
        if twist is None:
            return
        if self.onboard_time is None:
            self.get_logger().warning("teleop held back: no /clock yet (is the relay up?)", throttle_duration_sec=5.0)
            return
        signed = self.console.telecommand("teleop", twist.arguments(), self.onboard_time)
        self.publisher.publish(telecommand_msg(self.console, signed))
        self.sent[signed.sequence] = " ".join(signed.arguments)

    def on_status(self, msg: MissionStatus) -> None:
        state = ".".join(filter(None, (msg.phase, msg.sub_state)))
        self.get_logger().info(f"mission: {msg.previous or '—'} → {state} at t={seconds_of(msg.header.stamp):.2f} s: "
                               f"{msg.reason}")  # fmt: skip

    def on_ack(self, msg: TelecommandAck) -> None:
        text = describe_ack(msg.sequence, msg.command, msg.status, msg.reason, msg.origin)
        mine = self.sent.pop(msg.sequence, None) is not None
        if msg.status != TelecommandAck.ACCEPTED:
            self.get_logger().warning(text)
        elif not mine or msg.command != "teleop":
            self.get_logger().info(text)

    def on_link(self, msg: LinkStatus) -> None:
        if msg.up != self.link_up:
            level = self.get_logger().info if msg.up else self.get_logger().warning
            level(f"link {'up' if msg.up else 'DOWN'}: one-way delay {msg.uplink_delay_s * 1000:.0f} ms, "
                  f"next change in {msg.time_to_next_change_s:.0f} s")  # fmt: skip
            self.link_up = msg.up


def main(args: Sequence[str] | None = None) -> int:
    return run_node(MccNode, "mcc", "ground", args)  # on RACOON_GROUND_DOMAIN: docs/architecture.md §2
