"""Monte Carlo campaigns (racoon_bringup.campaign): the draws, the statistics, and campaigns on a local
process pool and on a local Ray cluster."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from racoon_bringup import campaign
from racoon_bringup.runner import RunnerConfig
from racoon_bringup.scenario import load, scenarios_dir


def quick_scenario(tmp_path: Path, max_sim_s: float = 1.0) -> str:
    """The capture scenario with a `quick` envelope: the `near` draws, each run cut at ``max_sim_s``."""
    document = yaml.safe_load((scenarios_dir() / "capture.yaml").read_text())
    document["campaign"]["quick"] = {**document["campaign"]["near"], "start_s": [0.0, 0.5], "max_sim_s": max_sim_s}
    path = tmp_path / "quick.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return str(path)


def test_each_run_draws_from_its_own_seed_inside_the_envelope() -> None:
    scenario = load("capture")
    near = campaign.Envelope.of(scenario, "near")
    few, many = campaign.samples(scenario, near, 4, seed=5), campaign.samples(scenario, near, 50, seed=5)
    assert [s.inputs for s in few] == [s.inputs for s in many[:4]]  # run k is run k, whatever N
    assert campaign.samples(scenario, near, 4, seed=6)[0].inputs != few[0].inputs
    default = np.radians(campaign.scenarios_target_rpy(scenario))
    for sample in many:
        inputs = sample.inputs
        assert 0.0 <= inputs["tumble_rate_deg_s"] <= 3.0 and np.linalg.norm(inputs["tumble_axis"]) == pytest.approx(1)
        assert np.allclose(inputs["omega_deg_s"], inputs["tumble_rate_deg_s"] * np.array(inputs["tumble_axis"]))
        assert 0.0 <= inputs["start_s"] <= 20.0 and sample.start_s == inputs["start_s"]
        assert inputs["attitude_offset_deg"] <= 30.0 + 1e-9
        # The attitude the run flies (its override) is that far from the default.
        flown = pin.rpy.rpyToMatrix(*np.radians(inputs["orientation_rpy_deg"]))
        offset = flown @ pin.rpy.rpyToMatrix(*default).T
        assert math.degrees(np.linalg.norm(pin.log3(offset))) == pytest.approx(inputs["attitude_offset_deg"], abs=1e-6)
        assert f"dynamics.sensor_seed={inputs['sensor_seed']}" in sample.overrides
        assert f"max_sim_s={near.max_sim_s:g}" in sample.overrides and near.max_sim_s == 200.0  # the envelope's
    assert len({s.inputs["sensor_seed"] for s in many}) == 50


def test_any_attitude_is_uniform_on_so3() -> None:
    """Haar measure: the rotation angle θ has density (1 − cos θ)/π, mean π/2 + 2/π ≈ 126.5°."""
    rng = np.random.default_rng(0)
    angles = [math.degrees(np.linalg.norm(pin.log3(campaign.rotation_within(rng, 180.0))))
              for _ in range(4000)]  # fmt: skip
    assert np.mean(angles) == pytest.approx(math.degrees(math.pi / 2 + 2 / math.pi), abs=2.0)
    within = [math.degrees(np.linalg.norm(pin.log3(campaign.rotation_within(rng, 30.0)))) for _ in range(4000)]
    assert max(within) <= 30.0 + 1e-9
    # Within 30°, the density ∝ 1 − cos θ ≈ θ²/2: the mean angle is ≈ 3/4 of the bound (22.4° exactly).
    assert np.mean(within) == pytest.approx(22.4, abs=0.5)
    assert np.allclose(campaign.rotation_within(rng, 0.0), np.eye(3))  # a point, drawn at once


def test_a_draw_that_starts_inside_the_target_is_drawn_again() -> None:
    """`any` (clear_start): from anywhere on SO(3) a panel may start through the servicer's bus — run 4 of seed 1
    would start 0.87 m into it, run 13 26 mm from it (and met it at 17.5 mm while evading): each is drawn again
    from its own generator until the servicer starts at least the look-out's 30 mm from the target."""
    scenario = load("capture")
    anywhere = campaign.Envelope.of(scenario, "any")
    assert anywhere.clear_start
    clear = campaign.samples(scenario, anywhere, 14, seed=1)
    unchecked = campaign.samples(scenario, dataclasses.replace(anywhere, clear_start=False), 14, seed=1)
    required = RunnerConfig.from_scenario(scenario).onboard.evade_clearance_m
    for k in (4, 13):
        assert campaign.start_clearance(scenario, unchecked[k].overrides)[0] < required
        assert clear[k].inputs["redrawn"] >= 1 and clear[k].inputs["start_clearance_m"] >= required
        assert campaign.start_clearance(scenario, clear[k].overrides)[0] == pytest.approx(
            clear[k].inputs["start_clearance_m"], abs=1e-9
        )
    for k in (0, 1, 2, 3):  # a draw that starts clear is kept as it was
        assert clear[k].inputs["redrawn"] == 0
        assert {key: clear[k].inputs[key] for key in unchecked[k].inputs} == unchecked[k].inputs


