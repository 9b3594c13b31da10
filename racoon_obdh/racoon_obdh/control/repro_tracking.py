"""Reproductions of thesis §5.5.3 (Fig. 5.10/5.11): the NMPC tracking a path with passive constraints.

- ``./racoon repro ring-obstacles --out DIR``: the tool tracks a figure eight ("infinite ring")
  in 10 s past two spheres and a cylinder; anti-collision dampers (eq. 5.38–5.41, two control
  points per obstacle) against the same run without them.
- ``./racoon repro line-singularity --out DIR``: the tool tracks a line that stretches the arm into
  its singularity; anti-singularity dampers (eq. 5.42–5.45) against the same run without them.

The planner's part (racoon_obdh.planning.manoeuvres, the same paths the OBDH flies as its
``manoeuvre`` telecommand): a joint reference from the task path by closed-loop IK on the
generalized Jacobian (eq. 4.26, 5.6), integrated with the free-floating base, unaware of obstacles
and singularities (DLS keeps it finite through the singular stretch), and the ring's obstacles
placed from that reference. The controller's part (here): the NMPC tracks the reference on the
racoon_dynamics core (1 kHz physics, noisy encoders, Kalman observer), with the passive
constraints computed each period from the current state.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin

from racoon_common.reproduction import output_folder, pyplot, save_figure, write_metrics
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_obdh.closed_loop import ClosedLoop
from racoon_obdh.control.constraints import DamperParameters, VelocityDamper, control_point_dampers, singularity_dampers
from racoon_obdh.control.controllers import NMPC, NMPCConfig
from racoon_obdh.control.model import DoubleIntegrator
from racoon_obdh.control.observer import JointKalmanFilter
from racoon_obdh.onboard import Command, Readings
from racoon_obdh.planning import manoeuvres
from racoon_obdh.planning.collision_avoidance import Obstacle
from racoon_obdh.planning.servicer_ik import ServicerIK
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics, singular_value_gradients

THETA_1 = np.array([0.0, math.pi / 4, 0.0, 2 * math.pi / 5, 0.0, -math.pi / 6, 0.0])
TS = 0.01
HORIZON = 20
DAMPERS = DamperParameters()


def start_configuration(kinematics: ServicerKinematics) -> np.ndarray:
    """The unfolded arm θ₁ on a base at the origin, where both runs start."""
    q = pin.neutral(kinematics.model)
    q[7:] = THETA_1
    return q


def closed_loop(
    reference: manoeuvres.Reference,
    obstacles: list[Obstacle],
    collision: bool,
    singularity: bool,
    nmpc_config: NMPCConfig | None = None,
) -> dict:
    core = DynamicsCore(DynamicsConfig(initial_joint_position=tuple(THETA_1)))
    servicer = core.servicer
    sim = core.simulator
    nmpc = NMPC(servicer.model, servicer.torque_limit, servicer.position_lower, servicer.position_upper,
                servicer.velocity_limit, nmpc_config or NMPCConfig())  # fmt: skip
    observer = JointKalmanFilter(DoubleIntegrator(7, TS), 1e-5, 1e-4, 0.5)
    kinematics = ServicerKinematics(servicer)
    ik = ServicerIK(kinematics, obstacles)
    probe = ServicerKinematics(servicer)
    record = {k: [] for k in ("min_distance", "sigma", "tool_error", "requested", "collision_active",
                              "singularity_active", "solve_ms")}  # fmt: skip

    def control(t: float, readings: Readings) -> Command:
        k = round(t / TS)
        estimate = observer.update(readings.joint_position, readings.joint_velocity, nmpc.last_input)
        q, v = sim.q.copy(), sim.v.copy()  # the base's pose and rate as the thesis's simulations have them
        q[7:], v[6:] = estimate[:7], estimate[7:]
        kinematics.update(q)
        dampers: list[VelocityDamper] = []
        distance = math.inf
        if obstacles:
            for point in ik.control_points():
                distance = min(distance, point.distance)
                if collision:
                    joint = ik.link_objects[point.link].parentJoint
                    dampers += control_point_dampers(point, partial(kinematics.point_jacobian, joint), DAMPERS)
        jacobian = kinematics.tool_jacobian()
        s = np.linalg.svd(jacobian, compute_uv=False)
        low = np.flatnonzero(s < DAMPERS.sigma_influence)
        if singularity and low.size:  # every singular value in the influence zone gets its damper (§5.3.2)
            dampers += singularity_dampers(singular_value_gradients(probe, q, low), s[low], DAMPERS)
        torque, diagnostics = nmpc.step(q, v, reference.window(k, HORIZON), dampers)
        record["min_distance"].append(distance)
        record["sigma"].append(float(s[-1]))
        record["requested"].append(np.max(np.abs(diagnostics.requested_torque) / servicer.torque_limit))
        record["collision_active"].append(any(d.kind == "collision" for d in dampers))
        record["singularity_active"].append(any(d.kind == "singularity" for d in dampers))
        record["solve_ms"].append(diagnostics.solve_time_ms)
        return Command(torque)

    loop = ClosedLoop(core, control)
    for k in range(len(reference.t) - 1):
        loop.step()
        record["tool_error"].append(float(np.linalg.norm(sim.tool_pose().translation - reference.tool[k + 1])))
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
    print("planning the joint reference for the figure eight ...", flush=True)
    ring = manoeuvres.plan("ring", kinematics, start_configuration(kinematics), THETA_1, 4.0, TS)
    reference, obstacles = ring.reference, ring.keep_out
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
    print("planning the joint reference for the line ...", flush=True)
    reference = manoeuvres.plan("line", kinematics, start_configuration(kinematics), THETA_1, 4.0, TS).reference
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
