"""Benchmark of the whole lab (racoon_bringup): the capture mission in lockstep and in real time.

Each run is ``./racoon lab capture`` with every node, the recorder and the dashboard's logging.

- **lockstep**: simulated over wall seconds (goal ≥ 4× real time).
- **realtime** (paced to the wall clock, factor 1): the summary's ``deadline_misses`` — periods the
  dynamics simulated with a command older than the period (the held or the safe one) — over all periods
  (goal < 0.1 %), and its ``command_latency_ms``: the recorder's receive time of the joint command
  stamped t minus that of the state stamped t (goal p99 ≤ 2 ms; both racoon_bringup.summary); the
  lab's CPU (goal ≤ 1.2 cores); messages the recorder lost, from the gaps in the 100 Hz
  servicer-state stamps and the telemetry frame counters (goal 0).

Then the real-time run once more on the default executor with ``scheduling: fifo`` (the dynamics and the OBDH on
SCHED_FIFO, each on a core: racoon_common.scheduling; issue 19, item 7), as ratios to its normal scheduling.

Both, once with each of rclpy's executors every lab process can spin (``RACOON_EXECUTOR``,
racoon_common.nodes: the SingleThreadedExecutor and the Jazzy wheels' EventsExecutor), the events one as
ratios to the single-threaded one's (issue 19, item 2).

Baselines in the same run: the thesis's 10-ms control period for the latency, one core for the CPU,
the wall clock for the factor, the single-threaded executor for the events one. Writes
``bench/results/lab.json``.
"""

from __future__ import annotations

import itertools
import json
import os
import platform
import subprocess
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

from racoon_bringup.bag import read_messages
from racoon_common.nodes import DEFAULT_EXECUTOR, EXECUTOR_VARIABLE, EXECUTORS

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results" / "lab.json"
PERIOD_S = 0.01


def run_lab(out: Path, executor: str, *overrides: str) -> dict:
    command = [str(ROOT / "racoon"), "lab", "capture", "--out", str(out), "--quiet", *overrides]
    env = {**os.environ, EXECUTOR_VARIABLE: executor}
    subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, timeout=600, check=False, env=env)
    spun = (out / "logs" / "obdh.log").read_text()
    if f"spinning on the {executor} executor" not in spun:
        raise SystemExit(f"the lab in {out} did not spin the {executor} executor: see its logs")
    return json.loads((out / "summary.json").read_text())


def stamp(msg: object) -> float:
    return round(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, 6)  # type: ignore[attr-defined]


def recorder_losses(bag: Path) -> dict:
    """Messages the recorder lost: gaps in the 100 Hz servicer-state stamps and in the telemetry frame counters."""
    ticks: set[int] = set()
    counters: set[int] = set()
    for topic, _, msg in read_messages(bag, ["/space/servicer/state", "/space/obdh/telemetry"]):
        if topic == "/space/servicer/state":
            ticks.add(round(stamp(msg) / PERIOD_S))
        else:
            counters.add(int(msg.frame_counter))

    def gaps(values: set[int]) -> int:
        ordered = sorted(values)
        return sum(b - a - 1 for a, b in itertools.pairwise(ordered) if b > a + 1)

    return {"servicer_state": gaps(ticks), "telemetry_frames": gaps(counters), "state_periods": len(ticks)}


def measure(tmp: Path, executor: str) -> dict:
    """The capture mission in lockstep and in real time, every lab process on ``executor``."""
    print(f"[{executor}: lockstep] the capture mission ...", flush=True)
    lockstep = run_lab(tmp / f"{executor}-lockstep", executor)
    return {
        "lockstep": {"success": lockstep["success"], "real_time_factor": lockstep["real_time_factor"],
                     "simulated_s": lockstep["simulated_s"], "cpu_percent": lockstep["cpu_percent"],
                     "cpu_cores": sum(lockstep["cpu_percent"].values()) / 100},
        "realtime": measure_realtime(tmp, executor, "normal"),
    }  # fmt: skip


def measure_realtime(tmp: Path, executor: str, scheduling: str) -> dict:
    """The capture mission paced to the wall clock, every lab process on ``executor``, the dynamics and the OBDH
    scheduled so (``scheduling``: racoon_common.scheduling)."""
    print(f"[{executor}: realtime, {scheduling} scheduling] the capture mission, paced to the wall clock ...",
          flush=True)  # fmt: skip
    realtime = run_lab(tmp / f"{executor}-realtime-{scheduling}", executor, "--set", "pacing=realtime", "--set",
                       f"scheduling={scheduling}")  # fmt: skip
    if realtime["deadline_misses"] is None or (realtime["command_latency_ms"] or {}).get("p99") is None:
        raise SystemExit(f"the realtime lab's bag has no commands to judge ({realtime['failure']}): see its logs")
    return {
        "scheduling": scheduling,
        "success": realtime["success"], "failure": realtime["failure"], "final_state": realtime["final_state"],
        "real_time_factor": realtime["real_time_factor"], "deadline_misses": realtime["deadline_misses"]["count"],
        "periods": realtime["deadline_misses"]["periods"],
        "deadline_miss_ratio": realtime["deadline_misses"]["fraction"],
        "cpu_cores": sum(realtime["cpu_percent"].values()) / 100, "cpu_percent": realtime["cpu_percent"],
        "state_to_command_ms": realtime["command_latency_ms"],
        "recorder_missing": recorder_losses(Path(realtime["bag"])),
    }  # fmt: skip


