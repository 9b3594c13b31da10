"""Compliant contact between bodies that must not pass through each other (issue 18).

A monitored pair (``collision.py``) whose signed distance is negative is in contact with a depth δ = −d,
along coal's normal n (from shape a to shape b) at the midpoint of coal's two witness points. The force
on b (−force on a) is

- normal: Hunt–Crossley with a linear spring, f_n = k δ (1 + 3/2 α δ̇), never pulling (f_n ≥ 0);
  δ̇ = −n · (v_b − v_a) is the rate the bodies close at, α the dissipation that sets the restitution
  (e ≈ 1 − α v_impact for small α v);
- tangential: Coulomb friction μ f_n against the slip velocity, regularised below ``slip_speed`` so
  that it is continuous at zero slip: f_t = −μ f_n v_t / √(|v_t|² + v_s²). Applied explicitly (from the
  velocities before the step), the regularised law is a damper of gain μ f_n / v_s, which overshoots
  on a light link (1.4 kg at the tool: gain × dt / mass ≈ 10 at 50 N) and makes a held contact
  chatter; ``limit_friction`` caps the friction impulse at what stops the slip in one step.

Pure functions: the simulator applies the forces (``Simulator.step``) as equal and opposite impulses
at the same point, so the momentum of servicer + target is unchanged by a contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactParameters:
    """A stiff but compliant contact, stable at the 1-kHz step (test_contact.py shows both)."""

    stiffness: float = 5.0e4  # [N/m]: 50 N (the arm's push at full torque, roughly) sinks 1 mm
    dissipation: float = 0.5  # Hunt–Crossley α [s/m]: restitution ≈ 0.95 at 0.1 m/s
    friction: float = 0.3  # Coulomb μ, dry metal on metal (aluminium, coated)
    slip_speed: float = 1e-3  # [m/s] below it friction fades out linearly (the regularisation)
    gate_distance: float = 0.02  # [m] a period starting with every pair farther apart skips the checks

    def validate(self) -> None:
        for name in ("stiffness", "slip_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"parameter contact_{name} must be finite and > 0, got {value!r}")
        for name in ("dissipation", "friction", "gate_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"parameter contact_{name} must be finite and ≥ 0, got {value!r}")


@dataclass(frozen=True)
class Contact:
    """One pair in contact during a physics step."""

    name_a: str
    name_b: str
    depth: float  # [m] > 0
    point: np.ndarray  # world [m]
    normal: np.ndarray  # unit, from a to b
    force: np.ndarray  # on b, world [N]; a feels −force

    @property
    def pair(self) -> str:
        return f"{self.name_a}/{self.name_b}"

    @property
    def force_magnitude(self) -> float:
        return float(np.linalg.norm(self.force))


def contact_force(depth: float, normal: np.ndarray, relative_velocity: np.ndarray, p: ContactParameters) -> np.ndarray:
    """The force on b [N, world] for a penetration ``depth`` along ``normal`` (a → b) and the velocity of
    b's contact point relative to a's, ``relative_velocity`` = v_b − v_a."""
    if depth <= 0.0:
        return np.zeros(3)
    normal_speed = float(normal @ relative_velocity)
    closing_rate = -normal_speed
    normal_force = p.stiffness * depth * (1.0 + 1.5 * p.dissipation * closing_rate)
    if normal_force <= 0.0:  # separating fast enough to pull: a contact only pushes
        return np.zeros(3)
    slip = relative_velocity - normal_speed * normal
    friction = -p.friction * normal_force * slip / math.sqrt(float(slip @ slip) + p.slip_speed**2)
    return normal_force * normal + friction


def limit_friction(force: np.ndarray, normal: np.ndarray, relative_velocity: np.ndarray,
                   inverse_mass: float, dt: float) -> np.ndarray:  # fmt: skip
    """``force`` with its friction part capped so that its impulse over ``dt`` at most stops the slip:
    |f_t| dt ≤ |v_t| / w, with w = t̂ᵀ W t̂ the inverse effective mass of the two bodies' contact points
    along the slip (W = J H⁻¹ Jᵀ of the relative motion). Implicit friction's answer for one contact."""
    normal_part = float(force @ normal) * normal
    friction = force - normal_part
    slip = relative_velocity - float(relative_velocity @ normal) * normal
    magnitude = float(np.linalg.norm(friction))
    if magnitude == 0.0 or inverse_mass <= 0.0:
        return force
    cap = float(np.linalg.norm(slip)) / (dt * inverse_mass)
    return force if magnitude <= cap else normal_part + friction * (cap / magnitude)
