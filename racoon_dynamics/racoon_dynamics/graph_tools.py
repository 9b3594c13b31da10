"""Chapter 3's graph tools: path matrix, inertia mapping matrix, modified CRBA, sparse LTL/LTDL, cost formulas.

Numbering is depth-first (§3.1): bodies 1..n, the base is 0, and ``parents[i-1] = λ(i) < i``.

Conventions, and one correction of the thesis's text:

- Path matrix T (eq. 3.1): ``T[i, j] = -1`` when joint i lies on the path from the base to body j
  (i is j or an ancestor of j), else 0. T is upper triangular.
- Inertia mapping matrix: eq. 3.14 prints M = TᵀT, but everything the thesis then says of M —
  M_ii = n_ν(i), the offspring count (§3.3.3); M*_11 = n + 1 (§3.3.3); M_ij = 0 exactly where the
  JSIM has a branch-induced zero (§3.4.1); "M = TTᵀ" (§3.4.3) — holds for **M = T Tᵀ**, whose
  entry (i, j) counts the bodies that descend from both i and j. TᵀT counts common ancestors
  instead and is dense on a floating base. This module uses M = T Tᵀ (checked in the tests).
- Floating base: the augmented T* and M* of eqs. 3.15–3.16 treat the base as one node (index 0
  here). The scalar JSIM's own tree, used by the factorisations, models the base as six chained
  virtual joints (Featherstone 2008, §9.2), ``scalar_parents``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

# --- eq. 3.1, 3.14–3.16 ----------------------------------------------------------------------------


def validate_parents(parents: Sequence[int]) -> None:
    for index, parent in enumerate(parents, start=1):
        if not 0 <= parent < index:
            raise ValueError(f"λ({index}) = {parent}: depth-first numbering needs 0 ≤ λ(i) < i")


def path_matrix(parents: Sequence[int]) -> np.ndarray:
    """T of eq. 3.1 from the parent array λ (n × n, rows: joints, columns: bodies)."""
    validate_parents(parents)
    n = len(parents)
    path = np.zeros((n, n))
    for body in range(1, n + 1):
        joint = body
        while joint != 0:
            path[joint - 1, body - 1] = -1.0
            joint = parents[joint - 1]
    return path


def parents_from_path_matrix(path: np.ndarray) -> list[int]:
    """λ back from T: the parent of body j is its nearest ancestor, the largest i < j with T_ij ≠ 0."""
    n = path.shape[0]
    parents = []
    for body in range(n):
        ancestors = [i for i in range(body) if path[i, body] != 0.0]
        parents.append(ancestors[-1] + 1 if ancestors else 0)
    return parents


def inertia_mapping_matrix(path: np.ndarray) -> np.ndarray:
    """M = T Tᵀ (see the module docstring for why not the printed TᵀT of eq. 3.14)."""
    return path @ path.T


def augmented_path_matrix(path: np.ndarray) -> np.ndarray:
    """T* of eq. 3.15: the floating base as node 0, the ancestor of every body."""
    n = path.shape[0]
    augmented = np.zeros((n + 1, n + 1))
    augmented[0, 0] = -1.0
    augmented[0, 1:] = -1.0
    augmented[1:, 1:] = path
    return augmented


def augmented_inertia_mapping_matrix(path: np.ndarray) -> np.ndarray:
    """M* of eq. 3.16 (with M* = T* T*ᵀ, so that M*_11 = n + 1 as the thesis states)."""
    augmented = augmented_path_matrix(path)
    return augmented @ augmented.T


def offspring_counts(path: np.ndarray) -> np.ndarray:
    """n_ν(i) = Σ_j |T_ij| (§3.1): body i and its descendants."""
    return np.abs(path).sum(axis=1)


def ancestor_counts(path: np.ndarray) -> np.ndarray:
    """n_λ(i) = Σ_j |T_ji| (§3.1): body i and its ancestors up to the base."""
    return np.abs(path).sum(axis=0)


def scalar_parents(parents: Sequence[int], floating_base: bool = True) -> list[int]:
    """The parent array of the scalar JSIM: six chained virtual base joints, then the tree."""
    if not floating_base:
        return list(parents)
    return [0, 1, 2, 3, 4, 5] + [p + 6 if p else 6 for p in parents]


# --- Table 3.1: modified CRBA --------------------------------------------------------------------


def motion_subspace(data: pin.Data, joint: int) -> np.ndarray:
    """s_i of eq. 3.18 in the joint's frame, as a 6 × nv_i matrix."""
    return np.asarray(data.joints[joint].S).reshape(6, -1)


