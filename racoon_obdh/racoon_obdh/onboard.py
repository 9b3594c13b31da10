"""The OBDH's per-period work without ROS: estimation, the AMM, planning and the NMPC together.

Each control period ``OnboardComputer.step`` takes the servicer's sensor readings (joint
encoders, base attitude and rate, the relative-navigation pose of the target when one came, the
gripper's latch sensor) and returns the joint torques, the gripper command and the base wrench;
``telecommand`` takes a verified operator command (racoon_obdh.telecommands verifies it first).

Frames. The OBDH's world is the inertial frame at the servicer's centre of mass at the start: with
zero momentum that point does not move, so the base position follows from the joint angles and the
base attitude. Base velocity follows from zero momentum too (eq. 5.5). Only the base's thrust moves
the centre of mass (an evasion, a base approach: below), and the OBDH dead-reckons it from the force it
commands. The
target's estimate lives in the same frame, from the base pose and the relative measurement.

What each AMM state does (racoon_obdh.amm):

- station keeping, paused, hold, safe hold: the NMPC holds the joints where the state was entered
  (paused "in place"); with the target held, the compound hold of stabilisation instead; synchronised
  with the tumble, in safe hold or station keeping the servicer leaves along a checked exit, the arm
  held (``_leave_synchronisation``);
- approach — the thesis's unfolding, a quintic in joint space (eq. 5.55), re-planned from where
  the arm is whenever the state is (re-)entered;
- tracking — first wait at the unfolded pose, the arm held, while the capture planner rehearses the
  whole capture from there on the predicted fixture path (racoon_obdh.planning.capture_planning,
  ``rehearsal_steps_per_period`` steps a period); go at the instant it rehearsed once it holds; with
  none from here, fly a joint path to another standoff whose rehearsal holds (``reposition``, back
  through approach, at most ``max_repositions``); with none from there either, fly and turn the whole
  servicer with its thrusters and wheels, the arm held, until the waiting tool is at the fixture's
  standoff and aligned with it, and capture from there (``base_approach``, at most
  ``max_base_approaches`` of at most ``base_approach_max_m`` and ``base_approach_max_turn_deg``: the
  flight and the capture after it rehearsed and checked against the predicted target first; a flight
  cut short by leaving the wait is braked to rest, in translation and rotation); with none after that
  either, synchronise with the tumble (racoon_obdh.planning.synchronisation, at most
  ``max_synchronisations``, its blend within ``synchronise_max_s``): the servicer flown from rest, round the
  target, into the pose in the target's frame that puts the waiting tool at the standoff, and then moving
  with it to the grasp, so that the fixture stands still to the arm (its checks and the capture rehearsed
  against the target held still: ``_synchronise``; from then on every check and the subtasks take the
  target relative to the servicer: ``target_motion``); decline after
  ``capture_wait_s`` without a window (the AMM's ``not_capturable``: retreat, safe hold). When the
  target would sweep the waiting arm, the standby instead (below). Then
  the capture-point subtasks align (eq. 5.56) and close in (eq. 5.57) from the target
  estimate's prediction, turned into joint rates by the planner (STR on the generalized Jacobian,
  collision avoidance) and into a joint reference over the horizon for the NMPC. In manual mode
  the operator's twist (racoon_obdh.teleop) replaces the subtasks; every constraint stays, and the
  planner keeps the joint limits so that a joint at its limit does not bend the stroke;
- standby — (a panel would sweep the waiting arm; or, ``evade``, one would come through the servicer and a
  synchronisation is still to be tried: the base flies out of the target's reach meanwhile, and the arm
  may stay unfolded out there) the arm stowed along the abort's checked retreat (the stowed pose blocked:
  held unfolded, and a decline, unless the look-out flies the base out of reach, ``evade``, before that
  retreat ends), then
  held until the arm, flown ahead through the unfolding and then unfolded, would keep
  ``retreat_clearance_m`` and 3σ from the predicted target for ``standby_clear_s``: then the approach
  again, to the same wait. A standby stops the wait's clock until the arm waits again (no window can be
  looked for meanwhile: ``capture_wait_s`` is time spent waiting unfolded); it has its own bound,
  ``standby_max_s``, and a capture at most ``max_standbys`` of them (past either, a decline);
- capture — the gripper closes; the latch sensor says whether the fixture is held (else open,
  retry through close-in, up to the AMM's limit);
- stabilisation, complete — joints held by a bounded PD (the compound moves as one), the compound
  detumbled by the base's reaction wheels (free-flying); the thesis leaves this to future work;
- aborting — open the gripper (unless the target is held), retreat along a quintic to the stowed
  pose with the anti-collision dampers active, then safe hold; a capture flown out of reach after the go
  (the flight left its rehearsal: near σ_min the NMPC's lag behind the rehearsed rates grows) is waved off
  instead, at most ``max_wave_offs`` times a start: the same retreat, then the approach again to the same
  wait (its clock running), which captures or declines;
- manoeuvre — a test manoeuvre (racoon_obdh.planning.manoeuvres: unfold, ring, line), planned from
  where the arm is when the telecommand is accepted, ``planning_steps_per_period`` steps a period
  with the arm held (a ring: ~60 periods; planned at once it would take ~0.1 s, ten periods), then
  tracked by the NMPC with the anti-collision dampers (the target and
  the manoeuvre's keep-out volumes) and the anti-singularity dampers (eq. 5.42–5.45); a pause or a
  hold freezes its clock, the resume continues it; back to station keeping at rest after its end.

The target's bus and panels, placed from the estimate, give the NMPC its anti-collision dampers in
every phase. And in every phase until the grasp a look-out (racoon_obdh.planning.evasion) checks the
target's predicted motion over ``evade_lookahead_s`` against the servicer with its arm stowed: where the
target would come closer than ``evade_clearance_m`` (a panel through the bus, which no arm motion
prevents) within ``evade_lead_s``, the base flies out of the target's reach with its thrusters
(auto-flying, thesis §2.1) while the arm retreats (the AMM's ``collision_course``; waiting, with a
synchronisation still to try, ``evade``: the standby, and the search goes on from out there), and comes to rest
there.

Guards for the AMM each period: the target track (no relative-navigation fix for
``track_timeout_s`` while tracking), the lighting while tracking (the sun sensor reads nothing: the
Earth's shadow; or the sun, against the estimated target, at a phase angle over
``max_phase_angle_deg``: the camera would see its dark side or look into the sun; thesis §2.3.2),
controller health (``unhealthy_periods`` QP fallbacks in a row) and the link (set by the node from
LinkStatus).
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass, field
from functools import partial

import coal
import numpy as np
import pinocchio as pin

from racoon_common.rotations import quaternion_of
from racoon_dynamics.lighting import phase_angle_deg
from racoon_dynamics.models import ServicerModel, TargetModel
from racoon_obdh import amm
from racoon_obdh.control.constraints import (
    DamperParameters,
    VelocityDamper,
    collision_damper,
    control_point_dampers,
    singularity_dampers,
)
from racoon_obdh.control.controllers import NMPC, Diagnostics, NMPCConfig
from racoon_obdh.control.model import DoubleIntegrator, largest_fraction, reduced_dynamics
from racoon_obdh.control.observer import JointKalmanFilter
from racoon_obdh.planning import manoeuvres
from racoon_obdh.planning.capture_planning import (
    ATTITUDE_BANDWIDTH,
    BaseApproachLimits,
    BaseFlight,
    CapturePlanner,
    Motion,
    PredictMotion,
    Rehearsal,
    RehearsalLimits,
    RepositionLimits,
    TargetSigma,
    plan_base_approach,
)
from racoon_obdh.planning.collision_avoidance import Obstacle, clearances, obstacles_at
from racoon_obdh.planning.evasion import (
    AT_REST_MPS,
    AT_REST_RAD_S,
    CentreOfMass,
    Course,
    at_rest,
    base_wrench,
    bounding_radius,
    collision_course,
    evasion_force,
    evasion_goal,
    target_radius,
)
from racoon_obdh.planning.servicer_ik import ServicerIK
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics, singular_value_gradients
from racoon_obdh.planning.synchronisation import (
    BULGES_M,
    POSES_PER_STEP,
    Synchronisation,
    SynchronisationLimits,
    TargetPath,
    Turns,
    plan_exit,
    plan_synchronisation,
    pose_chunks,
    rolls_by_turn,
)
from racoon_obdh.planning.trajectories import CaptureErrors, CaptureGains, Quintic, capture_point_twist
from racoon_obdh.target_estimation import PointUncertainty, TargetEstimator
from racoon_obdh.teleop import TeleopTwist, parse_teleop

THETA_0 = np.array([0.0, -math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])  # stowed (folded), docs/architecture.md §6
THETA_1 = np.array([0.0, math.pi / 4, 0.0, 2 * math.pi / 5, 0.0, -math.pi / 6, 0.0])
# Where the default capture (docs/architecture.md §6, the lockstep runner) has the arm once aligned at the standoff:
# the pose a base approach brings the tool to the standoff with (σ_min there 0.18; joints ≥ 30° from their limits).
THETA_CAPTURE = np.array([-1.9368, 1.1746, 0.2853, 1.2416, -0.0011, -1.1947, 1.5978])
CAPTURE_POSE_TOLERANCE_RAD = 1e-3  # the waiting arm this close to the capture pose: no joint path to it
FLIGHT_SETTLE_S = 10.0  # a base flight not at rest this long after its end is braked instead
HOLD_WHEEL_SHARE = 0.5  # the compound hold brakes with its wheels only as hard as half each joint's limit carries
# A synchronised servicer this close to its reference goes (centre [m], its speed [m/s], attitude [rad], rate [rad/s]):
SYNC_SETTLED = (0.005, 0.002, math.radians(0.25), math.radians(0.05))
ARM_HELD_RAD_S = 0.01  # [rad/s] the arm at rest for an exit's check (the held arm's estimated rates: ~1e-4)
EXIT_RETRY_S = 5.0  # [s] no checked exit from a synchronisation found: looked for again this much later
SYNC_PREDICTIONS_PER_STEP = 20  # a synchronisation's search pulls the target's prediction this many instants a step
GRIPPER_KEEP, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2
TRACKING = (amm.WAIT, amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE)
AT_THE_FIXTURE = (amm.ALIGN, amm.CLOSE_IN, amm.CAPTURE)  # an abort from these backs the tool off first
INTERRUPTIONS = (amm.PAUSED, amm.HOLD)
HOLDING_STATES = (amm.STATION_KEEPING, amm.PAUSED, amm.HOLD, amm.SAFE_HOLD)
LOOK_AHEAD_S = 0.5  # [s] the target's predicted motion is checked at instants this far apart …
PREDICTION_STEP_S = 0.05  # [s] … its model integrated in steps of this (the waiting arm's sweep, the look-out)
MOVING_CHECK_S = 0.1  # [s] an arm flown ahead along its path is checked at instants this far apart (a panel and
# an unfolding gripper pass each other at ~0.5 m/s: at 0.5 s apart, the `near` campaign saw a pass missed)


def check_instants(time: float, moving_s: float, horizon_s: float) -> np.ndarray:
    """The instants after ``time`` a check looks at: every ``MOVING_CHECK_S`` while the arm moves (``moving_s``),
    then every ``LOOK_AHEAD_S`` up to ``horizon_s``."""
    moving = np.arange(1, math.ceil(moving_s / MOVING_CHECK_S - 1e-9) + 1) * MOVING_CHECK_S
    moving = moving[moving <= horizon_s + 1e-9]
    still = np.arange(1, math.ceil(horizon_s / LOOK_AHEAD_S - 1e-9) + 1) * LOOK_AHEAD_S
    return time + np.concatenate([moving, still[still > (moving[-1] if len(moving) else 0.0) + 1e-9]])


UNFOLDING_STEP_S = 0.1  # [s] the standby flies the unfolding ahead in steps of this (the midpoint rate)
COMMAND_HELD_PERIODS = 2  # the dynamics holds a command this long (its deadline_periods), then commands no thrust
BASE_POSES_KEPT = 5  # the base's poses of the last periods, for a fix taken in one of them (the camera's: the last)


# What the operator may change in flight (telecommand set_parameter), with the accepted range.
IN_FLIGHT_PARAMETERS: dict[str, tuple[float, float]] = {
    "capture_position_m": (0.001, 0.02),
    "capture_angle_deg": (0.1, 5.0),
    "capture_speed_mps": (0.001, 0.02),
    "track_timeout_s": (0.5, 10.0),
    "max_phase_angle_deg": (30.0, 180.0),
    "link_timeout_s": (1.0, 60.0),
    "max_grasp_retries": (0, 5),
    "stabilised_rate_deg_s": (0.01, 1.0),
    "detumble_gain": (50.0, 2000.0),
}


def parse_in_flight(arguments: dict[str, str]) -> dict[str, float | int]:
    """Check a set_parameter telecommand's arguments; ValueError names what is wrong."""
    if not arguments:
        raise ValueError(f"set_parameter needs name=value; settable: {', '.join(IN_FLIGHT_PARAMETERS)}")
    values: dict[str, float | int] = {}
    for name, text in arguments.items():
        if name not in IN_FLIGHT_PARAMETERS:
            raise ValueError(f"{name!r} cannot be set in flight; settable: {', '.join(IN_FLIGHT_PARAMETERS)}")
        low, high = IN_FLIGHT_PARAMETERS[name]
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{name}={text[:20]!r} is not a number") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f"{name}={text[:20]} is outside [{low:g}, {high:g}]")
        if isinstance(low, int):
            if not value.is_integer():
                raise ValueError(f"{name} must be a whole number, got {text[:20]}")
            value = int(value)
        values[name] = value
    return values


def parse_manoeuvre(arguments: dict[str, str]) -> str:
    """The ``manoeuvre`` telecommand's one argument, ``path``; ValueError names what is wrong."""
    path = arguments.get("path", "")
    extra = sorted(set(arguments) - {"path"})
    if extra or path not in manoeuvres.MANOEUVRES:
        raise ValueError(f"manoeuvre needs path={'|'.join(manoeuvres.MANOEUVRES)} and nothing else, got "
                         f"{' '.join(f'{k}={v[:20]}' for k, v in arguments.items()) or 'nothing'}")  # fmt: skip
    return path


