"""The AMM: the nominal mission, the operator's interventions, the guards, retries, and its diagram."""

from __future__ import annotations

from pathlib import Path

import pytest

from racoon_obdh import amm
from racoon_obdh.amm import Guards, MissionManager

DOCS = Path(__file__).resolve().parents[2] / "docs" / "amm.md"


def through_to_close_in() -> MissionManager:
    manager = MissionManager()
    assert manager.command("start").accepted
    manager.event("unfolded", 4.0)
    manager.event("window", 4.6)
    manager.event("aligned", 20.0)
    assert manager.state == amm.CLOSE_IN
    return manager


def test_the_nominal_mission_and_its_reasons() -> None:
    manager = through_to_close_in()
    manager.event("within_capture_tolerance", 30.0)
    manager.event("grasp_succeeded", 30.5)
    manager.event("stabilised", 80.0)
    assert manager.state == amm.COMPLETE and manager.phase == "complete"
    assert [t.target for t in manager.history] == [amm.APPROACH, amm.WAIT, amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE,
                                                   amm.STABILISATION, amm.COMPLETE]  # fmt: skip
    assert all(t.reason for t in manager.history)
    assert manager.event("unfolded") is None  # no rule: ignored, no transition


def test_waiting_for_a_capture_window_goes_or_declines_and_retreats() -> None:
    manager = MissionManager()
    manager.command("start")
    manager.event("unfolded", 4.0)
    assert manager.state == amm.WAIT
    assert manager.event("aligned", 5.0) is None  # no progress before the window
    declined = manager.event("not_capturable", 64.0, "not capturable from here: no capture window in 60 s")
    assert declined is not None and declined.target == amm.ABORTING
    assert declined.reason.startswith("not capturable from here") and declined.reason.endswith("retreat")
    assert manager.event("retreated", 68.0).target == amm.SAFE_HOLD
    manual = MissionManager()
    manual.command("start")
    manual.event("unfolded", 4.0)
    manual.command("set_mode", {"mode": "manual"})
    assert manual.event("window", 5.0) is None and manual.event("not_capturable", 6.0) is None  # the operator's
    assert manual.command("grasp").accepted  # … who may close the gripper from the wait


def test_a_capture_flown_out_of_reach_is_waved_off_back_to_the_wait() -> None:
    """``out_of_reach`` aborts; the OBDH's ``waved_off`` after the retreat goes back through the approach to the
    wait (whose window or decline then ends it); ``retreated`` still ends an abort in safe hold."""
    manager = MissionManager()
    manager.command("start")
    manager.event("unfolded", 4.0)
    manager.event("window", 5.0)
    assert manager.event("out_of_reach", 6.0, "capture point out of reach: joint 2").target == amm.ABORTING
    assert manager.command("abort").accepted and manager.state == amm.ABORTING  # (the OBDH then ends it in safe hold)
    assert manager.event("waved_off", 12.0, "waved off: 0.6 deg from the unfolded pose").target == amm.APPROACH
    assert manager.event("unfolded", 16.0).target == amm.WAIT
    manager.event("window", 17.0)
    manager.event("out_of_reach", 18.0)
    assert manager.event("retreated", 24.0).target == amm.SAFE_HOLD
    assert manager.event("waved_off", 25.0) is None  # only an abort is waved off


