"""The prioritised QP: DAQP and ProxQP against Hildreth, KKT, and a control on every randomised problem."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from racoon_obdh.control import qp
from racoon_obdh.control.qp import (
    ConstraintSet,
    DAQPSolver,
    HildrethSolver,
    ProxQPSolver,
    SolveOutcome,
    WorkingSet,
    kkt_residual,
    relaxed_by,
    solve_prioritized,
)


def random_problem(rng: np.random.Generator, n: int = 10, m: int = 15, feasible: bool = True):
    a = rng.normal(size=(n, n))
    p = a @ a.T + np.eye(n)
    q = rng.normal(size=n)
    g = rng.normal(size=(m, n))
    upper = g @ rng.normal(size=n) + (rng.uniform(0.1, 1.0, m) if feasible else rng.normal(size=m))
    return p, q, g, upper


@pytest.mark.parametrize("exact", [DAQPSolver, ProxQPSolver], ids=["daqp", "proxqp"])
def test_the_solvers_agree_with_hildreth_and_meet_kkt(exact: type[DAQPSolver] | type[ProxQPSolver]) -> None:
    rng = np.random.default_rng(1)
    for _ in range(100):
        p, q, g, upper = random_problem(rng)
        a = exact().solve(p, q, g, upper)
        b = HildrethSolver().solve(p, q, g, upper)
        assert a.feasible and b.feasible
        assert np.abs(a.solution - b.solution).max() <= 1e-4
        assert kkt_residual(p, q, g, upper, a.solution, a.multipliers) <= 1e-6


def test_daqp_warm_starts_from_the_previous_active_set_and_recovers_from_a_bad_one() -> None:
    """The next period's QP has the same rows, a little moved: started from the previous active set,
    DAQP needs fewer iterations, and the same solution."""
    rng = np.random.default_rng(5)
    warm_iterations = cold_iterations = 0
    for _ in range(30):
        p, q, g, upper = random_problem(rng, 6, 40)
        q = 10.0 * q  # many rows bind
        solver = DAQPSolver()
        assert solver.solve(p, q, g, upper).feasible
        moved = q + 1e-3 * rng.normal(size=q.size)
        warm = solver.solve(p, moved, g, upper)
        cold = DAQPSolver().solve(p, moved, g, upper)
        assert warm.feasible and cold.feasible
        assert np.abs(warm.solution - cold.solution).max() <= 1e-9
        warm_iterations += warm.iterations
        cold_iterations += cold.iterations
    assert warm_iterations < cold_iterations


def test_a_warm_daqp_solve_that_fails_is_solved_again_cold(monkeypatch: pytest.MonkeyPatch) -> None:
    """A warm start that runs out of iterations (or cycles, or is refused) is the start's fault: a cold solve
    follows. An infeasible verdict is the problem's: no second solve."""
    starts: list[int] = []
    run = DAQPSolver._run

    def failing_when_warm(
        self: DAQPSolver, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray, sense: np.ndarray
    ) -> tuple[np.ndarray, int, int, np.ndarray]:
        starts.append(int(np.count_nonzero(sense)))
        x, exitflag, iterations, multipliers = run(self, p, q, g, upper, sense)
        return (x, -4, iterations, multipliers) if np.any(sense) else (x, exitflag, iterations, multipliers)

    monkeypatch.setattr(DAQPSolver, "_run", failing_when_warm)
    rng = np.random.default_rng(9)
    p, q, g, upper = random_problem(rng, 6, 40)
    solver = DAQPSolver()
    first = solver.solve(p, 10.0 * q, g, upper)
    assert first.feasible and starts == [0]
    again = solver.solve(p, 10.0 * q, g, upper)
    assert starts[1] > 0 and starts[2] == 0  # warm, then cold
    assert again.feasible and np.abs(again.solution - first.solution).max() <= 1e-12
    starts.clear()

    def counting(
        self: DAQPSolver, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray, sense: np.ndarray
    ) -> tuple[np.ndarray, int, int, np.ndarray]:
        starts.append(int(np.count_nonzero(sense)))
        return run(self, p, q, g, upper, sense)

    monkeypatch.setattr(DAQPSolver, "_run", counting)
    infeasible = [[1.0, 0.0], [-1.0, 0.0]], [1.0, -2.0]
    solver._previous_active[(2, 2)] = np.array([0])
    outcome = solver.solve(np.eye(2), np.array([-3.0, 0.0]), np.array(infeasible[0]), np.array(infeasible[1]))
    assert not outcome.feasible and outcome.proven_infeasible and starts == [1]
    assert np.all(outcome.multipliers == 0.0)  # not DAQP's workspace on a failed solve


