"""Collision monitoring: distances agree with coal, contacts are flagged, a held target is exempt."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from unfolding import THETA_0, THETA_1

from racoon_dynamics.collision import CollisionMonitor
from racoon_dynamics.simulator import Simulator


@pytest.fixture
def sim(servicer, target) -> Simulator:
    simulator = Simulator(servicer, target)
    simulator.set_state(THETA_0.copy())
    simulator.set_target(
        np.array([-1.0, 0.0, 2.35]), pin.rpy.rpyToMatrix(0, np.radians(-147), 0), np.zeros(3), np.zeros(3)
    )
    return simulator


def test_the_folded_arm_is_clear_of_everything(sim, servicer, target) -> None:
    report = CollisionMonitor(servicer, target).check(sim.model, sim.data, sim.q, sim.target_pose())
    assert not report.contact
    assert report.min_distance > 0.05
    names = {(p.name_a, p.name_b) for p in report.pairs}
    assert ("link_1", "link_4") in names and ("link_1", "link_2") not in names  # adjacent links skipped
    assert ("base", "link_2") in names and ("base", "link_1") not in names  # link 1 sits on the bus
    assert ("gripper", "target_panel_left") in names and ("base", "target_bus") in names


def test_the_target_clearance_is_the_closest_pair_with_the_target(sim, servicer, target) -> None:
    """The folded arm's closest pair is its own (link 5 and the gripper); the target's clearance leaves it out."""
    report = CollisionMonitor(servicer, target).check(sim.model, sim.data, sim.q, sim.target_pose())
    with_target = [p.distance for p in report.pairs if p.name_a.startswith("target") or p.name_b.startswith("target")]
    assert len(with_target) == sum(p.name_b.startswith("target") for p in report.pairs) > 0
    assert report.target_distance == min(with_target)
    assert not report.closest.name_b.startswith("target") and report.target_distance > report.min_distance


def test_a_distance_matches_coal_directly(sim, servicer, target) -> None:
    report = CollisionMonitor(servicer, target).check(sim.model, sim.data, sim.q, sim.target_pose())
    pair = next(p for p in report.pairs if (p.name_a, p.name_b) == ("gripper", "target_bus"))
    pin.forwardKinematics(sim.model, sim.data, sim.q)
    palm = servicer.geometry.geometryObjects[servicer.link_geometry_ids["gripper"]]
    palm_pose = sim.data.oMi[palm.parentJoint] * palm.placement
    bus = next(o for o in target.obstacles if o.name == "target")
    bus_pose = sim.target_pose() * bus.placement
    result = coal.DistanceResult()
    palm_transform = coal.Transform3s(palm_pose.rotation, palm_pose.translation)
    bus_transform = coal.Transform3s(bus_pose.rotation, bus_pose.translation)
    coal.distance(palm.geometry, palm_transform, bus.shape, bus_transform, coal.DistanceRequest(), result)
    assert pair.distance == pytest.approx(result.min_distance, abs=1e-9)
    assert np.linalg.norm(pair.point_a - pair.point_b) == pytest.approx(pair.distance, abs=1e-6)


def test_a_target_on_the_arm_is_a_contact(sim, servicer, target) -> None:
    sim.set_state(THETA_1.copy())
    tool = sim.tool_pose()
    monitor = CollisionMonitor(servicer, target)
    report = monitor.check(sim.model, sim.data, sim.q, pin.SE3(np.eye(3), tool.translation))  # bus around the tool
    assert report.contact
    contacts = {(p.name_a, p.name_b) for p in report.contacts}
    assert ("gripper", "target_bus") in contacts
    assert report.min_distance < 0.0  # a penetration depth


def test_a_held_target_does_not_collide_with_the_hand_holding_it(sim, servicer, target) -> None:
    monitor = CollisionMonitor(servicer, target)
    tool = sim.tool_pose()
    pin.forwardKinematics(sim.model, sim.data, sim.q)
    joint_pose = sim.data.oMi[servicer.last_joint_id]
    attachment = joint_pose.actInv(tool * target.capture_point.inverse())
    monitor.set_target_held(attachment)
    report = monitor.check(sim.model, sim.data, sim.q, None)
    names = {(p.name_a, p.name_b) for p in report.pairs}
    assert ("gripper", "target_bus") not in names and ("link_7", "target_bus") not in names
    assert ("link_3", "target_bus") in names and ("base", "target_panel_left") in names
    assert not report.contact
    monitor.set_target_held(None)
    assert ("gripper", "target_bus") in monitor.pair_names


def test_a_stale_report_refuses_to_be_read(sim, servicer, target) -> None:
    monitor = CollisionMonitor(servicer, target)
    first = monitor.check(sim.model, sim.data, sim.q, sim.target_pose())
    moved = sim.q.copy()
    moved[-1] += 0.1
    monitor.check(sim.model, sim.data, moved, sim.target_pose())
    assert first.min_distance > 0  # read at check time: still fine
    with pytest.raises(RuntimeError, match="after the monitor's next check"):
        _ = first.pairs


def test_the_same_state_checked_again_is_answered_from_the_last_check(sim, servicer, target) -> None:
    monitor = CollisionMonitor(servicer, target)
    first = monitor.check(sim.model, sim.data, sim.q, sim.target_pose())
    again = monitor.check(sim.model, sim.data, sim.q.copy(), sim.target_pose())
    assert monitor.generation == 1  # not computed again: the earlier report stays readable
    assert np.array_equal(first.distances, again.distances) and again.closest_index == first.closest_index
    turned = sim.target_pose() * pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3), np.zeros(3))
    fresh = CollisionMonitor(servicer, target).check(sim.model, sim.data, sim.q, turned)
    moved = monitor.check(sim.model, sim.data, sim.q, turned)  # the target elsewhere: a new check
    assert monitor.generation == 2  # (coal's GJK, warm-started from the last check, agrees to round-off)
    assert np.allclose(moved.distances, fresh.distances, rtol=0.0, atol=1e-9)
