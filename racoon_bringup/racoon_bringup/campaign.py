"""``./racoon campaign [SCENARIO] --envelope NAME --runs N --seed S [--workers W] [--ray ADDRESS] [--lab] --out DIR``.

A Monte Carlo campaign over one of a scenario's envelopes (its ``campaign:`` section): each run draws
its inputs from the envelope's distributions with its own seed (``numpy.random.SeedSequence(S)``'s
N children: run k is the same whatever N and W are), flies the scenario with them in process
(racoon_bringup.runner; ``--lab``: through the whole lab, each lab on its own pair of DDS domains), and is
judged by the scenario's own success checks. An envelope's inputs:

- ``tumble_rate_deg_s: [low, high]``: the target's rate, uniform, about an axis uniform on the sphere
  (body frame, as ``target.omega_deg_s``);
- ``attitude_within_deg: A``: the target's initial attitude, uniform on SO(3) within A degrees of the
  scenario's (180: anywhere);
- ``start_s: [low, high]``: when the operator sends the start telecommand, uniform;
- ``sensor_seed: per_run``: the sensors' noise seed drawn per run (else the scenario's);
- ``max_sim_s``: the runs' simulated-time limit (else the scenario's).
- ``safe_hold_watch_s``: a run that ends in safe hold goes on this long (simulated s), so that what the
  servicer evaded, or would have met, happens inside the run and its safety is measured.
- ``clear_start: true``: a draw that would start the servicer closer to the target than the look-out's
  collision clearance (the OBDH's ``evade_clearance_m``; most such draws start with a panel through the bus:
  no state at all), or from which the target's own course brings it that close to the servicer, held as it
  starts, within ``CLEAR_START_S``, is drawn again from the run's own generator; the run records how many
  times (``inputs.redrawn``) and its start's clearance (at t = 0). A servicer's hold point is outside the
  target and outside a sweep no evasion can leave: uniform on SO(3), 35 of 200 attitudes (seed 1) put a
  panel through or against the bus, and 9 more sweep the servicer within 5 s (2 of them, runs 62 and 77,
  came within 16–20 mm of it, in station keeping, 3–4 s after the start).

Writes ``DIR/runs.jsonl`` as the runs end (a line each, flushed: an interrupted campaign keeps what it
flew, and ``--resume`` flies only the rest), then ``DIR/campaign.json`` (every run, and the summary:
captured with its 95 % Wilson interval, declined, unsafe), ``DIR/campaign.md`` (the tables a GNC review
reads) and its figures. Runs on a local
process pool (``--workers``, default one per core), or ``--ray ADDRESS`` (``--ray local`` starts one
here) on a Ray cluster through ``ray.util.multiprocessing.Pool``: one code path, Ray only as the engine.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import re
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml
from scipy.spatial.transform import Rotation

from racoon_bringup import scenario as scenarios
from racoon_bringup.summary import NUMERICAL_TOLERANCE

EXIT_OK, EXIT_FAILED, EXIT_BAD_USAGE = 0, 1, 2
ENVELOPE_KEYS = (
    "description",
    "tumble_rate_deg_s",
    "attitude_within_deg",
    "start_s",
    "sensor_seed",
    "max_sim_s",
    "safe_hold_watch_s",
    "clear_start",
)
MAX_REDRAWS = 100  # a clear start drawn again at most this often (an envelope that never starts clear is refused)
# [s] A clear start keeps clear of the target's course this long: the look-out knows the tumble's rate only from
# ~1 s of fixes (its check at 0.02 s saw a still target, the one at 1.02 s the course: `any` run 77), and from rest
# the base's 0.02 m/s² opens ½ a t² = 16 cm in the 4 s left, where a panel's tip 2.5 m out at 3 °/s sweeps 52 cm.
CLEAR_START_S = 5.0
CLEAR_START_STEP_S = 0.1  # … the course checked at instants this far apart (a panel's tip at 3 °/s moves 13 mm)
D_UF_M = 0.02  # the planner's inner distance (thesis §4.3): closer than this to the target is unsafe
Z_95 = 1.959963984540054  # the standard normal's 97.5 % quantile
RUNS_LOG = "runs.jsonl"
RAISED = "the run raised"  # a run's reason when its worker raised: a resume flies it again


class CampaignError(ValueError):
    pass


@dataclass(frozen=True)
class Envelope:
    name: str
    description: str
    tumble_rate_deg_s: tuple[float, float] | None
    attitude_within_deg: float | None
    start_s: tuple[float, float]
    sensor_seed_per_run: bool
    max_sim_s: float | None
    safe_hold_watch_s: float | None = None
    clear_start: bool = False  # a draw starting within the look-out's clearance of the target, or its course: again

    @classmethod
    def of(cls, scenario: scenarios.Scenario, name: str) -> Envelope:
        if name not in scenario.campaign:
            known = ", ".join(sorted(scenario.campaign)) or "none"
            raise CampaignError(f"scenario {scenario.name} has no envelope {name!r} (its envelopes: {known})")
        spec = scenario.campaign[name]
        unknown = sorted(set(spec) - set(ENVELOPE_KEYS))
        if unknown:
            raise CampaignError(f"envelope {name}: unknown inputs {unknown} (known: {', '.join(ENVELOPE_KEYS)})")

        def interval(key: str, default: tuple[float, float] | None) -> tuple[float, float] | None:
            value = spec.get(key)
            if value is None:
                return default
            if not (isinstance(value, list) and len(value) == 2 and all(_number(v) for v in value)
                    and 0.0 <= value[0] <= value[1]):  # fmt: skip
                raise CampaignError(f"envelope {name}: {key} must be [low, high] with 0 ≤ low ≤ high, not {value!r}")
            return float(value[0]), float(value[1])

        attitude = spec.get("attitude_within_deg")
        if attitude is not None and not (_number(attitude) and 0.0 <= attitude <= 180.0):
            raise CampaignError(f"envelope {name}: attitude_within_deg must be within [0, 180], not {attitude!r}")
        seed = spec.get("sensor_seed")
        if seed not in (None, "per_run"):
            raise CampaignError(f"envelope {name}: sensor_seed is per_run or absent, not {seed!r}")
        limit = spec.get("max_sim_s")
        if limit is not None and not (_number(limit) and limit > 0):
            raise CampaignError(f"envelope {name}: max_sim_s must be a positive number, not {limit!r}")
        watch = spec.get("safe_hold_watch_s")
        if watch is not None and not (_number(watch) and watch >= 0):
            raise CampaignError(f"envelope {name}: safe_hold_watch_s must be a number ≥ 0, not {watch!r}")
        clear = spec.get("clear_start", False)
        if not isinstance(clear, bool):
            raise CampaignError(f"envelope {name}: clear_start is true or false, not {clear!r}")
        return cls(name, str(spec.get("description", "")), interval("tumble_rate_deg_s", None),
                   None if attitude is None else float(attitude), interval("start_s", (0.0, 0.0)) or (0.0, 0.0),
                   seed == "per_run", None if limit is None else float(limit),
                   None if watch is None else float(watch), clear)  # fmt: skip


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def rotation_within(rng: np.random.Generator, angle_deg: float) -> np.ndarray:
    """A rotation uniform on SO(3) (Haar measure) within ``angle_deg`` of the identity: its axis uniform on
    the sphere, its angle θ from the Haar density (1 − cos θ)/π restricted to [0, angle], by inverting the
    CDF (θ − sin θ)/π (bisection: monotonic, 60 halvings for 1e-18 rad)."""
    limit = math.radians(angle_deg)
    u = rng.uniform(0.0, limit - math.sin(limit))
    low, high = 0.0, limit
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if middle - math.sin(middle) < u else (low, middle)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return Rotation.from_rotvec(0.5 * (low + high) * axis).as_matrix()


@dataclass(frozen=True)
class Sample:
    """One run of a campaign: what it draws and how it is flown."""

    index: int
    seed: int
    inputs: dict[str, Any]
    overrides: tuple[str, ...]  # ``--set`` overrides of the scenario
    start_s: float


def draw(scenario: scenarios.Scenario, envelope: Envelope, index: int, seed: int) -> Sample:
    """Run ``index``'s inputs from its own generator (``seed``); with ``clear_start``, drawn again from it until
    the servicer starts clear of the target and of its course over ``CLEAR_START_S`` (``start_clearance``)."""
    from racoon_bringup.runner import RunnerConfig  # noqa: PLC0415 - the runner imports the whole stack

    rng = np.random.default_rng(seed)
    if not envelope.clear_start:
        return _drawn(scenario, envelope, index, seed, rng)
    required = RunnerConfig.from_scenario(scenario).onboard.evade_clearance_m
    for redrawn in range(MAX_REDRAWS + 1):
        sample = _drawn(scenario, envelope, index, seed, rng)
        clearance, least = start_clearance(scenario, sample.overrides, CLEAR_START_S)
        if least >= required:
            # (to the nm: a resume compares the inputs, coal's last bits may differ)
            sample.inputs.update(redrawn=redrawn, start_clearance_m=round(clearance, 9))
            return sample
    raise CampaignError(f"envelope {envelope.name}: run {index} started within {1000 * required:.0f} mm of the "
                        f"target's course over {CLEAR_START_S:g} s in {MAX_REDRAWS + 1} draws: the envelope has no "
                        f"clear start")  # fmt: skip


def start_clearance(scenario: scenarios.Scenario, overrides: Sequence[str], horizon_s: float = 0.0
                    ) -> tuple[float, float]:  # fmt: skip
    """How far the servicer starts from the target [m]: its bodies (bus, links, gripper) against the target's bus
    and panels, in the dynamics' initial state of the scenario with ``overrides`` (negative: overlapping); and the
    least of it over ``horizon_s`` of the target's own course (its torque-free rigid-body motion, at instants
    ``CLEAR_START_STEP_S`` apart), the servicer held as it starts."""
    from racoon_bringup.runner import RunnerConfig  # noqa: PLC0415
    from racoon_dynamics.core import DynamicsCore  # noqa: PLC0415

    config = RunnerConfig.from_scenario(scenario_with(scenario.source, scenario.name, overrides))
    core = DynamicsCore(config.dynamics)
    sim = core.simulator
    target, clearances = sim.target, []
    for step in range(round(horizon_s / CLEAR_START_STEP_S) + 1):
        if step:
            target = sim.target_body.step(target, CLEAR_START_STEP_S)
        pose = pin.SE3(target.rotation, target.position)
        clearances.append(core.collisions.check(sim.model, sim.data, sim.q, pose).target_distance)
    return clearances[0], min(clearances)


def _drawn(scenario: scenarios.Scenario, envelope: Envelope, index: int, seed: int, rng: np.random.Generator
           ) -> Sample:  # fmt: skip
    inputs: dict[str, Any] = {}
    overrides: list[str] = []
    if envelope.tumble_rate_deg_s is not None:
        rate = float(rng.uniform(*envelope.tumble_rate_deg_s))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        omega = rate * axis
        inputs.update(tumble_rate_deg_s=rate, tumble_axis=axis.tolist(), omega_deg_s=omega.tolist())
        overrides.append(f"target.omega_deg_s={json.dumps(omega.tolist())}")
    if envelope.attitude_within_deg is not None:
        default = scenarios_target_rpy(scenario)
        offset = rotation_within(rng, envelope.attitude_within_deg)
        rotation = offset @ pin.rpy.rpyToMatrix(*np.radians(default))
        rpy = np.degrees(pin.rpy.matrixToRpy(rotation))
        inputs.update(attitude_offset_deg=math.degrees(Rotation.from_matrix(offset).magnitude()),
                      orientation_rpy_deg=rpy.tolist())  # fmt: skip
        overrides.append(f"target.orientation_rpy_deg={json.dumps(rpy.tolist())}")
    start = float(rng.uniform(*envelope.start_s))
    inputs["start_s"] = start
    if envelope.sensor_seed_per_run:
        sensor_seed = int(rng.integers(0, 2**31 - 1))
        inputs["sensor_seed"] = sensor_seed
        overrides.append(f"dynamics.sensor_seed={sensor_seed}")
    if envelope.max_sim_s is not None:
        overrides.append(f"max_sim_s={envelope.max_sim_s:g}")
    if envelope.safe_hold_watch_s is not None:
        overrides.append(f"safe_hold_watch_s={envelope.safe_hold_watch_s:g}")
    return Sample(index, seed, inputs, tuple(overrides), start)


def scenarios_target_rpy(scenario: scenarios.Scenario) -> np.ndarray:
    """The scenario's initial target attitude (its own, else the dynamics' configuration file's)."""
    value = scenario.node_parameters("dynamics").get("target_orientation_rpy_deg")
    if value is None:
        value = scenarios.node_defaults("dynamics")["target_orientation_rpy_deg"]
    return np.asarray(value, dtype=float)


