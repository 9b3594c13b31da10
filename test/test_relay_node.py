"""The `relay` node as a real process between the ground and the space domain: delay, order, the only path, outages.

The space end is test/programs/space_probe.py (a real-time /clock, telemetry at 10 Hz, and a log of
the telecommands that arrive); the ground end is test/programs/operator.py on the ground domain.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from racoon_common.telecommand_auth import load_key, sign, write_key
from racoon_relay.geometry import GeometryConfig, LinkGeometry
from racoon_testing import (
    ROOT,
    ManagedProcess,
    ProcessGroup,
    executable,
    start_relay,
    start_space_segment,
    wait_for_uplink,
    wait_until,
)

pytestmark = pytest.mark.system

RELAY = executable("racoon_relay", "relay")
TICK = 0.01  # the probe's clock period: the relay's time resolution


def ground_operator(processes: ProcessGroup, key: Path, script: list[dict], until: str, side: str = "ground",
                    name: str = "operator") -> ManagedProcess:  # fmt: skip
    return processes.start(name, [
        str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "test" / "programs" / "operator.py"),
        "--domain-id", str(processes.lease.ground), "--key-file", str(key), "--script", json.dumps(script),
        "--until", until, "--side", side, "--timeout", "60",
    ])  # fmt: skip


def events(process: ManagedProcess, kind: str) -> list[dict]:
    return [e for e in process.events() if e["event"] == kind]


def finished(operator: ManagedProcess) -> bool:
    """The operator program ended because its ``--until`` held, not at its timeout."""
    assert operator.wait(90) == 0, operator.output[-3000:]
    return bool(events(operator, "done")[-1]["finished"])


@pytest.fixture
def key(tmp_path: Path) -> Path:
    path = tmp_path / "telecommand.key"
    write_key(path)
    return path


def test_telecommands_arrive_after_the_delay_in_order_unaltered_and_telemetry_comes_down(
    processes: ProcessGroup, key: Path
) -> None:
    start_relay(processes, "fixed_delay_s:=0.25", "uplink.jitter_s:=0.02")
    probe = processes.program("space_probe", "--domain-id", str(processes.lease.space))
    script = [{"on": f"time:{1.0 + 0.1 * k:.1f}", "command": "start", "arguments": [f"n={k}"]} for k in range(10)]
    # Until 5 s of on-board time, 10 telemetry frames and a link report came down: events, not a wall duration.
    operator = ground_operator(processes, key, script, until="time:5.0&telemetry:10&link:1")
    assert finished(operator)
    wait_until(lambda: len(events(probe, "telecommand")) >= 10, 30, "the 10 telecommands at the space end")
    assert probe.stop() == 0
    arrived = events(probe, "telecommand")
    assert [e["sequence"] for e in arrived] == list(range(1, 11))  # all, in order
    delays = [e["sim_time"] - e["time_tag"] for e in arrived]
    # 0.25 s ± 0.02 jitter, + ~20 ms to send ~160 bytes at 64 kbit/s, + the clock's tick at each end.
    # Never early. Late by what the loaded 2-core machine adds: the probe's clock is the wall clock,
    # and the operator tags each command with the /clock it last saw through the relay, which lags
    # when its own loop falls behind (seen here up to 50 ms in a full test run).
    assert min(delays) >= 0.25 - 0.02 - TICK, delays
    assert 0.25 - 0.02 <= float(np.median(delays)) <= 0.25 + 0.02 + 0.03 + 2 * TICK + 0.05, delays
    assert max(delays) <= 0.25 + 0.02 + 0.03 + 0.15, delays
    for e in arrived:
        tag = sign(load_key(key), e["sequence"], round(e["time_tag"] * 1e9), e["command"], e["arguments"])
        assert bytes(e["tag"]) == tag  # the relay forwarded exactly what was signed
    frames = events(operator, "telemetry")
    assert len(frames) >= 10
    latency = [f["sim_time"] - f["stamp"] for f in frames]
    # The operator's /clock reader can match a moment after its telemetry reader (a CI run: 3 s); until
    # then its clock stands still, and the first frames seem to arrive before they were sent. Its first
    # clock samples can also come late (a CI run: a frame 0.10 s after it was sent, the next ones at
    # 0.28 s). So: from the first frame on time, at most 5 frames in, every one on time.
    settled = next((i for i, gap in enumerate(latency) if gap >= 0.25 - TICK), len(latency))
    assert settled <= 5, latency
    latency = latency[settled:]
    assert min(latency) >= 0.25 - TICK and float(np.median(latency)) <= 0.25 + 0.02 + 3 * TICK, latency
    links = events(operator, "link")
    assert links and links[0]["up"] and links[0]["delay"] == pytest.approx(0.25)


def test_nothing_crosses_but_the_mapped_topics(processes: ProcessGroup, key: Path) -> None:
    start_relay(processes, "fixed_delay_s:=0.1")
    probe = processes.program("space_probe", "--domain-id", str(processes.lease.space))
    # A ground publisher on the space side's own topic name: the relay does not map it, DDS domains keep it out.
    intruder = ground_operator(processes, key, [{"on": "time:1.0", "command": "abort"}], until="time:2.5",
                               side="space", name="intruder")  # fmt: skip
    control = ground_operator(processes, key, [{"on": "time:1.5", "command": "start"}], until="time:2.5")
    assert finished(intruder) and finished(control)
    probe.wait_for_event("telecommand", 30)  # the relayed start, 0.1 s after it was sent
    assert probe.stop() == 0
    assert events(intruder, "sent")  # it did publish
    assert [e["command"] for e in events(probe, "telecommand")] == ["start"]  # only the relayed one


def test_an_outage_queues_telecommands_and_the_ground_sees_link_lost_within_a_second(
    processes: ProcessGroup, key: Path
) -> None:
    # The outage starts at 6 s: the operator's telemetry reader must have matched before it (a loaded
    # CI run's first frame came too late to see the deadline fire, with an outage at 3 s).
    start_relay(processes, "fixed_delay_s:=0.25", "outages:=6.0:8.0")
    probe = processes.program("space_probe", "--domain-id", str(processes.lease.space))
    # Until a frame sent after the outage came down (and 10 s of on-board time).
    operator = ground_operator(processes, key, [{"on": "time:6.5", "command": "start"}], until="time:10.0&frame:8.5")
    assert finished(operator)
    probe.wait_for_event("telecommand", 30)
    assert probe.stop() == 0
    (arrived,) = events(probe, "telecommand")  # queued through the outage, then delivered
    assert 8.25 <= arrived["sim_time"] <= 8.25 + 0.03 + 2 * TICK
    frames = events(operator, "telemetry")
    # DDS starts a deadline at the match, so a slow start may miss one before the first frame: count from there.
    assert frames and frames[0]["stamp"] < 6.0, frames[:1]  # telemetry came down before the outage
    lost = [e for e in events(operator, "telemetry_deadline_missed") if e["sim_time"] > frames[0]["sim_time"]]
    assert lost, operator.output[-2000:]
    # The outage reaches the ground with the last frame sent before it (t ≈ 6.0 + 0.25 s); the
    # telemetry deadline (1 s) then fires. The probe's clock runs at wall speed, so sim ≈ wall here.
    assert 6.25 <= lost[0]["sim_time"] <= 6.25 + 1.0 + 0.3
    assert not [f for f in frames if 6.0 < f["stamp"] < 8.0]  # telemetry of the outage is gone
    assert any(f["stamp"] > 8.0 for f in frames)  # and the link recovered by itself
    ups = [(e["up"], e["sim_time"]) for e in events(operator, "link")]
    down = next(t for up, t in ups if not up)
    back = next(t for up, t in ups if up and t > down)
    assert down == pytest.approx(6.0, abs=0.05) and back == pytest.approx(8.0, abs=0.05)


def test_bad_relay_configuration_stops_it_with_a_clear_error(processes: ProcessGroup) -> None:
    for parameter, message in (
        ("mode:=laser", "link mode must be fixed or geometry"),
        ("outages:=5:2", "an outage must end after it starts"),
        ("uplink.bandwidth:=1.0", "unknown relay parameters ['uplink.bandwidth']"),
        ("topic_map_file:=/nonexistent.yaml", "cannot read the topic map"),
    ):
        relay = processes.start("relay", [str(RELAY), "--ros-args", "-p", parameter])
        assert relay.wait(30) == 2, relay.output
        assert message in relay.output


def test_end_to_end_only_valid_telecommands_reach_the_obdh_through_the_relay(
    processes: ProcessGroup, key: Path
) -> None:
    """Forged, altered, replayed, expired, malformed and fuzzed telecommands from the ground: all refused."""
    relay = start_relay(
        processes, "fixed_delay_s:=0.25", "uplink.loss.model:=independent", "uplink.loss.probability:=0.1"
    )
    # Max age 10 s: the fuzzed frames queue ahead on the 64 kbit/s uplink (and are resent when lost).
    obdh = start_space_segment(processes, key, ("telecommand_max_age_s:=10.0",))
    wait_for_uplink(relay)
    script = [
        {"on": "start", "command": "start", "tamper": "forged"},
        {"on": "after:0.3", "command": "set_mode", "arguments": ["mode=manual"], "tamper": "altered"},
        {"on": "after:0.3", "command": "start", "tamper": "malformed"},
        {"on": "after:0.3", "command": "launch_missiles"},
        {"on": "time:12.0", "command": "abort", "tamper": "expired"},
        {"on": "after:0.3", "command": "start"},  # the one valid command
        {"on": "after:0.3", "command": "start", "tamper": "replay"},
    ]
    operator = processes.start("operator", [
        str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "test" / "programs" / "operator.py"),
        "--domain-id", str(processes.lease.ground), "--key-file", str(key), "--script", json.dumps(script),
        "--until", "ack:37", "--linger", "1.0", "--side", "ground", "--fuzz", "30", "--timeout", "150",
    ])  # fmt: skip
    done = operator.wait_for_event("done", 180)
    assert done["finished"], operator.output[-3000:] + obdh.output[-3000:]
    acks: dict[int, dict] = {}
    for ack in events(operator, "ack"):
        acks.setdefault(ack["sequence"], ack)  # the replay's second answer has the same sequence
    sent = events(operator, "sent")
    assert len(sent) == 37 and set(acks) == {e["sequence"] for e in sent}  # every telecommand answered
    valid = next(e["sequence"] for e in sent if e["tamper"] is None and e["command"] == "start")
    refused = {n: a for n, a in acks.items() if n != valid}
    assert all(a["status"] != 0 and a["reason"] for a in refused.values()), refused
    assert acks[valid]["status"] == 0 and acks[valid]["origin"] == "obdh"
    replays = [a for a in events(operator, "ack") if a["sequence"] == valid]
    assert [a["status"] for a in replays] == [0, 3]  # accepted once, then NACK_REPLAY
    statuses = [e for e in events(operator, "status") if e["count"] > 0]
    assert [e["sub_state"] for e in statuses] == ["approach"]  # only the valid start acted
    assert "refused" in obdh.output and "authentication tag does not verify" in obdh.output


def test_geometry_mode_reports_the_orbit_s_delay_and_next_window(processes: ProcessGroup, key: Path) -> None:
    start_relay(processes, "mode:=geometry", "geometry.leo_phase_deg:=40.0")
    probe = processes.program("space_probe", "--domain-id", str(processes.lease.space))
    operator = ground_operator(processes, key, [{"on": "time:1.0", "command": "start"}], until="time:5.0&link:1")
    assert finished(operator)
    probe.wait_for_event("telecommand", 30)
    assert probe.stop() == 0
    geometry = LinkGeometry(GeometryConfig(leo_phase_deg=40.0))
    reports = events(operator, "link")
    assert reports
    for report in reports:
        t = report["sim_time"]
        assert report["delay"] == pytest.approx(geometry.one_way_delay(t), abs=1e-6)
        assert report["up"] == geometry.up(t)
        assert report["next_change"] == pytest.approx(geometry.next_change(t), abs=0.01)
    (arrived,) = events(probe, "telecommand")
    assert arrived["sim_time"] - arrived["time_tag"] == pytest.approx(geometry.one_way_delay(1.0), abs=0.03 + 2 * TICK)
