"""The lab's bags: written with rosbags, read back with mcap_ros2 — closed, killed, or corrupt."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from racoon_bringup.bag import BagError, BagWriter, OfferedQos, bag_topic, offered_from_yaml, read_messages, split_topic

STATUS = "racoon_msgs/msg/MissionStatus"
RELIABLE_TRANSIENT = OfferedQos(reliability=1, durability=1, history=1, depth=10, deadline_ns=1_500_000_000)


def status_bytes(writer: BagWriter, count: int) -> bytes:
    store = writer.typestore
    header = store.types["std_msgs/msg/Header"](stamp=store.types["builtin_interfaces/msg/Time"](sec=count, nanosec=0),
                                                frame_id="")  # fmt: skip
    message = store.types[STATUS](header=header, phase="robotic_operations", sub_state="approach", previous="",
                                  mode=0, reason="telecommand start", event="start", arguments=[],
                                  transition_count=count, paused=False)  # fmt: skip
    return bytes(store.serialize_cdr(message, STATUS))


def write_bag(path: Path, count: int, copy_after_flush_at: int | None = None, copy: Path | None = None) -> None:
    writer = BagWriter(path)
    writer.add_topic("/space/obdh/mission_status", STATUS, [RELIABLE_TRANSIENT])
    for index in range(count):
        writer.write("/space/obdh/mission_status", 1_000 + index, status_bytes(writer, index))
        if index == copy_after_flush_at:
            writer.flush()
            shutil.copytree(path, copy)  # what a SIGKILL right now would leave
    writer.close()


def test_a_closed_bag_round_trips_with_its_offered_qos(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", 5)
    messages = list(read_messages(tmp_path / "bag"))
    assert [(t, n, m.transition_count) for t, n, m in messages] == [
        ("/space/obdh/mission_status", 1_000 + i, i) for i in range(5)]  # fmt: skip
    assert messages[0][2].reason == "telecommand start"
    metadata = (tmp_path / "bag" / "metadata.yaml").read_text()
    profiles = metadata.split("offered_qos_profiles:", 1)[1]
    assert "reliability: reliable" in profiles and "durability: transient_local" in profiles


def test_a_killed_writer_loses_only_what_came_after_the_last_flush(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", 10, copy_after_flush_at=6, copy=tmp_path / "killed")
    assert not (tmp_path / "killed" / "metadata.yaml").exists()
    assert [m.transition_count for _, _, m in read_messages(tmp_path / "killed")] == list(range(7))


def test_offered_qos_survives_the_metadata_text() -> None:
    text = ("- reliability: best_effort\n  durability: volatile\n  history: keep_last\n  depth: 1\n"
            "  deadline: {sec: 0, nsec: 20000000}\n- reliability: reliable\n  durability: transient_local\n"
            "  deadline: {sec: 9223372036, nsec: 854775807}\n")  # fmt: skip
    fast, status = offered_from_yaml(text)
    assert (fast.reliability, fast.durability, fast.depth, fast.deadline_ns) == (2, 2, 1, 20_000_000)
    assert (status.reliability, status.durability, status.deadline_ns) == (1, 1, 0)  # rmw's infinity: none


def test_bag_topics_carry_their_domain() -> None:
    assert bag_topic("space", "/clock") == "/space/clock" and split_topic("/ground/mcc/telemetry") == (
        "ground", "/mcc/telemetry")  # fmt: skip
    for bad in (lambda: bag_topic("moon", "/x"), lambda: split_topic("/clock/x")):
        with pytest.raises(ValueError, match=r"segment|prefix"):
            bad()


def test_an_unknown_type_is_refused(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / "bag")
    with pytest.raises(ValueError, match="not in the lab's typestore"):
        writer.add_topic("/space/x", "no_pkg/msg/Nope")
    writer.close()


def test_a_non_bag_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"no \.mcap file"):
        list(read_messages(tmp_path))
    (tmp_path / "x.mcap").write_bytes(b"not an mcap at all, just text" * 10)
    with pytest.raises(BagError, match="corrupt MCAP"):
        list(read_messages(tmp_path / "x.mcap"))


# Fuzzing (issue 10): a corrupted bag — cut short, or with bytes overwritten — reads up to the damage
# and then either ends (truncation) or raises BagError with the place; nothing else escapes.
FUZZ_EXAMPLES = 300


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("pristine") / "bag"
    write_bag(path, 40)
    return next(path.glob("*.mcap")).read_bytes()


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 1.0), flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=6))
def test_fuzzed_corrupt_bags_read_or_are_refused(pristine: bytes, tmp_path: Path, cut: float, flips) -> None:
    data = bytearray(pristine[: max(1, int(len(pristine) * cut))] if cut < 0.999 else pristine)
    for where, value in flips:
        data[min(int(where * len(data)), len(data) - 1)] = value
    path = tmp_path / f"fuzz-{abs(hash((cut, tuple(flips))))}.mcap"
    path.write_bytes(bytes(data))
    try:
        messages = list(read_messages(path))
    except BagError as error:
        assert "corrupt" in str(error) or "does not decode" in str(error) or "undeclared" in str(error)
        return
    assert len(messages) <= 40
