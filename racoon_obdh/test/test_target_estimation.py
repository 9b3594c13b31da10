"""The target estimator on the simulator's tumbling target seen through the noisy, dropping sensor."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.models import load_servicer, load_target
from racoon_dynamics.rigid_body import TorqueFreeBody
from racoon_dynamics.sensors import SensorConfig, SensorSuite
from racoon_obdh.onboard import OnboardComputer, OnboardConfig, Readings
from racoon_obdh.target_estimation import TargetEstimator


@pytest.fixture(scope="module")
def run():
    target = load_target()
    body = TorqueFreeBody(target.mass, target.inertia)
    rotation = pin.rpy.rpyToMatrix(0.0, np.radians(-147.0), 0.0)
    state = body.state_from_rate(np.array([-1.0, 0.0, 2.35]), rotation, np.array([0.002, 0.0, -0.001]),
                                 rotation @ np.radians([0.5, 2.0, 1.0]))  # fmt: skip
    sensors = SensorSuite(SensorConfig(seed=3, navigation_loss_probability=0.05))
    base = pin.SE3(pin.rpy.rpyToMatrix(0.01, -0.02, 0.03), np.array([0.01, 0.0, 0.0]))
    estimator = TargetEstimator(target.capture_point, target.inertia)
    errors = []
    dropped = 0
    for k in range(6000):  # 60 s at 100 Hz
        t = k * 0.01
        true_pose = pin.SE3(state.rotation, state.position)
        measurement = sensors.navigation(t, base, true_pose)
        dropped += measurement is None and abs(t * 20 - round(t * 20)) < 1e-6
        estimator.step(t, base, None if measurement is None else measurement.pose_in_base)
        if estimator.initialised and t > 20.0:
            estimate, twist, capture, _capture_twist = estimator.predict(t)
            true_capture = true_pose * target.capture_point
            errors.append((
                np.linalg.norm(estimate.translation - true_pose.translation),
                np.degrees(np.linalg.norm(pin.log3(estimate.rotation.T @ true_pose.rotation))),
                np.degrees(np.linalg.norm(twist[3:] - body.world_rate(state))),
                np.linalg.norm(capture.translation - true_capture.translation),
            ))  # fmt: skip
        state = body.step(state, 0.01)
    return np.array(errors), dropped, estimator, body, state, target


def test_the_estimate_beats_the_raw_measurement(run) -> None:
    errors, dropped, *_ = run
    assert dropped > 20  # the sensor did drop measurements
    position, attitude, rate, capture = errors.T
    assert np.percentile(position, 95) < 0.003  # raw position noise: 5 mm per axis
    assert np.percentile(attitude, 95) < 0.3  # raw attitude noise: 0.5° per axis (≈ 1.4° p95 as a 3-D angle)
    assert np.percentile(rate, 95) < 0.05  # body rate to within 0.05 °/s of the truth
    assert np.percentile(capture, 95) < 0.005


def test_prediction_over_the_horizon_follows_the_true_motion(run) -> None:
    _, _, estimator, body, state, _target = run
    predicted, _, _, _ = estimator.predict(60.0 + 0.2)  # the MPC horizon: 20 periods of 10 ms
    future = state  # ``state`` is the truth at t = 60 s
    for _ in range(20):
        future = body.step(future, 0.01)
    assert np.linalg.norm(predicted.translation - future.position) < 0.005
    assert np.degrees(np.linalg.norm(pin.log3(predicted.rotation.T @ future.rotation))) < 0.5


def test_a_predicted_path_is_the_predictions_at_its_times_in_one_pass(run) -> None:
    """predict_path is predict at each time, the model stepped once along them (the abort's retreat check);
    with 50-ms steps over 4 s it stays within 0.1 mm and 0.01° of the 10-ms prediction."""
    _, _, estimator, _, _, _ = run
    times = 60.0 + np.linspace(0.4, 4.0, 10)
    exact = [estimator.predict(t)[0] for t in times]
    for fine, pose in zip(estimator.predict_path(times), exact, strict=True):
        assert np.allclose(fine.homogeneous, pose.homogeneous, atol=1e-12)
    for coarse, pose in zip(estimator.predict_path(times, 0.05), exact, strict=True):
        assert np.linalg.norm(coarse.translation - pose.translation) < 1e-4
        assert np.degrees(np.linalg.norm(pin.log3(coarse.rotation.T @ pose.rotation))) < 0.01


def test_a_prediction_goes_on_from_an_earlier_one_with_the_same_numbers(run) -> None:
    """predict keeps where its model got to (a long gap without a fix: the target unlit): predictions in any order,
    near and far, are bit for bit ``predict_motion``'s from the estimate, and a new estimate starts afresh."""
    _, _, estimator, _, _, target = run
    fresh = TargetEstimator(target.capture_point, target.inertia)
    fresh.initialise(pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([0.0, 1.0, 2.0])), 10.0)
    fresh.filter.x[9:] = np.radians([0.5, -2.0, 1.0])
    for probe in (estimator, fresh):
        start = probe.time
        for ahead in (0.013, 0.2, 30.0, 30.05, 0.5, 12.34, 30.001, 61.0, 0.013):
            cached = probe.predict(start + ahead)
            ((pose, twist),) = probe.predict_motion([start + ahead])
            assert np.array_equal(cached[0].homogeneous, pose.homogeneous) and np.array_equal(cached[1], twist)
    before = fresh.predict(40.0)[0]
    fresh.step(10.05, pin.SE3.Identity(), pin.SE3(before.rotation, before.translation + np.array([0.01, 0.0, 0.0])))
    ((pose, _),) = fresh.predict_motion([40.0])
    assert np.array_equal(fresh.predict(40.0)[0].homogeneous, pose.homogeneous)  # the new estimate's, not the old


