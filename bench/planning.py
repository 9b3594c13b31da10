"""Benchmark of one planning step of the 7-DOF servicer arm (racoon_obdh.planning.servicer_ik).

The step: kinematics (CRBA, Jacobians, the generalized Jacobian of eq. 5.6), STR on the tool task
(active: the arm is near its stretched singularity), control points against two sphere obstacles
from coal (both inside the influence distance) and the null-space escape. Baseline, measured in
the same run: the plain generalized-Jacobian pseudo-inverse step with no obstacle. Goal: median
≤ 100 µs. Writes ``bench/results/planning.json``.
"""

from __future__ import annotations

import json
import platform
import statistics
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pinocchio as pin

from racoon_dynamics.models import load_servicer
from racoon_obdh.planning.servicer_ik import ServicerIK, sphere
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.task_priority import pseudo_inverse

RESULTS = Path(__file__).resolve().parent / "results" / "planning.json"
REPEATS = 3000


def timed(function: Callable[[], object], repeats: int = REPEATS) -> list[float]:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append((time.perf_counter() - start) * 1e6)
    return samples


def summary(samples: list[float]) -> dict[str, float]:
    return {"median_us": statistics.median(samples), "p99_us": float(np.percentile(samples, 99))}


def main() -> int:
    servicer = load_servicer()
    kinematics = ServicerKinematics(servicer)
    q = pin.neutral(servicer.model)
    q[7:] = [0.0, 0.05, 0.0, 0.12, 0.0, 0.1, 0.0]  # nearly stretched: STR active
    kinematics.update(q)
    elbow = kinematics.data.oMi[servicer.model.getJointId("joint_4")].translation
    wrist = kinematics.data.oMi[servicer.model.getJointId("joint_6")].translation
    obstacles = [
        sphere("A", elbow + np.array([0.12, 0.0, 0.0]), 0.04),
        sphere("B", wrist + np.array([0.0, -0.13, 0.0]), 0.05),
    ]
    ik = ServicerIK(kinematics, obstacles)
    twist = np.array([0.0, 0.02, 0.05, 0.0, 0.0, 0.05])
    probe = ik.step(q, twist)
    assert probe.reconstructed, "the benchmark configuration must have STR active"
    assert all(p.distance < ik.avoidance.influence for p in probe.control_points)

    def baseline() -> None:
        kinematics.update(q)
        pseudo_inverse(kinematics.tool_jacobian()) @ twist

    full = timed(lambda: ik.step(q, twist))
    plain = timed(baseline)
    parts = {
        "kinematics_update": timed(lambda: kinematics.update(q)),
        "control_points_coal": timed(ik.control_points),
    }
    from racoon_obdh.planning.task_priority import Task, prioritized_velocities  # noqa: PLC0415

    jacobian = kinematics.tool_jacobian()

    def str_only() -> None:
        def at(theta: np.ndarray) -> np.ndarray:
            if np.array_equal(theta, q[7:]):
                return jacobian
            ik.probe.update(np.concatenate([q[:7], theta]))
            return ik.probe.tool_jacobian()

        prioritized_velocities(q[7:], [Task(at, twist)], "str", ik.str_parameters)

    parts["str_tool_task"] = timed(str_only)
    results = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": 2},
        "ik_step": summary(full),
        "baseline_pinv_step": summary(plain),
        "ik_step_over_baseline": statistics.median(full) / statistics.median(plain),
        "goal_median_us": 100.0,
        "breakdown_median_us": {name: statistics.median(samples) for name, samples in parts.items()},
        "control_period_share": statistics.median(full) / 10_000.0,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    step = results["ik_step"]
    print(f"7-DOF IK step (STR active, two obstacles): median {step['median_us']:.0f} µs, p99 {step['p99_us']:.0f} µs "
          f"(goal: median ≤ 100 µs); {results['ik_step_over_baseline']:.1f}x the plain GJM pseudo-inverse step "
          f"({results['baseline_pinv_step']['median_us']:.0f} µs); {100 * results['control_period_share']:.1f} % "
          "of the 10 ms control period")  # fmt: skip
    for name, value in results["breakdown_median_us"].items():
        print(f"  {name:22s} {value:7.1f} µs")
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
