"""The predictive display's core (thesis §1.2.3: run-time state prediction for time-delayed operation).

Telemetry reaches the ground one downlink delay old. ``predict_present`` forward-simulates the
robot from that delayed state over the delay with the same model the lab simulates
(racoon_dynamics.simulator: the free-floating multibody dynamics at 1 kHz), holding the joint
torques the OBDH reported it commanded (zero-order hold), and carries the target's estimated
motion forward torque-free. The operator sees the predicted present beside the delayed frame.

What it cannot know — a command the OBDH computes in the interval from states the ground has not
seen yet — is the prediction's error; it vanishes as the delay goes to zero
(racoon_mcc/test/test_prediction.py measures it for the default link).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_dynamics.models import ServicerModel, TargetModel
from racoon_dynamics.simulator import Simulator, SimulatorConfig


@dataclass(frozen=True)
class DelayedState:
    """What a telemetry frame says, at its stamp."""

    base_pose: pin.SE3
    joint_position: np.ndarray
    joint_velocity: np.ndarray
    joint_torque: np.ndarray  # as commanded for the period
    target_pose: pin.SE3 | None = None
    target_twist: np.ndarray | None = None  # [v, ω] world


@dataclass(frozen=True)
class Prediction:
    base_pose: pin.SE3
    tool_pose: pin.SE3
    joint_position: np.ndarray
    target_pose: pin.SE3 | None


class PredictiveDisplay:
    def __init__(self, servicer: ServicerModel, target: TargetModel, physics_rate_hz: float = 1000.0) -> None:
        self.simulator = Simulator(servicer, target, SimulatorConfig(physics_dt=1.0 / physics_rate_hz))
        self.physics_rate_hz = physics_rate_hz

    def predict_present(self, state: DelayedState, delay_s: float) -> Prediction:
        """The state ``delay_s`` after the frame's stamp (zero momentum: the base follows the arm)."""
        sim = self.simulator
        sim.set_state(state.joint_position, state.joint_velocity, base_pose=state.base_pose)
        if state.target_pose is not None and state.target_twist is not None:
            sim.set_target(state.target_pose.translation, state.target_pose.rotation, state.target_twist[:3],
                           state.target_twist[3:])  # fmt: skip
        sim.apply_command(state.joint_torque)
        steps = round(max(delay_s, 0.0) * self.physics_rate_hz)
        if steps:
            sim.step(steps)
        target = None if state.target_pose is None else sim.target_pose()
        return Prediction(sim.base_pose().copy(), sim.tool_pose().copy(), sim.joint_position.copy(), target)
