"""Contact physics: the force law, momentum through contacts, and stability at the 1-kHz step."""

from __future__ import annotations

import numpy as np
import pytest
from unfolding import THETA_1

from racoon_dynamics.contact import Contact, ContactParameters, contact_force, limit_friction
from racoon_dynamics.sensors import contact_sensors
from racoon_dynamics.simulator import Simulator, SimulatorConfig

PARAMETERS = ContactParameters()


def test_the_normal_force_pushes_b_away_never_pulls_and_friction_opposes_the_slip() -> None:
    normal = np.array([0.0, 0.0, 1.0])
    resting = contact_force(0.001, normal, np.zeros(3), PARAMETERS)
    assert resting == pytest.approx([0.0, 0.0, PARAMETERS.stiffness * 0.001])  # k δ
    closing = contact_force(0.001, normal, np.array([0.0, 0.0, -0.1]), PARAMETERS)
    assert closing[2] == pytest.approx(PARAMETERS.stiffness * 0.001 * (1 + 1.5 * PARAMETERS.dissipation * 0.1))
    assert np.array_equal(contact_force(0.001, normal, np.array([0.0, 0.0, 100.0]), PARAMETERS), np.zeros(3))
    assert np.array_equal(contact_force(0.0, normal, np.zeros(3), PARAMETERS), np.zeros(3))
    sliding = contact_force(0.001, normal, np.array([0.2, 0.0, 0.0]), PARAMETERS)
    assert sliding[0] < 0.0 and abs(sliding[0]) == pytest.approx(PARAMETERS.friction * sliding[2], rel=1e-4)
    slow = contact_force(0.001, normal, np.array([1e-6, 0.0, 0.0]), PARAMETERS)
    assert abs(slow[0]) < 1e-2 * PARAMETERS.friction * slow[2]  # continuous at zero slip


def test_bad_contact_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="contact_stiffness"):
        ContactParameters(stiffness=0.0).validate()
    with pytest.raises(ValueError, match="contact_friction"):
        ContactParameters(friction=-0.1).validate()


def target_at_the_tool(servicer, target, closing_speed: float, gap: float = 0.005, **contact) -> Simulator:
    """The arm unfolded at rest; the target's bus face ``gap`` beyond the tool along its z, closing in."""
    sim = Simulator(servicer, target, SimulatorConfig(contact=ContactParameters(**contact)))
    sim.set_state(THETA_1.copy())
    tool = sim.tool_pose()
    x = tool.rotation[:, 2]
    y = np.cross([0.0, 0.0, 1.0], x)
    y /= np.linalg.norm(y)
    rotation = np.column_stack([x, y, np.cross(x, y)])
    half = target.obstacles[0].shape.halfSide[0]
    omega = np.radians([0.0, 0.0, 3.0])
    sim.set_target(tool.translation + half * x, rotation, -closing_speed * x, omega)
    closest = sim.contact_monitor.check(sim.model, sim.data, sim.q, sim.target_pose()).min_distance
    sim.set_target(tool.translation + (half + gap - closest) * x, rotation, -closing_speed * x, omega)
    return sim


def fly(sim: Simulator, periods: int, torque: np.ndarray | None = None) -> tuple[list[float], dict[str, float]]:
    """Periods of control (10 ms); the deepest contact of each period, and the deepest of each pair."""
    depths: list[float] = []
    deepest: dict[str, float] = {}
    steps = round(0.01 / sim.config.physics_dt)
    for _ in range(periods):
        sim.apply_command(np.zeros(7) if torque is None else torque)
        sim.step(steps)
        depths.append(max((c.depth for c in sim.period_contacts.values()), default=0.0))
        for pair, contact in sim.period_contacts.items():
            deepest[pair] = max(deepest.get(pair, 0.0), contact.depth)
    return depths, deepest


def test_the_total_momentum_is_unchanged_through_contacts(servicer, target) -> None:
    """A tumbling 200-kg target hitting the gripper at 0.5 m/s: it throws the arm back into its own bus;
    servicer + target keep their total linear and angular momentum (world origin) to 1e-9 relative."""
    sim = target_at_the_tool(servicer, target, 0.5)
    before = sim.total_momentum()
    _, deepest = fly(sim, 200)
    assert {"gripper/target_bus", "base/gripper"} <= set(deepest)  # the premise: target-arm and arm-bus contacts
    after = sim.total_momentum()
    assert np.linalg.norm(after - before) <= 1e-9 * np.linalg.norm(before), (before, after)
    assert np.linalg.norm(sim.servicer_momentum()) > 1.0  # the arm and base took momentum from the target


