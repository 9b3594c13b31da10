"""Benchmark of the NMPC (racoon_obdh.control) on the ring scenario, and of its QP solvers.

1. The closed-loop ring scenario (figure eight past three obstacles, anti-collision dampers on):
   the full NMPC step's wall time, median and p99, split into model, condensation, constraints and
   QP, against the thesis's 10 ms control period (goal, issue 19: median ≤ 0.3 ms, p99 ≤ 1 ms); once
   with each solver the NMPC can use (``NMPC_SOLVERS``), the default first.
2. The QPs of the default's run (every constraint set as hard, the feasible ones whose unconstrained
   optimum violates a constraint — the others need no solver) solved again by DAQP and ProxQP as the
   NMPC runs them (inside ``WorkingSet``, the constraint screening) and on every row, Hildreth's
   procedure as the thesis runs it (every row) and inside ``WorkingSet``, and OSQP; each at a
   tolerance giving a KKT residual ≤ 1e-6 (their times hardly depend on it: ProxQP takes the same
   from 1e-5 to 1e-9). Time per QP as ratios against the NMPC's solver (goal: ≥ 100x faster than
   Hildreth). The NMPC's default is the one with the lower median at a KKT residual ≤ 1e-6.

Writes ``bench/results/nmpc.json``.
"""

from __future__ import annotations

import json
import platform
import statistics
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import osqp
from scipy import sparse

from racoon_obdh.control import qp as qp_module
from racoon_obdh.control import repro_tracking as ring
from racoon_obdh.control.controllers import NMPC_SOLVERS, NMPCConfig
from racoon_obdh.control.qp import DAQPSolver, HildrethSolver, ProxQPSolver, WorkingSet, kkt_residual
from racoon_obdh.planning import manoeuvres
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics

RESULTS = Path(__file__).resolve().parent / "results" / "nmpc.json"
MAX_QPS = 150


