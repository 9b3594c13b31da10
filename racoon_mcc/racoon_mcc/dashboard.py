"""The operator's dashboard on Rerun (thesis §2.3.5 VR and HUD, §1.2.3 predictive visualisation).

Pure core: it takes the ground's view of the robot (telemetry frames, mission and link status,
telecommands and acks, all one downlink delay old) and logs them to a ``rerun.RecordingStream`` on
the simulated-time timeline ``sim``. The ``dashboard`` node (``dashboard_node.py``) only converts
messages; where the stream goes (a viewer, a served web viewer, an ``.rrd``) is the node's choice.

What is logged, by entity:

- ``world/servicer/*``, ``world/target/*``: the URDFs' visual shapes (static), placed each frame by
  Pinocchio's forward kinematics of the telemetry state; ``world/tool`` and ``world/capture_point``
  frames; ``world/nmpc/predicted_path`` the NMPC's predicted tool path over its horizon;
  ``world/distances`` the closest link–obstacle pairs (coal, the lab's own collision shapes) as
  vectors from the control point to the obstacle; ``world/predicted/*`` the predictive display:
  the arm and tool forward-simulated over the telemetry's age (``prediction.py``).
- ``hud/*`` scalars: relative pose tool → capture point, link delay and state, minimum singular
  value, minimum distance, joint torques as fractions of their limits, the controller's solve time,
  the telemetry's age. They are buffered and sent in batches (``send_columns``) every
  ``batch_frames`` frames: one batched call per series instead of one log call per value.
- ``hud/phase``: the AMM phase, mode and link as text; ``events``: AMM transitions, telecommands
  sent, acks, near-collision and link alarms.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
import rerun as rr
import rerun.blueprint as rrb

from racoon_common.rotations import quaternion_of
from racoon_dynamics.collision import CollisionMonitor
from racoon_dynamics.models import ServicerModel, TargetModel, load_visuals
from racoon_mcc.prediction import DelayedState, PredictiveDisplay

TIMELINE = "sim"
EVENTS = "events"
NEAR_COLLISION_M = 0.05  # the planner's inner distance d_uf is 0.02 m: warn well before it
NEAR_COLLISION_HYSTERESIS_M = 0.01  # clear the alarm 10 mm further out: no chatter on a grazing pass
DISTANCE_VECTORS_BELOW_M = 0.30  # draw a pair's vector only when it is this close
DISTANCE_VECTORS_SHOWN = 4

COLOURS = {"base": (212, 175, 55), "gripper": (70, 70, 70), "link": (225, 225, 230), "panel": (40, 70, 160),
           "fixture": (200, 60, 40), "target": (170, 175, 185)}  # fmt: skip


def colour_of(name: str) -> tuple[int, int, int]:
    return next((colour for prefix, colour in COLOURS.items() if name.startswith(prefix)), (150, 150, 150))


def quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    return quaternion_of(rotation).coeffs()  # Eigen's order is x, y, z, w: rerun's too


def transform_of(placement: pin.SE3) -> rr.Transform3D:
    return rr.Transform3D(translation=placement.translation, quaternion=quaternion_xyzw(placement.rotation))


def shape_archetype(shape: coal.CollisionGeometry, colour: tuple[int, int, int]) -> rr.AsComponents:
    """A coal primitive as the rerun archetype of the same shape, centred on its frame as coal's is."""
    solid = rr.components.FillMode.Solid
    if isinstance(shape, coal.Box):
        return rr.Boxes3D(half_sizes=[shape.halfSide], colors=[colour], fill_mode=solid)
    if isinstance(shape, coal.Capsule):  # rerun's capsule starts at its frame: shift it by half its length
        return rr.Capsules3D(lengths=[2 * shape.halfLength], radii=[shape.radius],
                             translations=[[0.0, 0.0, -shape.halfLength]], colors=[colour])  # fmt: skip
    if isinstance(shape, coal.Cylinder):
        return rr.Cylinders3D(lengths=[2 * shape.halfLength], radii=[shape.radius], colors=[colour], fill_mode=solid)
    if isinstance(shape, coal.Sphere):
        return rr.Ellipsoids3D(half_sizes=[[shape.radius] * 3], colors=[colour], fill_mode=solid)
    raise ValueError(f"the dashboard cannot draw a {type(shape).__name__}")


