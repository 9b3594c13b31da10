"""`./racoon topic list|echo|hz` and `./racoon node list` against live publishers."""

from __future__ import annotations

import json
import re

import pytest

from racoon_testing import ProcessGroup

pytestmark = pytest.mark.system

TOPIC = "/racoon_test/state"


def start_publisher(processes: ProcessGroup, period_s: float = 0.02) -> None:
    publisher = processes.program(
        "publish", "--domain-id", str(processes.lease.space), "--topic", TOPIC, "--period", str(period_s),
        "--tag", "introspection",  # until the test ends (ProcessGroup stops it)
    )  # fmt: skip
    publisher.wait_for_event("ready", 10)


def test_topic_echo_prints_a_live_message(processes: ProcessGroup) -> None:
    start_publisher(processes)
    echo = processes.racoon("topic", "echo", TOPIC, "--once", "--json", "--domain", "space")
    assert echo.wait(30) == 0, echo.output
    message = json.loads(echo.wait_for(lambda line: line.startswith("{"), 1))
    assert message["header"]["frame_id"] == "introspection"
    assert set(message) >= {"base_pose", "joint_position", "flying_mode"}


def test_topic_echo_yaml_and_count(processes: ProcessGroup) -> None:
    start_publisher(processes)
    echo = processes.racoon("topic", "echo", TOPIC, "--count", "3", "--domain", str(processes.lease.space))
    assert echo.wait(30) == 0, echo.output
    assert echo.output.count("frame_id: introspection") == 3
    assert echo.output.count("\n---") == 3


def test_topic_hz_measures_the_publication_rate(processes: ProcessGroup) -> None:
    start_publisher(processes, period_s=0.02)  # 50 Hz
    hz = processes.racoon("topic", "hz", TOPIC, "--duration", "3", "--domain", "space")
    assert hz.wait(30) == 0, hz.output
    rates = [float(x) for x in re.findall(r"average rate: ([0-9.]+)", hz.output)]
    assert rates, hz.output
    # A measurement check, not a speed claim: the tool must report the publisher's rate.
    assert 35.0 < rates[-1] < 60.0, hz.output


def test_topic_list_and_node_list_show_the_publisher(processes: ProcessGroup) -> None:
    start_publisher(processes)
    # Listed once the publisher is discovered (0.02-2.6 s here, Fast DDS on localhost), not after a fixed wait.
    listing = processes.racoon("topic", "list", "-t", "--domain", "space", "--expect", TOPIC, "--discovery-time", "60")
    assert listing.wait(90) == 0, listing.output
    assert f"{TOPIC} [racoon_msgs/msg/ServicerState]" in listing.output.splitlines()
    nodes = processes.racoon("node", "list", "--domain", "space", "--expect", "/racoon_test_publisher",
                             "--discovery-time", "60")  # fmt: skip
    assert nodes.wait(90) == 0, nodes.output
    assert "/racoon_test_publisher" in nodes.output.splitlines()
    assert not any(line.startswith("/_racoon_introspection") for line in nodes.output.splitlines())


def test_topic_list_says_which_expected_topic_was_not_discovered(processes: ProcessGroup) -> None:
    listing = processes.racoon("topic", "list", "--domain", "space", "--expect", "racoon_test/absent",
                               "--discovery-time", "1")  # fmt: skip
    assert listing.wait(30) == 1
    assert f"topic /racoon_test/absent not discovered on domain {processes.lease.space} within 1 s" in listing.output


def test_topic_echo_on_a_missing_topic_times_out_clearly(processes: ProcessGroup) -> None:
    echo = processes.racoon("topic", "echo", "/racoon_test/absent", "--timeout", "1", "--domain", "space")
    assert echo.wait(30) == 1
    assert f"topic /racoon_test/absent has no publisher on domain {processes.lease.space} within 1 s" in echo.output


def test_topic_echo_with_a_bad_domain_is_a_usage_error(processes: ProcessGroup) -> None:
    echo = processes.racoon("topic", "echo", TOPIC, "--domain", "orbit")
    assert echo.wait(30) == 2
    assert "'orbit' is not a domain id" in echo.output
