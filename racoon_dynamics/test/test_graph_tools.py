"""Chapter 3's graph tools against the thesis's own examples and against Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics import graph_tools as g

FIGURE_3_1 = [0, 1, 2, 2, 0, 5, 6, 5, 8, 8]  # the general kinematic tree of Fig. 3.1


def symmetric(upper: np.ndarray) -> np.ndarray:
    return np.triu(upper) + np.triu(upper, 1).T


def test_path_matrix_of_figure_3_1_and_back() -> None:
    path = g.path_matrix(FIGURE_3_1)
    assert np.all(np.triu(path) == path)  # upper triangular
    assert path[0, 3] == -1 and path[1, 3] == -1 and path[2, 3] == 0  # 4's path is 1 → 2 → 4
    assert path[4, 9] == -1 and path[0, 9] == 0  # 10 hangs on 5, not on 1
    assert g.parents_from_path_matrix(path) == FIGURE_3_1
    assert g.offspring_counts(path).tolist() == [4, 3, 1, 1, 6, 2, 1, 3, 1, 1]
    assert g.ancestor_counts(path).tolist() == [1, 2, 3, 3, 1, 2, 3, 2, 3, 3]


def test_bad_parent_arrays_are_refused() -> None:
    with pytest.raises(ValueError, match="0 ≤ λ"):
        g.path_matrix([0, 2])


def test_the_imm_is_t_t_transpose_as_the_thesis_uses_it() -> None:
    path = g.path_matrix(FIGURE_3_1)
    imm = g.inertia_mapping_matrix(path)
    assert np.array_equal(np.diag(imm), g.offspring_counts(path))  # M_ii = n_ν(i), §3.3.3
    assert imm[2, 3] == 0 and imm[1, 3] == 1  # siblings 3, 4: a branch-induced zero
    printed = path.T @ path  # eq. 3.14 as printed: counts common ancestors
    assert printed[2, 3] == 2  # not zero for the siblings: not the JSIM's pattern
    augmented = g.augmented_inertia_mapping_matrix(path)
    assert augmented[0, 0] == len(FIGURE_3_1) + 1  # M*_11 = n + 1, §3.3.3


def test_modified_crba_equals_pinocchio_on_the_humanoid_and_the_servicer(servicer) -> None:
    rng = np.random.default_rng(5)
    for model in (g.build_tree_model(g.humanoid_parents(3), seed=2), servicer.model):
        data = model.createData()
        for _ in range(5):
            q = pin.integrate(model, pin.neutral(model), rng.normal(size=model.nv))
            expected = symmetric(pin.crba(model, data, q))
            assert np.abs(g.modified_crba(model, data, q) - expected).max() < 1e-9


def test_the_jsim_zero_pattern_is_the_imm_zero_pattern() -> None:
    parents = g.humanoid_parents(2)
    model = g.build_tree_model(parents, seed=4)
    data = model.createData()
    jsim = symmetric(pin.crba(model, data, pin.integrate(model, pin.neutral(model), np.ones(model.nv))))
    scalar_path = g.path_matrix(g.scalar_parents(parents))
    imm = g.inertia_mapping_matrix(scalar_path)
    mobile = np.abs(jsim[6:, 6:]) > 1e-12
    assert np.array_equal(mobile, imm[6:, 6:] != 0)
    assert np.count_nonzero(~mobile) == 2 * 2 * 2 * 2 * 3  # limb-to-limb blocks: 12 pairs of 2x2 zeros


def test_ltl_and_ltdl_factorise_without_fill_in() -> None:
    parents = g.humanoid_parents(3)
    model = g.build_tree_model(parents, seed=6)
    data = model.createData()
    jsim = symmetric(pin.crba(model, data, pin.integrate(model, pin.neutral(model), np.ones(model.nv))))
    scalar = g.scalar_parents(parents)
    pattern = g.path_matrix(scalar).T != 0  # lower triangle: (k, ancestor of k)
    lower = g.ltl(jsim, scalar)
    assert np.abs(lower.T @ lower - jsim).max() < 1e-9
    assert np.all(lower[~pattern] == 0.0)
    unit_lower, diagonal = g.ltdl(jsim, scalar)
    assert np.abs(unit_lower.T @ diagonal @ unit_lower - jsim).max() < 1e-9
    assert np.all(unit_lower[~pattern] == 0.0) and np.all(np.diag(unit_lower) == 1.0)


@pytest.mark.parametrize("k", range(1, 7))
def test_d_quantities_match_eq_3_29_and_3_30(k: int) -> None:
    for parents, branched in ((g.humanoid_parents(k), True), (g.chain_parents(4 * k), False)):
        ours = g.crba_quantities(parents)
        printed = g.closed_form_quantities(k, branched)
        for name in ("d0", "d1", "d0a", "d1a", "d0b", "d1b", "d0c", "d1c"):
            assert getattr(ours, name) == getattr(printed, name), (k, branched, name)


@pytest.mark.parametrize("k", range(1, 7))
def test_crba_cost_matches_the_printed_polynomials(k: int) -> None:
    humanoid = g.crba_cost(g.crba_quantities(g.humanoid_parents(k)))
    chain = g.crba_cost(g.crba_quantities(g.chain_parents(4 * k)))
    assert (humanoid.mp, humanoid.ad) == (40 * k * k + 168 * k + 27, 24 * k * k + 206 * k + 24)
    assert (chain.mp, chain.ad) == (160 * k * k + 120 * k - 18, 96 * k * k + 164 * k - 21)


def test_d2_of_a_chain_is_dense_and_of_a_star_is_zero() -> None:
    # Eq. 3.26 on a fixed base: D2 = (n³ − n)/6 for an un-branched chain, 0 when all hang on the base.
    depth_chain = g.ancestor_counts(g.path_matrix(g.chain_parents(6)))
    assert sum(d * (d - 1) / 2 for d in depth_chain) == (6**3 - 6) / 6
    depth_star = g.ancestor_counts(g.path_matrix([0] * 6))
    assert sum(d * (d - 1) / 2 for d in depth_star) == 0
    assert g.non_dh_nodes(g.humanoid_parents(3)) == 3 and g.non_dh_nodes(g.chain_parents(5)) == 0
