"""Ground, relay and space as three hosts: network namespaces joined by veth (DESIGN §8).

    ground 10.23.1.1 ── veth ── 10.23.1.2 relay 10.23.2.1 ── veth ── 10.23.2.2 space

The relay host has no IP forwarding, so the ground host has no route to the space host at all:
the relay process is the only path. DDS runs over UDPv4 only (shared memory is wrongly attempted
across the namespaces of one machine), discovery by static peers (``ROS_STATIC_PEERS``) within the
subnet. Skipped, with the reason, where the machine cannot create namespaces.
"""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from racoon_common.telecommand_auth import write_key
from racoon_testing import ROOT, ProcessGroup, executable

pytestmark = pytest.mark.system

PYTHON = str(ROOT / ".venv" / "bin" / "python")
PROGRAMS = ROOT / "test" / "programs"


def ip(*arguments: str, namespace: str | None = None) -> None:
    command = ["ip", *arguments] if namespace is None else ["ip", "netns", "exec", namespace, "ip", *arguments]
    subprocess.run(command, check=True, capture_output=True, text=True)


@pytest.fixture
def hosts() -> Iterator[dict[str, str]]:
    """Three namespaces named after this process; removed whatever the test's outcome."""
    suffix = str(os.getpid())
    names = {role: f"racoon-{role}-{suffix}" for role in ("ground", "relay", "space")}
    try:
        ip("netns", "add", names["ground"])
    except (OSError, subprocess.CalledProcessError) as error:
        reason = getattr(error, "stderr", "") or str(error)
        print(f"multi-host test skipped: cannot create network namespaces here ({reason.strip()})")
        pytest.skip(f"cannot create network namespaces: {reason.strip()}")
    try:
        ip("netns", "add", names["relay"])
        ip("netns", "add", names["space"])
        for name in names.values():
            ip("link", "set", "lo", "up", namespace=name)
        for link, (left, right), subnet in (("g", ("ground", "relay"), 1), ("s", ("relay", "space"), 2)):
            a, b = f"rc{link}a{suffix}"[:15], f"rc{link}b{suffix}"[:15]
            ip("link", "add", a, "type", "veth", "peer", "name", b)
            ip("link", "set", a, "netns", names[left])
            ip("link", "set", b, "netns", names[right])
            ip("addr", "add", f"10.23.{subnet}.1/24", "dev", a, namespace=names[left])
            ip("addr", "add", f"10.23.{subnet}.2/24", "dev", b, namespace=names[right])
            ip("link", "set", a, "up", namespace=names[left])
            ip("link", "set", b, "up", namespace=names[right])
        # A route for DDS's multicast discovery packets at either end (the relay finds both by static peers).
        ip("route", "add", "224.0.0.0/4", "dev", f"rcga{suffix}"[:15], namespace=names["ground"])
        ip("route", "add", "224.0.0.0/4", "dev", f"rcsb{suffix}"[:15], namespace=names["space"])
        yield names
    finally:
        for name in names.values():
            subprocess.run(["ip", "netns", "del", name], capture_output=True)


def on_host(processes: ProcessGroup, host: str, name: str, command: list[str], peers: str):
    env = {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "ROS_STATIC_PEERS": peers,
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    }
    return processes.start(name, ["ip", "netns", "exec", host, *command], **env)


def test_a_telecommand_and_telemetry_cross_three_hosts_through_the_relay(
    processes: ProcessGroup, hosts: dict[str, str], tmp_path: Path
) -> None:
    ip("addr", "show", namespace=hosts["relay"])  # the relay host has both links
    unreachable = subprocess.run(["ip", "netns", "exec", hosts["ground"], "ping", "-c", "1", "-W", "1", "10.23.2.2"],
                                 capture_output=True, text=True)  # fmt: skip
    assert unreachable.returncode != 0  # no IP path from ground to space: only the relay process
    key = tmp_path / "telecommand.key"
    write_key(key)
    lease = processes.lease
    relay = on_host(processes, hosts["relay"], "relay",
                    [str(executable("racoon_relay", "relay")), "--ros-args", "-p", "fixed_delay_s:=0.1"],
                    "10.23.1.1;10.23.2.2")  # fmt: skip
    relay.wait_for(lambda line: "relay up" in line, 30)
    probe = on_host(processes, hosts["space"], "space_probe",
                    [PYTHON, str(PROGRAMS / "space_probe.py"), "--domain-id", str(lease.space), "--duration", "12"],
                    "10.23.2.1")  # fmt: skip
    script = [{"on": "time:6.0", "command": "start"}]
    operator = on_host(processes, hosts["ground"], "operator", [
        PYTHON, str(PROGRAMS / "operator.py"), "--domain-id", str(lease.ground), "--key-file", str(key),
        "--script", json.dumps(script), "--until", "time:9.0", "--side", "ground", "--timeout", "60",
    ], "10.23.1.2")  # fmt: skip
    assert operator.wait(90) == 0, operator.output[-3000:]
    assert probe.wait(30) == 0, probe.output[-3000:]
    arrived = [e for e in probe.events() if e["event"] == "telecommand"]
    assert [e["command"] for e in arrived] == ["start"], probe.output[-2000:] + relay.output[-2000:]
    assert 0.1 <= arrived[0]["sim_time"] - arrived[0]["time_tag"] <= 0.3
    frames = [e for e in operator.events() if e["event"] == "telemetry"]
    assert len(frames) >= 10  # telemetry made it down to the ground host
    assert any(e["event"] == "link" and e["up"] for e in operator.events())
