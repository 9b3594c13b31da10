"""The thesis's claims against our reproductions: the table in racoon_obdh/README.md, from their metrics.json.

    python3 tools/claims_table.py            # run every reproduction into runs/claims/NAME, then the table
    python3 tools/claims_table.py --no-run   # only read runs/claims/NAME/metrics.json again

Each reproduction is run as ``./racoon repro NAME --out DIR/NAME`` (with the arguments in
``REPRODUCTIONS``), one at a time. Each claim names the thesis's place and words, the criterion it is
judged by, and turns the metrics into the figures shown and the verdict; the table between
``<!-- claims:begin -->`` and ``<!-- claims:end -->`` in the README is rewritten with them, nothing
else. Nothing is measured here, and nothing is typed in: a metric a claim needs that is missing from
its reproduction's metrics.json, or that is not a number, is an error (``MissingMetricError``). The
criteria are the thesis's bounds (its parameters σ_uf, d_sr, ... are the runs' own where metrics.json
records them); where the thesis gives a word ("about 4 times", "almost the same"), the criterion says
how it is read.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "racoon_obdh" / "README.md"
OUTPUTS = ROOT / "runs" / "claims"
BEGIN, END = "<!-- claims:begin -->", "<!-- claims:end -->"

# Every reproduction `./racoon repro` lists, with the arguments the table's run gives it.
REPRODUCTIONS: dict[str, tuple[str, ...]] = {
    "crba-cost": (),
    "str-dls-single": (),
    "str-dls-two-tasks": (),
    "str-dls-high-gain": (),
    "collision-10r": ("--layouts", "40"),
    "unfold-rmac-nmpc": (),
    "ring-obstacles": (),
    "line-singularity": (),
}

# repro_str_dls's HELD_AT_SIGMA_UF and SETTLED_ERROR, copied: this tool runs on the system python3, without the
# lab's packages (tools/tests/test_claims_table.py checks that the copies are the same).
HELD_AT_SIGMA_UF = (0.015, 0.03)  # "about σ_uf = 0.02" (§4.2.4): the band the STR/DLS tests use
BAND = f"[{HELD_AT_SIGMA_UF[0]:g}, {HELD_AT_SIGMA_UF[1]:g}]"
SETTLED = 0.001  # [m] an overshoot below it is none


class MissingMetricError(KeyError):
    """A claim needs a metric its reproduction's metrics.json does not hold (or holds as a non-number)."""


class Metrics:
    """Every reproduction's metrics.json; ``m(NAME, key, ...)`` is one number, or an error."""

    def __init__(self, by_reproduction: Mapping[str, Mapping[str, Any]]) -> None:
        self._data = by_reproduction

    def _lookup(self, reproduction: str, path: Sequence[str]) -> Any:
        if reproduction not in self._data:
            raise MissingMetricError(f"no metrics.json from `./racoon repro {reproduction}`")
        value: Any = self._data[reproduction]
        for depth, key in enumerate(path):
            if not isinstance(value, Mapping) or key not in value:
                raise MissingMetricError(f"{reproduction}'s metrics.json has no {'.'.join(path[: depth + 1])}")
            value = value[key]
        return value

    def __call__(self, reproduction: str, *path: str) -> float:
        value = self._lookup(reproduction, path)
        if not is_number(value):
            raise MissingMetricError(f"{reproduction}'s metrics.json: {'.'.join(path)} is {value!r}, not a number")
        return value

    def numbers(self, reproduction: str, *path: str) -> list[float]:
        values = self._lookup(reproduction, path)
        if not isinstance(values, list) or not all(is_number(value) for value in values):
            raise MissingMetricError(f"{reproduction}'s metrics.json: {'.'.join(path)} is not a list of numbers")
        return values

    def flag(self, reproduction: str, *path: str) -> bool:
        """A yes/no metric (JSON true/false)."""
        value = self._lookup(reproduction, path)
        if not isinstance(value, bool):
            raise MissingMetricError(f"{reproduction}'s metrics.json: {'.'.join(path)} is {value!r}, not true/false")
        return value