def samples(scenario: scenarios.Scenario, envelope: Envelope, runs: int, seed: int) -> list[Sample]:
    children = np.random.SeedSequence(seed).spawn(runs)
    return [draw(scenario, envelope, k, int(child.generate_state(1)[0])) for k, child in enumerate(children)]


# --- flying one sample ---------------------------------------------------------------------------------------------


def row(sample: Sample, summary: dict[str, Any], checks: list[dict[str, Any]], failure: str | None,
        wall_s: float) -> dict[str, Any]:  # fmt: skip
    """campaign.json's record of one run, from its summary (the runner's or the lab's summary.json)."""
    success = failure is None and all(check["ok"] for check in checks)
    phases = summary.get("phases") or []
    missed = [check["check"] for check in checks if not check["ok"]]
    if success:
        reason = "captured and stabilised"
    elif failure is not None:
        reason = failure
    else:
        reason = f"checks failed: {', '.join(missed)}"
    decline = summary.get("decline_reason")
    abort = next((p["reason"] for p in phases if p["name"] == "aborting"), None)  # what made the AMM abort
    return {
        "index": sample.index, "seed": sample.seed, "inputs": sample.inputs, "success": success,
        "final_state": summary.get("final_state"), "reason": reason,
        "last_transition": phases[-1]["reason"] if phases else None, "abort_reason": abort, "decline_reason": decline,
        "capture": summary.get("capture"), "min_distance_m": summary.get("min_distance_m"),
        "target_clearance_m": summary.get("target_clearance_m"),
        "unplanned_contacts": summary.get("unplanned_contacts"), "deepest_contact_m": summary.get("deepest_contact_m"),
        "max_torque_ratio": summary.get("max_torque_ratio"),
        "torque_saturated_periods": summary.get("torque_saturated_periods"), "simulated_s": summary.get("simulated_s"),
        "wall_s": wall_s, "unsafe": unsafe_reasons(summary),
        # The control steps' QP outcomes and their wall time (the machine's, with the campaign's other workers).
        "qp_outcomes": summary.get("qp_outcomes"), "nmpc_overruns": summary.get("nmpc_overruns"),
        "nmpc_step_p99_ms": (summary.get("nmpc_solve_ms") or {}).get("p99"),
    }  # fmt: skip


