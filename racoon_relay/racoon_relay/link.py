"""The TM/TC link in simulated time: delay, jitter, loss, outages, bandwidth and bounded queues.

One ``Channel`` per direction. What enters it is one of three kinds, each with its own policy:

- ``telecommand`` (uplink, reliable): queued in order within ``queue_limit``; beyond it refused
  (the relay nacks it to the operator: NACK_LINK). Held while the link is down. A frame the loss
  model drops is sent again after ``retransmit_timeout_s`` (a COP-1-like retransmission), at most
  ``max_attempts`` times, then refused with a nack. Never reordered: with jitter, a frame is never
  delivered before the one sent ahead of it.
- ``status`` (downlink, reliable: mission status, acks, link status): like telecommands, but on
  overflow the oldest is dropped (counted; a newer status supersedes it) and no nack exists.
- ``telemetry`` (downlink, best effort): dropped while the link is down; on overflow the oldest
  waiting frame is dropped (a bandwidth limit decimates the stream, newest first kept); a loss is
  final.

Timing: a frame is transmitted when the channel is free (size / bandwidth), then arrives after the
one-way delay plus a jitter uniform in ±``jitter_s``. Loss: none, independent (probability p) or
Gilbert–Elliott (a two-state Markov chain, a loss probability in each state: bursts).

The link itself is up or down: ``fixed`` mode with a constant delay and optional outage windows
(for tests), or ``geometry`` mode from racoon_relay.geometry. All times are simulated seconds.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from racoon_relay.geometry import GeometryConfig, LinkGeometry

KINDS = ("telecommand", "status", "telemetry")


@dataclass(frozen=True)
class LossConfig:
    model: str = "none"  # none | independent | gilbert_elliott
    probability: float = 0.0  # independent: per frame
    good_to_bad: float = 0.01  # Gilbert–Elliott: per frame
    bad_to_good: float = 0.3
    loss_good: float = 0.0
    loss_bad: float = 0.5

    def __post_init__(self) -> None:
        if self.model not in ("none", "independent", "gilbert_elliott"):
            raise ValueError(f"loss model must be none, independent or gilbert_elliott, got {self.model!r}")
        for name in ("probability", "good_to_bad", "bad_to_good", "loss_good", "loss_bad"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"loss {name} must be within [0, 1], got {getattr(self, name)}")


@dataclass(frozen=True)
class ChannelConfig:
    bandwidth_bps: float = 256_000.0  # [bit/s]
    queue_limit: int = 100  # frames waiting (for the link or the bandwidth)
    jitter_s: float = 0.0  # delivery within ± this of the modelled delay
    loss: LossConfig = field(default_factory=LossConfig)
    retransmit_timeout_s: float = 1.0  # reliable kinds: a lost frame is sent again after this
    max_attempts: int = 5

    def __post_init__(self) -> None:
        if not (self.bandwidth_bps > 0 and self.queue_limit >= 1 and self.jitter_s >= 0 and self.max_attempts >= 1):
            raise ValueError("a channel needs bandwidth_bps > 0, queue_limit ≥ 1, jitter_s ≥ 0, max_attempts ≥ 1")


@dataclass(frozen=True)
class LinkConfig:
    mode: str = "fixed"  # fixed | geometry
    fixed_delay_s: float = 0.27  # fixed mode, one way (the geometry's typical value)
    outages: tuple[tuple[float, float], ...] = ()  # fixed mode: [start, end) windows with the link down
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    uplink: ChannelConfig = field(default_factory=lambda: ChannelConfig(bandwidth_bps=64_000.0))
    downlink: ChannelConfig = field(default_factory=ChannelConfig)
    seed: int = 11

    def __post_init__(self) -> None:
        if self.mode not in ("fixed", "geometry"):
            raise ValueError(f"link mode must be fixed or geometry, got {self.mode!r}")
        if not self.fixed_delay_s >= 0:
            raise ValueError(f"fixed_delay_s must be ≥ 0, got {self.fixed_delay_s}")
        for start, end in self.outages:
            if not end > start:
                raise ValueError(f"an outage must end after it starts, got [{start}, {end})")


@dataclass
class Frame:
    payload: Any
    size_bytes: int
    kind: str
    offered_at: float
    attempts: int = 0
    ready_at: float = 0.0  # earliest (re)transmission


@dataclass(frozen=True)
class Refusal:
    payload: Any
    reason: str


@dataclass
class Counters:
    offered: int = 0
    delivered: int = 0
    lost: int = 0  # attempts the loss model dropped
    dropped: int = 0  # frames given up without delivery (overflow, outage, best effort loss)
    refused: int = 0  # reliable frames refused or given up: nacked
    recent: deque = field(default_factory=lambda: deque(maxlen=100))  # True per attempt lost


class LinkState:
    """Up or down and the one-way delay, as a function of simulated time."""

    def __init__(self, config: LinkConfig) -> None:
        self.config = config
        self.geometry = LinkGeometry(config.geometry) if config.mode == "geometry" else None

    def up(self, t: float) -> bool:
        if self.geometry is not None:
            return self.geometry.up(t)
        return not any(start <= t < end for start, end in self.config.outages)

    def delay(self, t: float) -> float:
        return self.config.fixed_delay_s if self.geometry is None else self.geometry.one_way_delay(t)

    def next_change(self, t: float) -> float | None:
        if self.geometry is not None:
            return self.geometry.next_change(t)
        edges = [edge - t for window in self.config.outages for edge in window if edge > t]
        return min(edges) if edges else None


class Channel:
    def __init__(self, config: ChannelConfig, state: LinkState, rng: np.random.Generator) -> None:
        self.config = config
        self.state = state
        self.rng = rng
        self.waiting: deque[Frame] = deque()
        self.in_flight: list[tuple[float, int, Frame]] = []  # (arrival, order, frame), arrival-sorted
        self.free_at = -math.inf
        self.down_seen_at = -math.inf
        self.last_arrival = -math.inf
        self.bad = False  # Gilbert–Elliott state
        self.order = 0
        self.counters = Counters()

    def offer(self, payload: Any, size_bytes: int, kind: str, now: float) -> Refusal | None:
        """Hand a frame to the channel; a Refusal (to be nacked) for a telecommand that cannot be queued."""
        if kind not in KINDS:
            raise ValueError(f"unknown frame kind {kind!r}")
        self.counters.offered += 1
        if kind == "telemetry" and not self.state.up(now):
            self.counters.dropped += 1
            return None
        if len(self.waiting) >= self.config.queue_limit:
            if kind == "telecommand":
                self.counters.refused += 1
                return Refusal(payload, f"uplink queue full ({self.config.queue_limit} telecommands waiting)")
            self._drop_oldest(kind)
        self.waiting.append(Frame(payload, size_bytes, kind, now, ready_at=now))
        return None

    def _drop_oldest(self, kind: str) -> None:
        """Overflow: drop the oldest frame of the same kind, else the oldest frame."""
        victim = next((f for f in self.waiting if f.kind == kind), self.waiting[0])
        self.waiting.remove(victim)
        self.counters.dropped += 1

    def _lost(self) -> bool:
        loss = self.config.loss
        if loss.model == "none":
            lost = False
        elif loss.model == "independent":
            lost = bool(self.rng.random() < loss.probability)
        else:
            switch = self.rng.random()
            self.bad = switch >= loss.bad_to_good if self.bad else switch < loss.good_to_bad
            lost = bool(self.rng.random() < (loss.loss_bad if self.bad else loss.loss_good))
        self.counters.recent.append(lost)
        return lost

    def advance(self, now: float) -> tuple[list[Any], list[Refusal]]:
        """Transmit what can go by ``now``; return the payloads that arrived by ``now`` (in order) and refusals."""
        refusals: list[Refusal] = []
        if not self.state.up(now):
            self.down_seen_at = now  # nothing waiting may have left before the link came back
        if not self.state.up(now) and any(f.kind == "telemetry" for f in self.waiting):
            stale = [f for f in self.waiting if f.kind == "telemetry"]  # live data: worthless after the outage
            self.waiting = deque(f for f in self.waiting if f.kind != "telemetry")
            self.counters.dropped += len(stale)
        while self.waiting and self.state.up(now):
            frame = self.waiting[0]
            start = max(self.free_at, frame.ready_at, self.down_seen_at)
            if start > now:
                break
            self.waiting.popleft()
            self.free_at = start + frame.size_bytes * 8.0 / self.config.bandwidth_bps
            frame.attempts += 1
            if self._lost():
                self.counters.lost += 1
                refusal = self._after_loss(frame)
                if refusal is not None:
                    refusals.append(refusal)
                continue
            jitter = self.rng.uniform(-self.config.jitter_s, self.config.jitter_s) if self.config.jitter_s else 0.0
            arrival = max(self.free_at + self.state.delay(start) + jitter, self.last_arrival)  # never reordered
            self.last_arrival = arrival
            self.order += 1
            self.in_flight.append((arrival, self.order, frame))
        self.in_flight.sort(key=lambda item: (item[0], item[1]))
        delivered = []
        while self.in_flight and self.in_flight[0][0] <= now:
            delivered.append(self.in_flight.pop(0)[2].payload)
        self.counters.delivered += len(delivered)
        return delivered, refusals

    def _after_loss(self, frame: Frame) -> Refusal | None:
        if frame.kind == "telemetry":
            self.counters.dropped += 1
            return None
        if frame.attempts >= self.config.max_attempts:
            self.counters.refused += 1
            if frame.kind == "telecommand":
                return Refusal(frame.payload, f"lost on the uplink {frame.attempts} times; given up")
            return None
        frame.ready_at = self.free_at + self.config.retransmit_timeout_s
        self.waiting.appendleft(frame)  # first in line again: order is kept
        return None

    @property
    def queued(self) -> int:
        return len(self.waiting)

    @property
    def loss_fraction(self) -> float:
        recent = self.counters.recent
        return sum(recent) / len(recent) if recent else 0.0

    def next_transmission(self) -> float:
        """Simulated time at which the head of the queue can be sent (math.inf if nothing waits)."""
        if not self.waiting:
            return math.inf
        return max(self.free_at, self.waiting[0].ready_at, self.down_seen_at)

    def next_event(self) -> float:
        """Simulated time of the next arrival in flight (math.inf if none)."""
        return self.in_flight[0][0] if self.in_flight else math.inf


class Link:
    """Both directions over one link state."""

    def __init__(self, config: LinkConfig | None = None) -> None:
        self.config = config or LinkConfig()
        self.state = LinkState(self.config)
        seeds = np.random.SeedSequence(self.config.seed).spawn(2)
        self.uplink = Channel(self.config.uplink, self.state, np.random.default_rng(seeds[0]))
        self.downlink = Channel(self.config.downlink, self.state, np.random.default_rng(seeds[1]))
