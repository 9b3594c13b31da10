"""The recorder: every topic of both domains into one MCAP bag, readable after a clean stop and after SIGKILL."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from racoon_bringup.bag import read_messages
from racoon_common.telecommand_auth import write_key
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


def fly(processes: ProcessGroup, key: Path, until: str) -> None:
    relay = start_relay(processes)
    operator = processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key),
        "--script", '[{"on": "start", "command": "start"}]', "--until", until, "--timeout", "120",
    )  # fmt: skip
    start_space_segment(processes, key)
    wait_for_uplink(relay)
    assert operator.wait(150) == 0, operator.output


def start_recorder(processes: ProcessGroup, bag: Path):
    recorder = processes.start("recorder", [str(executable("racoon_bringup", "record")), "--ros-args",
                                            "-p", f"bag_path:={bag}"])  # fmt: skip
    recorder.wait_for(lambda line: "recorder up" in line, 30)
    return recorder


def recorded_flight(processes: ProcessGroup, tmp_path: Path, until: str) -> tuple[Path, ManagedProcess]:
    """The recorder up first, then the lab's space segment and relay, flown until ``until``."""
    key = tmp_path / "telecommand.key"
    write_key(key)
    bag = tmp_path / "bag"
    recorder = start_recorder(processes, bag)
    fly(processes, key, until)
    return bag, recorder


def clock_stamps(bag: Path) -> list[float]:
    """The space clock's stamps in the bag, as far as it is on disk."""
    return [m.clock.sec + 1e-9 * m.clock.nanosec for _, _, m in read_messages(bag, ["/space/clock"])]


def test_both_domains_recorded_with_their_qos_and_decoded_by_mcap_ros2(processes: ProcessGroup, tmp_path: Path) -> None:
    bag, recorder = recorded_flight(processes, tmp_path, "state:align")
    # Until the bag on disk (flushed chunk by chunk) holds more telemetry frames than asserted below.
    wait_until(lambda: sum(1 for _ in read_messages(bag, ["/ground/mcc/telemetry"])) > 20, 60,
               "21 ground telemetry frames in the bag")  # fmt: skip
    assert recorder.stop(15) == 0, recorder.output
    assert "recorder closed:" in recorder.output
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t for t in metadata["topics_with_message_count"]}
    for name in ("/space/clock", "/space/servicer/state", "/space/obdh/mission_status", "/space/obdh/telemetry",
                 "/ground/mcc/telemetry", "/ground/mcc/mission_status", "/ground/link/status"):  # fmt: skip
        assert topics[name]["message_count"] > 0, name
    status_qos = topics["/space/obdh/mission_status"]["topic_metadata"]["offered_qos_profiles"][0]
    assert status_qos["reliability"] == "reliable" and status_qos["durability"] == "transient_local"
    # The dynamics offers its state reliable (the control loop takes it best effort); DDS discovery carries no depth
    assert topics["/space/servicer/state"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "reliable"
    # The official decoder reads it back; the mission's transitions are all there, in order.
    phases = [m.sub_state or m.phase for t, _, m in read_messages(bag, ["/space/obdh/mission_status"])]
    assert phases[:4] == ["station_keeping", "approach", "tracking.wait", "tracking.align"], phases
    telemetry = [m.frame_counter for _, _, m in read_messages(bag, ["/ground/mcc/telemetry"])]
    assert len(telemetry) > 20 and telemetry == sorted(set(telemetry))  # in order, none twice
    # And rerun converts it (docs/architecture.md §8: rerun's own MCAP importer).
    rerun = [str(ROOT / ".venv" / "bin" / "rerun"), "mcap", "convert", str(next(bag.glob("*.mcap")))]
    converted = subprocess.run([*rerun, "-o", str(tmp_path / "bag.rrd")], capture_output=True, text=True, timeout=120)
    assert converted.returncode == 0 and (tmp_path / "bag.rrd").stat().st_size > 10_000, converted.stderr


def test_a_killed_recorder_leaves_a_bag_readable_up_to_its_last_chunk(processes: ProcessGroup, tmp_path: Path) -> None:
    bag, recorder = recorded_flight(processes, tmp_path, "state:approach")
    # A few flushes (one a second) onto the disk; counted, not timed: a loaded machine's recorder lags
    # (a CI run had flushed 0.47 simulated seconds 3 s after the approach).
    flushed: list[float] = []
    deadline = time.monotonic() + 60.0
    while len(flushed) <= 100 and time.monotonic() < deadline:
        time.sleep(1.0)
        flushed = clock_stamps(bag)
    recorder.popen.send_signal(signal.SIGKILL)
    recorder.wait(10)
    assert not (bag / "metadata.yaml").exists()  # killed: rosbags never closed it
    clock = clock_stamps(bag)
    assert len(clock) > 100 and clock[: len(flushed)] == flushed and clock == sorted(clock)
    assert any(m.phase == "robotic_operations" for _, _, m in read_messages(bag, ["/space/obdh/mission_status"]))
