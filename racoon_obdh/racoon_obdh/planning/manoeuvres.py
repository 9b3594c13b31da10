"""The arm's test manoeuvres, thesis §5.5.2–5.5.3, as joint references the NMPC tracks.

- ``unfold`` — a quintic in joint space (eq. 5.55) from wherever the arm is to the unfolded pose
  θ₁ (Fig. 5.8/5.9);
- ``ring`` — the tool draws a figure eight ("infinite ring") 0.40 × 0.16 m in 10 s past two
  spheres and a cylinder, virtual keep-out volumes placed on the arm's swept path (Fig. 5.10);
- ``line`` — the tool runs a straight line outward from the shoulder to 1.25 m, beyond the arm's
  reach (1.13 m): it stretches the arm into its singularity (Fig. 5.11).

The planner's part (what this module does): a joint reference from the task path by closed-loop
IK on the generalized Jacobian (eq. 4.26, 5.6) with DLS (eq. 4.24), integrated with the
free-floating base as zero momentum moves it — unaware of the obstacles and the singularity. The
NMPC's passive constraints (eq. 5.38–5.45) keep the arm off them while it tracks the reference;
that is what the manoeuvres exercise, both in the reproductions (racoon_obdh.control.repro_tracking)
and in flight (racoon_obdh.onboard, the AMM's ``manoeuvre`` state).

Paths are laid out in the servicer's base frame at the manoeuvre's start (the ring in its y–z
plane around the tool, the line along shoulder → tool), then fixed in the inertial frame: with zero
momentum the system's centre of mass stays put, so a path fixed in that frame is one the arm can
follow. The thesis gives the obstacles only in its figure: each is placed beside a link's swept path
where that link's point has moved farthest from its start within a window of the run (the
reference passes 5 mm into it, the sweep taken relative to the base as it was at the start), and
kept only where the arm's start is at least 0.12 m from it.

Planning is stepwise: ``planning`` is a generator that yields after each sample of the reference
and each link point it looks at (~0.1 ms of work), and returns the ``Manoeuvre``. The OBDH runs a
fixed number of those steps in each control period, holding the arm, so the ~0.1 s a ring takes
never delays a period (OnboardConfig.planning_steps_per_period); ``plan`` runs it to the end at once.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from racoon_obdh.planning.collision_avoidance import Obstacle
from racoon_obdh.planning.servicer_ik import ServicerIK, sphere
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.task_priority import DLSParameters, dls_inverse
from racoon_obdh.planning.trajectories import Quintic, figure_eight, line

MANOEUVRES = ("unfold", "ring", "line")
PATH_DURATION = 10.0  # [s] ring and line, as in the thesis's runs
RING_HALF_WIDTH, RING_HEIGHT = 0.20, 0.16  # [m]
SHOULDER_IN_BASE = np.array([0.0, 0.0, 0.96])  # joint 2's axis crossing, base frame [m]
LINE_REACH = 1.25  # [m] from the shoulder: beyond the stretched arm's 1.13 m
START_CLEARANCE = 0.12  # [m] the arm starts this far from every keep-out volume (beyond d_if)

PathFunction = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
type Steps[Result] = Generator[None, None, Result]  # a piece of planning, one yield per unit of work


def run_to_end[Result](steps: Steps[Result]) -> Result:
    """Every step of a stepwise plan at once; its result."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


@dataclass
class Reference:
    """A joint reference sampled every ``sample_time``: configurations (base included), joint rates, tool path."""

    t: np.ndarray
    q: np.ndarray  # steps × nq, base pose and joints
    rate: np.ndarray  # steps × 7 joint rates
    tool: np.ndarray  # steps × 3, the task path's tool positions

    @property
    def position(self) -> np.ndarray:
        return self.q[:, 7:]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def index(self, elapsed: float) -> int:
        step = self.t[1] - self.t[0] if len(self.t) > 1 else 1.0
        return int(np.clip(round(elapsed / step), 0, len(self.t) - 1))

    def window(self, k: int, horizon: int) -> np.ndarray:
        """horizon × 14 rows [θ_ref, θ̇_ref] for k+1 … k+horizon (held at the end, at rest)."""
        rows = [min(k + i, len(self.t) - 1) for i in range(1, horizon + 1)]
        rates = np.array([self.rate[r] if k + i < len(self.t) else np.zeros(7) for i, r in enumerate(rows, 1)])
        return np.hstack([self.position[rows], rates])


