"""Kinematics of the free-floating servicer for planning: the generalized Jacobian (thesis eq. 5.6).

With no external force and zero momentum, l₀ = H_b ẋ_b + H_bm θ̇ = 0 (eq. 5.5), so the base
moves with ẋ_b = −H_b⁻¹ H_bm θ̇ and any point of the arm with

    ẋ = J_g θ̇ = (J_m − J_b H_b⁻¹ H_bm) θ̇                                   (eq. 5.6)

where J_b and J_m are the point's Jacobian columns of the base and of the joints. Pinocchio gives
all of it: the JSIM blocks H_b = M[:6, :6], H_bm = M[:6, 6:] (CRBA, base velocity in the base
frame) and the frame or joint Jacobians. Twists are [linear, angular] in world axes.

The robot description is racoon_dynamics' URDF (that package doubles as the description package);
nothing here runs the simulator.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from racoon_dynamics.models import NV_BASE, ServicerModel, load_servicer
from racoon_dynamics.spatial import symmetric_from_upper


class ServicerKinematics:
    """Generalized Jacobians of the servicer's tool and of points on its links, for one configuration."""

    def __init__(self, servicer: ServicerModel | None = None) -> None:
        self.servicer = servicer or load_servicer()
        self.model = self.servicer.model
        self.data = self.model.createData()
        self.q = pin.neutral(self.model)
        self._base_map = np.zeros((NV_BASE, self.model.nv - NV_BASE))

    @property
    def n_joints(self) -> int:
        return self.model.nv - NV_BASE

    def update(self, q: np.ndarray) -> None:
        """Set the full configuration (base pose and joints) and compute what the Jacobians need."""
        self.q = np.asarray(q, dtype=float)
        model, data = self.model, self.data
        inertia = pin.crba(model, data, self.q)  # upper triangle only
        h_b = symmetric_from_upper(inertia[:NV_BASE, :NV_BASE])
        h_bm = inertia[:NV_BASE, NV_BASE:]
        self._base_map = -np.linalg.solve(h_b, h_bm)  # ẋ_b = base_map θ̇ (eq. 5.5)
        pin.computeJointJacobians(model, data, self.q)
        pin.updateFramePlacements(model, data)

    @property
    def base_velocity_map(self) -> np.ndarray:
        """−H_b⁻¹ H_bm: the base velocity (base frame) that zero momentum gives per unit joint rate."""
        return self._base_map

    def _generalized(self, jacobian: np.ndarray) -> np.ndarray:
        return jacobian[:, NV_BASE:] + jacobian[:, :NV_BASE] @ self._base_map

    def tool_jacobian(self, generalized: bool = True) -> np.ndarray:
        """6 × n: tool twist [v, ω] in world axes per joint rate; the GJM, or with the base held."""
        jacobian = pin.getFrameJacobian(self.model, self.data, self.servicer.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return self._generalized(jacobian) if generalized else jacobian[:, NV_BASE:]

    def tool_pose(self) -> pin.SE3:
        return self.data.oMf[self.servicer.tool_frame_id]

    def point_jacobian(self, joint_id: int, point: np.ndarray, generalized: bool = True) -> np.ndarray:
        """3 × n: velocity of a world point rigidly attached to joint ``joint_id``'s body."""
        jacobian = pin.getJointJacobian(self.model, self.data, joint_id, pin.LOCAL_WORLD_ALIGNED)
        offset = point - self.data.oMi[joint_id].translation
        skew = np.array([[0.0, -offset[2], offset[1]], [offset[2], 0.0, -offset[0]], [-offset[1], offset[0], 0.0]])
        linear = jacobian[:3] - skew @ jacobian[3:]  # v_p = v_j + ω × r
        return self._generalized(linear) if generalized else linear[:, NV_BASE:]


def singular_value_gradients(probe: ServicerKinematics, q: np.ndarray, indices: np.ndarray, step: float = 1e-6
                             ) -> np.ndarray:  # fmt: skip
    """∇_θ σ_i of the tool's GJM by central differences, one row per index i (the anti-singularity
    dampers' Jacobians, eq. 5.43). ``probe`` is a kinematics instance this may move."""
    gradients = np.zeros((len(indices), probe.n_joints))
    for j in range(probe.n_joints):
        values = []
        for h in (step, -step):
            moved = np.array(q, dtype=float)
            moved[7 + j] += h  # q: base position and quaternion (7 entries), then the joints
            probe.update(moved)
            values.append(np.linalg.svd(probe.tool_jacobian(), compute_uv=False)[indices])
        gradients[:, j] = (values[0] - values[1]) / (2 * step)
    return gradients
