"""Scenarios: what the lab runs, as YAML files (``racoon_bringup/scenarios/*.yaml``). No rclpy here.

A scenario names its pacing (and the lab's scheduling: ``normal``, or ``fifo`` for the dynamics and the OBDH),
the node parameters it changes (sections ``dynamics``, ``obdh``,
``relay``, ``dashboard``, plus ``target`` for the target's initial state: ``target.omega_deg_s``
is the dynamics' ``target_omega_deg_s``), the operator's script (telecommands sent from the ground
console through the relay, each on a trigger), optional Joy strokes, when it ends (``until``) and
what success means (``success``: checks on the run's summary).

``--set path=value`` overrides any entry by its dotted path; the value is YAML (``[1.5,-1,2.5]``,
``0.3``, ``lockstep``). A path that names nothing — not in the scenario and not a parameter of the
node's configuration file — is an error, never silently ignored.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from racoon_bringup.summary import CHECKS
from racoon_common.scheduling import POLICIES as SCHEDULING_POLICIES

PACKAGE_DIR = Path(__file__).resolve().parent.parent
NODE_SECTIONS = ("dynamics", "obdh", "relay", "dashboard")
TARGET_KEYS = ("position", "orientation_rpy_deg", "velocity", "omega_deg_s")  # → dynamics target_<key>
TOP_LEVEL = {"name", "description", "pacing", "scheduling", "real_time_factor", "timeout_s", "max_sim_s",
             "safe_hold_watch_s", "record", "dashboard",
             "target", "script", "joy", "until", "success", "campaign", *NODE_SECTIONS}  # fmt: skip
TRIGGERS = ("start", "state", "time", "after")  # YAML 1.1 reads a key "on" as true: steps use "when"
UNTIL = ("state", "time", "joy_done")
SUCCESS_CHECKS = tuple(CHECKS)
# The dashboard's parameters (dashboard_node.py), for validating overrides: it has no config file.
DASHBOARD_PARAMETERS = ("viewer", "rrd_path", "connect_url", "grpc_port", "web_port", "prediction",
                        "prediction_rate_hz", "batch_frames", "near_collision_m", "link_lost_after_s",
                        "rrd_segment_s")  # fmt: skip


class ScenarioError(ValueError):
    pass


def _installed_or_source(relative: str) -> Path:
    source = PACKAGE_DIR / relative
    if source.exists():
        return source
    from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

    return Path(get_package_share_directory("racoon_bringup")) / relative


def scenarios_dir() -> Path:
    return _installed_or_source("scenarios")


def config_file(node: str) -> Path:
    return _installed_or_source(f"config/{node}.yaml")


def node_defaults(node: str) -> dict[str, Any]:
    """The parameters of ``config/NODE.yaml`` (nested as written)."""
    document = yaml.safe_load(config_file(node).read_text())
    return dict(document[node]["ros__parameters"])


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameters → ROS's dotted names (``uplink.loss.model``)."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


@dataclass
class Scenario:
    name: str
    description: str
    pacing: str = "lockstep"
    scheduling: str = "normal"  # the lab's dynamics and OBDH: normal, or fifo (racoon_common.scheduling)
    real_time_factor: float = 1.0
    timeout_s: float = 300.0  # wall seconds before the lab gives up
    max_sim_s: float = 120.0  # simulated seconds before the lab ends the run
    # A run that reaches safe hold goes on this long (simulated s): what the servicer evades is inside the run.
    safe_hold_watch_s: float = 0.0
    record: bool = True
    dashboard: bool = True
    script: list[dict[str, Any]] = field(default_factory=list)
    joy: list[dict[str, Any]] = field(default_factory=list)
    until: str = "state:complete"
    success: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)  # node → dotted name → value
    source: dict[str, Any] = field(default_factory=dict)  # the document after overrides
    campaign: dict[str, dict[str, Any]] = field(default_factory=dict)  # envelope name → its distributions

    def node_parameters(self, node: str) -> dict[str, Any]:
        return dict(self.parameters.get(node, {}))


def available() -> list[str]:
    return sorted(p.stem for p in scenarios_dir().glob("*.yaml"))


def load(name_or_path: str, overrides: Sequence[str] = ()) -> Scenario:
    path = Path(name_or_path)
    if not path.suffix:
        path = scenarios_dir() / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ScenarioError(f"no scenario {name_or_path!r} (available: {', '.join(available())})")
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise ScenarioError(f"{path}: not valid YAML: {error}") from None
    if not isinstance(document, dict):
        raise ScenarioError(f"{path}: a scenario is a mapping")
    for override in overrides:
        apply_override(document, override)
    return from_document(document, str(path))


def apply_override(document: dict[str, Any], override: str) -> None:
    """``a.b.c=value`` into the document; the path must name a scenario entry or a node parameter."""
    path, sep, text = override.partition("=")
    if not sep or not path:
        raise ScenarioError(f"--set {override!r}: expected key=value")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"--set {override!r}: the value is not YAML: {error}") from None
    keys = path.split(".")
    head = keys[0]
    if head not in TOP_LEVEL:
        raise ScenarioError(f"--set {path}: unknown key {head!r} (known: {', '.join(sorted(TOP_LEVEL))})")
    if head in NODE_SECTIONS and len(keys) > 1:
        known = set(DASHBOARD_PARAMETERS) if head == "dashboard" else set(flatten(node_defaults(head)))
        name = ".".join(keys[1:])
        if name not in known:
            raise ScenarioError(f"--set {path}: {head} has no parameter {name!r}")
        if head == "dashboard":  # ``dashboard: true`` becomes a section of parameters
            document[head] = dashboard_section(document.get(head, True))
        elif not isinstance(document.get(head), dict):
            document[head] = {}
        document[head][name] = value
        return
    if head == "target" and len(keys) == 2:
        if keys[1] not in TARGET_KEYS:
            raise ScenarioError(f"--set {path}: the target has {', '.join(TARGET_KEYS)}, not {keys[1]!r}")
        document.setdefault("target", {})[keys[1]] = value
        return
    node: Any = document
    for key in keys[:-1]:
        if not isinstance(node, dict) or key not in node:
            raise ScenarioError(f"--set {path}: {key!r} is not in the scenario")
        node = node[key]
    if not isinstance(node, dict) or (len(keys) > 1 and keys[-1] not in node and head != "success"):
        raise ScenarioError(f"--set {path}: {keys[-1]!r} is not in the scenario")
    if head == "success" and len(keys) == 2 and keys[1] not in SUCCESS_CHECKS:
        raise ScenarioError(f"--set {path}: no success check {keys[1]!r} (known: {', '.join(SUCCESS_CHECKS)})")
    node[keys[-1]] = value


def dashboard_section(entry: Any) -> dict[str, Any]:
    """``dashboard: true | false`` or its parameters (with an optional ``enabled``), as parameters."""
    if isinstance(entry, dict):
        return dict(entry)
    return {"enabled": True if entry is None else bool(entry)}


TYPES: dict[str, tuple[type, ...]] = {  # what each top-level entry must be (None: absent)
    "name": (str,), "description": (str,), "pacing": (str,), "scheduling": (str,), "until": (str,), "record": (bool,),
    "dashboard": (bool, dict), "target": (dict,), "success": (dict,), "script": (list,), "joy": (list,),
    "real_time_factor": (int, float), "timeout_s": (int, float), "max_sim_s": (int, float), "campaign": (dict,),
    "safe_hold_watch_s": (int, float),
    **{node: (dict,) for node in ("dynamics", "obdh", "relay")},
}  # fmt: skip


def from_document(document: dict[str, Any], origin: str) -> Scenario:
    unknown = sorted(set(document) - TOP_LEVEL)
    if unknown:
        raise ScenarioError(f"{origin}: unknown keys {unknown} (known: {', '.join(sorted(TOP_LEVEL))})")
    for key, value in document.items():
        wanted = TYPES[key]
        if value is not None and (not isinstance(value, wanted) or (bool not in wanted and isinstance(value, bool))):
            names = " or ".join(t.__name__ for t in wanted)
            raise ScenarioError(f"{origin}: {key} must be a {names}, not {value!r}")
    for step in (document.get("script") or []) + (document.get("joy") or []):
        if not isinstance(step, dict):
            raise ScenarioError(f"{origin}: each script step and Joy stroke is a mapping, not {step!r}")
    for key in ("name", "description"):
        if not isinstance(document.get(key), str):
            raise ScenarioError(f"{origin}: {key} must be a string")
    if not document["name"].strip():  # it names the run's summary and its campaign (YAML reads `>` as "")
        raise ScenarioError(f"{origin}: name must not be empty")
    parameters: dict[str, dict[str, Any]] = {}
    for node in NODE_SECTIONS:
        section = document.get(node, {}) or {}
        if node == "dashboard":
            section = {k: v for k, v in dashboard_section(section).items() if k != "enabled"}
        if not isinstance(section, dict):
            raise ScenarioError(f"{origin}: {node} must map parameter names to values")
        known = set(DASHBOARD_PARAMETERS) if node == "dashboard" else set(flatten(node_defaults(node)))
        flat = flatten(section)
        bad = sorted(set(flat) - known)
        if bad:
            raise ScenarioError(f"{origin}: {node} has no parameters {bad}")
        parameters[node] = flat
    target = document.get("target", {}) or {}
    bad = sorted(set(target) - set(TARGET_KEYS))
    if bad:
        raise ScenarioError(f"{origin}: target has {', '.join(TARGET_KEYS)}, not {bad}")
    parameters["dynamics"].update({f"target_{key}": value for key, value in target.items()})
    success = document.get("success", {}) or {}
    bad = sorted(set(success) - set(SUCCESS_CHECKS))
    if bad:
        raise ScenarioError(f"{origin}: unknown success checks {bad} (known: {', '.join(SUCCESS_CHECKS)})")
    script = list(document.get("script", []) or [])
    for step in script:
        if not isinstance(step, dict) or "command" not in step or "when" not in step:
            raise ScenarioError(f"{origin}: each script step needs 'when' and 'command': {step!r}")
        if str(step["when"]).partition(":")[0] not in TRIGGERS:
            raise ScenarioError(f"{origin}: trigger {step['when']!r}: one of {', '.join(TRIGGERS)}[:value]")
    until = str(document.get("until", "state:complete"))
    if until.partition(":")[0] not in UNTIL or not until.partition(":")[2]:
        raise ScenarioError(f"{origin}: until {until!r}: one of {', '.join(UNTIL)} with a value")
    for stroke in document.get("joy") or []:
        axes = stroke.get("axes")
        numbers_ok = all(isinstance(stroke.get(k), int | float) and not isinstance(stroke.get(k), bool)
                         for k in ("at", "for"))  # fmt: skip
        if not numbers_ok or stroke["at"] < 0 or stroke["for"] <= 0 or stroke.get("then", "zero") not in (
            "zero", "silence") or not isinstance(axes, list) or not all(
                isinstance(a, int | float) and not isinstance(a, bool) and -1 <= a <= 1 for a in axes):  # fmt: skip
            raise ScenarioError(f"{origin}: a Joy stroke is {{at: s >= 0, axes: [-1..1, ...], for: s > 0, "
                                f"then: zero|silence}}, not {stroke!r}")  # fmt: skip
    campaign = document.get("campaign", {}) or {}
    for envelope, spec in campaign.items():
        if not isinstance(spec, dict):
            raise ScenarioError(f"{origin}: campaign envelope {envelope!r} must map inputs to distributions")
    pacing = document.get("pacing", "lockstep")
    if pacing not in ("lockstep", "realtime"):
        raise ScenarioError(f"{origin}: pacing must be lockstep or realtime, not {pacing!r}")
    policy = document.get("scheduling", "normal")
    if policy not in SCHEDULING_POLICIES:
        raise ScenarioError(f"{origin}: scheduling must be one of {', '.join(SCHEDULING_POLICIES)}, not {policy!r}")
    enabled = bool(dashboard_section(document.get("dashboard", True)).get("enabled", True))
    numbers = {}
    for key, default in (("real_time_factor", 1.0), ("timeout_s", 300.0), ("max_sim_s", 120.0)):
        value = document.get(key, default)
        if not isinstance(value, int | float) or value <= 0:
            raise ScenarioError(f"{origin}: {key} must be a positive number, not {value!r}")
        numbers[key] = float(value)
    watch = document.get("safe_hold_watch_s", 0.0)
    if not isinstance(watch, int | float) or not 0.0 <= watch < float("inf"):
        raise ScenarioError(f"{origin}: safe_hold_watch_s must be a number ≥ 0, not {watch!r}")
    numbers["safe_hold_watch_s"] = float(watch)
    parameters["dynamics"]["pacing"] = pacing
    parameters["dynamics"]["real_time_factor"] = numbers["real_time_factor"]
    return Scenario(
        name=document["name"], description=document["description"], pacing=pacing, scheduling=policy,
        record=bool(document.get(
            "record", True)), dashboard=enabled, script=script, joy=list(document.get("joy", []) or []),
        until=until, success=success, parameters=parameters, campaign=copy.deepcopy(campaign),
        source=copy.deepcopy(document), **numbers,
    )  # fmt: skip


FAILURE_STATES = ("safe_hold",)


@dataclass
class Playback:
    """Where the scenario's script and Joy strokes are in a run."""

    steps: list[dict[str, Any]]
    strokes: list[dict[str, Any]]
    last_sent_at: float | None = None
    transitions_at_send: int = 0  # the AMM's transition count the lab had seen when it sent the last step
    joy_origin: float | None = None
    joy_done_at: float | None = None
    safe_hold_since: float | None = None  # when the AMM entered safe hold (None: not in it)

    def due(self, when: str, state: str, t: float, transitions: int) -> bool:
        """Whether a step's trigger holds: ``start``; ``state:S``, the AMM in S, entered since the last
        step was sent (so a script can wait for a state it starts in, once it has left it); ``time:T``;
        ``after:DT`` since the last step."""
        kind, _, value = str(when).partition(":")
        if kind == "start":
            return True
        if kind == "state":
            entered_since = self.last_sent_at is None or transitions > self.transitions_at_send
            return entered_since and value in state
        if kind == "time":
            return t >= float(value)
        return self.last_sent_at is not None and t >= self.last_sent_at + float(value)  # after:dt


def run_end(scenario: Scenario, play: Playback, t: float, state: str, transitions: int) -> tuple[bool, str | None]:
    """Whether a run is over on the scenario's own terms at simulated time ``t``, the AMM in ``state`` after
    ``transitions`` transitions, and why if that is a failure (None: its ``until`` was reached, or not over)."""
    kind, _, value = scenario.until.partition(":")
    if t >= scenario.max_sim_s:
        return True, f"max_sim_s: {scenario.max_sim_s:.0f} simulated seconds"
    if kind == "state" and not play.steps and transitions > play.transitions_at_send and value in state:
        return True, None  # reached after the script's last telecommand, not the state the run started in
    if any(f in state for f in FAILURE_STATES):
        play.safe_hold_since = t if play.safe_hold_since is None else play.safe_hold_since
        if t >= play.safe_hold_since + scenario.safe_hold_watch_s - 1e-9:
            return True, f"the AMM ended in {state}"
    else:
        play.safe_hold_since = None
    if kind == "time" and t >= float(value):
        return True, None
    return kind == "joy_done" and play.joy_done_at is not None and t >= play.joy_done_at + float(value), None