@dataclass
class Manoeuvre:
    name: str
    reference: Reference
    keep_out: list[Obstacle] = field(default_factory=list)  # virtual obstacles of the exercise, inertial frame

    @property
    def task_space(self) -> bool:
        """A tool path (its Jacobian's singularities matter), or a joint path (unfold starts at one by design)."""
        return self.name != "unfold"


def plan_reference(path: PathFunction, kinematics: ServicerKinematics, start: np.ndarray, duration: float,
                   sample_time: float, gain: float = 5.0) -> Steps[Reference]:  # fmt: skip
    """Closed-loop IK (eq. 4.26) on the GJM with DLS, the base moving as momentum conservation says (eq. 5.5).

    The tool holds its orientation at the start; ``path(t)`` gives its position and velocity.
    """
    q = np.array(start, dtype=float)
    kinematics.update(q)
    orientation = kinematics.tool_pose().rotation.copy()
    record: dict[str, list] = {"t": [], "q": [], "rate": [], "tool": []}
    for k in range(round(duration / sample_time) + 1):
        t = k * sample_time
        desired, velocity, _ = path(t)
        kinematics.update(q)
        tool = kinematics.tool_pose()
        error = np.concatenate([desired - tool.translation, pin.log3(orientation @ tool.rotation.T)])
        twist = np.concatenate([velocity, np.zeros(3)]) + gain * error
        rate = dls_inverse(kinematics.tool_jacobian(), DLSParameters(0.05, 0.05)) @ twist
        for key, value in (("t", t), ("q", q.copy()), ("rate", rate), ("tool", desired)):
            record[key].append(value)
        velocity = np.concatenate([kinematics.base_velocity_map @ rate, rate])
        q = pin.integrate(kinematics.model, q, sample_time * velocity)
        yield
    return Reference(*(np.array(record[key]) for key in ("t", "q", "rate", "tool")))


def joint_reference(kinematics: ServicerKinematics, start: np.ndarray, goal: np.ndarray, duration: float,
                    sample_time: float) -> Steps[Reference]:  # fmt: skip
    """A quintic from the start's joints to ``goal`` (eq. 5.55), the base integrated alongside."""
    quintic = Quintic.between(np.asarray(start[7:], float), np.asarray(goal, float), duration)
    q = np.array(start, dtype=float)
    record: dict[str, list] = {"t": [], "q": [], "rate": [], "tool": []}
    for k in range(round(duration / sample_time) + 1):
        t = k * sample_time
        position, rate, _ = quintic(t)
        q[7:] = position
        kinematics.update(q)
        for key, value in (("t", t), ("q", q.copy()), ("rate", rate), ("tool", kinematics.tool_pose().translation)):
            record[key].append(np.copy(value))
        base_only = np.concatenate([kinematics.base_velocity_map @ rate, np.zeros(7)])  # the joints follow the quintic
        q[:7] = pin.integrate(kinematics.model, q, sample_time * base_only)[:7]
        yield
    return Reference(*(np.array(record[key]) for key in ("t", "q", "rate", "tool")))


