"""The QoS profiles are the docs/architecture.md §4 table, and refuse to be built wrong."""

from __future__ import annotations

import pytest
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
)

from racoon_common import qos

BEST_EFFORT = ReliabilityPolicy.BEST_EFFORT
RELIABLE = ReliabilityPolicy.RELIABLE
VOLATILE = DurabilityPolicy.VOLATILE
TRANSIENT_LOCAL = DurabilityPolicy.TRANSIENT_LOCAL


@pytest.mark.parametrize(
    ("profile", "reliability", "depth", "durability", "deadline_s"),
    [
        (qos.state(0.01), BEST_EFFORT, 1, VOLATILE, 0.02),
        (qos.state(0.001), BEST_EFFORT, 1, VOLATILE, 0.002),
        (qos.state(0.01, publisher=True), RELIABLE, qos.RECORDED_STATE_DEPTH, VOLATILE, 0.02),
        (qos.joint_command(0.01), RELIABLE, 1, VOLATILE, 0.02),
        (qos.telecommand(), RELIABLE, 100, VOLATILE, None),
        (qos.telemetry(1.0), BEST_EFFORT, 1, VOLATILE, 1.0),
        (qos.status(), RELIABLE, 10, TRANSIENT_LOCAL, None),
        (qos.diagnostics(), BEST_EFFORT, 1, VOLATILE, None),
        (qos.clock(), BEST_EFFORT, 1, VOLATILE, None),
    ],
)
def test_profiles_follow_the_design_table(profile, reliability, depth, durability, deadline_s) -> None:
    assert profile.reliability == reliability
    assert profile.history == HistoryPolicy.KEEP_LAST
    assert profile.depth == depth
    assert profile.durability == durability
    if deadline_s is None:
        assert profile.deadline == Duration()  # rclpy's "no deadline"
    else:
        assert profile.deadline == Duration(nanoseconds=round(deadline_s * 1e9))


def test_a_state_publisher_serves_the_best_effort_control_loop_and_a_reliable_recorder() -> None:
    offered = qos.state(0.01, publisher=True)
    control = qos.state(0.01)
    recorder = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=RELIABLE,
                          durability=VOLATILE, deadline=offered.deadline)  # fmt: skip
    for requested in (control, recorder):
        assert qos_check_compatible(offered, requested)[0] != QoSCompatibility.ERROR
    # What the publisher offers is what makes the recorder's request possible: a best-effort offer refuses it.
    assert qos_check_compatible(control, recorder)[0] == QoSCompatibility.ERROR


def test_telecommands_are_never_latched() -> None:
    # A restarted OBDH must never receive (and re-execute) old telecommands.
    assert qos.telecommand().durability == VOLATILE


@pytest.mark.parametrize("period", [None, 0.0, -0.01, float("nan"), float("inf")])
def test_a_deadline_kind_needs_a_positive_period(period) -> None:
    with pytest.raises(ValueError, match="give its period"):
        qos.profile("state", period)


def test_a_kind_without_deadline_refuses_a_period() -> None:
    with pytest.raises(ValueError, match="has no deadline"):
        qos.profile("status", 0.1)


def test_unknown_kind_names_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown QoS kind 'sensor'.*'clock'"):
        qos.profile("sensor")


class Logger:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, text: str) -> None:
        self.errors.append(text)


def test_event_helpers_pass_callbacks_and_log_incompatible_qos() -> None:
    def on_event(info) -> None:
        pass

    logger = Logger()
    events = qos.subscription_events(logger, "/x", on_deadline_missed=on_event)
    assert events.deadline is on_event
    events.incompatible_qos(type("Info", (), {"last_policy_kind": 5})())
    assert logger.errors == ["/x: publisher offers an incompatible QoS (last policy kind 5)"]
    publisher = qos.publisher_events(logger, "/y", on_liveliness_lost=on_event)
    assert publisher.liveliness is on_event
    publisher.incompatible_qos(type("Info", (), {"last_policy_kind": 2})())
    assert "/y: subscriber requests an incompatible QoS" in logger.errors[-1]
