"""The ``relay`` node: the GEO data-relay satellite, the only process in both DDS domains (docs/architecture.md §2).

Thin by design: a subscription per route of the topic map hands each message, with its serialised
size, to the link model (racoon_relay.link); a delivery thread sleeps until the model's next
arrival (woken early when a frame is offered) and publishes what has arrived on the other side.
The relay forwards the very message objects it received: it holds no key and cannot forge or
alter a telecommand. A telecommand the link cannot carry (queue full, or lost on every
retransmission) is answered with ``NACK_LINK`` on the ground.

Time. The link runs in simulated time: the space side's ``/clock``, extrapolated between ticks by
the wall clock (at most one tick ahead, so that delivery is not held to the clock's 10 ms grain).
``/clock`` is forwarded to the ground at once: a shared time base, as UTC is for a real mission,
not a TM/TC path. ``time_source: wall`` runs the link on the wall clock instead (the benchmark).

``/link/status`` (LinkStatus, transient local) is published on both sides once per simulated
second and at every change: the relay's model of the link, which both ends would have from their
contact plan.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as WallClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from racoon_common import qos
from racoon_common.conversions import seconds_of, stamp_of
from racoon_common.nodes import run_bridge
from racoon_common.parameters import check_known, from_parameters, parse_windows, scalar_fields
from racoon_common.readiness import ReaderReport
from racoon_msgs.msg import LinkStatus, TelecommandAck
from racoon_relay.link import Link, LinkConfig
from racoon_relay.topic_map import Route, TopicMap, load_topic_map


def message_type(type_name: str) -> type:
    package, _, name = type_name.split("/")
    module = __import__(f"{package}.msg", fromlist=[name])
    return getattr(module, name)


@dataclass
class Delivery:
    route: Route
    message: object


class Relay:
    """Two nodes, ``relay`` on the space domain (it holds the parameters) and ``relay_ground``, and the link."""

    def __init__(self, ground: Node, space: Node) -> None:
        self.ground, self.space = ground, space
        loose = ParameterDescriptor(dynamic_typing=True)
        defaults = scalar_fields(LinkConfig)
        for name, value in defaults.items():
            space.declare_parameter(name, list(value) if isinstance(value, tuple) else value, loose)
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415 — only a node needs it

        default_map = f"{get_package_share_directory('racoon_relay')}/config/topics.yaml"
        space.declare_parameter("topic_map_file", default_map)
        space.declare_parameter("time_source", "sim")
        space.declare_parameter("outages", "")
        space.declare_parameter("status_period_s", 1.0)
        space.declare_parameter("telemetry_deadline_s", 1.0)
        check_known(space._parameter_overrides, space._parameters, "relay")  # rclpy keeps both privately
        values = {name: space.get_parameter(name).value for name in defaults}
        outages = parse_windows(str(space.get_parameter("outages").value), "outages")
        self.config = from_parameters(LinkConfig(outages=outages), values, "relay")
        self.time_source = str(space.get_parameter("time_source").value)
        if self.time_source not in ("sim", "wall"):
            raise ValueError(f"time_source must be sim or wall, got {self.time_source!r}")
        self.status_period = float(space.get_parameter("status_period_s").value)
        telemetry_deadline = float(space.get_parameter("telemetry_deadline_s").value)
        if not (self.status_period > 0 and telemetry_deadline > 0):
            raise ValueError("status_period_s and telemetry_deadline_s must be > 0")
        self.topic_map: TopicMap = load_topic_map(str(space.get_parameter("topic_map_file").value) or default_map)
        self.link = Link(self.config)
        self.lock = threading.Lock()  # the link model: subscription callbacks (two threads) and the delivery thread

        def profile(kind: str):  # noqa: ANN202
            return qos.telemetry(telemetry_deadline) if kind == "telemetry" else qos.profile(kind)

        self.publishers: dict[tuple[bool, str], object] = {}
        self.readers: list[ReaderReport] = []  # the telecommands' readers say when they matched (lab readiness)
        for route in self.topic_map.routes:
            source, destination = (ground, space) if route.uplink else (space, ground)
            msg_type = message_type(route.type_name)
            subscription = source.create_subscription(msg_type, route.source,
                                                      lambda msg, r=route: self.on_message(r, msg),
                                                      profile(route.qos))  # fmt: skip
            if route.kind == "telecommand" and route.uplink:
                self.readers.append(ReaderReport(source, subscription))
            self.publishers[(route.uplink, route.destination)] = destination.create_publisher(
                msg_type, route.destination, profile(route.qos)
            )
        # Wall clock: simulated time is held until the lab is ready, and the lab waits for these lines.
        ground.create_timer(0.2, self.check_readers, clock=WallClock(clock_type=ClockType.STEADY_TIME))
        self.nack_pub = self.publishers.get((False, self.topic_map.relay_acks)) or ground.create_publisher(
            TelecommandAck, self.topic_map.relay_acks, qos.telecommand()
        )
        self.status_pubs = [n.create_publisher(LinkStatus, "/link/status", qos.status()) for n in (ground, space)]
        self.ground_clock = ground.create_publisher(Clock, "/clock", qos.clock())
        space.create_subscription(Clock, "/clock", self.on_clock, qos.clock())
        self.clock: tuple[float, float] | None = None  # (simulated, monotonic) at the last tick
        self.tick = 0.01
        self.wall_origin = time.monotonic()
        self.last_up: bool | None = None
        self.matched: dict[tuple[bool, str], bool] = {}
        self.change_at = -math.inf  # simulated time of the link's next change (inf: none ahead; -inf: not known)
        self.next_status = 0.0
        self.stopping = threading.Event()
        self.wake = threading.Event()  # set when a frame is offered: the delivery thread re-plans its sleep
        self.thread = threading.Thread(target=self.deliver_loop, name="relay-delivery", daemon=True)
        self.thread.start()
        mode = self.config.mode
        delay = self.link.state.delay(0.0)
        space.get_logger().info(
            f"relay up: {mode} link, one-way delay {delay * 1000:.0f} ms at t=0, {len(self.topic_map.routes)} routes"
        )

    # --- time --------------------------------------------------------------------------------------

    def on_clock(self, msg: Clock) -> None:
        now = seconds_of(msg.clock)
        if self.clock is not None and now > self.clock[0]:
            self.tick = min(now - self.clock[0], 0.1)
        self.clock = (now, time.monotonic())
        self.ground_clock.publish(msg)

    def now(self) -> float | None:
        if self.time_source == "wall":
            return time.monotonic() - self.wall_origin
        if self.clock is None:
            return None  # no simulated time yet: nothing moves
        simulated, at = self.clock
        return simulated + min(time.monotonic() - at, self.tick)

    # --- the link --------------------------------------------------------------------------------

    def on_message(self, route: Route, message: object) -> None:
        now = self.now()
        if now is None:
            now = 0.0
        size = len(serialize_message(message))
        with self.lock:
            channel = self.link.uplink if route.uplink else self.link.downlink
            refusal = channel.offer(Delivery(route, message), size, route.kind, now)
        self.wake.set()
        if refusal is not None:
            self.nack(refusal.payload.message, refusal.reason, now)

    def nack(self, telecommand: object, reason: str, now: float) -> None:
        ack = TelecommandAck()
        ack.header.stamp = stamp_of(now)
        ack.sequence = int(getattr(telecommand, "sequence", 0))
        ack.command = str(getattr(telecommand, "command", ""))[:64]
        ack.status = TelecommandAck.NACK_LINK
        ack.reason = reason
        ack.origin = "relay"
        self.ground.get_logger().warning(f"telecommand {ack.sequence} {ack.command!r} not delivered: {reason}")
        self.nack_pub.publish(ack)

    def deliver_loop(self) -> None:
        """Sleep until the next frame is due (or something is offered, or 10 ms pass), then deliver."""
        while not self.stopping.is_set():
            now = self.now()
            if now is None:
                self.wake.wait(0.01)
                self.wake.clear()
                continue
            try:
                self.deliver(now)
            except Exception as error:  # a bad frame must not stop the relay
                if self.stopping.is_set():
                    return
                self.space.get_logger().error(f"delivery failed at t={now:.3f} s: {error!r}")
            with self.lock:
                due = min(self.link.uplink.next_event(), self.link.downlink.next_event(),
                          self.link.uplink.next_transmission(), self.link.downlink.next_transmission())  # fmt: skip
            self.wake.wait(min(max(due - now, 0.0), 0.01))  # simulated ≈ wall seconds between ticks
            self.wake.clear()

    def deliver(self, now: float) -> None:
        with self.lock:
            uplink, up_refused = self.link.uplink.advance(now)
            downlink, _ = self.link.downlink.advance(now)
            up = self.link.state.up(now)
        for delivery in (*uplink, *downlink):
            publisher = self.publishers[(delivery.route.uplink, delivery.route.destination)]
            if delivery.route.kind == "telecommand" and publisher.get_subscription_count() == 0:
                # Volatile QoS: with nobody listening it would vanish. Say so instead.
                self.nack(delivery.message, f"nothing on the space side subscribes {delivery.route.destination}", now)
                continue
            publisher.publish(delivery.message)
        for refusal in up_refused:
            self.nack(refusal.payload.message, refusal.reason, now)
        self.watch_routes()
        if up != self.last_up or now >= self.next_status:
            stamp = now
            if self.last_up is not None and up != self.last_up:
                # Stamp the change when the model made it (the one predicted), not when this thread noticed it.
                stamp = self.change_at if self.change_at <= now else now
                self.space.get_logger().warning(f"link {'up' if up else 'down'} at t={stamp:.2f} s")
            self.last_up = up
            self.next_status = now + self.status_period
            self.publish_status(stamp, up)

    def check_readers(self) -> None:
        """Log when a telecommand reader's matched writers change (the lab's readiness reads it)."""
        for reader in self.readers:
            reader.check()

    def watch_routes(self) -> None:
        """Log when a route's far side gains or loses its subscribers (a lab's readiness check reads it)."""
        for (uplink, topic), publisher in self.publishers.items():
            matched = publisher.get_subscription_count() > 0
            if matched != self.matched.get((uplink, topic), False):
                self.matched[(uplink, topic)] = matched
                side = "space" if uplink else "ground"
                text = f"route to {side} {topic}: {'subscribed' if matched else 'no subscriber'}"
                (self.space.get_logger().info if matched else self.space.get_logger().warning)(text)

    def publish_status(self, now: float, up: bool) -> None:
        state = self.link.state
        msg = LinkStatus()
        msg.header.stamp = stamp_of(now)
        msg.up = up
        msg.mode = self.config.mode
        msg.uplink_delay_s = msg.downlink_delay_s = float(state.delay(now))
        with self.lock:
            msg.uplink_loss = self.link.uplink.loss_fraction
            msg.downlink_loss = self.link.downlink.loss_fraction
            msg.uplink_queue = self.link.uplink.queued
            msg.downlink_queue = self.link.downlink.queued
        if now >= self.change_at or self.change_at == -math.inf:
            # A search over up to two orbits in geometry mode: done once per window, not per status.
            change = state.next_change(now)
            self.change_at = math.inf if change is None else now + change
        msg.time_to_next_change_s = -1.0 if math.isinf(self.change_at) else float(self.change_at - now)
        for publisher in self.status_pubs:
            publisher.publish(msg)

    def stop(self) -> None:
        self.stopping.set()
        self.thread.join(timeout=2.0)


def main(args: Sequence[str] | None = None) -> int:
    return run_bridge(Relay, "relay", args)  # the only process in both domains besides the recorder