def test_a_daqp_infeasible_verdict_the_lp_does_not_confirm_goes_to_proxqp(monkeypatch: pytest.MonkeyPatch) -> None:
    """The prioritised QP acts on an infeasible verdict (it relaxes soft sets, step 2 drops prediction rows):
    a misfire on feasible rows must cost time only."""

    def always_infeasible(*args: object, **kwargs: object) -> tuple:
        return np.zeros(2), 0.0, qp.DAQP_INFEASIBLE, {"iterations": 1, "lam": np.zeros(1)}

    monkeypatch.setattr(qp.daqp, "solve", always_infeasible)
    p, q, g, upper = np.eye(2), np.array([-3.0, 0.0]), np.array([[1.0, 0.0]]), np.array([1.0])
    outcome = DAQPSolver().solve(p, q, g, upper)
    assert outcome.feasible and not outcome.proven_infeasible and outcome.solution[0] == pytest.approx(1.0, abs=1e-6)
    clash = DAQPSolver().solve(p, q, np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([1.0, -2.0]))
    assert not clash.feasible and clash.proven_infeasible  # the LP proves these rows infeasible: the verdict stands


def test_daqp_reads_strided_arrays_as_their_values() -> None:
    rng = np.random.default_rng(11)
    p, q, g, upper = random_problem(rng, 5, 20)
    wide = np.zeros((5, 2))
    wide[:, 1] = 10.0 * q  # a column view: strided
    contiguous = DAQPSolver().solve(p, 10.0 * q, g, upper)
    strided = DAQPSolver().solve(p, wide[:, 1], np.asfortranarray(g), upper)
    assert np.abs(strided.solution - contiguous.solution).max() <= 1e-12


def test_the_unconstrained_optimum_follows_a_hessian_changed_in_place() -> None:
    p, q = np.diag([2.0, 4.0]), np.array([2.0, 4.0])
    assert np.allclose(qp.unconstrained_optimum(p, q), [-1.0, -1.0])
    p[1, 1] = 8.0
    assert np.allclose(qp.unconstrained_optimum(p, q), [-1.0, -0.5])


@pytest.mark.parametrize("solver_name", ["daqp_working_set", "proxqp_working_set"])
def test_the_shortcuts_give_the_optimum_of_every_set(solver_name: str) -> None:
    """When every set holds at the unconstrained optimum, or the hard sets' optimum meets the soft sets, the
    six steps stop early: the answer is still the optimum of the problem with every set (its KKT residual)."""
    rng = np.random.default_rng(13)
    early = 0
    for _ in range(300):
        p, q, g, upper = random_problem(rng, 6, 12)
        hard = ConstraintSet("torque", g[:8], upper[:8], True)
        soft = ConstraintSet("collision", g[8:], upper[8:] + rng.uniform(0.0, 2.0), False, priority=1)
        result = solve_prioritized(p, 5.0 * q, [hard, soft], SOLVERS[solver_name]())
        assert result.status == "solved"
        whole = DAQPSolver().solve(p, 5.0 * q, g, np.concatenate([hard.upper, soft.upper]))
        assert whole.feasible and np.abs(result.solution - whole.solution).max() <= 1e-6
        early += result.solves <= 1
    assert early > 100  # the shortcuts were taken


