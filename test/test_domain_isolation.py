"""The ground and space domains are isolated: a message published on one never reaches the other."""

from __future__ import annotations

import pytest

from racoon_testing import ProcessGroup

pytestmark = pytest.mark.system


@pytest.mark.parametrize("publisher_segment", ["ground", "space"])
def test_segments_do_not_see_each_other(processes: ProcessGroup, publisher_segment: str) -> None:
    lease = processes.lease
    publisher_domain = lease.ground if publisher_segment == "ground" else lease.space
    other_domain = lease.space if publisher_segment == "ground" else lease.ground
    topic = ["--topic", "/racoon_test/isolation", "--qos-kind", "status"]
    # Same topic, same type, same QoS on both domains: only the domain id separates them.
    other = processes.program("subscribe", "--domain-id", str(other_domain), *topic, "--duration", "120")
    same = processes.program("subscribe", "--domain-id", str(publisher_domain), *topic, "--duration", "120",
                             "--messages", "40")  # fmt: skip
    other.wait_for_event("ready", 10)
    same.wait_for_event("ready", 10)
    publisher = processes.program(
        "publish", "--domain-id", str(publisher_domain), *topic, "--period", "0.05", "--count", "40",
        "--wait-for-subscriber", "60", "--linger", "120", "--tag", publisher_segment,
    )  # fmt: skip
    # The positive control: the same segment heard all 40 (reliable), so the publisher was heard where it
    # should be, and every sample had been delivered by then …
    same_summary = same.wait_for_event("summary", 120)
    assert same_summary["messages"] == 40, same.output
    publisher.stop()
    other.stop()
    # … and the other segment, listening all that time, heard nothing at all.
    assert not [e for e in other.events() if e["event"] == "message"], other.output