@dataclass(frozen=True)
class TelemetryFrame:
    """One downlink telemetry frame, as the ground received it."""

    stamp: float  # on-board time of the frame [s]
    state: DelayedState  # servicer (and estimated target) at the stamp
    tool_pose: pin.SE3
    capture_point_pose: pin.SE3 | None  # None: no estimate yet
    target_attached: bool
    min_distance: float
    min_singular_value: float
    solve_time_ms: float
    predicted_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # NMPC horizon, world [m]


@dataclass
class _Series:
    times: list[float] = field(default_factory=list)
    values: list[float] = field(default_factory=list)


def blueprint() -> rrb.Blueprint:
    """The layout: the scene left, the HUD's plots in the middle, phase and event log right."""
    plots = [rrb.TimeSeriesView(origin=f"hud/{group}", name=title) for group, title in (
        ("relative", "tool → capture point"), ("controller", "controller"), ("torque", "torque / limit"),
        ("link", "link"))]  # fmt: skip
    status = rrb.Vertical(
        rrb.TextDocumentView(origin="hud/phase", name="phase"),
        rrb.TextLogView(origin=EVENTS, name="events"),
        row_shares=[1, 4],
    )
    scene = rrb.Spatial3DView(origin="world", name="scene")
    return rrb.Blueprint(
        rrb.Horizontal(scene, rrb.Vertical(*plots), status, column_shares=[3, 2, 2]), collapse_panels=True
    )


