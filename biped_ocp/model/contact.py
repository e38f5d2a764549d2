"""Compliant ground contact: Hunt-Crossley normal force and regularized Coulomb friction.

The ground is the plane z = 0. For a contact point at height ``z`` with velocity ``(vx, vy, vz)``:

- penetration ``d = softplus(-z, s)`` (a smooth max(-z, 0) of width ``s``)
- normal force ``F_n = k d^n * softplus(1 - 1.5 c vz, 0.01)`` (Hunt & Crossley 1975; the damping
  factor cannot pull the foot into the ground)
- friction ``F_t = -mu F_n tanh(v_t / v_eps)`` per tangential axis

Smooth everywhere, so it can sit inside an NLP; works on floats, numpy and CasADi symbols.
"""

from __future__ import annotations

from dataclasses import dataclass

from biped_ocp.model.numeric import softplus, tanh


@dataclass(frozen=True)
class HuntCrossleyContact:
    """Ground contact model parameters.

    Attributes
    ----------
    stiffness : float
        k [N/m^n].
    exponent : float
        n.
    damping : float
        c [s/m].
    friction_coefficient : float
        mu.
    friction_velocity : float
        v_eps [m/s].
    smoothing : float
        Penetration smoothing length s [m].
    """

    stiffness: float
    exponent: float = 1.5
    damping: float = 1.0
    friction_coefficient: float = 0.8
    friction_velocity: float = 0.01
    smoothing: float = 1e-4

    def penetration(self, z):
        """Smoothed penetration depth [m] of a point at height ``z`` [m]."""
        return softplus(-z, self.smoothing)

    def normal_force(self, z, vz):
        """Vertical force [N] on a point at height ``z`` [m] moving at ``vz`` [m/s]."""
        d = self.penetration(z)
        return self.stiffness * d**self.exponent * softplus(1.0 - 1.5 * self.damping * vz, 0.01)

    def friction_force(self, normal, v_tangential):
        """Tangential force [N] along one axis for normal force [N] and sliding speed [m/s]."""
        return -self.friction_coefficient * normal * tanh(v_tangential / self.friction_velocity)

    def force(self, z, vx, vy, vz):
        """Contact force components (fx, fy, fz) [N] on the point."""
        fn = self.normal_force(z, vz)
        return self.friction_force(fn, vx), self.friction_force(fn, vy), fn

    def static_penetration(self, load: float) -> float:
        """Penetration [m] at which one contact point carries ``load`` [N] at rest (k d^n = load)."""
        return (load / self.stiffness) ** (1.0 / self.exponent)