def is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and not math.isnan(value)


@dataclass(frozen=True)
class Verdict:
    measured: str  # our figures, formatted from the metrics
    holds: bool
    because: str = ""  # when it does not hold: which measured figure breaks the criterion


@dataclass(frozen=True)
class Claim:
    reproduction: str  # the `./racoon repro` name (a judge may read others' metrics too)
    where: str  # thesis section and figure
    claim: str  # the thesis's claim, in its words or close to them
    criterion: str  # how it is judged
    judge: Callable[[Metrics], Verdict]


def mm(metres: float) -> str:
    return f"{metres * 1000:.1f} mm"


# --- §3.5: CRBA and ABA ---------------------------------------------------------------------------------


def crba_matches(m: Metrics) -> Verdict:
    crba, ltl, ltdl = (
        m("crba-cost", key) for key in ("modified_crba_max_abs_error", "ltl_max_abs_error", "ltdl_max_abs_error")
    )
    pattern = m.flag("crba-cost", "sparsity_pattern_matches_imm")
    holds = max(crba, ltl, ltdl) <= 1e-9 and pattern
    return Verdict(
        f"max error CRBA {crba:.1e}, LTL {ltl:.1e}, LTDL {ltdl:.1e}; pattern = IMM's: {'yes' if pattern else 'no'}",
        holds,
        "an error above 1e-9" if pattern else "the JSIM's zero pattern differs from the IMM's",
    )


def crba_twice(m: Metrics) -> Verdict:
    claim = "crba_twice_as_fast_on_branched_from_n"
    ours, thesis = m("crba-cost", "claims", claim, "ours"), m("crba-cost", "claims", claim, "thesis")
    ratios = dict(
        zip(
            m.numbers("crba-cost", "claims", claim, "n_dof"),
            m.numbers("crba-cost", "claims", claim, "ratio_unbranched_over_branched_at_each_n"),
            strict=True,
        )
    )
    shown = ", ".join(f"{ratios[n]:.2f} at n = {n}" for n in sorted(ratios) if abs(n - ours) <= 4)
    return Verdict(
        f"from n = {ours:g} (un-branched / branched: {shown})", ours == thesis, f"from n = {ours:g}, not {thesis:g}"
    )


def fd_over_aba(m: Metrics) -> Verdict:
    path = ("claims", "fd_crba_vs_aba_branched_at_n30")
    ours = {k: m("crba-cost", *path, "ours", k) for k in ("ad_eq_mp", "ad_zero")}
    thesis = {k: m("crba-cost", *path, "thesis", k) for k in ("ad_eq_mp", "ad_zero")}
    one = {k: m("crba-cost", *path, "ours_base_as_one_node", k) for k in ("ad_eq_mp", "ad_zero")}
    off = {k: ours[k] - thesis[k] for k in ours}
    holds = all(ours[k] > 1.0 and abs(off[k]) <= 0.05 for k in ours)
    return Verdict(
        f"{ours['ad_eq_mp']:.3f} / {ours['ad_zero']:.3f} ({off['ad_eq_mp']:+.3f} / {off['ad_zero']:+.3f}); "
        f"the base as one JSIM node: {one['ad_eq_mp']:.3f} / {one['ad_zero']:.3f}",
        holds,
        "ABA is not the faster, or a ratio is more than 0.05 from the thesis's",
    )


# --- §4.2.4: STR and DLS on the 3R arm ------------------------------------------------------------------


def held(value: float) -> bool:
    return HELD_AT_SIGMA_UF[0] <= value <= HELD_AT_SIGMA_UF[1]


def single_sigma(m: Metrics) -> Verdict:
    s, d = m("str-dls-single", "str", "min_sigma"), m("str-dls-single", "dls", "min_sigma")
    holds = held(s) and d < HELD_AT_SIGMA_UF[0]
    return Verdict(
        f"STR {s:.4f}, DLS {d:.4f}",
        holds,
        f"STR {s:.4f} outside the band" if not held(s) else f"DLS holds it too ({d:.4f})",
    )