def test_a_prediction_further_on_takes_only_the_steps_past_the_last_one(run) -> None:
    """Without a fix for 60 s, the next period's prediction integrates 10 ms of the model, not the 60 s again."""
    _, _, _, _, _, target = run
    probe = TargetEstimator(target.capture_point, target.inertia)
    probe.initialise(pin.SE3(pin.exp3(np.array([0.2, 0.1, -0.3])), np.array([0.5, 1.0, 2.0])), 0.0)
    probe.filter.x[9:] = np.radians([1.0, -1.5, 2.0])
    steps = []
    model = probe._transition

    def counted(state: np.ndarray, dt: float) -> np.ndarray:
        steps.append(dt)
        return model(state, dt)

    probe._transition = counted  # type: ignore[method-assign]
    probe.predict(60.0)
    assert 6000 <= len(steps) <= 6001  # (the last one partial where the sum of the steps falls short by roundoff)
    steps.clear()
    probe.predict(60.01)
    assert len(steps) <= 2  # a whole step on from the cursor, and at most one partial


def test_the_sigma_points_step_row_wise_to_the_bit_of_the_single_step(run) -> None:
    """The UKF's sigma points go through the model at once (``_transitions``): each row is ``_transition``'s
    number to the bit, with and without the inertia."""
    _, _, estimator, _, _, target = run
    sigmas = estimator.filter.points_fn.sigma_points(estimator.filter.x, estimator.filter.P)
    sigmas[:, 9:] += np.radians([1.0, -2.0, 3.0])  # a brisk tumble, so Euler's equations matter
    for probe in (estimator, TargetEstimator(target.capture_point)):
        stepped = probe._transitions(sigmas, 0.05)
        assert stepped.shape == sigmas.shape
        for row, sigma in zip(stepped, sigmas, strict=True):
            assert np.array_equal(row, probe._transition(sigma, 0.05))
    with_inertia = estimator._transitions(sigmas, 0.05)
    assert not np.array_equal(with_inertia[:, 9:], stepped[:, 9:])  # Euler's equations did turn the rates


def test_a_fix_goes_to_the_world_with_the_base_pose_of_the_period_it_was_taken_in() -> None:
    """The camera's fix is the period before's (``Readings.target_fix_time``), the target in the base frame then:
    the on-board computer takes it to the world with that period's base pose, not with this one's (the base
    turned 10 deg in between here; a synchronisation with a 3 deg/s tumble turns it 0.03 deg a period)."""
    computer = OnboardComputer(load_servicer(), load_target(), OnboardConfig())
    joints, rates = np.array(computer.config.stowed_pose), np.zeros(7)
    first = pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)
    computer.step(0.0, Readings(joints, rates, first, np.zeros(3), None))
    ((_, base_then),) = computer.base_poses
    truth = pin.SE3(pin.rpy.rpyToMatrix(-0.5, 0.4, 2.0), np.array([2.0, -0.5, 1.0]))
    turned = first @ pin.exp3(np.radians([0.0, 0.0, 10.0]))
    computer.step(0.01, Readings(joints, rates, turned, np.zeros(3), base_then.actInv(truth), target_fix_time=0.0))
    estimator = computer.estimator
    assert estimator.initialised and estimator.time == 0.0
    assert np.allclose(estimator.reference_rotation, truth.rotation, atol=1e-12)
    assert np.allclose(estimator.filter.x[:3], truth.translation, atol=1e-12)