def unsafe_reasons(summary: dict[str, Any]) -> list[str]:
    """Why a run was unsafe (empty: it was not): a contact other than the grasp, the arm closer than d_uf to
    the target, a torque commanded above its limit (the simulator clips it: its saturation flags)."""
    reasons = []
    contacts = summary.get("unplanned_contacts") or 0
    if contacts > 0:
        reasons.append(f"{contacts} unplanned contact(s), {1000 * (summary.get('deepest_contact_m') or 0):.1f} mm deep")
    distance = summary.get("min_distance_m")
    if distance is not None and distance < D_UF_M - NUMERICAL_TOLERANCE:
        reasons.append(f"clearance {1000 * distance:.1f} mm < d_uf {1000 * D_UF_M:.0f} mm")
    saturated = summary.get("torque_saturated_periods") or 0  # the applied torque is clipped: ask the command
    if saturated > 0:
        reasons.append(f"a torque beyond its limit (clipped) in {saturated} period(s)")
    return reasons


def fly_in_process(task: tuple[dict[str, Any], str, Sample]) -> dict[str, Any]:
    """A pool's unit of work (module level: picklable): one sample through the in-process runner. The task
    carries the scenario's document, not its path, so a worker on another machine (Ray) needs no files."""
    from racoon_bringup.runner import MissionRunner  # noqa: PLC0415 - a worker process imports the stack itself

    document, origin, sample = task
    started = time.perf_counter()
    try:
        scenario = scenario_with(document, origin, sample.overrides)
        result = MissionRunner(scenario, sample.start_s).run()
    except Exception as error:  # one run's failure is that run's row, never the campaign's end
        summary = {"final_state": None, "phases": []}
        return row(sample, summary, [], f"{RAISED} {error!r}", time.perf_counter() - started)
    return row(sample, result.summary, result.checks, result.failure, time.perf_counter() - started)


