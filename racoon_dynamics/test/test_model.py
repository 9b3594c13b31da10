"""The default models are what docs/architecture.md §6 and racoon_dynamics/README.md say they are."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
from unfolding import DURATION, THETA_0, quintic, reduced_dynamics


def test_servicer_dimensions_and_masses(servicer) -> None:
    model = servicer.model
    assert (model.nq, model.nv) == (14, 13)
    assert np.allclose(model.gravity.linear, 0.0)
    bus = model.inertias[1]
    assert bus.mass == 500.0 and np.allclose(np.diag(bus.inertia), 120.0)
    arm_mass = sum(model.inertias[j].mass for j in range(2, model.njoints))
    assert arm_mass == 22.0
    assert servicer.joint_names == tuple(f"joint_{i}" for i in range(1, 8))


def test_joint_limits(servicer) -> None:
    assert np.all(servicer.velocity_limit >= 1.5)
    assert np.allclose(np.degrees(servicer.position_upper), [170, 120, 170, 120, 170, 120, 175], atol=1e-4)
    assert np.all(servicer.position_lower == -servicer.position_upper)
    assert np.all(servicer.torque_limit > 0)


def test_limit_margins_are_the_distance_to_the_nearer_limit(servicer) -> None:
    joints = np.zeros(7)
    joints[0] = servicer.position_upper[0] - np.radians(2.0)  # 2 deg below joint 1's upper limit
    joints[3] = servicer.position_lower[3] - np.radians(1.0)  # 1 deg past joint 4's lower limit
    margins = servicer.limit_margins_deg(joints)
    np.testing.assert_allclose(margins[[0, 3]], [2.0, -1.0], atol=1e-9)
    np.testing.assert_allclose(margins[1], np.degrees(min(-servicer.position_lower[1], servicer.position_upper[1])))


def test_the_unfolding_uses_60_to_80_percent_of_the_torque_limits(servicer) -> None:
    """The reasoning of the README: re-measure the manoeuvre's peak torque on the model."""
    model = servicer.model
    data = model.createData()
    q = pin.neutral(model)
    q[7:] = THETA_0
    peak = np.zeros(7)
    peak_rate = np.zeros(7)
    dt = 0.002
    for step in range(int(DURATION / dt) + 1):
        position, rate, acceleration = quintic(step * dt)
        q[7:] = position
        centroidal = pin.computeCentroidalMap(model, data, q)
        base_velocity = -np.linalg.solve(centroidal[:, :6], centroidal[:, 6:] @ rate)  # zero momentum
        v = np.concatenate([base_velocity, rate])
        h_star, c_star = reduced_dynamics(model, data, q, v)
        peak = np.maximum(peak, np.abs(h_star @ acceleration + c_star))
        peak_rate = np.maximum(peak_rate, np.abs(rate))
        q = pin.integrate(model, q, v * dt)
    ratio = peak / servicer.torque_limit
    assert 0.6 <= ratio[1] <= 0.8, ratio  # joint 2
    assert 0.6 <= ratio[3] <= 0.8, ratio  # joint 4
    assert np.all(ratio < 0.8)
    assert peak_rate[1] > 1.0 and np.all(peak_rate < servicer.velocity_limit)


def test_capsules_replace_the_urdf_cylinders(servicer) -> None:
    shapes = {obj.name.rsplit("_", 1)[0]: obj.geometry for obj in servicer.geometry.geometryObjects}
    for link in (f"link_{i}" for i in range(1, 8)):
        assert isinstance(shapes[link], coal.Capsule), link
    assert shapes["link_1"].radius == 0.07 and np.isclose(2 * shapes["link_1"].halfLength, 0.36)
    assert isinstance(shapes["base"], coal.Box)


def test_target_model(target) -> None:
    assert target.mass == 200.0
    assert np.allclose(np.diag(target.inertia), [81.667, 31.067, 82.733])
    assert np.allclose(target.capture_point.translation, [-0.6, 0.0, 0.0])
    # The capture frame's z axis points into the bus (+x of the target).
    assert np.allclose(target.capture_point.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-12)
    names = {o.name for o in target.obstacles}
    assert names == {"target", "panel_left", "panel_right"}
    panel = next(o for o in target.obstacles if o.name == "panel_left")
    assert np.allclose(panel.placement.translation, [0.0, 1.5, 0.0])
    assert np.allclose(2 * np.array(panel.shape.halfSide), [0.8, 2.0, 0.02])