class Dashboard:
    def __init__(self, recording: rr.RecordingStream, servicer: ServicerModel, target: TargetModel, *,
                 prediction: PredictiveDisplay | None = None, batch_frames: int = 10,
                 near_collision_m: float = NEAR_COLLISION_M) -> None:  # fmt: skip
        if batch_frames < 1:
            raise ValueError("batch_frames must be >= 1")
        self.recording = recording
        self.servicer = servicer
        self.data = servicer.model.createData()
        self.visual, self.target_shapes = load_visuals(servicer)
        self.visual_data = pin.GeometryData(self.visual)
        self.collisions = CollisionMonitor(servicer, target)
        self.prediction = prediction
        self.batch_frames = batch_frames
        self.near_collision_m = near_collision_m
        self.series: dict[str, _Series] = defaultdict(_Series)
        self.frames_since_flush = 0
        self.frames_recorded = 0  # every telemetry frame placed in the scene, for the shutdown report
        self.held: bool | None = None
        self.near_pair: str | None = None
        self.link_up: bool | None = None
        self.phase_text = ["—", "autonomous", "link unknown"]

    # --- the scene -------------------------------------------------------------------------------------------
    def log_scene(self) -> None:
        """The static part: shapes, frame axes, series styles, the layout."""
        log = self.recording.log
        for obj in self.visual.geometryObjects:
            log(f"world/servicer/{obj.name}", shape_archetype(obj.geometry, colour_of(obj.name)), static=True)
        for shape in self.target_shapes:
            path = f"world/target/{shape.name}"
            log(path, shape_archetype(shape.shape, colour_of(shape.name)), transform_of(shape.placement), static=True)
        for frame, length in (("world/tool", 0.15), ("world/capture_point", 0.15), ("world/predicted/tool", 0.1)):
            log(frame, rr.TransformAxes3D(length), static=True)
        joints = [f"j{i + 1}" for i in range(self.servicer.n_joints)]
        log("hud/torque", rr.SeriesLines(names=joints), static=True)
        self.recording.send_blueprint(blueprint())

    def _placements(self, base_pose: pin.SE3, joint_position: np.ndarray) -> np.ndarray:
        q = np.concatenate([base_pose.translation, quaternion_xyzw(base_pose.rotation), joint_position])
        pin.forwardKinematics(self.servicer.model, self.data, q)
        return q

    def telemetry(self, frame: TelemetryFrame, age_s: float) -> None:
        """Place the scene at the frame's stamp, and the predicted present ``age_s`` later."""
        rec = self.recording
        rec.set_time(TIMELINE, duration=frame.stamp)
        state = frame.state
        q = self._placements(state.base_pose, state.joint_position)
        pin.updateGeometryPlacements(self.servicer.model, self.data, self.visual, self.visual_data)
        for obj, placement in zip(self.visual.geometryObjects, self.visual_data.oMg, strict=True):
            rec.log(f"world/servicer/{obj.name}", transform_of(placement))
        rec.log("world/tool", transform_of(frame.tool_pose))
        self.frames_recorded += 1  # at once: a Ctrl-C later in this call must not leave the count one short
        if state.target_pose is not None:
            rec.log("world/target", transform_of(state.target_pose))
        if frame.capture_point_pose is not None:
            rec.log("world/capture_point", transform_of(frame.capture_point_pose))
            self._relative_pose(frame.stamp, frame.tool_pose, frame.capture_point_pose)
        if len(frame.predicted_path):
            rec.log("world/nmpc/predicted_path", rr.LineStrips3D([frame.predicted_path], colors=[(0, 200, 255)]))
        self._distances(frame, q)
        if self.prediction is not None:
            self._predicted_present(frame.state, age_s)
        self._scalar("hud/controller/min_singular_value", frame.stamp, frame.min_singular_value)
        self._scalar("hud/controller/min_distance_m", frame.stamp, frame.min_distance)
        self._scalar("hud/controller/solve_time_ms", frame.stamp, frame.solve_time_ms)
        self._scalar("hud/link/telemetry_age_ms", frame.stamp, 1000.0 * age_s)
        fractions = np.abs(state.joint_torque) / self.servicer.torque_limit
        self._scalar("hud/torque", frame.stamp, fractions)
        self.frames_since_flush += 1
        if self.frames_since_flush >= self.batch_frames:
            self.flush()

    def _relative_pose(self, stamp: float, tool: pin.SE3, capture_point: pin.SE3) -> None:
        error = tool.actInv(capture_point)  # the capture point seen from the tool frame
        self._scalar("hud/relative/position_error_mm", stamp, 1000.0 * float(np.linalg.norm(error.translation)))
        self._scalar("hud/relative/angle_error_deg", stamp, float(np.degrees(np.linalg.norm(pin.log3(error.rotation)))))

    def _distances(self, frame: TelemetryFrame, q: np.ndarray) -> None:
        """The closest pairs on the ground's copy of the state (the OBDH's collision shapes), and the alarm."""
        state = frame.state
        if frame.target_attached != self.held and state.target_pose is not None:
            joint_7 = self.data.oMi[self.servicer.last_joint_id]
            self.collisions.set_target_held(joint_7.actInv(state.target_pose) if frame.target_attached else None)
            self.held = frame.target_attached
        if state.target_pose is None:
            return
        report = self.collisions.check(self.servicer.model, self.data, q, None if self.held else state.target_pose)
        close = sorted((p for p in report.pairs if p.distance < DISTANCE_VECTORS_BELOW_M), key=lambda p: p.distance)
        close = close[:DISTANCE_VECTORS_SHOWN]
        colours = [(255, 40, 40) if p.distance < self.near_collision_m else (255, 180, 0) for p in close]
        self.recording.log("world/distances", rr.Arrows3D(
            origins=[p.point_a for p in close], vectors=[p.point_b - p.point_a for p in close], colors=colours,
            labels=[f"{p.name_a}/{p.name_b} {1000 * p.distance:.0f} mm" for p in close]))  # fmt: skip
        closest = report.closest
        pair = f"{closest.name_a}/{closest.name_b}"
        if self.near_pair is None and closest.distance < self.near_collision_m:
            self.near_pair = pair
            self.event(frame.stamp, f"NEAR COLLISION: {pair} at {1000 * closest.distance:.0f} mm", "WARN")
        elif self.near_pair is not None and closest.distance > self.near_collision_m + NEAR_COLLISION_HYSTERESIS_M:
            self.event(frame.stamp, f"clear: closest pair {pair} at {1000 * closest.distance:.0f} mm")
            self.near_pair = None

    def _predicted_present(self, state: DelayedState, age_s: float) -> None:
        assert self.prediction is not None
        predicted = self.prediction.predict_present(state, age_s)
        self._placements(predicted.base_pose, predicted.joint_position)
        joints = [self.data.oMi[j].translation for j in range(1, self.servicer.model.njoints)]
        arm = np.array([*joints, predicted.tool_pose.translation])
        self.recording.log("world/predicted/arm", rr.LineStrips3D([arm], colors=[(0, 255, 120)], radii=[0.01]))
        self.recording.log("world/predicted/tool", transform_of(predicted.tool_pose))

    # --- status and events -----------------------------------------------------------------------------------
    def mission(self, stamp: float, state: str, previous: str, mode: str, reason: str) -> None:
        self.event(stamp, f"AMM: {previous or '—'} → {state} ({mode}): {reason}")
        self.phase_text[:2] = [state, mode]
        self._phase(stamp)

    def link(self, stamp: float, up: bool, one_way_delay_s: float, time_to_next_change_s: float) -> None:
        self._scalar("hud/link/one_way_delay_ms", stamp, 1000.0 * one_way_delay_s)
        self._scalar("hud/link/up", stamp, 1.0 if up else 0.0)
        if up != self.link_up:
            change = "" if time_to_next_change_s < 0 else f", next change in {time_to_next_change_s:.0f} s"
            text = f"link {'up' if up else 'DOWN'}: one-way delay {1000 * one_way_delay_s:.0f} ms{change}"
            if self.link_up is not None or not up:
                self.event(stamp, text, "INFO" if up else "WARN")
            self.link_up = up
            self.phase_text[2] = text
            self._phase(stamp)

    def telecommand(self, stamp: float, sequence: int, command: str, arguments: list[str]) -> None:
        self.event(stamp, f"TC {sequence} sent: {' '.join([command, *arguments])}")

    def ack(self, stamp: float, text: str, accepted: bool) -> None:
        self.event(stamp, text, "INFO" if accepted else "WARN")

    def event(self, stamp: float, text: str, level: str = "INFO") -> None:
        self.recording.set_time(TIMELINE, duration=stamp)
        self.recording.log(EVENTS, rr.TextLog(text, level=level))

    def _phase(self, stamp: float) -> None:
        state, mode, link = self.phase_text
        self.recording.set_time(TIMELINE, duration=stamp)
        self.recording.log("hud/phase", rr.TextDocument(f"## {state}\n\n**mode** {mode}\n\n**{link}**",
                                                        media_type=rr.MediaType.MARKDOWN))  # fmt: skip

    # --- batching --------------------------------------------------------------------------------------------
    def _scalar(self, entity: str, stamp: float, value: float | np.ndarray) -> None:
        series = self.series[entity]
        series.times.append(stamp)
        series.values.append(value)

    def flush(self) -> None:
        """Send every buffered series in one ``send_columns`` call each."""
        for entity, series in self.series.items():
            if not series.times:
                continue
            values = np.asarray(series.values, dtype=float)
            columns = rr.Scalars.columns(scalars=values.reshape(-1))
            if values.ndim == 2:
                columns = columns.partition(lengths=[values.shape[1]] * len(values))
            self.recording.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=series.times)],
                                        columns=columns)  # fmt: skip
            series.times.clear()
            series.values.clear()
        self.frames_since_flush = 0


