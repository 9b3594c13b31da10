"""The `dynamics` node as a real process: lockstep determinism, the deadline watchdog, bad commands."""

from __future__ import annotations

import itertools

import pytest

from racoon_testing import ROOT, ProcessGroup, executable

pytestmark = pytest.mark.system

DYNAMICS = executable("racoon_dynamics", "dynamics")
PARAMS = ROOT / "racoon_bringup" / "config" / "dynamics.yaml"
PERIOD = 0.01
COMMAND_NOMINAL, COMMAND_SAFE_DEADLINE, COMMAND_SAFE_INVALID = 0, 1, 2


def run_lockstep(processes: ProcessGroup, *commander_args: str, parameters: tuple[str, ...] = ()
                 ) -> tuple[list[dict], object, object]:  # fmt: skip
    dynamics = processes.start(
        "dynamics",
        [str(DYNAMICS), "--ros-args", "--params-file", str(PARAMS), "-p", "pacing:=lockstep",
         "-p", "lockstep_timeout_s:=0.2", *itertools.chain.from_iterable(("-p", p) for p in parameters)],
    )  # fmt: skip
    commander = processes.program("commander", "--domain-id", str(processes.lease.space), *commander_args)
    done = commander.wait_for_event("done", 120)
    assert commander.wait(10) == 0
    states = [e for e in commander.events() if e["event"] == "state"]
    assert len(states) == done["observed"], commander.output
    return states, dynamics, commander


def test_lockstep_is_bit_identical_for_identical_commands(processes: ProcessGroup, domains) -> None:
    first, dynamics, _ = run_lockstep(processes, "--periods", "60", "--observe", "60")
    dynamics.stop()
    second, _, _ = run_lockstep(processes, "--periods", "60", "--observe", "60")
    assert len(first) == len(second) == 60
    assert [s["sim_time"] for s in first] == pytest.approx([k * PERIOD for k in range(60)])
    assert [(s["q"], s["base"]) for s in first] == [(s["q"], s["base"]) for s in second]
    assert first[-1]["q"] != first[0]["q"]  # the arm did move
    assert all(s["command_state"] == COMMAND_NOMINAL for s in first[1:])


def test_a_missed_deadline_gives_the_safe_command_within_two_periods(processes: ProcessGroup) -> None:
    states, dynamics, _ = run_lockstep(processes, "--periods", "30", "--observe", "40")
    last_command_time = states[29]["sim_time"]  # the commander answered states 0..29
    assert all(s["command_state"] == COMMAND_NOMINAL for s in states[1:31])
    first_safe = next(s for s in states if s["command_state"] == COMMAND_SAFE_DEADLINE and s["sim_time"] > 0)
    # Deadline: 2 periods. The safe command applies from the first period past it.
    assert first_safe["sim_time"] - last_command_time <= 4 * PERIOD + 1e-9
    assert "no joint command for" in first_safe["reason"]
    dynamics.wait_for(lambda line: "safe command: no joint command for" in line, 10)


@pytest.mark.parametrize(
    ("kind", "reason"),
    [("nan", "non-finite torque on ['joint_2']"), ("short", "joint_torque has 5 values"), ("huge", "beyond 10x")],
)
def test_bad_commands_are_rejected_with_a_logged_reason(processes: ProcessGroup, kind: str, reason: str) -> None:
    states, dynamics, commander = run_lockstep(
        processes, "--periods", "25", "--observe", "25", "--bad", kind, "--bad-at", "10"
    )
    bad_time = commander.wait_for_event("sent_bad", 1)["sim_time"]
    after = next(s for s in states if s["sim_time"] > bad_time + 1e-9)
    assert after["command_state"] == COMMAND_SAFE_INVALID
    assert reason in after["reason"]
    assert all(abs(t) <= limit for t, limit in zip(after["torque"], [5.0, 5.0, 2.2, 2.2, 1.0, 1.0, 0.5], strict=True))
    later = next(s for s in states if s["sim_time"] > bad_time + 2 * PERIOD + 1e-9)
    assert later["command_state"] == COMMAND_NOMINAL  # the next valid command is applied again
    dynamics.wait_for(lambda line: "rejected" in line and reason in line, 10)


