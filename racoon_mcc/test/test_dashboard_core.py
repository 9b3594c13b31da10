"""The dashboard's core, logged to an .rrd and read back with rerun's own reader."""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import rerun as rr

from racoon_common.rotations import quaternion_of
from racoon_dynamics.collision import CollisionMonitor
from racoon_dynamics.core import DynamicsConfig, DynamicsCore
from racoon_mcc.dashboard import Dashboard, TelemetryFrame, read_recording, shape_archetype
from racoon_mcc.prediction import DelayedState, PredictiveDisplay


@pytest.fixture(scope="module")
def core() -> DynamicsCore:
    return DynamicsCore(DynamicsConfig())


def frame_at(core: DynamicsCore, stamp: float, target_pose: pin.SE3 | None = None) -> TelemetryFrame:
    sim = core.simulator
    target = sim.target_pose() if target_pose is None else target_pose
    state = DelayedState(sim.base_pose(), sim.joint_position.copy(), sim.joint_velocity.copy(),
                         np.array([0.1, -0.2, 0, 0, 0, 0, 0]), target, np.zeros(6))  # fmt: skip
    capture = target * core.target.capture_point
    return TelemetryFrame(stamp, state, sim.tool_pose(), capture, False, 0.3, 0.2, 0.4, np.ones((20, 3)))


def open_dashboard(core: DynamicsCore, path: Path, **options: object) -> tuple[rr.RecordingStream, Dashboard]:
    recording = rr.RecordingStream("racoon_test_dashboard")
    recording.set_sinks(rr.FileSink(str(path)))
    dashboard = Dashboard(recording, core.servicer, core.target, **options)
    dashboard.log_scene()
    return recording, dashboard


def close(recording: rr.RecordingStream) -> None:
    recording.flush(timeout_sec=10.0)
    recording.disconnect()


def test_shapes_are_placed_by_the_kinematics_of_the_frame(core: DynamicsCore, tmp_path: Path) -> None:
    recording, dashboard = open_dashboard(core, tmp_path / "scene.rrd")
    dashboard.telemetry(frame_at(core, 1.25), age_s=0.27)
    dashboard.flush()
    close(recording)
    rows = read_recording(tmp_path / "scene.rrd")
    placed = [r for r in rows["/world/servicer/link_4_0"] if r["sim"] is not None]
    assert len(placed) == 1 and placed[0]["sim"] == pytest.approx(1.25)
    # The expected placement, from Pinocchio directly: link 4's cylinder on joint 4.
    sim = core.simulator
    data = core.servicer.model.createData()
    q = np.concatenate([sim.base_pose().translation, quaternion_of(sim.base_pose().rotation).coeffs(),
                        sim.joint_position])  # fmt: skip
    pin.forwardKinematics(core.servicer.model, data, q)
    obj = next(o for o in dashboard.visual.geometryObjects if o.name == "link_4_0")
    expected = data.oMi[obj.parentJoint] * obj.placement
    np.testing.assert_allclose(placed[0]["Transform3D:translation"][0], expected.translation, atol=1e-6)
    torque = [r["Scalars:scalars"] for r in rows["/hud/torque"] if r["sim"] is not None]
    np.testing.assert_allclose(torque[0], np.abs([0.1, -0.2, 0, 0, 0, 0, 0]) / core.servicer.torque_limit, rtol=1e-6)
    assert rows["/world/nmpc/predicted_path"] and "/world/predicted/arm" not in rows  # no predictor given


def test_scalars_wait_for_their_batch(core: DynamicsCore, tmp_path: Path) -> None:
    recording, dashboard = open_dashboard(core, tmp_path / "batch.rrd", batch_frames=3)
    for index in range(2):
        dashboard.telemetry(frame_at(core, 0.1 * index), age_s=0.0)
    recording.flush(timeout_sec=10.0)
    assert "/hud/controller/solve_time_ms" not in read_recording(tmp_path / "batch.rrd")  # buffered, not yet sent
    dashboard.telemetry(frame_at(core, 0.2), age_s=0.0)  # the third frame sends the batch
    close(recording)
    rows = read_recording(tmp_path / "batch.rrd")["/hud/controller/solve_time_ms"]
    assert [round(r["sim"], 6) for r in rows] == [0.0, 0.1, 0.2]
    with pytest.raises(ValueError, match="batch_frames"):
        Dashboard(recording, core.servicer, core.target, batch_frames=0)


def test_near_collision_and_link_alarms_and_the_telecommand_log(core: DynamicsCore, tmp_path: Path) -> None:
    recording, dashboard = open_dashboard(core, tmp_path / "events.rrd", prediction=PredictiveDisplay(
        core.servicer, core.target, 250.0))  # fmt: skip
    # Slide the target's bus towards the tool until some pair is 20-40 mm apart (coal decides which).
    monitor = CollisionMonitor(core.servicer, core.target)
    sim = core.simulator
    tool = sim.tool_pose()
    for offset in np.arange(1.2, 0.4, -0.002):
        near = pin.SE3(np.eye(3), tool.translation + tool.rotation[:, 2] * offset)
        data = core.servicer.model.createData()
        q = np.concatenate([sim.base_pose().translation, quaternion_of(sim.base_pose().rotation).coeffs(),
                            sim.joint_position])  # fmt: skip
        closest = monitor.check(core.servicer.model, data, q, near).closest
        if 0.02 < closest.distance < 0.04:
            break
    else:
        pytest.fail("no offset brought the target within 20-40 mm of the arm")
    dashboard.link(0.0, True, 0.27, -1.0)
    dashboard.telemetry(frame_at(core, 0.5, near), age_s=0.27)
    dashboard.telemetry(frame_at(core, 0.6), age_s=0.27)  # back to the scenario's distant target
    dashboard.link(0.7, False, 0.27, 12.0)
    dashboard.link(0.8, True, 0.27, -1.0)
    dashboard.telecommand(0.9, 4, "set_parameter", ["capture_speed_mps=0.004"])
    dashboard.ack(1.2, "telecommand 4 'set_parameter': NACK_STATE (obdh) — not now", accepted=False)
    close(recording)
    rows = read_recording(tmp_path / "events.rrd")
    events = [(round(r["sim"], 6), r["TextLog:level"][0], r["TextLog:text"][0]) for r in rows["/events"]]
    pair = f"{closest.name_a}/{closest.name_b}"
    assert (0.5, "WARN", f"NEAR COLLISION: {pair} at {1000 * closest.distance:.0f} mm") in events
    assert any(t == 0.6 and text.startswith("clear: closest pair") for t, _, text in events)
    assert (0.7, "WARN", "link DOWN: one-way delay 270 ms, next change in 12 s") in events
    assert (0.8, "INFO", "link up: one-way delay 270 ms") in events
    assert (0.9, "INFO", "TC 4 sent: set_parameter capture_speed_mps=0.004") in events
    assert (1.2, "WARN", "telecommand 4 'set_parameter': NACK_STATE (obdh) — not now") in events
    arrows = [r for r in rows["/world/distances"] if r["sim"] == pytest.approx(0.5)]
    assert arrows and any(label.startswith(pair) for label in arrows[0]["Arrows3D:labels"])
    predicted = [r for r in rows["/world/predicted/tool"] if r["sim"] is not None]
    assert len(predicted) == 2  # the predictive display, one per frame
    assert "link up" not in [text for t, _, text in events if t == 0.0]  # the first report is state, not an alarm


def test_an_undrawable_shape_is_refused_clearly() -> None:
    with pytest.raises(ValueError, match="cannot draw a Cone"):
        shape_archetype(coal.Cone(0.1, 0.2), (0, 0, 0))
