"""The script triggers (racoon_bringup.scenario.Playback, the lab's and the runner's): which step is due when."""

from __future__ import annotations

from racoon_bringup.scenario import Playback


def test_start_time_and_after_triggers() -> None:
    play = Playback([], [])
    assert play.due("start", "station_keeping", 0.0, 0)
    assert not play.due("time:2.5", "station_keeping", 2.4, 0) and play.due("time:2.5", "station_keeping", 2.5, 0)
    assert not play.due("after:1", "station_keeping", 5.0, 0)  # nothing sent yet
    play.last_sent_at = 3.0
    assert not play.due("after:1", "x", 3.9, 0) and play.due("after:1", "x", 4.0, 0)


def test_a_state_trigger_waits_for_the_state_to_be_entered_after_the_last_step() -> None:
    play = Playback([], [])
    assert play.due("state:station_keeping", "station_keeping", 0.0, 0)  # the first step: the state the AMM is in
    play.last_sent_at, play.transitions_at_send = 0.0, 0  # "manoeuvre path=unfold" sent in station keeping
    assert not play.due("state:station_keeping", "station_keeping", 0.1, 0)  # not yet acted on: still the old one
    assert not play.due("state:station_keeping", "robotic_operations.manoeuvre", 0.5, 1)
    assert play.due("state:station_keeping", "station_keeping", 4.6, 2)  # back after the manoeuvre
    assert play.due("state:align", "robotic_operations.tracking.align", 4.6, 2)  # a part of the name will do
