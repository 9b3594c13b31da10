"""The whole lab in one command: ./racoon run and ./racoon lab, their summary, bag and .rrd, and their shutdown."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import pytest

from racoon_bringup.bag import read_messages
from racoon_bringup.runner import START_TO_APPROACH_S, MissionRunner
from racoon_bringup.scenario import load
from racoon_bringup.summary import at_least, at_most
from racoon_common.scheduling import fifo_permitted, lab_scheduling
from racoon_mcc.dashboard import read_recording
from racoon_mcc.verification import Verification
from racoon_testing import ManagedProcess, ProcessGroup, executable, ros_environment

pytestmark = pytest.mark.system

SUMMARY_KEYS = ("success", "scenario", "phases", "capture", "stabilisation", "min_distance_m", "min_sigma",
                "max_torque_ratio", "nmpc_solve_ms", "link", "real_time_factor", "bag", "rrd", "unplanned_contacts",
                "decline_reason", "deadline_misses", "command_latency_ms")  # fmt: skip


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie is gone


def test_the_main_job_captures_the_target_and_writes_summary_bag_and_rrd(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    run = tmp_path / "run"
    job = processes.racoon("run", "--out", str(run), "--set", "target.omega_deg_s=[0.5,2.0,1.0]")
    assert job.wait(300) == 0, job.output
    assert "RACOON lab — scenario capture: SUCCESS" in job.output
    summary = json.loads((run / "summary.json").read_text())
    assert all(key in summary for key in SUMMARY_KEYS), sorted(summary)
    assert summary["success"] and summary["final_state"] == "complete"
    assert [p["name"] for p in summary["phases"]][:4] == ["station_keeping", "robotic_operations.approach",
                                                          "robotic_operations.tracking.wait",
                                                          "robotic_operations.tracking.align"]  # fmt: skip
    # Time was held until the lab was ready: the start is at t ≈ 0, or, when DDS lost the first copy
    # (racoon_mcc.verification; a CI run's), one timeout later per copy sent again.
    (start,) = summary["telecommands"]
    assert summary["phases"][1]["start"] < 1.0 + Verification().timeout_s * (start["transmissions"] - 1)
    assert summary["capture"]["position_error_m"] < 0.005 and at_most(summary["capture"]["orientation_error_deg"], 1.0)
    assert summary["stabilisation"]["final_target_rate_deg_s"] < 0.05
    assert summary["link"]["mean_delay_s"] == pytest.approx(0.27)
    # The loop over DDS, from the bag (issue 19): every period from the OBDH's first recorded command on — t = 0's,
    # or t = 0.01 s's when the recorder joined the command topic after the first one (time held at 0 meanwhile; a CI
    # run's) — and each command's latency.
    misses, latency = summary["deadline_misses"], summary["command_latency_ms"]
    assert round(summary["simulated_s"] / 0.01) - 1 <= misses["periods"] <= round(summary["simulated_s"] / 0.01), misses
    assert 0 <= misses["count"] <= misses["periods"] and misses["fraction"] == misses["count"] / misses["periods"]
    assert 0.0 < latency["median"] <= latency["p99"]
    assert all(check["ok"] for check in summary["checks"]) and len(summary["checks"]) == 8
    assert summary["unplanned_contacts"] == 0 and summary["deepest_contact_m"] == 0.0  # contact physics on
    assert (start["command"], start["status"]) == ("start", 0)  # ACCEPTED
    assert (run / "phases.png").stat().st_size > 10_000
    # The bag decodes with mcap_ros2, both domains in it; the .rrd holds the mission's events.
    states = [m.phase for _, _, m in read_messages(Path(summary["bag"]), ["/space/obdh/mission_status"])]
    assert states[-1] == "complete"
    assert any(True for _ in read_messages(Path(summary["bag"]), ["/ground/mcc/telemetry"]))
    events = [r["TextLog:text"][0] for r in read_recording(summary["rrd"])["/events"]]
    assert any("→ complete" in text for text in events) and any("TC 1 sent: start" in text for text in events)
    pids = json.loads((run / "pids.json").read_text())
    assert not [name for name, pid in pids.items() if alive(pid)]
    # The in-process mission runner flies the same scenario to the same outcome (issue 18): its start sent so
    # that it executes on board in the lab's period (the lab's start waits for discovery), the capture within 0.1 s.
    # The lab's relay stamps a frame up to one period ahead (it extrapolates /clock), so a start sent at t = 0
    # can execute at 0.28 s, one period before the runner's link model allows (START_TO_APPROACH_S = 0.29 s).
    approach = summary["phases"][1]["start"]
    start = max(0.0, approach - START_TO_APPROACH_S)
    flown = MissionRunner(load("capture", ("target.omega_deg_s=[0.5,2.0,1.0]",)), start).run()
    period = 0.01
    assert abs(flown.summary["phases"][1]["start"] - approach) <= period + 1e-9, flown.summary["phases"][:2]
    assert flown.success and flown.summary["final_state"] == summary["final_state"], flown.failure
    assert flown.summary["capture"]["time_s"] == pytest.approx(summary["capture"]["time_s"], abs=0.1)


def test_the_default_capture_succeeds_paced_to_the_wall_clock_with_the_phases_of_lockstep(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    """Issue 19: a real-time lab — the default capture paced to the wall clock (its dynamics and OBDH on SCHED_FIFO
    where the machine permits it) succeeds as lockstep does: the same phases in the same order, every success check
    (the capture within its tolerances, the detumble, no contact, torques within their limits). Lockstep's phases
    are the in-process runner's for the lab's start (the runner and the lab agree: the test above)."""
    run = tmp_path / "run"
    job = processes.racoon("run", "--out", str(run), "--set", "pacing=realtime", "--set", "scheduling=fifo")
    assert job.wait(300) == 0, job.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and summary["final_state"] == "complete", summary["checks"]
    assert all(check["ok"] for check in summary["checks"]), summary["checks"]
    start = max(0.0, summary["phases"][1]["start"] - START_TO_APPROACH_S)
    lockstep = MissionRunner(load("capture"), start).run().summary
    assert [p["name"] for p in summary["phases"]] == [p["name"] for p in lockstep["phases"]]
    assert summary["deadline_misses"]["periods"] > 0 and summary["command_latency_ms"]["p99"] > 0.0  # both measured
    assert "dynamics up: realtime pacing" in (run / "logs" / "dynamics.log").read_text()
    scheduled = "scheduled: SCHED_FIFO" if fifo_permitted() else "not applied"
    assert all(scheduled in (run / "logs" / f"{name}.log").read_text() for name in ("dynamics", "obdh"))


def test_the_capture_mission_over_three_hosts(processes: ProcessGroup, tmp_path: Path) -> None:
    """Ground, relay and space as network namespaces (racoon_bringup.hosts): the relay's host is the
    only path between the segments, and the mission completes across it."""
    run = tmp_path / "run"
    lab = processes.racoon("lab", "capture", "--hosts", "netns", "--out", str(run), "--quiet")
    code = lab.wait(400)
    if code == 2 and "cannot create network namespaces" in lab.output:
        reason = lab.output.strip().splitlines()[-1]
        print(f"three-host lab test skipped: {reason}")
        pytest.skip(reason)
    assert code == 0, lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and summary["final_state"] == "complete", summary["checks"]
    hosts = summary["hosts"]
    assert hosts["dynamics"] == hosts["obdh"] and hosts["dynamics"].startswith("racoon-space-")
    assert hosts["relay"] == hosts["recorder"] and hosts["relay"].startswith("racoon-relay-")
    assert hosts["dashboard"].startswith("racoon-ground-")
    assert summary["capture"]["position_error_m"] < 0.005
    assert any(True for _ in read_messages(Path(summary["bag"]), ["/ground/mcc/telemetry"]))  # telemetry reached ground
    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert not [name for name in hosts.values() if name in left]  # the lab removed its hosts
    pids = json.loads((run / "pids.json").read_text())
    assert not [name for name, pid in pids.items() if alive(pid)]


def test_a_tele_operation_session_from_a_joy_script(processes: ProcessGroup, tmp_path: Path) -> None:
    lab = processes.racoon("lab", "teleop", "--out", str(tmp_path / "run"), "--quiet")
    assert lab.wait(300) == 0, lab.output
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["success"], summary["checks"]
    assert summary["teleop"]["tool_travel_m"] > 0.03 and summary["teleop"]["final_tool_speed_mps"] < 0.003
    assert any(a["command"] == "set_mode" and a["status"] == 0 for a in summary["telecommands"])


def test_the_eclipse_scenario_holds_in_the_shadow_and_still_captures(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    lab = processes.racoon("lab", "eclipse", "--out", str(run), "--quiet")
    assert lab.wait(300) == 0, lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and summary["final_state"] == "complete", summary["checks"]
    names = [p["name"] for p in summary["phases"]]
    hold = names.index("hold")
    assert names[hold - 1 : hold + 2] == ["robotic_operations.tracking.align", "hold",
                                          "robotic_operations.tracking.align"]  # fmt: skip
    # The hold begins when the AMM is aligning and the target unlit — at the shadow's onset (5.2 s), or at the
    # alignment's start if a late start telecommand (retransmitted) brought that into the shadow — and ends
    # within the dwell the lit target needs after the shadow (1 s) has passed.
    onset = max(5.2, summary["phases"][hold - 1]["start"])
    assert onset <= summary["phases"][hold]["start"] < onset + 0.1, (onset, summary["phases"][hold])
    assert 6.2 <= summary["phases"][hold]["end"] < 6.4, summary["phases"][hold]
    # The camera saw nothing in the shadow: no relative-navigation fix was recorded inside it.
    fixes = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
             for _, _, m in read_messages(run / "bag", ["/space/sensors/target_relative_pose"])]  # fmt: skip
    assert fixes and not [t for t in fixes if 5.2 <= t < 6.2]


@pytest.mark.parametrize(("scenario", "constraint"), [("unfold", None), ("ring", "collision"),
                                                     ("line", "singularity")])  # fmt: skip
def test_the_thesis_manoeuvres_as_lab_scenarios(processes: ProcessGroup, tmp_path: Path, scenario: str,
                                                constraint: str | None) -> None:  # fmt: skip
    """Thesis §5.5.2–5.5.3 flown by the lab: telecommands through the relay, the AMM's manoeuvre state,
    the NMPC's dampers holding the keep-out distance (ring) and the singular value (line)."""
    run = tmp_path / "run"
    lab = processes.racoon("lab", scenario, "--out", str(run), "--quiet")
    assert lab.wait(300) == 0, lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"], summary["checks"]
    expected = ["unfold"] if scenario == "unfold" else ["unfold", scenario]
    assert [m["path"] for m in summary["manoeuvres"] if m["done"]] == expected
    assert summary["final_state"] == "station_keeping" and at_most(summary["max_torque_ratio"], 1.0)
    if scenario == "ring":
        assert at_least(summary["planner_min_distance_m"], 0.02)  # d_uf (to NUMERICAL_TOLERANCE, 1e-6)
    if scenario == "line":
        # It reached the influence zone; the dampers held σ_uf (to NUMERICAL_TOLERANCE, 1e-6).
        assert at_least(summary["min_sigma"], 0.02) and summary["min_sigma"] < 0.05
    if constraint is not None:  # the passive constraints did the work, not a slack reference
        active = 0
        for _, _, status in read_messages(Path(summary["bag"]), ["/space/obdh/controller_status"]):
            classes = dict(zip(status.constraint_classes, status.constraint_active, strict=True))
            active += int(classes.get(constraint, 0) > 0)
        assert active > 20, f"{constraint} dampers active in {active} periods"


