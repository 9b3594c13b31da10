"""The lab's default models: the servicer (bus + 7-DOF arm + gripper) and the target (docs/architecture.md §6).

Both are URDF files shipped in ``racoon_dynamics/urdf``. Pinocchio builds the servicer with a
``JointModelFreeFlyer`` root (nq = 14, nv = 13) and zero gravity (orbit). The URDF parser drops
``<capsule>``, so the arm's collision cylinders are replaced here by ``coal.Capsule`` objects of
the same radius and length. See ``racoon_dynamics/README.md`` for every number and its reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

URDF_DIR = Path(__file__).resolve().parent.parent / "urdf"
SERVICER_URDF = URDF_DIR / "servicer.urdf"
TARGET_URDF = URDF_DIR / "target.urdf"

ARM_JOINTS = tuple(f"joint_{i}" for i in range(1, 8))
ARM_LINKS = (*(f"link_{i}" for i in range(1, 8)), "gripper")
TOOL_FRAME = "tool"
NQ_BASE = 7  # free-flyer configuration: position xyz, quaternion xyzw
NV_BASE = 6  # free-flyer velocity: linear, angular in the base frame


def _installed_or_source(path: Path) -> Path:
    """The URDF in the source tree, or in the installed share/ folder when run from an install."""
    if path.exists():
        return path
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415
    except ImportError:
        return path
    return Path(get_package_share_directory("racoon_dynamics")) / "urdf" / path.name


@dataclass
class ServicerModel:
    """Pinocchio model of the servicer with its limits and collision geometry."""

    model: pin.Model
    geometry: pin.GeometryModel
    joint_names: tuple[str, ...]
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity_limit: np.ndarray
    torque_limit: np.ndarray
    tool_frame_id: int
    last_joint_id: int  # joint_7: the gripper and a captured target hang on it
    link_geometry_ids: dict[str, int] = field(default_factory=dict)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def limit_margins_deg(self, joints: np.ndarray) -> np.ndarray:
        """Each joint's distance to its nearer position limit [deg] (negative: past it)."""
        return np.degrees(np.minimum(joints - self.position_lower, self.position_upper - joints))


def load_servicer(urdf: Path = SERVICER_URDF) -> ServicerModel:
    urdf = _installed_or_source(urdf)
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    model.gravity.linear[:] = 0.0  # orbit: free fall, no gravity term in the dynamics
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    link_ids: dict[str, int] = {}
    for index, obj in enumerate(geometry.geometryObjects):
        if isinstance(obj.geometry, coal.Cylinder):
            # Same radius and length as the URDF cylinder, with hemispherical ends.
            obj.geometry = coal.Capsule(obj.geometry.radius, 2.0 * obj.geometry.halfLength)
        link_ids[obj.name.rsplit("_", 1)[0]] = index
    joint_ids = [model.getJointId(name) for name in ARM_JOINTS]
    idx_q = [model.joints[j].idx_q for j in joint_ids]
    idx_v = [model.joints[j].idx_v for j in joint_ids]
    assert idx_q == list(range(NQ_BASE, NQ_BASE + 7)) and idx_v == list(range(NV_BASE, NV_BASE + 7))
    return ServicerModel(
        model=model,
        geometry=geometry,
        joint_names=ARM_JOINTS,
        position_lower=model.lowerPositionLimit[NQ_BASE:].copy(),
        position_upper=model.upperPositionLimit[NQ_BASE:].copy(),
        velocity_limit=model.velocityLimit[NV_BASE:].copy(),
        torque_limit=model.effortLimit[NV_BASE:].copy(),
        tool_frame_id=model.getFrameId(TOOL_FRAME),
        last_joint_id=joint_ids[-1],
        link_geometry_ids=link_ids,
    )


@dataclass(frozen=True)
class TargetObstacle:
    """A collision shape of the target, placed in the target body frame."""

    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3


@dataclass
class TargetModel:
    """The target as one rigid body: mass, inertia about its centre of mass, shapes, capture point."""

    mass: float
    inertia: np.ndarray  # 3x3, body frame, about the centre of mass [kg·m²]
    capture_point: pin.SE3  # capture point frame in the target body frame
    obstacles: tuple[TargetObstacle, ...]


def load_target(urdf: Path = TARGET_URDF) -> TargetModel:
    urdf = _installed_or_source(urdf)
    model = pin.buildModelFromUrdf(str(urdf))
    body = model.inertias[0]  # fixed root: every link's inertia lumps into the universe body
    assert np.allclose(body.lever, 0.0), "the target's body frame must be at its centre of mass"
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
    # With a fixed root every geometry hangs on the universe joint: its placement is in the body frame.
    obstacles = tuple(
        TargetObstacle(obj.name.rsplit("_", 1)[0], obj.geometry, obj.placement.copy())
        for obj in geometry.geometryObjects
    )
    return TargetModel(
        mass=float(body.mass),
        inertia=np.array(body.inertia),
        capture_point=data.oMf[model.getFrameId("capture_point")].copy(),
        obstacles=obstacles,
    )


def load_visuals(
    servicer: ServicerModel, servicer_urdf: Path = SERVICER_URDF, target_urdf: Path = TARGET_URDF
) -> tuple[pin.GeometryModel, tuple[TargetObstacle, ...]]:
    """The URDFs' ``<visual>`` shapes: the servicer's on its joints, the target's in its body frame.

    For drawing (the dashboard); distances use the collision shapes of ``load_servicer``/``load_target``.
    """
    servicer_visual = pin.buildGeomFromUrdf(servicer.model, str(_installed_or_source(servicer_urdf)),
                                            pin.GeometryType.VISUAL)  # fmt: skip
    target_urdf = _installed_or_source(target_urdf)
    target_model = pin.buildModelFromUrdf(str(target_urdf))
    target_visual = pin.buildGeomFromUrdf(target_model, str(target_urdf), pin.GeometryType.VISUAL)
    shapes = tuple(
        TargetObstacle(obj.name, obj.geometry, obj.placement.copy()) for obj in target_visual.geometryObjects
    )
    return servicer_visual, shapes
