"""The operator console (`./racoon mcc`) drives the mission through the relay: every command acknowledged."""

from __future__ import annotations

from pathlib import Path

import pytest

from racoon_common.telecommand_auth import write_key
from racoon_testing import ProcessGroup, start_relay, start_space_segment

pytestmark = pytest.mark.system


def console(processes: ProcessGroup, key: Path, *arguments: str, timeout: float = 60.0) -> tuple[int, str]:
    process = processes.racoon("mcc", *arguments, "--key", str(key), "--timeout", str(timeout))
    code = process.wait(timeout + 30)
    return code, process.output


def test_a_mission_from_the_console_start_soft_stop_resume_abort(processes: ProcessGroup, tmp_path: Path) -> None:
    key = tmp_path / "telecommand.key"
    write_key(key)
    start_space_segment(processes, key)
    start_relay(processes)
    code, output = console(processes, key, "start")
    assert code == 0, output
    assert "'start': ACCEPTED (obdh)" in output and "phase: robotic_operations.approach" in output
    assert "link:  up, one-way delay 270 ms" in output
    code, output = console(processes, key, "status", "--wait", "close_in", timeout=120)
    assert code == 0 and "phase: robotic_operations.tracking.close_in" in output, output
    code, output = console(processes, key, "soft-stop")
    assert code == 0 and "'soft_stop': ACCEPTED" in output and "phase: paused" in output, output
    code, output = console(processes, key, "resume")
    assert code == 0 and "'resume': ACCEPTED" in output and "phase: robotic_operations" in output, output
    code, output = console(processes, key, "abort")
    assert code == 0 and "'abort': ACCEPTED" in output, output
    assert "phase: aborting" in output or "phase: safe_hold" in output
    code, output = console(processes, key, "resume")  # nothing to resume after an abort
    assert code == 1 and "'resume': NACK_STATE (obdh)" in output, output


def test_console_usage_errors_are_clear(processes: ProcessGroup, tmp_path: Path) -> None:
    code, output = console(processes, tmp_path / "missing.key", "start", timeout=1)
    assert code == 2 and "cannot read the telecommand key file" in output
    key = tmp_path / "telecommand.key"
    write_key(key)
    code, output = console(processes, key, "teleop", "--linear", "1,0,0", timeout=1)
    assert code == 2 and "exceeds the manual-mode limit" in output
    code, output = console(processes, key, "start", timeout=2)  # no relay, no clock
    assert code == 3 and "no /clock on the ground domain" in output
