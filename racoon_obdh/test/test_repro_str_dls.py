"""`./racoon repro str-dls-two-tasks` and `str-dls-high-gain` (thesis §4.2.4, Fig. 4.9–4.12): the claims
of the thesis's text that our runs reproduce, on the metrics the reproduction writes.

The 3R arm tracks the circle (partly out of reach: a kinematic singularity of the position task J1)
while holding its hand at 90° (the orientation subtask J̄2, whose conflict with the position task is
an algorithmic singularity), with K1 = diag(1.5, 1.5) and then diag(4, 4), K2 = 0.5. Two claims of the
text are not reproduced, so they are not asserted here: racoon_obdh/README.md's generated table
(tools/claims_table.py) shows them with the figures measured ("STR smoother than DLS", "primary
error smaller with STR", "DLS oscillates where the singularities coincide").
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from racoon_obdh.planning.repro_str_dls import HELD_AT_SIGMA_UF, main_high_gain, main_two_tasks
from racoon_obdh.planning.repro_str_dls import SETTLED_ERROR as SETTLED

SIGMA_INFLUENCE = 0.05  # σ_if (thesis §4.2.4)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """Both reproductions, run once through their command-line entry points."""
    metrics = {}
    for name, main in (("two-tasks", main_two_tasks), ("high-gain", main_high_gain)):
        out: Path = tmp_path_factory.mktemp(name)
        assert main(["--out", str(out)]) == 0
        metrics[name] = json.loads((out / "metrics.json").read_text())
        assert (out / metrics[name]["figure"]).stat().st_size > 20_000
    return metrics


def held_at_sigma_uf(value: float) -> bool:
    return HELD_AT_SIGMA_UF[0] <= value <= HELD_AT_SIGMA_UF[1]


def test_the_cases_are_the_thesis_s(runs) -> None:
    assert runs["two-tasks"]["gains"] == {"K1": 1.5, "K2": 0.5}
    assert runs["high-gain"]["gains"] == {"K1": 4.0, "K2": 0.5}


@pytest.mark.parametrize("case", ["two-tasks", "high-gain"])
def test_both_singularities_emerge_and_coincide(runs, case) -> None:
    """Fig. 4.9–4.12: "since the conflict between the primary and secondary tasks, both kinematic and
    algorithmic singularities emerge" — in either method, for a stretch at the same time."""
    for method in ("str", "dls"):
        run = runs[case][method]
        assert run["min_sigma"] <= SIGMA_INFLUENCE and run["min_sigma_task2"] <= SIGMA_INFLUENCE
        assert run["coincident_singular_time_s"] >= 0.5
    # Without STR the algorithmic singularity is reached: σ_min(J̄2) falls far below σ_uf.
    assert runs[case]["dls"]["min_sigma_task2"] < HELD_AT_SIGMA_UF[0]


def test_two_tasks_str_holds_sigma_of_j1_and_drives_j2_out_of_the_singularity(runs) -> None:
    """Fig. 4.9: σ_min(J1) "maintained about 0.02 as defined beforehand", and STR "successfully drives
    J̄2 out of the singular region" — its σ_min is held at σ_uf, where DLS lets it reach zero."""
    run = runs["two-tasks"]
    assert held_at_sigma_uf(run["str"]["min_sigma"])
    assert held_at_sigma_uf(run["str"]["min_sigma_task2"])
    assert run["dls"]["min_sigma"] < HELD_AT_SIGMA_UF[0]
    # Both runs still end on the circle with the primary task converged.
    assert run["str"]["final_task_error"] < SETTLED and run["dls"]["final_task_error"] < SETTLED


def test_high_gain_str_still_holds_both_singular_values(runs) -> None:
    """Fig. 4.11: STR keeps "maintaining minimum singular value of primary and secondary tasks as
    preplanned" with K1 = diag(4, 4)."""
    run = runs["high-gain"]["str"]
    assert held_at_sigma_uf(run["min_sigma"])
    assert held_at_sigma_uf(run["min_sigma_task2"])
    assert runs["high-gain"]["dls"]["min_sigma"] < HELD_AT_SIGMA_UF[0]


def test_a_larger_gain_speeds_up_str_s_convergence_and_decreases_its_error(runs) -> None:
    """Fig. 4.11 against 4.9: "a larger control gain speeds the task-space error convergence up and
    decreases the task-space error concurrently" (the STR runs; for DLS the text says the opposite)."""
    low, high = runs["two-tasks"]["str"], runs["high-gain"]["str"]
    assert high["settling_time_s"] < low["settling_time_s"]
    assert high["rms_task_error_m"] < low["rms_task_error_m"]


def test_dls_is_the_method_sensitive_to_the_gain(runs) -> None:
    """Fig. 4.12: with the larger gain, leaving the coincident singularities "the primary task-space
    error increases" for DLS, "while the DLS method is more sensitive to the control gains"; STR does
    not overshoot with either gain."""
    low, high = runs["two-tasks"], runs["high-gain"]
    assert high["dls"]["overshoot"] > low["dls"]["overshoot"]
    assert high["dls"]["overshoot"] > SETTLED  # visible: more than the converged error
    for case in (low, high):
        assert case["str"]["overshoot"] < SETTLED
        assert case["str"]["overshoot"] < case["dls"]["overshoot"]
