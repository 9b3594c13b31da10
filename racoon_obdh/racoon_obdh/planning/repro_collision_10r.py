"""Reproduction of thesis §4.3.3 (Fig. 4.17–4.20): a 10R planar arm through a corridor of two obstacles.

``./racoon repro collision-10r --out DIR``. Links of 0.1 m (capsules of 5 mm radius), K =
diag(50, 50), x_d = [0.2266, 0.2539 + 0.11 t] for 5 s at 10 ms, d_if = 0.1, d_sr = 0.05,
d_uf = 0.02 m, v_o = 5 m/s; without avoidance, with one control point (the nearest point, the
method of Zlajpah and Nemec 2002) and with two (nearest and maximum-projection-distance points).

The thesis gives its obstacles only in a figure. Chosen here: the arm starts curled like a hook
over its path (elbows down, from the seed below); obstacle A (0.06 × 0.06 m, centre (0.02, 0.66))
sits above the hook, where the rising links sweep through it (the run without avoidance collides
with it), and obstacle B (0.1 × 0.3 m, centre (−0.22, 0.42)) walls the corridor on the left.
Both start outside the security distance.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import coal
import numpy as np

from racoon_common.reproduction import output_folder, pyplot, save_figure, write_metrics
from racoon_obdh.planning.collision_avoidance import (
    AvoidanceParameters,
    Capsule,
    Obstacle,
    avoidance_velocities,
    capsule_placement,
    control_point,
    distance_pair,
)
from racoon_obdh.planning.planar import PlanarArm, solve_position
from racoon_obdh.planning.task_priority import pseudo_inverse

ARM = PlanarArm((0.1,) * 10)
LINK_RADIUS = 0.005
GAIN = 50.0
DT = 0.01
DURATION = 5.0
START = np.array([0.2266, 0.2539])
VELOCITY = np.array([0.0, 0.11])
SEED = np.array([1.9] + [-0.45] * 9)  # a hook over the path, elbows down
PARAMETERS = AvoidanceParameters(0.10, 0.05, 0.02, 5.0)


def box(name: str, centre: tuple[float, float], size: tuple[float, float]) -> Obstacle:
    return Obstacle(name, coal.Box(size[0], size[1], 0.2), coal.Transform3s(np.eye(3), np.array([*centre, 0.0])))


OBSTACLES = (box("A", (0.02, 0.66), (0.06, 0.06)), box("B", (-0.22, 0.42), (0.10, 0.30)))


def capsules(theta: np.ndarray) -> list[Capsule]:
    return [Capsule(np.append(a, 0.0), np.append(b, 0.0), LINK_RADIUS) for a, b in ARM.links(theta)]


def min_distance(theta: np.ndarray, obstacles: Sequence[Obstacle] = OBSTACLES) -> float:
    links = capsules(theta)
    return min(distance_pair(*capsule_placement(link), obstacle)[0] for link in links for obstacle in obstacles)


def simulate(mode: str, obstacles: Sequence[Obstacle] = OBSTACLES) -> dict[str, np.ndarray]:
    """``mode``: none, one_point or two_points."""
    theta = solve_position(ARM, START, SEED)
    steps = round(DURATION / DT)
    record: dict[str, list] = {k: [] for k in ("t", "error", "joint_rate", "min_distance", "active")}
    for k in range(steps + 1):
        t = k * DT
        desired = START + VELOCITY * t
        error = desired - ARM.end_effector(theta)
        rate = VELOCITY + GAIN * error  # eq. 4.26
        jacobian = ARM.position_jacobian(theta)
        active = 0
        if mode == "none":
            joint_rate = pseudo_inverse(jacobian) @ rate
        else:
            links = capsules(theta)
            points = [
                control_point(links, obstacle, mode == "two_points", PARAMETERS.influence) for obstacle in obstacles
            ]
            point_jacobians = [np.vstack([ARM.point_jacobian(theta, p.point[:2], p.link), np.zeros((1, ARM.n))])
                               for p in points]  # fmt: skip
            joint_rate = avoidance_velocities(jacobian, rate, point_jacobians, points, PARAMETERS)
            active = sum(p.distance < PARAMETERS.influence for p in points)
        record["t"].append(t)
        record["error"].append(error)
        record["joint_rate"].append(joint_rate)
        record["min_distance"].append(min_distance(theta, obstacles))
        record["active"].append(active)
        theta = theta + DT * joint_rate
    return {key: np.array(values) for key, values in record.items()}


def metrics_of(run: dict[str, np.ndarray]) -> dict[str, float]:
    steps = np.abs(np.diff(run["joint_rate"], axis=0))
    return {
        "min_distance": float(run["min_distance"].min()),
        "max_joint_velocity_step": float(steps.max()),
        "max_task_error": float(np.linalg.norm(run["error"], axis=1).max()),
        "avoidance_active_samples": int(np.count_nonzero(run["active"])),
    }


def plot(runs: dict[str, dict[str, np.ndarray]], path: Path) -> None:
    plt = pyplot()

    modes = ("none", "one_point", "two_points")
    figure, axes = plt.subplots(3, 3, figsize=(13, 9))
    for column, mode in enumerate(modes):
        run = runs[mode]
        t = run["t"]
        axes[0, column].plot(t, run["error"][:, 0] * 1000, label="e_x")
        axes[0, column].plot(t, run["error"][:, 1] * 1000, label="e_y")
        axes[0, column].set_title(mode.replace("_", " "))
        axes[0, column].set_ylabel("task error [mm]")
        axes[0, column].legend(loc="upper right")
        axes[1, column].plot(t, run["joint_rate"])
        axes[1, column].set_ylabel("joint rates [rad/s]")
        axes[2, column].plot(t, run["min_distance"])
        for level, style in ((PARAMETERS.security, "--"), (PARAMETERS.unsafe, ":"), (0.0, "-")):
            axes[2, column].axhline(level, color="gray", ls=style, lw=0.8)
        axes[2, column].set_ylabel("min link–obstacle distance [m]")
        axes[2, column].set_xlabel("time [s]")
    save_figure(figure, path, 110)

    figure, axes = plt.subplots(1, 3, figsize=(13, 4.5))
    for column, mode in enumerate(modes):
        theta = solve_position(ARM, START, SEED)
        run = runs[mode]
        for k, rate in enumerate(run["joint_rate"]):
            if k % 50 == 0:
                joints = ARM.joint_positions(theta)
                axes[column].plot(joints[:, 0], joints[:, 1], "-o", ms=2, lw=1, color=(k / len(run["t"]), 0.3, 0.6))
            theta = theta + DT * rate
        for obstacle in OBSTACLES:
            centre = obstacle.placement.getTranslation()
            half = obstacle.shape.halfSide
            axes[column].add_patch(plt.Rectangle((centre[0] - half[0], centre[1] - half[1]), 2 * half[0], 2 * half[1],
                                                 color="k", alpha=0.3))  # fmt: skip
        axes[column].plot([START[0]] * 2, [START[1], START[1] + VELOCITY[1] * DURATION], "r--", lw=1)
        axes[column].set_aspect("equal")
        axes[column].set_title(f"{mode.replace('_', ' ')} (postures every 0.5 s)")
    save_figure(figure, path.with_name("fig_4_17_postures.png"), 110)


def main(argv: Sequence[str] | None = None) -> int:
    out = output_folder("Reproduce thesis §4.3.3: 10R collision avoidance.", argv)
    runs = {}
    obstacles = {
        o.name: {"centre": o.placement.getTranslation()[:2].tolist(), "size": (2 * o.shape.halfSide[:2]).tolist()}
        for o in OBSTACLES
    }
    metrics: dict[str, object] = {
        "obstacles": obstacles,
        "d_if": PARAMETERS.influence,
        "d_sr": PARAMETERS.security,
        "d_uf": PARAMETERS.unsafe,
    }
    for mode in ("none", "one_point", "two_points"):
        print(f"simulating {mode.replace('_', ' ')} ...", flush=True)
        runs[mode] = simulate(mode)
        metrics[mode] = metrics_of(runs[mode])
    # The avoidance acts in the primary task's null space: while no link is within d_uf (α_e = 1)
    # the end-effector error is that of the run without avoidance.
    for mode in ("one_point", "two_points"):
        gap = np.linalg.norm(runs[mode]["error"] - runs["none"]["error"], axis=1)
        metrics[mode]["task_error_difference_from_none_m"] = float(gap.max())  # type: ignore[index]
    one = metrics["one_point"]["max_joint_velocity_step"]  # type: ignore[index]
    two = metrics["two_points"]["max_joint_velocity_step"]  # type: ignore[index]
    metrics["two_over_one_max_joint_velocity_step"] = two / one
    figure = out / "fig_4_18_4_20.png"
    plot(runs, figure)
    metrics["figures"] = [figure.name, "fig_4_17_postures.png"]
    write_metrics(out, metrics)
    for mode in ("none", "one_point", "two_points"):
        m = metrics[mode]
        print(
            f"  {mode:10s} min distance {m['min_distance'] * 1000:7.1f} mm, largest joint-rate step "  # type: ignore[index]
            f"{m['max_joint_velocity_step']:.3f} rad/s, max task error {m['max_task_error'] * 1000:.2f} mm"
        )  # type: ignore[index]
    print(f"  two points / one point, largest joint-rate step: {metrics['two_over_one_max_joint_velocity_step']:.2f}")
    print(f"wrote {out / 'metrics.json'} and {', '.join(metrics['figures'])}")  # type: ignore[arg-type]
    return 0


if __name__ == "__main__":
    sys.exit(main())
