"""Standard messages ↔ numbers: stamps, poses, twists (Pinocchio SE3, numpy), one place for every node."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Twist

from racoon_common.rotations import quaternion_of


def stamp_of(seconds: float) -> Time:
    return stamp_of_nanoseconds(round(seconds * 1e9))


def stamp_of_nanoseconds(nanoseconds: int) -> Time:
    """Exact (a signed time tag must survive the round trip to the nanosecond)."""
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds_of(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def nanoseconds_of(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def pose_msg(placement: pin.SE3) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(x) for x in placement.translation)
    x, y, z, w = quaternion_of(placement.rotation).coeffs()
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (
        float(x), float(y), float(z), float(w),
    )  # fmt: skip
    return pose


def placement_of(pose: Pose) -> pin.SE3:
    """The pose as an SE3; ValueError for non-finite numbers or a quaternion far from unit length."""
    o, p = pose.orientation, pose.position
    quaternion = np.array([o.x, o.y, o.z, o.w], dtype=float)
    translation = np.array([p.x, p.y, p.z], dtype=float)
    if not (np.all(np.isfinite(quaternion)) and np.all(np.isfinite(translation))):
        raise ValueError("pose has non-finite numbers")
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"pose quaternion has norm {norm:.4g}, not 1")
    rotation = pin.Quaternion(*(quaternion[[3, 0, 1, 2]] / norm)).toRotationMatrix()  # (w, x, y, z)
    return pin.SE3(rotation, translation)


def twist_msg(twist: Sequence[float]) -> Twist:
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z = (float(x) for x in twist[:3])
    msg.angular.x, msg.angular.y, msg.angular.z = (float(x) for x in twist[3:])
    return msg


def point_msg(point: Sequence[float]) -> Point:
    return Point(x=float(point[0]), y=float(point[1]), z=float(point[2]))