def test_fifo_scheduling_puts_the_dynamics_and_the_obdh_on_sched_fifo_each_on_its_own_core(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    """``scheduling: fifo`` (issue 19, item 7): the two processes of the period say, once spinning, what they were
    scheduled as (SCHED_FIFO where the machine permits it: root or CAP_SYS_NICE); the others are not touched;
    the manoeuvre still flies."""
    run = tmp_path / "run"
    lab = processes.racoon("lab", "unfold", "--out", str(run), "--quiet", "--set", "scheduling=fifo")
    assert lab.wait(300) == 0, lab.output
    assert json.loads((run / "summary.json").read_text())["success"]
    assigned, permitted = lab_scheduling("fifo", tuple(sorted(os.sched_getaffinity(0)))), fifo_permitted()
    for name, scheduling in assigned.items():
        log = (run / "logs" / f"{name}.log").read_text()
        if permitted:
            where = f" on CPU {scheduling.cpus[0]}" if scheduling.cpus else ""
            assert f"scheduled: SCHED_FIFO at priority {scheduling.priority}{where}" in log, log
        else:
            assert "scheduled: RACOON_SCHEDULING=" in log and "not applied" in log, log
    assert "scheduled:" not in (run / "logs" / "relay.log").read_text()


def test_unknown_keys_and_scenarios_are_refused(processes: ProcessGroup, tmp_path: Path) -> None:
    for arguments, message in ((["--set", "target.spin_deg_s=[1,2,3]"], "the target has position"),
                               (["--set", "obdh.capture_angle=1"], "obdh has no parameter 'capture_angle'"),
                               (["--set", "pacing"], "expected key=value")):  # fmt: skip
        lab = processes.racoon("lab", "capture", *arguments, "--out", str(tmp_path / "never"))
        assert lab.wait(60) == 2 and message in lab.output, lab.output
    lab = processes.racoon("lab", "no_such_scenario")
    assert lab.wait(60) == 2 and "available: capture, eclipse, line, ring, teleop, unfold" in lab.output
    assert not (tmp_path / "never").exists()


def wait_for_run(lab: ManagedProcess, run: Path, text: str, timeout_s: float = 120.0) -> dict:
    lab.wait_for(lambda line: text in line, timeout_s)
    return json.loads((run / "pids.json").read_text())


def test_sigint_stops_the_lab_and_leaves_no_process_behind(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    lab = processes.racoon("lab", "capture", "--out", str(run))
    pids = wait_for_run(lab, run, "simulated time released")
    lab.wait_for_simulated_time(1.0)  # the mission under way, by its own clock
    os.killpg(lab.popen.pid, signal.SIGINT)
    assert lab.wait(60) == 130, lab.output
    assert not [name for name, pid in pids.items() if alive(pid)], pids
    summary = json.loads((run / "summary.json").read_text())
    assert summary["interrupted"] == "stopped by SIGINT" and not summary["success"]
    assert any(True for _ in read_messages(run / "bag", ["/space/clock"]))  # the recorder closed its bag


def test_a_script_telecommand_the_link_never_delivers_ends_the_run_with_the_reason(
    processes: ProcessGroup, tmp_path: Path
) -> None:
    run = tmp_path / "run"
    lost = ("relay.uplink.loss.model=independent", "relay.uplink.loss.probability=1.0", "relay.uplink.max_attempts=1")
    lab = processes.racoon("lab", "capture", "--out", str(run), *(a for s in lost for a in ("--set", s)))
    assert lab.wait(120) == 1, lab.output
    summary = json.loads((run / "summary.json").read_text())
    (start,) = summary["telecommands"]
    assert start["command"] == "start" and start["status"] == 7 and start["transmissions"] == 5  # NACK_LINK
    assert summary["failure"].startswith("a script telecommand failed: telecommand 1 'start': NACK_LINK (relay)")
    assert summary["simulated_s"] < 10.0  # ended at the last nack, not at the scenario's 60 s
    assert "sent again (5 of 5)" in lab.output


LOST_ANSWER_RELEASE = "simulated time released at t=0 (the answer to an earlier call was lost)"


def test_the_space_agent_calls_the_release_again_when_its_answer_is_lost(processes: ProcessGroup) -> None:
    service = processes.program("forgetful_start_service", "--domain-id", str(processes.lease.space))
    service.wait_for_event("up", 30)
    agent = subprocess.Popen([str(executable("racoon_bringup", "space_agent")), "--expect", "[]"], text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                             env=ros_environment(processes.lease))  # fmt: skip
    try:
        assert agent.stdin is not None and agent.stdout is not None
        assert json.loads(agent.stdout.readline())["event"] == "up"
        agent.stdin.write("release\n")
        agent.stdin.flush()
        replies = (json.loads(line) for line in agent.stdout if '"event": "matched"' not in line)
        assert next(replies) == {"event": "released", "message": LOST_ANSWER_RELEASE}
    finally:
        agent.stdin.close()
        agent.wait(10)
    assert [e["number"] for e in service.events() if e["event"] == "call"] == [1, 2]


def test_a_dead_obdh_ends_the_run_as_a_failure_and_the_dynamics_goes_safe(processes: ProcessGroup,
                                                                         tmp_path: Path) -> None:  # fmt: skip
    run = tmp_path / "run"
    lab = processes.racoon("lab", "capture", "--out", str(run))
    pids = wait_for_run(lab, run, "simulated time released")
    lab.wait_for_simulated_time(2.0)
    os.kill(pids["obdh"], signal.SIGKILL)
    assert lab.wait(60) == 1, lab.output
    assert "obdh exited with code -9" in lab.output
    summary = json.loads((run / "summary.json").read_text())
    assert summary["failure"] == "obdh died (exit code -9)" and not summary["success"]
    # In lockstep the dynamics' timeout then its watchdog decide: the safe command, logged.
    assert "safe command" in (run / "logs" / "dynamics.log").read_text()
    assert not [name for name, pid in pids.items() if alive(pid)], pids