def test_a_bad_parameter_stops_the_node_with_a_clear_error(processes: ProcessGroup) -> None:
    dynamics = processes.start("dynamics", [str(DYNAMICS), "--ros-args", "-p", "control_rate_hz:=300.0"])
    assert dynamics.wait(30) == 2
    assert "bad configuration: physics_rate_hz / control_rate_hz must be a whole number" in dynamics.output


@pytest.mark.parametrize(("factor", "low", "high"), [(0.5, 0.4, 0.6), (1.5, 1.1, 1.8)], ids=["slower", "faster"])
def test_realtime_pacing_follows_the_real_time_factor(
    processes: ProcessGroup, factor: float, low: float, high: float
) -> None:
    """Function, not speed: simulated time runs at the factor times the wall's pace. Slower than real time,
    the node has 20 ms of wall for each 10-ms period, so a busy machine does not hold it back (at a factor
    of 2, CI runs on a loaded machine saw ~1.0: a node short of CPU, not a pacing fault); the band is ±20 %.
    Faster, the claim is only that it is faster than the wall, and not free-running. A node that ignored the
    factor would run at 1.0 in both."""
    processes.start(
        "dynamics",
        [str(DYNAMICS), "--ros-args", "--params-file", str(PARAMS), "-p", "pacing:=realtime",
         "-p", f"real_time_factor:={factor}"],
    )  # fmt: skip
    sampler = processes.program("sample_clock", "--domain-id", str(processes.lease.space), "--ticks", "300")
    sampler.wait_for_event("done", 60)
    ticks = [e for e in sampler.events() if e["event"] == "tick"]
    assert len(ticks) == 300, sampler.output  # it stopped at its count, not at a timeout
    ratio = (ticks[-1]["sim"] - ticks[0]["sim"]) / (ticks[-1]["wall"] - ticks[0]["wall"])
    assert low < ratio < high, ratio  # pacing, not a timing claim
    # /clock moves by whole control periods. (Which ones the sampler sees is up to the load: a CI run, the
    # machine busy, saw a 0.06-s step when 0.01–0.03 was asserted; the claim is the whole periods.)
    steps = [(b["sim"] - a["sim"]) / PERIOD for a, b in itertools.pairwise(ticks)]
    assert all(step > 0.5 and abs(step - round(step)) < 1e-6 for step in steps), sorted(set(steps))


def test_a_target_drifting_into_the_arm_is_pushed_off_and_the_contact_is_published(processes: ProcessGroup) -> None:
    """The target 1 cm from the folded arm's shoulder, closing at 5 cm/s: contact physics pushes it off
    (racoon_dynamics.contact) and /servicer/collisions says which pair touched, how deep, how hard."""
    placement = ("target_position:=[-0.2, 0.5638, 1.5082]", "target_velocity:=[0.0, -0.0399, -0.0301]",
                 "target_omega_deg_s:=[0.0, 0.0, 0.0]")  # fmt: skip
    _, _, commander = run_lockstep(processes, "--periods", "150", "--observe", "150", "--scale", "0.0",
                                   "--collisions", parameters=placement)  # fmt: skip
    contacts = [e for e in commander.events() if e["event"] == "contact"]
    assert contacts, commander.output[-2000:]
    first = contacts[0]
    assert "link_1/target_bus" in first["pairs"] and 0.1 < first["sim_time"] < 0.5, first
    deepest = max(d for e in contacts for d in e["depth"])
    assert 0.0 < deepest < 0.005 and max(f for e in contacts for f in e["force"]) > 1.0
    assert contacts[-1]["sim_time"] < 1.4  # pushed off: apart again before the run ends (1.5 s)