def single_speed(m: Metrics) -> Verdict:
    r = m("str-dls-single", "dls_over_str_peak_joint_speed_near_singularity")
    s = m("str-dls-single", "str", "peak_joint_speed_near_singularity")
    d = m("str-dls-single", "dls", "peak_joint_speed_near_singularity")
    return Verdict(f"{r:.2f}× ({d:.2f} vs {s:.2f} rad/s)", 2.0 <= r <= 8.0, f"{r:.2f}× is not within 2–8×")


def single_errors(m: Metrics) -> Verdict:
    s, d = m("str-dls-single", "str", "max_task_error"), m("str-dls-single", "dls", "max_task_error")
    rs, rd = m("str-dls-single", "str", "rms_task_error_m"), m("str-dls-single", "dls", "rms_task_error_m")
    gap = abs(s - d) / max(s, d)
    return Verdict(
        f"max STR {mm(s)}, DLS {mm(d)} (RMS {mm(rs)}, {mm(rd)})",
        gap <= 0.1,
        f"the largest errors differ by {100 * gap:.0f} %",
    )


def overshoot_text(case: str, m: Metrics) -> tuple[float, float, str]:
    s, d = m(case, "str", "overshoot"), m(case, "dls", "overshoot")
    return s, d, f"DLS +{mm(d)}, STR +{mm(s)}"


def single_overshoot(m: Metrics) -> Verdict:
    s, d, text = overshoot_text("str-dls-single", m)
    return Verdict(text, d >= SETTLED and s < d, "DLS does not overshoot by 1 mm more than STR")


def smoother(case: str) -> Callable[[Metrics], Verdict]:
    def judge(m: Metrics) -> Verdict:
        s, d = m(case, "str", "joint_speed_oscillation"), m(case, "dls", "joint_speed_oscillation")
        return Verdict(f"STR {s:.0f}, DLS {d:.0f} rad/s", s < d, f"STR's total variation is {s / d:.1f}× DLS's")

    return judge


def two_error(m: Metrics) -> Verdict:
    case = "str-dls-two-tasks"
    rs, rd = m(case, "str", "rms_task_error_m"), m(case, "dls", "rms_task_error_m")
    s, d = m(case, "str", "max_task_error"), m(case, "dls", "max_task_error")
    return Verdict(
        f"RMS STR {mm(rs)}, DLS {mm(rd)} (max {mm(s)}, {mm(d)})",
        rs < rd,
        f"STR's RMS error is {100 * (rs / rd - 1):+.0f} % against DLS's",
    )


def sigma_held(case: str, tasks: Sequence[str]) -> Callable[[Metrics], Verdict]:
    keys = {"J1": "min_sigma", "J̄2": "min_sigma_task2"}

    def judge(m: Metrics) -> Verdict:
        values = {task: m(case, "str", keys[task]) for task in tasks}
        outside = [f"σ_min({task}) {value:.4f}" for task, value in values.items() if not held(value)]
        shown = ", ".join(f"σ_min({task}) {value:.4f}" for task, value in values.items())
        dls = m(case, "dls", "min_sigma")
        return Verdict(f"STR {shown} (DLS σ_min(J1) {dls:.4f})", not outside, f"{', '.join(outside)} outside the band")

    return judge


def two_singularities(m: Metrics) -> Verdict:
    case = "str-dls-two-tasks"
    time = {method: m(case, method, "coincident_singular_time_s") for method in ("str", "dls")}
    s2, d2 = m(case, "str", "min_sigma_task2"), m(case, "dls", "min_sigma_task2")
    holds = min(time.values()) > 0 and held(s2) and d2 < HELD_AT_SIGMA_UF[0]
    return Verdict(
        f"both inside σ_if for {time['str']:.2f} s (STR), {time['dls']:.2f} s (DLS); σ_min(J̄2) STR "
        f"{s2:.4f}, DLS {d2:.1e}",
        holds,
        "no coincident stretch, or STR does not hold σ_min(J̄2)",
    )


