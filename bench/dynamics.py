"""Benchmark of the racoon_dynamics core: real-time factor, per-period cost breakdown, integrator choice.

Prints and writes ``bench/results/dynamics.json``:

- simulated seconds per wall second of the full control period (1 kHz RK4 physics, momentum
  restoration, target, collision monitoring, sensors) on the default scenario with random
  torques — the baseline is real time, measured by the same clock (goal ≥ 25×);
- the breakdown of one control period into its parts, each as a share of the period;
- RK4 against semi-implicit Euler at 1 kHz over the same 20 s: energy drift with zero torque
  and cost per step, as ratios.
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
import pinocchio as pin

from racoon_dynamics.commands import ValidCommand
from racoon_dynamics.core import DynamicsConfig, DynamicsCore

RESULTS = Path(__file__).resolve().parent / "results" / "dynamics.json"
SIM_SECONDS = 20.0
ROUND_OFF = 1e-16


def real_time_factor(core: DynamicsCore, seconds: float) -> tuple[float, list[float]]:
    rng = np.random.default_rng(0)
    limit = core.servicer.torque_limit
    periods = int(seconds * core.config.control_rate_hz)
    samples = []
    start = time.perf_counter()
    for _ in range(periods):
        core.receive_command(ValidCommand(rng.uniform(-0.3, 0.3, 7) * limit, 0, None))
        tick = time.perf_counter()
        core.advance_period()
        samples.append(time.perf_counter() - tick)
    wall = time.perf_counter() - start
    return seconds / wall, samples


def breakdown(core: DynamicsCore, periods: int = 1000) -> dict[str, float]:
    """Mean wall time [µs] of each part of a control period."""
    sim = core.simulator
    steps = core.config.steps_per_period
    parts: dict[str, list[float]] = {k: [] for k in ("physics_rk4", "momentum_restore", "target", "collisions",
                                                       "collision_readout", "sensors")}  # fmt: skip
    rng = np.random.default_rng(1)
    for _ in range(periods):
        sim.apply_command(rng.uniform(-0.3, 0.3, 7) * core.servicer.torque_limit)  # as in real_time_factor
        t0 = time.perf_counter()
        sim.config.momentum_projection = False
        sim.step(steps)
        t1 = time.perf_counter()
        sim.config.momentum_projection = True
        sim._restore_momentum()
        t2 = time.perf_counter()
        sim.target = sim.target_body.step(sim.target, steps * sim.config.physics_dt)
        t3 = time.perf_counter()
        report = core.check_collisions()
        t4 = time.perf_counter()
        _ = report.pairs
        t5 = time.perf_counter()
        core.sensors.joints(sim.joint_position, sim.joint_velocity)
        core.sensors.attitude(sim.base_pose().rotation, sim.v[3:6])
        core.sensors.navigation(sim.time, sim.base_pose(), sim.target_pose())
        t6 = time.perf_counter()
        for key, value in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5), strict=True):
            value_us = value * 1e6
            parts[key].append(value_us)
    return {key: statistics.fmean(values) for key, values in parts.items()}


def energy_drift(core: DynamicsCore, integrator: str) -> tuple[float, float]:
    """Relative kinetic-energy drift over SIM_SECONDS with zero torque, and µs per physics step."""
    core.reset()
    sim = core.simulator
    sim.set_state(
        np.array([0.3, -1.0, 0.2, 1.0, -0.4, 0.5, 0.1]), np.array([0.02, 0.03, -0.02, 0.03, 0.01, -0.02, 0.03])
    )
    sim.config.momentum_projection = False
    sim.apply_command(np.zeros(7))
    energy = pin.computeKineticEnergy(sim.model, sim.data, sim.q, sim.v)
    steps = int(SIM_SECONDS / sim.config.physics_dt)
    dt = sim.config.physics_dt
    tau = np.zeros(sim.model.nv)
    start = time.perf_counter()
    if integrator == "rk4":
        sim.step(steps)
    else:  # semi-implicit (symplectic) Euler on the Lie group: v first, then q with the new v
        for _ in range(steps):
            sim.v = sim.v + dt * pin.aba(sim.model, sim.data, sim.q, sim.v, tau)
            sim.q = pin.integrate(sim.model, sim.q, dt * sim.v)
    cost = (time.perf_counter() - start) / steps * 1e6
    drift = abs(pin.computeKineticEnergy(sim.model, sim.data, sim.q, sim.v) - energy) / energy
    sim.config.momentum_projection = True
    return float(drift), cost


def main() -> int:
    core = DynamicsCore(DynamicsConfig())
    print(f"racoon_dynamics core: {SIM_SECONDS:g} s of the default scenario, random torques ...", flush=True)
    factor, samples = real_time_factor(core, SIM_SECONDS)
    period_us = np.array(samples) * 1e6
    core.reset()
    parts = breakdown(core)
    total = sum(parts.values())
    rk4_drift, rk4_cost = energy_drift(core, "rk4")
    euler_drift, euler_cost = energy_drift(core, "euler")
    results = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": 2},
        "real_time_factor": factor,
        "real_time_factor_goal": 25.0,
        "period_wall_us": {"median": float(np.median(period_us)), "p99": float(np.percentile(period_us, 99))},
        "breakdown_us": parts,
        "breakdown_share": {key: value / total for key, value in parts.items()},
        "integrators": {
            "rk4": {"energy_drift_rel": rk4_drift, "us_per_step": rk4_cost},
            "semi_implicit_euler": {"energy_drift_rel": euler_drift, "us_per_step": euler_cost},
            # RK4's drift is at round-off; the ratio takes double precision (1e-16) as its floor.
            "euler_drift_over_rk4": euler_drift / max(rk4_drift, ROUND_OFF),
            "rk4_cost_over_euler": rk4_cost / euler_cost,
        },
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    period = results["period_wall_us"]
    print(f"real-time factor: {factor:.1f}x real time (goal 25x); period median {period['median']:.0f} µs, "
          f"p99 {period['p99']:.0f} µs")  # fmt: skip
    print("one control period (10 physics steps):")
    for key, value in parts.items():
        print(f"  {key:18s} {value:8.1f} µs  {100 * value / total:5.1f} %")
    print(f"integrators over {SIM_SECONDS:g} s, zero torque: RK4 drift {rk4_drift:.1e} at {rk4_cost:.1f} µs/step; "
          f"semi-implicit Euler drift {euler_drift:.1e} at {euler_cost:.1f} µs/step "
          f"(Euler drifts >= {results['integrators']['euler_drift_over_rk4']:.1e}x more, RK4 costs "
          f"{results['integrators']['rk4_cost_over_euler']:.1f}x more)")  # fmt: skip
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
