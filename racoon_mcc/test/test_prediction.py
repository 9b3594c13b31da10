"""The predictive display against the simulator's truth: it beats the delayed frame, and its error
shrinks toward zero as the delay does."""

from __future__ import annotations

import numpy as np
import pytest

from racoon_bringup.runner import MissionRunner
from racoon_bringup.scenario import load
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_mcc.prediction import DelayedState, PredictiveDisplay
from racoon_obdh import amm

DEFAULT_DOWNLINK_S = 0.27  # the relay's fixed mode, one way


@pytest.fixture(scope="module")
def recording() -> list[tuple[float, DelayedState, np.ndarray]]:
    """Every period of the approach and the tracking (the in-process runner, racoon_bringup.runner): the state,
    the torque applied from it, the tool."""
    run = MissionRunner(load("capture"), 0.0)
    sim = run.simulator
    frames = []
    while sim.time < 7.0 and run.computer.mission.state != amm.CAPTURE:
        t, tool = sim.time, sim.tool_pose().translation.copy()
        moving = (sim.base_pose().copy(), sim.joint_position.copy(), sim.joint_velocity.copy())
        target = (sim.target_pose().copy(), sim.target_twist_world().copy())
        run.step()
        frames.append((t, DelayedState(*moving, sim.applied.joint_torque.copy(), *target), tool))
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
