"""Autonomous mission management: the AMM's hierarchical state machine (thesis §2.3.2, Fig. 2.7/2.8).

    station_keeping → robotic_operations { approach → tracking { wait → align → close_in } → capture
                                           → stabilisation } → complete
    station_keeping → robotic_operations.manoeuvre → station_keeping

The second line is the arm's test manoeuvres (telecommand ``manoeuvre path=unfold|ring|line``,
thesis §5.5.2–5.5.3; racoon_obdh.planning.manoeuvres): a checkout of the arm before, or instead of,
a capture — a robotic operation like the others, so every intervention and guard below holds for it.

plus the operator's interventions — soft stop (pause in place, resumable), hard stop (terminate to
a safe hold; a new start is needed), abort (highest priority from anywhere: open the gripper if
nothing is held, retreat, then safe hold) — and the guards: a link lost longer than its timeout, an
unhealthy controller or a lost target track put robotic operations on hold, which lifts by itself
when the guard clears; a failed grasp goes back to close-in up to ``max_grasp_retries`` times, then
to safe hold. Manual mode hands the tool twist to the operator: the autonomous progress events no
longer move the tracking sub-states; the operator's ``teleop`` twists move the tool and ``grasp``
closes the gripper.

Tracking begins by waiting at the unfolded pose (``tracking.wait``) while the OBDH rehearses the capture
from there on the predicted fixture path (racoon_obdh.planning.capture_planning): ``window`` when it
holds, go; ``reposition`` when it holds from another pose only (a joint path there, back through
approach); ``not_capturable`` when none came within the bounded wait: decline — retreat, then safe
hold, with the reason. A capture flown out of reach after the go (``out_of_reach``) is waved off: the
abort's retreat, then ``waved_off`` back through approach to the same wait (its clock still running), whose
window or decline ends it. ``collision_course``, from any state before the grasp: the tumbling target would come
through the servicer even with its arm stowed; the base flies out of its reach while the arm retreats.

Written as a small explicit machine, not with a library (``transitions`` was the candidate): the
whole machine is one table of transitions, which is at once what ``fire`` executes, what decides
which telecommand a state accepts (and the nack's reason), and what ``mermaid`` draws — so the
diagram in the docs cannot drift from the code. States are dotted paths; a source ending in ``.*``
matches every state below it.
"""

from __future__ import annotations

import enum
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field

OPERATIONS = "robotic_operations"
APPROACH = f"{OPERATIONS}.approach"
WAIT = f"{OPERATIONS}.tracking.wait"  # at the unfolded pose, for a capture window (planning.capture_planning)
ALIGN = f"{OPERATIONS}.tracking.align"
CLOSE_IN = f"{OPERATIONS}.tracking.close_in"
CAPTURE = f"{OPERATIONS}.capture"
MANOEUVRE = f"{OPERATIONS}.manoeuvre"
STANDBY = f"{OPERATIONS}.standby"  # the arm stowed while the target's predicted motion would sweep the waiting one
STABILISATION = f"{OPERATIONS}.stabilisation"
STATION_KEEPING = "station_keeping"
PAUSED = "paused"
HOLD = "hold"
STARTED = "OBDH started"  # the reason of the state the AMM starts in (its first MissionStatus)
ABORTING = "aborting"
SAFE_HOLD = "safe_hold"
COMPLETE = "complete"

STATES = (STATION_KEEPING, APPROACH, WAIT, STANDBY, ALIGN, CLOSE_IN, CAPTURE, STABILISATION, MANOEUVRE, PAUSED, HOLD,
          ABORTING, SAFE_HOLD, COMPLETE)  # fmt: skip


class Mode(enum.IntEnum):
    """Values match racoon_msgs/MissionStatus."""

    AUTONOMOUS = 0
    MANUAL = 1


@dataclass(frozen=True)
class Rule:
    source: str  # a state, or "prefix.*"
    event: str
    target: str  # a state, or "resume" (back to the state remembered when pausing or holding)
    telecommand: bool = False  # the operator's command (else an internal event)
    mode: Mode | None = None  # only in this mode

    def covers(self, state: str) -> bool:
        """Whether ``state`` is this rule's source (or below it, for a ``prefix.*`` source)."""
        if self.source.endswith(".*"):
            return state.startswith(self.source[:-1])
        return state == self.source

    def matches(self, state: str, event: str, mode: Mode) -> bool:
        if event != self.event or (self.mode is not None and self.mode != mode):
            return False
        return self.covers(state)


