"""`./racoon repro crba-cost` writes the metrics and figures the issue asks for."""

from __future__ import annotations

import json

import pytest

from racoon_dynamics.repro_crba_cost import main


def strings(value: object) -> list[str]:
    """Every string in a JSON value (keys excepted)."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for item in value.values() for s in strings(item)]
    if isinstance(value, list):
        return [s for item in value for s in strings(item)]
    return []


def test_the_reproduction_writes_metrics_and_figures(tmp_path) -> None:
    assert main(["--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["modified_crba_max_abs_error"] <= 1e-9
    assert metrics["sparsity_pattern_matches_imm"] is True
    assert metrics["ltdl_max_abs_error"] <= 1e-9
    assert metrics["systems_checked"] == {
        "humanoid_joints_per_limb": [1, 2, 3, 4, 5, 6],
        "chain_joints": [4, 8, 12, 16, 20, 24],
        "servicer": True,
    }
    claims = metrics["claims"]
    twice = claims["crba_twice_as_fast_on_branched_from_n"]
    assert twice["thesis"] == 22
    assert twice["ours"] == 22
    assert twice["n_dof"] == metrics["series"]["n_dof"] == [10, 14, 18, 22, 26, 30]
    # The counted ratio is the closed form of eq. 3.24 with 3.29/3.30: exactly 2 at n = 18, above from n = 22.
    assert twice["ratio_unbranched_over_branched_at_each_n"] == pytest.approx(twice["closed_form_ratio_at_each_n"])
    assert twice["ratio_unbranched_over_branched_at_each_n"][2] == pytest.approx(2.0)
    fd = claims["fd_crba_vs_aba_branched_at_n30"]
    ours = fd["ours"]
    assert 1.0 < ours["ad_eq_mp"] < ours["ad_zero"] < 1.3  # CRBA-based FD a little slower than ABA
    # The ratios are those of the operation counts written beside them.
    operations = fd["operations"]
    crba, aba = operations["fd_crba"], operations["aba"]
    assert ours["ad_zero"] == pytest.approx(crba["mp"] / aba["mp"], abs=1e-4)
    assert ours["ad_eq_mp"] == pytest.approx((crba["mp"] + crba["ad"]) / (aba["mp"] + aba["ad"]), abs=1e-4)
    n, nodes = fd["mobile_joints"], fd["non_dh_nodes"]
    assert (n, nodes, fd["ltdl_nodes"]) == (24, 3, 30)  # the six chained virtual base joints are in the LTDL tree
    assert aba == {"mp": 224 * n - 30 + 66 * nodes, "ad": 205 * n - 37 + 57 * nodes}
    one_node = operations["fd_crba_base_as_one_node"]
    assert fd["ltdl_d2_base_as_one_node"] < fd["ltdl_d2"]
    assert crba["mp"] - one_node["mp"] == (3 * fd["ltdl_d1"] + fd["ltdl_d2"] + fd["ltdl_nodes"]) - (
        3 * fd["ltdl_d1_base_as_one_node"] + fd["ltdl_d2_base_as_one_node"] + n
    )  # only the LTDL part differs
    assert fd["ours_base_as_one_node"]["ad_zero"] == pytest.approx(one_node["mp"] / aba["mp"], abs=1e-4)
    # metrics.json holds numbers: its only strings are the names of the figures it wrote.
    assert strings(metrics) == metrics["figures"]
    for name in metrics["figures"]:
        assert (tmp_path / name).stat().st_size > 10_000
