"""The summary's reading of the AMM's phases (racoon_bringup.summary), and the success checks on it."""

from __future__ import annotations

import numpy as np
import pytest

from racoon_bringup.summary import NUMERICAL_TOLERANCE, Phase, RunRecord, evaluate, manoeuvres, summarise
from racoon_obdh.control.qp import QP_OUTCOME_OF_STATUS, QP_OUTCOMES

PHASES = [
    Phase("station_keeping", 0.0, 0.3, "OBDH started"),
    Phase("robotic_operations.manoeuvre", 0.3, 4.3, "telecommand manoeuvre path=unfold", "manoeuvre", ("path=unfold",)),
    Phase("station_keeping", 4.3, 4.9, "manoeuvre unfold done: at rest 0.03 deg from its end pose", "manoeuvre_done"),
    Phase("robotic_operations.manoeuvre", 4.9, 7.0, "telecommand manoeuvre path=ring", "manoeuvre", ("path=ring",)),
    Phase("paused", 7.0, 9.0, "telecommand soft_stop", "soft_stop"),
    Phase("robotic_operations.manoeuvre", 9.0, 17.0, "telecommand resume", "resume"),
    Phase("station_keeping", 17.0, None, "manoeuvre ring done: at rest 1.98 deg from its end pose", "manoeuvre_done"),
]


def test_manoeuvres_are_read_from_the_phases_a_pause_inside_one_included() -> None:
    flown = manoeuvres(PHASES)
    assert [(m["path"], m["start"], m["end"], m["done"]) for m in flown] == [("unfold", 0.3, 4.3, True),
                                                                             ("ring", 4.9, 17.0, True)]  # fmt: skip


def test_an_aborted_manoeuvre_is_not_done_and_fails_its_check() -> None:
    aborted = [*PHASES[:4], Phase("aborting", 7.0, 11.0, "telecommand abort", "abort"),
               Phase("safe_hold", 11.0, None, "", "retreated")]  # fmt: skip
    flown = manoeuvres(aborted)
    assert [m["done"] for m in flown] == [True, False] and flown[1]["end"] == 7.0
    summary = {"manoeuvres": flown}
    assert not evaluate(summary, {"manoeuvres_done": ["unfold", "ring"]})[0]["ok"]
    assert evaluate({"manoeuvres": manoeuvres(PHASES)}, {"manoeuvres_done": ["unfold", "ring"]})[0]["ok"]


def test_held_for_wants_a_hold_with_each_reason() -> None:
    phases = [{"name": "robotic_operations.tracking.align", "reason": "unfolded"},
              {"name": "hold", "reason": "target not lit: the servicer is in the Earth's shadow"},
              {"name": "robotic_operations.tracking.align", "reason": "guards clear"}]  # fmt: skip
    assert evaluate({"phases": phases}, {"held_for": ["target not lit"]})[0]["ok"]
    assert not evaluate({"phases": phases}, {"held_for": ["target not lit", "link lost"]})[0]["ok"]
    assert not evaluate({"phases": phases[:1]}, {"held_for": ["target not lit"]})[0]["ok"]


def test_a_bound_is_the_requirement_to_the_stated_numerical_tolerance_only() -> None:
    """d_uf = 0.02 m: 1e-6 below it is floating-point noise, 2e-6 below it is a miss; the same above a maximum."""
    assert NUMERICAL_TOLERANCE == 1e-6
    for value, ok in ((0.02, True), (0.02 - 0.9e-6, True), (0.02 - 2e-6, False), (0.019, False)):
        assert evaluate({"planner_min_distance_m": value}, {"min_planner_distance_m": 0.02})[0]["ok"] is ok, value
    capture = {"capture": {"orientation_error_deg": 1.0 + 2e-6}}
    assert not evaluate(capture, {"max_capture_orientation_error_deg": 1.0})[0]["ok"]
    capture = {"capture": {"orientation_error_deg": 1.0 + 0.9e-6}}
    assert evaluate(capture, {"max_capture_orientation_error_deg": 1.0})[0]["ok"]


def test_no_unplanned_contact_is_a_requirement() -> None:
    assert evaluate({"unplanned_contacts": 0}, {"max_unplanned_contacts": 0})[0]["ok"]
    assert not evaluate({"unplanned_contacts": 1}, {"max_unplanned_contacts": 0})[0]["ok"]


def test_a_declined_capture_gives_its_reason_and_no_other_run_does() -> None:
    reason = "not capturable from here: no capture window in 60 s of waiting; the last rehearsal: …; retreat"
    phases = [Phase("station_keeping", 0.0, 0.3, "OBDH started"),
              Phase("robotic_operations.tracking.wait", 4.3, 64.3, "unfolded", "unfolded"),
              Phase("aborting", 64.3, 68.3, reason, "not_capturable"),
              Phase("safe_hold", 68.3, None, "retreated", "retreated")]  # fmt: skip
    assert summarise(RunRecord(phases=phases), "capture", np.ones(7), 1.0)["decline_reason"] == reason
    aborted = [*phases[:2], Phase("aborting", 10.0, 14.0, "telecommand abort; retreat", "abort"), phases[3]]
    assert summarise(RunRecord(phases=aborted), "capture", np.ones(7), 1.0)["decline_reason"] is None
    # A collision course seen after another abort (the base flies away from safe hold) declined no capture.
    course = Phase("safe_hold", 20.0, None, "not capturable from here: the target's panel left …", "collision_course")
    later = [*aborted, course]
    assert summarise(RunRecord(phases=later), "capture", np.ones(7), 1.0)["decline_reason"] is None
    # A wave-off (flown out of reach after the go, back to the wait), then the wait's decline: the decline's reason.
    out_of_reach = Phase("aborting", 10.0, 14.0, "capture point out of reach: …", "out_of_reach")
    waved_off = [*phases[:2], out_of_reach, Phase("robotic_operations.approach", 14.0, 18.0, "waved off", "waved_off"),
                 *phases[1:]]  # fmt: skip
    assert summarise(RunRecord(phases=waved_off), "capture", np.ones(7), 1.0)["decline_reason"] == reason
    # … and without the decline, none.
    assert summarise(RunRecord(phases=waved_off[:3] + phases[3:]), "capture", np.ones(7), 1.0)["decline_reason"] is None