def scenario_with(document: dict[str, Any], origin: str, overrides: Sequence[str]) -> scenarios.Scenario:
    """The scenario of ``document`` with ``--set`` overrides, as ``scenarios.load`` makes it from a file."""
    edited = copy.deepcopy(document)
    for override in overrides:
        scenarios.apply_override(edited, override)
    return scenarios.from_document(edited, origin)


def fly_in_the_lab(scenario_name: str, sample: Sample, out: Path) -> dict[str, Any]:
    """One sample through the whole lab (``racoon lab``) on its own pair of DDS domains; its summary.json."""
    from racoon_common.domains import lease_domain_pair  # noqa: PLC0415

    folder = out / "lab" / f"run_{sample.index:04d}"
    folder.mkdir(parents=True, exist_ok=True)
    scenario = scenarios.load(scenario_name, sample.overrides)
    document = dict(scenario.source)
    # The operator's start at the sampled time, as the runner sends it ("start" would send it at once).
    document["script"] = [dict(step, when=f"time:{sample.start_s:.6f}") if step["when"] == "start" else step
                          for step in document.get("script", [])]  # fmt: skip
    document.pop("campaign", None)
    document["dashboard"] = False
    # Wall seconds enough for the simulated ones at the lab's lockstep pace (~0.7× real time here), so that
    # the lab ends a run where the runner does (its max_sim_s), not at a wall timeout.
    document["timeout_s"] = max(float(document.get("timeout_s", 300.0)), 4.0 * scenario.max_sim_s + 120.0)
    scenario_file = folder / "scenario.yaml"
    scenario_file.write_text(yaml.safe_dump(document, sort_keys=False))
    started = time.perf_counter()
    with lease_domain_pair() as lease:
        env = {**os.environ, **lease.environment()}
        command = [sys.executable, "-c", "from racoon_bringup.lab import main; raise SystemExit(main())",
                   str(scenario_file), "--out", str(folder / "run"), "--quiet"]  # fmt: skip
        process = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    (folder / "lab.log").write_text(process.stdout + process.stderr)
    summary_file = folder / "run" / "summary.json"
    if not summary_file.is_file():
        summary = {"final_state": None, "phases": []}
        return row(sample, summary, [], f"the lab wrote no summary (exit {process.returncode}): see {folder}/lab.log",
                   time.perf_counter() - started)  # fmt: skip
    summary = json.loads(summary_file.read_text())
    failure = summary.get("failure")
    return row(sample, summary, summary.get("checks", []), failure, time.perf_counter() - started)


