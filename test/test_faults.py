"""Fault injection across the lab (issue 10): real processes under ./racoon lab, in lockstep.

Each fault gets its safe reaction asserted, and where the recorder ran, that the bag still holds
the run up to the fault.
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from racoon_bringup.bag import read_messages
from racoon_common.telecommand_auth import write_key
from racoon_mcc.dashboard import read_recording
from racoon_msgs.msg import ServicerState
from racoon_testing import CONFIG, ManagedProcess, ProcessGroup, executable, start_space_segment

pytestmark = pytest.mark.system


def lab_run(processes: ProcessGroup, run: Path, *overrides: str) -> tuple[ManagedProcess, dict[str, int]]:
    lab = processes.racoon("lab", "capture", "--out", str(run), *overrides)
    lab.wait_for(lambda line: "simulated time released" in line, 120)
    return lab, json.loads((run / "pids.json").read_text())


def ticks(bag: Path, topic: str) -> list[int]:
    """The control periods (stamp / 10 ms) of a topic's messages in the bag, sorted, each once."""
    return sorted({round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) * 100)
                   for _, _, m in read_messages(bag, [topic])})  # fmt: skip


def assert_unbroken(periods: list[int], until: int) -> None:
    """Every control period from the first up to ``until`` is there: nothing before the fault was lost."""
    assert periods and periods[-1] >= until, (periods[-1:], until)
    wanted = list(range(periods[0], until + 1))
    assert [t for t in periods if t <= until] == wanted, sorted(set(wanted) - set(periods))[:10]


def test_a_dead_dynamics_stops_the_obdh_commanding_and_it_says_so(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    lab, pids = lab_run(processes, run)
    # Into the mission (it completes about 15 s after the release), by simulated time: a slow
    # machine's lockstep may be far behind the wall clock.
    lab.wait_for_simulated_time(3.5)
    os.kill(pids["dynamics"], signal.SIGKILL)
    assert lab.wait(60) == 1, lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["failure"] == "dynamics died (exit code -9)"
    obdh_log = (run / "logs" / "obdh.log").read_text()
    assert "no sensor data for" in obdh_log and "no joint command is sent" in obdh_log
    # The bag holds the run up to the kill: the servicer's state without a gap, to its last period.
    states = ticks(run / "bag", "/space/servicer/state")
    assert states[-1] > 300
    assert_unbroken(states, states[-1])


def test_the_obdh_killed_mid_track_leaves_the_dynamics_safe_within_two_periods(processes: ProcessGroup,
                                                                               tmp_path: Path) -> None:  # fmt: skip
    run = tmp_path / "run"
    lab, pids = lab_run(processes, run)
    lab.wait_for(lambda line: "robotic_operations.tracking" in line, 90)  # the progress line: aligning or closing in
    os.kill(pids["obdh"], signal.SIGKILL)
    assert lab.wait(60) == 1, lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["failure"] == "obdh died (exit code -9)"
    assert any(p["name"].startswith("robotic_operations.tracking") for p in summary["phases"])
    commands = ticks(run / "bag", "/space/servicer/joint_command")
    last_command = commands[-1]
    assert_unbroken(commands, last_command)  # every command the OBDH sent before it died is in the bag
    states = {round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) * 100): m
              for _, _, m in read_messages(run / "bag", ["/space/servicer/state"])}  # fmt: skip
    assert_unbroken(sorted(states), last_command)
    deadline = ServicerState.COMMAND_SAFE_DEADLINE
    safe = min(t for t, m in states.items() if t > last_command and m.command_state == deadline)
    # The last command the dynamics received (at period k) drives k → k+1; it holds it through k+1 and k+2 (its
    # 2-period deadline) and applies the safe command from k+3, whose state (stamped with the period's end, k+4)
    # says how old the command was: 30 ms, the first period past the deadline. Which command that was is the
    # dynamics' to say: lockstep waits for a period's command only lockstep_timeout_s (0.5 s of wall time), so the
    # OBDH's very last one, starved at the kill, may have come after its period (two CI runs: it came, or not).
    assert states[safe].command_reason == "no joint command for 30 ms (deadline 20 ms)", states[safe].command_reason
    received = safe - 4
    assert received in (last_command - 1, last_command), (last_command, safe)  # at most the very last one was late
    assert all(states[t].command_state == ServicerState.COMMAND_NOMINAL for t in range(received + 1, safe))


def test_the_dashboard_killed_and_restarted_goes_unnoticed_by_the_mission(processes: ProcessGroup,
                                                                         tmp_path: Path) -> None:  # fmt: skip
    run = tmp_path / "run"
    lab, pids = lab_run(processes, run)
    lab.wait_for_simulated_time(1.0)  # mid-mission, by its own clock
    os.kill(pids["dashboard"], signal.SIGKILL)
    rrd = tmp_path / "restarted.rrd"
    again = processes.start("dashboard", [str(executable("racoon_mcc", "dashboard")), "--ros-args",
                                          "-p", "viewer:=none", "-p", f"rrd_path:={rrd}"])  # fmt: skip
    again.wait_for(lambda line: "dashboard up" in line, 30)
    assert lab.wait(300) == 0, lab.output  # the mission completes: a dead dashboard is reported, not fatal
    assert "dashboard exited with code -9" in lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and summary["final_state"] == "complete"
    states = ticks(run / "bag", "/space/servicer/state")
    assert_unbroken(states, states[-1])  # the dashboard's death cost the recording nothing
    assert again.stop(15) == 0, again.output
    events = [r["TextLog:text"][0] for r in read_recording(rrd)["/events"]]
    assert any("→ complete" in text for text in events)  # the new one picked the run up where it was


def test_a_relay_outage_holds_the_obdh_and_the_ground_sees_the_link_go(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    outage = 'relay.outages="3:33"'  # quoted: YAML 1.1 reads 3:33 as 213 (base 60)
    # Half the default tumble: the default's left panel comes within ~20 mm of the servicer's bus 45 s into the run,
    # and the OBDH's look-out, on watch through the hold, would rightly fly the base away (issue 18's evasion) 15 s
    # before; this test is about the link.
    lab = processes.racoon("lab", "capture", "--out", str(run), "--quiet", "--set", outage,
                           "--set", "target.omega_deg_s=[0.25,1.0,0.5]",
                           "--set", "until=time:40", "--set", "success={}")  # fmt: skip
    assert lab.wait(300) == 0, lab.output
    summary = json.loads((run / "summary.json").read_text())
    phases = summary["phases"]
    hold = next(p for p in phases if p["name"] == "hold")
    assert 8.0 - 0.1 < hold["start"] < 8.5 and "link lost" in hold["reason"]  # down at 3 s, held 5 s later
    after = phases[phases.index(hold) + 1]
    assert after["reason"].startswith("guards clear"), phases
    assert 32.9 <= after["start"] < 34.5  # the link back at 33 s (to a control period): the OBDH resumes
    link = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.up)
            for _, _, m in read_messages(run / "bag", ["/ground/link/status"])]  # fmt: skip
    down = next(t for t, up in link if not up)
    assert 3.0 <= down <= 4.0  # the ground knows within 1 s
    states = ticks(run / "bag", "/space/servicer/state")
    assert_unbroken(states, states[-1])  # the space side went on recording through the outage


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