def test_a_target_sweeping_the_waiting_arm_stows_it_until_it_has_gone_by() -> None:
    """The standby: stowed (its retreat's events stay in it), then unfolded again and waiting, or declined."""
    manager = MissionManager()
    manager.command("start")
    manager.event("unfolded", 4.0)
    assert manager.event("base_approach", 4.5, "capture window rehearsed after a base approach").target == amm.WAIT
    sweeps = manager.event("target_sweeps", 5.0, "the target's panel right would pass 29 mm from the waiting gripper")
    assert sweeps is not None and sweeps.target == amm.STANDBY
    assert manager.event("retreat_blocked", 5.2).target == amm.STANDBY
    assert manager.event("retreated", 9.0).target == amm.STANDBY  # stowed: still standing by
    assert manager.event("window", 9.5) is None and manager.event("unfolded", 9.6) is None
    assert manager.event("swept_by", 20.0).target == amm.APPROACH
    assert manager.event("unfolded", 24.0).target == amm.WAIT
    manager.event("target_sweeps", 30.0)
    assert manager.command("soft_stop").accepted and manager.state == amm.PAUSED
    assert manager.command("resume").accepted and manager.state == amm.STANDBY
    declined = manager.event("not_capturable", 64.0, "not capturable from here: no capture window in 60 s")
    assert declined.target == amm.ABORTING
    manual = MissionManager()
    manual.command("start")
    manual.event("unfolded", 4.0)
    manual.command("set_mode", {"mode": "manual"})
    assert manual.event("target_sweeps", 5.0) is None  # the operator flies the arm in manual mode


@pytest.mark.parametrize(
    "where", ["station_keeping", "approach", "wait", "standby", "close_in", "manual", "paused", "hold"]
)
def test_a_collision_course_aborts_from_every_state_before_the_grasp_and_stays_in_safe_hold(where: str) -> None:
    manager = MissionManager()
    if where != "station_keeping":
        manager.command("start")
    if where in ("wait", "standby", "close_in", "manual", "paused", "hold"):
        manager.event("unfolded", 4.0)
    if where == "standby":
        manager.event("target_sweeps", 4.5)
    if where == "close_in":
        manager.event("window", 4.6)
        manager.event("aligned", 8.0)
    if where == "manual":
        manager.command("set_mode", {"mode": "manual"})
    if where == "paused":
        manager.command("soft_stop")
    if where == "hold":
        manager.watch(Guards(target_tracked=False), 5.0)
    course = manager.event("collision_course", 9.0, "not capturable from here: the target's panel left would pass")
    assert course is not None and course.target == amm.ABORTING  # the arm retreats, whatever the mode
    assert manager.event("collision_course", 9.5) is not None and manager.state == amm.ABORTING
    manager.event("retreated", 13.0)
    assert manager.event("collision_course", 14.0) is not None and manager.state == amm.SAFE_HOLD
    # The arm cannot reach from where the base flew to: a new start is accepted and declined at once.
    manager.command("start")
    assert manager.event("not_capturable", 15.0).target == amm.ABORTING


def test_a_transition_names_its_event_and_the_telecommand_arguments_that_fired_it() -> None:
    manager = MissionManager()
    transition = manager.command("manoeuvre", {"path": "ring"}, 1.0).transition
    assert (transition.event, transition.arguments) == ("manoeuvre", ("path=ring",))
    assert transition.reason == "telecommand manoeuvre path=ring"
    done = manager.event("manoeuvre_done", 9.0, "manoeuvre ring done")
    assert done is not None and (done.event, done.arguments, done.target) == ("manoeuvre_done", (), amm.STATION_KEEPING)


def test_soft_stop_pauses_in_place_and_resume_returns_there() -> None:
    manager = through_to_close_in()
    assert manager.command("soft_stop", now=21.0).transition.target == amm.PAUSED
    assert manager.event("within_capture_tolerance") is None  # paused: progress does not advance
    assert manager.command("resume", now=25.0).transition.target == amm.CLOSE_IN


def test_a_long_run_keeps_only_the_latest_transitions_and_counts_them_all() -> None:
    manager = through_to_close_in()
    for k in range(1000):
        manager.command("soft_stop", now=21.0 + k)
        manager.command("resume", now=21.5 + k)
    assert manager.transition_count == 4 + 2000
    assert len(manager.history) == amm.HISTORY_KEPT
    assert manager.history[-1].target == amm.CLOSE_IN and manager.history[-1].time == 1020.5


def test_hard_stop_ends_in_safe_hold_and_needs_a_new_start() -> None:
    manager = through_to_close_in()
    assert manager.command("hard_stop").transition.target == amm.SAFE_HOLD
    refused = manager.command("resume")
    assert not refused.accepted and "not allowed in state 'safe_hold'" in refused.reason
    assert manager.command("start").transition.target == amm.APPROACH


