"""Ground, relay and space as three hosts (racoon_bringup.hosts: network namespaces joined by veth,
docs/architecture.md §8): a telecommand and telemetry cross them through the relay, the only path between them.
Skipped, with the reason, where the machine cannot create namespaces. The whole lab on three hosts
is in test_lab.py.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from racoon_bringup.hosts import Hosts, HostsUnavailableError, ip, three_hosts
from racoon_common.telecommand_auth import write_key
from racoon_testing import ROOT, ManagedProcess, ProcessGroup, executable

pytestmark = pytest.mark.system

PYTHON = str(ROOT / ".venv" / "bin" / "python")
PROGRAMS = ROOT / "test" / "programs"


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    """Three namespaces named after this process; removed whatever the test's outcome."""
    try:
        with three_hosts() as made:
            yield made
    except HostsUnavailableError as error:
        print(f"multi-host test skipped: {error}")
        pytest.skip(str(error))


def on_host(processes: ProcessGroup, hosts: Hosts, role: str, name: str, command: list[str]) -> ManagedProcess:
    return processes.start(name, hosts.command(role, command), **hosts.environment(role))


def test_a_telecommand_and_telemetry_cross_three_hosts_through_the_relay(
    processes: ProcessGroup, hosts: Hosts, tmp_path: Path
) -> None:
    assert "10.23.2.1" in ip("addr", "show", namespace=hosts.names["relay"])  # the relay host has both links
    unreachable = subprocess.run(hosts.command("ground", ["ping", "-c", "1", "-W", "1", "10.23.2.2"]),
                                 capture_output=True, text=True)  # fmt: skip
    assert unreachable.returncode != 0  # no IP path from ground to space: only the relay process
    key = tmp_path / "telecommand.key"
    write_key(key)
    lease = processes.lease
    relay = on_host(processes, hosts, "relay", "relay",
                    [str(executable("racoon_relay", "relay")), "--ros-args", "-p", "fixed_delay_s:=0.1"])  # fmt: skip
    relay.wait_for(lambda line: "relay up" in line, 30)
    probe_command = [PYTHON, str(PROGRAMS / "space_probe.py"), "--domain-id", str(lease.space)]
    probe = on_host(processes, hosts, "space", "space_probe", probe_command)
    script = [{"on": "time:6.0", "command": "start"}]
    operator = on_host(processes, hosts, "ground", "operator", [
        PYTHON, str(PROGRAMS / "operator.py"), "--domain-id", str(lease.ground), "--key-file", str(key),
        "--script", json.dumps(script), "--until", "time:9.0&telemetry:10&link:1", "--side", "ground",
        "--timeout", "60",
    ])  # fmt: skip
    assert operator.wait(90) == 0, operator.output[-3000:]
    assert [e for e in operator.events() if e["event"] == "done"][-1]["finished"], operator.output[-3000:]
    probe.wait_for_event("telecommand", 30)
    assert probe.stop() == 0, probe.output[-3000:]
    arrived = [e for e in probe.events() if e["event"] == "telecommand"]
    assert [e["command"] for e in arrived] == ["start"], probe.output[-2000:] + relay.output[-2000:]
    assert 0.1 <= arrived[0]["sim_time"] - arrived[0]["time_tag"] <= 0.3
    frames = [e for e in operator.events() if e["event"] == "telemetry"]
    assert len(frames) >= 10  # telemetry made it down to the ground host (the operator waited for 10)
    assert any(e["event"] == "link" and e["up"] for e in operator.events())