# The whole machine. Order matters only between rules with the same source and event (first wins).
RULES: tuple[Rule, ...] = (
    Rule(STATION_KEEPING, "start", APPROACH, telecommand=True),
    Rule(SAFE_HOLD, "start", APPROACH, telecommand=True),
    Rule(STATION_KEEPING, "started_mid_run", SAFE_HOLD),  # a restarted OBDH never resumes what it forgot
    Rule(APPROACH, "unfolded", WAIT),
    Rule(WAIT, "window", ALIGN, mode=Mode.AUTONOMOUS),  # the capture rehearsed from here holds: go
    Rule(WAIT, "not_capturable", ABORTING, mode=Mode.AUTONOMOUS),  # no window in the bounded wait: decline
    Rule(APPROACH, "not_capturable", ABORTING),  # started where the arm cannot reach (after an evasion): decline
    Rule(WAIT, "reposition", APPROACH, mode=Mode.AUTONOMOUS),  # a window from another pose: a joint path there
    Rule(WAIT, "base_approach", "same", mode=Mode.AUTONOMOUS),  # a window from the fixture's standoff: the base flies
    # The target would sweep the waiting arm: stow it along a checked path and wait, on the standby's own bound (the
    # wait's clock stopped meanwhile), until the unfolded arm would stay clear; then unfold again (issue 18: wait at
    # a safe distance).
    Rule(WAIT, "target_sweeps", STANDBY, mode=Mode.AUTONOMOUS),
    Rule(APPROACH, "target_sweeps", STANDBY, mode=Mode.AUTONOMOUS),  # the unfolding arm, flown ahead, would be swept
    Rule(STANDBY, "retreated", "same"),  # stowed: the standby waits
    Rule(STANDBY, "retreat_blocked", "same"),
    Rule(STANDBY, "swept_by", APPROACH, mode=Mode.AUTONOMOUS),
    Rule(STANDBY, "not_capturable", ABORTING),  # the standby's bounds (an evasion's: the wait's): decline
    # The target would come through the servicer where it waits (a collision course) and the servicer may still
    # synchronise with the tumble: the base flies out of its reach, the arm stows, and the standby unfolds it again
    # out there once clear (issue 18: synchronise from a safe distance). Otherwise: ``collision_course``, a decline.
    Rule(WAIT, "evade", STANDBY, mode=Mode.AUTONOMOUS),
    Rule(APPROACH, "evade", STANDBY, mode=Mode.AUTONOMOUS),
    Rule(STANDBY, "evade", "same"),
    Rule(STATION_KEEPING, "evade", "same"),  # not started yet: the base flies, the arm stays; a start goes from there
    Rule(ALIGN, "aligned", CLOSE_IN, mode=Mode.AUTONOMOUS),
    Rule(CLOSE_IN, "within_capture_tolerance", CAPTURE, mode=Mode.AUTONOMOUS),
    Rule(f"{OPERATIONS}.tracking.*", "out_of_reach", ABORTING, mode=Mode.AUTONOMOUS),
    Rule(f"{OPERATIONS}.tracking.*", "grasp", CAPTURE, telecommand=True, mode=Mode.MANUAL),
    Rule(CAPTURE, "grasp_succeeded", STABILISATION),
    Rule(CAPTURE, "grasp_failed", CLOSE_IN),  # guarded by the retry count (see fire)
    Rule(STABILISATION, "stabilised", COMPLETE),
    Rule(STATION_KEEPING, "manoeuvre", MANOEUVRE, telecommand=True),
    Rule(SAFE_HOLD, "manoeuvre", MANOEUVRE, telecommand=True),
    Rule(MANOEUVRE, "manoeuvre_done", STATION_KEEPING),
    Rule(f"{OPERATIONS}.*", "soft_stop", PAUSED, telecommand=True),
    Rule(HOLD, "soft_stop", PAUSED, telecommand=True),
    Rule(PAUSED, "resume", "resume", telecommand=True),
    Rule(f"{OPERATIONS}.*", "guard_failed", HOLD),
    Rule(HOLD, "guards_clear", "resume"),
    Rule(f"{OPERATIONS}.*", "hard_stop", SAFE_HOLD, telecommand=True),
    Rule(PAUSED, "hard_stop", SAFE_HOLD, telecommand=True),
    Rule(HOLD, "hard_stop", SAFE_HOLD, telecommand=True),
    Rule(f"{OPERATIONS}.*", "abort", ABORTING, telecommand=True),
    Rule(PAUSED, "abort", ABORTING, telecommand=True),
    Rule(HOLD, "abort", ABORTING, telecommand=True),
    Rule(STATION_KEEPING, "abort", ABORTING, telecommand=True),
    Rule(ABORTING, "retreated", SAFE_HOLD),
    # Flown out of reach after the go (the flight left its rehearsal): retreated along the checked path, the arm unfolds
    # and waits again for a window, on the same wait's clock (``max_wave_offs`` a start): a capture or a decline.
    Rule(ABORTING, "waved_off", APPROACH),
    Rule(ABORTING, "abort", "same", telecommand=True),  # the operator's abort while aborting: no wave-off after it
    # A contact other than the grasp is a fault (issue 18): stop, report, retreat along a checked path.
    *(Rule(source, "unplanned_contact", ABORTING) for source in (f"{OPERATIONS}.*", HOLD, PAUSED, STATION_KEEPING)),
    Rule(ABORTING, "unplanned_contact", "same"),  # again while aborting: stop anew, then retreat from there
    Rule(ABORTING, "retreat_blocked", "same"),  # the retreat's path comes too close to the predicted target: wait
    # The target would come through the stowed servicer (racoon_obdh.planning.evasion): the base flies out of its
    # reach, the arm retreats — in any mode, from any state until the target is held.
    *(
        Rule(source, "collision_course", ABORTING)
        for source in (APPROACH, f"{OPERATIONS}.tracking.*", STANDBY, CAPTURE, MANOEUVRE, HOLD, PAUSED, STATION_KEEPING)
    ),
    *(Rule(source, "collision_course", "same") for source in (ABORTING, SAFE_HOLD)),
    Rule(f"{OPERATIONS}.tracking.*", "teleop", "same", telecommand=True, mode=Mode.MANUAL),
    # In-flight parameters (racoon_obdh.onboard.IN_FLIGHT_PARAMETERS): not while aborting, nor once complete.
    *(
        Rule(source, "set_parameter", "same", telecommand=True)
        for source in (STATION_KEEPING, f"{OPERATIONS}.*", PAUSED, HOLD, SAFE_HOLD)
    ),
    Rule(f"{OPERATIONS}.*", "set_mode", "same", telecommand=True),
    Rule(PAUSED, "set_mode", "same", telecommand=True),
)

