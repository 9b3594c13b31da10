"""Scenarios: loading, --set overrides by dotted path, and refusing what names nothing."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from racoon_bringup import scenario
from racoon_bringup.scenario import ScenarioError, apply_override, load


def test_every_shipped_scenario_loads_and_its_parameters_exist() -> None:
    assert scenario.available() == ["capture", "eclipse", "line", "ring", "teleop", "unfold"]
    capture = load("capture")
    assert capture.until == "state:complete" and capture.pacing == "lockstep" and capture.record
    assert capture.parameters["dynamics"]["target_omega_deg_s"] == [0.5, 2.0, 1.0]
    assert capture.script == [{"when": "start", "command": "start"}]
    teleop = load("teleop")
    assert teleop.joy and teleop.until == "joy_done:2.0"
    for name in ("unfold", "ring", "line"):  # the thesis's manoeuvres: each flies the unfold first
        manoeuvre = load(name)
        assert manoeuvre.script[0]["arguments"] == ["path=unfold"] and manoeuvre.until == "state:station_keeping"
        assert manoeuvre.success["manoeuvres_done"][-1] == name
        assert manoeuvre.parameters["dynamics"]["target_position"][1] > 5.0  # the target far off


def test_overrides_reach_the_nodes_by_their_parameter_names() -> None:
    loaded = load("capture", ["target.omega_deg_s=[1.5,-1.0,2.5]", "relay.uplink.loss.model=independent",
                              "obdh.capture_angle_deg=1.5", "pacing=realtime", "dashboard.prediction=false",
                              "success.max_torque_ratio=0.9", "until=time:6"])  # fmt: skip
    assert loaded.parameters["dynamics"]["target_omega_deg_s"] == [1.5, -1.0, 2.5]
    assert loaded.parameters["dynamics"]["pacing"] == "realtime"
    assert loaded.parameters["relay"]["uplink.loss.model"] == "independent"
    assert loaded.parameters["obdh"] == {"capture_angle_deg": 1.5}
    assert loaded.parameters["dashboard"] == {"prediction": False} and loaded.dashboard
    assert loaded.success["max_torque_ratio"] == 0.9 and loaded.until == "time:6"


@pytest.mark.parametrize(("override", "reason"), [
    ("target.spin=1", "the target has position"),
    ("obdh.nope=1", "obdh has no parameter 'nope'"),
    ("relay.uplink.loss.modell=x", "relay has no parameter 'uplink.loss.modell'"),
    ("foo=1", "unknown key 'foo'"),
    ("success.bogus=1", "no success check 'bogus'"),
    ("pacing", "expected key=value"),
    ("pacing=warp", "pacing must be lockstep or realtime"),
    ("until=whenever", "until 'whenever'"),
    ("max_sim_s=-1", "max_sim_s must be a positive number"),
    ("script=[{command: start}]", "needs 'when' and 'command'"),
    ("script=[{when: soon, command: start}]", "trigger 'soon'"),
    ("obdh.capture_angle_deg=[unclosed", "the value is not YAML"),
    ("joy=[{at: 1, axes: [2, 0], for: 1}]", "a Joy stroke is"),
    ("target=1", "target must be a dict"),
    ("record=yes please", "record must be a bool"),
])  # fmt: skip
def test_what_names_nothing_is_refused_with_the_reason(override: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as error:
        load("capture", [override])
    assert reason in str(error.value)


def test_a_scenario_file_of_ones_own(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump({"name": "mine", "description": "d", "until": "time:3", "obdh": {"nope": 1}}))
    with pytest.raises(ScenarioError, match="obdh has no parameters"):
        load(str(path))
    path.write_text("name: [unclosed")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load(str(path))
    with pytest.raises(ScenarioError, match="available: capture, eclipse, line, ring, teleop, unfold"):
        load("no_such")


# Fuzzing (issue 10): any --set text either changes the scenario or is refused with a ScenarioError.
FUZZ_EXAMPLES = 1500
keys = st.sampled_from(["target", "obdh", "relay", "dynamics", "dashboard", "success", "until", "pacing", "script",
                        "max_sim_s", "name", "x", ""])  # fmt: skip
paths = st.lists(st.one_of(keys, st.text(max_size=12)), min_size=1, max_size=4).map(".".join)


@settings(max_examples=FUZZ_EXAMPLES, deadline=None)
@given(
    path=paths, value=st.one_of(st.text(max_size=30), st.sampled_from(["[1,2,3]", "{a: 1}", "-1", "true", "[", "~"]))
)
def test_fuzzed_overrides_load_or_are_refused(path: str, value: str) -> None:
    try:
        loaded = load("capture", [f"{path}={value}"])
    except ScenarioError as error:
        assert str(error)
        return
    assert loaded.name and loaded.pacing in ("lockstep", "realtime")


@pytest.mark.parametrize("value", ["''", ">", "' '"])
def test_an_empty_name_is_refused(value: str) -> None:
    with pytest.raises(ScenarioError, match="name must not be empty"):
        load("capture", [f"name={value}"])


def test_a_document_is_not_changed_by_a_refused_override() -> None:
    document = {"name": "n", "description": "d"}
    with pytest.raises(ScenarioError):
        apply_override(document, "obdh.nope=1")
    assert document == {"name": "n", "description": "d"}


def test_the_labs_scheduling_is_normal_unless_a_scenario_asks_for_fifo() -> None:
    assert load("capture").scheduling == "normal" and load("unfold").scheduling == "normal"
    assert load("capture", ["scheduling=fifo"]).scheduling == "fifo"
    with pytest.raises(ScenarioError, match="scheduling must be one of normal, fifo, not 'rr'"):
        load("capture", ["scheduling=rr"])
    with pytest.raises(ScenarioError, match="scheduling must be a str"):
        load("capture", ["scheduling=3"])
