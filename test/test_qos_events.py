"""QoS events work on the PyPI wheels: a subscriber's deadline fires when its publisher goes silent."""

from __future__ import annotations

import pytest

from racoon_testing import ProcessGroup

pytestmark = pytest.mark.system

PERIOD_S = 0.01  # 100 Hz: the state profile's deadline is two periods, 20 ms
LINGER_S = 1.5


def test_deadline_event_fires_when_the_publisher_stops(processes: ProcessGroup) -> None:
    domain = str(processes.lease.space)
    common = ["--domain-id", domain, "--qos-kind", "state", "--period", str(PERIOD_S)]
    subscriber = processes.program("subscribe", *common, "--duration", "8")
    subscriber.wait_for_event("ready", 10)
    publisher = processes.program(
        "publish", *common, "--count", "100", "--linger", str(LINGER_S), "--wait-for-subscriber", "5"
    )
    assert publisher.wait_for_event("matched", 10)["subscribers"] == 1
    stopped = publisher.wait_for_event("stopped_publishing", 10)
    assert publisher.wait(10) == 0
    summary = subscriber.wait_for_event("summary", 15)

    events = subscriber.events()
    messages = [e for e in events if e["event"] == "message"]
    assert messages, f"no message received:\n{subscriber.output}"
    last_message_t = messages[-1]["t"]
    assert last_message_t <= stopped["t"] + 0.5  # the silence really began when publishing stopped
    misses_after = [e for e in events if e["event"] == "deadline_missed" and e["t"] > last_message_t]
    assert misses_after, f"no deadline event after the last message:\n{subscriber.output}"
    # 1.5 s of a live but silent publisher spans ~75 deadlines of 20 ms; ask for a clear majority.
    missed_in_silence = misses_after[-1]["total_count"] - (misses_after[0]["total_count"] - 1)
    assert missed_in_silence >= 20, missed_in_silence
    assert summary["messages"] == len(messages)
