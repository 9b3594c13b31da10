"""Profile of the whole lab, node by node (issue 19, item 1): where each process's CPU goes per 10-ms period.

``./racoon lab capture`` in lockstep with every node, the recorder and the dashboard, each lab process sampled by
py-spy from the release of simulated time to its end (``--nonblocking``: the process is never paused, so the
profile does not slow the lab it measures). For each process:

- its CPU per control period [µs] — the summary's CPU share times the wall time, over the simulated periods —
  against the baseline of the thesis's 10-ms period;
- the functions of this project that take most of its samples (inclusive: a function and what it calls), as
  shares of the process's samples.

Writes ``bench/results/profile.json`` and ``docs/profile.md`` (the budget table).
"""

from __future__ import annotations

import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results" / "profile.json"
TABLE = ROOT / "docs" / "profile.md"
PERIOD_S = 0.01
RATE_HZ = 200  # py-spy's samples a second, each process
RELEASED = "simulated time released at t=0"  # the dynamics' log line at the lab's release
PROCESSES = ("dynamics", "obdh", "relay", "recorder", "dashboard")
TOP = 10  # functions listed a process
ENTRY_FRAMES = ("(racoon_common/nodes.py)",)  # every sample's: the process's main and its executor's spin
FRAME = re.compile(r"^(?P<function>.*) \((?P<file>[^():]+):\d+\)$")


def py_spy() -> str:
    found = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
    if not Path(found).exists():
        raise SystemExit("py-spy is not installed (requirements.txt has it: ./racoon setup installs it)")
    return found


def frames(stack: str) -> list[str]:
    """``function (package/module.py)`` of each frame of one of py-spy's raw stacks, outermost first."""
    named = []
    for frame in stack.split(";"):
        match = FRAME.match(frame)
        named.append(f"{match['function']} ({match['file']})" if match else frame)
    return named


def profile_of(raw: Path) -> tuple[int, Counter[str]]:
    """The samples of one process and, for each of this project's functions, the samples it was on the stack."""
    samples, inclusive = 0, Counter[str]()
    for line in raw.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        samples += int(count)
        for name in set(frames(stack)):
            if "racoon_" in name and not name.endswith(ENTRY_FRAMES) and not name.startswith("main "):
                inclusive[name] += int(count)
    return samples, inclusive


def run_profiled(out: Path) -> tuple[dict, dict[str, Path]]:
    """The capture mission through the lab, each process under py-spy; the summary and each process's samples."""
    command = [str(ROOT / "racoon"), "lab", "capture", "--out", str(out / "run"), "--quiet"]
    lab = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    pids_file, dynamics_log = out / "run" / "pids.json", out / "run" / "logs" / "dynamics.log"
    # From the release of simulated time on (the dynamics logs it): the periods the CPU per period counts, not the
    # imports and the discovery before them.
    while not (pids_file.exists() and dynamics_log.exists() and RELEASED in dynamics_log.read_text()):
        if lab.poll() is not None:
            raise SystemExit(f"the lab ended before it released simulated time: see {out / 'run' / 'logs'}")
        time.sleep(0.05)
    pids = json.loads(pids_file.read_text())
    raws, samplers = {}, []
    for name in PROCESSES:
        if name in pids:
            raws[name] = out / f"{name}.raw"
            samplers.append(subprocess.Popen(
                [py_spy(), "record", "--pid", str(pids[name]), "--rate", str(RATE_HZ), "--nonblocking",
                 "--format", "raw", "--output", str(raws[name])],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            ))  # fmt: skip
    lab.wait(timeout=900)
    for name, sampler in zip(raws, samplers, strict=True):  # each ends with its process
        said, _ = sampler.communicate(timeout=60)
        if sampler.returncode != 0 or not raws[name].exists():
            raise SystemExit(f"py-spy could not sample the {name} process (exit {sampler.returncode}): {said.strip()}")
    return json.loads((out / "run" / "summary.json").read_text()), raws


def budget(summary: dict, raws: dict[str, Path]) -> dict:
    wall_s = summary["wall_s"]  # from the release of simulated time on, as the samples
    periods = summary["simulated_s"] / PERIOD_S
    processes = {}
    for name, raw in raws.items():
        samples, inclusive = profile_of(raw) if raw.exists() else (0, Counter())
        cpu_s = summary["cpu_percent"].get(name, 0.0) / 100 * wall_s
        per_period_us = 1e6 * cpu_s / periods
        top = inclusive.most_common(TOP)
        processes[name] = {
            "cpu_per_period_us": per_period_us, "cpu_over_period": per_period_us / (1e6 * PERIOD_S),
            "samples": samples, "top": [{"function": f, "share": n / samples} for f, n in top],
        }  # fmt: skip
    return {"simulated_s": summary["simulated_s"], "real_time_factor": summary["real_time_factor"],
            "periods": round(periods), "success": summary["success"], "processes": processes}  # fmt: skip


def markdown(results: dict) -> str:
    b = results["budget"]
    lines = [
        "# Where the lab's CPU goes, per control period",
        "",
        f"Generated by `./racoon bench profile` (`bench/profile.py`) on {results['date']}, "
        f"{results['machine']['cpus']} CPUs: the capture mission through the lab in lockstep "
        f"({b['simulated_s']:.1f} simulated s at "
        f"{b['real_time_factor']:.2f}× real time, {b['periods']} periods, "
        f"{'captured' if b['success'] else 'NOT captured'}), every process sampled by py-spy at {RATE_HZ} Hz without "
        "pausing it. CPU per period: the process's CPU time over the simulated 10-ms periods (against the period "
        "itself); its functions: the share of its samples each was on the stack (inclusive).",
        "",
        "| process | CPU per period | of the 10-ms period | where (inclusive share of its samples) |",
        "|---|---:|---:|---|",
    ]
    for name, p in b["processes"].items():
        where = "; ".join(f"`{t['function']}` {100 * t['share']:.0f} %" for t in p["top"]) or "—"
        lines.append(f"| {name} | {p['cpu_per_period_us']:.0f} µs | {100 * p['cpu_over_period']:.1f} % | {where} |")
    total = sum(p["cpu_per_period_us"] for p in b["processes"].values())
    lines += ["", f"All of them: {total:.0f} µs of CPU per 10-ms period on {results['machine']['cpus']} CPUs.", ""]
    return "\n".join(lines)


def main() -> int:
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                                 "platform": platform.platform()},
                     "date": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
    print("[profile] the capture mission through the lab, every process under py-spy ...", flush=True)
    with tempfile.TemporaryDirectory(prefix="racoon-bench-profile-") as tmp:
        summary, raws = run_profiled(Path(tmp))
        results["budget"] = budget(summary, raws)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    TABLE.write_text(markdown(results))
    b = results["budget"]
    print(f"\nthe lab in lockstep: {b['real_time_factor']:.2f}× real time, {b['periods']} periods")
    for name, p in b["processes"].items():
        print(f"  {name:10s} {p['cpu_per_period_us']:7.0f} µs a period ({100 * p['cpu_over_period']:5.1f} % of it)")
        for t in p["top"][:6]:
            print(f"      {100 * t['share']:5.1f} %  {t['function']}")
    print(f"results in {RESULTS.relative_to(ROOT)}, the table in {TABLE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