def test_each_steps_qp_outcome_and_overrun_is_counted() -> None:
    run = RunRecord(phases=PHASES[:1])
    for ms, outcome in ((0.3, "solved"), (0.4, "solved"), (12.0, "relaxed"), (0.5, "max_iterations"),
                        (10.5, "failed")):  # fmt: skip
        run.add_controller(0.1, 0.2, ms, outcome)
    summary = summarise(run, "capture", np.ones(7), 1.0)
    assert summary["qp_outcomes"] == {"solved": 2, "relaxed": 1, "max_iterations": 1, "failed": 1, "not_used": 0}
    assert summary["nmpc_overruns"] == 2  # longer than the 10-ms period


def test_deadline_misses_come_from_the_applied_commands_and_the_latency_from_the_receive_times() -> None:
    """A period missed its deadline when the dynamics flew it with a command older than its start (counted from the
    OBDH's first command on); period t's latency is its command's receive time less its state's. t = 0, time held
    there until the lab releases it (the state sent again meanwhile), has no latency."""
    ms = 1_000_000  # [ns]
    state = {0.0: 0, 0.01: 500 * ms, 0.02: 510 * ms, 0.03: 520 * ms, 0.04: 530 * ms, 0.05: 540 * ms}
    command = {0.0: 3 * ms, 0.01: 501 * ms, 0.02: 511 * ms, 0.03: 532 * ms, 0.05: 542 * ms}  # 0.04 never sent
    # The state of t flown with the command of: 0.03's period with 0.02's command (late), 0.04's with 0.03's (none).
    applied = {0.0: 0.0, 0.01: 0.0, 0.02: 0.01, 0.03: 0.02, 0.04: 0.02, 0.05: 0.03}
    run = RunRecord(phases=PHASES[:1], state_received=state, command_received=command, applied_commands=applied)
    summary = summarise(run, "capture", np.ones(7), 1.0)
    assert summary["deadline_misses"] == {"count": 2, "periods": 5, "fraction": 0.4}
    latency = summary["command_latency_ms"]
    assert latency["median"] == pytest.approx(1.5, abs=1e-9)  # of 1, 1, 12 and 2 ms
    assert latency["p99"] == pytest.approx(float(np.percentile([1.0, 1.0, 12.0, 2.0], 99)), abs=1e-9)
    in_process = summarise(RunRecord(phases=PHASES[:1]), "capture", np.ones(7), 1.0)
    assert in_process["deadline_misses"] is None and in_process["command_latency_ms"] is None
    # The OBDH stopped first at the lab's end: the dynamics' periods after its last command are not the run's.
    after = {**applied, 0.06: 0.05, 0.07: 0.05, 0.08: 0.05}
    run = RunRecord(phases=PHASES[:1], state_received=state, command_received=command, applied_commands=after)
    assert summarise(run, "capture", np.ones(7), 1.0)["deadline_misses"]["periods"] == 5 + 1  # up to 0.06's
    # A state the recorder lost loses its own period only: the next is still judged against its own start.
    lost = {t: a for t, a in applied.items() if t != 0.04}
    run = RunRecord(phases=PHASES[:1], state_received=state, command_received=command, applied_commands=lost)
    assert summarise(run, "capture", np.ones(7), 1.0)["deadline_misses"] == {"count": 1, "periods": 4, "fraction": 0.25}
    # A bag older than the applied stamp: no misses to tell, the latency still.
    old = summarise(RunRecord(phases=PHASES[:1], state_received=state, command_received=command), "capture",
                    np.ones(7), 1.0)  # fmt: skip
    assert old["deadline_misses"] is None and old["command_latency_ms"]["median"] == pytest.approx(1.5, abs=1e-9)


def test_the_qp_outcomes_are_controller_statuss_constants_in_order() -> None:
    """A bag's ControllerStatus.qp_status is read as QP_OUTCOMES[qp_status]: the message's constants and the
    node's mapping must be that order."""
    from racoon_msgs.msg import ControllerStatus  # the built interfaces (rclpy's side), only here
    from racoon_obdh.node import QP_OUTCOME_STATUS

    constants = [ControllerStatus.QP_SOLVED, ControllerStatus.QP_SOLVED_RELAXED, ControllerStatus.QP_MAX_ITERATIONS,
                 ControllerStatus.QP_FAILED, ControllerStatus.QP_NOT_USED]  # fmt: skip
    assert constants == list(range(len(QP_OUTCOMES)))
    assert [QP_OUTCOME_STATUS[name] for name in QP_OUTCOMES] == constants
    assert set(QP_OUTCOME_OF_STATUS.values()) == set(QP_OUTCOMES)
