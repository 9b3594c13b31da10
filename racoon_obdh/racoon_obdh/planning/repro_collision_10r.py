"""Reproduction of thesis §4.3.3 (Fig. 4.17–4.20): a 10R planar arm through a corridor of two obstacles.

``./racoon repro collision-10r --out DIR``. Links of 0.1 m (capsules of 5 mm radius), K =
diag(50, 50), x_d = [0.2266, 0.2539 + 0.11 t] for 5 s at 10 ms, d_if = 0.1, d_sr = 0.05,
d_uf = 0.02 m, v_o = 5 m/s; without avoidance, with one control point (the nearest point, the
method of Zlajpah and Nemec 2002) and with two (nearest and maximum-projection-distance points).
Both methods sum eq. 4.36–4.37 over every link–obstacle pair inside d_if (``control_points_inside``).

``--layouts N`` adds a survey: N random two-box layouts in which the run without avoidance collides,
each flown with both methods and with both ways of choosing the control points (every link inside
d_if, or only the closest link of each obstacle), written to ``layouts.json`` and
``fig_layouts.png``. It shows how much the single layout's ratio says.

The thesis gives its obstacles only in a figure. Chosen here: the arm starts curled like a hook
over its path (elbows down, from the seed below); obstacle A (0.06 × 0.06 m, centre (0.02, 0.66))
sits above the hook, where the rising links sweep through it (the run without avoidance collides
with it), and obstacle B (0.1 × 0.3 m, centre (−0.22, 0.42)) walls the corridor on the left.
Both start outside the security distance.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import coal
import numpy as np

from racoon_common.reproduction import pyplot, reproduction_arguments, save_figure, write_metrics
from racoon_obdh.planning.collision_avoidance import (
    AvoidanceParameters,
    Capsule,
    Obstacle,
    avoidance_velocities,
    capsule_placement,
    control_point,
    control_points_inside,
    distance_pair,
    nearest_pairs,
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


def simulate(mode: str, obstacles: Sequence[Obstacle] = OBSTACLES, every_link: bool = True) -> dict[str, np.ndarray]:
    """``mode``: none, one_point or two_points; ``every_link``: a control point for each link inside d_if
    (else only the closest link's, per obstacle)."""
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
        links = capsules(theta)
        nearest = [nearest_pairs(links, o) for o in obstacles]  # once a step: the record and the escape
        if mode == "none":
            joint_rate = pseudo_inverse(jacobian) @ rate
        else:
            two_points = mode == "two_points"
            if every_link:
                points = [
                    point
                    for o, pairs in zip(obstacles, nearest, strict=True)
                    for point in control_points_inside(links, o, two_points, PARAMETERS.influence, pairs)
                ]
            else:
                points = [control_point(links, o, two_points, PARAMETERS.influence, pairs)
                          for o, pairs in zip(obstacles, nearest, strict=True)]  # fmt: skip
            point_jacobians = [np.vstack([ARM.point_jacobian(theta, p.point[:2], p.link), np.zeros((1, ARM.n))])
                               for p in points]  # fmt: skip
            joint_rate = avoidance_velocities(jacobian, rate, point_jacobians, points, PARAMETERS)
            active = sum(p.distance < PARAMETERS.influence for p in points)
        record["t"].append(t)
        record["error"].append(error)
        record["joint_rate"].append(joint_rate)
        record["min_distance"].append(min(pair[0] for pairs in nearest for pair in pairs))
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


def random_layout(rng: np.random.Generator) -> tuple[Obstacle, Obstacle] | None:
    """Two boxes (4–30 cm sides) around the arm, or None when the layout does not test avoidance: the
    tool's own path must stay 6 cm clear of both (only the null space avoids), the start posture
    outside d_if, and the run without avoidance must collide."""
    boxes = tuple(
        box(name, (rng.uniform(-0.4, 0.45), rng.uniform(0.2, 0.95)), (rng.uniform(0.04, 0.3), rng.uniform(0.04, 0.3)))
        for name in "AB"
    )
    path_end = START + VELOCITY * DURATION
    for obstacle in boxes:
        centre, half = obstacle.placement.getTranslation(), obstacle.shape.halfSide
        gap_x = max(abs(START[0] - centre[0]) - half[0], 0.0)
        gap_y = max(START[1] - centre[1] - half[1], centre[1] - path_end[1] - half[1], 0.0)
        if math.hypot(gap_x, gap_y) < 0.06:
            return None
    if min_distance(solve_position(ARM, START, SEED), boxes) < PARAMETERS.influence:
        return None
    return boxes if simulate("none", boxes)["min_distance"].min() < 0.0 else None


POLICIES = {"every_link": True, "closest_link": False}


def survey(count: int, out: Path) -> dict[str, Any]:
    """Both methods and both ways of choosing control points on ``count`` random colliding layouts."""
    rng = np.random.default_rng(0)
    rows: list[dict[str, Any]] = []
    while len(rows) < count:
        layout = random_layout(rng)
        if layout is None:
            continue
        row: dict[str, Any] = {"obstacles": [obstacle_record(o) for o in layout]}
        for policy, every_link in POLICIES.items():
            runs = {mode: metrics_of(simulate(mode, layout, every_link)) for mode in ("one_point", "two_points")}
            steps = {mode: run["max_joint_velocity_step"] for mode, run in runs.items()}
            row[policy] = {**runs, "ratio": steps["two_points"] / steps["one_point"]}
        rows.append(row)
        print(f"  layout {len(rows)}/{count}: two/one largest step {row['every_link']['ratio']:.2f} (every link), "
              f"{row['closest_link']['ratio']:.2f} (closest link)", flush=True)  # fmt: skip
    (out / "layouts.json").write_text(json.dumps(rows, indent=1) + "\n")
    summary: dict[str, Any] = {"layouts": count}
    plt = pyplot()
    figure, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for policy, colour in zip(POLICIES, ("tab:blue", "tab:orange"), strict=True):
        ratios = np.array([row[policy]["ratio"] for row in rows])
        distances = {mode: [row[policy][mode]["min_distance"] for row in rows] for mode in ("one_point", "two_points")}
        summary[policy] = {
            "median_two_over_one_max_joint_velocity_step": float(np.median(ratios)),
            "layouts_two_over_one_at_most_half": int(np.count_nonzero(ratios <= 0.5)),
            "runs_below_d_uf": sum(d < PARAMETERS.unsafe for values in distances.values() for d in values),
        }
        label = policy.replace("_", " ")
        axes[0].hist(np.log2(ratios), bins=20, alpha=0.6, color=colour, label=label)
        for (mode, values), marker in zip(distances.items(), ("o", "^"), strict=True):
            axes[1].scatter(range(count), np.array(values) * 1000, marker=marker, color=colour, s=14,
                            label=f"{label}, {mode.replace('_', ' ')}")  # fmt: skip
    axes[0].axvline(-1.0, color="k", ls="--", lw=0.8)
    axes[0].set_xlabel("log2 of largest joint-rate step, two points / one point (thesis: ≤ −1)")
    axes[0].set_ylabel("layouts")
    axes[0].legend()
    for level in (PARAMETERS.security, PARAMETERS.unsafe):
        axes[1].axhline(level * 1000, color="gray", ls="--", lw=0.8)
    axes[1].set_ylim(-50, 80)
    axes[1].set_xlabel("layout")
    axes[1].set_ylabel("min link–obstacle distance [mm]")
    axes[1].legend(fontsize=7)
    save_figure(figure, out / "fig_layouts.png", 110)
    return summary


def obstacle_record(obstacle: Obstacle) -> dict[str, list[float]]:
    return {
        "centre": obstacle.placement.getTranslation()[:2].tolist(),
        "size": (2 * obstacle.shape.halfSide[:2]).tolist(),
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
    arguments = reproduction_arguments(
        "Reproduce thesis §4.3.3: 10R collision avoidance.",
        argv,
        lambda parser: parser.add_argument(
            "--layouts", type=int, default=0, help="also survey this many random colliding layouts (~20 s each)"
        ),
    )
    out = arguments.out
    if arguments.layouts < 0:
        raise SystemExit("--layouts must be ≥ 0")
    runs = {}
    metrics: dict[str, Any] = {
        "obstacles": {o.name: obstacle_record(o) for o in OBSTACLES},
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
        metrics[mode]["task_error_difference_from_none_m"] = float(gap.max())
    one = metrics["one_point"]["max_joint_velocity_step"]
    two = metrics["two_points"]["max_joint_velocity_step"]
    metrics["two_over_one_max_joint_velocity_step"] = two / one
    figure = out / "fig_4_18_4_20.png"
    plot(runs, figure)
    metrics["figures"] = [figure.name, "fig_4_17_postures.png"]
    if arguments.layouts:
        print(f"surveying {arguments.layouts} random layouts ...", flush=True)
        metrics["survey"] = survey(arguments.layouts, out)
        metrics["figures"].append("fig_layouts.png")
    write_metrics(out, metrics)
    for mode in ("none", "one_point", "two_points"):
        m = metrics[mode]
        print(
            f"  {mode:10s} min distance {m['min_distance'] * 1000:7.1f} mm, largest joint-rate step "
            f"{m['max_joint_velocity_step']:.3f} rad/s, max task error {m['max_task_error'] * 1000:.2f} mm"
        )
    print(f"  two points / one point, largest joint-rate step: {metrics['two_over_one_max_joint_velocity_step']:.2f}")
    for policy in POLICIES if "survey" in metrics else ():
        result = metrics["survey"][policy]
        print(f"  survey, {policy.replace('_', ' ')}: median two/one "
              f"{result['median_two_over_one_max_joint_velocity_step']:.2f}, ≤ ½ in "
              f"{result['layouts_two_over_one_at_most_half']} of {arguments.layouts}, runs below d_uf "
              f"{result['runs_below_d_uf']}")  # fmt: skip
    print(f"wrote {out / 'metrics.json'} and {', '.join(metrics['figures'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