def high_gain_convergence(m: Metrics) -> Verdict:
    low, high = "str-dls-two-tasks", "str-dls-high-gain"
    t1, t4 = m(low, "str", "settling_time_s"), m(high, "str", "settling_time_s")
    e1, e4 = m(low, "str", "rms_task_error_m"), m(high, "str", "rms_task_error_m")
    return Verdict(
        f"STR settles in {t4:.2f} s vs {t1:.2f} s, RMS error {mm(e4)} vs {mm(e1)}",
        t4 < t1 and e4 < e1,
        "STR does not settle faster with the larger gain" if t4 >= t1 else "STR's RMS error is not smaller",
    )


def high_gain_oscillation(m: Metrics) -> Verdict:
    case = "str-dls-high-gain"
    rate = {k: m(case, k, "joint_rate_variation_coincident_rad_s") for k in ("str", "dls")}
    sigma = {k: m(case, k, "sigma_task2_variation_coincident") for k in ("str", "dls")}
    holds = rate["dls"] > rate["str"] and sigma["dls"] > sigma["str"]
    return Verdict(
        f"joint rates DLS {rate['dls']:.1f}, STR {rate['str']:.0f} rad/s; σ_min(J̄2) DLS {sigma['dls']:.3f}, "
        f"STR {sigma['str']:.3f}",
        holds,
        f"DLS's variations there are {rate['dls'] / rate['str']:.3f}× "
        f"(joint rates) and {sigma['dls'] / sigma['str']:.2f}× (σ_min(J̄2)) STR's",
    )


def high_gain_sensitivity(m: Metrics) -> Verdict:
    s4, d4, _ = overshoot_text("str-dls-high-gain", m)
    s1, d1, _ = overshoot_text("str-dls-two-tasks", m)
    holds = d4 > d1 and d4 >= SETTLED and max(s1, s4) < SETTLED
    return Verdict(
        f"DLS overshoot +{mm(d4)} (K1 = 1.5: +{mm(d1)}), STR +{mm(s4)} (+{mm(s1)})",
        holds,
        "DLS's overshoot does not grow with the gain, or STR overshoots",
    )


# --- §4.3.3: the 10R corridor ---------------------------------------------------------------------------


def corridor_collides(m: Metrics) -> Verdict:
    d = m("collision-10r", "none", "min_distance")
    return Verdict(f"min distance {mm(d)}", d < 0.0, f"it stays {mm(d)} clear")


def corridor_clear(m: Metrics) -> Verdict:
    d_sr, d_uf = m("collision-10r", "d_sr"), m("collision-10r", "d_uf")
    one, two = (m("collision-10r", mode, "min_distance") for mode in ("one_point", "two_points"))
    deepest = min(one, two)
    return Verdict(
        f"one point {mm(one)}, two {mm(two)} (d_sr {mm(d_sr)}, d_uf {mm(d_uf)})",
        deepest >= d_sr,
        f"{mm(d_sr - deepest)} inside d_sr, {mm(deepest - d_uf)} outside d_uf",
    )


def corridor_null_space(m: Metrics) -> Verdict:
    gap = max(m("collision-10r", mode, "task_error_difference_from_none_m") for mode in ("one_point", "two_points"))
    return Verdict(f"differs by ≤ {gap * 1e6:.1f} µm", gap <= 1e-4, f"differs by {mm(gap)}")


def corridor_smoother(m: Metrics) -> Verdict:
    r = m("collision-10r", "two_over_one_max_joint_velocity_step")
    one, two = (m("collision-10r", mode, "max_joint_velocity_step") for mode in ("one_point", "two_points"))
    return Verdict(f"{r:.2f} ({two:.3f} vs {one:.3f} rad/s)", r <= 0.5, f"the ratio is {r:.2f}")


