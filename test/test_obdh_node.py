"""The `obdh` and `dynamics` nodes as processes in lockstep: the mission, operator commands, bad telecommands.

The operator (test/programs/operator.py) signs telecommands with a key the test makes, sends them
on the space domain (the relay comes with its own issue) and reports what it sees: every mission
status and ack, the truth at the grasp, samples of the truth, and the relative-navigation error of
the OBDH's estimate.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from racoon_common.telecommand_auth import write_key
from racoon_testing import ManagedProcess, ProcessGroup, executable, start_space_segment

pytestmark = pytest.mark.system

OBDH = executable("racoon_obdh", "obdh")
ACCEPTED, NACK_MALFORMED, NACK_AUTH, NACK_REPLAY, NACK_EXPIRED, NACK_STATE, NACK_UNKNOWN = range(7)
STOWED = [0.0, -math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0]
UNFOLDED = np.array([0.0, math.pi / 4, 0.0, 2 * math.pi / 5, 0.0, -math.pi / 6, 0.0])  # the approach's end, θ1
D_UF = 0.02  # [m] the unconditional-safety distance


@dataclass
class Mission:
    events: list[dict]
    obdh: ManagedProcess

    def of(self, kind: str) -> list[dict]:
        return [e for e in self.events if e["event"] == kind]

    @property
    def states(self) -> list[str]:
        return [".".join(filter(None, (e["phase"], e["sub_state"]))) for e in self.of("status")]

    def status_entering(self, fragment: str) -> dict:
        return next(e for e in self.of("status") if fragment in f"{e['phase']}.{e['sub_state']}")

    def acks(self) -> dict[int, dict]:
        """The first ack of each sequence (a replayed sequence gets a second one)."""
        first: dict[int, dict] = {}
        for ack in self.of("ack"):
            first.setdefault(ack["sequence"], ack)
        return first


def run_mission(processes: ProcessGroup, tmp_path: Path, script: list[dict], until: str, linger: float = 0.0,
                timeout_s: float = 200.0, obdh_parameters: tuple[str, ...] = (),
                dynamics_parameters: tuple[str, ...] = (), sample_period_s: float = 0.5) -> Mission:  # fmt: skip
    key = tmp_path / "telecommand.key"
    write_key(key)
    obdh = start_space_segment(processes, key, obdh_parameters, dynamics_parameters=dynamics_parameters)
    operator = processes.program(
        "operator", "--domain-id", str(processes.lease.space), "--key-file", str(key), "--script", json.dumps(script),
        "--until", until, "--linger", str(linger), "--timeout", str(timeout_s), "--sample-period", str(sample_period_s),
    )  # fmt: skip
    done = operator.wait_for_event("done", timeout_s + 30)
    assert done["finished"], f"operator:\n{operator.output[-4000:]}\nobdh:\n{obdh.output[-4000:]}"
    return Mission(operator.events(), obdh)


START = {"on": "start", "command": "start"}


def test_the_autonomous_mission_captures_and_stabilises_the_tumbling_target(processes, tmp_path) -> None:
    mission = run_mission(processes, tmp_path, [START], until="state:complete", linger=1.0)
    assert mission.states == [
        "station_keeping", "robotic_operations.approach", "robotic_operations.tracking.wait",
        "robotic_operations.tracking.align",
        "robotic_operations.tracking.close_in", "robotic_operations.capture", "robotic_operations.stabilisation",
        "complete",
    ]  # fmt: skip
    assert all(e["reason"] for e in mission.of("status"))
    (grasp,) = mission.of("grasp")
    print(f"grasp at {grasp['sim_time']:.2f} s: {grasp['position_error_m'] * 1000:.2f} mm, "
          f"{grasp['orientation_error_deg']:.2f} deg, {grasp['relative_speed_mps'] * 1000:.2f} mm/s")  # fmt: skip
    assert grasp["sim_time"] <= 120.0
    assert grasp["position_error_m"] <= 0.005  # thesis Fig. 5.13: the frames coincide
    assert grasp["orientation_error_deg"] <= 1.0
    assert grasp["relative_speed_mps"] <= 0.005
    samples = mission.of("sample")
    assert samples[-1]["saturated"] == 0  # no joint torque clipped in the whole run
    assert samples[-1]["contacts"] == 0
    assert samples[-1]["min_distance"] >= D_UF  # arm and bus against the target's bus and panels, until the grasp
    # Detumbled: the target's rate below 0.05 deg/s within 60 s of the capture (and it stays there).
    stabilised = [s for s in samples if s["attached"] and s["sim_time"] <= grasp["sim_time"] + 60.0]
    assert stabilised[-1]["target_rate_deg_s"] < 0.05
    assert samples[0]["target_rate_deg_s"] > 2.0  # the default tumble, |ω| = 2.3 deg/s, before
    # The OBDH tracked the estimate of noisy relative navigation, never the truth: report its error.
    (estimation,) = mission.of("estimation")
    print(f"relative-navigation estimate of the capture point: position rms {estimation['position_rms_m'] * 1000:.1f}"
          f" mm (max {estimation['position_max_m'] * 1000:.1f}), attitude rms {estimation['angle_rms_deg']:.2f} deg"
          f" (max {estimation['angle_max_deg']:.2f}) over {estimation['samples']} frames")  # fmt: skip
    assert estimation["samples"] > 50
    assert estimation["position_rms_m"] < 0.01  # the sensor's own noise is 5 mm, 0.5 deg per axis
    assert estimation["angle_rms_deg"] < 1.0


def test_an_eclipse_while_tracking_holds_the_mission_and_sunlight_resumes_it(processes, tmp_path) -> None:
    # The sun sensor and the camera over DDS: the wait for a capture window starts at ~4.3 s; the Earth's shadow
    # from 4.5 to 6.5 s.
    shadow = ("eclipses:=4.5:6.5",)
    mission = run_mission(processes, tmp_path, [START], "state:close_in", obdh_parameters=("reach_periods:=1000000",),
                          dynamics_parameters=shadow)  # fmt: skip
    hold = mission.status_entering("hold")
    assert hold["previous"] == "robotic_operations.tracking.wait"
    assert hold["reason"] == "target not lit: the servicer is in the Earth's shadow"
    resumed = next(e for e in mission.of("status") if e["previous"] == "hold")
    assert resumed["sub_state"] == "tracking.wait" and resumed["reason"].startswith("guards clear")
    assert 4.5 <= hold["sim_time"] < 4.6 and 6.5 <= resumed["sim_time"] < 6.7, (hold, resumed)
    assert mission.states[-1] == "robotic_operations.tracking.close_in"  # the mission went on


def test_soft_stop_pauses_in_place_and_resume_continues_the_mission(processes, tmp_path) -> None:
    script = [START, {"on": "state:close_in", "command": "soft_stop"},
              {"on": "after:1.5", "command": "resume"}]  # fmt: skip
    # Samples every 0.1 s: a sample needs the servicer's and the target's best-effort states of one stamp,
    # and a loaded machine drops some; ~9 chances in the held second, not 2.
    mission = run_mission(processes, tmp_path, script, until="state:stabilisation", sample_period_s=0.1)
    acks = mission.acks()
    assert [acks[n]["status"] for n in (1, 2, 3)] == [ACCEPTED, ACCEPTED, ACCEPTED]
    paused = mission.status_entering("paused")
    assert paused["paused"] and paused["previous"] == "robotic_operations.tracking.close_in"
    assert "soft_stop" in paused["reason"]
    resumed = next(e for e in mission.of("status") if e["previous"] == "paused")
    assert resumed["sub_state"] == "tracking.close_in"  # back where it stopped
    # In place: the arm holds still while paused (joint samples taken between pause and resume).
    held = [s for s in mission.of("sample") if paused["sim_time"] + 0.3 < s["sim_time"] < resumed["sim_time"]]
    assert len(held) >= 2
    drift = np.abs(np.array(held[-1]["joint_position"]) - np.array(held[0]["joint_position"])).max()
    assert drift < math.radians(0.5)
    assert "robotic_operations.stabilisation" in mission.states  # and the mission went on to capture


def test_hard_stop_ends_in_safe_hold_and_needs_a_new_start(processes, tmp_path) -> None:
    script = [START, {"on": "state:align", "command": "hard_stop"}, {"on": "after:0.5", "command": "resume"},
              {"on": "after:0.5", "command": "start"}]  # fmt: skip
    mission = run_mission(processes, tmp_path, script, until="ack:4", linger=0.5)
    acks = mission.acks()
    assert acks[2]["status"] == ACCEPTED
    assert acks[3]["status"] == NACK_STATE  # resume is for a soft stop
    assert "not allowed in state 'safe_hold'" in acks[3]["reason"]
    assert acks[4]["status"] == ACCEPTED
    assert mission.states[-2:] == ["safe_hold", "robotic_operations.approach"]
    assert "hard_stop" in mission.status_entering("safe_hold")["reason"]


def test_abort_mid_track_opens_the_gripper_and_retreats_to_the_stowed_pose(processes, tmp_path) -> None:
    script = [START, {"on": "state:close_in", "command": "abort"}]
    mission = run_mission(processes, tmp_path, script, until="state:safe_hold", linger=0.5)
    assert mission.acks()[2]["status"] == ACCEPTED
    entered = [state for k, state in enumerate(mission.states) if k == 0 or state != mission.states[k - 1]]
    assert entered[-3:] == ["robotic_operations.tracking.close_in", "aborting", "safe_hold"]  # a retreat held: said
    assert "open the gripper, retreat" in mission.status_entering("aborting")["reason"]
    last = mission.of("sample")[-1]
    assert not last["attached"] and last["gripper"] == 0  # open, nothing held
    joints = np.array(last["joint_position"])
    retreated = mission.status_entering("safe_hold")["reason"]
    if "from the stowed pose" in retreated:
        # Stowed: joint 2 at -90 deg puts the axes of joints 1 and 3 in line, so only their sum is the pose.
        assert np.abs(np.delete(joints, [0, 2]) - np.delete(STOWED, [0, 2])).max() < math.radians(2.0)
        assert abs(joints[0] + joints[2]) < math.radians(2.0)
    else:  # the stowed pose's path, checked against the predicted target, came too close (issue 18): said so
        instead = next(e["reason"] for e in mission.of("status") if e["reason"].startswith("retreat to the "))
        assert instead.startswith("retreat to the unfolded pose instead: the path to the stowed pose: the "), instead
        assert "from the unfolded pose" in retreated and np.abs(joints - UNFOLDED).max() < math.radians(2.0)
    assert last["min_distance"] >= D_UF and last["contacts"] == 0


def test_bad_telecommands_are_nacked_with_their_reason_and_change_nothing(processes, tmp_path) -> None:
    script = [
        {"on": "start", "command": "start", "tamper": "forged"},
        {"on": "ack:1", "command": "start", "arguments": ["note=x"], "tamper": "altered"},
        {"on": "ack:2", "command": "start", "tamper": "malformed"},
        {"on": "ack:3", "command": "self_destruct"},
        {"on": "ack:4", "command": "resume"},  # not allowed in station keeping
        {"on": "ack:5", "command": "start", "tamper": "future"},
        {"on": "ack:6", "command": "start"},  # the one valid command
        {"on": "ack:7", "command": "start", "tamper": "replay"},
        {"on": "time:3.0", "command": "soft_stop", "tamper": "expired"},  # max age 2 s here
    ]
    mission = run_mission(processes, tmp_path, script, until="ack:9", linger=0.2,
                          obdh_parameters=("telecommand_max_age_s:=2.0",))  # fmt: skip
    acks = mission.acks()
    expected = {1: NACK_AUTH, 2: NACK_AUTH, 3: NACK_MALFORMED, 4: NACK_UNKNOWN, 5: NACK_STATE, 6: NACK_EXPIRED,
                7: ACCEPTED, 9: NACK_EXPIRED}  # fmt: skip
    assert {n: acks[n]["status"] for n in expected} == expected
    assert all(acks[n]["reason"] for n in expected)
    assert "authentication tag does not verify" in acks[1]["reason"]
    assert "unknown command 'self_destruct'" in acks[4]["reason"]
    assert "in the future" in acks[6]["reason"]
    # The replay re-sent sequence 7: its second ack is a nack, and nothing happened twice.
    replays = [e for e in mission.of("ack") if e["sequence"] == 7]
    assert [e["status"] for e in replays] == [ACCEPTED, NACK_REPLAY]
    assert mission.states == ["station_keeping", "robotic_operations.approach"]  # only the valid start acted
    for fragment in ("refused: authentication tag does not verify", "refused: unknown command"):
        mission.obdh.wait_for(lambda line, fragment=fragment: fragment in line, 5)


def test_a_missing_key_file_stops_the_node_with_a_clear_error(processes, tmp_path) -> None:
    obdh = processes.start("obdh", [str(OBDH), "--ros-args", "-p", f"key_file:={tmp_path / 'none.key'}"])
    assert obdh.wait(30) == 2
    assert "obdh: bad configuration: cannot read the telecommand key file" in obdh.output
    misspelt = processes.start("obdh", [str(OBDH), "--ros-args", "-p", "capture_postion_m:=0.01"])
    assert misspelt.wait(30) == 2
    assert "unknown obdh parameters ['capture_postion_m']" in misspelt.output