@pytest.mark.parametrize("where", ["station_keeping", "approach", "close_in", "paused", "hold"])
def test_abort_wins_from_anywhere(where: str) -> None:
    manager = MissionManager()
    if where != "station_keeping":
        manager.command("start")
    if where in ("close_in", "paused", "hold"):
        manager = through_to_close_in()
    if where == "paused":
        manager.command("soft_stop")
    if where == "hold":
        manager.watch(Guards(controller_healthy=False))
    decision = manager.command("abort")
    assert decision.accepted and manager.state == amm.ABORTING
    assert "open the gripper" in decision.reason
    manager.event("retreated")
    assert manager.state == amm.SAFE_HOLD


def test_abort_while_holding_the_target_keeps_it() -> None:
    manager = through_to_close_in()
    manager.event("within_capture_tolerance")
    manager.event("grasp_succeeded")
    assert "keep holding the target" in manager.command("abort").reason


def test_refusals_name_the_state_and_what_is_allowed() -> None:
    manager = MissionManager()
    decision = manager.command("resume")
    assert not decision.accepted
    assert (
        decision.reason
        == "command 'resume' is not allowed in state 'station_keeping' (mode autonomous; allowed: abort, "
        "manoeuvre, set_parameter, start)"
    )
    assert "unknown command 'fly'" in manager.command("fly").reason
    manager.command("start")
    assert "mode=manual or mode=autonomous" in manager.command("set_mode", {"mode": "auto"}).reason


def test_in_flight_parameters_may_be_set_except_while_aborting_or_once_complete() -> None:
    manager = MissionManager()
    assert manager.command("set_parameter", {"detumble_gain": "800"}).accepted
    manager.command("start")
    assert manager.command("set_parameter", {"detumble_gain": "800"}).accepted
    assert manager.state == amm.APPROACH and not any(t.event == "set_parameter" for t in manager.history)
    manager.command("abort")
    refused = manager.command("set_parameter", {"detumble_gain": "800"})
    assert not refused.accepted and refused.refusal == "state"


def test_manual_mode_hands_the_tracking_to_the_operator() -> None:
    manager = through_to_close_in()
    assert manager.command("set_mode", {"mode": "manual"}).accepted
    assert manager.event("within_capture_tolerance") is None  # autonomy does not advance in manual
    assert manager.command("grasp").transition.target == amm.CAPTURE
    manager.command("set_mode", {"mode": "autonomous"})
    assert not manager.command("grasp").accepted  # grasp is the operator's only in manual mode


def test_failed_grasps_retry_then_safe_hold() -> None:
    manager = through_to_close_in()
    for attempt in range(1, 3):
        manager.event("within_capture_tolerance")
        transition = manager.event("grasp_failed")
        assert transition.target == amm.CLOSE_IN and f"retry {attempt} of 2" in transition.reason
    manager.event("within_capture_tolerance")
    assert manager.event("grasp_failed").target == amm.SAFE_HOLD


def test_guards_hold_and_release() -> None:
    manager = through_to_close_in()
    assert manager.watch(Guards(link_up=False, link_down_for_s=2.0)) is None  # within the link timeout
    hold = manager.watch(Guards(link_up=False, link_down_for_s=6.0), now=40.0)
    assert hold.target == amm.HOLD and "link lost for 6.0 s" in hold.reason
    assert manager.watch(Guards(link_up=False, link_down_for_s=9.0)) is None  # already holding
    assert manager.watch(Guards(), now=45.0).target == amm.CLOSE_IN
    assert manager.watch(Guards(target_tracked=False)).reason == "target track lost"


def test_the_diagram_in_the_docs_is_the_one_the_code_draws() -> None:
    assert DOCS.read_text() == amm.diagram_document(), "regenerate: ./racoon exec racoon_obdh amm_diagram > docs/amm.md"
    drawn = amm.mermaid()
    for state in amm.STATES:
        assert amm._node(state) in drawn, state
