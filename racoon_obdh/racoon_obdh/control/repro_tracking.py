"""Reproductions of thesis §5.5.3 (Fig. 5.10/5.11): the NMPC tracking a path with passive constraints.

- ``./racoon repro ring-obstacles --out DIR``: the tool tracks a figure eight ("infinite ring")
  in 10 s past two spheres and a cylinder; anti-collision dampers (eq. 5.38–5.41, two control
  points per obstacle) against the same run without them.
- ``./racoon repro line-singularity --out DIR``: the tool tracks a line that stretches the arm into
  its singularity; anti-singularity dampers (eq. 5.42–5.45) against the same run without them.

The planner's part: a joint reference from the task path by closed-loop IK on the generalized
Jacobian (eq. 4.26, 5.6), integrated with the free-floating base, unaware of obstacles and
singularities (DLS keeps it finite through the singular stretch). The controller's part: the NMPC
tracks that reference on the racoon_dynamics core (1 kHz physics, noisy encoders, Kalman
observer), with the passive constraints computed each period from the current state.

The thesis gives the obstacles' geometry only in its figure. Here they are placed from the
reference itself: each sits 0.03 m beside a link's swept path at chosen times, so that following
the reference blindly hits it, while the arm starts more than d_if away from all three.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from racoon_common.reproduction import output_folder, pyplot, save_figure, write_metrics
from racoon_dynamics.commands import ValidCommand
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_obdh.control.constraints import DamperParameters, VelocityDamper, collision_damper, singularity_dampers
from racoon_obdh.control.controllers import NMPC, NMPCConfig
from racoon_obdh.control.model import DoubleIntegrator
from racoon_obdh.control.observer import JointKalmanFilter
from racoon_obdh.planning.collision_avoidance import Obstacle
from racoon_obdh.planning.servicer_ik import ServicerIK, sphere
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.task_priority import DLSParameters, dls_inverse
from racoon_obdh.planning.trajectories import figure_eight, line

THETA_1 = np.array([0.0, math.pi / 4, 0.0, 2 * math.pi / 5, 0.0, -math.pi / 6, 0.0])
DURATION = 10.0
TS = 0.01
HORIZON = 20
DAMPERS = DamperParameters()
START_CLEARANCE = 0.12  # [m] the arm starts this far from every obstacle (beyond d_if)


@dataclass
class Reference:
    t: np.ndarray
    position: np.ndarray  # joint positions, steps × 7
    rate: np.ndarray
    tool: np.ndarray  # the task path's tool positions, steps × 3

    def window(self, k: int) -> np.ndarray:
        """Np × 14 rows [θ_ref, θ̇_ref] for k+1 … k+Np (held at the end)."""
        rows = [min(k + i, len(self.t) - 1) for i in range(1, HORIZON + 1)]
        return np.hstack([self.position[rows], self.rate[rows]])


PathFunction = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def plan_reference(path: PathFunction, kinematics: ServicerKinematics, gain: float = 5.0) -> Reference:
    """Closed-loop IK (eq. 4.26) on the GJM with DLS, the base moving as momentum conservation says."""
    q = pin.neutral(kinematics.model)
    q[7:] = THETA_1
    kinematics.update(q)
    orientation = kinematics.tool_pose().rotation.copy()
    steps = round(DURATION / TS) + 1
    record = {"t": [], "position": [], "rate": [], "tool": []}
    for k in range(steps):
        t = k * TS
        desired, velocity, _ = path(t)
        kinematics.update(q)
        tool = kinematics.tool_pose()
        error = np.concatenate([desired - tool.translation, pin.log3(orientation @ tool.rotation.T)])
        twist = np.concatenate([velocity, np.zeros(3)]) + gain * error
        rate = dls_inverse(kinematics.tool_jacobian(), DLSParameters(0.05, 0.05)) @ twist
        record["t"].append(t)
        record["position"].append(q[7:].copy())
        record["rate"].append(rate)
        record["tool"].append(desired)
        v = np.concatenate([kinematics.base_velocity_map @ rate, rate])
        q = pin.integrate(kinematics.model, q, TS * v)
    return Reference(*(np.array(record[key]) for key in ("t", "position", "rate", "tool")))


def start_tool_position(kinematics: ServicerKinematics) -> np.ndarray:
    q = pin.neutral(kinematics.model)
    q[7:] = THETA_1
    kinematics.update(q)
    return kinematics.tool_pose().translation.copy()


def link_point(reference: Reference, kinematics: ServicerKinematics, k: int, joint: str, along: float) -> tuple:
    q = pin.neutral(kinematics.model)
    q[7:] = reference.position[k]
    kinematics.update(q)
    frame = kinematics.data.oMi[kinematics.model.getJointId(joint)]
    return frame.translation + along * frame.rotation[:, 2], frame.rotation


def place_obstacles(reference: Reference, kinematics: ServicerKinematics) -> list[Obstacle]:
    """Two spheres and a cylinder on three links' swept paths (see the module docstring).

    Each is placed where its link's point has moved farthest from its start within a third of the
    run, just beside the link (the reference passes 5 mm into it), and kept only where the arm's
    start is at least START_CLEARANCE from it.
    """
    picks = [("sphere_A", "joint_7", 0.05, 0.04, (0.10, 0.45)), ("sphere_B", "joint_6", 0.04, 0.04, (0.55, 0.95)),
             ("cylinder_C", "joint_5", 0.10, 0.03, (0.55, 0.95))]  # fmt: skip
    steps = len(reference.t)
    start = ServicerIK(kinematics, [])
    obstacles: list[Obstacle] = []
    for name, joint, along, radius, (first, last) in picks:
        start_point, _ = link_point(reference, kinematics, 0, joint, along)

        def moved(i: int, _joint: str = joint, _along: float = along, _start: np.ndarray = start_point) -> float:
            return float(np.linalg.norm(link_point(reference, kinematics, i, _joint, _along)[0] - _start))

        window = sorted(range(int(first * steps), int(last * steps), 5), key=moved, reverse=True)
        link_radius = 0.06
        for k in window:
            point, frame_rotation = link_point(reference, kinematics, k, joint, along)
            outward = frame_rotation[:, 0]  # beside the link, across its axis
            centre = point + (radius + link_radius - 0.005) * outward
            if name.startswith("sphere"):
                candidate = sphere(name, centre, radius)
            else:
                axis = frame_rotation[:, 1]
                rotation = np.column_stack([np.cross(axis, outward), outward, axis])
                candidate = Obstacle(name, coal.Cylinder(radius, 0.12), coal.Transform3s(rotation, centre))
            q = pin.neutral(kinematics.model)
            q[7:] = reference.position[0]
            kinematics.update(q)
            start.set_obstacles([candidate])
            if start.control_points()[0].distance >= START_CLEARANCE:
                obstacles.append(candidate)
                break
    return obstacles


def sigma_gradients(q: np.ndarray, indices: np.ndarray, probe: ServicerKinematics, step: float = 1e-6) -> np.ndarray:
    """∇_θ σ_i of the tool GJM by central differences, one row per index i."""
    gradients = np.zeros((len(indices), 7))
    for j in range(7):
        values = []
        for h in (step, -step):
            moved = q.copy()
            moved[7 + j] += h
            probe.update(moved)
            values.append(np.linalg.svd(probe.tool_jacobian(), compute_uv=False)[indices])
        gradients[:, j] = (values[0] - values[1]) / (2 * step)
    return gradients


def closed_loop(reference: Reference, obstacles: list[Obstacle], collision: bool, singularity: bool) -> dict:
    core = DynamicsCore(DynamicsConfig(initial_joint_position=tuple(THETA_1)))
    servicer = core.servicer
    sim = core.simulator
    nmpc = NMPC(servicer.model, servicer.torque_limit, servicer.position_lower, servicer.position_upper,
                servicer.velocity_limit, NMPCConfig())  # fmt: skip
    observer = JointKalmanFilter(DoubleIntegrator(7, TS), 1e-5, 1e-4, 0.5)
    kinematics = ServicerKinematics(servicer)
    ik = ServicerIK(kinematics, obstacles)
    probe = ServicerKinematics(servicer)
    record = {k: [] for k in ("min_distance", "sigma", "tool_error", "requested", "collision_active",
                              "singularity_active", "solve_ms")}  # fmt: skip
    measurement = core.sensors.joints(sim.joint_position, sim.joint_velocity)
    for k in range(len(reference.t) - 1):
        estimate = observer.update(measurement.position, measurement.velocity, nmpc.last_input)
        q, v = sim.q.copy(), sim.v.copy()
        q[7:], v[6:] = estimate[:7], estimate[7:]
        kinematics.update(q)
        dampers: list[VelocityDamper] = []
        distance = math.inf
        if obstacles:
            for point in ik.control_points():
                distance = min(distance, point.distance)
                joint = ik.link_objects[point.link].parentJoint
                candidates = [(point.nearest, point.distance)]
                if point.mpd is not None and point.mpd_distance is not None:
                    candidates.append((point.mpd, point.mpd_distance))  # the second control point
                for location, gap in candidates:
                    damper = collision_damper(point.normal, kinematics.point_jacobian(joint, location), gap, DAMPERS)
                    if collision and damper is not None:
                        dampers.append(damper)
        jacobian = kinematics.tool_jacobian()
        s = np.linalg.svd(jacobian, compute_uv=False)
        low = np.flatnonzero(s < DAMPERS.sigma_influence)
        if singularity and low.size:  # every singular value in the influence zone gets its damper (§5.3.2)
            dampers += singularity_dampers(sigma_gradients(q, low, probe), s[low], DAMPERS)
        torque, diagnostics = nmpc.step(q, v, reference.window(k), dampers)
        core.receive_command(ValidCommand(torque, 0, None))
        result = core.advance_period()
        measurement = result.joints
        record["min_distance"].append(distance)
        record["sigma"].append(float(s[-1]))
        record["tool_error"].append(float(np.linalg.norm(sim.tool_pose().translation - reference.tool[k + 1])))
        record["requested"].append(np.max(np.abs(diagnostics.requested_torque) / servicer.torque_limit))
        record["collision_active"].append(any(d.kind == "collision" for d in dampers))
        record["singularity_active"].append(any(d.kind == "singularity" for d in dampers))
        record["solve_ms"].append(diagnostics.solve_time_ms)
    return {key: np.array(values) for key, values in record.items()}


def plot(runs: dict[str, dict], quantity: str, limit: float, label: str, path: Path) -> None:
    plt = pyplot()

    figure, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    t = np.arange(len(runs["constrained"][quantity])) * TS
    for name, style in (("constrained", "-"), ("unconstrained", "--")):
        axes[0].plot(t, runs[name][quantity], style, label=name)
        axes[1].plot(t, runs[name]["tool_error"] * 1000, style, label=name)
        axes[2].plot(t, runs[name]["requested"], style, label=name)
    axes[0].axhline(limit, color="r", lw=0.8, ls=":")
    axes[0].set_ylabel(label)
    axes[0].legend()
    axes[1].set_ylabel("tool error [mm]")
    axes[2].axhline(1.0, color="r", lw=0.8, ls=":")
    axes[2].set_ylabel("max |τ|/τ_max")
    axes[2].set_xlabel("time [s]")
    save_figure(figure, path, 110)


def ring_main(argv: Sequence[str] | None = None) -> int:
    out = output_folder("Reproduce thesis Fig. 5.10: the ring past three obstacles.", argv)
    kinematics = ServicerKinematics()
    centre = start_tool_position(kinematics)
    print("planning the joint reference for the figure eight ...", flush=True)
    reference = plan_reference(lambda t: figure_eight(t, centre, 0.20, 0.16, DURATION, axes=(1, 2)), kinematics)
    obstacles = place_obstacles(reference, kinematics)
    runs = {}
    for name, on in (("constrained", True), ("unconstrained", False)):
        print(f"closed loop, {name} ...", flush=True)
        runs[name] = closed_loop(reference, obstacles, collision=on, singularity=False)
    c, u = runs["constrained"], runs["unconstrained"]
    metrics = {
        "min_distance": float(c["min_distance"].min()),
        "d_uf": DAMPERS.distance_unsafe,
        "anti_collision_activations": int(np.count_nonzero(c["collision_active"])),
        "tracking_rmse": float(np.sqrt(np.mean(c["tool_error"] ** 2))),
        "max_torque_ratio": float(c["requested"].max()),
        "unconstrained_min_distance": float(u["min_distance"].min()),
        "unconstrained_tracking_rmse": float(np.sqrt(np.mean(u["tool_error"] ** 2))),
        "nmpc_solve_ms_median": float(np.median(c["solve_ms"])),
        "obstacles": [o.name for o in obstacles],
        "figure": "fig_5_10.png",
    }
    plot(runs, "min_distance", DAMPERS.distance_unsafe, "min distance [m]", out / metrics["figure"])
    write_metrics(out, metrics)
    print(f"  min distance {metrics['min_distance'] * 1000:.1f} mm (d_uf {DAMPERS.distance_unsafe * 1000:.0f} mm); "
          f"without the dampers {metrics['unconstrained_min_distance'] * 1000:.1f} mm; "
          f"{metrics['anti_collision_activations']} periods with anti-collision active; tracking RMSE "
          f"{metrics['tracking_rmse'] * 1000:.1f} mm; max |τ|/τ_max {metrics['max_torque_ratio']:.2f}")  # fmt: skip
    print(f"wrote {out / 'metrics.json'} and {metrics['figure']}")
    return 0


def line_main(argv: Sequence[str] | None = None) -> int:
    out = output_folder("Reproduce thesis Fig. 5.11: a line into a singularity.", argv)
    kinematics = ServicerKinematics()
    start = start_tool_position(kinematics)
    shoulder = np.array([0.0, 0.0, 0.96])
    outward = (start - shoulder) / np.linalg.norm(start - shoulder)
    end = shoulder + 1.25 * outward  # beyond the arm's reach from the shoulder (1.13 m): it must stretch
    print("planning the joint reference for the line ...", flush=True)
    reference = plan_reference(lambda t: line(t, start, end, DURATION), kinematics)
    runs = {}
    for name, on in (("constrained", True), ("unconstrained", False)):
        print(f"closed loop, {name} ...", flush=True)
        runs[name] = closed_loop(reference, [], collision=False, singularity=on)
    c, u = runs["constrained"], runs["unconstrained"]
    metrics = {
        "min_sigma": float(c["sigma"].min()),
        "sigma_uf": DAMPERS.sigma_unsafe,
        "anti_singularity_activations": int(np.count_nonzero(c["singularity_active"])),
        "unconstrained_min_sigma": float(u["sigma"].min()),
        "tracking_rmse": float(np.sqrt(np.mean(c["tool_error"] ** 2))),
        "max_torque_ratio": float(c["requested"].max()),
        "nmpc_solve_ms_median": float(np.median(c["solve_ms"])),
        "figure": "fig_5_11.png",
    }
    plot(runs, "sigma", DAMPERS.sigma_unsafe, "min singular value", out / metrics["figure"])
    write_metrics(out, metrics)
    print(f"  min σ {metrics['min_sigma']:.4f} (σ_uf {DAMPERS.sigma_unsafe}); without the dampers "
          f"{metrics['unconstrained_min_sigma']:.4f}; {metrics['anti_singularity_activations']} periods with "
          f"anti-singularity active; max |τ|/τ_max {metrics['max_torque_ratio']:.2f}")  # fmt: skip
    print(f"wrote {out / 'metrics.json'} and {metrics['figure']}")
    return 0


if __name__ == "__main__":
    sys.exit(ring_main())
