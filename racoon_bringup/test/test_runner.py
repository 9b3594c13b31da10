"""The in-process mission runner (racoon_bringup.runner): the lab's nodes' science in one process, no DDS."""

from __future__ import annotations

import math

import pytest

from racoon_bringup.runner import START_TO_APPROACH_S, MissionRunner, RunnerError, RunResult
from racoon_bringup.scenario import load


@pytest.fixture(scope="module")
def default_capture() -> RunResult:
    return MissionRunner(load("capture"), 0.0).run()


def test_the_default_capture_is_flown_and_judged_by_the_scenarios_own_checks(default_capture: RunResult) -> None:
    summary = default_capture.summary
    assert default_capture.success and default_capture.failure is None
    assert [p["name"] for p in summary["phases"]] == [
        "station_keeping", "robotic_operations.approach", "robotic_operations.tracking.wait",
        "robotic_operations.tracking.align",
        "robotic_operations.tracking.close_in", "robotic_operations.capture", "robotic_operations.stabilisation",
        "complete",
    ]  # fmt: skip
    assert summary["phases"][0]["reason"] == "OBDH started"
    # The start left the ground at 0 and crossed the link's model: 0.27 s delay, its bytes at 64 kbit/s.
    assert summary["phases"][1]["start"] == pytest.approx(START_TO_APPROACH_S, abs=1e-9)
    assert len(default_capture.checks) == 8 and all(check["ok"] for check in default_capture.checks)
    assert summary["unplanned_contacts"] == 0 and summary["min_distance_m"] >= 0.02
    assert summary["link"]["mean_delay_s"] == pytest.approx(0.27)


# What a run's summary says of the wall clock, not of the mission.
WALL_CLOCK_FIGURES = ("nmpc_solve_ms", "nmpc_overruns", "real_time_factor")


def test_two_runs_of_one_scenario_agree_bit_for_bit(default_capture: RunResult) -> None:
    """The same summary to the last bit, the wall clock's figures aside: nothing in the runner reads the
    clock, and the NMPC's QP solver (DAQP) is deterministic. (ProxQP, the NMPC's default before session 20,
    returned solutions differing by up to 4e-15 for identical inputs. It still solves the planner's SNS
    escape rates and any QP whose DAQP verdict the LP contradicts: a mission reaching those may differ in the
    last bits; this one does not.)"""
    again = MissionRunner(load("capture"), 0.0).run().summary
    first = default_capture.summary
    assert set(again) == set(first)
    for key in set(first) - set(WALL_CLOCK_FIGURES):
        assert again[key] == first[key], key


def test_the_obdh_reads_the_fix_latch_and_sun_of_the_period_before_as_its_node_does() -> None:
    loop = MissionRunner(load("capture"), None).loop  # racoon_obdh.closed_loop, as the runner flies it
    loop.run_until(lambda: loop.previous is not None and loop.previous.navigation is not None, 0.2)
    readings = loop.readings()
    assert readings.target_fix_time == loop.previous.time < loop.result.time
    assert readings.target_in_base == loop.previous.navigation.pose_in_base
    assert readings.holding is False and (readings.sun_in_base == loop.previous.sun_in_base).all()
    assert (readings.joint_position == loop.result.joints.position).all()
    loop.camera_blocked = True
    assert loop.readings().target_in_base is None


def test_an_outage_holds_the_start_on_the_ground_side_of_the_link() -> None:
    runner = MissionRunner(load("capture", ("relay.outages='0:1.5'",)), 0.0)
    runner.run_until(lambda: runner.computer.mission.state != "station_keeping", 3.0)
    # Sent at 0, waiting until the link is back at 1.5 s, then delay and bytes as before.
    assert runner.time == pytest.approx(1.5 + START_TO_APPROACH_S, abs=0.011)


def test_a_start_the_uplink_loses_every_time_fails_the_run_with_the_links_reason() -> None:
    lost = ("relay.uplink.loss.model=independent", "relay.uplink.loss.probability=1.0", "relay.uplink.max_attempts=2")
    result = MissionRunner(load("capture", lost), 0.0).run()
    assert not result.success and result.summary["final_state"] == "station_keeping"
    assert result.failure == "telecommand 1 'start' not delivered: lost on the uplink 2 times; given up"


def test_what_the_runner_cannot_fly_is_refused_with_the_reason() -> None:
    with pytest.raises(RunnerError, match="the runner flies no Joy strokes; run it in the lab"):
        MissionRunner(load("teleop"))
    for start in (-1.0, math.nan, math.inf):
        with pytest.raises(RunnerError, match="start_s must be a finite time ≥ 0 or None"):
            MissionRunner(load("capture"), start)


def test_telecommands_are_verified_with_the_obdh_nodes_own_checks() -> None:
    """A maximum age below the link's delay (0.27 s): the start arrives expired and is refused, as on board."""
    result = MissionRunner(load("capture", ("obdh.telecommand_max_age_s=0.1",)), 0.0).run()
    assert not result.success and result.summary["final_state"] == "station_keeping"
    assert result.failure is not None and result.failure.startswith("a script telecommand failed: 'start': time tag")
    assert result.failure.endswith("s old (> 0.1 s)"), result.failure
