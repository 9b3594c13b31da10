"""Reproduction of thesis §5.5.2 (Fig. 5.8/5.9): unfolding the arm θ0 → θ1 in 4 s, RMAC against NMPC.

``./racoon repro unfold-rmac-nmpc --out DIR``. Closed loop on the racoon_dynamics core (free
floating, 1 kHz physics, 100 Hz control): the controllers see the noisy joint encoders through
the Kalman observer (eq. 5.14–5.19) and the base pose; the reference is the quintic of eq. 5.55;
the run lasts 5 s. ``rmac`` is resolved motion acceleration control with the generalized Jacobian
on the tool pose the quintic gives (the thesis's baseline); ``rmac_joint`` its joint-space form.
Metrics per controller: the largest |τ|/τ_max requested before saturation, the samples
requesting more than a limit, and the joint error and speed at the end.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from racoon_common.reproduction import output_folder, pyplot, save_figure, write_metrics
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_obdh.closed_loop import ClosedLoop
from racoon_obdh.control.controllers import NMPC, RMAC, NMPCConfig, TaskRMAC
from racoon_obdh.control.model import DoubleIntegrator
from racoon_obdh.control.observer import JointKalmanFilter
from racoon_obdh.onboard import Command, Readings
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.trajectories import Quintic

THETA_0 = np.array([0.0, -math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
THETA_1 = np.array([0.0, math.pi / 4, 0.0, 2 * math.pi / 5, 0.0, -math.pi / 6, 0.0])
UNFOLD_S = 4.0
RUN_S = 5.0


@dataclass
class ToolReference:
    """The tool's pose, twist and acceleration along the quintic joint path, the base free floating."""

    poses: list[pin.SE3]
    twists: np.ndarray
    accelerations: np.ndarray

    @classmethod
    def along(cls, path: Quintic, kinematics: ServicerKinematics, sample_time: float, steps: int) -> ToolReference:
        q = pin.neutral(kinematics.model)
        q[7:] = THETA_0
        poses, twists = [], []
        for k in range(steps + 1):
            position, rate, _ = path(k * sample_time)
            q[7:] = position
            kinematics.update(q)
            poses.append(kinematics.tool_pose().copy())
            twists.append(kinematics.tool_jacobian() @ rate)
            v = np.concatenate([kinematics.base_velocity_map @ rate, rate])
            base = pin.integrate(kinematics.model, q, sample_time * v)
            q[:7] = base[:7]
        twists_array = np.array(twists)
        return cls(poses, twists_array, np.gradient(twists_array, sample_time, axis=0))


def run(controller_name: str, torque_form: str = "exact") -> dict[str, np.ndarray]:
    core = DynamicsCore(DynamicsConfig(initial_joint_position=tuple(THETA_0)))
    servicer = core.servicer
    sample_time = core.config.control_period
    path = Quintic.between(THETA_0, THETA_1, UNFOLD_S)
    observer = JointKalmanFilter(DoubleIntegrator(7, sample_time), 1e-5, 1e-4, 0.5)
    if controller_name == "nmpc":
        controller = NMPC(servicer.model, servicer.torque_limit, servicer.position_lower, servicer.position_upper,
                          servicer.velocity_limit, NMPCConfig(torque_form=torque_form))  # fmt: skip
    elif controller_name == "rmac":
        kinematics = ServicerKinematics(servicer)
        tool_reference = ToolReference.along(path, kinematics, sample_time, round(RUN_S / sample_time))
        controller = TaskRMAC(kinematics, servicer.model)
    else:
        controller = RMAC(servicer.model)
    sim = core.simulator
    record: dict[str, list] = {k: [] for k in ("t", "theta", "rate", "requested", "applied", "solve_ms")}
    last_input = np.zeros(7)

    def control(t: float, readings: Readings) -> Command:
        nonlocal last_input
        k = round(t / sample_time)
        estimate = observer.update(readings.joint_position, readings.joint_velocity, last_input)
        q, v = sim.q.copy(), sim.v.copy()  # base pose and rate from the attitude sensors; joints estimated
        q[7:], v[6:] = estimate[:7], estimate[7:]
        if controller_name == "nmpc":
            reference = np.array([np.concatenate(path(t + i * sample_time)[:2]) for i in range(1, 21)])
            torque, diagnostics = controller.step(q, v, reference)
            last_input = controller.last_input
        elif controller_name == "rmac":
            torque, diagnostics = controller.step(
                q, v, tool_reference.poses[k], tool_reference.twists[k], tool_reference.accelerations[k], path(t)[0]
            )
            last_input = path(t)[2]
        else:
            position, rate, acceleration = path(t)
            torque, diagnostics = controller.step(q, v, position, rate, acceleration)
            last_input = acceleration
        record["t"].append(t)
        record["requested"].append(diagnostics.requested_torque)
        record["solve_ms"].append(diagnostics.solve_time_ms)
        return Command(torque)

    loop = ClosedLoop(core, control)
    for _ in range(round(RUN_S / sample_time)):
        loop.step()
        record["theta"].append(sim.joint_position.copy())
        record["rate"].append(sim.joint_velocity.copy())
        record["applied"].append(sim.applied.joint_torque.copy())
    return {key: np.array(value) for key, value in record.items()}