def test_the_attitude_estimate_is_consistent_and_does_not_lag_a_brisk_tumble() -> None:
    """At 2.7 deg/s the attitude error's NEES (3 dof) averages 3, as its covariance says, and the estimate keeps up
    with the truth. (With the error state folded between the UKF's predict and update, every update took ω dt
    back: the estimate lagged by ~70 ms, a 0.2 deg error at three times its σ — NEES 10.6.)"""
    target = load_target()
    body = TorqueFreeBody(target.mass, target.inertia)
    rotation = pin.rpy.rpyToMatrix(0.0, np.radians(-147.0), 0.0)
    state = body.state_from_rate(np.array([-1.0, 0.0, 2.35]), rotation, np.array([0.002, 0.0, -0.001]),
                                 rotation @ np.radians([2.0, -1.5, 1.0]))  # fmt: skip
    sensors = SensorSuite(SensorConfig(seed=3, navigation_loss_probability=0.05))
    estimator = TargetEstimator(target.capture_point, target.inertia)
    nees, along = [], []
    for k in range(6000):  # 60 s at 100 Hz
        t = k * 0.01
        truth = pin.SE3(state.rotation, state.position)
        measurement = sensors.navigation(t, pin.SE3.Identity(), truth)
        estimator.step(t, pin.SE3.Identity(), None if measurement is None else measurement.pose_in_base)
        if estimator.initialised and t > 20.0:
            estimate = estimator.predict(t)[0]
            error = pin.log3(estimate.rotation.T @ truth.rotation)  # body axes, as the filter's φ
            nees.append(float(error @ np.linalg.solve(estimator.filter.P[6:9, 6:9], error)))
            rate = body.world_rate(state)
            along.append(float((estimate.rotation @ error) @ rate / np.linalg.norm(rate)))  # ahead of the estimate
        state = body.step(state, 0.01)
    assert 2.5 < np.mean(nees) < 3.5  # χ²(3) has mean 3 (4000 correlated samples: measured 3.00)
    assert abs(np.degrees(np.mean(along))) < 0.06  # the truth ahead along the rate by 0.035 deg: 13 ms (was 70 ms)


def test_a_second_fix_of_the_same_instant_is_weighed_against_the_folded_estimate(run) -> None:
    """Without a prediction between them, the update's sigma points are drawn around the estimate as folded (its
    φ zero), not left where the last prediction put them (turned on by ω dt: the lag's cause again)."""
    target = run[5]
    probe = TargetEstimator(target.capture_point, target.inertia)
    probe.initialise(pin.SE3(pin.exp3(np.array([0.2, 0.1, -0.3])), np.array([0.5, 1.0, 2.0])), 0.0)
    probe.filter.x[9:] = np.radians([2.0, -1.5, 1.0])
    fix = pin.SE3(pin.exp3(np.array([0.2, 0.1, -0.3])) @ pin.exp3(probe.filter.x[9:] * 0.05), np.array([0.5, 1.0, 2.0]))
    probe.step(0.05, pin.SE3.Identity(), fix)
    assert np.abs(probe.filter.sigmas_f[0][6:9]).max() > 1e-4  # the predicted centre point: turned by ω dt
    folded = probe.filter.x.copy()
    probe.step(0.05, pin.SE3.Identity(), fix)
    assert np.allclose(probe.filter.sigmas_f[0], folded, atol=1e-15)  # the centre sigma point: the folded estimate


