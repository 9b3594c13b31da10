"""The servicer's dynamics: conservation laws, integration accuracy, limits, flying modes, the grasp."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from unfolding import DURATION, THETA_0, THETA_1, unfolding_torque

from racoon_dynamics.simulator import FlyingMode, Simulator, SimulatorConfig

CONTROL_STEPS = 10  # 100 Hz control, 1 kHz physics


def make(servicer, target, **config) -> Simulator:
    sim = Simulator(servicer, target, SimulatorConfig(**config))
    sim.set_state(THETA_0.copy())
    return sim


def test_momentum_stays_zero_over_60_s_of_unfolding_and_random_torques(servicer, target) -> None:
    sim = make(servicer, target)
    rng = np.random.default_rng(3)
    worst_linear = worst_angular = 0.0
    for period in range(6000):
        t = period * 0.01
        if t < DURATION + 1.0:
            torque = unfolding_torque(sim.model, sim.data, sim.q, sim.v, t)
        else:
            torque = rng.uniform(-1.0, 1.0, 7) * servicer.torque_limit
        sim.apply_command(torque)
        sim.step(CONTROL_STEPS)
        momentum = sim.servicer_momentum()
        worst_linear = max(worst_linear, float(np.abs(momentum[:3]).max()))
        worst_angular = max(worst_angular, float(np.abs(momentum[3:]).max()))
        if period == int(DURATION / 0.01) + 50:  # the unfolding reached θ1
            assert np.allclose(sim.joint_position, THETA_1, atol=2e-3)
    assert worst_linear < 1e-6 and worst_angular < 1e-6, (worst_linear, worst_angular)
    assert sim.joint_limit_hits > 0  # random torques drove joints into their stops too


def test_kinetic_energy_is_conserved_with_zero_torque(servicer, target) -> None:
    sim = make(servicer, target)
    start = np.array([0.3, -1.0, 0.2, 1.0, -0.4, 0.5, 0.1])
    sim.set_state(start, np.array([0.02, 0.03, -0.02, 0.03, 0.01, -0.02, 0.03]))
    sim.apply_command(np.zeros(7))
    energy = sim.kinetic_energy() - sim.target_body.kinetic_energy(sim.target)
    assert energy > 1e-4
    worst = 0.0
    for _ in range(600):  # 60 s
        sim.step(100)
        worst = max(worst, abs(sim.kinetic_energy() - sim.target_body.kinetic_energy(sim.target) - energy) / energy)
    assert worst < 1e-7, worst
    assert sim.joint_limit_hits == 0


def test_rk4_at_1_khz_matches_a_four_times_finer_solution(servicer, target) -> None:
    coarse, fine = make(servicer, target), make(servicer, target, physics_dt=0.00025)
    torque = np.array([0.05, 0.2, 0.0, 0.1, 0.0, 0.01, 0.0])  # stays clear of the joint stops
    for sim, steps in ((coarse, 2000), (fine, 8000)):
        sim.apply_command(torque)
        sim.step(steps)
        assert sim.joint_limit_hits == 0
    assert np.abs(coarse.joint_position - fine.joint_position).max() < 1e-9
    assert np.abs(coarse.q[:7] - fine.q[:7]).max() < 1e-9
    assert coarse.time == pytest.approx(2.0) and fine.time == pytest.approx(2.0)


def test_the_arm_moves_and_the_base_reacts(servicer, target) -> None:
    sim = make(servicer, target)
    sim.apply_command(np.array([0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    sim.step(500)
    assert sim.joint_velocity[1] > 0.1  # joint 2 accelerates in the torque's direction
    assert abs(sim.v[4]) > 1e-4  # the base pitches back: action and reaction about y
    assert np.sign(sim.v[4]) == -np.sign(sim.joint_velocity[1])


def test_torques_saturate_at_the_limits_with_a_flag(servicer, target) -> None:
    sim = make(servicer, target)
    applied = sim.apply_command(np.array([9.0, -1.0, 0.0, -3.0, 0.0, 0.0, 0.6]))
    assert applied.joint_torque.tolist() == [5.0, -1.0, 0.0, -2.2, 0.0, 0.0, 0.5]
    assert applied.saturated.tolist() == [True, False, False, True, False, False, True]


def test_joint_stops_hold_and_keep_the_momentum(servicer, target) -> None:
    sim = make(servicer, target)
    sim.apply_command(np.array([0.0, -5.0, 0.0, 0.0, 0.0, 0.0, 0.0]))  # push joint 2 into −120°
    for _ in range(300):
        sim.step(CONTROL_STEPS)
        assert sim.joint_position[1] >= servicer.position_lower[1] - 1e-12
    assert sim.joint_position[1] == pytest.approx(servicer.position_lower[1])
    assert abs(sim.joint_velocity[1]) < 1e-6
    assert np.abs(sim.servicer_momentum()).max() < 1e-9


def test_flying_modes_filter_the_base_wrench(servicer, target) -> None:
    wrench = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.5])
    floating = make(servicer, target, flying_mode=FlyingMode.FREE_FLOATING)
    assert not np.any(floating.apply_command(np.zeros(7), wrench).base_wrench)
    flying = make(servicer, target, flying_mode=FlyingMode.FREE_FLYING)
    assert flying.apply_command(np.zeros(7), wrench).base_wrench.tolist() == [0, 0, 0, 0, 0, 0.5]
    flying.step(1000)  # 1 s of 0.5 N·m about the base z axis (which stays aligned: arm at rest)
    momentum = flying.servicer_momentum()
    assert momentum[5] == pytest.approx(0.5, rel=1e-6)
    assert np.abs(momentum[:3]).max() < 1e-9
    auto = make(servicer, target, flying_mode=FlyingMode.AUTO_FLYING, base_force_limit=1.0)
    assert auto.apply_command(np.zeros(7), wrench).base_wrench[0] == 1.0  # saturated at the limit
    auto.step(1000)
    assert auto.servicer_momentum()[0] == pytest.approx(1.0, rel=1e-6)  # 1 N for 1 s


def place_target_at_tool(sim: Simulator, offset: np.ndarray, omega_world: np.ndarray) -> None:
    """Put the target so that its capture point sits at the tool frame (plus ``offset``), co-moving."""
    tool = sim.tool_pose()
    capture = pin.SE3(tool.rotation, tool.translation + offset)
    pose = capture * sim.target_model.capture_point.inverse()
    twist = sim.tool_twist_world()
    velocity = twist[:3] + np.cross(twist[3:], pose.translation - tool.translation)
    sim.set_target(pose.translation, pose.rotation, velocity, omega_world)


def test_a_grasp_within_tolerance_attaches_and_conserves_momentum(servicer, target) -> None:
    sim = make(servicer, target)
    sim.set_state(THETA_1.copy(), np.array([0.0, 0.01, 0.0, -0.01, 0.0, 0.0, 0.0]))
    place_target_at_tool(sim, np.array([0.003, 0.0, 0.0]), np.radians([0.5, -0.5, 0.8]))
    before = sim.total_momentum()
    result = sim.close_gripper()
    assert result.captured, result.reason
    assert sim.attached
    after = sim.total_momentum()
    assert np.linalg.norm(after - before) <= 1e-9 * max(np.linalg.norm(before), 1e-12), (before, after)
    # Integrating as one body: momentum kept, and the target rides on the tool.
    relative = sim.tool_pose().actInv(sim.capture_point_pose())
    sim.apply_command(np.array([0.0, 1.0, 0.0, -1.0, 0.0, 0.3, 0.0]))
    sim.step(2000)
    assert np.linalg.norm(sim.total_momentum() - after) < 1e-9
    assert np.allclose(sim.tool_pose().actInv(sim.capture_point_pose()).homogeneous, relative.homogeneous, atol=1e-9)
    sim.open_gripper()
    assert not sim.attached
    assert np.linalg.norm(sim.total_momentum() - after) < 1e-9  # release is momentum-neutral too


def test_a_grasp_outside_tolerance_fails_and_attaches_nothing(servicer, target) -> None:
    sim = make(servicer, target)
    sim.set_state(THETA_1.copy())
    place_target_at_tool(sim, np.array([0.05, 0.0, 0.0]), np.zeros(3))
    result = sim.close_gripper()
    assert not result.captured
    assert "position error 0.0500 m > 0.01 m" in result.reason
    assert not sim.attached and sim.gripper == 1
    fast = make(servicer, target)
    fast.set_state(THETA_1.copy())
    place_target_at_tool(fast, np.zeros(3), np.radians([0.0, 0.0, 10.0]))
    result = fast.close_gripper()
    assert not result.captured and "relative rate" in result.reason


def test_snapshot_and_restore_reproduce_a_run(servicer, target) -> None:
    sim = make(servicer, target)
    snapshot = sim.snapshot()
    torque = np.array([1.0, -1.0, 0.5, 0.5, 0.2, -0.2, 0.1])
    sim.apply_command(torque)
    sim.step(300)
    first = sim.q.copy()
    sim.restore(snapshot)
    sim.apply_command(torque)
    sim.step(300)
    assert np.array_equal(sim.q, first)
