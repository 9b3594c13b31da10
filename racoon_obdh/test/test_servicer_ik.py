"""The 7-DOF IK step: tracks the tool task through the GJM, and escapes obstacles without disturbing it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from racoon_dynamics.models import load_servicer
from racoon_obdh.planning.servicer_ik import ServicerIK, sphere
from racoon_obdh.planning.servicer_kinematics import ServicerKinematics
from racoon_obdh.planning.task_priority import saturate_in_null_space

THETA_1 = np.array([0.0, np.pi / 4, 0.0, 2 * np.pi / 5, 0.0, -np.pi / 6, 0.0])


@pytest.fixture(scope="module")
def kinematics():
    return ServicerKinematics(load_servicer())


def configuration(model, joints) -> np.ndarray:
    q = pin.neutral(model)
    q[7:] = joints
    return q


def test_free_of_obstacles_the_step_realises_the_tool_twist(kinematics) -> None:
    ik = ServicerIK(kinematics)
    q = configuration(kinematics.model, THETA_1)
    twist = np.array([0.05, 0.0, -0.02, 0.0, 0.1, 0.0])
    result = ik.step(q, twist)
    assert not result.reconstructed and result.sigma_min > 0.05
    assert np.allclose(kinematics.tool_jacobian() @ result.joint_rate, twist, atol=1e-10)


def test_an_obstacle_near_the_elbow_is_escaped_in_the_null_space(kinematics) -> None:
    q = configuration(kinematics.model, THETA_1)
    kinematics.update(q)
    ik = ServicerIK(kinematics)
    elbow = kinematics.data.oMi[kinematics.model.getJointId("joint_4")].translation
    obstacle = sphere("ball", elbow + np.array([0.0, 0.12, 0.0]), 0.03)  # 0.03 m from link 4's surface
    ik.set_obstacles([obstacle])
    twist = np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    result = ik.step(q, twist)
    point = result.control_points[0]
    assert point.distance < ik.avoidance.security  # inside the security distance: full escape
    assert np.allclose(kinematics.tool_jacobian() @ result.joint_rate, twist, atol=1e-9)  # tool task kept
    escape = point.normal @ kinematics.point_jacobian(ik.link_objects[point.link].parentJoint, point.point)
    assert escape @ result.joint_rate > 0.0  # the control point moves away from the ball


def test_within_the_joint_limits_a_joint_at_its_limit_leaves_the_twist_to_the_others(kinematics) -> None:
    """Joint 6 at 119.9° (limit 120°): backing the tool along its z drives it outwards. Within the limits
    over 0.2 s, joint 6 may only close the gap and the other joints take its share: the same twist."""
    q = configuration(kinematics.model, np.radians([-20.0, 50.0, 20.0, 80.0, -15.0, 119.9, 0.0]))
    kinematics.update(q)
    twist = np.concatenate([kinematics.tool_pose().rotation @ np.array([0.0, 0.0, -0.03]), np.zeros(3)])
    ik = ServicerIK(kinematics)
    free = ik.step(q, twist)
    upper = kinematics.servicer.position_upper[5]
    assert q[7 + 5] + 0.2 * free.joint_rate[5] > upper  # the premise: the plain step crosses the limit
    limited = ik.step(q, twist, limit_horizon_s=0.2)
    assert limited.limited == (5,) and limited.task_scale == pytest.approx(1.0)
    assert q[7 + 5] + 0.2 * limited.joint_rate[5] == pytest.approx(upper)
    assert np.allclose(kinematics.tool_jacobian() @ limited.joint_rate, twist, atol=1e-10)
    assert np.array_equal(ik.step(q, -twist, limit_horizon_s=0.2).joint_rate, ik.step(q, -twist).joint_rate)


def test_a_stroke_into_the_elbow_limit_slows_to_a_stop_along_its_line(kinematics) -> None:
    """The arm at align's entry in a lab run: joint 4 (the elbow) 1.5° from its limit, where backing the tool
    along its z bends it further. With the elbow held, the six joints left are singular (σ_min 0.002 < σ_uf):
    SNS solved them anyway and drove joints 1 and 7 at their rate limits (3.1 rad/s here; in the lab run the
    tool turned 7° and its 30-mm stroke went 22 mm along its line). Flown free-floating (the base moves as zero
    momentum says), the tool now slows to a stop on its line as the elbow reaches its limit, and stays square
    (before: 1.8 mm off a 14.7-mm travel, turned 0.5°)."""
    q = configuration(kinematics.model, [-1.009, 1.116, 0.167, 2.068, 0.743, 0.899, 0.378])
    ik = ServicerIK(kinematics)
    kinematics.update(q)
    start = kinematics.tool_pose().copy()
    period, fastest = 0.01, 0.0
    for _ in range(100):  # 1 s of the operator's 0.03 m/s backwards, in the tool frame, as teleop sends it
        kinematics.update(q)
        twist = np.concatenate([kinematics.tool_pose().rotation @ np.array([0.0, 0.0, -0.03]), np.zeros(3)])
        rate = ik.step(q, twist, limit_horizon_s=0.2).joint_rate
        fastest = max(fastest, float(np.abs(rate).max()))
        q = pin.integrate(kinematics.model, q, np.concatenate([kinematics.base_velocity_map @ rate, rate]) * period)
    kinematics.update(q)
    end = kinematics.tool_pose()
    moved = end.translation - start.translation
    along = float(moved @ -start.rotation[:, 2])
    sideways = float(np.linalg.norm(moved + along * start.rotation[:, 2]))
    turned = float(np.degrees(np.linalg.norm(pin.log3(start.rotation.T @ end.rotation))))
    assert q[7 + 3] <= kinematics.servicer.position_upper[3] + 1e-9
    assert 0.005 < along < 0.03 and sideways <= 0.1 * along, (along, sideways)  # on the line, short of it
    assert turned < 0.1 and fastest < 0.2, (turned, fastest)  # no swing: the stroke's own rates are ≤ 0.07


def test_within_the_joint_limits_a_link_near_an_obstacle_never_turns_back_towards_it(kinematics) -> None:
    """Random poses with one joint 1 mm from its limit and a ball near a link: where the joint limits bind,
    the link's escape (eq. 4.36) is kept at least at the tool's share; plain SNS turned it back in about half."""
    rng = np.random.default_rng(1)
    lower_limit, upper_limit = kinematics.servicer.position_lower, kinematics.servicer.position_upper
    tried = turned_back_by_plain_sns = 0
    for _ in range(300):
        joints = rng.uniform(0.9 * lower_limit, 0.9 * upper_limit)
        j = rng.integers(7)
        joints[j] = upper_limit[j] - 1e-3 if rng.random() < 0.5 else lower_limit[j] + 1e-3
        q = configuration(kinematics.model, joints)
        kinematics.update(q)
        link = rng.integers(2, 6)
        centre = (
            kinematics.data.oMi[kinematics.model.getJointId(f"joint_{link}")].translation + rng.normal(size=3) * 0.1
        )
        ik = ServicerIK(kinematics)
        ik.set_obstacles([sphere("ball", centre, 0.03)])
        twist = rng.normal(size=6) * 0.05
        free = ik.step(q, twist)
        inside = [p for p in free.control_points if 0.0 < p.distance < ik.avoidance.influence]
        lower, upper = ik.rate_bounds(q[7:], 0.2)
        if not inside or np.all((free.joint_rate >= lower) & (free.joint_rate <= upper)):
            continue  # no escape, or the limits do not bind
        point = inside[0]
        escape = point.normal @ kinematics.point_jacobian(ik.link_objects[point.link].parentJoint, point.point)
        if escape @ free.joint_rate <= 1e-6:
            continue
        tried += 1
        limited = ik.step(q, twist, limit_horizon_s=0.2)
        tool_jacobian = kinematics.tool_jacobian()
        plain = saturate_in_null_space(tool_jacobian, free.joint_rate, lower, upper)
        turned_back_by_plain_sns += int(escape @ plain.joint_rate < 0.0)
        assert np.all(limited.joint_rate >= lower - 1e-9) and np.all(limited.joint_rate <= upper + 1e-9)
        assert escape @ limited.joint_rate >= limited.task_scale * (escape @ free.joint_rate) - 1e-7
        planned = tool_jacobian @ free.joint_rate  # the twist, slowed by α_e near the ball (eq. 4.36)
        assert np.allclose(tool_jacobian @ limited.joint_rate, limited.task_scale * planned, atol=1e-7)
    assert tried > 50 and turned_back_by_plain_sns > tried / 4, (tried, turned_back_by_plain_sns)