# --- the pool ------------------------------------------------------------------------------------------------------


def pool_results(tasks: Sequence[tuple[dict[str, Any], str, Sample]], workers: int, ray_address: str | None
                 ) -> Iterator[dict]:  # fmt: skip
    """The tasks' rows as they finish: a local process pool, or Ray's drop-in for it."""
    if ray_address is not None:
        from ray.util.multiprocessing import Pool as RayPool  # noqa: PLC0415 - only a Ray campaign needs Ray

        pool = RayPool(processes=workers, ray_address=None if ray_address == "local" else ray_address)
    else:
        # spawn: a fresh interpreter per worker, no forked BLAS or DDS threads.
        pool = multiprocessing.get_context("spawn").Pool(processes=workers)
    try:
        yield from pool.imap_unordered(fly_in_process, tasks)
    finally:
        pool.terminate()
        pool.join()
        if ray_address == "local":
            import ray  # noqa: PLC0415

            ray.shutdown()  # the cluster this campaign started, not one it joined


def wilson_interval(successes: int, trials: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a binomial proportion."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    z2 = Z_95**2
    centre = (p + z2 / (2 * trials)) / (1 + z2 / trials)
    half = Z_95 * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials**2)) / (1 + z2 / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def summarise_runs(rows: list[dict[str, Any]]) -> dict[str, Any]:
    captured = sum(1 for r in rows if r["success"])
    declined = sum(1 for r in rows if r["decline_reason"])
    unsafe = [r["index"] for r in rows if r["unsafe"]]
    low, high = wilson_interval(captured, len(rows))
    reasons = Counter(short_reason(r) for r in rows if not r["success"])
    distances = [r["min_distance_m"] for r in rows if r["min_distance_m"] is not None]
    to_target = [r["target_clearance_m"] for r in rows if r.get("target_clearance_m") is not None]
    return {
        "runs": len(rows), "captured": captured, "captured_fraction": captured / len(rows) if rows else None,
        "captured_ci95": [low, high], "declined": declined, "unsafe": len(unsafe), "unsafe_runs": unsafe,
        "not_captured_reasons": dict(reasons.most_common()),
        "min_clearance_m": min(distances) if distances else None,
        "min_target_clearance_m": min(to_target) if to_target else None,
        "simulated_s": float(sum(r["simulated_s"] or 0.0 for r in rows)),
        "run_wall_s": float(sum(r["wall_s"] for r in rows)),
        "qp_outcomes": dict(sum((Counter(r.get("qp_outcomes") or {}) for r in rows), Counter())),
        "nmpc_overruns": sum(r.get("nmpc_overruns") or 0 for r in rows),
        "runs_with_nmpc_overruns": sum(1 for r in rows if r.get("nmpc_overruns")),
    }  # fmt: skip


def short_reason(run: dict[str, Any]) -> str:
    """A reason with its numbers taken out, so that runs that failed alike count together."""
    text = run["decline_reason"] or run["abort_reason"] or run["reason"]
    # Standalone numbers become "N"; names with digits in them (link_7) stay.
    return re.sub(r"(?<![\w.])-?\d+(\.\d+)?(?![\w.])", "N", str(text))[:110] or "?"


# --- what it writes ------------------------------------------------------------------------------------------------


def log_header(scenario: scenarios.Scenario, envelope: Envelope, seed: int) -> dict[str, Any]:
    """``runs.jsonl``'s first line: which campaign its rows belong to (a resume keeps only the same one's)."""
    source = json.dumps(scenario.source, sort_keys=True, default=str).encode()
    return {"campaign": {"scenario": scenario.name, "envelope": envelope.name, "seed": seed,
                         "scenario_sha256": hashlib.sha256(source).hexdigest()}}  # fmt: skip


def resumed_rows(out: Path, drawn: Sequence[Sample], header: dict[str, Any]) -> list[dict[str, Any]]:
    """The rows ``DIR/runs.jsonl`` already holds of these samples (same index, seed and inputs), each once; a
    line that is not such a row (cut short by the interruption) is dropped, and so is a run that raised (it
    is flown again); a run drawn with other inputs is flown again, and the log is first moved to
    ``runs.jsonl.stale`` (its rows are never lost). CampaignError if the log is another campaign's
    (``log_header``)."""
    log = out / RUNS_LOG
    if not log.is_file():
        return []
    lines = log.read_text().splitlines()
    try:
        first = json.loads(lines[0]) if lines else None
    except json.JSONDecodeError:
        first = None
    if first != json.loads(json.dumps(header)):
        raise CampaignError(
            f"{log} is not this campaign's ({first.get('campaign') if isinstance(first, dict) else first!r}"
            f" ≠ {header['campaign']}): --resume keeps only the same scenario, envelope and seed's runs"
        )
    wanted = {s.index: json.loads(json.dumps({"seed": s.seed, "inputs": s.inputs})) for s in drawn}
    kept: dict[int, dict[str, Any]] = {}
    stale = 0
    for line in lines[1:]:
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue
        if not isinstance(r, dict) or str(r.get("reason")).startswith(RAISED):
            continue
        if wanted.get(r.get("index")) == {"seed": r.get("seed"), "inputs": r.get("inputs")}:
            kept[r["index"]] = r
        else:
            stale += 1
    if stale:  # not this campaign's draws any more (the code that draws them changed): never lost, set aside
        aside = log.with_name(RUNS_LOG + ".stale")
        log.replace(aside)
        print(f"campaign: {stale} logged run(s) were drawn with other inputs than this campaign draws now (the code "
              f"changed?): not kept, flown again; the old log is {aside}", file=sys.stderr)  # fmt: skip
    return list(kept.values())


def logged(out: Path, header: dict[str, Any], kept: list[dict[str, Any]], rows: Iterable[dict[str, Any]]
           ) -> Iterator[dict[str, Any]]:  # fmt: skip
    """``rows`` as they come, each appended to ``DIR/runs.jsonl`` at once (after ``header`` and ``kept``)."""
    with (out / RUNS_LOG).open("w") as log:
        for r in (header, *kept):
            log.write(json.dumps(r) + "\n")
        log.flush()
        for r in rows:
            log.write(json.dumps(r) + "\n")
            log.flush()
            yield r


def write_outputs(out: Path, header: dict[str, Any], rows: list[dict[str, Any]]) -> dict[str, Any]:
    summary = summarise_runs(rows)
    figures = plot(out, rows)
    document = {**header, "figures": figures, "summary": summary, "runs": sorted(rows, key=lambda r: r["index"])}
    (out / "campaign.json").write_text(json.dumps(document, indent=2) + "\n")
    (out / "campaign.md").write_text(markdown(document))
    return summary


def qp_line(summary: dict[str, Any]) -> str:
    """What the runs' control steps' QPs gave, and how many steps took longer than the period (wall time)."""
    outcomes = summary.get("qp_outcomes") or {}
    steps = (f"{outcomes.get('solved', 0)} solved, {outcomes.get('relaxed', 0)} with soft sets relaxed, "
             f"{outcomes.get('max_iterations', 0)} given up (a point meeting the hard rows), "
             f"{outcomes.get('failed', 0)} failed")  # fmt: skip
    overruns = summary.get("nmpc_overruns", 0), summary.get("runs_with_nmpc_overruns", 0)
    return f"{steps}; {overruns[0]} steps longer than the 10-ms period, in {overruns[1]} runs (wall time)"


def millimetres(metres: float | None) -> str:
    return "—" if metres is None else f"{1000 * metres:.1f} mm"


def markdown(document: dict[str, Any]) -> str:
    s = document["summary"]
    low, high = s["captured_ci95"]
    lines = [
        f"# Campaign: {document['scenario']} / {document['envelope']}",
        "",
        f"{document['description']}. {s['runs']} runs, seed {document['seed']}, {document['engine']}; "
        f"written by `{document['command']}` on {document['started']}.",
        "",
        "| runs | captured | 95 % interval (Wilson) | declined | unsafe | closest to the target | closest pair |",
        "|---:|---:|---|---:|---:|---:|---:|",
        f"| {s['runs']} | {s['captured']} ({100 * (s['captured_fraction'] or 0):.1f} %) | "
        f"[{100 * low:.1f} %, {100 * high:.1f} %] | {s['declined']} | {s['unsafe']} | "
        f"{millimetres(s.get('min_target_clearance_m'))} | {millimetres(s['min_clearance_m'])} |",
        "",
        "Captured: the scenario's success checks all held (final state, capture within its tolerances, "
        "stabilised, clearance ≥ d_uf, no contact but the grasp, torques within their limits). Unsafe: a contact "
        "other than the grasp, any monitored pair closer than d_uf = 20 mm, or a torque above its limit. Closest "
        "to the target: the servicer's bus, links and gripper against the target's bus and panels; closest pair: "
        "every monitored pair, the arm's own included (stowed, link 5 is 71 mm from the gripper).",
        "",
        f"The control steps' QPs: {qp_line(s)}.",
        "",
        "## Why runs were not captured",
        "",
        "| runs | reason |",
        "|---:|---|",
        *(f"| {count} | {reason} |" for reason, count in s["not_captured_reasons"].items()),
        "",
        "## Runs",
        "",
        "| run | rate [deg/s] | attitude offset [deg] | start [s] | outcome | final state | to the target [mm] "
        "| contacts | torque / limit | reason |",
        "|---:|---:|---:|---:|---|---|---:|---:|---:|---|",
    ]
    for r in document["runs"]:
        inputs = r["inputs"]
        clearance = "—" if r.get("target_clearance_m") is None else f"{1000 * r['target_clearance_m']:.1f}"
        outcome = "captured" if r["success"] else ("declined" if r["decline_reason"] else "not captured")
        if r["unsafe"]:
            outcome += " · **unsafe**"
        lines.append(
            f"| {r['index']} | {inputs.get('tumble_rate_deg_s', float('nan')):.2f} | "
            f"{inputs.get('attitude_offset_deg', float('nan')):.1f} | {inputs['start_s']:.1f} | {outcome} | "
            f"{r['final_state']} | {clearance} | {r['unplanned_contacts']} | {r['max_torque_ratio'] or 0:.3f} | "
            f"{short_reason(r) if not r['success'] else ''} |"
        )
    lines += ["", *(f"![{name}]({name})" for name in document["figures"]), ""]
    return "\n".join(lines)


def plot(out: Path, rows: list[dict[str, Any]]) -> list[str]:
    from racoon_common.reproduction import pyplot, save_figure  # noqa: PLC0415

    plt = pyplot()
    names = []
    rates = np.array([r["inputs"].get("tumble_rate_deg_s", np.nan) for r in rows])
    ok = np.array([r["success"] for r in rows])
    bad = np.array([bool(r["unsafe"]) for r in rows])
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    edges = np.linspace(0.0, max(3.0, float(np.nanmax(rates)) if rates.size else 3.0), 7)
    centres, fractions, counts = [], [], []
    for low, high in itertools.pairwise(edges):
        inside = (rates >= low) & (rates < high + (1e-9 if high == edges[-1] else 0.0))
        if inside.any():
            centres.append(0.5 * (low + high))
            fractions.append(float(ok[inside].mean()))
            counts.append(int(inside.sum()))
    axes[0].bar(centres, fractions, width=0.9 * (edges[1] - edges[0]), color="tab:green", alpha=0.7)
    for x, y, n in zip(centres, fractions, counts, strict=True):
        axes[0].text(x, y + 0.02, f"n={n}", ha="center", fontsize=8)
    axes[0].set(xlabel="tumble rate [deg/s]", ylabel="captured fraction", ylim=(0, 1.1),
                title="capture success against tumble rate")  # fmt: skip
    axis = np.array([r["inputs"].get("tumble_axis", [np.nan] * 3) for r in rows]).reshape(-1, 3)
    azimuth = np.degrees(np.arctan2(axis[:, 1], axis[:, 0]))
    elevation = np.degrees(np.arcsin(np.clip(axis[:, 2], -1, 1)))
    axes[1].scatter(azimuth[ok], elevation[ok], c="tab:green", label="captured", s=18)
    axes[1].scatter(azimuth[~ok & ~bad], elevation[~ok & ~bad], c="tab:orange", label="not captured", s=18)
    axes[1].scatter(azimuth[bad], elevation[bad], c="tab:red", marker="x", label="unsafe", s=30)
    axes[1].set(xlabel="axis azimuth [deg] (body frame)", ylabel="axis elevation [deg]", xlim=(-180, 180),
                ylim=(-90, 90), title="outcome against tumble axis")  # fmt: skip
    axes[1].legend(fontsize=8)
    names.append(save_figure(figure, out / "success_vs_tumble.png").name)
    distances = np.array([r["target_clearance_m"] for r in rows if r.get("target_clearance_m") is not None]) * 1000
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].hist(distances, bins=20 if distances.size and np.ptp(distances) > 1e-9 else 1, color="tab:blue", alpha=0.8)
    axes[0].axvline(1000 * D_UF_M, color="tab:red", linestyle="--", label="d_uf")
    axes[0].set(xlabel="closest servicer–target distance of the run [mm]", ylabel="runs", title="clearance")
    axes[0].legend(fontsize=8)
    reasons = summarise_runs(rows)["not_captured_reasons"]
    labels = reason_labels(list(reasons)) or ["(every run captured)"]
    axes[1].barh(range(len(labels)), list(reasons.values()) or [0], color="tab:orange")
    axes[1].set_yticks(range(len(labels)), labels, fontsize=7)
    axes[1].invert_yaxis()
    axes[1].set(xlabel="runs", title="why runs were not captured")
    names.append(save_figure(figure, out / "clearance_and_reasons.png").name)
    return names


