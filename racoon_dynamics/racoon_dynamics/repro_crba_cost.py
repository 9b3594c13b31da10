"""Reproduction of thesis §3.5 (Fig. 3.6/3.7): CRBA vs ABA cost on branched and un-branched systems.

``./racoon repro crba-cost --out DIR`` writes ``DIR/metrics.json``, ``DIR/fig_3_6_operations.png``
and ``DIR/fig_3_7_cost_ratios.png``. It checks the modified CRBA (Table 3.1) against
``pinocchio.crba`` on random configurations of the humanoid (1 torso + 4 limbs of k joints), its
un-branched equivalent and the servicer; checks that the JSIM's zero pattern is the IMM's; checks
the sparse LTL/LTDL factorisations (Table 3.3); and evaluates the cost formulas 3.19–3.30 for the
thesis's two claims.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from racoon_common.reproduction import pyplot, save_figure, write_metrics
from racoon_dynamics import graph_tools as g
from racoon_dynamics.models import load_servicer
from racoon_dynamics.spatial import symmetric_from_upper

K_RANGE = range(1, 7)  # §3.5: k = 1..6, n = 4k + 6 DOF in all (10..30)
CONFIGURATIONS = 20


def random_configurations(model: pin.Model, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    return [pin.integrate(model, pin.neutral(model), rng.normal(scale=2.0, size=model.nv)) for _ in range(count)]


def block_pattern(inertia: np.ndarray, parents: Sequence[int], tolerance: float = 1e-12) -> np.ndarray:
    """Body-level nonzero pattern of a floating-base JSIM: base block (6 DOF) as node 0."""
    n = len(parents)
    pattern = np.zeros((n + 1, n + 1), dtype=bool)
    slices = [slice(0, 6)] + [slice(6 + i, 7 + i) for i in range(n)]
    for i in range(n + 1):
        for j in range(n + 1):
            pattern[i, j] = bool(np.any(np.abs(inertia[slices[i], slices[j]]) > tolerance))
    return pattern


def check_algorithms(rng: np.random.Generator) -> dict[str, object]:
    crba_error = 0.0
    ltl_error = 0.0
    ltdl_error = 0.0
    patterns_match = True
    systems = [g.humanoid_parents(k) for k in K_RANGE] + [g.chain_parents(4 * k) for k in K_RANGE]
    for index, parents in enumerate(systems):
        model = g.build_tree_model(parents, seed=index)
        data = model.createData()
        imm = g.augmented_inertia_mapping_matrix(g.path_matrix(parents))
        scalar = g.scalar_parents(parents)
        for q in random_configurations(model, CONFIGURATIONS, rng):
            reference = symmetric_from_upper(pin.crba(model, data, q))
            crba_error = max(crba_error, float(np.abs(g.modified_crba(model, data, q) - reference).max()))
            patterns_match &= bool(np.array_equal(block_pattern(reference, parents), imm != 0))
            lower = g.ltl(reference, scalar)
            ltl_error = max(ltl_error, float(np.abs(lower.T @ lower - reference).max()))
            unit_lower, diagonal = g.ltdl(reference, scalar)
            ltdl_error = max(ltdl_error, float(np.abs(unit_lower.T @ diagonal @ unit_lower - reference).max()))
    servicer = load_servicer()
    data = servicer.model.createData()
    for q in random_configurations(servicer.model, CONFIGURATIONS, rng):
        reference = symmetric_from_upper(pin.crba(servicer.model, data, q))
        crba_error = max(crba_error, float(np.abs(g.modified_crba(servicer.model, data, q) - reference).max()))
    return {
        "modified_crba_max_abs_error": crba_error,
        "sparsity_pattern_matches_imm": patterns_match,
        "ltl_max_abs_error": ltl_error,
        "ltdl_max_abs_error": ltdl_error,
        "systems_checked": {
            "humanoid_joints_per_limb": list(K_RANGE),  # 1 torso + 4 limbs of k joints
            "chain_joints": [4 * k for k in K_RANGE],  # the un-branched equivalents
            "servicer": True,
        },
        "configurations_per_system": CONFIGURATIONS,
    }


def cost_series() -> dict[str, list[float]]:
    series: dict[str, list[float]] = {key: [] for key in (
        "k", "n_dof", "crba_branched_mp", "crba_branched_ad", "crba_unbranched_mp", "crba_unbranched_ad",
        "fd_crba_branched_mp", "fd_crba_branched_ad", "fd_crba_unbranched_mp", "fd_crba_unbranched_ad",
        "aba_branched_mp", "aba_branched_ad", "aba_unbranched_mp", "aba_unbranched_ad",
    )}  # fmt: skip
    for k in K_RANGE:
        branched, chain = g.humanoid_parents(k), g.chain_parents(4 * k)
        crba_b = g.crba_cost(g.crba_quantities(branched))
        crba_u = g.crba_cost(g.crba_quantities(chain))
        fd_b, fd_u = g.forward_dynamics_cost(branched), g.forward_dynamics_cost(chain)
        aba_b = g.aba_cost(4 * k, g.non_dh_nodes(branched))
        aba_u = g.aba_cost(4 * k, g.non_dh_nodes(chain))
        row = [k, 4 * k + 6, crba_b.mp, crba_b.ad, crba_u.mp, crba_u.ad, fd_b.mp, fd_b.ad, fd_u.mp, fd_u.ad,
               aba_b.mp, aba_b.ad, aba_u.mp, aba_u.ad]  # fmt: skip
        for key, value in zip(series, row, strict=True):
            series[key].append(value)
    return series


def claims(series: dict[str, list[float]]) -> dict[str, object]:
    """The two claims of §3.5, with the operation counts they rest on (numbers only; how they are
    counted is in graph_tools' docstrings and the comments here)."""

    def ratio(a: str, b: str, ad_weight: float, i: int) -> float:
        return (series[f"{a}_mp"][i] + ad_weight * series[f"{a}_ad"][i]) / (
            series[f"{b}_mp"][i] + ad_weight * series[f"{b}_ad"][i]
        )

    count = len(series["k"])
    twice = [series["n_dof"][i] for i in range(count) if ratio("crba_unbranched", "crba_branched", 0.0, i) > 2.0]
    last = count - 1  # n = 30
    # The FD/ABA claim: FD = RNEA(n) + CRBA (eq. 3.24) + LTDL and back-substitution (3D1 + D2 + N mp,
    # 2D1 + D2 ad), ABA = (224n − 30) mp + (205n − 37) ad + (66 mp + 57 ad) per non-DH node; n mobile
    # joints; D1, D2 and N on the scalar JSIM tree, whose floating base is six chained virtual joints.
    # Counted again with the floating base as one node of the JSIM tree (not six joints): D2 is smaller.
    k = int(series["k"][last])
    parents = g.humanoid_parents(k)
    quantities = g.crba_quantities(parents)
    n = 4 * k
    depth = g.ancestor_counts(g.path_matrix(g.scalar_parents(parents)))  # as graph_tools.ltdl_cost counts
    d2_one_node = _d2_one_node(parents)
    inverse_one_node = g.Operations(3 * quantities.d1 + d2_one_node + n, 2 * quantities.d1 + d2_one_node)
    fd_one_node = g.rnea_cost(n) + g.crba_cost(quantities) + inverse_one_node
    fd = g.forward_dynamics_cost(parents)
    aba = g.aba_cost(n, g.non_dh_nodes(parents))

    def operations(cost: g.Operations) -> dict[str, int]:
        return {"mp": cost.mp, "ad": cost.ad}

    return {
        "crba_twice_as_fast_on_branched_from_n": {
            "thesis": 22,
            "ours": min(twice) if twice else None,
            "n_dof": series["n_dof"],
            "ratio_unbranched_over_branched_at_each_n": [
                round(ratio("crba_unbranched", "crba_branched", 0.0, i), 4) for i in range(count)
            ],
            # mp only, eq. 3.24 with the closed forms 3.29/3.30: (160k² + 120k − 18)/(40k² + 168k + 27).
            "closed_form_ratio_at_each_n": [
                round((160 * j**2 + 120 * j - 18) / (40 * j**2 + 168 * j + 27), 4) for j in map(int, series["k"])
            ],
        },
        "fd_crba_vs_aba_branched_at_n30": {
            "thesis": {"ad_eq_mp": 1.14, "ad_zero": 1.17},
            "ours": {
                "ad_eq_mp": round(ratio("fd_crba_branched", "aba_branched", 1.0, last), 4),
                "ad_zero": round(ratio("fd_crba_branched", "aba_branched", 0.0, last), 4),
            },
            "ours_base_as_one_node": {
                "ad_eq_mp": round(fd_one_node.total(1.0) / aba.total(1.0), 4),
                "ad_zero": round(fd_one_node.total(0.0) / aba.total(0.0), 4),
            },
            "mobile_joints": n,
            "non_dh_nodes": g.non_dh_nodes(parents),
            "ltdl_nodes": len(depth),
            "ltdl_d1": int(sum(depth - 1)),
            "ltdl_d2": int(sum(depth * (depth - 1) // 2)),
            "ltdl_d1_base_as_one_node": quantities.d1,
            "ltdl_d2_base_as_one_node": d2_one_node,
            "operations": {
                "fd_crba": operations(fd),
                "fd_crba_base_as_one_node": operations(fd_one_node),
                "aba": operations(aba),
            },
        },
    }


def _d2_one_node(parents: Sequence[int]) -> int:
    """Eq. 3.26 on the augmented tree (the base as one node)."""
    depth = g.ancestor_counts(g.augmented_path_matrix(g.path_matrix(parents)))
    return int(sum(d * (d - 1) / 2 for d in depth))


def plot(series: dict[str, list[float]], out: Path) -> list[str]:
    plt = pyplot()

    n = series["n_dof"]
    figure, axes = plt.subplots(figsize=(7, 4.5))
    for key, label, style in (
        ("crba_branched_mp", "CRBA, branched", "o-"), ("crba_unbranched_mp", "CRBA, un-branched", "s-"),
        ("aba_branched_mp", "ABA, branched", "o--"), ("aba_unbranched_mp", "ABA, un-branched", "s--"),
        ("fd_crba_branched_mp", "CRBA-based FD, branched", "^-"),
    ):  # fmt: skip
        axes.plot(n, series[key], style, label=label)
    axes.set_xlabel("degrees of freedom n (4k + 6)")
    axes.set_ylabel("multiplications (#ad = 0)")
    axes.set_title("Operation counts (thesis Fig. 3.6)")
    axes.grid(True, alpha=0.3)
    axes.legend()
    first = save_figure(figure, out / "fig_3_6_operations.png", 120)

    figure, axes = plt.subplots(figsize=(7, 4.5))
    mp = np.array
    axes.plot(n, mp(series["crba_unbranched_mp"]) / mp(series["crba_branched_mp"]), "o-",
              label="CRBA un-branched / branched")  # fmt: skip
    axes.plot(n, mp(series["fd_crba_unbranched_mp"]) / mp(series["aba_unbranched_mp"]), "s-",
              label="CRBA-FD / ABA, un-branched")  # fmt: skip
    axes.plot(n, mp(series["fd_crba_branched_mp"]) / mp(series["aba_branched_mp"]), "^-",
              label="CRBA-FD / ABA, branched")  # fmt: skip
    axes.axhline(2.0, color="gray", lw=0.8, ls=":")
    axes.axhline(1.0, color="gray", lw=0.8, ls=":")
    axes.set_xlabel("degrees of freedom n (4k + 6)")
    axes.set_ylabel("cost ratio (#ad = 0)")
    axes.set_title("Cost ratios (thesis Fig. 3.7)")
    axes.grid(True, alpha=0.3)
    axes.legend()
    second = save_figure(figure, out / "fig_3_7_cost_ratios.png", 120)
    return [first.name, second.name]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Reproduce thesis §3.5: CRBA/ABA operation counts.")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    print("checking the modified CRBA, the IMM sparsity and LTL/LTDL on random configurations...", flush=True)
    metrics = check_algorithms(np.random.default_rng(args.seed))
    series = cost_series()
    metrics["series"] = series
    metrics["claims"] = claims(series)
    metrics["figures"] = plot(series, args.out)
    write_metrics(args.out, metrics)
    c = metrics["claims"]
    print(f"modified CRBA vs pinocchio.crba: max |error| = {metrics['modified_crba_max_abs_error']:.2e}")
    print(f"JSIM zero pattern equals the IMM's: {metrics['sparsity_pattern_matches_imm']}")
    print(f"LTL / LTDL max |error|: {metrics['ltl_max_abs_error']:.2e} / {metrics['ltdl_max_abs_error']:.2e}")
    twice = c["crba_twice_as_fast_on_branched_from_n"]
    print(f"CRBA more than twice as fast on the branched system from n = {twice['ours']} (thesis: 22)")
    fd = c["fd_crba_vs_aba_branched_at_n30"]
    print(
        f"CRBA-based FD / ABA, branched, n = 30: {fd['ours']['ad_eq_mp']:.3f} (ad = mp), "
        f"{fd['ours']['ad_zero']:.3f} (ad = 0); thesis 1.14 / 1.17"
    )
    print(f"wrote {args.out / 'metrics.json'} and {', '.join(metrics['figures'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
