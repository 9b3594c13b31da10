"""Soak: repeated manoeuvres through the whole lab in lockstep for 30 simulated minutes (issue 10).

One ``./racoon lab`` run of a generated scenario: the operator sends ``manoeuvre`` telecommands
through the relay, unfold → ring → unfold → line → … each once the AMM is back in station keeping,
until the simulated time is up; every node, the recorder and the dashboard's logging run throughout.
The processes are the same from the first manoeuvre to the last, so anything that grows with the
run — memory, file handles, solve time — shows.

- Every 5 wall seconds, from /proc: each process's resident memory and open file descriptors,
  against the simulated time the lab last printed.
- From the bag afterwards: the NMPC step's wall time (ControllerStatus.solve_time_ms) per simulated
  minute, and the manoeuvres done.
- Growth: the median over the last fifth of the run over the median over its second fifth (the first
  is warm-up: imports, caches, the first chunks). Baseline: the same run's early figures. Goals:
  memory ≤ 1.1×, file handles ≤ +2, solve time ≤ 1.1×.

``python bench/soak.py [--minutes M]`` (default 30). Writes ``bench/results/soak.json`` and the
curves to ``bench/results/soak.png`` (the report copies it to docs/figures/).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import yaml

from racoon_bringup.bag import read_messages
from racoon_common.processes import open_files, resident_bytes

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results" / "soak.json"
FIGURE = RESULTS.with_suffix(".png")
CYCLE = ("unfold", "ring", "unfold", "line")  # ~33 simulated seconds
SAMPLE_EVERY_S = 5.0
PROGRESS = re.compile(r"\[lab\] t=\s*([\d.]+) s")


def scenario(minutes: float) -> dict:
    steps = [{"when": "start" if i == 0 else "state:station_keeping", "command": "manoeuvre",
              "arguments": [f"path={CYCLE[i % len(CYCLE)]}"]} for i in range(int(minutes * 60 / 6) + 8)]  # fmt: skip
    return {
        "name": "soak", "description": f"{minutes:g} simulated minutes of repeated manoeuvres (bench/soak.py)",
        "pacing": "lockstep", "timeout_s": minutes * 60 * 3 + 300, "max_sim_s": minutes * 60 + 30,
        "record": True, "dashboard": True, "target": {"position": [-0.2, 8.0, 1.8]}, "script": steps,
        "until": f"time:{minutes * 60:g}",
        "success": {"max_torque_ratio": 1.0, "min_planner_distance_m": 0.02, "min_sigma": 0.02},
    }  # fmt: skip


def early_and_late(times: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Medians of the run's second fifth (after the warm-up) and of its last fifth."""
    end = times.max()
    early = values[(times >= 0.2 * end) & (times < 0.4 * end)]
    late = values[times >= 0.8 * end]
    return float(np.median(early)), float(np.median(late))


def growth(times: np.ndarray, values: np.ndarray) -> float:
    """The last fifth's median over the second fifth's."""
    early, late = early_and_late(times, values)
    return late / max(early, 1e-12)


def sample(run: Path, lab: subprocess.Popen, sim_time: list[float]) -> list[dict]:
    """Resident memory and descriptors of every lab process, every SAMPLE_EVERY_S, until the lab ends."""
    while lab.poll() is None and not (run / "pids.json").exists():
        time.sleep(0.2)
    pids = json.loads((run / "pids.json").read_text()) if (run / "pids.json").exists() else {}
    samples = []
    while lab.poll() is None:
        row = {"sim_s": sim_time[0], "processes": {}}
        for name, pid in pids.items():
            rss, fds = resident_bytes(pid), open_files(pid)
            if rss is not None and fds is not None:
                row["processes"][name] = {"rss_mb": rss / 2**20, "fds": fds}
        if sim_time[0] > 0 and row["processes"]:
            samples.append(row)
        time.sleep(SAMPLE_EVERY_S)
    return samples


