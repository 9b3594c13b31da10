"""The link model: delay and order, jitter bounds, loss and retransmission, outages, bandwidth, queues."""

from __future__ import annotations

import math

import numpy as np
import pytest

from racoon_relay.link import ChannelConfig, Link, LinkConfig, LossConfig

PERIOD = 0.01


def run(link: Link, channel: str, offers: dict[float, list[tuple[object, int, str]]], until: float):
    """Advance the channel in control periods; returns [(arrival time, payload)] and the refusals."""
    chan = getattr(link, channel)
    arrivals, refusals = [], []
    for k in range(round(until / PERIOD) + 1):
        now = k * PERIOD
        for payload, size, kind in offers.get(round(now, 6), []):
            refusal = chan.offer(payload, size, kind, now)
            if refusal is not None:
                refusals.append((now, refusal))
        delivered, refused = chan.advance(now)
        arrivals += [(now, p) for p in delivered]
        refusals += [(now, r) for r in refused]
    return arrivals, refusals


def test_a_frame_arrives_after_the_delay_and_its_transmission_time() -> None:
    link = Link(LinkConfig(fixed_delay_s=0.25))
    arrivals, _ = run(link, "uplink", {0.0: [("tc", 100, "telecommand")]}, 1.0)
    # 100 bytes at 64 kbit/s take 12.5 ms; the delay 250 ms; delivered at the first period after 262.5 ms.
    assert arrivals == [(pytest.approx(0.27), "tc")]


def test_jitter_stays_within_its_bound_and_never_reorders_the_uplink() -> None:
    config = LinkConfig(fixed_delay_s=0.25, uplink=ChannelConfig(bandwidth_bps=1e9, jitter_s=0.05))
    link = Link(config)
    offers = {round(k * PERIOD, 6): [(k, 10, "telecommand")] for k in range(200)}
    arrivals, _ = run(link, "uplink", offers, 4.0)
    payloads = [p for _, p in arrivals]
    assert payloads == sorted(payloads) == list(range(200))
    delays = np.array([t - p * PERIOD for t, p in arrivals])
    assert delays.min() >= 0.25 - 0.05 - 1e-9
    assert delays.max() <= 0.25 + 0.05 + PERIOD + 1e-9  # + the period granularity of this loop
    assert delays.std() > 0.005  # the jitter is there


def test_an_outage_holds_telecommands_and_drops_telemetry() -> None:
    config = LinkConfig(fixed_delay_s=0.1, outages=((1.0, 2.0),))
    link = Link(config)
    up, _ = run(link, "uplink", {1.2: [("tc", 50, "telecommand")]}, 3.0)
    assert up[0][0] == pytest.approx(2.11, abs=0.011)  # sent when the window opens, then the delay
    link = Link(config)
    down, _ = run(link, "downlink", {1.2: [("tm", 500, "telemetry")], 1.5: [("status", 50, "status")]}, 3.0)
    assert [p for _, p in down] == ["status"]  # telemetry from the outage is gone, the status is kept
    assert link.downlink.counters.dropped == 1


def test_a_full_uplink_queue_refuses_with_a_reason_and_keeps_what_it_holds() -> None:
    config = LinkConfig(outages=((0.0, 10.0),), uplink=ChannelConfig(queue_limit=3))
    link = Link(config)
    offers = {0.5: [(k, 20, "telecommand") for k in range(5)]}
    arrivals, refusals = run(link, "uplink", offers, 11.0)
    assert [r.payload for _, r in refusals] == [3, 4]
    assert "uplink queue full (3 telecommands waiting)" in refusals[0][1].reason
    assert [p for _, p in arrivals] == [0, 1, 2]


def test_bandwidth_decimates_telemetry_oldest_first() -> None:
    # 2 kB frames every period at 256 kbit/s: 62.5 ms each, six times the offered interval.
    config = LinkConfig(fixed_delay_s=0.0, downlink=ChannelConfig(queue_limit=2))
    link = Link(config)
    offers = {round(k * PERIOD, 6): [(k, 2000, "telemetry")] for k in range(300)}
    arrivals, _ = run(link, "downlink", offers, 3.5)
    frames = [p for _, p in arrivals]
    assert 40 <= len(frames) <= 50  # ≈ 3 s / 62.5 ms
    assert frames == sorted(frames) and frames[-1] >= 290  # the newest are the ones that get through
    assert link.downlink.counters.dropped == 300 - len(frames)


def test_independent_loss_loses_the_given_fraction_of_telemetry() -> None:
    config = LinkConfig(downlink=ChannelConfig(bandwidth_bps=1e9, loss=LossConfig("independent", probability=0.2)))
    link = Link(config)
    offers = {round(k * PERIOD, 6): [(k, 100, "telemetry")] for k in range(2000)}
    arrivals, _ = run(link, "downlink", offers, 21.0)
    assert len(arrivals) / 2000 == pytest.approx(0.8, abs=0.03)


def test_gilbert_elliott_loses_in_bursts() -> None:
    bursty = LossConfig("gilbert_elliott", good_to_bad=0.02, bad_to_good=0.2, loss_good=0.0, loss_bad=0.8)
    link = Link(LinkConfig(downlink=ChannelConfig(bandwidth_bps=1e9, loss=bursty)))
    offers = {round(k * PERIOD, 6): [(k, 100, "telemetry")] for k in range(5000)}
    arrivals, _ = run(link, "downlink", offers, 51.0)
    received = np.zeros(5000, bool)
    received[[p for _, p in arrivals]] = True
    lost = ~received
    # Given a loss, the next frame is lost far more often than on average: bursts.
    after_loss = lost[1:][lost[:-1]].mean()
    assert after_loss > 3 * lost.mean()
    assert 0.03 < lost.mean() < 0.15  # stationary bad-state share 0.02 / 0.22, times 0.8


def test_lost_telecommands_are_sent_again_in_order_or_refused() -> None:
    lossy = ChannelConfig(bandwidth_bps=1e9, loss=LossConfig("independent", probability=0.3), retransmit_timeout_s=0.2)
    link = Link(LinkConfig(fixed_delay_s=0.1, uplink=lossy))
    offers = {round(k * 0.1, 6): [(k, 50, "telecommand")] for k in range(50)}
    arrivals, refusals = run(link, "uplink", offers, 30.0)
    delivered = [p for _, p in arrivals]
    given_up = [r.payload for _, r in refusals]
    assert delivered == sorted(delivered)
    assert sorted(delivered + given_up) == list(range(50))  # every telecommand delivered or nacked
    assert link.uplink.counters.lost > 5
    assert all("lost on the uplink 5 times" in r.reason for _, r in refusals)


def test_configuration_errors_name_the_value() -> None:
    with pytest.raises(ValueError, match="link mode must be fixed or geometry"):
        LinkConfig(mode="laser")
    with pytest.raises(ValueError, match="loss probability must be within"):
        LossConfig("independent", probability=1.5)
    with pytest.raises(ValueError, match="an outage must end after it starts"):
        LinkConfig(outages=((5.0, 2.0),))
    with pytest.raises(ValueError, match="unknown frame kind"):
        Link().uplink.offer("x", 1, "video", 0.0)


def test_fixed_mode_reports_the_time_to_the_next_window() -> None:
    link = Link(LinkConfig(outages=((10.0, 20.0),)))
    assert link.state.next_change(4.0) == pytest.approx(6.0)
    assert link.state.next_change(12.0) == pytest.approx(8.0)
    assert link.state.next_change(25.0) is None
    assert math.isclose(link.state.delay(0.0), 0.27)