@pytest.mark.parametrize("speed", [0.01, 0.1, 0.5])
def test_an_impact_at_the_1_khz_step_is_stable_and_never_gains_energy(servicer, target, speed: float) -> None:
    """The stiffest pair (the light gripper against the heavy bus): it bounces off with less energy than it
    came in with (Hunt–Crossley dissipates), a few millimetres deep, and as deep as with a ten times finer
    step to 2 % (the explicit contact impulse converges at first order)."""
    sim = target_at_the_tool(servicer, target, speed)
    energy = sim.kinetic_energy()
    depths, deepest = fly(sim, 200)
    assert deepest["gripper/target_bus"] > 0.0 and depths[-1] == 0.0  # it touched, and it is apart again
    assert sim.kinetic_energy() <= energy
    assert max(depths) < 0.01
    fine = target_at_the_tool(servicer, target, speed)
    fine.config.physics_dt = 0.0001
    _, fine_deepest = fly(fine, 200)
    assert deepest["gripper/target_bus"] == pytest.approx(fine_deepest["gripper/target_bus"], rel=0.02)


def test_the_friction_impulse_at_most_stops_the_slip() -> None:
    """Explicit regularised friction on a light link would overshoot (a damper of gain μ f_n / v_s): capped."""
    normal, slip = np.array([0.0, 0.0, 1.0]), np.array([1e-4, 0.0, 0.0])  # 0.1 mm/s: inside the regularisation
    force = contact_force(0.001, normal, slip, PARAMETERS)
    inverse_mass, dt = 1.0 / 1.4, 0.001  # the tool's lightest direction, 1.4 kg
    assert abs(force[0]) * dt * inverse_mass > abs(slip[0])  # the premise: uncapped, it reverses the slip
    capped = limit_friction(force, normal, slip, inverse_mass, dt)
    assert capped[0] == pytest.approx(-slip[0] / (dt * inverse_mass)) and capped[2] == force[2]
    sliding = np.array([0.2, 0.0, 0.0])  # fast: Coulomb's μ f_n stops no slip in one step, left as it is
    coulomb = contact_force(0.001, normal, sliding, PARAMETERS)
    assert np.array_equal(limit_friction(coulomb, normal, sliding, inverse_mass, dt), coulomb)


def test_hunt_crossley_dissipation_takes_the_energy_of_an_impact(servicer, target) -> None:
    energies = []
    for dissipation in (0.0, 0.5):
        sim = target_at_the_tool(servicer, target, 0.1, dissipation=dissipation)
        fly(sim, 200)
        energies.append(sim.kinetic_energy())
    assert energies[1] < energies[0]


def test_far_from_every_pair_contact_physics_changes_nothing(servicer, target) -> None:
    """With no pair touching, the servicer's run is bit for bit the run without contact physics
    (the target's attitude to 1e-12: while a self-collision pair is within the gate, it is stepped per
    physics step instead of once a period, which RKMK4 repeats to round-off)."""
    runs = []
    for contact in (None, PARAMETERS):
        sim = Simulator(servicer, target, SimulatorConfig(contact=contact))
        sim.set_state(THETA_1.copy())
        sim.set_target(np.array([0.0, 3.0, 1.0]), np.eye(3), np.zeros(3), np.radians([1.0, 2.0, 0.5]))
        torque = np.array([0.5, -0.5, 0.2, 0.2, 0.1, 0.1, 0.05])
        for _ in range(100):
            sim.apply_command(torque)
            sim.step(10)
        assert not sim.period_contacts
        runs.append((sim.q.copy(), sim.v.copy(), sim.target.rotation.copy()))
    (q, v, rotation), (q_contact, v_contact, rotation_contact) = runs
    assert np.array_equal(q, q_contact) and np.array_equal(v, v_contact)
    assert np.abs(rotation - rotation_contact).max() < 1e-12


def test_the_contact_skin_feels_each_servicer_body_above_its_threshold_the_largest_first() -> None:
    def touch(a: str, b: str, newtons: float) -> Contact:
        return Contact(a, b, 1e-4, np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([newtons, 0.0, 0.0]))

    felt = contact_sensors([touch("gripper", "target_bus", 3.0), touch("link_2", "target_panel_left", 0.1),
                            touch("link_4", "target_bus", 8.0), touch("gripper", "target_panel_left", 5.0),
                            touch("link_1", "link_6", 1.0)], threshold_n=0.2)  # fmt: skip
    assert felt == (("link_4", 8.0), ("gripper", 5.0), ("link_1", 1.0), ("link_6", 1.0))  # link_2's 0.1 N: unfelt
    assert contact_sensors([], 0.2) == ()