class RowCounting(ProxQPSolver):
    """ProxQP that remembers how many rows each solve was given."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[int] = []

    def solve(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome:
        self.rows.append(g.shape[0])
        return super().solve(p, q, g, upper)


def test_the_working_set_gives_the_whole_problems_solution_from_fewer_rows() -> None:
    rng = np.random.default_rng(3)
    never_all = 0
    for _ in range(50):
        p, q, g, upper = random_problem(rng, 10, 200)
        inner = RowCounting()
        screened = WorkingSet(inner).solve(p, q, g, upper)
        whole = ProxQPSolver().solve(p, q, g, upper)
        assert screened.feasible and whole.feasible
        assert np.abs(screened.solution - whole.solution).max() <= 1e-6
        assert kkt_residual(p, q, g, upper, screened.solution, screened.multipliers) <= 1e-6  # of all 200 rows
        assert screened.multipliers.shape == (200,)
        assert inner.rows[0] < 200  # it starts from the rows the unconstrained optimum violates
        never_all += max(inner.rows) < 200  # (ProxQP's infeasibility test misfired on a subset once here)
    assert never_all >= 45
    infeasible = 0
    for _ in range(50):
        p, q, g, upper = random_problem(rng, 3, 40, feasible=False)
        whole = ProxQPSolver().solve(p, q, g, upper)
        screened = WorkingSet(ProxQPSolver()).solve(p, q, g, upper)
        assert screened.feasible == whole.feasible
        infeasible += not whole.feasible
    assert infeasible > 10


def test_the_unconstrained_optimum_is_kept_when_it_is_feasible() -> None:
    p, q = np.eye(2), np.array([1.0, -1.0])
    outcome = HildrethSolver().solve(p, q, np.array([[1.0, 0.0]]), np.array([10.0]))
    assert np.allclose(outcome.solution, [-1.0, 1.0]) and outcome.iterations == 0


def box(n: int, bound: float) -> ConstraintSet:
    rows = np.vstack([np.eye(n), -np.eye(n)])
    return ConstraintSet("torque", rows, np.full(2 * n, bound), True, current_step=np.ones(2 * n, dtype=bool))


@pytest.mark.parametrize(
    "solver",
    [
        DAQPSolver(),
        ProxQPSolver(),
        HildrethSolver(),
        WorkingSet(DAQPSolver()),
        WorkingSet(ProxQPSolver()),
        WorkingSet(HildrethSolver()),
    ],
    ids=["daqp", "proxqp", "hildreth", "daqp_working_set", "proxqp_working_set", "hildreth_working_set"],
)
def test_conflicting_soft_sets_relax_the_lower_priority(solver) -> None:
    p, q = np.eye(3), np.zeros(3)
    first = ConstraintSet("joint_limits", np.array([[1.0, 0.0, 0.0]]), np.array([-0.5]), False, priority=1)
    second = ConstraintSet("collision", np.array([[-1.0, 0.0, 0.0]]), np.array([-0.2]), False, priority=2)
    result = solve_prioritized(p, q, [box(3, 1.0), first, second], solver)
    assert result.status == "relaxed" and result.relaxed == ["collision"]
    assert result.solution[0] == pytest.approx(-0.5, abs=1e-6)  # the higher priority holds exactly
    assert result.slack["collision"] == pytest.approx(0.7, abs=1e-4)


def test_ten_thousand_randomised_problems_always_give_a_control_within_the_hard_limits() -> None:
    rng = np.random.default_rng(7)
    solver = WorkingSet(DAQPSolver())  # as the NMPC runs it (NMPCConfig's defaults)
    statuses: dict[str, int] = {}
    relaxed_sets = 0
    for _ in range(10_000):
        n = 4
        p, q, _, _ = random_problem(rng, n, 0)
        soft = []
        for priority, name in enumerate(("joint_limits", "collision", "singularity")):
            g = rng.normal(size=(2, n))
            soft.append(ConstraintSet(name, g, rng.normal(size=2) - 1.0, False, priority))  # often infeasible together
        result = solve_prioritized(p, 5.0 * q, [box(n, 1.0), *soft], solver)
        assert np.all(np.isfinite(result.solution))
        assert np.all(np.abs(result.solution) <= 1.0 + 1e-6)  # the hard box always holds
        statuses[result.status] = statuses.get(result.status, 0) + 1
        relaxed_sets += len(result.relaxed)
    assert statuses.get("relaxed", 0) > 1000  # many problems were infeasible as posed …
    assert relaxed_sets >= statuses["relaxed"]  # … and each says which soft sets it relaxed
    assert "fallback" not in statuses  # the hard box alone is always feasible here


@pytest.mark.parametrize("solver_name", ["daqp", "daqp_working_set", "proxqp"])
def test_infeasible_hard_constraints_fall_back_to_the_current_step_or_the_clipped_optimum(solver_name: str) -> None:
    p, q = np.eye(2), np.array([-3.0, 0.0])
    now = ConstraintSet("torque", np.array([[1.0, 0.0]]), np.array([1.0]), True, current_step=np.array([True]))
    predicted = ConstraintSet(
        "collision", np.array([[-1.0, 0.0]]), np.array([-2.0]), True, current_step=np.array([False])
    )
    result = solve_prioritized(p, q, [now, predicted], SOLVERS[solver_name]())
    assert result.status == "current_step_only" and result.solution[0] == pytest.approx(1.0, abs=1e-6)
    clash = ConstraintSet("torque", np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([1.0, -2.0]), True,
                          current_step=np.array([True, True]))  # fmt: skip
    fallback = solve_prioritized(p, q, [clash], SOLVERS[solver_name]())
    assert fallback.status == "fallback" and np.allclose(fallback.solution, [3.0, 0.0])


# The solvers the NMPC can use (controllers.NMPC refuses Hildreth's procedure, the thesis's baseline).
SOLVERS = {
    "daqp": DAQPSolver,
    "daqp_working_set": lambda: WorkingSet(DAQPSolver()),
    "proxqp": ProxQPSolver,
    "proxqp_working_set": lambda: WorkingSet(ProxQPSolver()),
}


@pytest.mark.parametrize("solver_name", [*SOLVERS, "hildreth"])
def test_a_soft_set_never_relaxes_a_hard_set_of_the_same_class(solver_name: str) -> None:
    """Hard z ≥ 1 beside soft z ≤ 0, both "collision": the slack is the soft set's alone (§5.3: the
    security zone's constraints are hard)."""
    hard = ConstraintSet("collision", np.array([[-1.0]]), np.array([-1.0]), True)
    soft = ConstraintSet("collision", np.array([[1.0]]), np.array([0.0]), False, priority=1)
    solver = HildrethSolver() if solver_name == "hildreth" else SOLVERS[solver_name]()
    result = solve_prioritized(np.eye(1), np.zeros(1), [hard, soft], solver)
    assert result.status == "relaxed" and result.relaxed == ["collision"]
    assert result.solution[0] >= 1.0 - 1e-6
    with pytest.raises(ValueError, match="hard set"):
        relaxed_by(hard, np.ones(1))