def corridor_survey(m: Metrics) -> Verdict:
    count = m("collision-10r", "survey", "layouts")
    parts, holds = [], True
    for policy, label in (("every_link", "every link inside d_if"), ("closest_link", "closest link per obstacle")):
        median = m("collision-10r", "survey", policy, "median_two_over_one_max_joint_velocity_step")
        half = m("collision-10r", "survey", policy, "layouts_two_over_one_at_most_half")
        below = m("collision-10r", "survey", policy, "runs_below_d_uf")
        parts.append(f"{label}: median {median:.2f}, ≤ ½ in {half:g}, runs below d_uf {below:g}")
        holds &= median <= 0.5
    return Verdict(f"{count:g} layouts; " + "; ".join(parts), holds, "the median ratio is above ½")


# --- §5.5.2–5.5.3: the NMPC on the servicer -------------------------------------------------------------


def unfold_nmpc(form: str) -> Callable[[Metrics], Verdict]:
    def judge(m: Metrics) -> Verdict:
        ratio = m("unfold-rmac-nmpc", form, "max_torque_ratio")
        violations = m("unfold-rmac-nmpc", form, "torque_limit_violations")
        error = math.degrees(m("unfold-rmac-nmpc", form, "final_joint_error"))
        holds = ratio <= 1.0 and violations == 0 and error < 0.1
        return Verdict(
            f"largest |τ|/τ_max {ratio:.3f}, {violations:g} violations, residual {error:.3f}°",
            holds,
            "a torque above its limit" if ratio > 1.0 or violations else "the unfolding is not completed",
        )

    return judge


def unfold_rmac_limits(m: Metrics) -> Verdict:
    gjm, joint = (m("unfold-rmac-nmpc", name, "max_torque_ratio") for name in ("rmac", "rmac_joint"))
    return Verdict(
        f"largest |τ|/τ_max GJM RMAC {gjm:.3f}, joint RMAC {joint:.3f}",
        gjm > 1.0,
        "both RMACs stay within the limits" if joint <= 1.0 else "the GJM RMAC stays within the limits",
    )


def unfold_residual(m: Metrics) -> Verdict:
    error = {n: math.degrees(m("unfold-rmac-nmpc", n, "final_joint_error")) for n in ("rmac", "rmac_joint", "nmpc")}
    speed = {n: m("unfold-rmac-nmpc", n, "final_joint_speed") for n in ("rmac", "rmac_joint", "nmpc")}
    holds = error["rmac"] > error["nmpc"] and speed["rmac"] > speed["nmpc"]
    shown = "; ".join(
        f"{label} {error[n]:.3g}°, {speed[n]:.2g} rad/s"
        for n, label in (("rmac", "GJM RMAC"), ("nmpc", "NMPC"), ("rmac_joint", "joint RMAC"))
    )
    return Verdict(shown, holds, "the GJM RMAC's residual error or speed is not the larger")


def ring_clear(m: Metrics) -> Verdict:
    d, free, d_uf = (m("ring-obstacles", k) for k in ("min_distance", "unconstrained_min_distance", "d_uf"))
    active = m("ring-obstacles", "anti_collision_activations")
    rmse, free_rmse = m("ring-obstacles", "tracking_rmse"), m("ring-obstacles", "unconstrained_tracking_rmse")
    return Verdict(
        f"{mm(d)} with the dampers, {mm(free)} without (d_uf {mm(d_uf)}); {active:g} periods active; "
        f"tracking RMSE {mm(rmse)} ({mm(free_rmse)} without)",
        d >= d_uf and free < d_uf,
        f"{mm(d)} is inside d_uf" if d < d_uf else "the run without dampers never comes inside d_uf",
    )


