"""`./racoon repro crba-cost` writes the metrics and figures the issue asks for."""

from __future__ import annotations

import json

from racoon_dynamics.repro_crba_cost import main


def test_the_reproduction_writes_metrics_and_figures(tmp_path) -> None:
    assert main(["--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["modified_crba_max_abs_error"] <= 1e-9
    assert metrics["sparsity_pattern_matches_imm"] is True
    assert metrics["ltdl_max_abs_error"] <= 1e-9
    claims = metrics["claims"]
    assert claims["crba_twice_as_fast_on_branched_from_n"]["thesis"] == 22
    assert claims["crba_twice_as_fast_on_branched_from_n"]["ours"] == 22
    ours = claims["fd_crba_vs_aba_branched_at_n30"]["ours"]
    assert 1.0 < ours["ad_eq_mp"] < ours["ad_zero"] < 1.3  # CRBA-based FD a little slower than ABA
    assert metrics["series"]["n_dof"] == [10, 14, 18, 22, 26, 30]
    for name in metrics["figures"]:
        assert (tmp_path / name).stat().st_size > 10_000
