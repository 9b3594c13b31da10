"""Benchmark of the NMPC (racoon_obdh.control) on the ring scenario, and of its QP solvers.

1. The closed-loop ring scenario (figure eight past three obstacles, anti-collision dampers on):
   the full NMPC step's wall time, median and p99, split into model, condensation, constraints and
   QP, against the thesis's 10 ms control period (goal: median ≤ 0.5 ms, p99 ≤ 2 ms).
2. The QPs of that run (every constraint set as hard, the feasible ones whose unconstrained optimum
   violates a constraint — the others need no solver) solved again by
   ProxQP as the NMPC runs it (inside ``WorkingSet``, the constraint screening), ProxQP on every
   row, Hildreth's procedure as the thesis runs it (every row) and inside ``WorkingSet``, and OSQP;
   each at a tolerance giving a KKT residual ≤ 1e-6 (their times hardly depend on it: ProxQP takes
   the same from 1e-5 to 1e-9). Time per QP as ratios against the NMPC's ProxQP (goal: ≥ 100x
   faster than Hildreth).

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
from racoon_obdh.control.qp import HildrethSolver, ProxQPSolver, WorkingSet, kkt_residual
from racoon_obdh.planning import manoeuvres
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics

RESULTS = Path(__file__).resolve().parent / "results" / "nmpc.json"
MAX_QPS = 150


def record_qps() -> tuple[list[tuple[np.ndarray, ...]], list[dict[str, float]]]:
    """Run the ring scenario, keeping each step's timings and its all-hard QP."""
    recorded: list[tuple[np.ndarray, ...]] = []
    original = qp_module.solve_prioritized

    def recording(p, q, sets, solver):  # noqa: ANN001, ANN202 - a transparent wrapper
        g, upper = qp_module._stack(list(sets), p.shape[0])
        recorded.append((p.copy(), q.copy(), g, upper))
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
        ring.closed_loop(planned.reference, planned.keep_out, collision=True, singularity=False)
    finally:
        controllers.solve_prioritized = original
        controllers.NMPC.step = original_step
    return recorded, timings


def osqp_solve(p, q, g, upper, eps: float) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    problem = osqp.OSQP()
    problem.setup(sparse.csc_matrix(p), q, sparse.csc_matrix(g), np.full(len(upper), -np.inf), upper,
                  eps_abs=eps, eps_rel=0.0, polishing=False, verbose=False, max_iter=200_000)  # fmt: skip
    result = problem.solve()
    return np.array(result.x), np.maximum(np.array(result.y), 0.0)


SOLVERS = {
    "proxqp": lambda: WorkingSet(ProxQPSolver(eps_abs=1e-9)),  # as the NMPC runs it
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


def main() -> int:
    print("ring scenario with the NMPC (anti-collision on) ...", flush=True)
    problems, timings = record_qps()
    steps = {key: [t[key] for t in timings] for key in timings[0]}
    feasible = []
    for p, q, g, upper in problems:
        if ProxQPSolver().solve(p, q, g, upper).feasible:
            feasible.append((p, q, g, upper))
    # The QPs whose unconstrained optimum violates a constraint: where the solvers differ.
    active = [qp for qp in feasible if not np.all(qp[2] @ -np.linalg.solve(qp[0], qp[1]) <= qp[3])]
    chosen = active[:: max(1, len(active) // MAX_QPS)][:MAX_QPS]
    rows = max(c[2].shape[0] for c in chosen)
    print(f"re-solving {len(chosen)} recorded QPs ({chosen[0][0].shape[0]} variables, up to {rows} constraints) "
          "with ProxQP, Hildreth and OSQP ...", flush=True)  # fmt: skip
    solvers = {name: time_solver(name, chosen) for name in (*SOLVERS, "osqp")}
    reference = solvers["proxqp"]["solutions"]
    agreement = {
        name: float(max(np.abs(a - b).max() for a, b in zip(reference, solvers[name]["solutions"], strict=True)))
        for name in solvers
        if name != "proxqp"
    }
    for value in solvers.values():
        value.pop("solutions")
    step = {
        "median_ms": statistics.median(steps["solve_time_ms"]),
        "p99_ms": float(np.percentile(steps["solve_time_ms"], 99)),
    }
    results = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": 2},
        "nmpc_step": step,
        "nmpc_step_goal": {"median_ms": 0.5, "p99_ms": 2.0},
        "nmpc_step_over_control_period": step["median_ms"] / 10.0,
        "breakdown_median_ms": {
            key.removesuffix("_time_ms"): statistics.median(values)
            for key, values in steps.items()
            if key != "solve_time_ms"
        },
        "qp_solvers": solvers,
        "hildreth_over_proxqp": solvers["hildreth"]["median_ms"] / solvers["proxqp"]["median_ms"],
        "osqp_over_proxqp": solvers["osqp"]["median_ms"] / solvers["proxqp"]["median_ms"],
        "proxqp_every_row_over_proxqp": solvers["proxqp_every_row"]["median_ms"] / solvers["proxqp"]["median_ms"],
        "hildreth_working_set_over_proxqp": solvers["hildreth_working_set"]["median_ms"]
        / solvers["proxqp"]["median_ms"],
        "max_solution_difference_from_proxqp": agreement,
        "qps_compared": len(chosen),
        "qps_recorded": len(problems),
        "qps_with_active_constraints": len(active),
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"NMPC step: median {step['median_ms']:.2f} ms, p99 {step['p99_ms']:.2f} ms (goal 0.5 / 2 ms); "
          f"{100 * results['nmpc_step_over_control_period']:.0f} % of the 10 ms period")  # fmt: skip
    for key, value in results["breakdown_median_ms"].items():
        print(f"  {key:12s} {value:6.3f} ms")
    for name, value in solvers.items():
        print(f"  {name:20s} median {value['median_ms']:.3f} ms, p99 {value['p99_ms']:.3f} ms, max KKT residual "
              f"{value['max_kkt_residual']:.1e}")  # fmt: skip
    spread = max(agreement.values())
    print(f"  Hildreth / ProxQP = {results['hildreth_over_proxqp']:.1f}x (goal ≥ 100x; both in WorkingSet: "
          f"{results['hildreth_working_set_over_proxqp']:.1f}x), ProxQP on every row / in WorkingSet = "
          f"{results['proxqp_every_row_over_proxqp']:.1f}x, OSQP / ProxQP = {results['osqp_over_proxqp']:.1f}x; "
          f"solutions within {spread:.1e} of ProxQP's")  # fmt: skip
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