def test_a_draw_whose_target_sweeps_the_servicer_within_the_first_seconds_is_drawn_again() -> None:
    """`any` seed 1, runs 62 and 77 as first drawn: 164 and 149 mm clear at t = 0, but the panel's own course
    comes within 20 mm of the servicer, held as it starts, within ``CLEAR_START_S`` (in the campaign: 19.8 and
    16.4 mm, 3–4 s in, before any telecommand — no evasion from rest gets clear that fast); each is drawn again
    until the target's course keeps the look-out's 30 mm for that long."""
    scenario = load("capture")
    anywhere = campaign.Envelope.of(scenario, "any")
    clear = campaign.samples(scenario, anywhere, 78, seed=1)
    unchecked = campaign.samples(scenario, dataclasses.replace(anywhere, clear_start=False), 78, seed=1)
    required = RunnerConfig.from_scenario(scenario).onboard.evade_clearance_m
    for k in (62, 77):
        at_start, least = campaign.start_clearance(scenario, unchecked[k].overrides, campaign.CLEAR_START_S)
        assert at_start > 0.1 and least < campaign.D_UF_M  # clear where it starts, swept within the first seconds
        assert clear[k].inputs["redrawn"] >= 1
        assert campaign.start_clearance(scenario, clear[k].overrides, campaign.CLEAR_START_S)[1] >= required


def test_a_figures_reasons_are_labelled_by_what_sets_them_apart() -> None:
    common = "not capturable from here: no capture window in N s of waiting; the last rehearsal: "
    labels = campaign.reason_labels([common + "the gripper would pass N mm", common + "the arm would near a singul"])
    assert labels == ["…gripper would pass N mm", "…arm would near a singul"]  # ("the " is shared too)
    assert campaign.reason_labels(["max_sim_s: 1 simulated seconds"]) == ["max_sim_s: 1 simulated seconds"]
    assert campaign.reason_labels(["a short one", "a shorter"]) == ["a short one", "a shorter"]  # little shared


def test_the_wilson_interval() -> None:
    assert campaign.wilson_interval(0, 4) == pytest.approx((0.0, 0.4899), abs=1e-4)
    assert campaign.wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert campaign.wilson_interval(200, 200)[1] == 1.0 and campaign.wilson_interval(190, 200)[0] > 0.90


def test_what_makes_a_run_unsafe() -> None:
    """A contact, the clearance below d_uf, a torque commanded beyond its limit (the applied one is clipped,
    so its ratio is at most 1: the simulator's saturation flags say it)."""
    safe = {"unplanned_contacts": 0, "min_distance_m": 0.02, "max_torque_ratio": 1.0, "torque_saturated_periods": 0}
    assert campaign.unsafe_reasons(safe) == []
    reasons = campaign.unsafe_reasons({"unplanned_contacts": 2, "deepest_contact_m": 0.003, "min_distance_m": 0.0199,
                                       "max_torque_ratio": 1.0, "torque_saturated_periods": 3})  # fmt: skip
    assert reasons == ["2 unplanned contact(s), 3.0 mm deep", "clearance 19.9 mm < d_uf 20 mm",
                       "a torque beyond its limit (clipped) in 3 period(s)"]  # fmt: skip


