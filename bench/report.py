"""The benchmark report: ``docs/performance.md`` from ``bench/results/*.json`` (run last by ``./racoon bench``).

Every figure is shown against the baseline its benchmark measured in the same run (or the fixed
reference it names: the thesis's 10-ms control period, one core, the wall clock), with its goal.
A benchmark whose results file is missing is listed as not run; nothing here measures anything.
"""

from __future__ import annotations

import json
import platform
import shutil
import sys
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
REPORT = ROOT / "docs" / "performance.md"
Row = tuple[str, str, str, str, bool | None]  # figure, measured, against, goal, met


def dynamics(r: dict) -> list[Row]:
    i = r["integrators"]
    return [
        ("physics: simulated / wall time (1 kHz RK4, 100 Hz periods)", f"{r['real_time_factor']:.1f}×", "wall clock",
         f"≥ {r['real_time_factor_goal']:g}×", r["real_time_factor"] >= r["real_time_factor_goal"]),
        ("physics: control period p99", f"{r['period_wall_us']['p99']:.0f} µs", "10-ms period",
         "—", None),
        ("RK4 step vs semi-implicit Euler", f"{i['rk4_cost_over_euler']:.1f}× the cost", "Euler, same run",
         "—", None),
    ]  # fmt: skip


def runner(r: dict) -> list[Row]:
    return [(f"runner: {name}, simulated / wall, one core", f"{m['real_time_factor']:.2f}× (OBDH "
             f"{100 * m['obdh_share']:.0f} %, dynamics {100 * m['dynamics_share']:.0f} % of the wall)", "wall clock",
             f"≥ {r['goal']:g}×", m["real_time_factor"] >= r["goal"]) for name, m in r["missions"].items()]  # fmt: skip


def planning(r: dict) -> list[Row]:
    return [("task-priority IK step (STR, two control points) median", f"{r['ik_step']['median_us']:.0f} µs "
             f"({r['ik_step_over_baseline']:.1f}× a plain pseudo-inverse step)", "pinv step, same run",
             f"≤ {r['goal_median_us']:g} µs", r["ik_step"]["median_us"] <= r["goal_median_us"])]  # fmt: skip


def nmpc(r: dict) -> list[Row]:
    step, goal, qp, solver = r["nmpc_step"], r["nmpc_step_goal"], r["qp_solvers"], r["nmpc_solver"]
    same = f"{solver}, same QPs"
    met = step["median_ms"] <= goal["median_ms"] and step["p99_ms"] <= goal["p99_ms"]
    measured = (f"{step['median_ms']:.2f} / {step['p99_ms']:.2f} / {step['max_ms']:.2f} ms "
                f"({r['nmpc_step_over_control_period']:.3f} of the period)")  # fmt: skip
    rows: list[Row] = [(f"NMPC step median / p99 / max ({solver})", measured, "thesis's 10-ms period",
                        f"≤ {goal['median_ms']:g} / {goal['p99_ms']:g} ms", met)]  # fmt: skip
    for other, figures in r["nmpc_step_by_solver"].items():
        if other != solver:
            measured = f"{figures['median_ms']:.2f} / {figures['p99_ms']:.2f} ms"
            rows.append((f"NMPC step median / p99 on {other}", measured, "same ring, same run", "—", None))
    fastest = r["fastest_nmpc_solver"]
    rows.append((f"QP: the NMPC's solver ({solver}) is the fastest at KKT ≤ 1e-6", str(fastest),
                 "the NMPC's solvers, same QPs", solver, fastest == solver))  # fmt: skip
    hildreth = r["hildreth_over_nmpc_solver"]
    rows.append((f"QP: Hildreth over {solver} (median)", f"{hildreth:.1f}×", same, "≥ 100×", hildreth >= 100))
    measured = f"{qp[solver]['median_ms']:.3f} / {qp[solver + '_every_row']['median_ms']:.3f} ms"
    rows.append((f"QP: {solver} median, in the working set / on every row", measured, "—", "—", None))
    for other, ratio in r["median_over_nmpc_solver"].items():
        if other in ("daqp", "proxqp", "osqp"):  # the NMPC's other solver (in the working set), and OSQP
            rows.append((f"QP: {other} over {solver} (median)", f"{ratio:.1f}×", same, "—", None))
    return rows