def hard_and_conflicting_soft_sets(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, list[ConstraintSet]]:
    """A strictly feasible hard set and soft sets of the same classes that conflict with it."""
    n = int(rng.integers(1, 7))
    a = rng.normal(size=(n, n))
    p = a @ a.T + np.eye(n)
    q = rng.normal(size=n) * 3.0
    inside = rng.normal(size=n)  # a point strictly inside every hard set
    sets: list[ConstraintSet] = []
    for name in rng.choice(["collision", "singularity"], size=int(rng.integers(1, 4))):
        rows = int(rng.integers(1, 5))
        g = rng.normal(size=(rows, n))
        sets.append(ConstraintSet(str(name), g, g @ inside + rng.uniform(0.01, 0.5, rows), True))
    for priority, drawn in enumerate(rng.choice(["collision", "singularity"], size=int(rng.integers(1, 4)))):
        hard_set = sets[int(rng.integers(len(sets)))]
        name = hard_set.name if priority % 2 == 0 else drawn  # the same class as the hard set it conflicts with
        rows = int(rng.integers(1, 6))  # a row count of its own: the old code raised on a mismatch
        g = np.vstack([-hard_set.matrix, rng.normal(size=(rows, n))])[:rows]
        away = g @ inside - rng.uniform(0.5, 3.0, rows) if priority % 2 == 0 else rng.normal(size=rows)
        sets.append(ConstraintSet(str(name), g, away, False, priority))
    return p, q, sets


