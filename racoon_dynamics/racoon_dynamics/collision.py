"""Collision monitoring with coal: distances, nearest points and contacts (docs/architecture.md §7).

Shapes: the servicer bus (box), a capsule per arm link, the gripper palm (box); the target's bus
and its two solar panels (boxes). Pairs monitored:

- self-collision: arm links three or more joints apart (closer ones touch by design at the joints);
- the servicer bus against every arm link from link 2 outwards (link 1 is mounted on it);
- the target's bus and panels against every arm link and the servicer bus; once the target is
  held, its pairs with the gripper and the last two links are dropped (they touch by grasping).

Distances come from ``pinocchio.computeDistances`` (coal underneath, one C++ loop over pairs).
A negative distance is a penetration depth; ``contact`` is any distance ≤ ``contact_margin``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from racoon_dynamics.models import ARM_LINKS, ServicerModel, TargetModel

# Pairs that touch at a joint by construction: links fewer than three joints apart.
SELF_COLLISION_MIN_SEPARATION = 3
HELD_TARGET_EXEMPT_LINKS = ("link_6", "link_7", "gripper")


def involves_target(name_a: str, name_b: str) -> bool:
    """Whether a pair (by its shapes' names) is the servicer against the target's bus or a panel."""
    return name_a.startswith("target") or name_b.startswith("target")


@dataclass(frozen=True)
class PairDistance:
    name_a: str
    name_b: str
    distance: float  # [m]; negative: penetration
    point_a: np.ndarray  # nearest point on a, world [m]
    point_b: np.ndarray  # nearest point on b, world [m]


class CollisionReport:
    """The distances of one check. The closest pair is read at once (``computeDistances`` returns it);
    the other pairs are copied out of coal's results on first use, which must come before the
    monitor's next check (reading a stale report raises)."""

    def __init__(self, monitor: CollisionMonitor, generation: int, closest_index: int) -> None:
        self._monitor = monitor
        self._generation = generation
        self.closest_index = closest_index
        self.min_distance = float(monitor.data.distanceResults[closest_index].min_distance)
        self.contact_margin = monitor.contact_margin
        self._distances: np.ndarray | None = None
        self._pairs: tuple[PairDistance, ...] | None = None

    def _results(self) -> pin.StdVec_DistanceResult:
        if self._generation != self._monitor.generation:
            raise RuntimeError("collision report read after the monitor's next check")
        return self._monitor.data.distanceResults

    @property
    def distances(self) -> np.ndarray:
        if self._distances is None:
            self._distances = np.array([result.min_distance for result in self._results()])
        return self._distances

    @property
    def pairs(self) -> tuple[PairDistance, ...]:
        if self._pairs is None:
            names = self._monitor.pair_names
            self._pairs = tuple(
                PairDistance(a, b, float(r.min_distance), r.getNearestPoint1(), r.getNearestPoint2())
                for (a, b), r in zip(names, self._results(), strict=True)
            )
        return self._pairs

    @property
    def target_distance(self) -> float:
        """The smallest distance between the servicer and the target's bus and panels [m] (inf: no such pair)."""
        if self._distances is not None:
            mask = self._monitor.target_pairs
            return float(self.distances[mask].min()) if mask.any() else math.inf
        results = self._results()  # (read from coal's results directly: the target's pairs only, ~half of them)
        return min((results[i].min_distance for i in self._monitor.target_pair_indices), default=math.inf)

    @property
    def closest(self) -> PairDistance:
        return self.pairs[self.closest_index]

    @property
    def contact(self) -> bool:
        return self.min_distance <= self.contact_margin

    @property
    def contacts(self) -> tuple[PairDistance, ...]:
        return tuple(pair for pair in self.pairs if pair.distance <= self.contact_margin)


class CollisionMonitor:
    """Distances between the servicer's links, its bus and the target, for a given state."""

    def __init__(self, servicer: ServicerModel, target: TargetModel, contact_margin: float = 0.0) -> None:
        self.servicer = servicer
        self.target = target
        self.contact_margin = contact_margin
        self.geometry = pin.GeometryModel()
        self.names: list[str] = []
        for obj in servicer.geometry.geometryObjects:
            self.geometry.addGeometryObject(pin.GeometryObject(obj))
            self.names.append(obj.name.rsplit("_", 1)[0])
        self.target_ids: list[int] = []
        for obstacle in target.obstacles:
            name = "target_bus" if obstacle.name == "target" else f"target_{obstacle.name}"
            obj = pin.GeometryObject(name, 0, 0, obstacle.placement, obstacle.shape)
            self.target_ids.append(self.geometry.addGeometryObject(obj))
            self.names.append(name)
        self._held = False
        self.generation = 0
        self._build_pairs()

    def _index(self, name: str) -> int:
        return self.names.index(name)

    def _build_pairs(self) -> None:
        self.geometry.removeAllCollisionPairs()
        links = list(ARM_LINKS)
        pairs: list[tuple[int, int]] = []
        for i, link_a in enumerate(links):
            for link_b in links[i + SELF_COLLISION_MIN_SEPARATION :]:
                pairs.append((self._index(link_a), self._index(link_b)))
        bus = self._index("base")
        pairs += [(bus, self._index(link)) for link in links[1:]]
        for target_id in self.target_ids:
            exempt = HELD_TARGET_EXEMPT_LINKS if self._held else ()
            pairs += [(self._index(link), target_id) for link in links if link not in exempt]
            pairs.append((bus, target_id))
        for a, b in pairs:
            self.geometry.addCollisionPair(pin.CollisionPair(a, b))
        self.pair_indices = tuple(pairs)  # geometry objects of each pair, as in pair_names
        self.pair_names = tuple((self.names[a], self.names[b]) for a, b in pairs)
        self.target_pairs = np.array([involves_target(a, b) for a, b in self.pair_names], dtype=bool)
        self.target_pair_indices = tuple(int(i) for i in np.flatnonzero(self.target_pairs))
        self.data = pin.GeometryData(self.geometry)
        self._checked: tuple[bytes, bytes] | None = None  # the state the last check was of (``check``)
        self._closest = 0

    def set_target_held(self, attachment: pin.SE3 | None) -> None:
        """Move the target's shapes onto joint 7 (held, at ``attachment``) or back to the world."""
        held = attachment is not None
        for target_id, obstacle in zip(self.target_ids, self.target.obstacles, strict=True):
            obj = self.geometry.geometryObjects[target_id]
            obj.parentJoint = self.servicer.last_joint_id if held else 0
            obj.placement = attachment * obstacle.placement if held else obstacle.placement
        self._checked = None
        if held != self._held:
            self._held = held
            self._build_pairs()

    def check(self, model: pin.Model, data: pin.Data, q: np.ndarray, target_pose: pin.SE3 | None) -> CollisionReport:
        """Distances for configuration ``q``; ``target_pose`` places a free target (None when held).

        The same state checked again (the simulator asks at a period's start what the dynamics' check found
        at the last one's end) is answered from coal's results of the last check, not computed again: its
        earlier reports stay readable. ``data``'s kinematics are then not updated to ``q``."""
        checked = (q.tobytes(), b"" if target_pose is None else target_pose.homogeneous.tobytes())
        if checked == self._checked:
            return CollisionReport(self, self.generation, self._closest)
        if target_pose is not None:
            for target_id, obstacle in zip(self.target_ids, self.target.obstacles, strict=True):
                self.geometry.geometryObjects[target_id].placement = target_pose * obstacle.placement
        self._closest = int(pin.computeDistances(model, data, self.geometry, self.data, q))
        self._checked = checked
        self.generation += 1
        return CollisionReport(self, self.generation, self._closest)
