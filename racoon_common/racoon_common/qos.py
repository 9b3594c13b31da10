"""The lab's QoS profiles, one per kind of data (docs/architecture.md §4). Every node takes its QoS from here.

| data                          | reliability | history     | durability      | deadline          |
|-------------------------------|-------------|-------------|-----------------|-------------------|
| simulated state, measurements | best effort | keep last 1 | volatile        | 2 periods         |
|   … as its publishers offer it | reliable    | keep last 100 | volatile      | 2 periods         |
| joint command                 | reliable    | keep last 1 | volatile        | 2 periods         |
| telecommands                  | reliable    | keep last 100 | volatile      | —                 |
| telemetry downlink            | best effort | keep last 1 | volatile        | given (link lost) |
| mission status, link status   | reliable    | keep last 10 | transient local | —                |
| controller diagnostics        | best effort | keep last 1 | volatile        | —                 |
| /clock                        | best effort | keep last 1 | volatile        | —                 |

Telecommands are volatile on purpose: a restarted OBDH must never re-execute old commands.
A deadline is part of the match in DDS (offered ≤ requested), so a publisher and its subscribers
must take the same profile with the same period.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


@dataclass(frozen=True)
class QosSpec:
    """One row of the QoS table. ``deadline_periods``: deadline as a multiple of the topic period."""

    reliability: ReliabilityPolicy
    depth: int
    durability: DurabilityPolicy
    deadline_periods: float | None = None


SPECS: dict[str, QosSpec] = {
    "state": QosSpec(ReliabilityPolicy.BEST_EFFORT, 1, DurabilityPolicy.VOLATILE, 2.0),
    "joint_command": QosSpec(ReliabilityPolicy.RELIABLE, 1, DurabilityPolicy.VOLATILE, 2.0),
    "telecommand": QosSpec(ReliabilityPolicy.RELIABLE, 100, DurabilityPolicy.VOLATILE),
    "telemetry": QosSpec(ReliabilityPolicy.BEST_EFFORT, 1, DurabilityPolicy.VOLATILE, 1.0),
    "status": QosSpec(ReliabilityPolicy.RELIABLE, 10, DurabilityPolicy.TRANSIENT_LOCAL),
    "diagnostics": QosSpec(ReliabilityPolicy.BEST_EFFORT, 1, DurabilityPolicy.VOLATILE),
    "clock": QosSpec(ReliabilityPolicy.BEST_EFFORT, 1, DurabilityPolicy.VOLATILE),
}


def profile(kind: str, period_s: float | None = None) -> QoSProfile:
    """The QoS profile of a kind of data.

    ``period_s`` is the topic's publication period; kinds with a deadline need it (for
    telemetry it is the time after which the ground declares "link lost").
    """
    try:
        spec = SPECS[kind]
    except KeyError:
        raise ValueError(f"unknown QoS kind {kind!r}; expected one of {sorted(SPECS)}") from None
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=spec.reliability,
        durability=spec.durability,
    )
    if spec.deadline_periods is not None:
        if period_s is None or not math.isfinite(period_s) or period_s <= 0.0:
            raise ValueError(f"QoS kind {kind!r} has a deadline: give its period in seconds (> 0), got {period_s!r}")
        qos.deadline = Duration(nanoseconds=round(spec.deadline_periods * period_s * 1e9))
    elif period_s is not None:
        raise ValueError(f"QoS kind {kind!r} has no deadline; do not pass a period")
    return qos


RECORDED_STATE_DEPTH = 100  # [samples] what a state publisher keeps for a reliable reader that fell behind


def state(period_s: float, *, publisher: bool = False) -> QoSProfile:
    """Simulated state and measurements: best effort, keep last 1, deadline 2 periods.

    A publisher (``publisher=True``) offers more: reliable, keep last ``RECORDED_STATE_DEPTH``. DDS
    matches that offer with the best-effort requests of the control loop, which still takes only the
    newest sample and never waits for a repair; the recorder, which subscribes reliable where every
    publisher offers it, has the periods it missed in a burst of load sent again. (A best-effort bag
    lost 27 consecutive periods of the servicer's state on a loaded CI run, issue 17.)
    """
    qos = profile("state", period_s)
    if publisher:
        qos.reliability = ReliabilityPolicy.RELIABLE
        qos.depth = RECORDED_STATE_DEPTH
    return qos


def joint_command(period_s: float) -> QoSProfile:
    """Joint commands: reliable, keep last 1, deadline 2 periods (dynamics goes safe when missed)."""
    return profile("joint_command", period_s)


def telecommand() -> QoSProfile:
    """Telecommands: reliable, keep last 100, volatile (never replayed to a restarted OBDH)."""
    return profile("telecommand")


def telemetry(link_lost_after_s: float) -> QoSProfile:
    """Telemetry downlink: best effort, keep last 1, deadline = the "link lost" time."""
    return profile("telemetry", link_lost_after_s)


def status() -> QoSProfile:
    """Mission and link status: reliable, keep last 10, transient local (late joiners see it)."""
    return profile("status")


def diagnostics() -> QoSProfile:
    """Controller diagnostics: best effort, keep last 1."""
    return profile("diagnostics")


def clock() -> QoSProfile:
    """/clock as rclpy's TimeSource subscribes it: best effort, keep last 1."""
    return profile("clock")


def subscription_events(
    logger: Any,
    topic: str,
    on_deadline_missed: Callable[[Any], None] | None = None,
    on_liveliness_changed: Callable[[Any], None] | None = None,
) -> SubscriptionEventCallbacks:
    """Event callbacks for a subscription; an incompatible QoS offer is always logged.

    Pass the result as ``event_callbacks=`` of ``Node.create_subscription``.
    """

    def incompatible(info: Any) -> None:
        logger.error(f"{topic}: publisher offers an incompatible QoS (last policy kind {info.last_policy_kind})")

    return SubscriptionEventCallbacks(
        deadline=on_deadline_missed,
        liveliness=on_liveliness_changed,
        incompatible_qos=incompatible,
    )


def publisher_events(
    logger: Any,
    topic: str,
    on_deadline_missed: Callable[[Any], None] | None = None,
    on_liveliness_lost: Callable[[Any], None] | None = None,
) -> PublisherEventCallbacks:
    """Event callbacks for a publisher; an incompatible QoS request is always logged."""

    def incompatible(info: Any) -> None:
        logger.error(f"{topic}: subscriber requests an incompatible QoS (last policy kind {info.last_policy_kind})")

    return PublisherEventCallbacks(
        deadline=on_deadline_missed,
        liveliness=on_liveliness_lost,
        incompatible_qos=incompatible,
    )
