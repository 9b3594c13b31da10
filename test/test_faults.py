"""Fault injection across the lab (issue 10): real processes under ./racoon lab, in lockstep.

Each fault gets its safe reaction asserted, and where the recorder ran, that the bag still holds
the run up to the fault.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest

from racoon_bringup.bag import read_messages
from racoon_common.telecommand_auth import write_key
from racoon_mcc.dashboard import read_recording
from racoon_testing import CONFIG, ManagedProcess, ProcessGroup, executable, start_space_segment

pytestmark = pytest.mark.system


def lab_run(processes: ProcessGroup, run: Path, *overrides: str) -> tuple[ManagedProcess, dict[str, int]]:
    lab = processes.racoon("lab", "capture", "--out", str(run), *overrides)
    lab.wait_for(lambda line: "simulated time released" in line, 120)
    return lab, json.loads((run / "pids.json").read_text())


def test_a_dead_dynamics_stops_the_obdh_commanding_and_it_says_so(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    lab, pids = lab_run(processes, run)
    time.sleep(5.0)  # into the mission (it completes about 15 s after the release)
    os.kill(pids["dynamics"], signal.SIGKILL)
    assert lab.wait(60) == 1, lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["failure"] == "dynamics died (exit code -9)"
    obdh_log = (run / "logs" / "obdh.log").read_text()
    assert "no sensor data for" in obdh_log and "no joint command is sent" in obdh_log
    # The bag holds the run up to the kill: the servicer's state without a gap, to its last period.
    ticks = sorted({round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) * 100)
                    for _, _, m in read_messages(run / "bag", ["/space/servicer/state"])})  # fmt: skip
    assert ticks[-1] > 300 and ticks == list(range(ticks[0], ticks[-1] + 1))


def test_the_dashboard_killed_and_restarted_goes_unnoticed_by_the_mission(processes: ProcessGroup,
                                                                         tmp_path: Path) -> None:  # fmt: skip
    run = tmp_path / "run"
    lab, pids = lab_run(processes, run)
    time.sleep(2.0)
    os.kill(pids["dashboard"], signal.SIGKILL)
    rrd = tmp_path / "restarted.rrd"
    again = processes.start("dashboard", [str(executable("racoon_mcc", "dashboard")), "--ros-args",
                                          "-p", "viewer:=none", "-p", f"rrd_path:={rrd}"])  # fmt: skip
    again.wait_for(lambda line: "dashboard up" in line, 30)
    assert lab.wait(300) == 0, lab.output  # the mission completes: a dead dashboard is reported, not fatal
    assert "dashboard exited with code -9" in lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and summary["final_state"] == "complete"
    assert again.stop(15) == 0, again.output
    events = [r["TextLog:text"][0] for r in read_recording(rrd)["/events"]]
    assert any("→ complete" in text for text in events)  # the new one picked the run up where it was


def test_a_relay_outage_holds_the_obdh_and_the_ground_sees_the_link_go(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    outage = 'relay.outages="6:36"'  # quoted: YAML 1.1 reads 6:36 as 396 (base 60)
    lab = processes.racoon("lab", "capture", "--out", str(run), "--quiet", "--set", outage,
                           "--set", "until=time:40", "--set", "success={}")  # fmt: skip
    assert lab.wait(300) == 0, lab.output
    summary = json.loads((run / "summary.json").read_text())
    phases = summary["phases"]
    hold = next(p for p in phases if p["name"] == "hold")
    assert 11.0 - 0.1 < hold["start"] < 11.5 and "link lost" in hold["reason"]  # down at 6 s, held 5 s later
    after = phases[phases.index(hold) + 1]
    assert after["reason"].startswith("guards clear"), phases
    assert 35.9 <= after["start"] < 37.5  # the link back at 36 s (to a control period): the OBDH resumes
    link = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.up)
            for _, _, m in read_messages(run / "bag", ["/ground/link/status"])]  # fmt: skip
    down = next(t for t, up in link if not up)
    assert 6.0 <= down <= 7.0  # the ground knows within 1 s


def test_a_killed_obdh_leaves_the_dynamics_safe_and_a_restarted_one_holds(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    key = tmp_path / "telecommand.key"
    write_key(key)
    obdh = start_space_segment(processes, key)
    operator = processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key),
        "--script", '[{"on": "start", "command": "start"}]', "--until", "time:2.0", "--timeout", "60",
    )  # fmt: skip
    assert operator.wait(90) == 0, operator.output  # 2 s into the unfolding: past fresh_start_max_s (1 s)
    obdh.popen.send_signal(signal.SIGKILL)
    obdh.wait(10)
    dynamics = next(p for p in processes.processes if p.name == "dynamics")
    # Lockstep: the dynamics waits out its timeout, holds the last command for its deadline, then goes safe.
    dynamics.wait_for(lambda line: "safe command" in line, 30)
    again = processes.start("obdh_restarted", [
        str(executable("racoon_obdh", "obdh")), "--ros-args", "--params-file", str(CONFIG / "obdh.yaml"),
        "-p", f"key_file:={key}",
    ])  # fmt: skip
    again.wait_for(lambda line: "obdh up" in line, 60)
    watcher = processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key), "--script", "[]",
        "--until", "state:safe_hold", "--linger", "2.0", "--timeout", "60",
    )  # fmt: skip
    assert watcher.wait(90) == 0, watcher.output + again.output
    statuses = [e for e in watcher.events() if e["event"] == "status"]
    assert statuses[-1]["phase"] == "safe_hold" and "started at t=" in statuses[-1]["reason"], (statuses, again.output)
    assert "mid-run" in statuses[-1]["reason"]
    # Telecommands are volatile: the start that the first OBDH executed is not delivered to the second.
    assert "accepted" not in again.output and not [e for e in watcher.events() if e["event"] == "ack"]