def test_bad_envelopes_and_usage_are_refused_with_the_reason(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert campaign.main(["--envelope", "nowhere", "--runs", "2", "--out", str(tmp_path)]) == 2
    assert "scenario capture has no envelope 'nowhere' (its envelopes: any, near)" in capsys.readouterr().err
    assert campaign.main(["--envelope", "near", "--runs", "0", "--out", str(tmp_path)]) == 2
    scenario = load("capture")
    scenario.campaign["odd"] = {"tumble_rate_deg_s": [3.0, 1.0]}
    with pytest.raises(campaign.CampaignError, match="tumble_rate_deg_s must be"):
        campaign.Envelope.of(scenario, "odd")
    scenario.campaign["odd"] = {"spin": 1}
    with pytest.raises(campaign.CampaignError, match="unknown inputs"):
        campaign.Envelope.of(scenario, "odd")
    scenario.campaign["odd"] = {"clear_start": "yes"}
    with pytest.raises(campaign.CampaignError, match="clear_start is true or false"):
        campaign.Envelope.of(scenario, "odd")


@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    folder = tmp_path_factory.mktemp("campaign")
    scenario = quick_scenario(folder)
    out = folder / "local"
    assert campaign.main([scenario, "--envelope", "quick", "--runs", "4", "--seed", "11", "--workers", "2",
                          "--out", str(out)]) == 0  # fmt: skip
    return scenario, out


def test_a_four_run_campaign_on_the_local_pool_writes_its_record(local_campaign: tuple[str, Path]) -> None:
    scenario, out = local_campaign
    document = json.loads((out / "campaign.json").read_text())
    summary, runs = document["summary"], document["runs"]
    assert summary["runs"] == 4 and [r["index"] for r in runs] == [0, 1, 2, 3]
    drawn = campaign.samples(load(scenario), campaign.Envelope.of(load(scenario), "quick"), 4, 11)
    assert [r["inputs"] for r in runs] == [json.loads(json.dumps(s.inputs)) for s in drawn]
    for run in runs:  # each cut at 1 simulated second: in approach or not yet started, never captured
        assert not run["success"] and run["reason"] == "max_sim_s: 1 simulated seconds"
        assert run["final_state"] in ("station_keeping", "robotic_operations.approach")
        assert {"seed", "inputs", "success", "final_state", "reason", "capture", "min_distance_m",
                "unplanned_contacts", "max_torque_ratio"} <= set(run)  # fmt: skip
        assert run["target_clearance_m"] > run["min_distance_m"]  # the folded arm's own pair is the closest
    assert summary["min_target_clearance_m"] == min(r["target_clearance_m"] for r in runs)
    assert summary["captured"] == 0 and summary["captured_ci95"] == pytest.approx([0.0, 0.4899], abs=1e-4)
    assert summary["unsafe"] == sum(bool(r["unsafe"]) for r in runs) and summary["declined"] == 0
    for name in ("solved", "relaxed", "max_iterations", "failed", "not_used"):  # every control step, counted
        assert summary["qp_outcomes"].get(name, 0) == sum(r["qp_outcomes"][name] for r in runs)
    assert all(sum(r["qp_outcomes"].values()) >= 90 for r in runs)  # ~100 periods in the simulated second
    assert summary["nmpc_overruns"] == sum(r["nmpc_overruns"] for r in runs)
    markdown = (out / "campaign.md").read_text()
    assert "The control steps' QPs: " in markdown
    assert "| 4 | 0 (0.0 %) | [0.0 %, 49.0 %] |" in markdown and markdown.count("| not captured") == 4
    for figure in document["figures"]:
        assert (out / figure).stat().st_size > 10_000
    header, *logged = [json.loads(line) for line in (out / campaign.RUNS_LOG).read_text().splitlines()]
    assert header["campaign"]["envelope"] == "quick" and header["campaign"]["seed"] == 11
    assert sorted(logged, key=lambda r: r["index"]) == runs  # each run's row written as it ended


def test_a_resumed_campaign_keeps_the_logged_runs_and_flies_only_the_rest(local_campaign: tuple[str, Path],
                                                                          tmp_path: Path) -> None:  # fmt: skip
    """An interrupted campaign: runs 0 (twice) and 2 logged, run 1 from another seed, run 3 raised, a line cut
    short; --resume keeps 0 and 2 and flies the other two."""
    scenario, local = local_campaign
    header, *lines = (local / campaign.RUNS_LOG).read_text().splitlines()
    by_index = {json.loads(line)["index"]: line for line in lines}
    other_seed = json.dumps({**json.loads(by_index[1]), "seed": 1234})
    raised = json.dumps({**json.loads(by_index[3]), "reason": f"{campaign.RAISED} RuntimeError()"})
    out = tmp_path / "resumed"
    out.mkdir()
    log = [header, by_index[0], by_index[2], other_seed, by_index[0], raised, by_index[1][:40]]
    (out / campaign.RUNS_LOG).write_text("\n".join(log) + "\n")
    assert campaign.main([scenario, "--envelope", "quick", "--runs", "4", "--seed", "11", "--workers", "2",
                          "--out", str(out), "--resume"]) == 0  # fmt: skip
    document = json.loads((out / "campaign.json").read_text())
    assert document["runs_kept"] == 2 and [r["index"] for r in document["runs"]] == [0, 1, 2, 3]
    here = json.loads((local / "campaign.json").read_text())["runs"]
    for index in (0, 2):  # kept as logged, not flown again (its wall time is the first campaign's)
        assert document["runs"][index] == here[index]
    for a, b in zip(document["runs"], here, strict=True):
        assert (a["seed"], a["inputs"], a["final_state"], a["reason"]) == (b["seed"], b["inputs"], b["final_state"],
                                                                           b["reason"])  # fmt: skip
    assert len((out / campaign.RUNS_LOG).read_text().splitlines()) == 5  # the header and the four runs
    # The run drawn with another seed was not this campaign's: the log it came in was set aside, whole.
    assert (out / (campaign.RUNS_LOG + ".stale")).read_text().splitlines() == log


def test_a_resume_refuses_another_campaigns_log(local_campaign: tuple[str, Path], tmp_path: Path,
                                                capsys: pytest.CaptureFixture) -> None:  # fmt: skip
    scenario, local = local_campaign
    out = tmp_path / "other"
    out.mkdir()
    (out / campaign.RUNS_LOG).write_text((local / campaign.RUNS_LOG).read_text())
    assert campaign.main([scenario, "--envelope", "quick", "--runs", "4", "--seed", "12", "--out", str(out),
                          "--resume"]) == campaign.EXIT_BAD_USAGE  # fmt: skip
    assert "not this campaign's" in capsys.readouterr().err
    assert (out / campaign.RUNS_LOG).read_text() == (local / campaign.RUNS_LOG).read_text()  # left as it was


def test_a_campaign_on_a_local_ray_cluster_flies_the_same_runs(local_campaign: tuple[str, Path], tmp_path: Path
                                                                ) -> None:  # fmt: skip
    scenario, local = local_campaign
    out = tmp_path / "ray"
    assert campaign.main([scenario, "--envelope", "quick", "--runs", "2", "--seed", "11", "--workers", "2",
                          "--ray", "local", "--out", str(out)]) == 0  # fmt: skip
    on_ray = json.loads((out / "campaign.json").read_text())
    assert on_ray["engine"] == "Ray (local), 2 workers"
    here = json.loads((local / "campaign.json").read_text())["runs"][:2]
    for a, b in zip(on_ray["runs"], here, strict=True):
        assert (a["inputs"], a["final_state"], a["reason"]) == (b["inputs"], b["final_state"], b["reason"])
        assert a["min_distance_m"] == pytest.approx(b["min_distance_m"], abs=1e-6)
