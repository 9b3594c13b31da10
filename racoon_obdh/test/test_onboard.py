"""The OBDH's period loop on the simulator, no ROS: from the folded arm to the grasp of the tumbling target."""

from __future__ import annotations

import numpy as np
import pytest

from racoon_dynamics.commands import ValidCommand
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_obdh import amm
from racoon_obdh.onboard import OnboardComputer, Readings


@pytest.fixture(scope="module")
def mission():
    core = DynamicsCore(DynamicsConfig(flying_mode="free_flying"))  # base torque for the stabilisation
    computer = OnboardComputer(core.servicer, core.target)
    sim = core.simulator
    result = core.advance_period()
    computer.start(0.0)
    grasp = None
    saturated = 0
    min_distance = np.inf
    while sim.time < 40.0 and not (grasp is not None and computer.mission.state == amm.STABILISATION):
        readings = Readings(
            result.joints.position, result.joints.velocity, result.attitude.rotation, result.attitude.rate_body,
            None if result.navigation is None else result.navigation.pose_in_base, sim.attached,
        )  # fmt: skip
        command, _ = computer.step(sim.time, readings)
        core.receive_command(ValidCommand(command.joint_torque, command.gripper, command.base_wrench))
        result = core.advance_period()
        saturated += int(np.any(sim.applied.saturated))
        min_distance = min(min_distance, result.collisions.min_distance)
        grasp = result.grasp if result.grasp is not None and result.grasp.captured else grasp
    return computer, grasp, saturated, min_distance, sim


def test_the_mission_runs_approach_align_close_in_and_captures(mission) -> None:
    computer, grasp, _, _, sim = mission
    states = [t.target for t in computer.mission.history]
    assert states[:5] == [amm.APPROACH, amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE, amm.STABILISATION]
    assert all(t.reason for t in computer.mission.history)
    assert sim.attached and grasp is not None


def test_the_grasp_meets_the_capture_tolerances_from_estimated_state(mission) -> None:
    _, grasp, _, _, _ = mission
    # Measured by the simulator (ground truth) while the OBDH saw only noisy, dropping sensors.
    assert grasp.position_error_m <= 0.005
    assert grasp.orientation_error_deg <= 1.0
    assert grasp.relative_speed_mps <= 0.005


def test_no_torque_saturation_and_no_contact(mission) -> None:
    _, _, saturated, min_distance, _ = mission
    assert saturated == 0  # the NMPC kept every request inside the limits
    assert min_distance >= 0.02  # d_uf: links, servicer bus, target bus and panels never closer