@pytest.mark.parametrize("shared", [False, True], ids=["fresh", "warm_started"])
@pytest.mark.parametrize("solver_name", list(SOLVERS))
def test_two_thousand_random_problems_keep_every_hard_row(solver_name: str, shared: bool) -> None:
    """Property: when the hard sets are feasible, the returned control meets every hard row to 1e-6
    (a numerical tolerance: the solvers' own feasibility test) and no exception escapes. Shared: one
    solver over all problems, warm-started from its previous solutions as the NMPC's is."""
    rng = np.random.default_rng(2026 + shared)
    relaxed = 0
    one_solver = SOLVERS[solver_name]()
    for _ in range(2000):
        p, q, sets = hard_and_conflicting_soft_sets(rng)
        result = solve_prioritized(p, q, sets, one_solver if shared else SOLVERS[solver_name]())
        for s in sets:
            if s.hard:
                assert np.all(s.matrix @ result.solution <= s.upper + 1e-6), (result.status, s.name)
        relaxed += result.status == "relaxed"
    assert relaxed > 1000  # most of them had to relax a soft set


def test_the_nmpc_refuses_a_solver_that_cannot_keep_its_hard_rows() -> None:
    from racoon_obdh.control.controllers import NMPC, NMPCConfig

    with pytest.raises(ValueError, match=r"\['daqp', 'proxqp'\], got 'hildreth'"):
        NMPC(None, np.ones(7), -np.ones(7), np.ones(7), np.ones(7), NMPCConfig(solver="hildreth"))  # type: ignore[arg-type]


class GivingUp:
    """A solver that never solves: an iteration limit on every problem."""

    name = "giving_up"

    def solve(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, upper: np.ndarray) -> SolveOutcome:
        return SolveOutcome(np.zeros(p.shape[0]), False, 1000, "max_iter_reached")


def test_a_solver_that_fails_on_feasible_hard_sets_still_gets_a_control_within_them() -> None:
    hard = ConstraintSet("collision", np.array([[-1.0, 0.0], [0.0, 1.0]]), np.array([-2.0, -1.0]), True,
                         current_step=np.array([False, False]))  # fmt: skip
    result = solve_prioritized(np.eye(2), np.array([5.0, -5.0]), [hard], GivingUp())  # type: ignore[arg-type]
    assert result.status == "hard_feasible_point"
    assert np.all(hard.matrix @ result.solution <= hard.upper + 1e-9)


def test_a_feasibility_lp_has_bounded_iterations_and_out_of_them_it_decides_nothing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[dict] = []

    def out_of_iterations(*args: object, **kwargs: object) -> SimpleNamespace:
        calls.append(kwargs)
        return SimpleNamespace(status=1, x=None)  # HiGHS's "iteration limit reached"

    g, upper = np.array([[1.0], [-1.0]]), np.array([-1.0, 0.0])  # z ≤ -1 and z ≥ 0: infeasible
    assert not qp.rows_feasible(g, upper) and qp.feasible_point(g, upper) is None  # HiGHS proves it in time
    monkeypatch.setattr(qp, "linprog", out_of_iterations)
    assert qp.rows_feasible(g, upper)  # undecided: a solver's verdict stands
    assert qp.feasible_point(g, upper) is None
    assert [c["options"]["maxiter"] for c in calls] == [qp.LP_ITERATION_LIMIT] * 2