def line_held(m: Metrics) -> Verdict:
    s, free, s_uf = (m("line-singularity", k) for k in ("min_sigma", "unconstrained_min_sigma", "sigma_uf"))
    active = m("line-singularity", "anti_singularity_activations")
    rmse = m("line-singularity", "tracking_rmse")
    held_at = s >= s_uf - 1e-6 and free < s_uf
    return Verdict(
        f"{s:.5f} with the dampers, {free:.1e} without (σ_uf {s_uf:g}); {active:g} periods active; tracking RMSE "
        f"{mm(rmse)}",
        held_at,
        f"{s:.6f} is below σ_uf" if s < s_uf - 1e-6 else "the run without dampers stays above σ_uf",
    )


CLAIMS: tuple[Claim, ...] = (
    Claim("crba-cost", "§3.3–3.4, Table 3.1/3.3", "the modified CRBA gives the JSIM, whose zero pattern is the IMM's; "
          "the sparse LTL/LTDL factorisations reproduce it", "error vs `pinocchio.crba` ≤ 1e-9 on 20 random "
          "configurations of each system; patterns equal", crba_matches),
    Claim("crba-cost", "§3.5, Fig. 3.7", "CRBA runs more than twice as quickly on the branched system from n ≥ 22",
          "the first n where un-branched / branched > 2 is 22", crba_twice),
    Claim("crba-cost", "§3.5, Fig. 3.7", "CRBA-based FD only ~14 % (ad = mp) / ~17 % (ad = 0) slower than ABA on "
          "the branched system, n = 30", "FD / ABA > 1 and within ±0.05 of 1.14 / 1.17", fd_over_aba),
    Claim("str-dls-single", "§4.2.4, Fig. 4.7/4.8", "STR keeps σ_min at about σ_uf = 0.02; DLS does not",
          f"STR's min σ in {BAND}, DLS's below", single_sigma),
    Claim("str-dls-single", "§4.2.4, Fig. 4.7/4.8", "DLS joint speeds about 4 times STR's near the singularity",
          "DLS / STR peak joint speed while σ ≤ σ_if within 2–8×", single_speed),
    Claim("str-dls-single", "§4.2.4, Fig. 4.7/4.8", "task-space errors almost the same for both methods",
          "largest errors within 10 %", single_errors),
    Claim("str-dls-single", "§4.2.4, Fig. 4.7/4.8", "DLS overshoots after leaving the singular region",
          "DLS's overshoot in the 1 s after the reference is reachable again ≥ 1 mm, STR's smaller", single_overshoot),
    Claim("str-dls-two-tasks", "§4.2.4, Fig. 4.9/4.10", "STR generates smoother joint velocity than DLS",
          "total variation of the joint rates while σ ≤ σ_if: STR's < DLS's", smoother("str-dls-two-tasks")),
    Claim("str-dls-two-tasks", "§4.2.4, Fig. 4.9/4.10", "primary task-space error smaller for STR",
          "STR's RMS primary error < DLS's", two_error),
    Claim("str-dls-two-tasks", "§4.2.4, Fig. 4.9/4.10", "σ_min(J1) maintained about 0.02 (STR)",
          f"STR's min σ_min(J1) in {BAND}", sigma_held("str-dls-two-tasks", ("J1",))),
    Claim("str-dls-two-tasks", "§4.2.4, Fig. 4.9/4.10", "kinematic and algorithmic singularities both emerge; STR "
          "drives J̄2 out of the singular region", "σ_min(J1) and σ_min(J̄2) ≤ σ_if together in both runs; STR's "
          f"min σ_min(J̄2) in {BAND}, DLS's below", two_singularities),
    Claim("str-dls-high-gain", "§4.2.4, Fig. 4.11 vs 4.9", "a larger gain (K1 = diag(4, 4)) speeds the error "
          "convergence up and decreases the task-space error", "STR: time to settle below 1 mm after the reference "
          "is reachable again, and RMS error, both below K1 = 1.5's", high_gain_convergence),
    Claim("str-dls-high-gain", "§4.2.4, Fig. 4.11/4.12", "STR still generates smoother joint velocity",
          "total variation of the joint rates while σ ≤ σ_if: STR's < DLS's", smoother("str-dls-high-gain")),
    Claim("str-dls-high-gain", "§4.2.4, Fig. 4.11", "STR maintains the minimum singular values of the primary and "
          "secondary tasks", f"STR's min σ_min(J1) and σ_min(J̄2) in {BAND}",
          sigma_held("str-dls-high-gain", ("J1", "J̄2"))),
    Claim("str-dls-high-gain", "§4.2.4, Fig. 4.12", "DLS oscillates where the kinematic and algorithmic singularities "
          "coincide; σ_min(J̄2) varies drastically", "while both σ ≤ σ_if: total variation of DLS's joint rates and "
          "of its σ_min(J̄2) above STR's", high_gain_oscillation),
    Claim("str-dls-high-gain", "§4.2.4, Fig. 4.12", "DLS's primary error increases; DLS is the more sensitive to "
          "the gains", "DLS's overshoot ≥ 1 mm and larger than with K1 = 1.5; STR's < 1 mm with both",
          high_gain_sensitivity),
    Claim("collision-10r", "§4.3.3, Fig. 4.18", "without avoidance some links collide", "min distance < 0",
          corridor_collides),
    Claim("collision-10r", "§4.3.3, Fig. 4.19/4.20", "with one or two control points the distance stays outside "
          "the security zone d_sr", "min distance ≥ d_sr in both runs", corridor_clear),
    Claim("collision-10r", "§4.3.3, Fig. 4.18–4.20", "the primary task's error is the same with and without "
          "avoidance (it acts in the null space)", "end-effector errors within 0.1 mm of the run without",
          corridor_null_space),
    Claim("collision-10r", "§4.3.3, Fig. 4.19/4.20", "two control points give smoother joint velocities, without "
          "the one-point method's sharp changes", "largest joint-rate step, two points / one point ≤ ½",
          corridor_smoother),
    Claim("collision-10r", "§4.3.3 (our survey, `--layouts`)", "the same, on random colliding two-box layouts",
          "median of the same ratio ≤ ½", corridor_survey),
    Claim("unfold-rmac-nmpc", "§5.5.2, Fig. 5.9", "the NMPC completes the unfolding within the torque limits",
          "largest |τ|/τ_max ≤ 1, no violation, residual < 0.1°", unfold_nmpc("nmpc")),
    Claim("unfold-rmac-nmpc", "§5.5.2, eq. 5.33", "the same with the thesis's box translation of the torque limits",
          "as above", unfold_nmpc("nmpc_box")),
    Claim("unfold-rmac-nmpc", "§5.5.2, Fig. 5.8", "RMAC violates the torque limits", "GJM RMAC's largest "
          "|τ|/τ_max > 1", unfold_rmac_limits),
    Claim("unfold-rmac-nmpc", "§5.5.2, Fig. 5.8/5.9", "residual joint position and velocity errors larger with RMAC "
          "than with the NMPC", "GJM RMAC's final joint error and speed above the NMPC's", unfold_residual),
    Claim("ring-obstacles", "§5.5.3, Fig. 5.10", "the minimum distances are strictly constrained by d_uf",
          "min distance ≥ d_uf with the dampers, < d_uf without", ring_clear),
    Claim("line-singularity", "§5.5.3, Fig. 5.11", "σ_m is restricted at σ_uf (without the dampers the arm reaches "
          "the singularity)", "min σ ≥ σ_uf (to 1e-6, numerical) with the dampers, < σ_uf without", line_held),
)  # fmt: skip