@dataclass(frozen=True)
class OnboardConfig:
    sample_time: float = 0.01
    unfold_duration: float = 4.0
    unfolded_pose: tuple[float, ...] = tuple(THETA_1)
    stowed_pose: tuple[float, ...] = tuple(THETA_0)
    capture_pose: tuple[float, ...] = tuple(THETA_CAPTURE)  # a base approach's arm at the standoff …
    capture_pose_duration_s: float = 6.0  # … the joint path to it after the flight (joint 1 turns ~110°)
    retreat_duration: float = 4.0
    backoff_duration: float = 2.0  # abort from tracking: first back away from the fixture along the tool's z …
    backoff_speed_mps: float = 0.1  # … at this speed, by speed × duration (twice the time at most: a joint at its
    # limit slows it), then the quintic to the stowed pose
    capture_gains: CaptureGains = field(default_factory=lambda: CaptureGains(2.0, 2.0, 2, 0.15))
    aligned_position_m: float = 0.005
    aligned_angle_deg: float = 1.0
    capture_position_m: float = 0.005
    capture_angle_deg: float = 1.0
    capture_speed_mps: float = 0.005
    settle_periods: int = 20  # a condition must hold this many periods
    fresh_start_max_s: float = 1.0  # a first sensor frame later than this: (re)started mid-run → safe hold
    reach_margin_deg: float = 2.0  # tracking with a joint this close to its limit: the fixture is leaving reach …
    reach_periods: int = 50  # … for this many periods: abort and retreat (the AMM's out_of_reach)
    rehearsal_reach_allowance_deg: float = 6.0  # a rehearsed capture keeps this much more (flown: ~3° closer seen)
    grasp_wait_s: float = 0.05  # the latch sensor answers within this after the gripper closed
    track_timeout_s: float = 2.0  # no navigation fix for this long while tracking: track lost
    max_phase_angle_deg: float = 90.0  # sun–target–camera angle over this while tracking: not lit (hold)
    unhealthy_periods: int = 10  # QP fallbacks in a row: controller unhealthy
    link_timeout_s: float = 5.0  # link down for longer: hold (the AMM's guard)
    max_grasp_retries: int = 2
    stabilised_rate_deg_s: float = 0.05
    detumble_gain: float = 500.0  # [N·m·s/rad] base torque per rate of the compound (~1000 kg·m²)
    base_torque_limit: float = 2.0
    hold_bandwidth: float = 1.0  # [rad/s] the compound's joints held, critically damped (see _compound_hold)
    planning_steps_per_period: int = 20  # a manoeuvre is planned this many steps a period (~0.1 ms each), arm held
    contact_stop_s: float = 0.5  # an unplanned contact: the arm held where it felt it this long, then the retreat
    retreat_clearance_m: float = 0.03  # a retreat path is flown only if it keeps this far from the predicted target
    retreat_check_samples: int = 41  # … checked at this many instants along it, 0.1 s apart (its start not judged)
    retreat_tries: int = 5  # blocked this often (a back-away leg each time): safe hold where the arm is
    retreat_checks_per_period: int = 4  # instants of the retreat checked a period (~0.3 ms each), the arm held
    capture_wait_s: float = 60.0  # no capture window rehearsed within this of the wait: decline (not capturable)
    standby_max_s: float = 60.0  # the unfolded arm still not clear of the target after this of standby: decline
    max_standbys: int = 3  # standbys a capture may take (a panel's sweep, an evasion; their time is not the wait's)
    max_wave_offs: int = 1  # captures flown out of reach after the go that retreat and wait again (the wait's clock on)
    rehearsal_steps_per_period: int = 5  # steps of a capture's rehearsal a period (~0.7 ms each), the arm held
    rehearsal_interval_s: float = 0.5  # a capture rehearsed from one instant did not hold: the next from this later
    wait_lookahead_s: float = 8.0  # waiting, the arm is checked against the target predicted this far ahead
    max_repositions: int = 1  # joint paths to another standoff a capture may take (no window from here)
    max_base_approaches: int = 1  # base flights to the fixture's standoff a capture may take (none from any pose)
    base_approach_max_m: float = 2.5  # … moving the centre of mass at most this far
    base_approach_max_turn_deg: float = 90.0  # … and turning the servicer at most this much
    max_synchronisations: int = 1  # synchronisations with the tumble a capture may take (no window otherwise)
    synchronise_max_s: float = 60.0  # … blending into the target's motion within this
    base_force_limit: float = 20.0  # [N] the thrusters (auto-flying): an evasion, a base approach
    evade_lookahead_s: float = 30.0  # the target's predicted motion checked this far ahead against the stowed servicer
    evade_check_interval_s: float = 1.0  # … a look ahead this often
    evade_checks_per_period: int = 4  # … this many of its half-second instants a period
    evade_clearance_m: float = 0.03  # closer than this (d_uf and 10 mm for the prediction): a collision course, …
    evade_lead_s: float = 15.0  # … once this close in time, the base flies out of the target's reach (≲ 10 s for 1 m)
    evade_margin_m: float = 0.3  # … until the two bounding spheres are this far apart, on a braking curve …
    evade_speed_gain: float = 0.5  # [1/s] … and a velocity loop that ends it at rest

    def __post_init__(self) -> None:
        """Raise ValueError naming the first bad value (they come from ROS parameters)."""
        for name, value in vars(self).items():
            if isinstance(value, tuple):
                if len(value) != 7 or not all(math.isfinite(x) for x in value):
                    raise ValueError(f"parameter {name} must be 7 finite joint angles [rad], got {list(value)!r}")
            elif (
                isinstance(value, (int, float))
                and name
                not in (
                    "max_grasp_retries",
                    "planning_steps_per_period",
                    "retreat_check_samples",
                    "retreat_tries",
                    "max_repositions",
                    "max_base_approaches",
                    "max_synchronisations",
                    "max_standbys",
                    "max_wave_offs",
                )
                and not (math.isfinite(value) and value > 0)
            ):
                raise ValueError(f"parameter {name} must be a finite number > 0, got {value!r}")
        if self.base_approach_max_turn_deg > 180.0:
            raise ValueError(
                f"parameter base_approach_max_turn_deg must be ≤ 180, got {self.base_approach_max_turn_deg}"
            )
        if self.max_grasp_retries < 0:
            raise ValueError(f"parameter max_grasp_retries must be ≥ 0, got {self.max_grasp_retries}")
        for name in ("max_repositions", "max_base_approaches", "max_synchronisations", "max_standbys", "max_wave_offs"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 0):
                raise ValueError(f"parameter {name} must be an integer ≥ 0, got {getattr(self, name)!r}")
        for name in (
            "retreat_tries",
            "retreat_checks_per_period",
            "rehearsal_steps_per_period",
            "evade_checks_per_period",
        ):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise ValueError(f"parameter {name} must be an integer ≥ 1, got {getattr(self, name)!r}")
        if not (isinstance(self.retreat_check_samples, int) and self.retreat_check_samples >= 2):
            raise ValueError(
                f"parameter retreat_check_samples must be an integer ≥ 2, got {self.retreat_check_samples!r}"
            )
        if not (isinstance(self.planning_steps_per_period, int) and self.planning_steps_per_period >= 1):
            raise ValueError(f"parameter planning_steps_per_period must be an integer ≥ 1, got "
                             f"{self.planning_steps_per_period!r}")  # fmt: skip


SAFE_DAMPING = 2.0  # [N·m·s/rad] the command sent when a step fails: the dynamics' own safe command


def safe_command(readings: Readings) -> Command:
    """What goes out when the step raised (the node logs it, the runner counts it): joint damping, so that a
    bug in the step never leaves the arm without a command."""
    return Command(-SAFE_DAMPING * np.asarray(readings.joint_velocity))


@dataclass(frozen=True)
class RetreatChoice:
    """The retreat ``OnboardComputer.retreat_search`` found: the pose it flies to and its path (None: none
    clears the target), and why each refused candidate was."""

    goal: str | None
    trajectory: Quintic | None
    blocked: tuple[str, ...]


@dataclass
class Readings:
    joint_position: np.ndarray
    joint_velocity: np.ndarray
    base_rotation: np.ndarray  # from the star tracker
    base_rate: np.ndarray  # base frame [rad/s], gyro
    target_in_base: pin.SE3 | None  # relative navigation, None on a dropout
    holding: bool = False  # gripper latch sensor: the fixture is held
    target_fix_time: float | None = None  # when the relative-navigation fix was taken (None: this period)
    sun_in_base: np.ndarray | None = None  # sun sensor, base frame: a unit vector; zero in eclipse; None: no sensor
    touching: tuple[str, ...] = ()  # the contact skin: the servicer's bodies that felt a touch


@dataclass
class Command:
    joint_torque: np.ndarray
    gripper: int = GRIPPER_KEEP
    base_wrench: np.ndarray | None = None  # None: free-floating (no base actuation)


@dataclass
class PeriodReport:
    """What one period tells the ground (MissionStatus, ControllerStatus, the capture errors)."""

    state: str
    position_error_m: float = math.nan
    angle_error_deg: float = math.nan
    relative_speed_mps: float = math.nan
    diagnostics: Diagnostics | None = None  # None when the NMPC did not run (compound hold)
    min_distance_m: float = math.inf  # closest arm–target distance the planner saw (estimate)
    min_singular_value: float = math.nan  # of the tool task's generalized Jacobian, while tracking


