"""Benchmark of the in-process mission runner (racoon_bringup.runner), the unit of work of a campaign.

Prints and writes ``bench/results/runner.json``:

- two missions flown in process, one core each, 3 runs each (the best kept): the default capture (16 simulated
  seconds of arm work) and a synchronised one (the `near` campaign's sample 6 of seed 1: the servicer flown round
  into the tumble, ~110 simulated seconds — what most of a campaign's wall time goes to); simulated seconds per
  wall second — the baseline is real time, measured by the same clock (issue 18's goal: ≥ 10× per core);
- where the wall time goes: the OBDH's step (estimation, AMM, planner, NMPC) and the dynamics' period
  (1-kHz physics with contacts, collisions, sensors), as shares of the whole;
- what that means for a campaign: runs of each mission per core-hour.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from racoon_bringup import campaign
from racoon_bringup.runner import MissionRunner
from racoon_bringup.scenario import load

RESULTS = Path(__file__).resolve().parent / "results" / "runner.json"
GOAL = 10.0  # simulated seconds per wall second per core (issue 18)
SYNCHRONISED_SAMPLE = ("near", 1, 6)  # envelope, seed, index: a capture after a synchronisation with the tumble


def default_capture() -> MissionRunner:
    return MissionRunner(load("capture"), 0.0)


def synchronised_capture() -> MissionRunner:
    envelope, seed, index = SYNCHRONISED_SAMPLE
    scenario = load("capture")
    sample = campaign.samples(scenario, campaign.Envelope.of(scenario, envelope), index + 1, seed)[index]
    return MissionRunner(campaign.scenario_with(scenario.source, "capture", sample.overrides), sample.start_s)


MISSIONS = {"default capture": default_capture, "synchronised capture (near, seed 1, sample 6)": synchronised_capture}


def timed_run(make: Callable[[], MissionRunner]) -> dict[str, float]:
    runner = make()
    spent = {"obdh": 0.0, "dynamics": 0.0}
    control, advance = runner.loop.controller, runner.core.advance_period

    def timed_control(t, readings):  # noqa: ANN001, ANN202 - the loop's controller, wrapped
        started = time.perf_counter()
        command = control(t, readings)
        spent["obdh"] += time.perf_counter() - started
        return command

    def timed_advance():  # noqa: ANN202
        started = time.perf_counter()
        result = advance()
        spent["dynamics"] += time.perf_counter() - started
        return result

    runner.loop.controller = timed_control
    runner.core.advance_period = timed_advance  # type: ignore[method-assign]
    started = time.perf_counter()
    result = runner.run()
    wall = time.perf_counter() - started
    if not result.success:
        raise SystemExit(f"runner bench: the mission failed ({result.failure}); nothing to time")
    simulated = result.summary["simulated_s"]
    return {"simulated_s": simulated, "wall_s": wall, "real_time_factor": simulated / wall,
            "obdh_share": spent["obdh"] / wall, "dynamics_share": spent["dynamics"] / wall}  # fmt: skip


def main() -> int:
    missions = {}
    for name, make in MISSIONS.items():
        print(f"in-process mission runner: the {name}, 3 runs on one core ...", flush=True)
        runs = [timed_run(make) for _ in range(3)]
        best = max(runs, key=lambda r: r["real_time_factor"])
        missions[name] = {
            "runs": runs, "real_time_factor": best["real_time_factor"], "obdh_share": best["obdh_share"],
            "dynamics_share": best["dynamics_share"], "missions_per_core_hour": 3600.0 / best["wall_s"],
            "simulated_s": best["simulated_s"],
        }  # fmt: skip
        factor = best["real_time_factor"]
        print(f"  real-time factor {factor:.2f}× per core (best of 3; goal ≥ {GOAL:g}×: "
              f"{'PASS' if factor >= GOAL else 'FAIL'})")  # fmt: skip
        print(f"  wall time: OBDH step {100 * best['obdh_share']:.0f} %, dynamics {100 * best['dynamics_share']:.0f} %,"
              f" the rest {100 * (1 - best['obdh_share'] - best['dynamics_share']):.0f} %; "
              f"{missions[name]['missions_per_core_hour']:.0f} a core-hour")  # fmt: skip
    slowest = min(m["real_time_factor"] for m in missions.values())
    results = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "cpus": 2},
        "missions": missions,
        "real_time_factor": slowest,  # the slower mission's: a campaign is as fast as its slow runs
        "goal": GOAL,
        "meets_goal": slowest >= GOAL,
    }
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(f"  → {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