def relay(r: dict) -> list[Row]:
    down, base = r["downlink_added"], r["baseline_dds"]
    own = down["median_ms"] - 2 * base["median_ms"]  # a relayed frame makes two DDS hops
    return [("relay: latency added beyond the modelled delay, p99", f"{down['p99_ms']:.2f} ms "
             f"(plain DDS hop {base['p99_ms']:.2f} ms; relay's own ≈ {own:.1f} ms median)", "a DDS hop, same run",
             "≤ 2 ms", down["p99_ms"] <= 2.0),
            ("relay: CPU", f"{r['relay_cpu_percent']:.1f} % of a core", "one core", "—", None)]  # fmt: skip


def dashboard(r: dict) -> list[Row]:
    lock, real, core = r["lockstep"], r["realtime"], r["core_ms_per_frame"]
    return [
        ("dashboard: real-time factor, real-time lab, without / with", f"{real['without']['real_time_factor']:.2f} / "
         f"{real['with_dashboard']['real_time_factor']:.2f}", "the lab without it", "≥ 0.99 with it",
         real["with_dashboard"]["real_time_factor"] >= 0.99),
        ("dashboard: lockstep lab, without / with", f"{lock['without']['real_time_factor']:.2f} / "
         f"{lock['with_dashboard']['real_time_factor']:.2f} (×{lock['factor_ratio']:.2f})", "the lab without it",
         "—", None),
        ("dashboard: core per telemetry frame, batched / one call per value",
         f"{core['batched']:.1f} / {core['one_call_per_value']:.1f} ms", "unbatched, same frames", "—", None),
    ]  # fmt: skip


def realtime_rows(label: str, real: dict) -> list[Row]:
    """A real-time lab run's figures (``bench/lab.py``'s ``measure_realtime``), each against its goal."""
    lost = real["recorder_missing"]["servicer_state"] + real["recorder_missing"]["telemetry_frames"]
    latency = real["state_to_command_ms"]
    return [
        (f"lab ({label}, real time): control deadline misses", f"{100 * real['deadline_miss_ratio']:.2f} % of "
         f"{real['periods']} periods ({real['final_state']})", "all periods", "< 0.1 %",
         real["deadline_miss_ratio"] < 0.001),
        (f"lab ({label}, real time): state → command latency, median / p99",
         f"{latency['median']:.1f} / {latency['p99']:.1f} ms", "10-ms period", "p99 ≤ 2 ms", latency["p99"] <= 2.0),
        (f"lab ({label}, real time): CPU", f"{real['cpu_cores']:.2f} cores", "one core", "≤ 1.2",
         real["cpu_cores"] <= 1.2),
        (f"lab ({label}, real time): messages lost by the recorder", f"{lost}", "all recorded", "0", lost == 0),
    ]  # fmt: skip


def lab(r: dict) -> list[Row]:
    rows: list[Row] = []
    for executor, result in r["executors"].items():
        lock = result["lockstep"]
        rows.append((f"lab ({executor} executor): capture mission in lockstep, simulated / wall",
                     f"{lock['real_time_factor']:.2f}× ({lock['cpu_cores']:.2f} cores)", "wall clock", "≥ 4×",
                     lock["real_time_factor"] >= 4))  # fmt: skip
        rows += realtime_rows(executor, result["realtime"])
    ratios = r["events_over_single"]
    rows.append(("lab: events executor / single-threaded — lockstep factor, lockstep CPU, real-time CPU, p99",
                 f"×{ratios['lockstep_real_time_factor']:.2f}, ×{ratios['lockstep_cpu_cores']:.2f}, "
                 f"×{ratios['realtime_cpu_cores']:.2f}, ×{ratios['realtime_latency_p99']:.2f}",
                 "single-threaded, same run", "—", None))  # fmt: skip
    fifo = r.get("fifo")  # (lab.json before the SCHED_FIFO run has none)
    if fifo is not None:
        rows += realtime_rows("dynamics and OBDH on SCHED_FIFO", fifo)
        ratios = r["fifo_over_normal"]
        misses = ratios["deadline_miss_ratio"]
        rows.append(("lab: SCHED_FIFO / normal scheduling — deadline misses, p99, CPU",
                     f"{'—' if misses is None else f'×{misses:.2f}'}, ×{ratios['latency_p99']:.2f}, "
                     f"×{ratios['cpu_cores']:.2f}", "normal scheduling, same run", "—", None))  # fmt: skip
    return rows


