"""Replay: a recorded run drives the dashboard again, pauses and resumes, and loops."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from racoon_mcc.dashboard import read_recording
from racoon_testing import ProcessGroup, dashboard_frames_recorded, executable

pytestmark = pytest.mark.system


def test_a_replayed_bag_drives_the_dashboard_pauses_and_loops(processes: ProcessGroup, tmp_path: Path) -> None:
    run = tmp_path / "run"
    lab = processes.racoon("lab", "capture", "--out", str(run), "--quiet", "--set", "until=time:6",
                           "--set", "success={}", "--set", "dashboard=false")  # fmt: skip
    assert lab.wait(200) == 0, lab.output
    rrd = tmp_path / "replayed.rrd"
    dashboard = processes.start("dashboard", [str(executable("racoon_mcc", "dashboard")), "--ros-args",
                                              "-p", "viewer:=none", "-p", f"rrd_path:={rrd}"])  # fmt: skip
    dashboard.wait_for(lambda line: "dashboard up" in line, 30)
    replay = processes.racoon("replay", str(run / "bag"), "--rate", "3", "--loop", "--delay", "3")
    replay.wait_for(lambda line: "replay up" in line, 30)
    replay.popen.send_signal(signal.SIGUSR1)
    replay.wait_for(lambda line: "paused" in line, 10)
    replay.popen.send_signal(signal.SIGUSR1)
    replay.wait_for(lambda line: "resumed" in line, 10)
    replay.wait_for(lambda line: "end of the bag (pass 2)" in line, 60)
    assert replay.stop(15) == 0, replay.output
    assert dashboard.stop(15) == 0, dashboard.output
    recording = read_recording(rrd)
    tool = [r["sim"] for r in recording["/world/tool"] if r["sim"] is not None]
    # Every frame the dashboard received is drawn (its own count), the bag's ~6 s of them, and some twice:
    # both passes reached it (best effort at 3×: which frames of a pass arrive is DDS's choice, not ours).
    assert len(tool) == dashboard_frames_recorded(dashboard)
    assert max(tool) > 5.0 and len(set(tool)) < len(tool)
    approach = [t for t, text in ((r["sim"], r["TextLog:text"][0]) for r in recording["/events"])
                if "→ robotic_operations.approach" in text]  # fmt: skip
    assert len(approach) == 2 and approach[0] == pytest.approx(approach[1])  # the same transition, each pass


def test_replay_refuses_what_is_not_a_bag(processes: ProcessGroup, tmp_path: Path) -> None:
    replay = processes.racoon("replay", str(tmp_path))
    assert replay.wait(60) == 2 and "no .mcap file" in replay.output