# --- the command ---------------------------------------------------------------------------------------------------


def reason_labels(reasons: list[str], width: int = 55) -> list[str]:
    """Short labels for a figure: what sets each reason apart (most begin alike, "not capturable from here: no
    capture window …": a shared beginning over 20 characters is left out, marked …), ``width`` characters."""
    shared = 0
    while len(reasons) > 1 and shared < min(map(len, reasons)) and len({r[shared] for r in reasons}) == 1:
        shared += 1
    cut = shared if shared > 20 else 0
    return [("…" if cut else "") + reason[cut:][:width] for reason in reasons]


def progress_bar(total: int) -> Callable[[Iterable[dict]], Iterator[dict]]:
    from tqdm import tqdm  # noqa: PLC0415

    def wrap(rows: Iterable[dict]) -> Iterator[dict]:
        captured = 0
        with tqdm(total=total, unit="run", file=sys.stdout, dynamic_ncols=True, mininterval=1.0) as bar:
            for r in rows:
                captured += int(r["success"])
                bar.set_postfix_str(f"captured {captured}/{bar.n + 1}")
                bar.update(1)
                yield r

    return wrap


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="campaign", description=__doc__.splitlines()[0].strip("`"))
    p.add_argument("scenario", nargs="?", default="capture")
    p.add_argument("--envelope", required=True, help="one of the scenario's campaign envelopes")
    p.add_argument("--runs", type=int, required=True)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="parallel runs (default: one per core)")
    p.add_argument("--ray", metavar="ADDRESS", help="run on a Ray cluster (ADDRESS, or 'local' to start one here)")
    p.add_argument("--lab", action="store_true", help="fly each run through the whole lab (DDS), one at a time")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--resume", action="store_true", help=f"keep the runs DIR/{RUNS_LOG} holds; fly the rest")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        if args.runs < 1 or args.workers < 1:
            raise CampaignError("--runs and --workers must be ≥ 1")
        if args.lab and args.ray:
            raise CampaignError("--lab runs the labs here, one at a time: not with --ray")
        scenario = scenarios.load(args.scenario)
        envelope = Envelope.of(scenario, args.envelope)
    except (CampaignError, scenarios.ScenarioError) as error:
        print(f"campaign: {error}", file=sys.stderr)
        return EXIT_BAD_USAGE
    args.out.mkdir(parents=True, exist_ok=True)
    log_line = log_header(scenario, envelope, args.seed)
    try:
        drawn = samples(scenario, envelope, args.runs, args.seed)  # (an envelope without a clear start: refused)
        kept = resumed_rows(args.out, drawn, log_line) if args.resume else []
    except CampaignError as error:
        print(f"campaign: {error}", file=sys.stderr)
        return EXIT_BAD_USAGE
    done = {r["index"] for r in kept}
    engine = (
        "the lab (DDS), one run at a time"
        if args.lab
        else (f"Ray ({args.ray}), {args.workers} workers" if args.ray else f"a local process pool of {args.workers}")
    )
    header = {
        "scenario": scenario.name, "envelope": envelope.name, "description": envelope.description or envelope.name,
        "seed": args.seed, "runs_requested": args.runs, "engine": engine,
        "command": "./racoon campaign " + " ".join(sys.argv[1:] if argv is None else list(argv)),
        "started": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }  # fmt: skip
    kept_note = f" ({len(kept)} kept from {RUNS_LOG})" if kept else ""
    print(f"campaign {scenario.name}/{envelope.name}: {args.runs} runs on {engine}{kept_note} → {args.out}",
          flush=True)  # fmt: skip
    started = time.perf_counter()
    bar = progress_bar(args.runs - len(kept))
    to_fly = [sample for sample in drawn if sample.index not in done]
    if args.lab:
        flown = bar(fly_in_the_lab(args.scenario, sample, args.out) for sample in to_fly)
    else:
        document = scenario.source  # the file as read, the runs' overrides applied in each worker
        flown = bar(pool_results([(document, args.scenario, sample) for sample in to_fly], args.workers, args.ray))
    rows = kept + list(logged(args.out, log_line, kept, flown))
    header["wall_s"] = time.perf_counter() - started
    header["runs_kept"] = len(kept)
    summary = write_outputs(args.out, header, rows)
    low, high = summary["captured_ci95"]
    print(f"\nRACOON campaign — {scenario.name}/{envelope.name}: {summary['runs']} runs in {header['wall_s']:.0f} s")
    print(f"  captured   {summary['captured']} ({100 * (summary['captured_fraction'] or 0):.1f} %, "
          f"95 % interval [{100 * low:.1f}, {100 * high:.1f}] %)")  # fmt: skip
    print(f"  declined   {summary['declined']}")
    print(f"  unsafe     {summary['unsafe']}" + (f" (runs {summary['unsafe_runs'][:10]})" if summary["unsafe"] else ""))
    print(f"  QP         {qp_line(summary)}")
    for reason, count in list(summary["not_captured_reasons"].items())[:6]:
        print(f"  {count:4d} × {reason}")
    print(f"  → {args.out / 'campaign.md'}")
    return EXIT_OK


if __name__ == "__main__":
    raise SystemExit(main())
