"""The Rerun dashboard records a whole mission through the relay: its .rrd, read back with rerun's own
reader, holds the scene, the HUD's plots and the event log at the right simulated times."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from racoon_common.telecommand_auth import write_key
from racoon_dynamics.models import load_servicer, load_visuals
from racoon_mcc.dashboard import read_recording, recording_files
from racoon_mcc.web_check import find_browser, free_port
from racoon_testing import (
    ProcessGroup,
    dashboard_frames_recorded,
    executable,
    start_relay,
    start_space_segment,
    wait_for_uplink,
)

pytestmark = pytest.mark.system


def test_the_rrd_of_a_mission_holds_the_scene_the_plots_and_the_events(processes: ProcessGroup, tmp_path: Path) -> None:
    key = tmp_path / "telecommand.key"
    write_key(key)
    rrd = tmp_path / "mission.rrd"
    # Everything on the ground first, and the operator before the OBDH: the mission starts as soon as the OBDH
    # listens, near t = 0. (Started after ~3 s, the capture point tumbles out of joint 1's range before the
    # grasp: an open finding of issue 6.) The OBDH's transitions, seen on the space domain, are the truth.
    # The start at t = 0.5 s, not at once: an operator started before the OBDH had its start executed in
    # the OBDH's first period, and the ack, published before the relay had matched the OBDH's brand-new
    # ack writer, never reached the ground (a CI run).
    relay = start_relay(processes)
    dashboard = processes.start("dashboard", [
        str(executable("racoon_mcc", "dashboard")), "--ros-args", "-p", "viewer:=none", "-p", f"rrd_path:={rrd}",
        "-p", "rrd_segment_s:=6.0",  # an ~18-s mission in 6-s files: their memory is freed (dashboard_node.py)
    ])  # fmt: skip
    dashboard.wait_for(lambda line: "dashboard up" in line, 30)
    operator = processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key),
        "--script", '[{"on": "time:0.5", "command": "start"}]', "--until", "state:complete", "--timeout", "240",
        "--linger", "1.0",  # the downlink delivers the last transition to the ground 0.27 s later
    )  # fmt: skip
    start_space_segment(processes, key)
    wait_for_uplink(relay)
    assert operator.wait(260) == 0, operator.output
    transitions = [{"stamp": e["sim_time"], "state": ".".join(filter(None, (e["phase"], e["sub_state"])))}
                   for e in operator.events() if e["event"] == "status"]  # fmt: skip
    assert dashboard.stop(15) == 0, dashboard.output

    recording = read_recording(rrd)  # the first file and its segments
    # The scene: every visual shape of both URDFs, drawn once, then placed frame by frame.
    servicer = load_servicer()
    visual, target_shapes = load_visuals(servicer)
    files = recording_files(rrd)
    assert len(files) >= 3, files
    for number, file in enumerate(files):  # each segment stands alone: the scene and frames of its own
        alone = read_recording(file, segments=False)
        assert all(any(r["sim"] is None for r in alone[f"/world/target/{shape.name}"]) for shape in target_shapes)
        if number < len(files) - 1:  # the last one may have been opened by the very last frame
            assert any(r["sim"] is not None for r in alone["/world/tool"]), file
    for obj in visual.geometryObjects:
        rows = recording[f"/world/servicer/{obj.name}"]
        assert any(r["sim"] is None and ("Boxes3D:half_sizes" in r or "Cylinders3D:radii" in r) for r in rows)
    for shape in target_shapes:
        assert any(r["sim"] is None for r in recording[f"/world/target/{shape.name}"])
    end = transitions[-1]["stamp"]
    tool = [r for r in recording["/world/tool"] if r["sim"] is not None]
    # Every frame the dashboard received is in the file (its own count at shutdown), in order, and they
    # span the mission without a gap its telemetry deadline (link_lost_after_s, 2 s) would call a loss.
    assert len(tool) == dashboard_frames_recorded(dashboard) > 0
    stamps = [r["sim"] for r in tool]
    assert stamps == sorted(stamps)
    capture = next(e["stamp"] for e in transitions if e["state"].startswith("robotic_operations.capture"))
    assert stamps[0] < capture - 2.0 and stamps[-1] > end - 2.0, (stamps[0], stamps[-1], capture, end)
    assert max(np.diff(stamps)) < 2.0, max(np.diff(stamps))
    assert recording["/world/predicted/tool"] and recording["/world/nmpc/predicted_path"]
    assert recording["/world/distances"]

    # The plots: tool → capture point closes from the approach's tens of centimetres to millimetres at the grasp.
    assert transitions[1]["stamp"] < 2.0, transitions  # started early enough to capture (see above)
    error = {r["sim"]: r["Scalars:scalars"][0] for r in recording["/hud/relative/position_error_mm"]}
    at_capture = error[max(t for t in error if t <= capture)]
    assert at_capture < 10.0 and max(error.values()) > 100.0, (at_capture, max(error.values()))
    torque = [r["Scalars:scalars"] for r in recording["/hud/torque"] if r["sim"] is not None]
    assert all(len(v) == 7 and max(v) <= 1.0 + 1e-9 for v in torque) and max(map(max, torque)) > 0.01
    delays = [r["Scalars:scalars"][0] for r in recording["/hud/link/one_way_delay_ms"]]
    assert delays and all(d == pytest.approx(270.0) for d in delays)
    for series in ("min_singular_value", "min_distance_m", "solve_time_ms"):
        # One frame each: Ctrl-C's KeyboardInterrupt can land inside the last callback, between its
        # transforms and its scalars (rclpy raises it in the main thread, wherever that is).
        assert abs(len(recording[f"/hud/controller/{series}"]) - len(tool)) <= 1

    # The events: every AMM transition at the stamp the OBDH gave it, the telecommand and its ack.
    events = [(r["sim"], r["TextLog:text"][0]) for r in recording["/events"]]
    for transition in transitions[1:]:
        assert any(abs(t - transition["stamp"]) < 1e-6 and f"→ {transition['state']}" in text for t, text in events), (
            transition, events)  # fmt: skip
    assert any("'start': ACCEPTED (obdh)" in text for _, text in events)
    phases = [r["TextDocument:text"][0] for r in recording["/hud/phase"]]
    assert any("complete" in text for text in phases) and any("270 ms" in text for text in phases)


def test_the_served_web_viewer_shows_the_scene_in_a_real_browser(processes: ProcessGroup, tmp_path: Path) -> None:
    try:
        find_browser()  # Chromium from the Debian packages, apt-get installed on first use (as root)
    except RuntimeError as error:
        pytest.skip(f"no headless browser here: {error}")
    key = tmp_path / "telecommand.key"
    write_key(key)
    grpc_port, web_port = free_port(), free_port()
    relay = start_relay(processes)
    dashboard = processes.start("dashboard", [
        str(executable("racoon_mcc", "dashboard")), "--ros-args", "-p", "viewer:=serve",
        "-p", f"grpc_port:={grpc_port}", "-p", f"web_port:={web_port}",
    ])  # fmt: skip
    dashboard.wait_for(lambda line: "dashboard up: web viewer on" in line, 30)
    processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key),
        "--script", '[{"on": "time:0.5", "command": "start"}]', "--until", "state:complete", "--timeout", "240",
    )  # fmt: skip
    start_space_segment(processes, key)
    wait_for_uplink(relay)
    screenshot = tmp_path / "web_viewer.png"
    check = processes.start("web_check", [
        str(executable("racoon_mcc", "web_check")), "--web-port", str(web_port),
        "--grpc-url", f"rerun+http://127.0.0.1:{grpc_port}/proxy", "--out", str(screenshot), "--wait-s", "30",
    ])  # fmt: skip
    assert check.wait(120) == 0, check.output  # the bus's gold and the panels' blue are in the picture
    report = json.loads(check.output.strip().splitlines()[-1])
    assert report["scene_shown"] and screenshot.stat().st_size > 50_000, report
