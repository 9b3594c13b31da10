"""Benchmark of the Rerun dashboard (racoon_mcc): the lab's real-time factor and CPU with and without it.

The lab (dynamics, OBDH, relay; the mission started at once by a test operator on the space side) runs
twice per pacing: without the dashboard (the baseline, measured in the same run) and with it (the
``dashboard`` node on the ground domain: every telemetry frame drawn, the predictive display at
250 Hz, the HUD batched every 10 frames, everything saved to an ``.rrd``). Real-time factor:
simulated over wall seconds of the same window.

- **realtime**: paced to the wall clock; the factor achieved must stay at 1. This is the goal.
- **lockstep**: as fast as the OBDH answers. Each 10 ms period is a DDS round trip dynamics → OBDH
  → dynamics, so the factor is bound by latency, not CPU (the lab uses about one of the two cores):
  it shows how much the dashboard's extra process delays those round trips.

In-process, the dashboard core's cost per telemetry frame: batched HUD scalars (every 10 frames,
``send_columns``) against one log call per value (``batch_frames = 1``), and without the
predictive display, measured on the same frames.

CPU: each process's user + system time over the measured window, in % of one core.
Writes ``bench/results/dashboard.json``.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))  # the system tests' process harness: one way to start the lab

from racoon_common.domains import lease_domain_pair  # noqa: E402
from racoon_common.processes import cpu_seconds  # noqa: E402
from racoon_common.telecommand_auth import write_key  # noqa: E402
from racoon_testing import ProcessGroup, executable, start_relay, start_space_segment, wait_for_uplink  # noqa: E402

RESULTS = ROOT / "bench" / "results" / "dashboard.json"
SIMULATED_S = {"lockstep": 14.0, "realtime": 10.0}
CORE_FRAMES = 200


def core_cost_ms(batch_frames: int, prediction: bool, folder: Path) -> float:
    """Wall milliseconds per telemetry frame of the dashboard core, logging to an .rrd."""
    import numpy as np  # noqa: PLC0415
    import rerun as rr  # noqa: PLC0415

    from racoon_dynamics.core import DynamicsConfig, DynamicsCore  # noqa: PLC0415
    from racoon_mcc.dashboard import Dashboard, TelemetryFrame  # noqa: PLC0415
    from racoon_mcc.prediction import DelayedState, PredictiveDisplay  # noqa: PLC0415

    core = DynamicsCore(DynamicsConfig())
    sim = core.simulator
    recording = rr.RecordingStream("racoon_bench_dashboard")
    recording.set_sinks(rr.FileSink(str(folder / f"core_{batch_frames}_{prediction}.rrd")))
    predictor = PredictiveDisplay(core.servicer, core.target, 250.0) if prediction else None
    dashboard = Dashboard(recording, core.servicer, core.target, prediction=predictor, batch_frames=batch_frames)
    dashboard.log_scene()
    frames = []
    for index in range(CORE_FRAMES):  # a moving arm: the frames of a commanded unfolding
        sim.apply_command(np.full(7, 0.5))
        sim.step(10)
        state = DelayedState(sim.base_pose(), sim.joint_position.copy(), sim.joint_velocity.copy(), np.full(7, 0.5),
                             sim.target_pose(), sim.target_twist_world())  # fmt: skip
        frames.append(TelemetryFrame(0.1 * index, state, sim.tool_pose(), sim.capture_point_pose(), False, 0.3, 0.2,
                                     0.4, np.zeros((20, 3))))  # fmt: skip
    start = time.perf_counter()
    for frame in frames:
        dashboard.telemetry(frame, age_s=0.27)
    dashboard.flush()
    recording.flush(timeout_sec=30.0)
    cost = 1000.0 * (time.perf_counter() - start) / CORE_FRAMES
    recording.disconnect()
    return cost


def run_lab(pacing: str, with_dashboard: bool, folder: Path) -> dict:
    key = folder / "telecommand.key"
    write_key(key)
    rrd = folder / f"{pacing}.rrd"
    with lease_domain_pair() as lease:
        processes = ProcessGroup(lease)
        try:
            relay = start_relay(processes)
            if with_dashboard:
                dashboard = processes.start("dashboard", [
                    str(executable("racoon_mcc", "dashboard")), "--ros-args", "-p", "viewer:=none",
                    "-p", f"rrd_path:={rrd}",
                ])  # fmt: skip
                dashboard.wait_for(lambda line: "dashboard up" in line, 60)
            operator = processes.program(
                "operator", "--domain-id", str(lease.space), "--key-file", str(key),
                "--script", '[{"on": "start", "command": "start"}]', "--until", f"time:{SIMULATED_S[pacing]}",
                "--timeout", "200",
            )  # fmt: skip
            start_space_segment(processes, key, pacing=pacing)
            wait_for_uplink(relay)
            # The window opens when the start is sent; "sent" and "until" both carry the operator's current
            # simulated time (the latest state it saw) at its wall time "t".
            first = operator.wait_for_event("sent", 60)
            watched = [p for p in processes.processes if p.name in ("dynamics", "obdh", "relay", "dashboard")]
            cpu_start, wall_start = {p.name: cpu_seconds(p.popen.pid) for p in watched}, time.monotonic()
            last = operator.wait_for_event("until", 200)
            wall = time.monotonic() - wall_start
            cpu = {p.name: 100.0 * (cpu_seconds(p.popen.pid) - cpu_start[p.name]) / wall for p in watched}
            assert operator.wait(30) == 0, operator.output
        finally:
            processes.stop_all()
    factor = (last["sim_time"] - first["sim_time"]) / (last["t"] - first["t"])
    result = {"real_time_factor": round(factor, 3), "cpu_percent": {k: round(v, 1) for k, v in cpu.items()},
              "simulated_s": round(last["sim_time"] - first["sim_time"], 2)}  # fmt: skip
    if with_dashboard:
        result["rrd_bytes"] = rrd.stat().st_size
    return result


def main() -> int:
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
                     "date": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="racoon-bench-dashboard-") as tmp:
        for pacing in ("lockstep", "realtime"):
            runs = {}
            for with_dashboard in (False, True):
                label = "with_dashboard" if with_dashboard else "without"
                print(
                    f"[{pacing}] lab {label.replace('_', ' ')}: {SIMULATED_S[pacing]:.0f} s simulated ...", flush=True
                )
                runs[label] = run_lab(pacing, with_dashboard, Path(tmp))
            runs["factor_ratio"] = round(runs["with_dashboard"]["real_time_factor"] /
                                         runs["without"]["real_time_factor"], 3)  # fmt: skip
            results[pacing] = runs
        print("dashboard core, per telemetry frame ...", flush=True)
        costs = {"batched": core_cost_ms(10, True, Path(tmp)), "one_call_per_value": core_cost_ms(1, True, Path(tmp)),
                 "batched_without_prediction": core_cost_ms(10, False, Path(tmp))}  # fmt: skip
        results["core_ms_per_frame"] = {k: round(v, 3) for k, v in costs.items()}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print("\nlab real-time factor and CPU (% of one core), without / with the dashboard")
    for pacing in ("lockstep", "realtime"):
        runs = results[pacing]
        without, with_ = runs["without"], runs["with_dashboard"]
        print(f"  {pacing:9s} factor {without['real_time_factor']:.2f} / {with_['real_time_factor']:.2f} "
              f"(ratio {runs['factor_ratio']:.2f}); dashboard CPU {with_['cpu_percent'].get('dashboard', 0):.0f} %, "
              f"OBDH {without['cpu_percent']['obdh']:.0f} / {with_['cpu_percent']['obdh']:.0f} %, "
              f".rrd {with_['rrd_bytes'] / 1e6:.1f} MB")  # fmt: skip
    c = results["core_ms_per_frame"]
    print(
        f"  core per frame: batched {c['batched']:.2f} ms, one call per value {c['one_call_per_value']:.2f} ms "
        f"(×{c['one_call_per_value'] / c['batched']:.2f}), "
        f"without the prediction {c['batched_without_prediction']:.2f} ms"
    )
    ok = results["realtime"]["with_dashboard"]["real_time_factor"] >= 0.99
    print(f"goal: the dashboard keeps the real-time lab at real time (factor ≥ 0.99 with it): "
          f"{'met' if ok else 'NOT met'}; results in {RESULTS.relative_to(ROOT)}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