def record_qps(solver: str) -> tuple[list[tuple[np.ndarray, ...]], list[dict[str, float]]]:
    """Run the ring scenario with the NMPC on ``solver``, keeping each step's timings and its all-hard QP."""
    kept: list[tuple[np.ndarray, np.ndarray, list]] = []
    original = qp_module.solve_prioritized

    def recording(p, q, sets, solver):  # noqa: ANN001, ANN202 - a transparent wrapper
        kept.append((p, q.copy(), list(sets)))  # stacked after the run: not inside the step's timing
        return original(p, q, sets, solver)

    timings: list[dict[str, float]] = []
    from racoon_obdh.control import controllers  # noqa: PLC0415

    controllers.solve_prioritized = recording
    original_step = controllers.NMPC.step

    def timed_step(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        torque, diagnostics = original_step(self, *args, **kwargs)
        keys = ("solve_time_ms", "model_time_ms", "condense_time_ms", "constraints_time_ms", "qp_time_ms")
        timings.append({key: getattr(diagnostics, key) for key in keys})
        return torque, diagnostics

    controllers.NMPC.step = timed_step
    try:
        kinematics = ServicerKinematics()
        planned = manoeuvres.plan("ring", kinematics, ring.start_configuration(kinematics), ring.THETA_1, 4.0, ring.TS)
        ring.closed_loop(planned.reference, planned.keep_out, collision=True, singularity=False,
                         nmpc_config=NMPCConfig(solver=solver))  # fmt: skip
    finally:
        controllers.solve_prioritized = original
        controllers.NMPC.step = original_step
    recorded = [(p.copy(), q, *qp_module._stack(sets, p.shape[0])) for p, q, sets in kept]
    return recorded, timings


def osqp_solve(p, q, g, upper, eps: float) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    problem = osqp.OSQP()
    problem.setup(sparse.csc_matrix(p), q, sparse.csc_matrix(g), np.full(len(upper), -np.inf), upper,
                  eps_abs=eps, eps_rel=0.0, polishing=False, verbose=False, max_iter=200_000)  # fmt: skip
    result = problem.solve()
    return np.array(result.x), np.maximum(np.array(result.y), 0.0)


SOLVERS = {
    "daqp": lambda: WorkingSet(DAQPSolver(primal_tol=1e-9)),  # as the NMPC runs it (NMPCConfig's default)
    "daqp_every_row": lambda: DAQPSolver(primal_tol=1e-9),
    "proxqp": lambda: WorkingSet(ProxQPSolver(eps_abs=1e-9)),  # as the NMPC runs it with solver="proxqp"
    "proxqp_every_row": lambda: ProxQPSolver(eps_abs=1e-9),
    "hildreth": lambda: HildrethSolver(tolerance=1e-12, max_iter=200_000),  # the thesis's procedure
    "hildreth_working_set": lambda: WorkingSet(HildrethSolver(tolerance=1e-12, max_iter=200_000)),
}


def time_solver(name: str, problems: list[tuple[np.ndarray, ...]]) -> dict[str, float]:
    samples, residuals, solutions = [], [], []
    for p, q, g, upper in problems:
        start = time.perf_counter()
        if name == "osqp":
            x, multipliers = osqp_solve(p, q, g, upper, 1e-9)
        else:
            solver = SOLVERS[name]()
            outcome = solver.solve(p, q, g, upper)
            x, multipliers = (
                outcome.solution,
                outcome.multipliers if outcome.multipliers is not None else np.zeros(len(upper)),
            )
        samples.append((time.perf_counter() - start) * 1000)
        residuals.append(kkt_residual(p, q, g, upper, x, multipliers))
        solutions.append(x)
    return {"median_ms": statistics.median(samples), "p99_ms": float(np.percentile(samples, 99)),
            "max_kkt_residual": float(max(residuals)), "solutions": solutions}  # fmt: skip


def step_figures(timings: list[dict[str, float]]) -> dict:
    steps = {key: [t[key] for t in timings] for key in timings[0]}
    return {
        "median_ms": statistics.median(steps["solve_time_ms"]),
        "p99_ms": float(np.percentile(steps["solve_time_ms"], 99)),
        "max_ms": max(steps["solve_time_ms"]),
        "breakdown_median_ms": {
            key.removesuffix("_time_ms"): statistics.median(values)
            for key, values in steps.items()
            if key != "solve_time_ms"
        },
    }


def main() -> int:
    default = NMPCConfig().solver
    runs: dict[str, tuple[list, list]] = {}
    for solver in sorted(NMPC_SOLVERS, key=lambda name: name != default):  # the default first
        print(f"ring scenario with the NMPC on {solver} (anti-collision on) ...", flush=True)
        runs[solver] = record_qps(solver)
    problems = runs[default][0]
    step_by_solver = {solver: step_figures(recorded[1]) for solver, recorded in runs.items()}
    step = step_by_solver[default]
    feasible = []
    for p, q, g, upper in problems:
        if ProxQPSolver().solve(p, q, g, upper).feasible:
            feasible.append((p, q, g, upper))
    # The QPs whose unconstrained optimum violates a constraint: where the solvers differ.
    active = [qp for qp in feasible if not np.all(qp[2] @ -np.linalg.solve(qp[0], qp[1]) <= qp[3])]
    chosen = active[:: max(1, len(active) // MAX_QPS)][:MAX_QPS]
    rows = max(c[2].shape[0] for c in chosen)
    print(f"re-solving {len(chosen)} recorded QPs ({chosen[0][0].shape[0]} variables, up to {rows} constraints) "
          "with DAQP, ProxQP, Hildreth and OSQP ...", flush=True)  # fmt: skip
    solvers = {name: time_solver(name, chosen) for name in (*SOLVERS, "osqp")}
    reference = solvers[default]["solutions"]
    agreement = {
        name: float(max(np.abs(a - b).max() for a, b in zip(reference, solvers[name]["solutions"], strict=True)))
        for name in solvers
        if name != default
    }
    for value in solvers.values():
        value.pop("solutions")
    # The default is the faster of the NMPC's solvers at a KKT residual ≤ 1e-6 (issue 19): said, not assumed.
    eligible = [name for name in NMPC_SOLVERS if solvers[name]["max_kkt_residual"] <= 1e-6]
    fastest = min(eligible, key=lambda name: solvers[name]["median_ms"]) if eligible else None
    over = {name: solvers[name]["median_ms"] / solvers[default]["median_ms"] for name in solvers if name != default}
    results = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": 2},
        "nmpc_solver": default,
        "fastest_nmpc_solver": fastest,
        "nmpc_step": {key: step[key] for key in ("median_ms", "p99_ms", "max_ms")},
        "nmpc_step_goal": {"median_ms": 0.3, "p99_ms": 1.0},
        "nmpc_step_over_control_period": step["median_ms"] / 10.0,
        "breakdown_median_ms": step["breakdown_median_ms"],
        "nmpc_step_by_solver": step_by_solver,
        "qp_solvers": solvers,
        "median_over_nmpc_solver": over,
        "hildreth_over_nmpc_solver": over["hildreth"],
        "max_solution_difference_from_nmpc_solver": agreement,
        "qps_compared": len(chosen),
        "qps_recorded": len(problems),
        "qps_with_active_constraints": len(active),
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    for solver, figures in step_by_solver.items():
        print(f"NMPC step on {solver}: median {figures['median_ms']:.2f} ms, p99 {figures['p99_ms']:.2f} ms, "
              f"max {figures['max_ms']:.2f} ms (goal 0.3 / 1 ms; the period is 10 ms)")  # fmt: skip
        for key, value in figures["breakdown_median_ms"].items():
            print(f"  {key:12s} {value:6.3f} ms")
    for name, value in solvers.items():
        print(f"  {name:20s} median {value['median_ms']:.3f} ms, p99 {value['p99_ms']:.3f} ms, max KKT residual "
              f"{value['max_kkt_residual']:.1e}")  # fmt: skip
    ratios = ", ".join(f"{name} {ratio:.1f}x" for name, ratio in over.items())
    print(f"  median over the NMPC's {default}: {ratios} (goal: Hildreth ≥ 100x); solutions within "
          f"{max(agreement.values()):.1e} of {default}'s")  # fmt: skip
    verdict = "the default" if fastest == default else f"NOT the default ({default})"
    print(f"  fastest of the NMPC's solvers at KKT ≤ 1e-6: {fastest}, {verdict}")
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