def metrics_of(run_data: dict[str, np.ndarray], torque_limit: np.ndarray) -> dict[str, float]:
    ratio = np.abs(run_data["requested"]) / torque_limit
    return {
        "max_torque_ratio": float(ratio.max()),
        "torque_limit_violations": int(np.count_nonzero(np.any(ratio > 1.0 + 1e-9, axis=1))),
        "final_joint_error": float(np.abs(run_data["theta"][-1] - THETA_1).max()),
        "final_joint_speed": float(np.abs(run_data["rate"][-1]).max()),
        "solve_ms_median": float(np.median(run_data["solve_ms"])),
    }


def plot(runs: dict[str, dict[str, np.ndarray]], torque_limit: np.ndarray, path: Path) -> None:
    plt = pyplot()

    figure, axes = plt.subplots(3, 2, figsize=(12, 8.5), sharex=True)
    for column, name in enumerate(("rmac", "nmpc")):
        data = runs[name]
        t = data["t"]
        axes[0, column].plot(t, np.degrees(data["theta"] - THETA_1))
        axes[0, column].set_ylabel("θ − θ1 [deg]")
        axes[0, column].set_title(name.upper())
        axes[1, column].plot(t, data["rate"])
        axes[1, column].set_ylabel("joint rate [rad/s]")
        for joint in (1, 3, 5):
            axes[2, column].plot(t, data["requested"][:, joint], label=f"τ{joint + 1} requested")
            axes[2, column].axhline(torque_limit[joint], color="gray", ls=":", lw=0.8)
            axes[2, column].axhline(-torque_limit[joint], color="gray", ls=":", lw=0.8)
        axes[2, column].set_ylabel("torque [N·m]")
        axes[2, column].set_xlabel("time [s]")
        axes[2, column].legend(loc="upper right")
    save_figure(figure, path, 110)


def main(argv: Sequence[str] | None = None) -> int:
    out = output_folder("Reproduce thesis §5.5.2: unfolding, RMAC against NMPC.", argv)
    torque_limit = DynamicsCore().servicer.torque_limit
    runs, metrics = {}, {}
    for name, controller, form in (("rmac", "rmac", "exact"), ("rmac_joint", "rmac_joint", "exact"),
                                   ("nmpc", "nmpc", "exact"), ("nmpc_box", "nmpc", "box")):  # fmt: skip
        print(f"closed loop, {name} ...", flush=True)
        runs[name] = run(controller, form)
        metrics[name] = metrics_of(runs[name], torque_limit)
    figure = out / "fig_5_8_5_9.png"
    plot(runs, torque_limit, figure)
    metrics["figure"] = figure.name  # type: ignore[assignment]
    write_metrics(out, metrics)
    for name in ("rmac", "rmac_joint", "nmpc", "nmpc_box"):
        m = metrics[name]
        error_deg = np.degrees(m["final_joint_error"])
        print(f"  {name:8s} max |τ|/τ_max {m['max_torque_ratio']:.3f}, violations {m['torque_limit_violations']}, "
              f"final error {error_deg:.3f} deg, final speed {m['final_joint_speed']:.4f} rad/s, "
              f"solve {m['solve_ms_median']:.2f} ms")  # fmt: skip
    print(f"wrote {out / 'metrics.json'} and {figure.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