def escape(text: str) -> str:
    return text.replace("|", "\\|")


def render_row(claim: Claim, metrics: Metrics) -> str:
    verdict = claim.judge(metrics)
    outcome = "reproduced" if verdict.holds else f"**not reproduced**: {verdict.because}"
    cells = (f"`{claim.reproduction}`", claim.where, claim.claim, claim.criterion, verdict.measured, outcome)
    return "| " + " | ".join(escape(cell) for cell in cells) + " |"


def render_table(metrics: Metrics, provenance: str, claims: Sequence[Claim] = CLAIMS) -> str:
    rows = [render_row(claim, metrics) for claim in claims]
    reproduced = sum(claim.judge(metrics).holds for claim in claims)
    return "\n".join(
        [
            f"Generated by `python3 tools/claims_table.py` ({provenance}): {reproduced} of {len(claims)} claims "
            "reproduced. Each row's figures and verdict come from the reproduction's `metrics.json`.",
            "",
            "| reproduction | thesis | claim | criterion | ours | verdict |",
            "|---|---|---|---|---|---|",
            *rows,
        ]
    )


def rewrite(text: str, table: str) -> str:
    """``text`` with the region between the markers replaced by ``table``."""
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"the README needs exactly one {BEGIN} … {END} region")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    return f"{head}{BEGIN}\n{table}\n{END}{tail}"


