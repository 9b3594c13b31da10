"""The generalized Jacobian (eq. 5.6) against the motion the racoon_dynamics core produces."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.models import load_servicer, load_target
from racoon_dynamics.simulator import Simulator
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics

THETA_0 = np.array([0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def servicer():
    return load_servicer()


def test_the_gjm_predicts_the_simulated_tool_twist_at_zero_momentum(servicer) -> None:
    sim = Simulator(servicer, load_target())
    sim.set_state(THETA_0.copy(), np.array([0.1, 0.3, -0.2, 0.4, 0.1, -0.3, 0.2]))
    kinematics = ServicerKinematics(servicer)
    torque = np.array([0.5, 1.0, -0.3, 0.8, 0.1, -0.2, 0.05])
    for _ in range(20):
        sim.apply_command(torque)
        sim.step(50)
        assert np.abs(sim.servicer_momentum()).max() < 1e-10
        kinematics.update(sim.q)
        predicted = kinematics.tool_jacobian() @ sim.joint_velocity
        assert np.allclose(predicted, sim.tool_twist_world(), atol=1e-10)
        held = kinematics.tool_jacobian(generalized=False) @ sim.joint_velocity
        assert np.abs(held - sim.tool_twist_world()).max() > 1e-4  # the base reaction matters


def test_the_base_map_gives_zero_momentum(servicer) -> None:
    kinematics = ServicerKinematics(servicer)
    q = pin.neutral(servicer.model)
    q[7:] = [0.3, 0.5, -0.2, 1.0, 0.1, -0.4, 0.2]
    kinematics.update(q)
    rates = np.array([0.2, -0.1, 0.3, 0.1, 0.0, 0.2, -0.1])
    v = np.concatenate([kinematics.base_velocity_map @ rates, rates])
    data = servicer.model.createData()
    momentum = pin.computeCentroidalMomentum(servicer.model, data, q, v)
    assert np.abs(momentum.linear).max() < 1e-12 and np.abs(momentum.angular).max() < 1e-12


def test_point_jacobian_of_the_tool_frame_origin_matches_the_tool_jacobian(servicer) -> None:
    kinematics = ServicerKinematics(servicer)
    q = pin.neutral(servicer.model)
    q[7:] = [0.1, 0.7, 0.0, 1.2, 0.0, -0.5, 0.0]
    kinematics.update(q)
    tool = kinematics.tool_pose().translation
    point = kinematics.point_jacobian(servicer.last_joint_id, tool)
    assert np.allclose(point, kinematics.tool_jacobian()[:3], atol=1e-12)