TELECOMMANDS = tuple(sorted({rule.event for rule in RULES if rule.telecommand}))


@dataclass(frozen=True)
class Transition:
    time: float  # simulated time [s]
    source: str
    target: str
    event: str
    reason: str
    arguments: tuple[str, ...] = ()  # the telecommand's, as name=value, sorted


@dataclass(frozen=True)
class Decision:
    accepted: bool
    reason: str
    transition: Transition | None = None
    refusal: str = ""  # why not: "unknown" command, bad "arguments", or not allowed in this "state"


@dataclass
class Guards:
    """What the AMM watches every tick (docs/architecture.md §7: link, controller health, lighting, target track)."""

    link_up: bool = True
    link_down_for_s: float = 0.0
    controller_healthy: bool = True
    target_tracked: bool = True
    lighting: str | None = None  # why the target is not lit for the camera, while that matters (§2.3.2)

    def failure(self, link_timeout_s: float) -> str | None:
        if not self.link_up and self.link_down_for_s > link_timeout_s:
            return f"link lost for {self.link_down_for_s:.1f} s (> {link_timeout_s:g} s)"
        if not self.controller_healthy:
            return "controller unhealthy"
        if self.lighting is not None:  # before the track: it says why the track goes
            return f"target not lit: {self.lighting}"
        if not self.target_tracked:
            return "target track lost"
        return None


HISTORY_KEPT = 256  # transitions the AMM remembers (the node publishes each one as it happens)