class OnboardComputer:
    def __init__(self, servicer: ServicerModel, target: TargetModel, config: OnboardConfig | None = None) -> None:
        self.config = config or OnboardConfig()
        self.servicer = servicer
        self.kinematics = ServicerKinematics(servicer)
        self.ik = ServicerIK(self.kinematics)  # the tool task, avoiding the target
        self.keep_out = ServicerIK(self.kinematics)  # a manoeuvre's keep-out volumes (none outside one)
        self.planner_kinematics = ServicerKinematics(servicer)  # planning must not move the period's kinematics
        self.probe = ServicerKinematics(servicer)  # the singular values' gradients
        c = self.config
        self.nmpc = NMPC(servicer.model, servicer.torque_limit, servicer.position_lower, servicer.position_upper,
                         servicer.velocity_limit, NMPCConfig(sample_time=c.sample_time))  # fmt: skip
        # A straight tool motion commanded by rate (the operator's twist, the abort's back-off) is planned within
        # the joint limits over the NMPC's horizon: its hard limits would cut a joint and bend the path for good.
        self.limit_horizon_s = self.nmpc.config.horizon * c.sample_time
        self.observer = JointKalmanFilter(DoubleIntegrator(7, c.sample_time), 1e-5, 1e-4, 0.5)
        self.observer_input = np.zeros(7)  # the joint acceleration last commanded (eq. 5.16's u(k−1))
        self.estimator = TargetEstimator(target.capture_point, target.inertia)
        self.base_poses: collections.deque[tuple[float, pin.SE3]] = collections.deque(maxlen=BASE_POSES_KEPT)
        self.mission = amm.MissionManager(link_timeout_s=c.link_timeout_s, max_grasp_retries=c.max_grasp_retries)
        self.guards = amm.Guards()
        self.entered: str | None = None  # the state whose entry action ran
        self.trajectory: Quintic | None = None  # unfold or retreat
        self.manoeuvre: manoeuvres.Manoeuvre | None = None
        self.planning: manoeuvres.Steps[manoeuvres.Manoeuvre] | None = None  # the manoeuvre being planned
        self.manoeuvre_start = 0.0  # when its clock started (moved on by a pause's length at the resume)
        self.manoeuvre_elapsed = 0.0
        self.trajectory_start = 0.0
        self.hold_position = np.zeros(7)
        self.grasp_closed_at: float | None = None
        self.teleop: TeleopTwist | None = None
        self.teleop_until = -math.inf
        self.settled = 0
        self.near_limit = 0  # periods in a row with a joint within reach_margin_deg of its limit
        self.first_period = True
        self.backoff_until = -math.inf  # aborting from tracking: backing away from the fixture, at most until then
        self.backoff_from: tuple[np.ndarray, np.ndarray] | None = None  # where the back-off began, and away from what
        self.contact_stop_until = -math.inf  # an unplanned contact: held where it was felt until then
        self.retreat_pending = False  # the retreat is still to be planned and checked (after a stop, a block)
        self.retreat_goal = "stowed"  # the pose the retreat flies to: the stowed one, else the unfolded one
        self.retreat_tries = 0  # blocked retreats of this abort
        self.retreat_searching: Generator[None, None, RetreatChoice] | None = None  # the check under way
        self.rehearsing: Generator[None, None, str | Rehearsal] | None = None  # waiting: a window looked for
        self.window: Rehearsal | None = None  # … one that held: go at its start
        self.last_rehearsal: Rehearsal | None = None  # … the latest that did not (the decline says why)
        self.waiting_since = math.nan  # the wait's start (nan: not waiting for this start yet)
        self.repositions = 0  # joint paths to another standoff flown for this start
        self.reposition_goal: np.ndarray | None = None  # … the joints at the last one's end
        self.base_approaches = 0  # base flights to the fixture's standoff flown for this start
        self.base_flight: BaseFlight | None = None  # … the one under way
        self.braking = False  # a base flight cut short (its wait left): the base brought to rest
        self.synchronisations = 0  # synchronisations with the tumble flown for this start
        self.synchronisation: Synchronisation | None = None  # … the one under way: blending, then held, to the grasp
        self.sync_settled = False  # … its centre and attitude on their reference (``SYNC_SETTLED``)
        self.sync_turns: Turns | None = None  # … its blend's turns last period (``Synchronisation.pose``)
        self.exit_search: Generator[None, None, Synchronisation | str] | None = None  # … its exit being planned
        self.sync_exit: Synchronisation | None = None  # … the exit planned, flown from its start
        self.next_exit_search = -math.inf  # … a search that found none tries again from then
        self.base_wrench: np.ndarray | None = None  # the base wrench commanded last period (base frame)
        self.notices: list[tuple[float, str]] = []  # what the OBDH did that no AMM transition says (the node logs it)
        self.sun_world: np.ndarray | None = None  # the sun's direction (world) last seen by the sun sensor
        self.stowed = False  # the standby's retreat has ended at the stowed pose
        self.swept_since = math.nan  # when the standby began, its holds not counted (its bound: standby_max_s)
        self.standbys = 0  # standbys taken for this start
        self.wave_offs = 0  # captures waved off for this start (``max_wave_offs``)
        self.waving_off = False  # this abort is a wave-off: retreated, the arm unfolds and waits again
        self.wave_off_reason: str | None = None  # … the latest's, for a decline with no rehearsal since
        self.wait_stopped_at = math.nan  # a standby stopped the wait's clock then (nan: it runs)
        self.evading_standby = False  # … for an evasion (the base flies out of reach: it may stay unfolded)
        self.sweep_check: Generator[None, None, str | None] | None = None  # the standby's look ahead under way
        self.next_sweep_check = -math.inf
        self.interrupted_at = 0.0  # when the last pause or hold began
        self.qp_fallbacks = 0
        self.nmpc_ran_last = False
        self.time = 0.0
        self.closest_distance = math.inf
        self.last_q = pin.neutral(servicer.model)
        # The target's bus and panels, placed each period from the estimate: passive constraints.
        self.target_shapes = target.obstacles
        self.gripper_geometry = servicer.geometry.geometryObjects[servicer.link_geometry_ids["gripper"]]
        self.dampers = DamperParameters()
        # The control points' farther point (P2) is sought only inside the planner's influence distance; the
        # dampers act at it inside theirs: the same distance, or P2's dampers would be missed.
        assert self.dampers.distance_influence <= self.ik.avoidance.influence
        target_obstacles = [
            Obstacle(f"target_{o.name}", o.shape, coal.Transform3s(np.eye(3), np.zeros(3))) for o in target.obstacles
        ]
        self.ik.set_obstacles(target_obstacles)
        # Captures rehearsed while waiting, a retreat's path and the waiting arm checked ahead, on its own kinematics.
        self.capture_planner = CapturePlanner(servicer, target.obstacles, c.capture_gains)
        self.data = servicer.model.createData()
        self.target_model = target
        self.compound: pin.Model | None = None  # servicer + held target, built at the grasp
        self.compound_data: pin.Data | None = None
        # The base's centre of mass, dead-reckoned from the thrust; the look-out for a collision course.
        self.centre = CentreOfMass(float(pin.computeTotalMass(servicer.model)))
        self.thrust = np.zeros(3)  # [N, world] the base force last commanded …
        self.thrust_since = math.nan  # … at this time (nan: none yet)
        self.target_reach_m = target_radius(target.obstacles)  # any part of the target, from its centre
        self.evasion_goal: np.ndarray | None = None  # where the centre of mass flies to (None: not evading)
        self.evaded: str | None = None  # when it flew out of the target's reach, and why (a new start declines then)
        self.course_check: Generator[None, None, Course | None] | None = None  # the look ahead under way
        self.course_reach_m = 0.0  # … the two bounding radii it was started with
        self.course_arm = "stowed"  # … the arm in it: stowed, or where it is held
        self.next_course_check = -math.inf
        self.look_out_data = servicer.model.createData()  # the servicer as the look-out places it
        self.look_out_geometry_data = servicer.geometry.createData()
        self.body_names = {index: name for name, index in servicer.link_geometry_ids.items()}

    # --- operator --------------------------------------------------------------------------------

    def telecommand(self, name: str, arguments: dict[str, str], now: float) -> amm.Decision:
        """A verified telecommand: executed, or refused with the reason (the node nacks it)."""
        teleop, changes, path = None, None, None
        try:
            if name == "teleop":
                teleop = parse_teleop(arguments)
            elif name == "set_parameter":
                changes = parse_in_flight(arguments)
            elif name == "manoeuvre":
                path = parse_manoeuvre(arguments)
        except ValueError as error:  # TeleopError is one
            return amm.Decision(False, str(error), refusal="arguments")
        if path is not None and self.mission.allowed(name):
            if self.first_period:
                return amm.Decision(False, "no sensor frame yet: the arm's pose is unknown", refusal="state")
            self._start_planning(path)
        decision = self.mission.command(name, arguments, now)
        if decision.accepted and name == "abort":
            self.waving_off = False  # the operator's abort ends in safe hold, a wave-off's too
        if decision.accepted and teleop is not None:
            self.teleop, self.teleop_until = teleop, now + teleop.duration_s
        if decision.accepted and changes:
            self.config = dataclasses.replace(self.config, **changes)
            self.mission.link_timeout_s = self.config.link_timeout_s
            self.mission.max_grasp_retries = self.config.max_grasp_retries
        return decision

    def _start_planning(self, path: str) -> None:
        """Plan from where the arm is (last period's estimate), a few steps a period (``_plan_some``)."""
        c = self.config
        self.planning = manoeuvres.planning(path, self.planner_kinematics, self.last_q, np.array(c.unfolded_pose),
                                            c.unfold_duration, c.sample_time)  # fmt: skip
        self.manoeuvre = None
        self.keep_out.set_obstacles([])
        self.manoeuvre_elapsed = 0.0

    def _plan_some(self, time: float) -> None:
        """The period's share of the planning; once done, the manoeuvre flies from the next period on,
        and its keep-out volumes replace any before."""
        assert self.planning is not None
        for _ in range(self.config.planning_steps_per_period):
            try:
                next(self.planning)
            except StopIteration as done:
                self.manoeuvre, self.planning = done.value, None
                self.keep_out.set_obstacles(self.manoeuvre.keep_out)
                self.manoeuvre_start = time + self.config.sample_time
                return

    def start(self, time: float) -> None:
        decision = self.telecommand("start", {}, time)
        if not decision.accepted:
            raise RuntimeError(decision.reason)

    def set_link(self, up: bool, down_for_s: float) -> None:
        self.guards.link_up, self.guards.link_down_for_s = up, down_for_s

    # --- state estimation ----------------------------------------------------------------------

    def configuration(self, readings: Readings) -> tuple[np.ndarray, np.ndarray]:
        """Full q, v in the OBDH's world (origin at the servicer's centre of mass)."""
        joints = self.observer.update(readings.joint_position, readings.joint_velocity, self.observer_input)
        model, data = self.servicer.model, self.data
        q = pin.neutral(model)
        q[3:7] = quaternion_of(readings.base_rotation).coeffs()
        q[7:] = joints[:7]
        self.place_base(q, data)
        self.kinematics.update(q)
        v = np.concatenate([self.kinematics.base_velocity_map @ joints[7:], joints[7:]])
        v[:3] += readings.base_rotation.T @ self.centre.velocity  # the whole servicer drifts with its centre of mass
        v[3:6] = readings.base_rate  # the gyro, in the base frame
        return q, v

    def _base_at(self, time: float, now: pin.SE3) -> pin.SE3:
        """The base's pose (this OBDH's world) at the period ``time`` of one of the last few, else ``now``'s."""
        for when, pose in self.base_poses:
            if abs(when - time) < 1e-9:
                return pose
        return now

    def place_base(self, q: np.ndarray, data: pin.Data, centre: np.ndarray | None = None) -> None:
        """Put the base of ``q`` (attitude and joints given) where the centre of mass is (or at ``centre``): zero
        momentum keeps it where the base's thrust alone moved it (eq. 5.5)."""
        q[:3] = 0.0
        q[:3] = (self.centre.position if centre is None else centre) - pin.centerOfMass(self.servicer.model, data, q)

    def target_estimate(self, time: float) -> tuple[pin.SE3, np.ndarray, pin.SE3, np.ndarray] | None:
        """(target pose, twist, capture-point pose, twist) in the OBDH's world, or None before the first fix."""
        return self.estimator.predict(time) if self.estimator.initialised else None

    @property
    def synchronised(self) -> bool:
        """Blended into the target's motion (``Synchronisation``): from then on the servicer holds its pose in the
        target's frame."""
        sync = self.synchronisation
        return sync is not None and not sync.leaving and self.time >= sync.end_s - 1e-9

    @property
    def blending(self) -> bool:
        """A synchronisation under way, not yet blended into the target's motion, or its exit (each checked with the
        arm held)."""
        return self.synchronisation is not None and not self.synchronised

    def target_motion(self, times: Sequence[float], step: float = PREDICTION_STEP_S) -> Iterator[Motion]:
        """The target's predicted motion against which the arm is planned and checked, relative to the servicer as
        it will be: the estimator's (``motion_along``: the servicer at rest) — or, synchronised, the target where
        the estimate has it now, still (the servicer moves with it, so nothing of it sweeps by)."""
        if not self.synchronised:
            return self.estimator.motion_along(times, step)
        target, _, _, _ = self.estimator.predict(self.time)
        return ((target, np.zeros(6)) for _ in times)

    def predict_target(self, time: float) -> tuple[pin.SE3, np.ndarray, pin.SE3, np.ndarray]:
        """``estimator.predict`` relative to the servicer (``target_motion``): the capture point's twist is what the
        arm must follow."""
        ((target, twist),) = self.target_motion([time])
        return (target, twist, *self.estimator.capture_motion(target, twist))

    # --- one period --------------------------------------------------------------------------------

    def step(self, time: float, readings: Readings) -> tuple[Command, PeriodReport]:
        self.time = time
        self.closest_distance = math.inf
        self._reckon(time)
        q, v = self.configuration(readings)
        self.last_q = q
        base = pin.XYZQUATToSE3(q[:7])
        fix_time = time if readings.target_fix_time is None else readings.target_fix_time
        # The fix is the target in the base frame when it was taken (the period before, as the camera delivers it):
        # to the world with the base's pose then, not now — the base turns meanwhile (a synchronisation with a
        # 3 deg/s tumble: 0.03 deg a period, always the same way).
        self.estimator.step(fix_time, self._base_at(fix_time, base), readings.target_in_base)
        self.base_poses.append((time, base))
        self._watch_guards(time, base, readings.sun_in_base)
        if readings.sun_in_base is not None and float(np.linalg.norm(readings.sun_in_base)) >= 0.5:
            self.sun_world = base.rotation @ readings.sun_in_base
        if readings.touching and not self.mission.holding_target:
            self._unplanned_contact(time, q, readings.touching)
        if self.first_period:
            self.first_period = False
            if time > self.config.fresh_start_max_s:  # a restart: whatever the arm was doing, nobody commands it now
                self.mission.event("started_mid_run", time, f"OBDH started at t={time:.2f} s, mid-run: safe hold "
                                   "where the arm is; a new start telecommand is needed")  # fmt: skip
        state = self.mission.state
        # An exit from a synchronisation is checked with the arm held: what a new state (a start, a manoeuvre)
        # does with the arm waits for its end.
        exiting = self.synchronisation is not None and self.synchronisation.leaving and state not in HOLDING_STATES
        if state != self.entered and not exiting:
            self._enter(state, time, q)
        report = PeriodReport(state)
        if exiting:
            command = self._hold(q, v, readings, report)
        elif state == amm.APPROACH:
            command = self._follow_trajectory(time, q, v, report, "unfolded")
            if self.mission.mode == amm.Mode.AUTONOMOUS:
                self._watch_the_approach(time, q)
        elif state == amm.ABORTING:
            command = self._abort(time, q, v, readings, report)
        elif state == amm.MANOEUVRE and self.planning is not None:
            command = self._hold(q, v, readings, report)  # at rest where the plan starts, until it is made
            self._plan_some(time)
        elif state == amm.MANOEUVRE and self.manoeuvre is not None:
            command = self._fly_manoeuvre(time, q, v, report)
        elif state == amm.WAIT and self.mission.mode == amm.Mode.AUTONOMOUS:
            command = self._wait_for_window(time, q, v, readings, report)
        elif state == amm.STANDBY:
            command = self._stand_by(time, q, v, readings, report)
        elif state in TRACKING and self.estimator.initialised:
            if state == amm.WAIT:  # the operator flies (manual): the wait starts over, from there, once autonomous
                self.waiting_since, self.rehearsing, self.window, self.last_rehearsal = math.nan, None, None, None
                self.wait_stopped_at = math.nan
                self.entered = None  # autonomous again: the wait's entry action, from where the operator left it
            command = self._track(time, q, v, readings, report)
        elif state in (amm.STABILISATION, amm.COMPLETE):
            command = self._stabilise(time, q, v, readings, report)
        else:
            command = self._hold(q, v, readings, report)
        command = self._keep_clear(time, q, v, command)
        self.base_wrench = command.base_wrench
        self.nmpc_ran_last = report.diagnostics is not None
        report.min_distance_m = self.closest_distance
        if report.diagnostics is not None:
            self.observer_input = self.nmpc.last_input.copy()
            failed = report.diagnostics.qp_status in ("fallback", "hard_feasible_point")
            self.qp_fallbacks = self.qp_fallbacks + 1 if failed else 0
        else:
            self.observer_input = np.zeros(7)  # compound hold: no acceleration model, zero is the prior
        return command, report

    def _watch_guards(self, time: float, base: pin.SE3, sun_in_base: np.ndarray | None) -> None:
        state = self.mission.state
        waiting_on = self.mission.resume_state if state == amm.HOLD else state
        needs_track = (waiting_on in TRACKING or waiting_on == amm.STANDBY) and not self.mission.holding_target
        fix_age = time - self.estimator.time if self.estimator.initialised else math.inf
        self.guards.target_tracked = not needs_track or fix_age <= self.config.track_timeout_s
        self.guards.lighting = self.lighting_problem(time, base, sun_in_base) if needs_track else None
        self.guards.controller_healthy = self.qp_fallbacks < self.config.unhealthy_periods
        self.mission.watch(self.guards, time)

    def lighting_problem(self, time: float, base: pin.SE3, sun_in_base: np.ndarray | None) -> str | None:
        """Why the camera (at the base) would not see the target lit, or None; not judged without a sun
        sensor, nor before a target estimate."""
        if sun_in_base is None:
            return None
        if float(np.linalg.norm(sun_in_base)) < 0.5:
            return "the servicer is in the Earth's shadow"
        estimate = self.target_estimate(time)
        if estimate is None:
            return None
        angle = phase_angle_deg(base.rotation @ sun_in_base, base.translation, estimate[0].translation)
        if angle > self.config.max_phase_angle_deg:
            return f"the sun at a phase angle of {angle:.0f} deg (> {self.config.max_phase_angle_deg:g})"
        return None

    def _enter(self, state: str, time: float, q: np.ndarray) -> None:
        """Entry actions: where to hold, which path to follow."""
        c = self.config
        self.entered = state
        self.settled = 0
        self.hold_position = q[7:].copy()
        cause = self.mission.history[-1] if self.mission.history else None
        if state == amm.APPROACH:
            if cause is not None and cause.event == "reposition" and self.window is not None \
                    and self.window.reposition is not None:  # fmt: skip
                # The rehearsed joint path to the standoff, from where the arm is (held there since the search).
                self.reposition_goal = self.window.reposition(self.window.reposition.duration)[0].copy()
                self._plan(time, q, self.reposition_goal, self.window.reposition.duration)
                self.repositions += 1
            elif cause is not None and cause.source in INTERRUPTIONS and self.reposition_goal is not None:
                # Resumed on the way to a standoff: on to it from here, in the time that is left of its path.
                left = (
                    self.trajectory_start + self.trajectory.duration - self.interrupted_at if self.trajectory else 0.0
                )
                self._plan(time, q, self.reposition_goal, max(1.0, left))
            elif cause is not None and (cause.source in INTERRUPTIONS or cause.event in ("swept_by", "waved_off")):
                # Resumed unfolding, or unfolding again after a standby or a wave-off (to the same wait): from here.
                if cause.event == "waved_off":
                    self.reposition_goal = None  # (a pause in this unfolding resumes to the unfolded pose)
                self._plan(time, q, np.array(c.unfolded_pose), c.unfold_duration)
            else:  # a (new) start: the unfolding, and the whole wait ahead
                self._plan(time, q, np.array(c.unfolded_pose), c.unfold_duration)
                self.repositions, self.waiting_since, self.reposition_goal = 0, math.nan, None
                self.base_approaches, self.synchronisations = 0, 0
                self.standbys, self.wait_stopped_at, self.wave_offs, self.wave_off_reason = 0, math.nan, 0, None
                if self.evaded is not None and c.max_synchronisations == 0:  # none to fly from out there: decline
                    self.mission.event("not_capturable", time, f"not capturable from here: the servicer flew out of "
                                       f"the target's reach (a collision course at {self.evaded})")  # fmt: skip
            self.window, self.rehearsing, self.last_rehearsal = None, None, None
            self.sweep_check, self.next_sweep_check = None, time
            self.keep_out.set_obstacles([])  # a capture has only the target to avoid
        elif state in (amm.ABORTING, amm.STANDBY):  # (the standby stows the arm as a retreat does)
            self.stowed = False
            self.sweep_check, self.next_sweep_check = None, time
            if state == amm.STANDBY and cause is not None and cause.source in INTERRUPTIONS:
                if math.isnan(self.wait_stopped_at):
                    self.waiting_since += time - self.interrupted_at  # the wait's bound: not the time held or paused
                self.swept_since += time - self.interrupted_at  # nor the standby's
            elif state == amm.STANDBY:
                self.swept_since, self.reposition_goal = time, None  # (a resumed unfolding goes to the unfolded pose)
                self.evading_standby = cause is not None and cause.event == "evade"
                # No window can be looked for stowed (a panel sweeping by) or flown out of the target's reach (an
                # evasion): the wait's clock stops until the arm waits again. A standby has its own bound, and a
                # capture at most max_standbys of them. (An evasion called during a sweep's standby goes on in it.)
                self.standbys += 1
                if math.isnan(self.wait_stopped_at):
                    self.wait_stopped_at = time
            contact = cause is not None and cause.event == "unplanned_contact"
            # Flown out of reach after the go (the flight left what its rehearsal said): a wave-off — the same
            # checked retreat, then the arm unfolds and waits again, on the wait's clock; a decline after it.
            self.waving_off = (state == amm.ABORTING and cause is not None and cause.event == "out_of_reach"
                               and self.wave_offs < c.max_wave_offs)  # fmt: skip
            if self.waving_off:
                self.wave_offs += 1
                self.wave_off_reason = f"waved off at t={time:.1f} s: {cause.reason}"
            # Near the fixture: tracking it, or waiting at a standoff a reposition or a base approach flew to.
            flown = self.repositions + self.base_approaches + self.synchronisations
            moved = flown > 0 and self.base_flight is None and not self.braking
            at_a_standoff = cause is not None and cause.source == amm.WAIT and moved
            near_the_target = cause is not None and (cause.source in AT_THE_FIXTURE or at_a_standoff)
            self.contact_stop_until = time + c.contact_stop_s if contact else -math.inf
            moving_from = max(time, self.contact_stop_until)
            self.backoff_until = moving_from + 2.0 * c.backoff_duration if near_the_target else -math.inf
            self.backoff_from = None
            self.retreat_pending = not near_the_target  # else after the back-off
            self.retreat_goal, self.retreat_tries, self.retreat_searching = "stowed", 0, None
        elif state == amm.CAPTURE:
            self.grasp_closed_at = None
        elif state == amm.WAIT:  # (again after a hold, a pause, a reposition: the search starts over from here)
            self.rehearsing, self.window, self.last_rehearsal = None, None, None
            if math.isnan(self.waiting_since):  # the bound is the whole wait's, repositions included …
                self.waiting_since = time
            elif not math.isnan(self.wait_stopped_at):  # … but not a standby and the unfolding after it …
                self.waiting_since += time - self.wait_stopped_at
            elif cause is not None and cause.source in INTERRUPTIONS:  # … nor the time held or paused
                self.waiting_since += time - self.interrupted_at
            self.wait_stopped_at = math.nan  # (a standby during the first unfolding: the wait begins now)
        elif state in INTERRUPTIONS and cause is not None and cause.source not in INTERRUPTIONS:
            self.interrupted_at = time
        elif state == amm.MANOEUVRE:
            resumed = bool(self.mission.history) and self.mission.history[-1].source in INTERRUPTIONS
            self.manoeuvre_start = time - (self.manoeuvre_elapsed if resumed else 0.0)
        if state not in TRACKING:
            self.teleop, self.teleop_until = None, -math.inf
            if state != amm.APPROACH:  # a window is for the wait it was found in (the approach takes its path)
                self.window, self.rehearsing = None, None

    def _plan(self, time: float, q: np.ndarray, goal: np.ndarray, duration: float) -> None:
        self.trajectory = Quintic.between(q[7:].copy(), goal, duration)
        self.trajectory_start = time

    def _nmpc(self, q: np.ndarray, v: np.ndarray, reference: np.ndarray, dampers: list[VelocityDamper],
              report: PeriodReport) -> np.ndarray:  # fmt: skip
        if not self.nmpc_ran_last:
            self.nmpc.reset()  # u(k−1) of a period the NMPC did not command is unknown: start from rest
        # The base's wrench of last period (this one's comes after the arm's command: ``_keep_clear``), which a base
        # flight, a synchronisation or an evasion changes smoothly: the joints carry it, the arm held where planned.
        torque, report.diagnostics = self.nmpc.step(q, v, reference, dampers, self.base_wrench)
        return torque

    def collision_dampers(self, time: float) -> list[VelocityDamper]:
        """Anti-collision dampers (eq. 5.41), two points per obstacle: the estimated target's shapes and a
        manoeuvre's keep-out volumes."""
        points = [(self.keep_out, point) for point in self.keep_out.control_points()] if self.keep_out.obstacles else []
        if self.estimator.initialised:
            target, _, _, _ = self.estimator.predict(time)
            self.ik.move_obstacles([target * shape.placement for shape in self.target_shapes])
            points += [(self.ik, point) for point in self.ik.control_points()]
        dampers = []
        self.closest_distance = min([self.closest_distance, *(p.distance for _, p in points)])
        for ik, point in points:
            joint = ik.link_objects[point.link].parentJoint
            dampers += control_point_dampers(point, partial(self.kinematics.point_jacobian, joint), self.dampers)
        if self.estimator.initialised and not self.mission.holding_target:
            for gap, on_gripper, normal in self.gripper_clearances(target):
                self.closest_distance = min(self.closest_distance, gap)
                if gap < self.dampers.distance_influence:  # (outside it, no damper: eq. 5.39's λ_ac = 0)
                    jacobian = self.kinematics.point_jacobian(self.gripper_geometry.parentJoint, on_gripper)
                    dampers.append(collision_damper(normal, jacobian, gap, self.dampers))
        return dampers

    def gripper_clearances(self, target: pin.SE3) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """The gripper against each of the estimated target's bus and panels (the fixture is no obstacle):
        (distance, the nearest point on the gripper, the unit normal away from the shape).

        The tool task's avoidance (ServicerIK) leaves the gripper out, since its motion is the task itself;
        only a hard damper (eq. 5.41) keeps it off the target, at the tool task's expense. Without it the
        gripper rubbed along the bus for seconds in align (issue 18's campaigns); at the default grasp it is
        farther from the bus than the influence distance, so the capture itself is left alone."""
        gripper = self.gripper_geometry
        placement = self.kinematics.data.oMi[gripper.parentJoint] * gripper.placement
        return clearances(gripper.geometry, coal.Transform3s(placement.rotation, placement.translation),
                          obstacles_at(self.target_shapes, target))  # fmt: skip

    def _unplanned_contact(self, time: float, q: np.ndarray, bodies: tuple[str, ...]) -> None:
        """A contact the grasp did not make is a fault (issue 18): stop where the arm is (the dampers, on each
        link and the gripper, still push it out), say what touched, and retreat once stopped, along a path
        checked against the predicted target (``retreat_search``). Still touching after the stop, or
        touched again while retreating: the tool backs straight away from the target at once."""
        what = ", ".join(bodies)
        self.waving_off = False  # a fault: no capture goes on after it
        if self.mission.state != amm.ABORTING:
            self.mission.event("unplanned_contact", time, f"unplanned contact: the {what} touched; stop")
        elif time >= self.contact_stop_until and time >= self.backoff_until:  # not stopping, not backing away
            self.mission.event("unplanned_contact", time, f"unplanned contact again: the {what}; the tool backs "
                               "straight away from the target")  # fmt: skip
            self._back_away_from_target(time)

    def _back_away_from_target(self, time: float) -> None:
        """A back-off leg (``backoff_speed_mps`` for up to twice ``backoff_duration``) away from the estimated
        target's centre and from the servicer's own bus (the bisector of the two directions: straight away from a
        target above the servicer is down onto its bus, where the `near` campaign saw link 5 and the gripper touch
        it); the retreat's paths are planned and checked again after it."""
        tool = self.kinematics.tool_pose().translation
        centre = self.estimator.predict(time)[0].translation if self.estimator.initialised else np.zeros(3)
        bus = pin.XYZQUATToSE3(self.last_q[:7]).translation
        directions = [d / float(np.linalg.norm(d)) for d in (tool - centre, tool - bus) if np.linalg.norm(d) > 1e-9]
        away = np.sum(directions, axis=0) if directions else np.array([0.0, 0.0, 1.0])
        self.backoff_from = (tool.copy(), away / max(float(np.linalg.norm(away)), 1e-9))
        self.backoff_until = time + 2.0 * self.config.backoff_duration
        self.retreat_pending, self.retreat_searching = False, None  # checked again once the leg is done

    def retreat_search(self, time: float, q: np.ndarray) -> Generator[None, None, RetreatChoice]:
        """The retreat to fly from ``q``, a check at a time (``next`` once per check; the arm held meanwhile):
        the path to the stowed pose, else to the unfolded one, whichever keeps ``retreat_clearance_m`` from the
        target at ``retreat_check_samples`` instants along it — each link and the gripper against the bus and
        panels where the estimator predicts them then, the base where it is now. The path's start is where
        the arm is, so it is not judged: a retreat from a touch starts at the touch."""
        c = self.config
        elapsed = np.linspace(0.0, c.retreat_duration, c.retreat_check_samples)[1:]
        # One pass of the model (50-ms steps: ~3 ms) for both candidates; no estimate, nothing to avoid.
        poses = [pose for pose, _ in self.target_motion(time + elapsed, 0.05)] if self.estimator.initialised else []
        yield
        blocked = []
        for name, goal in (("stowed", c.stowed_pose), ("unfolded", c.unfolded_pose)):
            trajectory = Quintic.between(q[7:].copy(), np.array(goal), c.retreat_duration)
            closest = (math.inf, 0.0, "")
            for when, target in zip(elapsed, poses, strict=False):
                sample = q.copy()
                sample[7:] = trajectory(when)[0]
                gap, link, _, _ = self.capture_planner.clearance(sample, target)
                closest = min(closest, (gap, float(when), link))
                yield
            gap, when, link = closest
            if gap >= c.retreat_clearance_m:
                return RetreatChoice(name, trajectory, tuple(blocked))
            blocked.append(f"to the {name} pose: the {link} would pass {gap * 1000:.0f} mm from the target "
                           f"{when:.1f} s into it (< {c.retreat_clearance_m * 1000:.0f} mm)")  # fmt: skip
        return RetreatChoice(None, None, tuple(blocked))

    def _reference_hold(self, position: np.ndarray) -> np.ndarray:
        return np.tile(np.concatenate([position, np.zeros(7)]), (self.nmpc.config.horizon, 1))

    def _hold(self, q: np.ndarray, v: np.ndarray, readings: Readings, report: PeriodReport) -> Command:
        if self.mission.holding_target:
            return self._compound_hold(q, v, readings)
        return Command(self._nmpc(q, v, self._reference_hold(self.hold_position), self.collision_dampers(self.time),
                                  report))  # fmt: skip

    def _follow_trajectory(self, time: float, q: np.ndarray, v: np.ndarray, report: PeriodReport, done: str,
                           goal: str = "planned") -> Command:  # fmt: skip
        """Track the planned quintic; fire ``done`` once the arm is at rest after it."""
        assert self.trajectory is not None
        elapsed = time - self.trajectory_start
        ts = self.config.sample_time
        steps = range(1, self.nmpc.config.horizon + 1)
        reference = np.array([np.concatenate(self.trajectory(elapsed + i * ts)[:2]) for i in steps])
        torque = self._nmpc(q, v, reference, self.collision_dampers(time), report)
        # Done at rest after the path: at the goal, or where the dampers stopped it short of the target.
        if elapsed > self.trajectory.duration and np.abs(v[6:]).max() < 0.01:
            error = np.degrees(np.abs(q[7:] - self.trajectory(self.trajectory.duration)[0]).max())
            self.mission.event(done, time, f"{done.replace('_', ' ')}: {error:.1f} deg from the {goal} pose")
        return Command(torque, GRIPPER_OPEN if elapsed < ts else GRIPPER_KEEP)

    def _fly_manoeuvre(self, time: float, q: np.ndarray, v: np.ndarray, report: PeriodReport) -> Command:
        """Track the manoeuvre's joint reference with the passive constraints; done at rest after its end."""
        assert self.manoeuvre is not None
        reference = self.manoeuvre.reference
        elapsed = time - self.manoeuvre_start
        self.manoeuvre_elapsed = elapsed
        k = reference.index(elapsed)
        jacobian = self.kinematics.tool_jacobian()
        sigmas = np.linalg.svd(jacobian, compute_uv=False)
        dampers = self.collision_dampers(time)
        low = np.flatnonzero(sigmas < self.dampers.sigma_influence) if self.manoeuvre.task_space else []
        if len(low):  # every singular value in the influence zone gets its damper (§5.3.2)
            dampers += singularity_dampers(singular_value_gradients(self.probe, q, low), sigmas[low], self.dampers)
        torque = self._nmpc(q, v, reference.window(k, self.nmpc.config.horizon), dampers, report)
        if self.manoeuvre.task_space:
            report.min_singular_value = float(sigmas[-1])
        report.position_error_m = float(np.linalg.norm(self.kinematics.tool_pose().translation - reference.tool[k]))
        if elapsed > reference.duration and np.abs(v[6:]).max() < 0.01:
            error = np.degrees(np.abs(q[7:] - reference.position[-1]).max())
            self.mission.event("manoeuvre_done", time, f"manoeuvre {self.manoeuvre.name} done: at rest "
                               f"{error:.2f} deg from its end pose, tool {report.position_error_m * 1000:.1f} mm "
                               "from its path's end")  # fmt: skip
        return Command(torque, GRIPPER_KEEP)

    def _abort(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings, report: PeriodReport
               ) -> Command:  # fmt: skip
        if self.mission.holding_target:  # never let go of a 200 kg tumbling body: hold it, then safe hold
            self.mission.event("retreated", time, "target held: the compound is held, no retreat")
            return self._compound_hold(q, v, readings)
        c = self.config
        if time < self.contact_stop_until:  # stopped where it felt the contact
            command = self._hold(q, v, readings, report)
            command.gripper = GRIPPER_OPEN
            return command
        if time < self.backoff_until:  # straight back from the fixture first: a joint-space path could sweep past it
            tool = self.kinematics.tool_pose()
            if self.backoff_from is None:
                self.backoff_from = (tool.translation.copy(), -tool.rotation[:, c.capture_gains.approach_axis].copy())
            origin, away = self.backoff_from
            # By distance, not by time: the joint limits (SNS) may slow the back-off; twice its time at the latest.
            if float((tool.translation - origin) @ away) < c.backoff_speed_mps * c.backoff_duration:
                back = np.concatenate([c.backoff_speed_mps * away, np.zeros(3)])
                rate = self.ik.step(q, back, self.limit_horizon_s).joint_rate
                return Command(self._rate_command(time, q, v, rate, report), GRIPPER_OPEN)
            self.backoff_until = -math.inf
        if self.backoff_from is not None:  # backed off (or out of time): the retreat starts from here
            self.backoff_from = None
            self.retreat_pending = True
        if self.retreat_pending and (
            self.braking or self.base_flight is not None or self.blending
        ):  # a base flight cut
            # short (braked from this period's thrust on), a synchronisation's blend: checked with the arm held
            command = self._hold(q, v, readings, report)
            command.gripper = GRIPPER_OPEN
            return command
        if self.retreat_pending:
            if self.retreat_searching is None:  # checked a few instants a period, the arm held where it starts
                self.retreat_searching = self.retreat_search(time, q)
                self.hold_position = q[7:].copy()
            try:
                for _ in range(c.retreat_checks_per_period):
                    next(self.retreat_searching)
            except StopIteration as done:
                self.retreat_searching = None
                choice: RetreatChoice = done.value
            else:
                command = self._hold(q, v, readings, report)
                command.gripper = GRIPPER_OPEN
                return command
            if choice.trajectory is None:  # no joint path clears the predicted target
                self.retreat_tries += 1
                if self.retreat_tries > c.retreat_tries:  # safe hold where it is, rather than a path into the target
                    self.retreat_pending, self.retreat_goal = False, "given up"  # (not stowed: the standby declines,
                    # unless it is an evasion's: flown out of reach, the arm is held where it is)
                    self.hold_position = q[7:].copy()
                    self.mission.event("retreated", time, f"retreat given up after {c.retreat_tries} tries, the arm "
                                       f"held where it is: {'; '.join(choice.blocked)}")  # fmt: skip
                    command = self._hold(q, v, readings, report)
                    command.gripper = GRIPPER_OPEN
                    return command
                self._back_away_from_target(time)  # then the paths are checked again
                self.mission.event("retreat_blocked", time, f"retreat held: {'; '.join(choice.blocked)}; the tool "
                                   "backs away from the target, then the paths are checked again")  # fmt: skip
                return self._abort(time, q, v, readings, report)
            if choice.blocked:  # said: the path to the stowed pose was refused, and why
                self.mission.event("retreat_blocked", time, f"retreat to the {choice.goal} pose instead: the path "
                                   f"{'; '.join(choice.blocked)}")  # fmt: skip
            self.trajectory, self.trajectory_start = choice.trajectory, time
            self.retreat_goal = choice.goal or "stowed"
            self.retreat_pending = False
        done = "waved_off" if self.waving_off else "retreated"
        command = self._follow_trajectory(time, q, v, report, done, self.retreat_goal)
        if self.mission.state == amm.APPROACH:  # waved off: the approach's entry at once (as ``_watch_reach`` does),
            self.waving_off = False  # so that a collision course seen later this period enters its abort anew
            self._enter(amm.APPROACH, time, q)
        command.gripper = GRIPPER_OPEN
        return command

    def _rate_command(self, time: float, q: np.ndarray, v: np.ndarray, joint_rate: np.ndarray, report: PeriodReport
                      ) -> np.ndarray:  # fmt: skip
        """NMPC torques following a constant joint rate over the horizon, from where the arm is."""
        ts = self.config.sample_time
        position = q[7:] + np.outer(np.arange(1, self.nmpc.config.horizon + 1) * ts, joint_rate)
        reference = np.hstack([position, np.tile(joint_rate, (self.nmpc.config.horizon, 1))])
        return self._nmpc(q, v, reference, self.collision_dampers(time), report)

    def _track(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings, report: PeriodReport
               ) -> Command:  # fmt: skip
        c = self.config
        tool = self.kinematics.tool_pose().copy()
        tool_twist = self.kinematics.tool_jacobian() @ v[6:]
        _, _, capture, capture_twist = self.predict_target(time)
        state = self.mission.state
        manual = self.mission.mode == amm.Mode.MANUAL
        if manual:
            operator = self.teleop if self.teleop is not None and time < self.teleop_until else None
            twist = np.zeros(6) if operator is None else operator.in_world(tool.rotation)
        elif state == amm.ALIGN:
            twist = capture_point_twist(tool, capture, capture_twist, "align", c.capture_gains)
        else:
            twist = capture_point_twist(tool, capture, capture_twist, "close_in", c.capture_gains)
        # The operator's twist moves the tool open loop (nothing feeds its path back): within the joint limits,
        # else a joint at its limit bends the stroke. The subtasks feed the pose error back, and the out_of_reach
        # guard watches their joints; their first, fast periods are left to the NMPC's limits as in the thesis.
        result = self.ik.step(q, twist, self.limit_horizon_s if manual else None)
        report.min_singular_value = result.sigma_min
        torque = self._rate_command(time, q, v, result.joint_rate, report)
        # Capture errors in the capture frame.
        errors = CaptureErrors.of(tool, capture, c.capture_gains.approach_axis)
        lateral, distance, angle = errors.lateral, errors.distance, errors.angle_deg
        speed = float(np.linalg.norm(tool_twist[:3] - capture_twist[:3]))
        report.position_error_m, report.angle_error_deg, report.relative_speed_mps = distance, angle, speed
        gripper = GRIPPER_KEEP
        if state in (amm.ALIGN, amm.CLOSE_IN) and self.mission.mode == amm.Mode.AUTONOMOUS:
            self._watch_reach(time, q)
            state = self.mission.state
        if state == amm.ALIGN:
            axis_angle = errors.axis_angle_deg
            if self._held(lateral < c.aligned_position_m and axis_angle < c.aligned_angle_deg):
                reason = f"on the approach axis: {lateral * 1000:.1f} mm, {axis_angle:.2f} deg"
                self.mission.event("aligned", time, reason)
        elif state == amm.CLOSE_IN:
            done = distance < c.capture_position_m and angle < c.capture_angle_deg and speed < c.capture_speed_mps
            if self._held(done):
                reason = f"within capture tolerance: {distance * 1000:.1f} mm, {angle:.2f} deg, {speed * 1000:.1f} mm/s"
                if self.mission.event("within_capture_tolerance", time, reason) is not None:
                    self._enter(amm.CAPTURE, time, q)
                    gripper = self._grasp(time, readings)
        elif state == amm.CAPTURE:
            gripper = self._grasp(time, readings)
        return Command(torque, gripper)

    def _window_search(self, time: float, q: np.ndarray, start_s: float) -> Generator[None, None, str | Rehearsal]:
        """One look for a capture window, a check or a rehearsal step per ``next`` (the arm held at ``q``): first
        whether the tumbling target, where the estimator predicts it every half second over the next
        ``wait_lookahead_s``, comes closer to the waiting arm than ``retreat_clearance_m`` — its panels sweep a
        sphere of ~2.5 m, the arm's reach is ~1 m, and then the arm must go now, while a retreat still clears it
        (the value: why) — then the capture rehearsed from ``start_s`` (the value: its Rehearsal)."""
        c = self.config
        swept = yield from self._sweep(time, lambda _: q, check_instants(time, 0.0, c.wait_lookahead_s))
        if swept is not None:
            return swept
        self.capture_planner.limits = self.rehearsal_limits()  # the tolerances may have been set in flight
        estimator = self.estimator
        predict = self.target_motion
        sigma = estimator.target_sigma_m()
        here = yield from self.capture_planner.rehearse(q, start_s, predict, estimator.capture_motion, sigma)
        if here.capturable:
            return here
        reasons = [here.reason]
        if self.repositions < c.max_repositions and not self.synchronised:
            # From another pose, then: where the fixture will be when a joint path gets the arm there, the path
            # started late enough to be planned by then (the arm held here meanwhile).
            later = self.time + math.ceil(self.reposition_steps / c.rehearsal_steps_per_period + 1) * c.sample_time
            there = yield from self.capture_planner.reposition(q, later, predict, estimator.capture_motion, sigma)
            if there.capturable:
                return there
            reasons.append(f"from another pose: {there.reason}")
        if self.base_approaches < c.max_base_approaches and not self.synchronised:
            later = self.time + math.ceil(self.approach_steps(q) / c.rehearsal_steps_per_period + 1) * c.sample_time
            there = yield from self._base_approach(q, later, predict, sigma)
            if there.capturable:
                return there
            reasons.append(f"after a base approach: {there.reason}")
        if self.synchronisations < c.max_synchronisations and self.synchronisation is None:
            there = yield from self._synchronise(q)
            if there.capturable:
                return there
            reasons.append(f"synchronised with the tumble: {there.reason}")
        return dataclasses.replace(here, reason="; ".join(reasons))

    def _base_approach(self, q: np.ndarray, start_s: float, predict: PredictMotion,
                       sigma: TargetSigma) -> Generator[None, None, Rehearsal]:  # fmt: skip
        """The capture after a base flight from ``start_s`` and a joint path to ``capture_pose`` after it, which
        bring the tool to the fixture's standoff, aligned with the capture frame, when the path ends
        (``plan_base_approach`` with the tool where the path from here leaves it: zero momentum makes the path's
        motion the same wherever the servicer flew): the flight checked against the predicted target, the servicer
        as it flies (its bus, its arm held) every ``BaseApproachLimits.check_interval_s``, ``retreat_clearance_m``
        and 3σ of the predicted position of the target's point nearest it from it (what the waiting arm keeps),
        then what the look-out will check where it ends (the servicer with its arm stowed, over
        ``evade_lookahead_s``), then the joint path flown ahead from there like the waiting arm's, then the
        capture rehearsed from its end."""
        c = self.config
        limits = self.base_approach_limits
        goal = np.array(c.capture_pose)
        at_the_pose = float(np.abs(q[7:] - goal).max()) < CAPTURE_POSE_TOLERANCE_RAD
        path = None if at_the_pose else Quintic.between(q[7:].copy(), goal, c.capture_pose_duration_s)
        posed, after_s = q, 0.0
        if path is not None:  # where the path from here leaves the arm, a half second of it per ``next``
            ahead = self._flown_ahead(0.0, q, path)
            for when in np.arange(0.5, path.duration, 0.5):
                ahead(float(when))
                yield
            posed, after_s = ahead(path.duration), path.duration
        kinematics = self.planner_kinematics
        kinematics.update(posed)
        base = pin.XYZQUATToSE3(q[:7])
        linear, angular = self.base_acceleration_limits(q)
        flight = yield from plan_base_approach(kinematics.tool_pose().copy(), self.centre.position, base.rotation,
                                               start_s, predict, self.estimator.capture_motion, c.capture_gains,
                                               linear, angular, limits, after_s)  # fmt: skip
        if isinstance(flight, str):
            return Rehearsal(False, flight, start_s)
        yield
        count = math.ceil(flight.path.duration / limits.check_interval_s - 1e-9)
        instants = start_s + np.linspace(0.0, flight.path.duration, count + 1)[1:]
        uncertainty = self.estimator.uncertainty()
        for when, (pose, _) in zip(instants, predict(instants), strict=True):
            flown = self._flown_base(q, flight, when)
            shapes = self.servicer_shapes(flown, q[7:], self.centre.position + flight.path(when - start_s)[0])

            def needed(lever: float, when: float = when) -> float:  # (a flight fixed in the world)
                return c.retreat_clearance_m + 3.0 * uncertainty.predicted(when, lever)

            course = yield from collision_course(shapes, self.target_shapes, [pose], [when], needed)
            if course is not None:
                return Rehearsal(False, f"the target's {course.part} would pass {course.gap_m * 1000:.0f} mm from "
                                 f"the flying {course.body} {when - start_s:.1f} s into it "
                                 f"(< {course.needed_m * 1000:.0f} mm)", start_s)  # fmt: skip
        centre = self.centre.position + flight.shift
        arrived = self._flown_base(q, flight, flight.end_s)
        self.place_base(arrived, self.look_out_data, centre)
        times = check_instants(flight.end_s, 0.0, c.evade_lookahead_s)
        motion = (pose for pose, _ in self.estimator.motion_along(times, PREDICTION_STEP_S))
        stowed = self.servicer_shapes(arrived, np.array(c.stowed_pose), centre)
        course = yield from collision_course(stowed, self.target_shapes, motion, times, c.evade_clearance_m)
        if course is not None:
            return Rehearsal(False, f"there, the target's {course.part} would pass {course.gap_m * 1000:.0f} mm from "
                             f"the servicer's {course.body} (its arm stowed) {course.time - flight.end_s:.1f} s after "
                             "the flight", start_s)  # fmt: skip
        length, turn = float(np.linalg.norm(flight.shift)), math.degrees(float(np.linalg.norm(flight.turn)))
        flown = f"a {length:.2f}-m, {turn:.0f}-deg"
        if path is not None:  # to the capture pose, flown ahead from where the flight ends
            ahead = self._flown_ahead(flight.end_s, arrived, path)
            times = check_instants(flight.end_s, path.duration, path.duration)
            swept = yield from self._sweep(flight.end_s, ahead, times, margin_sigmas=3.0)
            if swept is not None:
                return Rehearsal(False, f"after {flown} flight, the path to the capture pose: {swept}", start_s)
            arrived = ahead(flight.end_s + path.duration)
        there = yield from self.capture_planner.rehearse(arrived, flight.end_s + after_s, predict,
                                                         self.estimator.capture_motion, sigma)  # fmt: skip
        if not there.capturable:
            return dataclasses.replace(there, reason=f"{there.reason} (after {flown} flight)", start_s=start_s)
        then = "" if path is None else f" and a {path.duration:g}-s joint path to the capture pose"
        return dataclasses.replace(there, base_flight=flight, reposition=path, start_s=flight.end_s,
                                   reason=f"{flown} base flight in {flight.path.duration:.1f} s{then}, then "
                                   f"{there.reason}")  # fmt: skip

    def _synchronise(self, q: np.ndarray) -> Generator[None, None, Rehearsal]:
        """The capture after synchronising with the tumble (``plan_synchronisation``: the servicer flown, its arm
        held, into the pose in the target's frame that puts the waiting tool at the fixture's standoff, then
        moving with it), each of the tool's rolls (``rolls_by_turn``), straight and then wider (``BULGES_M``: a
        blend the check refused), planned in turn from an instant just far enough ahead for its own search
        (``synchronise_steps``), on the estimate of when it begins — the part of
        the blend still fixed in the world meets the prediction's error since then: one lead for all four rolls
        was ~10 s of it. Each blend checked against the predicted target every
        ``SynchronisationLimits.check_interval_s``, the servicer as it flies (its bus, its arm held),
        ``retreat_clearance_m`` and 3σ of the target's point nearest it (``_check_synchronisation``); then the
        capture rehearsed from where it ends, against the target held still in the servicer's frame, with the
        estimate's σ of now (the pose is held on the live estimate, so its error does not grow with the
        prediction's time: ``PointUncertainty.followed``)."""
        c = self.config
        limits = SynchronisationLimits(max_duration_s=c.synchronise_max_s)
        dt = limits.check_interval_s
        after = math.ceil(self.capture_planner.limits.duration_s / dt - 1e-9)  # the capture, rehearsed after it
        lead = math.ceil(self.synchronise_steps / c.rehearsal_steps_per_period + 1) * c.sample_time
        base = pin.XYZQUATToSE3(q[:7])
        kinematics = self.planner_kinematics
        kinematics.update(q)
        tool_in_base = base.inverse() * kinematics.tool_pose()
        centre_in_base = base.inverse().act(self.centre.position)
        linear, angular = self.base_acceleration_limits(q)
        c_gains = c.capture_gains
        rolls = rolls_by_turn(self.target_model.capture_point, tool_in_base, self.estimator.predict(self.time)[0],
                              base.rotation, c_gains.approach_axis)  # fmt: skip
        why: list[str] = []
        thrust_refused: list[bool] = []  # each candidate's: refused for the thrust (else by its check)
        for roll, bulge in self._synchronisation_candidates(rolls, thrust_refused):
            start_s = self.time + lead
            instants = start_s + dt * np.arange(math.ceil(limits.max_duration_s / dt - 1e-9) + 2 + after)
            uncertainty = self.estimator.uncertainty()  # (the prediction's, from the same estimate)
            motion: list[Motion] = []
            for motion_at in self.estimator.motion_along(instants, PREDICTION_STEP_S):
                motion.append(motion_at)
                if len(motion) % SYNC_PREDICTIONS_PER_STEP == 0:
                    yield
            flight = yield from plan_synchronisation(self.centre.position, base.rotation, tool_in_base, centre_in_base,
                                                     start_s, motion, self.target_model.capture_point,
                                                     c_gains.standoff, c_gains.approach_axis, linear, angular, roll,
                                                     limits, bulge)  # fmt: skip
            which = f"the tool's roll {roll:g} deg" + (f", {bulge:g} m wider" if bulge else "")
            thrust_refused.append(isinstance(flight, str))
            if isinstance(flight, str):
                why.append(f"{which}: {flight}")
                continue
            course = yield from self._check_synchronisation(q, flight, motion, uncertainty, centre_in_base, after, dt)
            if course is None:
                break
            why.append(f"{which}: {course}")
        else:
            return Rehearsal(False, "; ".join(why), self.time)
        count = math.ceil(flight.duration_s / dt - 1e-9)
        target, _ = motion[count]
        centre, rotation, _ = flight.pose(flight.end_s, target)  # (at its end the turns' branch makes no difference)
        arrived = np.array(q, dtype=float)
        arrived[3:7] = pin.Quaternion(rotation).coeffs()
        self.place_base(arrived, self.look_out_data, centre)

        def held(when: float, lever: float) -> float:  # moving with the estimate: its own error only
            return uncertainty.followed(when, lever, 0.0, c.track_timeout_s)

        rehearsed = yield from self.capture_planner.rehearse(
            arrived,
            flight.end_s,
            lambda times: ((target, np.zeros(6)) for _ in times),
            self.estimator.capture_motion,
            held,
        )
        turn = math.degrees(float(np.linalg.norm(pin.log3(rotation @ base.rotation.T))))
        flown_m = float(np.linalg.norm(centre - self.centre.position))
        wider = f", {flight.bulge_m:g} m wider mid-way" if flight.bulge_m else ""
        what = (f"a {flight.duration_s:g}-s synchronisation ({flown_m:.2f} m, {turn:.0f} deg, the tool's roll "
                f"{flight.roll_deg:g} deg{wider})")  # fmt: skip
        if not rehearsed.capturable:
            return dataclasses.replace(rehearsed, reason=f"{rehearsed.reason} (after {what})", start_s=start_s)
        return dataclasses.replace(rehearsed, synchronisation=flight, start_s=flight.end_s,
                                   reason=f"{what}, then {rehearsed.reason}")  # fmt: skip

    @staticmethod
    def _synchronisation_candidates(rolls: Sequence[float], thrust_refused: list[bool]
                                    ) -> Iterator[tuple[float, float]]:  # fmt: skip
        """(roll, bulge) in the order tried: each roll straight, then wider (``BULGES_M``) while the last one tried
        was refused by its check — too close, unlit — and not for the thrust (``thrust_refused``, appended by the
        caller for each: a wider blend turns and accelerates more)."""
        for roll in rolls:
            for bulge in BULGES_M:
                if bulge and thrust_refused and thrust_refused[-1]:
                    break
                yield roll, bulge

    def _check_synchronisation(self, q: np.ndarray, flight: Synchronisation, motion: Sequence[Motion],
                               uncertainty: PointUncertainty, centre_in_base: np.ndarray, after: int,
                               dt: float) -> Generator[None, None, str | None]:  # fmt: skip
        """Whether the servicer, flown along ``flight`` with its arm held at ``q``'s joints, comes closer to the
        target predicted at ``motion`` (``check_interval_s`` apart from the start) than ``retreat_clearance_m``
        and 3σ of the target's point nearest it (``PointUncertainty.followed``, ``uncertainty`` the prediction's:
        the flight follows the live estimate, so the error since the prediction's fix counts only for the part
        of its pose still fixed in the world, 1 − s; the track is guarded to ``track_timeout_s``), or its camera
        (at the base, ``centre_in_base`` from the centre of mass) would see the target unlit (the sun at a phase
        angle over ``max_phase_angle_deg``: no fix, the estimate the synchronisation holds on ages) — over the
        blend, and for ``after`` instants more (the capture) — and why; an instant per ``next``."""
        c = self.config
        count = math.ceil(flight.duration_s / dt - 1e-9)
        steps = np.arange(1, count + after + 1)
        chunks = pose_chunks(flight, flight.start_s + dt * steps, TargetPath.of_motion(motion[1 : count + after + 1]),
                             flight.start_turns)  # fmt: skip
        poses = (pose for centres, rotations in chunks for pose in zip(centres, rotations, strict=True))
        for k, (centre, rotation) in zip(steps.tolist(), poses, strict=True):
            when = flight.start_s + k * dt
            target, _ = motion[k]
            if self.sun_world is not None:
                angle = phase_angle_deg(self.sun_world, centre - rotation @ centre_in_base, target.translation)
                if angle > c.max_phase_angle_deg:
                    return (f"the camera would see the target unlit (the sun at a phase angle of {angle:.0f} deg) "
                            f"{when - flight.start_s:.1f} s into it")  # fmt: skip
            if k > count:
                continue  # held there: nothing of the target moves against the servicer
            flown = np.array(q, dtype=float)
            flown[3:7] = pin.Quaternion(rotation).coeffs()
            shapes = self.servicer_shapes(flown, q[7:], centre)
            world_fixed = flight.world_fixed_share(when, target)

            def needed(lever: float, when: float = when, world_fixed: float = world_fixed) -> float:
                return c.retreat_clearance_m + 3.0 * uncertainty.followed(when, lever, world_fixed, c.track_timeout_s)

            course = yield from collision_course(shapes, self.target_shapes, [target], [when], needed)
            if course is not None:
                return (
                    f"the target's {course.part} would pass {course.gap_m * 1000:.0f} mm from the synchronising "
                    f"{course.body} {when - flight.start_s:.1f} s into it (< {course.needed_m * 1000:.0f} mm)"
                )
        return None

    @property
    def synchronise_steps(self) -> int:
        """The most ``next`` steps a synchronisation's search of one candidate (a roll, straight or wider) takes
        (its lead: planned by the time it starts)."""
        after = math.ceil(self.capture_planner.limits.duration_s / SynchronisationLimits.check_interval_s - 1e-9)
        predictions, per_roll = self._blend_steps(after)
        return predictions + per_roll + self.capture_planner.limits.steps + 4

    def _blend_steps(self, after: int) -> tuple[int, int]:
        """The most ``next`` steps a blend's search takes, ``after`` instants checked after it: the target's
        prediction, then the durations tried and the check."""
        limits = SynchronisationLimits(max_duration_s=self.config.synchronise_max_s)
        instants = math.ceil(limits.max_duration_s / limits.check_interval_s) + 2 + after
        durations = math.ceil((limits.max_duration_s - limits.min_duration_s) / limits.duration_step_s) + 1
        return (instants // SYNC_PREDICTIONS_PER_STEP,
                durations * (instants // (limits.peak_stride * POSES_PER_STEP) + 2) + instants)  # fmt: skip

    def _leave_synchronisation(self, time: float, q: np.ndarray, v: np.ndarray) -> None:
        """A synchronised servicer no capture follows (safe hold, station keeping: a decline, an abort's retreat
        done) leaves: the exit (``plan_exit``: the blend backwards, to rest straight out from the target beyond
        its reach and ``evade_margin_m``) planned a few steps a period, checked like the blend against the
        predicted target and for the camera's lighting (``_check_synchronisation``, the arm held as it is: a new
        state's use of the arm waits for the exit's end, ``step``), then flown from its start; none
        found: held in the target's frame, and looked for again ``EXIT_RETRY_S`` later. At its end the base is
        braked to rest and the look-out resumes."""
        c, sync = self.config, self.synchronisation
        assert sync is not None
        if sync.leaving:
            if time >= sync.end_s - 1e-9:  # the look-out resumes, afresh (a check begun before held the target still)
                self.synchronisation, self.braking = None, True
                self.course_check, self.next_course_check = None, time
                target = self.estimator.predict(time)[0].translation
                self.notices.append((time, f"left the synchronisation: braked to rest "
                                           f"{float(np.linalg.norm(self.centre.position - target)):.2f} m from the "
                                           f"target's centre"))  # fmt: skip
            return
        done = self.mission.state in (amm.SAFE_HOLD, amm.STATION_KEEPING) and np.abs(v[6:]).max() < ARM_HELD_RAD_S
        if not (self.synchronised and done):
            self.exit_search, self.sync_exit = None, None  # (a new start captures from the synchronised pose)
            return
        exit_flight = self.sync_exit
        if exit_flight is not None and time >= exit_flight.start_s - 1e-9:
            self.synchronisation, self.sync_turns, self.sync_exit = exit_flight, exit_flight.start_turns, None
            self.course_check = None  # (not resumed: it held the target still)
            self.notices.append((time, f"leaving the synchronisation: a {exit_flight.duration_s:g}-s exit"))
            return
        if self.exit_search is None and exit_flight is None and time >= self.next_exit_search:
            lead = math.ceil((sum(self._blend_steps(1)) + 2) / c.rehearsal_steps_per_period + 1) * c.sample_time
            self.exit_search = self._exit(q, time + lead)
        if self.exit_search is None:
            return
        try:
            for _ in range(c.rehearsal_steps_per_period):
                next(self.exit_search)
        except StopIteration as found:
            self.exit_search = None
            if isinstance(found.value, str) or found.value.start_s < time - 1e-9:
                why = found.value if isinstance(found.value, str) else "planned for an instant already gone"
                self.next_exit_search = time + EXIT_RETRY_S
                self.notices.append((time, f"no checked exit from the synchronisation ({why}): held in the "
                                           f"target's frame, looked for again in {EXIT_RETRY_S:g} s"))  # fmt: skip
            else:
                self.sync_exit = found.value

    def exit_distance_m(self, q: np.ndarray) -> float:
        """How far from the target's centre an exit brings the servicer's centre of mass: their bounding spheres
        (the arm as held at ``q``) ``evade_margin_m`` apart."""
        servicer = self.servicer_shapes(q, q[7:])
        return (self.target_reach_m + bounding_radius(((s, p) for s, p, _ in servicer), self.centre.position)
                + self.config.evade_margin_m)  # fmt: skip

    def _exit(self, q: np.ndarray, start_s: float) -> Generator[None, None, Synchronisation | str]:
        """The exit from the synchronisation at ``start_s`` (``plan_exit``) checked against the predicted target."""
        c, sync = self.config, self.synchronisation
        assert sync is not None
        limits = SynchronisationLimits(max_duration_s=c.synchronise_max_s)
        dt = limits.check_interval_s
        instants = start_s + dt * np.arange(math.ceil(limits.max_duration_s / dt - 1e-9) + 3)
        uncertainty = self.estimator.uncertainty()  # (the prediction's, from the same estimate)
        motion: list[Motion] = []
        for motion_at in self.estimator.motion_along(instants, PREDICTION_STEP_S):
            motion.append(motion_at)
            if len(motion) % SYNC_PREDICTIONS_PER_STEP == 0:
                yield
        linear, angular = self.base_acceleration_limits(q)
        flight = yield from plan_exit(sync, start_s, motion, self.exit_distance_m(q), linear, angular, limits)
        if isinstance(flight, str):
            return flight
        base = pin.XYZQUATToSE3(q[:7])
        centre_in_base = base.inverse().act(self.centre.position)
        course = yield from self._check_synchronisation(q, flight, motion, uncertainty, centre_in_base, 0, dt)
        return flight if course is None else course.replace("synchronising", "leaving")

    def _synchronised_wrench(self, time: float, q: np.ndarray, v: np.ndarray, rotation: np.ndarray,
                             rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """The synchronisation's force and torque this period (world), on the target where the estimator has it;
        whether the servicer is on its reference (``SYNC_SETTLED``) is noted for the go."""
        sync = self.synchronisation
        assert sync is not None
        reference, self.sync_turns = sync.reference(time, lambda t: self.estimator.predict(t)[0], self.sync_turns)
        inertia = self.centroidal(q)[0]
        force, torque = sync.wrench(reference, self.centre.mass, inertia, self.centre.position, self.centre.velocity,
                                    rotation, rate)  # fmt: skip
        errors = (float(np.linalg.norm(reference.centre - self.centre.position)),
                  float(np.linalg.norm(reference.velocity - self.centre.velocity)),
                  float(np.linalg.norm(pin.log3(reference.rotation @ rotation.T))),
                  float(np.linalg.norm(reference.rate - rate)))  # fmt: skip
        self.sync_settled = self.synchronised and all(e < b for e, b in zip(errors, SYNC_SETTLED, strict=True))
        return force, torque

    @property
    def base_approach_limits(self) -> BaseApproachLimits:
        c = self.config
        return BaseApproachLimits(max_shift_m=c.base_approach_max_m, max_turn_deg=c.base_approach_max_turn_deg)

    @staticmethod
    def _flown_base(q: np.ndarray, flight: BaseFlight, when: float) -> np.ndarray:
        """``q`` with the base's attitude the flight has at ``when`` (``place_base`` puts it at the centre of mass)."""
        flown = np.array(q, dtype=float)
        flown[3:7] = pin.Quaternion(flight.rotation(when)).coeffs()
        return flown

    def base_acceleration_limits(self, q: np.ndarray) -> tuple[float, float]:
        """The centre of mass's acceleration [m/s²] and the servicer's angular acceleration [rad/s²] a base
        approach may plan, with the arm held at ``q``: 80 % of what the thrusters and the wheels give, the wheels'
        torque shared — 30 % of it for the torque r × f that keeps the force from turning the servicer
        (``base_wrench``), 50 % for the turn about the axis of largest inertia — and 80 % of the force limit."""
        c = self.config
        base = pin.XYZQUATToSE3(q[:7])
        lever = float(np.linalg.norm(self.centre.position - base.translation))
        force = min(0.8 * c.base_force_limit, 0.3 * c.base_torque_limit / max(lever, 1e-6))
        largest = float(np.linalg.eigvalsh(self.centroidal(q)[0]).max())
        return force / self.centre.mass, 0.5 * c.base_torque_limit / largest

    def centroidal(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The servicer's rotational inertia about its centre of mass with the arm locked at ``q`` [kg·m², world]
        and its angular momentum about it at ``v`` [N·m·s, world; zero without v] (Pinocchio's centroidal
        composite inertia and momentum)."""
        velocity = np.zeros(self.servicer.model.nv) if v is None else v
        pin.ccrba(self.servicer.model, self.look_out_data, q, velocity)
        return self.look_out_data.Ig.inertia.copy(), self.look_out_data.hg.angular.copy()

    def _rotation_brake(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The torque [N·m, world] that takes the servicer's angular momentum about its centre of mass to zero at
        the attitude loop's rate (the momentum, not the base's rate: an arm moving meanwhile turns the base at zero
        momentum, which is not to be braked)."""
        return -2.0 * ATTITUDE_BANDWIDTH * self.centroidal(q, v)[1]

    def _sweep(self, time: float, arm: Callable[[float], np.ndarray], times: np.ndarray, margin_sigmas: float = 0.0
               ) -> Generator[None, None, str | None]:  # fmt: skip
        """Whether the target, where the estimator predicts it at ``times`` (lazily), comes closer than
        ``retreat_clearance_m`` (plus ``margin_sigmas`` standard deviations of the predicted position of its point
        nearest the arm) to the arm at ``arm(t)`` (why, or None), an instant per ``next``."""
        c = self.config
        sigma = self.estimator.target_sigma_m()
        poses = self.target_motion(times)
        yield
        for when, (target, _) in zip(times, poses, strict=True):

            def needed_at(lever: float, when: float = when) -> float:
                return c.retreat_clearance_m + margin_sigmas * sigma(when, lever)

            gap, link, part, lever = self.capture_planner.clearance(arm(when), target, needed_at)
            needed = needed_at(lever)
            if not gap >= needed:  # (NaN: no clearance is enough)
                return (f"the target's {part} would pass {gap * 1000:.0f} mm from the waiting {link} in "
                        f"{when - time:.1f} s (< {needed * 1000:.0f} mm)")  # fmt: skip
            yield
        return None

    def _stand_by(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings, report: PeriodReport
                  ) -> Command:  # fmt: skip
        """The standby: the arm stowed along a checked path (the abort's retreat; where the target blocks the
        stowed pose, a decline instead, unless an evasion called before that retreat ends flies the arm out of
        reach: held where it is out there), then held while the target sweeps by; every ``rehearsal_interval_s``,
        the arm as the unfolding from here would fly it (the quintic, the base turning with it at zero
        momentum, eq. 5.5), then unfolded, checked against the target predicted over ``standby_clear_s`` with 3σ
        of margin, a few instants a period: clear, unfold again (``swept_by``). Decline (``not_capturable``)
        after ``standby_max_s`` of it, or at once for a standby past ``max_standbys``."""
        c = self.config
        if not self.stowed:
            command = self._abort(time, q, v, readings, report)
            last = self.mission.history[-1]
            blocked = self.retreat_goal != "stowed" and not self.evading_standby  # (flown out of reach: held there)
            if last.event == "retreated" and last.source == amm.STANDBY and blocked:
                self.mission.event("not_capturable", time, f"not capturable from here: the target sweeps the "
                                   f"waiting arm and blocks its stowed pose ({last.reason})")  # fmt: skip
            elif last.event == "retreated" and last.source == amm.STANDBY:
                self.stowed, self.hold_position = True, q[7:].copy()
            return command
        command = self._hold(q, v, readings, report)
        if self.standbys > c.max_standbys:
            self.mission.event("not_capturable", time, f"not capturable from here: a standby again after "
                               f"{c.max_standbys} (the most a capture takes)")  # fmt: skip
            return command
        if time - self.swept_since >= c.standby_max_s - 1e-9:
            self.mission.event("not_capturable", time, f"not capturable from here: the unfolded arm still not clear "
                               f"of the target after {time - self.swept_since:.1f} s of standby (at most "
                               f"{c.standby_max_s:g} s)")  # fmt: skip
            return command
        evading = self.evasion_goal is not None  # (flying out of the target's reach: judged once at rest out there)
        if self.sweep_check is None and time >= self.next_sweep_check and self.estimator.initialised and not evading:
            self.next_sweep_check = time + c.rehearsal_interval_s
            times = check_instants(time, c.unfold_duration, self.standby_clear_s)
            self.sweep_check = self._sweep(time, self._unfolding_from(time, q), times, margin_sigmas=3.0)
        finished, swept = self._run_sweep_check()
        if finished and swept is None:
            clear = f"{c.retreat_clearance_m * 1000:.0f} mm and 3 sigma from the target for {self.standby_clear_s:g} s"
            self.mission.event("swept_by", time, f"the unfolded arm would keep {clear}: unfold again")
        return command

    def _run_sweep_check(self) -> tuple[bool, str | None]:
        """``rehearsal_steps_per_period`` more instants of the sweep check under way (the standby's, the
        approach's): whether it has finished, and why the arm would be swept (None: clear, or not finished)."""
        if self.sweep_check is None:
            return False, None
        try:
            for _ in range(self.config.rehearsal_steps_per_period):
                next(self.sweep_check)
        except StopIteration as done:
            self.sweep_check = None
            return True, done.value
        return False, None

    def _unfolding_from(self, time: float, q: np.ndarray) -> Callable[[float], np.ndarray]:
        """The arm at a time were the unfolding (the approach's quintic to the unfolded pose, eq. 5.55) to start at
        ``time`` from ``q`` (``_flown_ahead``)."""
        c = self.config
        return self._flown_ahead(time, q, Quintic.between(q[7:].copy(), np.array(c.unfolded_pose), c.unfold_duration))

    def _flown_ahead(self, time: float, q: np.ndarray, path: Quintic, elapsed: float = 0.0
                     ) -> Callable[[float], np.ndarray]:  # fmt: skip
        """The arm at a time were it to fly the joint ``path`` on from ``elapsed`` into it at ``time``, from
        ``q``: the base turning with it at zero momentum (eq. 5.5; steps of ``UNFOLDING_STEP_S``), the centre of
        mass where it is; at the path's end after it. Asked at increasing times, it flies on lazily."""
        state = {"q": np.array(q, dtype=float), "at": elapsed}

        def at(when: float) -> np.ndarray:
            while state["at"] < min(elapsed + when - time, path.duration) - 1e-9:
                dt = min(UNFOLDING_STEP_S, path.duration - state["at"])
                state["q"] = self.capture_planner.advance(state["q"], path(state["at"] + 0.5 * dt)[1], dt)
                state["at"] += dt
            arm = state["q"].copy()
            if state["at"] >= path.duration - 1e-9:
                arm[7:] = path(path.duration)[0]
            return arm

        return at

    def _watch_the_approach(self, time: float, q: np.ndarray) -> None:
        """The arm unfolding (or flying to a standoff) checked like the waiting one: every
        ``rehearsal_interval_s``, flown ahead along its path against the target predicted over
        ``wait_lookahead_s``, a few instants a period; a sweep coming stands by (``target_sweeps``). The
        `near` campaign saw an unfolding after a standby run into a panel (0.2 mm) with nothing watching."""
        c = self.config
        if self.trajectory is None or not self.estimator.initialised:
            return
        if self.sweep_check is None and time >= self.next_sweep_check:
            self.next_sweep_check = time + c.rehearsal_interval_s
            left = max(self.trajectory.duration - (time - self.trajectory_start), 0.0)
            times = check_instants(time, left, c.wait_lookahead_s)
            ahead = self._flown_ahead(time, q, self.trajectory, time - self.trajectory_start)
            self.sweep_check = self._sweep(time, ahead, times)
        finished, swept = self._run_sweep_check()
        if finished and swept is not None:
            self.mission.event("target_sweeps", time, f"{swept}: the arm stows until it has gone by")

    @property
    def standby_clear_s(self) -> float:
        """How long the unfolded arm must stay clear of the target for the standby to end: the unfolding, then
        twice the wait's look ahead (a capture's rehearsal takes about that; a panel's sweep is slow)."""
        return self.config.unfold_duration + 2.0 * self.config.wait_lookahead_s

    @property
    def reposition_steps(self) -> int:
        """The most ``next`` a reposition's search takes: the IK onto the standoff, its path's checks, the rehearsal."""
        reposition = RepositionLimits()
        return reposition.solve_steps + reposition.path_samples + self.capture_planner.limits.steps + 2

    def approach_steps(self, q: np.ndarray) -> int:
        """The most ``next`` a base approach's search from ``q`` takes: its duration grid, its flight's checks,
        the look-out's, the rehearsal."""
        look_out = math.ceil(self.config.evade_lookahead_s / LOOK_AHEAD_S - 1e-9)
        limits = self.base_approach_limits
        linear, angular = self.base_acceleration_limits(q)
        longest = limits.longest_s(linear, angular)
        durations = math.ceil((longest - limits.min_duration_s) / limits.duration_step_s) + 2
        flight_checks = math.ceil(longest / limits.check_interval_s)  # the longest flight's instants
        path_checks = math.ceil(self.config.capture_pose_duration_s * (1.0 / MOVING_CHECK_S + 2.0)) + 2  # its path
        return durations + flight_checks + look_out + path_checks + self.capture_planner.limits.steps + 5

    @property
    def sweep_samples(self) -> int:
        return math.ceil(self.config.wait_lookahead_s / LOOK_AHEAD_S - 1e-9)

    def rehearsal_limits(self) -> RehearsalLimits:
        """What a rehearsed capture must keep: the OBDH's tolerances and reach margin, the dampers' σ_sr and d_uf."""
        c = self.config
        return RehearsalLimits(
            reach_margin_deg=c.reach_margin_deg + c.rehearsal_reach_allowance_deg,
            min_singular_value=self.dampers.sigma_security,
            clearance_m=self.dampers.distance_unsafe, settle_s=c.settle_periods * c.sample_time,
            aligned_position_m=c.aligned_position_m, aligned_angle_deg=c.aligned_angle_deg,
            capture_position_m=c.capture_position_m, capture_angle_deg=c.capture_angle_deg,
            capture_speed_mps=c.capture_speed_mps,
        )  # fmt: skip

    def _wait_for_window(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings, report: PeriodReport
                         ) -> Command:  # fmt: skip
        """Hold the arm and look for a capture window from here (``_window_search``), a few steps a period, each
        look starting late enough to be done by then and ``rehearsal_interval_s`` after the one before; go at the
        start of the first rehearsal that holds (after a base approach: once the flight has brought the base to
        rest); stand by when the target would sweep the arm (``target_sweeps``); decline after ``capture_wait_s``
        without a window."""
        c = self.config
        command = self._hold(q, v, readings, report)
        # Started late enough to be rehearsed by then: the sweep's checks and the rehearsal's steps, a few a period.
        steps = 2 + self.sweep_samples + self.capture_planner.limits.steps
        lead = math.ceil(steps / c.rehearsal_steps_per_period + 1) * c.sample_time
        last = self.last_rehearsal
        due = last is None or time + lead >= last.start_s + c.rehearsal_interval_s - 1e-9
        # (The search waits for rest, or the synchronisation: a rehearsal starts the servicer at rest where it is.)
        flying = self.base_flight is not None or self.braking or self.blending or self.evasion_goal is not None
        if self.window is None and self.rehearsing is None and self.estimator.initialised and due and not flying:
            self.rehearsing = self._window_search(time, q, time + lead)
        if self.rehearsing is not None:
            try:
                for _ in range(c.rehearsal_steps_per_period):
                    next(self.rehearsing)
            except StopIteration as done:
                self.rehearsing = None
                found: str | Rehearsal = done.value
                if isinstance(found, str):  # the target would sweep the waiting arm: stow it until it has gone by
                    self.mission.event("target_sweeps", time, f"{found}: the arm stows until it has gone by")
                    return command
                begins = found.start_s
                for flown in (found.base_flight, found.synchronisation):
                    begins = begins if flown is None else flown.start_s
                if found.capturable and begins < time - 1e-9:  # rehearsed from an instant already gone
                    late = f"rehearsed from t={begins:.2f} s, done at t={time:.2f} s"
                    self.last_rehearsal = dataclasses.replace(found, capturable=False, reason=late, start_s=begins)
                elif found.capturable:
                    self.window = found
                else:
                    self.last_rehearsal = found
        flight = None if self.window is None else self.window.base_flight
        if flight is not None and self.base_flight is None and flight.start_s - 1e-9 <= time < flight.end_s - 1e-9:
            self.base_flight = flight  # the thrust: ``_keep_clear``
            self.base_approaches += 1
            self.mission.event("base_approach", time, f"capture window rehearsed after a base approach: "
                               f"{self.window.reason}")  # fmt: skip
        sync = None if self.window is None else self.window.synchronisation
        if sync is not None and self.synchronisation is None and sync.start_s - 1e-9 <= time < sync.end_s - 1e-9:
            away = float(np.linalg.norm(self.centre.position - sync.start_centre))
            if self.evasion_goal is not None or away > SYNC_SETTLED[0]:
                # The blend starts at rest where it was planned: flown from elsewhere (an evasion since, the
                # look-out's, which also ends a synchronisation under way) it would jump to its reference mid-way.
                self.last_rehearsal = dataclasses.replace(self.window, capturable=False, start_s=time, reason=(
                    f"the servicer was {away:.2f} m from where its synchronisation starts, or evading"))  # fmt: skip
                self.window, sync = None, None
        if sync is not None and self.synchronisation is None and sync.start_s - 1e-9 <= time < sync.end_s - 1e-9:
            self.synchronisation, self.sync_settled, self.sync_turns = sync, False, sync.start_turns  # ``_keep_clear``
            self.course_check, self.next_course_check = None, sync.end_s  # (the look-out resumes at the blend's end)
            self.synchronisations += 1
            self.mission.event("base_approach", time, f"capture window rehearsed after synchronising with the "
                               f"tumble: {self.window.reason}")  # fmt: skip
        if self.synchronisation is not None:  # moving with the target: on its reference
            ready = self.synchronised and self.sync_settled
            if self.window is not None and not ready and time > self.synchronisation.end_s + FLIGHT_SETTLE_S:
                self.last_rehearsal = dataclasses.replace(
                    self.window,
                    capturable=False,
                    reason=(f"the synchronisation was not on its reference {FLIGHT_SETTLE_S:g} s after its blend"),
                )
                self.window = None
        else:
            ready = not flying and float(np.linalg.norm(self.centre.velocity)) < AT_REST_MPS  # (braked: turning too)
        if self.window is not None and time >= self.window.start_s - 1e-9 and ready:
            if self.window.reposition is not None:
                where = "after a base approach" if self.window.base_flight is not None else "from another pose"
                self.mission.event("reposition", time, f"capture window rehearsed {where}: "
                                   f"{self.window.reason}")  # fmt: skip
            else:
                self.mission.event("window", time, f"capture window rehearsed: {self.window.reason}")
        elif self.window is None and not flying and time - self.waiting_since >= c.capture_wait_s - 1e-9:
            last = self.last_rehearsal
            why = (
                last.reason
                if last is not None
                else (
                    "none finished yet"
                    if self.wave_off_reason is None
                    else f"none since the capture {self.wave_off_reason}"
                )
            )
            self.mission.event("not_capturable", time, f"not capturable from here: no capture window in "
                               f"{c.capture_wait_s:g} s of waiting; the last rehearsal: {why}")  # fmt: skip
        return command

    def _keep_clear(self, time: float, q: np.ndarray, v: np.ndarray, command: Command) -> Command:
        """The look-out and the evasion (racoon_obdh.planning.evasion), until the target is held: on a collision
        course the base flies to rest out of the target's reach; the thrust it takes moves the centre of mass
        the OBDH dead-reckons. A base approach's flight (``BaseFlight``: its force, and its torque from the star
        tracker's attitude and the gyro's rate) is over once past its end at rest, in translation and rotation."""
        c = self.config
        force, torque = np.zeros(3), np.zeros(3)
        rotation = pin.XYZQUATToSE3(q[:7]).rotation
        rate = rotation @ v[3:6]  # [rad/s, world]
        speed, spin = float(np.linalg.norm(self.centre.velocity)), float(np.linalg.norm(rate))
        still = speed < AT_REST_MPS and spin < AT_REST_RAD_S
        flight = self.base_flight
        if flight is not None and time >= flight.end_s - 1e-9 and (still or time >= flight.end_s + FLIGHT_SETTLE_S):
            self.base_flight, self.braking = None, not still  # at rest where the capture was rehearsed from (or braked)
        autonomous_wait = self.mission.state == amm.WAIT and self.mission.mode == amm.Mode.AUTONOMOUS
        if self.base_flight is not None and not autonomous_wait:  # checked for the wait only: brought to rest
            self.base_flight, self.braking = None, True
        if self.base_flight is not None:  # the path's velocity over the period, from the reckoned one
            force = self.base_flight.force(time, c.sample_time, self.centre.mass, self.centre.velocity)
            size = float(np.linalg.norm(force))
            force = force * (c.base_force_limit / size) if size > c.base_force_limit else force
            torque = self.base_flight.torque(time, self.centroidal(q)[0], rotation, rate)
        elif self.braking and still:
            self.braking = False
        elif self.braking:
            force = evasion_force(np.zeros(3), self.centre.velocity, self.centre.mass, c.base_force_limit,
                                  c.evade_speed_gain)  # fmt: skip
            torque = self._rotation_brake(q, v)
        if self.synchronisation is not None and (self.mission.holding_target or self.evasion_goal is not None):
            self.synchronisation = None  # the grasp holds the target (the compound is detumbled); an evasion flies
        if self.synchronisation is not None and self.estimator.initialised:
            self._leave_synchronisation(time, q, v)
        if self.synchronisation is not None and self.estimator.initialised:  # moving with the target, to the grasp
            force, torque = self._synchronised_wrench(time, q, v, rotation, rate)
            size = float(np.linalg.norm(force))
            force = force * (c.base_force_limit / size) if size > c.base_force_limit else force
        if self.mission.holding_target or not self.estimator.initialised:
            self.course_check = None
        elif self.evasion_goal is not None:
            self.base_flight, self.braking, force = None, False, np.zeros(3)  # the evasion's loop takes over …
            torque = self._rotation_brake(q, v) if spin >= AT_REST_RAD_S else np.zeros(3)  # … a turn cut short braked
            offset = self.evasion_goal - self.centre.position
            if at_rest(offset, self.centre.velocity):
                self.evasion_goal = None  # out of the target's reach and at rest: the look-out resumes
                self.next_course_check = time
            else:
                force = evasion_force(offset, self.centre.velocity, self.centre.mass, c.base_force_limit,
                                      c.evade_speed_gain)  # fmt: skip
        elif self.base_flight is None and not self.blending:  # (a flight under way was checked as it flies)
            self._look_out(time, q)
        if np.any(force) or np.any(torque):
            base = pin.XYZQUATToSE3(q[:7])
            centre_in_base = base.rotation.T @ (self.centre.position - base.translation)
            wrench, force = base_wrench(force, base.rotation, centre_in_base, c.base_torque_limit, torque)
            command.base_wrench = wrench
        self.thrust = force
        return command

    def _reckon(self, time: float) -> None:
        """The centre of mass at ``time``: the last thrust commanded, held by the dynamics from then on for
        ``COMMAND_HELD_PERIODS`` at most (a late period: its deadline, then no thrust), moved it."""
        elapsed = 0.0 if math.isnan(self.thrust_since) else max(time - self.thrust_since, 0.0)
        held = min(elapsed, COMMAND_HELD_PERIODS * self.config.sample_time)
        self.centre.advance(self.thrust, held)
        self.centre.advance(np.zeros(3), elapsed - held)
        self.thrust_since = time

    def _look_out(self, time: float, q: np.ndarray) -> None:
        """Every ``evade_check_interval_s``, where the target and the servicer's bounding spheres could meet within
        ``evade_lookahead_s``, the target's predicted motion against the servicer, a few instants a period
        (``collision_course``); a collision course found sets the evasion's goal and tells the AMM. The servicer
        with its arm stowed, where the arm goes once it has retreated — but in safe hold and station keeping as
        it is: there the arm stays (a retreat the target blocked may have left it unfolded); and so while aborting
        or standing by, unless the arm is flying its retreat to the stowed pose (a blocked retreat, a given-up one
        or one to the unfolded pose leaves it where it is: the `near` campaign saw a panel come within 4 mm of such
        an arm while the look-out checked the stowed one)."""
        c = self.config
        if self.course_check is None:
            if time < self.next_course_check:
                return
            self.next_course_check = time + c.evade_check_interval_s
            target, twist, _, _ = self.predict_target(time)
            state = self.mission.state
            # Retreating: the arm as it is, unless it is flying its retreat to the stowed pose (a blocked or
            # given-up retreat, or one to the unfolded pose, leaves it where it is).
            stowing = not self.retreat_pending and self.retreat_goal == "stowed" and time >= self.backoff_until
            stowed = self.stowed and self.retreat_goal == "stowed"  # (an evading standby may hold it unfolded)
            retreating = state in (amm.ABORTING, amm.STANDBY) and not (stowing or stowed)
            held = state in (amm.SAFE_HOLD, amm.STATION_KEEPING) or retreating or self.synchronised
            self.course_arm = "where it is held" if held else "stowed"

            def reach_with(shapes: list[tuple[coal.CollisionGeometry, pin.SE3, str]]) -> float:
                return self.target_reach_m + bounding_radius(((s, p) for s, p, _ in shapes), self.centre.position)

            servicer = self.servicer_shapes(q, q[7:] if held else np.array(c.stowed_pose))
            reach = reach_with(servicer)
            if retreating and self.retreat_goal == "unfolded":  # on its way there: an evasion clears both arms
                reach = max(reach, reach_with(self.servicer_shapes(q, np.array(c.unfolded_pose))))
            distance = float(np.linalg.norm(target.translation - self.centre.position))
            if distance - float(np.linalg.norm(twist[:3])) * c.evade_lookahead_s > reach + c.evade_clearance_m:
                return  # no attitude of the target reaches the servicer within the look ahead
            times = check_instants(time, 0.0, c.evade_lookahead_s)
            motion = (pose for pose, _ in self.target_motion(times))
            self.course_check = collision_course(servicer, self.target_shapes, motion, times, c.evade_clearance_m)
            self.course_reach_m = reach
        try:
            for _ in range(c.evade_checks_per_period):
                next(self.course_check)
            return
        except StopIteration as done:
            self.course_check = None
            found: Course | None = done.value
        if found is None or found.time - time > c.evade_lead_s:  # clear, or time to look again (a capture may come)
            return
        if self.synchronisation is not None:  # nothing sweeps by in the target's frame: what is this close already
            # stays so, and an evasion would drop the co-motion next to the target (unchecked) — the arm retreats
            # along a checked path instead, the servicer held where it is in the target's frame
            self.waving_off = False  # a collision course: no capture goes on after the retreat
            self.mission.event("collision_course", time, f"not capturable from here: the target's {found.part} "
                               f"would pass {found.gap_m * 1000:.0f} mm from the synchronised servicer's {found.body} "
                               f"(< {c.evade_clearance_m * 1000:.0f} mm); the arm retreats")  # fmt: skip
            return
        # Away from where the target will be at the course's instant (a drifting one is closer by then).
        target = self.predict_target(found.time)[0].translation
        self.evasion_goal = evasion_goal(self.centre.position, target, self.course_reach_m, c.evade_margin_m)
        flight = float(np.linalg.norm(self.evasion_goal - self.centre.position))
        self.evaded = f"t={time:.1f} s: the target's {found.part} {found.time - time:.1f} s from the {found.body}"
        course = (f"the target's {found.part} would pass {found.gap_m * 1000:.0f} mm from the servicer's {found.body} "
                  f"(its arm {self.course_arm}) in {found.time - time:.1f} s (< {c.evade_clearance_m * 1000:.0f} mm); "
                  f"the base flies {flight:.2f} m away, out of its reach")  # fmt: skip
        autonomous = self.mission.mode == amm.Mode.AUTONOMOUS
        waiting = self.mission.state in (amm.WAIT, amm.APPROACH, amm.STANDBY, amm.STATION_KEEPING) and autonomous
        if waiting and self.synchronisation is None and self.synchronisations < c.max_synchronisations:
            transition = self.mission.event("evade", time, f"{course}, to synchronise with the tumble from there")
            if transition is not None and transition.source == amm.STANDBY:
                # A sweep's standby whose stowed pose was blocked holds the arm unfolded: flown out of the target's
                # reach, it stays so out there (as an evasion's standby does), and is no longer a decline.
                self.evading_standby = True
        else:
            self.waving_off = False  # (as above)
            self.mission.event("collision_course", time, f"not capturable from here: {course}")

    def servicer_shapes(self, q: np.ndarray, joints: np.ndarray, centre: np.ndarray | None = None
                        ) -> list[tuple[coal.CollisionGeometry, pin.SE3, str]]:  # fmt: skip
        """The servicer's bus and arm, the arm at ``joints`` and the centre of mass at ``centre`` (None: where it
        is; zero momentum: the base moves as the arm folds; its attitude is taken as it is): each shape, its world
        placement, its body."""
        model, geometry = self.servicer.model, self.servicer.geometry
        placed = q.copy()
        placed[7:] = joints
        self.place_base(placed, self.look_out_data, centre)
        pin.updateGeometryPlacements(model, self.look_out_data, geometry, self.look_out_geometry_data, placed)
        return [(obj.geometry, self.look_out_geometry_data.oMg[index].copy(), self.body_names.get(index, obj.name))
                for index, obj in enumerate(geometry.geometryObjects)]  # fmt: skip

    def _grasp(self, time: float, readings: Readings) -> int:
        """Close the gripper, then ask the latch sensor; a miss opens it again (the AMM retries)."""
        if self.grasp_closed_at is None:
            self.grasp_closed_at = time
            return GRIPPER_CLOSE
        if readings.holding:
            self.mission.event("grasp_succeeded", time, "gripper latched on the fixture: target held")
            self._build_compound()
            return GRIPPER_KEEP
        if time - self.grasp_closed_at >= self.config.grasp_wait_s - 1e-9:
            self.mission.event("grasp_failed", time, "gripper closed on nothing")
            return GRIPPER_OPEN
        return GRIPPER_KEEP

    def _watch_reach(self, time: float, q: np.ndarray) -> None:
        """The tumble can carry the fixture out of the arm's reach (a start a few seconds late does, in the
        default scenario: joint 1 runs into its limit during close-in). Tracking on against a joint limit
        only drags the arm along it, so the AMM aborts and retreats, saying which joint ran out."""
        joints = q[7:]
        margins = self.servicer.limit_margins_deg(joints)
        self.near_limit = self.near_limit + 1 if margins.min() < self.config.reach_margin_deg else 0
        if self.near_limit >= self.config.reach_periods:
            joint = int(np.argmin(margins))
            reason = (f"capture point out of reach: joint {joint + 1} within {margins[joint]:.1f} deg of its limit "
                      f"for {self.near_limit * self.config.sample_time:.1f} s")  # fmt: skip
            self.near_limit = 0
            if self.mission.event("out_of_reach", time, reason) is not None:
                self._enter(amm.ABORTING, time, q)

    def _held(self, condition: bool) -> bool:
        self.settled = self.settled + 1 if condition else 0
        if self.settled >= self.config.settle_periods:
            self.settled = 0
            return True
        return False

    def _build_compound(self) -> None:
        """The servicer with the target on joint 7 at the nominal grasp (tool frame = capture point)."""
        model = self.servicer.model
        tool = model.frames[self.servicer.tool_frame_id].placement  # in the joint-7 frame
        attachment = tool * self.target_model.capture_point.inverse()  # target body in the joint-7 frame
        compound = pin.Model(model)
        inertia = pin.Inertia(self.target_model.mass, np.zeros(3), self.target_model.inertia)
        compound.appendBodyToJoint(self.servicer.last_joint_id, inertia, attachment)
        self.compound, self.compound_data = compound, compound.createData()

    def _compound_hold(self, q: np.ndarray, v: np.ndarray, readings: Readings) -> Command:
        """Hold the joints (the compound moves as one) and brake the base rotation with its wheels.

        The joints are held by feedback linearisation on the compound's free-floating reduced
        dynamics (eq. 5.7, 5.12 with the target's inertia on joint 7): u = ω² e − 2ω θ̇,
        τ = Ĥu + ĉ + H_bmᵀ H_b⁻¹ w_b. The last term is the wheels' torque that the arm must pass on to
        the target for the compound to turn as one: without it the wheels stop the light servicer and
        the target's momentum drives the held joints round (a synchronised capture's compound, with
        the servicer's orbit in its momentum, folded the arm 140° so). So the wheels brake only as
        hard as the joints can carry (at most HOLD_WHEEL_SHARE of each limit, the rest for the
        feedback), and the feedback is scaled as a whole into what is left, so that its direction
        holds. A plain joint PD fails here: the wrist's counter-rotating mode (joints 5 and 7) has
        little inertia and a damping gain that suits the target's modes drives it into a limit
        cycle at the control rate. The thesis leaves this phase to future work.
        """
        c = self.config
        if self.compound is None:
            self._build_compound()
        assert self.compound is not None and self.compound_data is not None
        dynamics = reduced_dynamics(self.compound, self.compound_data, q, v)
        limit = self.servicer.torque_limit
        wheels = np.concatenate([np.zeros(3), np.clip(-c.detumble_gain * readings.base_rate,
                                                      -c.base_torque_limit, c.base_torque_limit)])  # fmt: skip
        carried = dynamics.transmission @ wheels
        wheels = wheels * largest_fraction(dynamics.bias, carried, HOLD_WHEEL_SHARE * limit)
        feedforward = dynamics.pushed(wheels).bias
        omega = c.hold_bandwidth
        feedback = dynamics.inertia @ (omega**2 * (self.hold_position - q[7:]) - 2.0 * omega * v[6:])
        torque = feedforward + largest_fraction(feedforward, feedback, limit) * feedback
        # The compound's own bias beyond the limits (it turns too fast for the arm to hold): scale into them.
        torque = torque * min(1.0, float(np.min(limit / np.maximum(np.abs(torque), 1e-12))))
        return Command(torque, GRIPPER_KEEP, wheels)

    def _stabilise(self, time: float, q: np.ndarray, v: np.ndarray, readings: Readings, report: PeriodReport
                   ) -> Command:  # fmt: skip
        command = self._compound_hold(q, v, readings)
        # The target's own rate, not only the base's: it hangs on joint 7, which the held joints still move a little
        # (1e-3 rad/s of joint rate is 0.06 deg/s); the tool frame turns with it.
        model, data = self.servicer.model, self.data
        pin.forwardKinematics(model, data, q, v)
        held = pin.getFrameVelocity(model, data, self.servicer.tool_frame_id, pin.LOCAL_WORLD_ALIGNED).angular
        rate_deg = math.degrees(max(float(np.linalg.norm(readings.base_rate)), float(np.linalg.norm(held))))
        if self.mission.state == amm.STABILISATION and self._held(
            rate_deg < self.config.stabilised_rate_deg_s and np.abs(v[6:]).max() < 1e-3
        ):
            self.mission.event("stabilised", time, f"compound rate {rate_deg:.3f} deg/s")
        return command