def modified_crba(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """The JSIM of a free-flyer (or fixed-base) Pinocchio model by the modified CRBA of Table 3.1.

    Composite inertias by the recursion of eq. 3.5; for each joint i, the spatial force
    f̄_i = H̃_i s_i is carried inward (f̄_λ(j) = ^jX_λ(j)ᵀ f̄_j, eq. 3.18) and gives
    (H_m)_ij = s_jᵀ f̄_j only where M_ij ≠ 0 — every other entry is a branch-induced zero and is
    never computed. The base block is H_b = H̃_0 and the coupling (H_bm)_i = ^0X_iᵀ f̄_i.
    Pinocchio supplies the spatial algebra (placements, inertias, motion subspaces).
    """
    pin.forwardKinematics(model, data, q)
    parents = list(model.parents)
    composite = [pin.Inertia(model.inertias[j]) for j in range(model.njoints)]
    for j in range(model.njoints - 1, 0, -1):  # eq. 3.5, outer bodies first
        if parents[j] > 0:
            composite[parents[j]] += data.liMi[j].act(composite[j])
    inertia = np.zeros((model.nv, model.nv))
    # Which joints are ancestors-or-self of which (the path matrix, on Pinocchio's joint tree).
    for i in range(model.njoints - 1, 0, -1):
        joint = model.joints[i]
        subspace_i = motion_subspace(data, i)
        forces = composite[i].matrix() @ subspace_i  # f̄_i = H̃_i s_i, 6 x nv_i, in frame i
        inertia[joint.idx_v : joint.idx_v + joint.nv, joint.idx_v : joint.idx_v + joint.nv] = subspace_i.T @ forces
        j = i
        while parents[j] > 0:
            forces = data.liMi[j].toDualActionMatrix() @ forces  # f̄_λ(j) = ^jX_λ(j)ᵀ f̄_j
            j = parents[j]
            other = model.joints[j]
            block = motion_subspace(data, j).T @ forces
            inertia[other.idx_v : other.idx_v + other.nv, joint.idx_v : joint.idx_v + joint.nv] = block
            inertia[joint.idx_v : joint.idx_v + joint.nv, other.idx_v : other.idx_v + other.nv] = block.T
    return inertia


# --- Table 3.3: sparse LTL and LTDL --------------------------------------------------------------


def ltl(inertia: np.ndarray, parents: Sequence[int]) -> np.ndarray:
    """Lower-triangular L with H = LᵀL, visiting only ancestor entries (Table 3.3, no fill-in)."""
    h = np.array(inertia, dtype=float)
    n = h.shape[0]
    for k in range(n, 0, -1):
        h[k - 1, k - 1] = math.sqrt(h[k - 1, k - 1])
        i = parents[k - 1]
        while i != 0:
            h[k - 1, i - 1] /= h[k - 1, k - 1]
            i = parents[i - 1]
        i = parents[k - 1]
        while i != 0:
            j = i
            while j != 0:
                h[i - 1, j - 1] -= h[k - 1, i - 1] * h[k - 1, j - 1]
                j = parents[j - 1]
            i = parents[i - 1]
    return _lower_on_tree(h, parents)


def ltdl(inertia: np.ndarray, parents: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Unit lower-triangular L and diagonal D with H = LᵀDL (Table 3.3, no fill-in)."""
    h = np.array(inertia, dtype=float)
    n = h.shape[0]
    for k in range(n, 0, -1):
        i = parents[k - 1]
        while i != 0:
            a = h[k - 1, i - 1] / h[k - 1, k - 1]
            j = i
            while j != 0:
                h[i - 1, j - 1] -= a * h[k - 1, j - 1]
                j = parents[j - 1]
            h[k - 1, i - 1] = a
            i = parents[i - 1]
    diagonal = np.diag(np.diag(h))
    lower = _lower_on_tree(h, parents)
    np.fill_diagonal(lower, 1.0)
    return lower, diagonal


def _lower_on_tree(h: np.ndarray, parents: Sequence[int]) -> np.ndarray:
    """Keep the diagonal and the (k, ancestor-of-k) entries: the factor's whole sparsity pattern."""
    lower = np.zeros_like(h)
    for k in range(1, h.shape[0] + 1):
        lower[k - 1, k - 1] = h[k - 1, k - 1]
        i = parents[k - 1]
        while i != 0:
            lower[k - 1, i - 1] = h[k - 1, i - 1]
            i = parents[i - 1]
    return lower


# --- eq. 3.19–3.30: operation counts ---------------------------------------------------------------


@dataclass(frozen=True)
class Operations:
    """A cost as multiplications and additions (subtractions count as additions)."""

    mp: int
    ad: int

    def __add__(self, other: Operations) -> Operations:
        return Operations(self.mp + other.mp, self.ad + other.ad)

    def total(self, ad_weight: float) -> float:
        """mp + ad_weight · ad: ``ad_weight`` 1 is the thesis's "ad = mp", 0 its "ad = 0"."""
        return self.mp + ad_weight * self.ad


# Table 3.2 and §3.4.2: ca = 10 ad; ct and vt per node type (a: DH, b: non-DH, c: saving).
CA = Operations(0, 10)
CT = {"a": Operations(32, 33), "b": Operations(47, 48), "c": Operations(18, 21)}
VT = {"a": Operations(20, 12), "b": Operations(24, 18), "c": Operations(12, 8)}


@dataclass(frozen=True)
class CrbaQuantities:
    """D_0, D_0a, …, D_1c of eq. 3.25 and D_2 of eq. 3.26."""

    d0: int
    d1: int
    d0a: int
    d1a: int
    d0b: int
    d1b: int
    d0c: int
    d1c: int
    d2: int


def crba_quantities(parents: Sequence[int]) -> CrbaQuantities:
    """Eq. 3.25 evaluated on the augmented T* and M* of the floating-base tree (as §3.5 does)."""
    t = augmented_path_matrix(path_matrix(parents))
    m = t @ t.T
    n1 = t.shape[0]  # n + 1 nodes, base first
    super_t = sum(abs(t[i, i + 1]) for i in range(n1 - 1))
    super_m = sum(m[i, i + 1] for i in range(n1 - 1))
    d1 = int(sum(m[i, i] for i in range(1, n1)))
    d0a = int(super_t)
    d0b = int(m[0, 0] - 1 - super_t)
    d1a = int(super_m)
    d1c = int(max(m[i, i] for i in range(1, n1)))
    depth = ancestor_counts(path_matrix(scalar_parents(parents)))
    d2 = int(sum(d * (d - 1) / 2 for d in depth))  # eq. 3.26 on the scalar JSIM's tree
    return CrbaQuantities(d0a + d0b, d1, d0a, d1a, d0b, d1 - d1a, 1, d1c, d2)


def crba_cost(quantities: CrbaQuantities) -> Operations:
    """Eq. 3.23/3.24: K_CRBA with DH, non-DH and floating-base-saving nodes."""
    q = quantities
    ca = CA
    cost = Operations(0, 0)
    for count, op in (
        (q.d0a, ca + CT["a"]), (q.d1a, VT["a"]), (q.d0b, ca + CT["b"]), (q.d1b, VT["b"]),
        (-q.d0c, CT["c"]), (-q.d1c, VT["c"]),
    ):  # fmt: skip
        cost = cost + Operations(count * op.mp, count * op.ad)
    return cost


def ltdl_cost(parents: Sequence[int]) -> Operations:
    """Eq. 3.28 plus the LTDL back-substitution (§3.4.3), with div counted as mp (§3.5)."""
    depth = ancestor_counts(path_matrix(scalar_parents(parents)))
    n = len(depth)
    d1 = int(sum(depth - 1))
    d2 = int(sum(d * (d - 1) / 2 for d in depth))
    factorisation = Operations(d1 + d2, d2)
    back_substitution = Operations(n + 2 * d1, 2 * d1)
    return factorisation + back_substitution


def ltl_cost(parents: Sequence[int], sqrt_cost: int = 1) -> Operations:
    """Eq. 3.27 plus the LTL back-substitution, sqrt and div counted as mp."""
    depth = ancestor_counts(path_matrix(scalar_parents(parents)))
    n = len(depth)
    d1 = int(sum(depth - 1))
    d2 = int(sum(d * (d - 1) / 2 for d in depth))
    return Operations(n * sqrt_cost + d1 + d2, d2) + Operations(2 * n + 2 * d1, 2 * d1)


def rnea_cost(n: int) -> Operations:
    """Balafoutis and Patel (1989), as §3.5 uses it: (93n − 69) mp, (81n − 66) ad."""
    return Operations(93 * n - 69, 81 * n - 66)


def aba_cost(n: int, non_dh_nodes: int = 0) -> Operations:
    """McMillan et al. (1995), floating-base chain, plus (66 mp + 57 ad) per non-DH node (§3.5)."""
    return Operations(224 * n - 30 + 66 * non_dh_nodes, 205 * n - 37 + 57 * non_dh_nodes)


def non_dh_nodes(parents: Sequence[int]) -> int:
    """Eq. 3.21 on the augmented tree: nodes with more than one child lose the DH benefit."""
    t = augmented_path_matrix(path_matrix(parents))
    return t.shape[0] - 1 - int(sum(abs(t[i, i + 1]) for i in range(t.shape[0] - 1)))


def forward_dynamics_cost(parents: Sequence[int]) -> Operations:
    """CRBA-based forward dynamics: RNEA for c, CRBA for H, sparse LTDL and back-substitution."""
    n = len(parents)
    return rnea_cost(n) + crba_cost(crba_quantities(parents)) + ltdl_cost(parents)


# --- §3.5's two systems ---------------------------------------------------------------------------


def humanoid_parents(k: int) -> list[int]:
    """1 torso (the floating base) with 4 limbs of k joints, depth-first numbered."""
    parents = []
    for limb in range(4):
        for j in range(k):
            parents.append(0 if j == 0 else limb * k + j)
    return parents


def chain_parents(n: int) -> list[int]:
    return list(range(n))


def closed_form_quantities(k: int, branched: bool) -> CrbaQuantities:
    """Eqs. 3.29 (branched) and 3.30 (un-branched) as printed; D_2 is not printed there."""
    if branched:
        return CrbaQuantities(4 * k, 2 * k * (k + 1), 4 * k - 3, 2 * k * k - k, 3, 3 * k, 1, k, -1)
    return CrbaQuantities(4 * k, 2 * k * (4 * k + 1), 4 * k, 2 * k * (4 * k + 1), 0, 0, 1, 4 * k, -1)


def build_tree_model(parents: Sequence[int], seed: int = 0, floating_base: bool = True) -> pin.Model:
    """A Pinocchio model of a tree: revolute joints about random axes, random links and inertias.

    Random ("general geometry, general inertia parameters", §3.4.2) so that no JSIM entry is
    zero by accident: every zero is then branch-induced.
    """
    validate_parents(parents)
    rng = np.random.default_rng(seed)
    model = pin.Model()
    model.gravity.linear[:] = 0.0
    root = 0
    if floating_base:
        root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
        model.appendBodyToJoint(root, pin.Inertia.FromBox(20.0, 0.4, 0.3, 0.6), pin.SE3.Identity())
    joint_ids = [root]
    for index, parent in enumerate(parents, start=1):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-0.3, 0.3, 3))
        joint = model.addJoint(joint_ids[parent], pin.JointModelRevoluteUnaligned(axis), placement, f"joint_{index}")
        inertia = pin.Inertia.Random()
        inertia.mass = float(rng.uniform(0.5, 3.0))
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        joint_ids.append(joint)
    return model
