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
    other = processes.program("subscribe", "--domain-id", str(other_domain), *topic, "--duration", "5")
    same = processes.program("subscribe", "--domain-id", str(publisher_domain), *topic, "--duration", "5")
    other.wait_for_event("ready", 10)
    same.wait_for_event("ready", 10)
    publisher = processes.program(
        "publish", "--domain-id", str(publisher_domain), *topic, "--period", "0.05", "--duration", "3",
        "--tag", publisher_segment,
    )  # fmt: skip
    assert publisher.wait(15) == 0

    same_summary = same.wait_for_event("summary", 15)
    other_summary = other.wait_for_event("summary", 15)
    # The positive control proves the publisher was heard where it should be…
    assert same_summary["messages"] > 10, same.output
    # …and the other segment heard nothing at all.
    assert other_summary["messages"] == 0, other.output
