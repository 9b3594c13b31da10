"""Chapter 5's model, prediction, constraints, observer and controllers."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.models import load_servicer
from racoon_obdh.control import constraints
from racoon_obdh.control.controllers import NMPC, NMPCConfig
from racoon_obdh.control.model import DoubleIntegrator, largest_fraction, reduced_dynamics
from racoon_obdh.control.observer import JointKalmanFilter, steady_state_gain
from racoon_obdh.control.prediction import Prediction
from racoon_obdh.control.qp import ProxQPSolver, solve_prioritized


@pytest.fixture(scope="module")
def servicer():
    return load_servicer()


def random_state(servicer, rng):
    model = servicer.model
    q = pin.integrate(model, pin.neutral(model), rng.normal(scale=0.5, size=model.nv))
    joints = rng.normal(scale=0.3, size=7)
    data = model.createData()
    centroidal = pin.computeCentroidalMap(model, data, q)
    base = -np.linalg.solve(centroidal[:, :6], centroidal[:, 6:] @ joints)  # zero momentum: free floating
    return q, np.concatenate([base, joints])


def test_reduced_dynamics_predict_the_free_floating_joint_accelerations(servicer) -> None:
    """Eq. 5.7: θ̈ = H*⁻¹(τ − c*) is what ABA gives the joints with no base wrench."""
    rng = np.random.default_rng(3)
    model, data = servicer.model, servicer.model.createData()
    for _ in range(10):
        q, v = random_state(servicer, rng)
        torque = rng.normal(size=7)
        dynamics = reduced_dynamics(model, data, q, v)
        aba = pin.aba(model, data, q, v, np.concatenate([np.zeros(6), torque]))
        assert np.allclose(dynamics.acceleration(torque), aba[6:], atol=1e-9)
        assert np.all(np.linalg.eigvalsh(dynamics.inertia) > 0)
        assert np.allclose(dynamics.torque(aba[6:]), torque, atol=1e-9)  # eq. 5.12 inverts it


def test_with_a_base_wrench_the_joint_torques_that_carry_it_keep_the_commanded_joint_accelerations(servicer) -> None:
    """τ = Ĥu + ĉ + H_bmᵀ H_b⁻¹ w_b (``pushed``): with the base pushed (thrusters, wheels) ABA still gives the joints u;
    without the last term it does not (the base's push reaches the joints)."""
    rng = np.random.default_rng(5)
    model, data = servicer.model, servicer.model.createData()
    for _ in range(10):
        q, v = random_state(servicer, rng)
        u, wrench = rng.normal(size=7), np.concatenate([rng.normal(scale=20.0, size=3), rng.normal(scale=2.0, size=3)])
        dynamics = reduced_dynamics(model, data, q, v)
        carried = pin.aba(model, data, q, v, np.concatenate([wrench, dynamics.pushed(wrench).torque(u)]))
        assert np.allclose(carried[6:], u, atol=1e-9)
        ignored = pin.aba(model, data, q, v, np.concatenate([wrench, dynamics.torque(u)]))
        assert not np.allclose(ignored[6:], u, atol=1e-3)


def test_largest_fraction_is_the_longest_step_that_stays_within_the_bounds() -> None:
    bound = np.array([1.0, 2.0])
    assert largest_fraction(np.array([0.5, 0.0]), np.array([1.0, 1.0]), bound) == pytest.approx(0.5)
    assert largest_fraction(np.array([0.5, 0.0]), np.array([-3.0, 0.0]), bound) == pytest.approx(0.5)
    assert largest_fraction(np.zeros(2), np.array([0.1, -0.1]), bound) == 1.0
    assert largest_fraction(np.array([1.5, 0.0]), np.array([1.0, 0.0]), bound) == 0.0  # already out: not further …
    assert largest_fraction(np.array([1.5, 0.0]), np.array([-4.0, 0.0]), bound) == pytest.approx(0.75)  # … back
    for s in (0.0, 0.3, 0.7):  # the step found keeps every component in its bound
        start, step = np.array([s, -s]), np.array([2.0, 5.0])
        assert np.all(np.abs(start + largest_fraction(start, step, bound) * step) <= bound + 1e-12)


def test_the_condensed_prediction_matches_stepping_the_model() -> None:
    plant = DoubleIntegrator(2, 0.01)
    prediction = Prediction.build(plant, horizon=6, control_horizon=3)
    rng = np.random.default_rng(4)
    x, u_prev, du = rng.normal(size=4), rng.normal(size=2), rng.normal(size=6)
    stacked = prediction.free_response(x, u_prev) + prediction.theta @ du
    state, u = x.copy(), u_prev.copy()
    for i in range(6):
        if i < 3:
            u = u + du[2 * i : 2 * i + 2]
        state = plant.a @ state + plant.b @ u
        assert np.allclose(stacked[4 * i : 4 * i + 4], state)
    with pytest.raises(ValueError, match="Nc"):
        Prediction.build(plant, 3, 5)


def test_the_box_translation_admits_torques_beyond_the_limits(servicer) -> None:
    """Why the exact form is the default: eq. 5.33's box on u contains corners outside the torque box."""
    rng = np.random.default_rng(5)
    model, data = servicer.model, servicer.model.createData()
    q, v = random_state(servicer, rng)
    dynamics = reduced_dynamics(model, data, q, v)
    u_min, u_max = constraints.input_box(dynamics, servicer.torque_limit)
    corners = rng.integers(0, 2, size=(200, 7))
    worst = max(np.max(np.abs(dynamics.torque(np.where(c, u_max, u_min))) / servicer.torque_limit) for c in corners)
    assert worst > 1.5
    prediction = Prediction.build(DoubleIntegrator(7, 0.01), 20, 5)
    exact = constraints.torque_exact(dynamics, prediction, np.zeros(7), servicer.torque_limit)
    p, qv = np.eye(35), -50.0 * np.ones(35)  # a cost that wants far more than the limits give
    solution = solve_prioritized(p, qv, [exact], ProxQPSolver()).solution
    assert np.all(np.abs(dynamics.torque(solution[:7])) <= servicer.torque_limit + 1e-6)


def test_the_steady_state_gain_is_the_riccati_solution_and_the_filter_converges_to_it() -> None:
    plant = DoubleIntegrator(2, 0.01)
    kf = JointKalmanFilter(plant, 1e-3, 1e-2, 0.5)
    covariance, gain = steady_state_gain(plant.a, plant.c, kf.filter.Q, kf.filter.R)
    innovation = np.linalg.inv(plant.c @ covariance @ plant.c.T + kf.filter.R)
    posterior = covariance - covariance @ plant.c.T @ innovation @ plant.c @ covariance
    riccati = plant.a @ posterior @ plant.a.T + kf.filter.Q
    assert np.allclose(riccati, covariance, atol=1e-14)  # eq. 5.20
    rng = np.random.default_rng(6)
    truth = np.array([0.1, -0.2, 0.0, 0.0])
    traces = []
    errors = []
    for k in range(2000):
        u = np.array([np.sin(0.01 * k), 0.3])
        truth = plant.a @ truth + plant.b @ u
        y = truth + rng.normal(0, [1e-3, 1e-3, 1e-2, 1e-2])
        estimate = kf.update(y[:2], y[2:], u)
        traces.append(np.trace(kf.covariance))
        errors.append(estimate - truth)
    assert traces[-1] < traces[5]  # the error covariance shrinks
    assert np.allclose(kf.filter.K, gain, atol=1e-6)  # and the gain settles on eq. 5.21's
    measured = np.array(errors[500:])
    assert measured[:, 0].std() < 1e-3  # better than the raw encoder noise
    assert kf.converged  # so the filter went on with K_ob(∞) ...
    varying = JointKalmanFilter(plant, 1e-3, 1e-2, 0.5)
    varying.update(np.zeros(2), np.zeros(2), np.zeros(2))
    varying.filter.x, varying.filter.P = kf.filter.x.copy(), kf.filter.P.copy()
    for k in range(200):  # ... which is the time-varying filter's estimate to the convergence tolerance
        u, y = np.array([0.1 * k, -0.2]), rng.normal(0, [1e-3, 1e-3, 1e-2, 1e-2])
        steady, exact = kf.update(y[:2], y[2:], u), varying.update(y[:2], y[2:], u)
        varying.converged = False
        assert np.allclose(steady, exact, rtol=0.0, atol=1e-9)


def test_the_nmpc_respects_the_torque_limits_for_a_reference_it_cannot_follow(servicer) -> None:
    controller = NMPC(servicer.model, servicer.torque_limit, servicer.position_lower, servicer.position_upper,
                      servicer.velocity_limit, NMPCConfig())  # fmt: skip
    q = pin.neutral(servicer.model)
    q[7:] = [0.0, -1.0, 0.0, 0.5, 0.0, 0.0, 0.0]
    v = np.zeros(13)
    reference = np.tile(np.concatenate([q[7:] + 1.0, np.zeros(7)]), (20, 1))  # a 1-rad step on every joint
    data = servicer.model.createData()
    peak = 0.0
    for _ in range(40):  # closed loop on the free-floating model, 10 ms steps
        torque, diagnostics = controller.step(q, v, reference)
        assert np.all(np.abs(diagnostics.requested_torque) <= servicer.torque_limit + 1e-6)
        peak = max(peak, float(np.max(np.abs(torque) / servicer.torque_limit)))
        for _ in range(10):
            a = pin.aba(servicer.model, data, q, v, np.concatenate([np.zeros(6), torque]))
            v = v + 0.001 * a
            q = pin.integrate(servicer.model, q, 0.001 * v)
    assert peak > 0.99  # it uses all it has, and never more
    assert diagnostics.qp_status in ("solved", "relaxed")
    assert diagnostics.predicted_positions.shape == (20, 7)


def test_unfold_reproduction(tmp_path) -> None:
    from racoon_obdh.control.repro_unfold import main

    assert main(["--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["nmpc"]["max_torque_ratio"] <= 1.0 and metrics["nmpc"]["torque_limit_violations"] == 0
    assert metrics["nmpc"]["final_joint_error"] < np.radians(0.1)
    assert metrics["rmac_joint"]["final_joint_error"] < np.radians(0.1)
    # The GJM RMAC starts at the folded arm's singularity (σ_min ≈ 1e-4) and ends on another IK branch.
    assert metrics["rmac"]["final_joint_error"] > metrics["nmpc"]["final_joint_error"]
    assert (tmp_path / metrics["figure"]).stat().st_size > 20_000


def test_velocity_dampers_bound_the_next_joint_rates() -> None:
    from racoon_obdh.control.constraints import DamperParameters, collision_damper, damper_sets, singularity_dampers

    p = DamperParameters()
    jacobian = np.vstack([np.eye(3, 7), np.zeros((0, 7))])
    assert collision_damper(np.array([1.0, 0.0, 0.0]), jacobian, 0.2, p) is None  # outside d_if: λ = 0
    damper = collision_damper(np.array([1.0, 0.0, 0.0]), jacobian, 0.04, p)
    assert damper.hard  # inside d_sr
    aim = 0.02 + p.distance_margin  # d_uf plus the design margin
    assert damper.lower == pytest.approx(-p.collision_gain * (0.04 - aim) / (0.10 - aim))
    soft = singularity_dampers(np.ones((1, 7)), np.array([0.04]), p)[0]
    assert not soft.hard and soft.lower < 0
    prediction = Prediction.build(DoubleIntegrator(7, 0.01), 20, 5)
    state = np.concatenate([np.zeros(7), np.full(7, 0.1)])
    sets = damper_sets([damper, soft], prediction, state, np.zeros(7), 0.01, {"collision": 2, "singularity": 3})
    collision = next(s for s in sets if s.name == "collision")
    # aᵀ(θ̇ + Ts Δu0) ≥ b  ⇔  −Ts aᵀ Δu0 ≤ aᵀθ̇ − b
    du = np.zeros(35)
    du[0] = (damper.lower - 0.1) / 0.01  # exactly on the bound
    assert collision.matrix @ du == pytest.approx(collision.upper)
    assert {s.name for s in sets} == {"collision", "singularity"}


@pytest.mark.parametrize("name", ["ring", "line"])
def test_tracking_reproductions(tmp_path, name) -> None:
    from racoon_obdh.control.repro_tracking import line_main, ring_main

    assert (ring_main if name == "ring" else line_main)(["--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    if name == "ring":
        assert metrics["min_distance"] >= metrics["d_uf"] - 1e-6  # the requirement (1e-6: numerical)
        assert metrics["unconstrained_min_distance"] < metrics["d_uf"]
        assert metrics["anti_collision_activations"] > 0 and len(metrics["obstacles"]) == 3
    else:
        assert metrics["min_sigma"] >= metrics["sigma_uf"] - 1e-6  # the requirement (1e-6: numerical)
        assert metrics["unconstrained_min_sigma"] < metrics["sigma_uf"]
        assert metrics["anti_singularity_activations"] > 0
    assert metrics["max_torque_ratio"] <= 1.0 + 1e-9
    assert (tmp_path / metrics["figure"]).stat().st_size > 20_000
