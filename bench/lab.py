"""Benchmark of the whole lab (racoon_bringup): the capture mission in lockstep and in real time.

Each run is ``./racoon lab capture`` with every node, the recorder and the dashboard's logging.

- **lockstep**: simulated over wall seconds (goal ≥ 4× real time).
- **realtime** (paced to the wall clock, factor 1): the summary's ``deadline_misses`` — periods the
  dynamics simulated with a command older than the period (the held or the safe one) — over all periods
  (goal < 0.1 %), and its ``command_latency_ms``: the recorder's receive time of the joint command
  stamped t minus that of the state stamped t (goal p99 ≤ 2 ms; both racoon_bringup.summary); the
  lab's CPU (goal ≤ 1.2 cores); messages the recorder lost, from the gaps in the 100 Hz
  servicer-state stamps and the telemetry frame counters (goal 0).

Baselines in the same run: the thesis's 10-ms control period for the latency, one core for the CPU,
the wall clock for the factor. Writes ``bench/results/lab.json``.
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

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results" / "lab.json"
PERIOD_S = 0.01


def run_lab(out: Path, *overrides: str) -> dict:
    command = [str(ROOT / "racoon"), "lab", "capture", "--out", str(out), "--quiet", *overrides]
    subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, timeout=600, check=False)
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


def main() -> int:
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                                 "platform": platform.platform()},
                     "date": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="racoon-bench-lab-") as tmp:
        print("[lockstep] the capture mission ...", flush=True)
        lockstep = run_lab(Path(tmp) / "lockstep")
        print("[realtime] the capture mission, paced to the wall clock ...", flush=True)
        realtime = run_lab(Path(tmp) / "realtime", "--set", "pacing=realtime")
        missing = recorder_losses(Path(realtime["bag"]))
    if realtime["deadline_misses"] is None or (realtime["command_latency_ms"] or {}).get("p99") is None:
        raise SystemExit(f"the realtime lab's bag has no commands to judge ({realtime['failure']}): see its logs")
    misses, periods = realtime["deadline_misses"]["count"], realtime["deadline_misses"]["periods"]
    results["lockstep"] = {"success": lockstep["success"], "real_time_factor": lockstep["real_time_factor"],
                           "simulated_s": lockstep["simulated_s"], "cpu_percent": lockstep["cpu_percent"]}  # fmt: skip
    results["realtime"] = {
        "success": realtime["success"], "failure": realtime["failure"], "final_state": realtime["final_state"],
        "real_time_factor": realtime["real_time_factor"], "deadline_misses": misses, "periods": periods,
        "deadline_miss_ratio": realtime["deadline_misses"]["fraction"],
        "cpu_cores": sum(realtime["cpu_percent"].values()) / 100, "cpu_percent": realtime["cpu_percent"],
        "state_to_command_ms": realtime["command_latency_ms"], "recorder_missing": missing,
    }  # fmt: skip
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    r = results["realtime"]
    latency = r["state_to_command_ms"]
    lost = r["recorder_missing"]["servicer_state"] + r["recorder_missing"]["telemetry_frames"]
    rows = [
        ("lockstep: simulated / wall time", f"{results['lockstep']['real_time_factor']:.2f}×", "≥ 4×",
         results["lockstep"]["real_time_factor"] >= 4),
        ("realtime: deadline misses / periods", f"{100 * r['deadline_miss_ratio']:.2f} % ({misses}/{periods})",
         "< 0.1 %", r["deadline_miss_ratio"] < 0.001),
        ("realtime: state → command p99 / 10-ms period", f"{latency['p99']:.2f} ms ({latency['p99'] / 10:.2f})",
         "≤ 2 ms", latency["p99"] <= 2.0),
        ("realtime: lab CPU / one core", f"{r['cpu_cores']:.2f}", "≤ 1.2", r["cpu_cores"] <= 1.2),
        ("realtime: messages lost by the recorder", f"{lost}", "0", lost == 0),
    ]  # fmt: skip
    print(f"\nthe lab, {os.cpu_count()} cores — capture mission: lockstep "
          f"{'complete' if lockstep['success'] else 'FAILED'}, realtime {r['final_state']}"
          + (f" ({r['failure']})" if r["failure"] else ""))  # fmt: skip
    for name, value, goal, met in rows:
        print(f"  {name:46s} {value:22s} goal {goal:8s} {'met' if met else 'NOT met'}")
    print(f"results in {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