def solve_times(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    stamps, values = [], []
    for _, _, msg in read_messages(bag, ["/space/obdh/controller_status"]):
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        values.append(float(msg.solve_time_ms))
    return np.array(stamps), np.array(values)


def plot(samples: list[dict], solve: tuple[np.ndarray, np.ndarray], path: Path) -> None:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    figure, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    minutes = np.array([s["sim_s"] for s in samples]) / 60
    for name in samples[0]["processes"]:
        axes[0].plot(minutes, [s["processes"].get(name, {}).get("rss_mb", np.nan) for s in samples], label=name)
        axes[1].plot(minutes, [s["processes"].get(name, {}).get("fds", np.nan) for s in samples], label=name)
    axes[0].set_ylabel("resident memory [MiB]")
    axes[0].legend(fontsize=8, ncol=3)
    axes[1].set_ylabel("open file descriptors")
    stamps, values = solve
    bins = np.arange(0, stamps.max() / 60 + 1, 1.0)
    index = np.digitize(stamps / 60, bins)
    full = [i for i in range(1, len(bins) + 1) if np.count_nonzero(index == i) >= 3000]  # whole minutes (6000)
    centres = [bins[i - 1] + 0.5 for i in full]
    axes[2].plot(centres, [np.median(values[index == i]) for i in full], label="median")
    axes[2].plot(centres, [np.percentile(values[index == i], 99) for i in full], label="p99")
    axes[2].set_ylabel("NMPC step [ms], per minute")
    axes[2].set_xlabel("simulated time [min]")
    axes[2].legend()
    figure.suptitle("Soak: repeated manoeuvres through the whole lab, lockstep")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="simulated minutes (default 30)")
    args = parser.parse_args(argv)
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="racoon-bench-soak-") as tmp:
        file = Path(tmp) / "soak.yaml"
        file.write_text(yaml.safe_dump(scenario(args.minutes), sort_keys=False))
        run = Path(tmp) / "run"
        print(f"[soak] {args.minutes:g} simulated minutes of manoeuvres through the lab, lockstep ...", flush=True)
        lab = subprocess.Popen([str(ROOT / "racoon"), "lab", str(file), "--out", str(run)], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)  # fmt: skip
        sim_time = [0.0]
        log: list[str] = []

        def follow() -> None:
            assert lab.stdout is not None
            last_print = 0.0
            for line in lab.stdout:
                log.append(line)
                match = PROGRESS.search(line)
                if match:
                    sim_time[0] = float(match.group(1))
                    if time.monotonic() - last_print > 60:  # a progress line a minute
                        print(f"[soak] t={sim_time[0] / 60:5.1f} of {args.minutes:g} min, "
                              f"{(time.monotonic() - started) / 60:.1f} min wall", flush=True)  # fmt: skip
                        last_print = time.monotonic()

        reader = threading.Thread(target=follow, daemon=True)
        reader.start()
        samples = sample(run, lab, sim_time)
        lab.wait()
        reader.join(timeout=10)
        summary = json.loads((run / "summary.json").read_text())
        print("[soak] reading the solve times from the bag ...", flush=True)
        solve = solve_times(Path(summary["bag"]))
        bag_mb = sum(f.stat().st_size for f in Path(summary["bag"]).rglob("*") if f.is_file()) / 2**20
    if len(samples) < 10 or solve[0].size == 0:
        print("".join(log[-30:]))
        print("[soak] too short a run to say anything", file=sys.stderr)
        return 1
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    plot(samples, solve, FIGURE)
    times = np.array([s["sim_s"] for s in samples])
    per_process = {}
    for name in samples[0]["processes"]:
        rss = np.array([s["processes"].get(name, {}).get("rss_mb", np.nan) for s in samples])
        fds = np.array([s["processes"].get(name, {}).get("fds", np.nan) for s in samples])
        keep = np.isfinite(rss)
        fds_early, fds_late = early_and_late(times[keep], fds[keep])
        per_process[name] = {"rss_mb_start": float(rss[keep][0]), "rss_mb_end": float(rss[keep][-1]),
                             "rss_growth": growth(times[keep], rss[keep]), "fds_start": int(fds[keep][0]),
                             "fds_end": int(fds[keep][-1]), "fds_max": int(fds[keep].max()),
                             "fds_growth": int(fds_late - fds_early)}  # fmt: skip
    stamps, values = solve
    solve_early, solve_late = early_and_late(stamps, values)
    flown = [m for m in summary.get("manoeuvres", []) if m["done"]]
    results = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "simulated_minutes": float(stamps.max() / 60), "wall_minutes": (time.monotonic() - started) / 60,
        "success": summary["success"], "failure": summary.get("failure"), "checks": summary.get("checks"),
        "manoeuvres_done": len(flown), "manoeuvres_started": len(summary.get("manoeuvres", [])),
        "real_time_factor": summary.get("real_time_factor"), "bag_mb": bag_mb,
        "processes": per_process,
        "solve_ms": {"median_early": solve_early, "median_late": solve_late, "growth": growth(stamps, values),
                     "p99": float(np.percentile(values, 99))},
        "goals": {"rss_growth": 1.1, "fds_growth": 2, "solve_growth": 1.1},
        "figure": str(FIGURE.relative_to(ROOT)),
    }  # fmt: skip
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nsoak — {results['simulated_minutes']:.1f} simulated minutes in {results['wall_minutes']:.1f} wall, "
          f"{len(flown)} of {results['manoeuvres_started']} manoeuvres done, lab "
          f"{'success' if summary['success'] else 'FAILED: ' + str(summary.get('failure'))}")  # fmt: skip
    for name, p in per_process.items():
        memory = f"{p['rss_mb_start']:6.1f} → {p['rss_mb_end']:6.1f} MiB (growth ×{p['rss_growth']:.3f})"
        print(f"  {name:10s} memory {memory}   file handles {p['fds_start']} → {p['fds_end']} (max {p['fds_max']})")
    print(f"  NMPC step median {solve_early:.2f} → {solve_late:.2f} ms (growth ×{results['solve_ms']['growth']:.3f}), "
          f"p99 {results['solve_ms']['p99']:.2f} ms; bag {bag_mb:.0f} MiB")  # fmt: skip
    print(f"results in {RESULTS.relative_to(ROOT)}, curves in {FIGURE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
