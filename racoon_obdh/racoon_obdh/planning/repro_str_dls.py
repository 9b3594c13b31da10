"""Reproductions of thesis §4.2.4 (Fig. 4.7–4.12): STR against DLS on the 3R planar arm.

The arm (l = 0.35, 0.35, 0.26 m) tracks a circle (centre (0.70, 0), r = 0.30 m) in 10 s at 1 ms,
part of which lies outside its reach (0.96 m), with the closed-loop rate of eq. 4.26:

- ``./racoon repro str-dls-single --out DIR``: the position task alone, K = diag(100, 100);
- ``./racoon repro str-dls-two-tasks --out DIR``: plus the orientation task φ = 90°,
  K1 = diag(1.5, 1.5), K2 = 0.5;
- ``./racoon repro str-dls-high-gain --out DIR``: the same with K1 = diag(4, 4).

STR: α0 = 20, σ_if = 0.05, σ_uf = 0.02; DLS: ε = 0.05, λ_max = 0.1 (docs/architecture.md §6).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from racoon_common.reproduction import output_folder, pyplot, save_figure, write_metrics
from racoon_obdh.planning.planar import PlanarArm, solve_position
from racoon_obdh.planning.task_priority import STRParameters, Task, prioritized_velocities

ARM = PlanarArm((0.35, 0.35, 0.26))
CENTRE = np.array([0.70, 0.0])
RADIUS = 0.30
DURATION = 10.0
DT = 0.001
ORIENTATION = math.pi / 2
# Starting point: the circle's point nearest the base, (0.40, 0), going counter-clockwise; the arm
# elbow-up with its hand at 90° (a posture that serves both the single- and the two-task cases).
START_PHASE = math.pi
SEED = np.array([1.2, -1.9, 2.27])
RE_ENTRY_WINDOW = 1.0  # [s] after the reference is reachable again, where an overshoot shows
SETTLED_ERROR = 0.001  # [m] the task error that counts as converged once the reference is reachable again
# σ_min "held about σ_uf = 0.02" (§4.2.4): the band the STR/DLS claims are judged on (tests, tools/claims_table.py).
HELD_AT_SIGMA_UF = (0.015, 0.03)


@dataclass(frozen=True)
class Case:
    name: str
    two_tasks: bool
    gain_1: float
    gain_2: float
    figure: str


CASES = {
    "single": Case("single", False, 100.0, 0.0, "fig_4_7_4_8"),
    "two-tasks": Case("two-tasks", True, 1.5, 0.5, "fig_4_9_4_10"),
    "high-gain": Case("high-gain", True, 4.0, 0.5, "fig_4_11_4_12"),
}


def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
    omega = 2 * math.pi / DURATION
    phase = START_PHASE + omega * t
    position = CENTRE + RADIUS * np.array([math.cos(phase), math.sin(phase)])
    rate = RADIUS * omega * np.array([-math.sin(phase), math.cos(phase)])
    return position, rate


def simulate(case: Case, method: str) -> dict[str, np.ndarray]:
    """Kinematic simulation (θ_{k+1} = θ_k + Δt θ̇_k) of one case with one inversion method."""
    theta = solve_position(ARM, reference(0.0)[0], SEED, ORIENTATION if case.two_tasks else None)
    steps = round(DURATION / DT)
    keys = ("t", "error", "orientation_error", "joint_rate", "sigma_1", "sigma_2", "reference")
    record: dict[str, list] = {k: [] for k in keys}
    for k in range(steps + 1):
        t = k * DT
        desired, desired_rate = reference(t)
        error = desired - ARM.end_effector(theta)
        tasks = [Task(ARM.position_jacobian, desired_rate + case.gain_1 * error)]
        if case.two_tasks:
            tasks.append(
                Task(ARM.orientation_jacobian, np.array([case.gain_2 * (ORIENTATION - ARM.orientation(theta))]))
            )
        solution = prioritized_velocities(theta, tasks, method, STRParameters(0.05, 0.02, 20.0))
        record["t"].append(t)
        record["error"].append(error)
        record["orientation_error"].append(ORIENTATION - ARM.orientation(theta))
        record["joint_rate"].append(solution.joint_rate)
        record["sigma_1"].append(solution.levels[0].sigma_min)
        record["sigma_2"].append(solution.levels[1].sigma_min if case.two_tasks else math.nan)
        record["reference"].append(desired)
        theta = theta + DT * solution.joint_rate
    return {key: np.array(values) for key, values in record.items()}


def metrics_of(run: dict[str, np.ndarray], two_tasks: bool, sigma_influence: float = 0.05) -> dict[str, float]:
    error_norm = np.linalg.norm(run["error"], axis=1)
    speed = np.abs(run["joint_rate"])
    reachable = np.linalg.norm(run["reference"], axis=1) < ARM.reach - 0.005
    left = np.flatnonzero(~reachable)
    singular = run["sigma_1"] <= sigma_influence
    if two_tasks:
        singular |= run["sigma_2"] <= sigma_influence
    rate_steps = np.abs(np.diff(run["joint_rate"], axis=0))
    result = {
        "min_sigma": float(run["sigma_1"].min()),
        "peak_joint_speed": float(speed.max()),
        "peak_joint_speed_near_singularity": float(speed[singular].max()) if singular.any() else 0.0,
        "max_task_error": float(error_norm.max()),
        "rms_task_error_m": float(np.sqrt(np.mean(error_norm**2))),
        "final_task_error": float(error_norm[-1]),
        # Total variation of the joint rates over the singular stretch (rad/s summed over samples).
        "joint_speed_oscillation": float(rate_steps[singular[1:]].sum()),
    }
    if left.size:
        back = left[-1] + 1
        window = slice(back, back + int(RE_ENTRY_WINDOW / DT))
        # Error once the reference is reachable again, against the error the arm had when it became so.
        result["overshoot"] = float(error_norm[window].max() - error_norm[back]) if back < len(error_norm) else 0.0
        # From then until the error stays below SETTLED_ERROR (to the end of the run if it never does).
        unsettled = np.flatnonzero(error_norm[back:] > SETTLED_ERROR)
        result["settling_time_s"] = float((unsettled[-1] + 1) * DT) if unsettled.size else 0.0
    if two_tasks:
        result["min_sigma_task2"] = float(np.nanmin(run["sigma_2"]))
        result["max_task2_error_deg"] = float(np.degrees(np.abs(run["orientation_error"]).max()))
        # Where the kinematic (J1) and the algorithmic (J̄2) singularity coincide, both inside σ_if:
        # how long, and how much the joint rates and σ_min(J̄2) vary there (total variation).
        coincident = (run["sigma_1"] <= sigma_influence) & (run["sigma_2"] <= sigma_influence)
        result["coincident_singular_time_s"] = float(np.count_nonzero(coincident) * DT)
        result["joint_rate_variation_coincident_rad_s"] = float(rate_steps[coincident[1:]].sum())
        result["sigma_task2_variation_coincident"] = float(np.abs(np.diff(run["sigma_2"]))[coincident[1:]].sum())
    return result


def plot(runs: dict[str, dict[str, np.ndarray]], case: Case, path: Path) -> None:
    plt = pyplot()

    figure, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for column, method in enumerate(("str", "dls")):
        run = runs[method]
        t = run["t"]
        axes[0, column].plot(t, run["error"][:, 0] * 1000, label="e_x")
        axes[0, column].plot(t, run["error"][:, 1] * 1000, label="e_y")
        axes[0, column].set_ylabel("task error [mm]")
        axes[0, column].set_title(f"{method.upper()} ({case.name})")
        axes[0, column].legend(loc="upper left")
        for joint in range(ARM.n):
            axes[1, column].plot(t, run["joint_rate"][:, joint], label=f"θ̇{joint + 1}")
        axes[1, column].set_ylabel("joint rate [rad/s]")
        axes[1, column].legend(loc="upper left")
        axes[2, column].plot(t, run["sigma_1"], label="σ_min(J1)")
        if case.two_tasks:
            axes[2, column].plot(t, run["sigma_2"], label="σ_min(J̄2)")
        axes[2, column].axhline(0.02, color="gray", ls=":", lw=0.8)
        axes[2, column].axhline(0.05, color="gray", ls="--", lw=0.8)
        axes[2, column].set_ylim(0, 0.3)
        axes[2, column].set_ylabel("min singular value")
        axes[2, column].set_xlabel("time [s]")
        axes[2, column].legend(loc="upper left")
    save_figure(figure, path, 110)


def run_case(case: Case, out: Path) -> dict[str, object]:
    runs = {}
    metrics: dict[str, object] = {"case": case.name, "gains": {"K1": case.gain_1, "K2": case.gain_2}}
    for method in ("str", "dls"):
        print(f"{case.name}: simulating {method.upper()} for {DURATION:g} s at {DT * 1000:g} ms ...", flush=True)
        runs[method] = simulate(case, method)
        metrics[method] = metrics_of(runs[method], case.two_tasks)
    str_speed = metrics["str"]["peak_joint_speed_near_singularity"]  # type: ignore[index]
    dls_speed = metrics["dls"]["peak_joint_speed_near_singularity"]  # type: ignore[index]
    metrics["dls_over_str_peak_joint_speed_near_singularity"] = dls_speed / str_speed if str_speed else math.inf
    figure = out / f"{case.figure}.png"
    plot(runs, case, figure)
    metrics["figure"] = figure.name
    write_metrics(out, metrics)
    s, d = metrics["str"], metrics["dls"]
    print(f"  min σ: STR {s['min_sigma']:.4f}, DLS {d['min_sigma']:.4f} (σ_uf = 0.02)")  # type: ignore[index]
    print(f"  peak joint speed near the singularity: STR {str_speed:.2f}, DLS {dls_speed:.2f} rad/s "
          f"(DLS/STR = {metrics['dls_over_str_peak_joint_speed_near_singularity']:.2f}; thesis: about 4)")  # fmt: skip
    print(f"  max task error: STR {s['max_task_error'] * 1000:.1f} mm, DLS {d['max_task_error'] * 1000:.1f} mm")  # type: ignore[index]
    print(f"wrote {out / 'metrics.json'} and {figure.name}")
    return metrics


def _main(case_name: str, argv: Sequence[str] | None) -> int:
    run_case(CASES[case_name], output_folder(f"Reproduce thesis §4.2.4, case {case_name}.", argv))
    return 0


def main_single(argv: Sequence[str] | None = None) -> int:
    return _main("single", argv)


def main_two_tasks(argv: Sequence[str] | None = None) -> int:
    return _main("two-tasks", argv)


def main_high_gain(argv: Sequence[str] | None = None) -> int:
    return _main("high-gain", argv)


if __name__ == "__main__":
    sys.exit(main_single())
