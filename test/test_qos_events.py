"""QoS events work on the PyPI wheels: a subscriber's deadline fires when its publisher goes silent."""

from __future__ import annotations

import pytest

from racoon_testing import ProcessGroup, wait_until

pytestmark = pytest.mark.system

PERIOD_S = 0.01  # 100 Hz: the state profile's deadline is two periods, 20 ms
MISSES = 20  # deadlines reported in the silence before the test ends it


def test_deadline_event_fires_when_the_publisher_stops(processes: ProcessGroup) -> None:
    domain = str(processes.lease.space)
    common = ["--domain-id", domain, "--qos-kind", "state", "--period", str(PERIOD_S)]
    subscriber = processes.program("subscribe", *common, "--duration", "120")
    subscriber.wait_for_event("ready", 10)
    # The publisher stays alive but silent after its 100 samples, until the test has seen what it waits for.
    publisher = processes.program("publish", *common, "--count", "100", "--linger", "120", "--wait-for-subscriber", "5")
    assert publisher.wait_for_event("matched", 10)["subscribers"] == 1
    stopped = publisher.wait_for_event("stopped_publishing", 10)

    def misses_in_silence() -> list[dict]:
        events = subscriber.events()
        messages = [e for e in events if e["event"] == "message"]
        last = messages[-1]["t"] if messages else float("inf")
        return [e for e in events if e["event"] == "deadline_missed" and e["t"] > last]

    # Until the subscriber has counted MISSES deadlines after the last message: an event count, not a duration.
    wait_until(lambda: bool((m := misses_in_silence()) and m[-1]["total_count"] - m[0]["total_count"] + 1 >= MISSES),
               60, f"{MISSES} deadline events after the last message")  # fmt: skip
    publisher.stop()
    subscriber.stop()
    messages = [e for e in subscriber.events() if e["event"] == "message"]
    assert messages, f"no message received:\n{subscriber.output}"
    assert messages[-1]["t"] <= stopped["t"] + 0.5  # the silence really began when publishing stopped
    assert len(messages) <= 100