@dataclass
class MissionManager:
    """The AMM. ``command`` takes telecommands, ``event`` internal events, ``watch`` the guards."""

    link_timeout_s: float = 5.0
    max_grasp_retries: int = 2
    state: str = STATION_KEEPING
    mode: Mode = Mode.AUTONOMOUS
    resume_state: str | None = None
    grasp_failures: int = 0
    holding_target: bool = False
    # The latest transitions (a lab left running for days must not grow); transition_count counts all.
    history: deque[Transition] = field(default_factory=lambda: deque(maxlen=HISTORY_KEPT))
    transition_count: int = 0

    @property
    def phase(self) -> str:
        """The top-level state (MissionStatus.phase)."""
        return self.state.split(".")[0]

    def allowed(self, event: str) -> bool:
        return any(rule.matches(self.state, event, self.mode) for rule in RULES)

    def allowed_telecommands(self) -> list[str]:
        return sorted({r.event for r in RULES if r.telecommand and r.matches(self.state, r.event, self.mode)})

    def command(self, name: str, arguments: dict[str, str] | None = None, now: float = 0.0) -> Decision:
        """A verified telecommand: executed, or refused with the reason (the OBDH nacks it)."""
        if name not in TELECOMMANDS:
            return Decision(False, f"unknown command {name!r}; known: {', '.join(TELECOMMANDS)}", refusal="unknown")
        arguments = arguments or {}
        if name == "set_mode":
            wanted = arguments.get("mode", "")
            if wanted not in ("manual", "autonomous"):
                return Decision(
                    False, f"set_mode needs mode=manual or mode=autonomous, got {wanted!r}", refusal="arguments"
                )
            if not self.allowed(name):
                return Decision(False, self._refusal(name), refusal="state")
            self.mode = Mode.MANUAL if wanted == "manual" else Mode.AUTONOMOUS
            transition = self._fire(name, now, f"telecommand set_mode: mode set to {wanted}")
            return Decision(True, transition.reason, transition)
        if not self.allowed(name):
            return Decision(False, self._refusal(name), refusal="state")
        if name == "teleop":  # stays in place; the OBDH takes the twist (racoon_obdh.teleop)
            return Decision(True, "twist accepted")
        if name == "set_parameter":  # stays in place; the OBDH applies the values (checked before)
            return Decision(True, "parameters set: " + ", ".join(f"{k}={v}" for k, v in sorted(arguments.items())))
        pairs = tuple(f"{key}={value}" for key, value in sorted(arguments.items()))
        transition = self._fire(name, now, f"telecommand {name} {' '.join(pairs)}".rstrip(), pairs)
        return Decision(True, transition.reason, transition)

    def event(self, name: str, now: float = 0.0, reason: str = "") -> Transition | None:
        """An internal event (progress of the mission); ignored where the machine has no rule for it."""
        if not self.allowed(name):
            return None
        return self._fire(name, now, reason or name.replace("_", " "))

    def watch(self, guards: Guards, now: float = 0.0) -> Transition | None:
        """Hold robotic operations while a guard fails; resume when they all clear."""
        failure = guards.failure(self.link_timeout_s)
        if failure is not None and self.state.startswith(OPERATIONS):
            return self._fire("guard_failed", now, failure)
        if failure is None and self.state == HOLD:
            return self._fire("guards_clear", now, "guards clear: link, controller, lighting and target track nominal")
        return None

    def _refusal(self, name: str) -> str:
        allowed = ", ".join(self.allowed_telecommands()) or "none"
        mode = self.mode.name.lower()
        return f"command {name!r} is not allowed in state {self.state!r} (mode {mode}; allowed: {allowed})"

    def _fire(self, event: str, now: float, reason: str, arguments: tuple[str, ...] = ()) -> Transition:
        rule = next(r for r in RULES if r.matches(self.state, event, self.mode))
        source = self.state
        target = rule.target
        if target == "same":
            target = source
        elif target == "resume":
            target = self.resume_state or STATION_KEEPING
            self.resume_state = None
        if target in (PAUSED, HOLD) and source not in (PAUSED, HOLD):
            self.resume_state = source
        if event == "grasp_failed":
            self.grasp_failures += 1
            if self.grasp_failures > self.max_grasp_retries:
                target = SAFE_HOLD
                reason = f"{reason}; {self.grasp_failures} failed grasps (> {self.max_grasp_retries} retries)"
            else:
                reason = f"{reason}; retry {self.grasp_failures} of {self.max_grasp_retries}"
        if event == "grasp_succeeded":
            self.holding_target = True
        if event == "start":
            self.grasp_failures = 0
        if target == ABORTING and source != ABORTING:
            reason = f"{reason}; {'keep holding the target' if self.holding_target else 'open the gripper'}, retreat"
        self.state = target
        transition = Transition(now, source, target, event, reason, arguments)
        self.history.append(transition)
        self.transition_count += 1
        return transition


def mermaid(rules: Iterable[Rule] = RULES) -> str:
    """The machine as a mermaid state diagram, generated from the rules (docs/amm.md holds it)."""
    lines = ["stateDiagram-v2", f"    [*] --> {STATION_KEEPING}"]
    for rule in rules:
        if rule.target == "same":
            continue  # mode changes stay in place: not drawn
        for source in (state for state in STATES if rule.covers(state)):
            target = "previous state" if rule.target == "resume" else rule.target
            label = rule.event + (" (telecommand)" if rule.telecommand else "")
            if rule.mode is not None:
                label += f" [{rule.mode.name.lower()}]"
            lines.append(f"    {_node(source)} --> {_node(target)} : {label}")
    lines.append(f"    {COMPLETE} --> [*]")
    return "\n".join(lines) + "\n"


def _node(state: str) -> str:
    return state.replace(".", "__").replace(" ", "_")


DIAGRAM_HEADER = (
    "# The AMM state machine\n\n"
    "Generated from `racoon_obdh/racoon_obdh/amm.py` by `./racoon exec racoon_obdh amm_diagram > docs/amm.md`;\n"
    "a test fails when the two differ. Thesis §2.3.2, Fig. 2.7/2.8.\n\n"
)


def diagram_document() -> str:
    return DIAGRAM_HEADER + "```mermaid\n" + mermaid() + "```\n"


def main() -> int:
    """Print docs/amm.md."""
    print(diagram_document(), end="")
    return 0
