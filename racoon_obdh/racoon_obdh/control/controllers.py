"""The NMPC of thesis ch. 5 and the RMAC baseline behind one interface.

Both take the estimated state (the full free-flyer configuration q and velocity v, whose joint
part comes from the observer) and the joint reference over the horizon, and return joint torques
with diagnostics. The NMPC step (Fig. 5.5): reduced dynamics and feedback linearisation
(eq. 5.7, 5.12), the condensed prediction and cost (eq. 5.24–5.27), the constraint sets
(eq. 5.29–5.37), the prioritised QP (§5.4.2), then τ = Ĥ(u(k−1) + Δu*(k)) + ĉ.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from racoon_obdh.control import constraints
from racoon_obdh.control.model import DoubleIntegrator, reduced_dynamics
from racoon_obdh.control.prediction import Prediction
from racoon_obdh.control.qp import ConstraintSet, DAQPSolver, ProxQPSolver, WorkingSet, solve_prioritized


@dataclass
class Diagnostics:
    controller: str
    solve_time_ms: float = 0.0
    model_time_ms: float = 0.0
    condense_time_ms: float = 0.0
    constraints_time_ms: float = 0.0
    qp_time_ms: float = 0.0
    qp_iterations: int = 0
    qp_status: str = "not_used"
    active: dict[str, int] = field(default_factory=dict)
    softened: dict[str, int] = field(default_factory=dict)
    requested_torque: np.ndarray | None = None  # before any clipping
    predicted_positions: np.ndarray | None = None  # Np × n joint positions over the horizon


@dataclass(frozen=True)
class NMPCConfig:
    """Thesis §5.5.1: Ts = 0.01 s, Np = 20, Nc = 5, Q = E, T = 0.05 E."""

    sample_time: float = 0.01
    horizon: int = 20
    control_horizon: int = 5
    position_weight: float = 1.0
    rate_weight: float = 1.0
    input_weight: float = 0.05
    torque_form: str = "exact"  # "exact" (τ limits as rows in ΔU) or "box" (eq. 5.30–5.36)
    solver: str = "daqp"  # "daqp" or "proxqp" (see NMPC.__init__; bench/nmpc compares them)
    working_set: bool = True  # screen the QP's rows (qp.WorkingSet): the same solution, faster
    joint_limits: bool = True


# The QP solvers the NMPC may use: both keep every hard row of a feasible hard set (test_qp).
NMPC_SOLVERS: dict[str, type[DAQPSolver] | type[ProxQPSolver]] = {"daqp": DAQPSolver, "proxqp": ProxQPSolver}


class NMPC:
    name = "nmpc"

    def __init__(
        self,
        model: pin.Model,
        torque_limit: np.ndarray,
        position_lower: np.ndarray,
        position_upper: np.ndarray,
        rate_limit: np.ndarray,
        config: NMPCConfig | None = None,
    ) -> None:
        self.config = config or NMPCConfig()
        if self.config.solver not in NMPC_SOLVERS:
            # Hildreth's procedure (qp.HildrethSolver) stays the thesis's baseline in bench/nmpc, not a
            # controller's solver: it needs up to 50 000 sweeps in Python on a tight problem (seconds,
            # against a 10-ms period), and a sweep limit reached on a feasible hard set reads as
            # infeasible, which would drop the hard rows (test_qp's property tests hold for DAQP and ProxQP).
            raise ValueError(f"the NMPC solves its QP with one of {sorted(NMPC_SOLVERS)}, got {self.config.solver!r}")
        self.model = model
        self.data = model.createData()
        if self.config.torque_form not in ("exact", "box"):
            raise ValueError(f"torque_form must be 'exact' or 'box', got {self.config.torque_form!r}")
        self.n = model.nv - 6
        self.plant = DoubleIntegrator(self.n, self.config.sample_time)
        self.prediction = Prediction.build(self.plant, self.config.horizon, self.config.control_horizon)
        c = self.config
        self.output_weight = np.diag([c.position_weight] * self.n + [c.rate_weight] * self.n)
        self.input_weight = c.input_weight * np.eye(self.n)
        self.torque_limit = torque_limit
        self.position_lower, self.position_upper, self.rate_limit = position_lower, position_upper, rate_limit
        solver = NMPC_SOLVERS[c.solver]()
        self.solver = WorkingSet(solver) if c.working_set else solver
        # Θ, Q and T do not change: the Hessian and the gradient map are computed once.
        self.hessian, self.gradient_map = self.prediction.cost_matrices(self.output_weight, self.input_weight)
        self.last_input = np.zeros(self.n)

    def reset(self) -> None:
        self.last_input = np.zeros(self.n)

    def step(
        self,
        q: np.ndarray,
        v: np.ndarray,
        reference: np.ndarray,
        dampers: list[constraints.VelocityDamper] | None = None,
        base_wrench: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Diagnostics]:
        """``reference``: Np × 2n rows of [θ_ref, θ̇_ref] for k+1 … k+Np; ``dampers``: the passive
        constraints active now (from the planner's control points and singular values); ``base_wrench``:
        the base's thrust and wheel torque (base frame), which the joints then carry (``pushed``)."""
        started = time.perf_counter()
        diagnostics = Diagnostics(self.name)
        dynamics = reduced_dynamics(self.model, self.data, q, v)
        if base_wrench is not None:
            dynamics = dynamics.pushed(base_wrench)
        t_model = time.perf_counter()
        state = np.concatenate([q[7:], v[6:]])
        p = self.hessian
        free = self.prediction.free_response(state, self.last_input)  # the outputs with ΔU = 0
        q_vec = self.gradient_map @ (reference.reshape(-1) - free)
        t_condense = time.perf_counter()
        build = constraints.torque_exact if self.config.torque_form == "exact" else constraints.torque_box
        sets: list[ConstraintSet] = [build(dynamics, self.prediction, self.last_input, self.torque_limit)]
        if self.config.joint_limits:
            sets.append(constraints.output_limits(self.prediction, state, self.last_input, self.position_lower,
                                                  self.position_upper, self.rate_limit))  # fmt: skip
        if dampers:
            priorities = {"joint_limits": 1, "collision": 2, "singularity": 3}
            sets += constraints.damper_sets(
                dampers, self.prediction, state, self.last_input, self.config.sample_time, priorities
            )
        t_constraints = time.perf_counter()
        result = solve_prioritized(p, q_vec, sets, self.solver)
        t_qp = time.perf_counter()
        predicted = free + self.prediction.theta @ result.solution
        diagnostics.predicted_positions = predicted.reshape(self.config.horizon, 2 * self.n)[:, : self.n]
        u = self.last_input + result.solution[: self.n]
        torque = dynamics.torque(u)
        clipped = np.clip(torque, -self.torque_limit, self.torque_limit)
        if not np.array_equal(clipped, torque):  # only on the fallback path: keep u consistent with τ
            u = dynamics.acceleration(clipped)
        diagnostics.requested_torque = clipped.copy()  # what the NMPC commands (step 2's clip included)
        self.last_input = u
        diagnostics.model_time_ms = (t_model - started) * 1000
        diagnostics.condense_time_ms = (t_condense - t_model) * 1000
        diagnostics.constraints_time_ms = (t_constraints - t_condense) * 1000
        diagnostics.qp_time_ms = (t_qp - t_constraints) * 1000
        diagnostics.solve_time_ms = (time.perf_counter() - started) * 1000
        diagnostics.qp_iterations = result.iterations
        diagnostics.qp_status = result.status
        diagnostics.active = result.active
        diagnostics.softened = {name: 1 for name in result.relaxed}
        return clipped, diagnostics


@dataclass(frozen=True)
class TaskRMACConfig:
    """Gains of the task-space RMAC: K_p = ω², K_d = 2ζω on the tool pose; K_n damps the null space."""

    natural_frequency: float = 20.0  # [rad/s]
    damping_ratio: float = 1.0
    null_space_damping: float = 5.0  # [1/s]
    null_space_stiffness: float = 25.0  # [1/s²], towards the joint path when one is given


class TaskRMAC:
    """Resolved motion acceleration control with the generalized Jacobian (Umetani and Yoshida 1989;
    thesis §5.5.2):

        θ̈ = J_g⁺ (ẍ_d + K_d (ẋ_d − ẋ) + K_p e − J̇_g θ̇) + (E − J_g⁺ J_g)(K_s (θ_d − θ) − K_n θ̇),
        τ = Ĥ θ̈ + ĉ

    on the tool pose (e: position error and the orientation error log(R_d R_eᵀ)). J̇_g θ̇ is a central
    difference of J_g along the current motion (q ± h v). The 7th degree of freedom follows the joint
    path θ_d in the null space when one is given (else it is only damped): this is the baseline the
    thesis compares against, and like the joint-space RMAC it knows no torque limit.
    """

    name = "rmac"

    def __init__(self, kinematics: object, model: pin.Model, config: TaskRMACConfig | None = None) -> None:
        self.kinematics = kinematics  # a racoon_obdh.planning.servicer_kinematics.ServicerKinematics
        self.probe = type(kinematics)(kinematics.servicer)
        self.model = model
        self.data = model.createData()
        self.config = config or TaskRMACConfig()

    def _tool_jacobian_at(self, q: np.ndarray) -> np.ndarray:
        self.probe.update(q)
        return self.probe.tool_jacobian()

    def step(self, q: np.ndarray, v: np.ndarray, pose: pin.SE3, twist: np.ndarray, acceleration: np.ndarray,
             joint_path: np.ndarray | None = None) -> tuple[np.ndarray, Diagnostics]:  # fmt: skip
        """``pose``, ``twist`` [v, ω] and ``acceleration`` of the tool reference, world axes."""
        started = time.perf_counter()
        c = self.config
        kp, kd = c.natural_frequency**2, 2.0 * c.damping_ratio * c.natural_frequency
        self.kinematics.update(q)
        jacobian = self.kinematics.tool_jacobian()
        tool = self.kinematics.tool_pose()
        rates = v[6:]
        error = np.concatenate([pose.translation - tool.translation, pin.log3(pose.rotation @ tool.rotation.T)])
        h = 1e-6
        drift = (
            (self._tool_jacobian_at(pin.integrate(self.model, q, h * v)) - self._tool_jacobian_at(
                pin.integrate(self.model, q, -h * v))) / (2 * h)
        ) @ rates  # fmt: skip
        inverse = np.linalg.pinv(jacobian)
        command = inverse @ (acceleration + kd * (twist - jacobian @ rates) + kp * error - drift)
        secondary = -c.null_space_damping * rates
        if joint_path is not None:
            secondary = secondary + c.null_space_stiffness * (joint_path - q[7:])
        command += (np.eye(len(rates)) - inverse @ jacobian) @ secondary
        dynamics = reduced_dynamics(self.model, self.data, q, v)
        torque = dynamics.torque(command)
        diagnostics = Diagnostics(self.name, solve_time_ms=(time.perf_counter() - started) * 1000)
        diagnostics.requested_torque = torque.copy()
        return torque, diagnostics


@dataclass(frozen=True)
class RMACConfig:
    """Resolved-acceleration gains: θ̈ = θ̈_d + K_d(θ̇_d − θ̇) + K_p(θ_d − θ) (critically damped)."""

    natural_frequency: float = 20.0  # [rad/s]: aggressive, as a baseline that ignores the limits
    damping_ratio: float = 1.0


class RMAC:
    """Resolved motion acceleration control (Luh et al. 1980; Umetani and Yoshida 1989) in joint space:
    τ = Ĥ(θ̈_d + K_d ė + K_p e) + ĉ with the free-floating reduced dynamics (eq. 5.7). It knows
    no limit; the dynamics saturates what it requests."""

    name = "rmac"

    def __init__(self, model: pin.Model, config: RMACConfig | None = None) -> None:
        self.model = model
        self.data = model.createData()
        self.config = config or RMACConfig()

    def step(self, q: np.ndarray, v: np.ndarray, position: np.ndarray, rate: np.ndarray,
             acceleration: np.ndarray) -> tuple[np.ndarray, Diagnostics]:  # fmt: skip
        started = time.perf_counter()
        c = self.config
        kp, kd = c.natural_frequency**2, 2.0 * c.damping_ratio * c.natural_frequency
        dynamics = reduced_dynamics(self.model, self.data, q, v)
        command = acceleration + kd * (rate - v[6:]) + kp * (position - q[7:])
        torque = dynamics.torque(command)
        diagnostics = Diagnostics(self.name, solve_time_ms=(time.perf_counter() - started) * 1000)
        diagnostics.requested_torque = torque.copy()
        return torque, diagnostics