def soak(r: dict) -> list[Row]:
    goals, solve = r["goals"], r["solve_ms"]
    worst_memory = max(r["processes"].items(), key=lambda item: item[1]["rss_growth"])
    worst_files = max(r["processes"].items(), key=lambda item: item[1]["fds_growth"])
    return [
        ("soak: manoeuvres through the lab, lockstep", f"{r['manoeuvres_done']} of {r['manoeuvres_started']} done "
         f"in {r['simulated_minutes']:.1f} simulated min ({r['wall_minutes']:.1f} wall)", "—", "all done",
         r["manoeuvres_done"] >= r["manoeuvres_started"] - 1),  # the last may be cut by the end of the run
        ("soak: resident memory, last fifth / second fifth (worst process)",
         f"×{worst_memory[1]['rss_growth']:.3f} ({worst_memory[0]}: {worst_memory[1]['rss_mb_start']:.0f} → "
         f"{worst_memory[1]['rss_mb_end']:.0f} MiB)", "the run's second fifth", f"≤ ×{goals['rss_growth']:g}",
         worst_memory[1]["rss_growth"] <= goals["rss_growth"]),
        ("soak: open file descriptors, last fifth − second fifth (worst process)",
         f"{worst_files[1]['fds_growth']:+d} ({worst_files[0]})", "the run's second fifth",
         f"≤ +{goals['fds_growth']}", worst_files[1]["fds_growth"] <= goals["fds_growth"]),
        ("soak: NMPC step median, last fifth / second fifth", f"×{solve['growth']:.3f} ({solve['median_early']:.2f} → "
         f"{solve['median_late']:.2f} ms)", "the run's second fifth", f"≤ ×{goals['solve_growth']:g}",
         solve["growth"] <= goals["solve_growth"]),
    ]  # fmt: skip


def profile(r: dict) -> list[Row]:
    return [(f"profile (lockstep lab): {name}'s CPU per control period (docs/profile.md: where it goes)",
             f"{p['cpu_per_period_us']:.0f} µs ({100 * p['cpu_over_period']:.1f} %)", "10-ms period", "—", None)
            for name, p in r["budget"]["processes"].items()]  # fmt: skip


SECTIONS: dict[str, Callable[[dict], list[Row]]] = {
    "dynamics": dynamics, "runner": runner, "planning": planning, "nmpc": nmpc, "relay": relay,
    "dashboard": dashboard, "lab": lab, "profile": profile, "soak": soak,
}  # fmt: skip
FIGURES = {"soak": "soak.png"}  # a benchmark's figure, copied from bench/results/ into docs/figures/


def render(results: dict[str, dict[str, Any] | None]) -> str:
    lines = ["# Performance", "",
             f"Generated by `./racoon bench` (`bench/report.py`) on {datetime.now(UTC):%Y-%m-%d %H:%M} UTC, "
             f"{platform.machine()}, Python {platform.python_version()}; each benchmark's own date and machine are in "
             "`bench/results/NAME.json`. Every figure is against a baseline measured in the same run, or the fixed "
             "reference named.", "",
             "| benchmark | figure | measured | against | goal | |", "|---|---|---|---|---|---|"]  # fmt: skip
    for name, section in SECTIONS.items():
        result = results.get(name)
        if result is None:
            lines.append(f"| {name} | not run | — | — | — | |")
            continue
        when = str(result.get("date", "?"))[:16]
        cpus = (result.get("machine") or {}).get("cpus", "?") if isinstance(result.get("machine"), dict) else "?"
        for figure, measured, against, goal, met in section(result):
            mark = "" if met is None else ("met" if met else "**not met**")
            lines.append(f"| {name} ({when}, {cpus} cpus) | {figure} | {measured} | {against} | {goal} | {mark} |")
    lines += [
        "",
        "Goals not met are reported, not hidden: see the notes of issues 3, 5, 7, 9 and 10 for what was tried.",
        "",
    ]
    for name, figure in FIGURES.items():
        if results.get(name) is not None and (ROOT / "docs" / "figures" / figure).exists():
            lines += [f"![{name}](figures/{figure})", ""]
    return "\n".join(lines)


def main() -> int:
    results: dict[str, dict[str, Any] | None] = {}
    for name in SECTIONS:
        path = RESULTS / f"{name}.json"
        results[name] = json.loads(path.read_text()) if path.exists() else None
    for name, figure in FIGURES.items():
        if results.get(name) is not None and (RESULTS / figure).exists():
            shutil.copyfile(RESULTS / figure, ROOT / "docs" / "figures" / figure)
    REPORT.write_text(render(results))
    print(f"report: {REPORT.relative_to(ROOT)} ({sum(r is not None for r in results.values())} of "
          f"{len(SECTIONS)} benchmarks)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