def listed(usage: str) -> list[str]:
    """The reproductions in ``./racoon repro``'s usage text (an indented name a line)."""
    return re.findall(r"^ {2}([a-z0-9-]+)$", usage, flags=re.MULTILINE)


def check_coverage(available: Sequence[str], claims: Sequence[Claim] = CLAIMS) -> None:
    """Every reproduction is run here and has a claim, and every claim's reproduction exists."""
    problems = []
    if set(available) != set(REPRODUCTIONS):
        problems.append(f"`./racoon repro` lists {sorted(available)}, REPRODUCTIONS has {sorted(REPRODUCTIONS)}")
    unclaimed = set(REPRODUCTIONS) - {claim.reproduction for claim in claims}
    if unclaimed:
        problems.append(f"no claim for {sorted(unclaimed)}")
    unknown = {claim.reproduction for claim in claims} - set(REPRODUCTIONS)
    if unknown:
        problems.append(f"claims of unknown reproductions {sorted(unknown)}")
    if problems:
        raise SystemExit("claims_table: " + "; ".join(problems))


def load(out: Path) -> tuple[Metrics, str]:
    data, times = {}, []
    for name in REPRODUCTIONS:
        path = out / name / "metrics.json"
        if path.exists():
            data[name] = json.loads(path.read_text())
            times.append(datetime.fromtimestamp(path.stat().st_mtime, UTC))
    runs = ", ".join(f"`{name} {' '.join(args)}`" for name, args in REPRODUCTIONS.items() if args)
    when = "never"
    if times:
        first, last = min(times), max(times)
        end = f"{last:%H:%M}" if last.date() == first.date() else f"{last:%Y-%m-%d %H:%M}"
        when = f"{first:%Y-%m-%d %H:%M}–{end} UTC"
    return Metrics(data), f"`./racoon repro NAME --out DIR` for each, {runs}; run {when}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUTPUTS, help="where each reproduction writes (DIR/NAME)")
    parser.add_argument("--no-run", action="store_true", help="read the outputs already in --out")
    parser.add_argument("--readme", type=Path, default=README)
    arguments = parser.parse_args(argv)
    usage = subprocess.run([str(ROOT / "racoon"), "repro"], capture_output=True, text=True).stderr
    check_coverage(listed(usage))
    if not arguments.no_run:
        for name, extra in REPRODUCTIONS.items():
            command = [str(ROOT / "racoon"), "repro", name, "--out", str(arguments.out / name), *extra]
            print("$ " + " ".join(command[1:]), flush=True)
            subprocess.run(command, check=True)
    metrics, provenance = load(arguments.out)
    table = render_table(metrics, provenance)
    arguments.readme.write_text(rewrite(arguments.readme.read_text(), table))
    reproduced = sum(claim.judge(metrics).holds for claim in CLAIMS)
    print(f"claims_table: {reproduced} of {len(CLAIMS)} claims reproduced; table written to {arguments.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