def _start_frame(kinematics: ServicerKinematics, start: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
    """The base's placement at the start and the tool's position there."""
    kinematics.update(start)
    return pin.XYZQUATToSE3(start[:7]), kinematics.tool_pose().translation.copy()


def ring_path(kinematics: ServicerKinematics, start: np.ndarray) -> PathFunction:
    """The figure eight around the tool's start, in the base's y–z plane at the start."""
    base, tool = _start_frame(kinematics, start)
    centre_in_base = base.actInv(tool)

    def path(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, v, a = figure_eight(t, centre_in_base, RING_HALF_WIDTH, RING_HEIGHT, PATH_DURATION, axes=(1, 2))
        return base.act(p), base.rotation @ v, base.rotation @ a

    return path


def line_path(kinematics: ServicerKinematics, start: np.ndarray) -> PathFunction:
    """From the tool's start outward along shoulder → tool, to LINE_REACH from the shoulder."""
    base, tool = _start_frame(kinematics, start)
    shoulder = base.act(SHOULDER_IN_BASE)
    outward = (tool - shoulder) / np.linalg.norm(tool - shoulder)
    end = shoulder + LINE_REACH * outward
    return lambda t: line(t, tool, end, PATH_DURATION)


def _link_point(reference: Reference, kinematics: ServicerKinematics, k: int, joint: str, along: float) -> tuple:
    """A point on ``joint``'s link at step k, the base held where it started (the sweep relative to the base)."""
    kinematics.update(np.concatenate([reference.q[0, :7], reference.position[k]]))
    frame = kinematics.data.oMi[kinematics.model.getJointId(joint)]
    return frame.translation + along * frame.rotation[:, 2], frame.rotation


def place_obstacles(reference: Reference, kinematics: ServicerKinematics) -> Steps[list[Obstacle]]:
    """Two spheres and a cylinder on three links' swept paths (the module docstring says how)."""
    picks = [("sphere_A", "joint_7", 0.05, 0.04, (0.10, 0.45)), ("sphere_B", "joint_6", 0.04, 0.04, (0.55, 0.95)),
             ("cylinder_C", "joint_5", 0.10, 0.03, (0.55, 0.95))]  # fmt: skip
    steps = len(reference.t)
    start = ServicerIK(kinematics, [])
    link_radius = 0.06
    obstacles: list[Obstacle] = []
    for name, joint, along, radius, (first, last) in picks:
        start_point, _ = _link_point(reference, kinematics, 0, joint, along)
        moved = {}
        for k in range(int(first * steps), int(last * steps), 5):
            moved[k] = float(np.linalg.norm(_link_point(reference, kinematics, k, joint, along)[0] - start_point))
            yield
        for k in sorted(moved, key=moved.get, reverse=True):
            point, frame_rotation = _link_point(reference, kinematics, k, joint, along)
            outward = frame_rotation[:, 0]  # beside the link, across its axis
            centre = point + (radius + link_radius - 0.005) * outward
            if name.startswith("sphere"):
                candidate = sphere(name, centre, radius)
            else:
                axis = frame_rotation[:, 1]
                rotation = np.column_stack([np.cross(axis, outward), outward, axis])
                candidate = Obstacle(name, coal.Cylinder(radius, 0.12), coal.Transform3s(rotation, centre))
            kinematics.update(reference.q[0])
            start.set_obstacles([candidate])
            yield
            if start.control_points()[0].distance >= START_CLEARANCE:
                obstacles.append(candidate)
                break
    return obstacles


def planning(name: str, kinematics: ServicerKinematics, start: np.ndarray, unfolded_pose: np.ndarray,
             unfold_duration: float, sample_time: float) -> Steps[Manoeuvre]:  # fmt: skip
    """The manoeuvre ``name`` from the configuration ``start``, stepwise; ValueError for an unknown name.

    ``kinematics`` is the planner's own: every step moves it.
    """
    if name not in MANOEUVRES:
        raise ValueError(f"no manoeuvre {name!r}; known: {', '.join(MANOEUVRES)}")
    start = np.array(start, dtype=float)  # the caller's configuration moves on while this plans
    if name == "unfold":
        return Manoeuvre(name, (yield from joint_reference(kinematics, start, unfolded_pose, unfold_duration,
                                                           sample_time)))  # fmt: skip
    path = ring_path(kinematics, start) if name == "ring" else line_path(kinematics, start)
    reference = yield from plan_reference(path, kinematics, start, PATH_DURATION, sample_time)
    keep_out = (yield from place_obstacles(reference, kinematics)) if name == "ring" else []
    return Manoeuvre(name, reference, keep_out)


def plan(name: str, kinematics: ServicerKinematics, start: np.ndarray, unfolded_pose: np.ndarray,
         unfold_duration: float, sample_time: float) -> Manoeuvre:  # fmt: skip
    """The manoeuvre ``name`` from the configuration ``start``, at once; ValueError for an unknown name."""
    return run_to_end(planning(name, kinematics, start, unfolded_pose, unfold_duration, sample_time))
