"""The QP with prioritised constraints (thesis §5.4, eq. 5.52–5.54 and its six steps).

Problem: min ½ zᵀPz + qᵀz subject to sets of linear inequalities G z ≤ g, each set labelled with
its class (torque, joint limits, collision, singularity …), hard or soft, and a priority. The
six steps of §5.4.2:

1. solve with the hard sets only; if that is infeasible, go to 2, else to 3;
2. if an exact LP still finds a point meeting every hard row (the solver failed, not the problem),
   return that point (``hard_feasible_point``); else keep only the hard rows of the current step (no
   prediction); if still infeasible, take the unconstrained optimum and let the caller clip it into
   the hard limits (``fallback``);
3. solve with every set as hard; done if feasible;
4. add the soft sets one priority at a time until the first k that cannot be met;
5. compute the least slack s ≥ 0 (min ‖s‖²) that makes S_k … S_ns feasible beside the hard sets
   and S_1 … S_{k−1};
6. solve the original cost with those sets relaxed by s.

It always returns a control. Solvers, behind the same function: DAQP (a dual active-set method
with recursive LDLᵀ updates, made for small dense MPC QPs; warm-started from the previous period's
active set), ProxQP (dense, PrimalDualLDLT, warm-started from the previous solution when the size
allows) and Hildreth's procedure (§5.4.1, the thesis's solver). Each can be wrapped in
``WorkingSet`` (constraint screening), which gives the same solution while handing the solver only
the rows that bind.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import daqp
import numpy as np
from proxsuite import proxqp
from scipy.optimize import linprog

INFINITY = 1e20
FEASIBILITY_TOLERANCE = 1e-7
# HiGHS's simplex iterations for a feasibility check: bounded work, and the same verdict on any machine
# (a time limit would make a lockstep run depend on the load). The NMPC's hard sets need ~100 here.
LP_ITERATION_LIMIT = 2000


@dataclass(frozen=True)
class ConstraintSet:
    name: str  # the constraint class, e.g. "torque", "joint_limits", "collision", "singularity"
    matrix: np.ndarray  # G, m × nz
    upper: np.ndarray  # g, m
    hard: bool
    priority: int = 0  # soft sets: lower number = more important
    current_step: np.ndarray | None = None  # rows that constrain the current sample (step 2)

    @property
    def rows(self) -> int:
        return self.matrix.shape[0]


@dataclass
class SolveOutcome:
    solution: np.ndarray
    feasible: bool
    iterations: int
    status: str
    multipliers: np.ndarray | None = None  # λ of eq. 5.52 for G z ≤ g
    proven_infeasible: bool = False  # the exact LP (HiGHS) proved G z ≤ g infeasible


# What a QPResult's status means for the control it gives (ControllerStatus's QP_* classes): the
# solution met every set; soft sets were relaxed (or only the current step's hard rows kept); the solver
# gave up and a point meeting the hard rows was taken; nothing usable (the clipped optimum); a controller
# without a QP (Diagnostics.qp_status "not_used": the RMAC).
QP_OUTCOMES = ("solved", "relaxed", "max_iterations", "failed", "not_used")
QP_OUTCOME_OF_STATUS = {
    "solved": "solved",
    "relaxed": "relaxed",
    "current_step_only": "relaxed",
    "hard_feasible_point": "max_iterations",
    "fallback": "failed",
    "not_used": "not_used",
}


def qp_outcome(status: str) -> str:
    """The outcome class of a QPResult's (or Diagnostics') status; an unknown one reads as the solver having
    given up, the cautious reading."""
    return QP_OUTCOME_OF_STATUS.get(status, "max_iterations")


@dataclass
class QPResult:
    solution: np.ndarray
    status: str  # solved | relaxed | hard_feasible_point | current_step_only | fallback
    relaxed: list[str] = field(default_factory=list)  # names of the soft sets relaxed in step 5
    slack: dict[str, float] = field(default_factory=dict)  # their largest slack
    iterations: int = 0
    solves: int = 0
    solve_time_ms: float = 0.0
    active: dict[str, int] = field(default_factory=dict)  # binding rows per class


def _stack(sets: Sequence[ConstraintSet], size: int) -> tuple[np.ndarray, np.ndarray]:
    if not sets:
        return np.zeros((0, size)), np.zeros(0)
    return np.vstack([s.matrix for s in sets]), np.concatenate([s.upper for s in sets])


def relaxed_by(constraint_set: ConstraintSet, slack: np.ndarray) -> ConstraintSet:
    """The soft set ``G z ≤ g + s`` of step 6. The slack belongs to this one set, never to its class:
    a hard set of the same class (the security zone's dampers, §5.3) keeps its bound."""
    if constraint_set.hard:
        raise ValueError(f"the hard set {constraint_set.name!r} cannot be relaxed")
    return replace(constraint_set, upper=constraint_set.upper + slack)


def _feasibility_lp(g: np.ndarray, upper: np.ndarray) -> object:
    """HiGHS on min 0 s.t. G z ≤ g, stopped after ``LP_ITERATION_LIMIT`` iterations (then undecided, status 1)."""
    return linprog(np.zeros(g.shape[1]), A_ub=g, b_ub=upper, bounds=(None, None), method="highs",
                   options={"maxiter": LP_ITERATION_LIMIT})  # fmt: skip


def feasible_point(g: np.ndarray, upper: np.ndarray) -> np.ndarray | None:
    """A z meeting every row of G z ≤ g, found by an exact LP (HiGHS); None when the rows are proven
    infeasible or HiGHS could not decide within its iterations."""
    outcome = _feasibility_lp(g, upper)
    return np.asarray(outcome.x) if outcome.status == 0 else None


def rows_feasible(g: np.ndarray, upper: np.ndarray) -> bool:
    """False only when HiGHS proves G z ≤ g infeasible (its status 2); an undecided LP (out of iterations)
    counts as feasible, so that a solver's own verdict is not overruled by a guess."""
    return bool(_feasibility_lp(g, upper).status != 2)


class _UnconstrainedOptimum:
    """z* = −P⁻¹q, with P⁻¹ kept for the last P: the NMPC's Hessian is the same every period (Θ, Q and T
    are constant), and each solve of a step asks for it again (the screening, then its solver). P is
    copied, so a caller changing it in place is seen. One per process, not thread-safe: the OBDH solves
    its QPs on one thread (campaign workers are processes)."""

    def __init__(self) -> None:
        self._hessian = np.zeros((0, 0))
        self._inverse = np.zeros((0, 0))

    def __call__(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        if p.shape != self._hessian.shape or not np.array_equal(p, self._hessian):
            self._hessian, self._inverse = p.copy(), np.linalg.inv(p)
        return -(self._inverse @ q)


unconstrained_optimum = _UnconstrainedOptimum()


def free_answer(p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome | None:
    """The unconstrained optimum when it meets every row (most NMPC steps touch no constraint: it answers
    them exactly), else None: a solver is needed."""
    free = unconstrained_optimum(p, q)
    if g.shape[0] == 0 or np.all(g @ free <= upper):
        return SolveOutcome(free, True, 0, "unconstrained_optimum", np.zeros(g.shape[0]))
    return None


class ProxQPSolver:
    """Dense ProxQP, warm-started from its previous solution when the problem keeps its size."""

    name = "proxqp"

    def __init__(self, eps_abs: float = 1e-9, max_iter: int = 1000) -> None:
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self._previous: dict[tuple[int, int], np.ndarray] = {}

    def solve(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome:
        n, m = p.shape[0], g.shape[0]
        if (free := free_answer(p, q, g, upper)) is not None:
            return free
        key = (n, m)
        problem = self._run(p, q, g, upper, self._previous.get(key))
        status = problem.results.info.status
        iterations = int(problem.results.info.iter)
        proven_infeasible = False
        if status == proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE:
            proven_infeasible = not rows_feasible(g, upper)
            if not proven_infeasible:
                # ProxQP's infeasibility test misfires: in test_qp's property test it called ~2 % of strictly
                # feasible problems infeasible, and the prioritised QP then dropped every hard row. When an
                # exact LP (HiGHS) does not prove the rows infeasible, the problem is solved for its closest
                # feasible problem, which for a feasible one is the problem itself.
                problem = self._run(p, q, g, upper, None, closest_feasible=True)
                status = problem.results.info.status
                iterations += int(problem.results.info.iter)
        x = np.array(problem.results.x)
        solved = status in (
            proxqp.QPSolverOutput.PROXQP_SOLVED,
            proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE,
        )
        feasible = solved and bool(np.all(g @ x <= upper + 1e-6))
        if feasible:
            self._previous[key] = x.copy()
        multipliers = np.maximum(np.array(problem.results.z), 0.0)
        return SolveOutcome(x, feasible, iterations, str(status).rsplit(".", 1)[-1], multipliers, proven_infeasible)

    def _run(
        self,
        p: np.ndarray,
        q: np.ndarray,
        g: np.ndarray,
        upper: np.ndarray,
        warm_start: np.ndarray | None,
        closest_feasible: bool = False,
    ) -> proxqp.dense.QP:
        n, m = p.shape[0], g.shape[0]
        problem = proxqp.dense.QP(
            n, 0, m, False, proxqp.dense.HessianType.Dense, proxqp.dense.DenseBackend.PrimalDualLDLT
        )
        problem.settings.eps_abs = self.eps_abs
        problem.settings.eps_rel = 0.0
        problem.settings.max_iter = self.max_iter
        problem.settings.verbose = False
        # ProxQP's primal/dual residuals alone leave complementarity at ~1e-5 (x stops strictly inside
        # active constraints); the duality-gap test brings the whole KKT residual to ~1e-9.
        problem.settings.check_duality_gap = True
        problem.settings.eps_duality_gap_abs = self.eps_abs
        problem.settings.eps_duality_gap_rel = 0.0
        problem.settings.primal_infeasibility_solving = closest_feasible
        if warm_start is not None:
            problem.settings.initial_guess = proxqp.InitialGuess.WARM_START
        problem.init(p, q, None, None, g, np.full(m, -INFINITY), upper)
        if warm_start is not None:
            problem.solve(warm_start, None, None)
        else:
            problem.solve()
        return problem


# DAQP's exit flags (daqp/include/constants.h): 1 optimal, 2 optimal with a soft constraint violated,
# -1 infeasible, -2 cycling, -3 unbounded, -4 iteration limit, -6 an overdetermined initial active set.
DAQP_OPTIMAL = 1
DAQP_INFEASIBLE = -1
DAQP_OVERDETERMINED_START = -6
DAQP_START_FAULTS = (-2, -4, DAQP_OVERDETERMINED_START)  # cycling, iteration limit, a refused start
DAQP_STATUS = {1: "solved", 2: "soft_optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
               -4: "iteration_limit", -5: "nonconvex", -6: "overdetermined_start"}  # fmt: skip
DAQP_ACTIVE = 1  # a row's ``sense`` bit: in the initial working set


class DAQPSolver:
    """DAQP (Arnström, Bemporad, Axehill 2022): a dual active-set method on the QP's LDP form.

    Every row goes to the solver (it needs no screening: rows it never adds cost it one product each).
    Warm start: the rows active at the previous solution of a problem of the same size form the initial
    working set; a warm solve that cycles, runs out of iterations or has its start refused is solved again
    cold. An infeasible verdict is checked by the exact LP, as ProxQP's is: the prioritised QP's steps must
    not act on a misfire.
    """

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-9, iter_limit: int = 1000) -> None:
        self.primal_tol = primal_tol
        self.iter_limit = iter_limit
        self._previous_active: dict[tuple[int, int], np.ndarray] = {}

    def solve(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome:
        n, m = p.shape[0], g.shape[0]
        if (free := free_answer(p, q, g, upper)) is not None:
            return free
        key = (n, m)
        sense = np.zeros(m, dtype=np.int32)
        start = self._previous_active.get(key)
        if start is not None:
            sense[start] = DAQP_ACTIVE
        x, exitflag, iterations, multipliers = self._run(p, q, g, upper, sense)
        if start is not None and exitflag in DAQP_START_FAULTS:
            # The start may be at fault (DAQP drops a dependent row of an inequality start, so this is rare):
            # solve again cold. An infeasible verdict is the problem's, not the start's.
            x, exitflag, more, multipliers = self._run(p, q, g, upper, np.zeros(m, dtype=np.int32))
            iterations += more
        proven_infeasible = exitflag == DAQP_INFEASIBLE and not rows_feasible(g, upper)
        if exitflag == DAQP_INFEASIBLE and not proven_infeasible:
            # Not seen on the NMPC's QPs nor in 4 000 infeasible verdicts of test_qp's property test; kept
            # so that a misfire can only cost time, never the hard rows (the prioritised QP acts on it).
            return ProxQPSolver(eps_abs=self.primal_tol).solve(p, q, g, upper)
        feasible = exitflag == DAQP_OPTIMAL and bool(np.all(g @ x <= upper + 1e-6))
        if feasible:
            self._previous_active[key] = np.flatnonzero(multipliers > 0.0)
        else:
            multipliers = np.zeros(m)  # a failed solve leaves whatever its workspace held (seen: 4.6e-310)
        status = DAQP_STATUS.get(exitflag, str(exitflag))
        return SolveOutcome(x, feasible, iterations, status, multipliers, proven_infeasible)

    def _run(
        self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray, sense: np.ndarray
    ) -> tuple[np.ndarray, int, int, np.ndarray]:
        # daqp.solve copies A to a contiguous array but reads H, f and the bounds as given: a strided view
        # would be misread, silently.
        p, q, g, upper = (np.ascontiguousarray(a, dtype=np.float64) for a in (p, q, g, upper))
        x, _, exitflag, info = daqp.solve(p, q, g, upper, None, sense, primal_tol=self.primal_tol,
                                          iter_limit=self.iter_limit)  # fmt: skip
        # No lower bounds (DAQP's default, -inf): λ ≥ 0 is the multiplier of G z ≤ g.
        return np.asarray(x), int(exitflag), int(info["iterations"]), np.maximum(np.asarray(info["lam"]), 0.0)


class HildrethSolver:
    """Hildreth's quadratic programming procedure (dual coordinate ascent, thesis §5.4.1)."""

    name = "hildreth"

    def __init__(self, tolerance: float = 1e-13, max_iter: int = 50_000) -> None:
        self.tolerance = tolerance
        self.max_iter = max_iter

    def solve(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome:
        x = unconstrained_optimum(p, q)
        if g.shape[0] == 0 or np.all(g @ x <= upper + FEASIBILITY_TOLERANCE):
            return SolveOutcome(x, True, 0, "unconstrained_optimum")
        if not rows_feasible(g, upper):
            # The procedure cannot tell infeasibility itself (its multipliers grow without bound until
            # max_iter): the exact LP says so at once.
            return SolveOutcome(x, False, 0, "infeasible", np.zeros(g.shape[0]))
        p_inv_gt = np.linalg.solve(p, g.T)
        h = g @ p_inv_gt
        k = upper - g @ x
        multipliers = np.zeros(g.shape[0])
        diagonal = np.diag(h).copy()
        iterations = 0
        for iterations in range(1, self.max_iter + 1):  # noqa: B007 - reported below
            previous = multipliers.copy()
            for i in range(g.shape[0]):
                w = -(k[i] + h[i] @ multipliers - diagonal[i] * multipliers[i]) / diagonal[i]
                multipliers[i] = max(0.0, w)
            if np.linalg.norm(multipliers - previous) <= self.tolerance * max(1.0, np.linalg.norm(multipliers)):
                break
        x = x - p_inv_gt @ multipliers
        feasible = bool(np.all(g @ x <= upper + 1e-6))
        return SolveOutcome(x, feasible, iterations, "solved" if feasible else "infeasible_or_max_iter", multipliers)


class WorkingSet:
    """Constraint screening around an exact QP solver: the same solution, from fewer rows.

    The inner solver first sees only the rows that the unconstrained optimum violates. The rows its
    answer violates are then added, and it solves again, until every row holds. The rows left out
    hold with zero multipliers, so the answer meets the whole problem's KKT conditions. A subset that
    the exact LP proves infeasible ends it (then so is the whole); a subset the solver fails on otherwise is
    decided by the whole problem. The NMPC's QPs have up to 632 rows (joint
    limits over the 20-step horizon), of which a few bind; on them ProxQP takes ~0.2 ms instead of ~1.9.
    """

    def __init__(self, inner: ProxQPSolver | DAQPSolver | HildrethSolver, tolerance: float = 1e-9) -> None:
        self.inner = inner
        self.tolerance = tolerance
        self.name = f"{inner.name}+working_set"

    def solve(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome:
        m = g.shape[0]
        free = unconstrained_optimum(p, q)
        working = np.flatnonzero(g @ free > upper)
        if working.size == 0:
            return SolveOutcome(free, True, 0, "unconstrained_optimum", np.zeros(m))
        iterations = 0
        while True:
            outcome = self.inner.solve(p, q, g[working], upper[working])
            iterations += outcome.iterations
            multipliers = np.zeros(m)
            if outcome.multipliers is not None:
                multipliers[working] = outcome.multipliers
            if outcome.proven_infeasible:
                # Rows proven infeasible (by the exact LP) make the whole infeasible.
                return SolveOutcome(outcome.solution, False, iterations, outcome.status, multipliers, True)
            if not outcome.feasible:
                # A subset can only be infeasible if the whole is, but a solver can fail on a subset
                # (ProxQP's infeasibility test misfires on one it was not warm-started for): the whole decides.
                whole = self.inner.solve(p, q, g, upper)
                return replace(whole, iterations=iterations + whole.iterations)
            violated = np.setdiff1d(np.flatnonzero(g @ outcome.solution > upper + self.tolerance), working)
            if violated.size == 0:
                return SolveOutcome(outcome.solution, True, iterations, outcome.status, multipliers)
            working = np.union1d(working, violated)


Solver = DAQPSolver | ProxQPSolver | HildrethSolver | WorkingSet


def solve_prioritized(p: np.ndarray, q: np.ndarray, sets: Sequence[ConstraintSet], solver: Solver) -> QPResult:
    """The six steps of §5.4.2 (see the module docstring)."""
    started = time.perf_counter()
    size = p.shape[0]
    hard = [s for s in sets if s.hard]
    soft = sorted((s for s in sets if not s.hard), key=lambda s: s.priority)
    solves = iterations = 0

    def attempt(constraint_sets: Sequence[ConstraintSet]) -> SolveOutcome:
        nonlocal solves, iterations
        g, upper = _stack(constraint_sets, size)
        outcome = solver.solve(p, q, g, upper)
        solves += 1
        iterations += outcome.iterations
        return outcome

    def result(
        solution: np.ndarray,
        status: str,
        relaxed: list[str] | None = None,
        slack: dict[str, float] | None = None,
        products: list[np.ndarray] | None = None,  # G z of each set, when known
    ) -> QPResult:
        active: dict[str, int] = {}
        for s, product in zip(sets, products or [s.matrix @ solution for s in sets], strict=True):
            active[s.name] = active.get(s.name, 0) + int(np.count_nonzero(np.abs(product - s.upper) < 1e-6))
        return QPResult(solution, status, relaxed or [], slack or {}, iterations, solves,
                        (time.perf_counter() - started) * 1000.0, active)  # fmt: skip

    # Most NMPC steps: every set holds at the unconstrained optimum, which steps 1 and 3 would return.
    free = unconstrained_optimum(p, q)
    products = [s.matrix @ free for s in sets]
    if all(np.all(product <= s.upper) for s, product in zip(sets, products, strict=True)):
        return result(free, "solved", products=products)
    # Step 1: the hard sets alone.
    hard_only = attempt(hard)
    if not hard_only.feasible:
        # Step 2: the current step's hard rows only.
        current = [
            ConstraintSet(s.name, s.matrix[s.current_step], s.upper[s.current_step], True)
            for s in hard if s.current_step is not None and np.any(s.current_step)
        ]  # fmt: skip
        # The solver may have failed on hard sets that can be met (an iteration limit, a misjudged
        # verdict): then a point that meets them all, never a control that drops them.
        point = feasible_point(*_stack(hard, size)) if hard else None
        if point is not None:
            return result(point, "hard_feasible_point")
        now = attempt(current)
        if now.feasible:
            return result(now.solution, "current_step_only")
        return result(unconstrained_optimum(p, q), "fallback")
    # Step 3: everything as hard.
    if not soft or all(np.all(s.matrix @ hard_only.solution <= s.upper) for s in soft):
        # The hard sets' optimum meets the soft sets too: it is the optimum with them (a tighter problem
        # whose feasible set holds the looser one's optimum has that optimum).
        return result(hard_only.solution, "solved")
    everything = attempt(hard + soft)
    if everything.feasible:
        return result(everything.solution, "solved")
    # Step 4: add the soft sets by priority until one cannot be met.
    kept: list[ConstraintSet] = []
    best = hard_only
    first_unmet = len(soft)
    for position, candidate in enumerate(soft):
        trial = attempt(hard + kept + [candidate])
        if not trial.feasible:
            first_unmet = position
            break
        kept.append(candidate)
        best = trial
    if first_unmet == len(soft):  # pragma: no cover - step 3 would have succeeded
        return result(best.solution, "solved")
    violated = soft[first_unmet:]
    # Step 5: the least slack for the sets that cannot be met (variables z and s ≥ 0).
    slack_sizes = [s.rows for s in violated]
    total_slack = sum(slack_sizes)
    p_slack = np.zeros((size + total_slack, size + total_slack))
    p_slack[:size, :size] = 1e-2 * np.eye(size)  # light regularisation: the slacks matter; keeps Hildreth conditioned
    p_slack[size:, size:] = 2.0 * np.eye(total_slack)
    rows, upper = [], []
    for s in hard + kept:
        rows.append(np.hstack([s.matrix, np.zeros((s.rows, total_slack))]))
        upper.append(s.upper)
    offset = 0
    for s, count in zip(violated, slack_sizes, strict=True):
        selector = np.zeros((count, total_slack))
        selector[:, offset : offset + count] = -np.eye(count)
        rows.append(np.hstack([s.matrix, selector]))
        upper.append(s.upper)
        offset += count
    rows.append(np.hstack([np.zeros((total_slack, size)), -np.eye(total_slack)]))  # s ≥ 0
    upper.append(np.zeros(total_slack))
    slack_problem = solver.solve(p_slack, np.zeros(size + total_slack), np.vstack(rows), np.concatenate(upper))
    solves += 1
    iterations += slack_problem.iterations
    if not slack_problem.feasible:
        return result(best.solution, "relaxed", [s.name for s in violated], {})
    slack = np.maximum(slack_problem.solution[size:], 0.0) + 1e-9
    relaxed_sets = list(map(relaxed_by, violated, np.split(slack, np.cumsum(slack_sizes)[:-1])))
    # Step 6: the original cost with the relaxed sets.
    final = attempt(hard + kept + relaxed_sets)
    solution = final.solution if final.feasible else best.solution
    largest: dict[str, float] = {}
    for s, relaxed_set in zip(violated, relaxed_sets, strict=True):
        largest[s.name] = max(largest.get(s.name, 0.0), float(np.max(relaxed_set.upper - s.upper)))
    relaxed = [name for name, value in largest.items() if value > 1e-6]
    return result(solution, "relaxed", relaxed, largest)


def kkt_residual(
    p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray, x: np.ndarray, multipliers: np.ndarray
) -> float:
    """The natural residual of eq. 5.52 at (x, λ): stationarity ‖Px + q + Gᵀλ‖∞, primal infeasibility,
    and complementarity with dual feasibility as max_i |min(λ_i, g_i − G_i x)|."""
    stationarity = p @ x + q + g.T @ multipliers
    slack = upper - g @ x
    terms = [np.abs(stationarity).max(), np.maximum(-slack, 0.0).max(initial=0.0),
             np.abs(np.minimum(multipliers, slack)).max(initial=0.0)]  # fmt: skip
    return float(max(terms))