def rows(result: dict) -> list[tuple[str, str, str, bool]]:
    return [
        ("lockstep: simulated / wall time", f"{result['lockstep']['real_time_factor']:.2f}×", "≥ 4×",
         result["lockstep"]["real_time_factor"] >= 4),
        ("lockstep: lab CPU / one core", f"{result['lockstep']['cpu_cores']:.2f}", "", True),
        *realtime_rows(result["realtime"]),
    ]  # fmt: skip


def realtime_rows(r: dict) -> list[tuple[str, str, str, bool]]:
    latency = r["state_to_command_ms"]
    lost = r["recorder_missing"]["servicer_state"] + r["recorder_missing"]["telemetry_frames"]
    misses, periods = r["deadline_misses"], r["periods"]
    return [
        ("realtime: deadline misses / periods", f"{100 * r['deadline_miss_ratio']:.2f} % ({misses}/{periods})",
         "< 0.1 %", r["deadline_miss_ratio"] < 0.001),
        ("realtime: state → command p99 / 10-ms period", f"{latency['p99']:.2f} ms ({latency['p99'] / 10:.2f})",
         "≤ 2 ms", latency["p99"] <= 2.0),
        ("realtime: lab CPU / one core", f"{r['cpu_cores']:.2f}", "≤ 1.2", r["cpu_cores"] <= 1.2),
        ("realtime: messages lost by the recorder", f"{lost}", "0", lost == 0),
    ]  # fmt: skip


def main() -> int:
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                                 "platform": platform.platform()},
                     "date": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="racoon-bench-lab-") as tmp:
        results["executors"] = {executor: measure(Path(tmp), executor) for executor in EXECUTORS}
        # SCHED_FIFO for the dynamics and the OBDH (issue 19, item 7), against the same executor's normal scheduling.
        results["fifo"] = measure_realtime(Path(tmp), DEFAULT_EXECUTOR, "fifo")
    single, events = results["executors"]["single"], results["executors"]["events"]
    results["events_over_single"] = {
        "lockstep_real_time_factor": events["lockstep"]["real_time_factor"] / single["lockstep"]["real_time_factor"],
        "lockstep_cpu_cores": events["lockstep"]["cpu_cores"] / single["lockstep"]["cpu_cores"],
        "realtime_cpu_cores": events["realtime"]["cpu_cores"] / single["realtime"]["cpu_cores"],
        "realtime_latency_p99": events["realtime"]["state_to_command_ms"]["p99"]
        / single["realtime"]["state_to_command_ms"]["p99"],
    }
    fifo, normal = results["fifo"], results["executors"][DEFAULT_EXECUTOR]["realtime"]
    results["fifo_over_normal"] = {
        "deadline_miss_ratio": fifo["deadline_miss_ratio"] / normal["deadline_miss_ratio"]
        if normal["deadline_miss_ratio"]
        else None,
        "latency_p99": fifo["state_to_command_ms"]["p99"] / normal["state_to_command_ms"]["p99"],
        "cpu_cores": fifo["cpu_cores"] / normal["cpu_cores"],
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nthe lab, {os.cpu_count()} cores — the capture mission, each executor")
    for executor, result in results["executors"].items():
        r = result["realtime"]
        print(f"{executor}: lockstep {'complete' if result['lockstep']['success'] else 'FAILED'}, realtime "
              f"{r['final_state']}" + (f" ({r['failure']})" if r["failure"] else ""))  # fmt: skip
        for name, value, goal, met in rows(result):
            print(f"  {name:46s} {value:22s} " + (f"goal {goal:8s} {'met' if met else 'NOT met'}" if goal else ""))
    print("events / single: " + ", ".join(f"{k} {v:.2f}" for k, v in results["events_over_single"].items()))
    print(f"{DEFAULT_EXECUTOR}, the dynamics and the OBDH on SCHED_FIFO: realtime {fifo['final_state']}"
          + (f" ({fifo['failure']})" if fifo["failure"] else ""))  # fmt: skip
    for name, value, goal, met in realtime_rows(fifo):
        print(f"  {name:46s} {value:22s} " + (f"goal {goal:8s} {'met' if met else 'NOT met'}" if goal else ""))
    ratios = results["fifo_over_normal"].items()
    print("fifo / normal: " + ", ".join(f"{k} {v:.2f}" for k, v in ratios if v is not None))
    print(f"results in {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