def segment_path(path: str | Path, number: int) -> Path:
    """The recording's ``number``-th file: ``dashboard.rrd``, then ``dashboard.001.rrd``, ``dashboard.002.rrd`` …"""
    path = Path(path)
    return path if number == 0 else path.with_name(f"{path.stem}.{number:03d}{path.suffix}")


def recording_files(path: str | Path) -> list[Path]:
    """A recording's first file and the segments that followed it, in order."""
    files = [Path(path)]
    while segment_path(path, len(files)).exists():
        files.append(segment_path(path, len(files)))
    return files


def read_recording(path: str | Path, segments: bool = True) -> dict[str, list[dict[str, Any]]]:
    """Every row of an ``.rrd`` and (``segments``) of the segments after it, by entity path, through
    rerun's own reader (``rerun.chunk.RrdReader``).

    Each row maps component columns (``"Scalars:scalars"``, ``"TextLog:text"``, …) to values, and
    ``"sim"`` to the simulated time in seconds (None for static rows); rows are in time order.
    """
    import rerun.chunk  # noqa: PLC0415 (only readers need it)

    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    # ``stream()`` reads the whole file; ``store()`` would need the footer a still-open or killed writer lacks.
    files = recording_files(path) if segments else [Path(path)]
    chunks = (chunk for file in files for chunk in rerun.chunk.RrdReader(str(file)).stream())
    for chunk in chunks:
        batch = chunk.to_record_batch()
        names = [name for name in batch.schema.names if name not in ("log_time", "rerun.controls.RowId", TIMELINE)]
        table = batch.select(names).to_pydict()
        # Durations in nanoseconds: pyarrow's timedelta would refuse sub-microsecond stamps.
        sim = batch.column(TIMELINE).cast("int64").to_pylist() if TIMELINE in batch.schema.names else None
        for index in range(batch.num_rows):
            row = {name: table[name][index] for name in names}
            row["sim"] = None if sim is None else sim[index] * 1e-9
            rows[chunk.entity_path].append(row)
    for entity_rows in rows.values():
        entity_rows.sort(key=lambda row: -1.0 if row["sim"] is None else row["sim"])
    return dict(rows)