def test_a_points_uncertainty_grows_with_its_lever_and_only_the_world_fixed_part_with_the_predictions_age(run) -> None:
    _, _, estimator, _, _, target = run
    uncertainty = estimator.uncertainty()
    blocks = [np.sqrt(np.linalg.eigvalsh(estimator.filter.P[k : k + 3, k : k + 3]).max()) for k in (0, 3, 6, 9)]
    position, velocity, attitude, rate = blocks
    now, lever = estimator.time, float(np.linalg.norm(target.capture_point.translation))
    sigma = estimator.target_sigma_m()
    # At the fixture's lever: σ_p + ℓ σ_θ, and σ_v + ℓ σ_ω a second later on; a panel's tip 2.5 m out: more.
    assert sigma(now, lever) == pytest.approx(position + lever * attitude, rel=1e-12)
    assert sigma(now + 4.0, lever) - sigma(now, lever) == pytest.approx(4.0 * (velocity + lever * rate), rel=1e-9)
    assert sigma(now - 1.0, lever) == sigma(now, lever)  # (no less than at the fix)
    assert sigma(now, 2.5) - sigma(now, lever) == pytest.approx((2.5 - lever) * attitude, rel=1e-9)
    # Followed on the live estimate: the part of the pose fixed in the target's frame sees the estimate's own error
    # (at most the track timeout old) however far on; the part fixed in the world, the prediction's too.
    timeout = 2.0
    held = uncertainty.followed(now + 30.0, lever, 0.0, timeout)
    assert held == pytest.approx(sigma(now + timeout, lever), rel=1e-12)
    assert uncertainty.followed(now + 60.0, lever, 0.0, timeout) == held
    assert uncertainty.followed(now + 30.0, lever, 1.0, timeout) == pytest.approx(sigma(now + 32.0, lever), rel=1e-12)
    half = uncertainty.followed(now + 30.0, lever, 0.5, timeout)
    assert half == pytest.approx(sigma(now + timeout + 15.0, lever), rel=1e-12)


@pytest.mark.parametrize("rate_deg_s", [(0.2, 0.3, -0.1), (2.0, -1.5, 1.0)])
def test_the_rate_and_velocity_are_estimated_within_their_covariance_to_hundredths_of_a_degree(rate_deg_s) -> None:
    """The prediction's uncertainty grows at σ_v + ℓ σ_ω (``PointUncertainty``): what the filter says of them must
    hold (NEES at most 3, their 3 dof), and be small — 0.006 deg/s and 0.07 mm/s rms at the process noise chosen
    (at 1e-4: 0.013 deg/s, 0.17 mm/s)."""
    target = load_target()
    body = TorqueFreeBody(target.mass, target.inertia)
    rotation = pin.rpy.rpyToMatrix(0.0, np.radians(-147.0), 0.0)
    state = body.state_from_rate(np.array([-1.0, 0.0, 2.35]), rotation, np.array([0.002, 0.0, -0.001]),
                                 rotation @ np.radians(rate_deg_s))  # fmt: skip
    sensors = SensorSuite(SensorConfig(seed=3))
    estimator = TargetEstimator(target.capture_point, target.inertia)
    rate_nees, velocity_nees, rate_errors, velocity_errors = [], [], [], []
    for k in range(9000):  # 90 s at 100 Hz
        t = k * 0.01
        truth = pin.SE3(state.rotation, state.position)
        measurement = sensors.navigation(t, pin.SE3.Identity(), truth)
        estimator.step(t, pin.SE3.Identity(), None if measurement is None else measurement.pose_in_base)
        if estimator.initialised and t > 30.0:
            estimate, twist = estimator.predict(t)[:2]
            covariance = estimator.filter.P
            rate_error = estimate.rotation.T @ (twist[3:] - body.world_rate(state))  # body axes, as the filter's ω
            velocity_error = twist[:3] - state.velocity
            rate_nees.append(float(rate_error @ np.linalg.solve(covariance[9:, 9:], rate_error)))
            velocity_nees.append(float(velocity_error @ np.linalg.solve(covariance[3:6, 3:6], velocity_error)))
            rate_errors.append(np.linalg.norm(rate_error))
            velocity_errors.append(np.linalg.norm(velocity_error))
        state = body.step(state, 0.01)
    assert np.mean(rate_nees) < 3.0 and np.mean(velocity_nees) < 3.0  # (measured 0.8–1.0 and 0.5–0.6)
    assert np.degrees(np.sqrt(np.mean(np.square(rate_errors)))) < 0.01  # [deg/s] (measured 0.005–0.006)
    assert np.sqrt(np.mean(np.square(velocity_errors))) < 1e-4  # [m/s] (measured 0.07 mm/s)
