"""The predictive display against the simulator's truth: it beats the delayed frame, and its error
shrinks toward zero as the delay does."""

from __future__ import annotations

import numpy as np
import pytest

from racoon_dynamics.commands import ValidCommand
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_mcc.prediction import DelayedState, PredictiveDisplay
from racoon_obdh import amm
from racoon_obdh.onboard import OnboardComputer, Readings

DEFAULT_DOWNLINK_S = 0.27  # the relay's fixed mode, one way


@pytest.fixture(scope="module")
def recording() -> list[tuple[float, DelayedState, np.ndarray]]:
    """Every period of the approach and the tracking: the state, the torque commanded for it, the tool."""
    core = DynamicsCore(DynamicsConfig(flying_mode="free_flying"))
    sim = core.simulator
    computer = OnboardComputer(core.servicer, core.target)
    result = core.advance_period()
    computer.start(sim.time)
    frames = []
    while sim.time < 7.0 and computer.mission.state != amm.CAPTURE:
        readings = Readings(result.joints.position, result.joints.velocity, result.attitude.rotation,
                            result.attitude.rate_body, None if result.navigation is None else
                            result.navigation.pose_in_base, sim.attached)  # fmt: skip
        command, _ = computer.step(sim.time, readings)
        torque = np.clip(command.joint_torque, -core.servicer.torque_limit, core.servicer.torque_limit)
        state = DelayedState(sim.base_pose().copy(), sim.joint_position.copy(), sim.joint_velocity.copy(), torque,
                             sim.target_pose().copy(), sim.target_twist_world().copy())  # fmt: skip
        frames.append((sim.time, state, sim.tool_pose().translation.copy()))
        core.receive_command(ValidCommand(command.joint_torque, command.gripper, command.base_wrench))
        result = core.advance_period()
    return frames


def prediction_errors(recording, delay_s: float) -> tuple[float, float]:
    """(predicted, delayed-frame) tool position error against the truth, RMS over the run [m]."""
    core = DynamicsCore(DynamicsConfig())
    display = PredictiveDisplay(core.servicer, core.target)
    lag = round(delay_s / 0.01)
    predicted, delayed = [], []
    for index in range(lag + 100, len(recording), 25):
        _, state, _ = recording[index - lag]
        truth = recording[index][2]
        predicted.append(np.linalg.norm(display.predict_present(state, delay_s).tool_pose.translation - truth))
        delayed.append(np.linalg.norm(recording[index - lag][2] - truth))
    return float(np.sqrt(np.mean(np.square(predicted)))), float(np.sqrt(np.mean(np.square(delayed))))


def test_the_prediction_beats_the_delayed_frame_on_the_default_link(recording) -> None:
    predicted, delayed = prediction_errors(recording, DEFAULT_DOWNLINK_S)
    print(f"default link ({DEFAULT_DOWNLINK_S} s): predicted {predicted * 1000:.2f} mm rms, "
          f"delayed frame {delayed * 1000:.2f} mm rms")  # fmt: skip
    assert predicted < 0.5 * delayed


def test_the_error_shrinks_toward_zero_with_the_delay(recording) -> None:
    errors = [prediction_errors(recording, delay)[0] for delay in (0.54, 0.27, 0.1, 0.03, 0.0)]
    assert errors == sorted(errors, reverse=True)
    assert errors[-1] < 1e-9  # no delay: the frame is the present
    assert errors[-2] < 0.1 * errors[0]
