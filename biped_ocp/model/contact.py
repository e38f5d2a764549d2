"""Compliant ground contact: Hunt-Crossley normal force and regularized Coulomb friction.

The ground is the plane z = 0. For a contact point at height ``z`` with velocity ``(vx, vy, vz)``:

- penetration ``d = softplus(-z, s) + d_floor`` (a smooth max(-z, 0) of width ``s``, kept above
  :data:`PENETRATION_FLOOR_M`)
- normal force ``F_n = k d^n * softplus(1 - 1.5 c vz, w)`` (Hunt & Crossley 1975; the damping
  factor cannot pull the foot into the ground; ``w`` = :attr:`HuntCrossleyContact.damping_width`,
  0.01 by default)
- friction ``F_t = -mu F_n tanh(v_t / v_eps)`` per tangential axis

Smooth everywhere, so it can sit inside an NLP; works on floats, numpy and CasADi symbols.

Why the floor: the softplus underflows to exactly 0 once the point is more than about 745
smoothing lengths above the ground (7.4 cm at the default 1e-4 m); the second derivative of
``k d^n`` (n = 1.5) is then ``n (n - 1) k d^(n-2) d'^2 = inf * 0 = NaN``, and an NLP solver with an
exact Hessian stops (IPOPT: Invalid_Number_Detected). With ``d >= 1e-200 m`` every derivative stays
finite; the force changes by at most ``k * 1e-300`` N (2e-294 N at k = 2e6), far below the last bit
of any force the model produces (measured: the pipeline's figures are unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

from biped_ocp.model.numeric import softplus, tanh

#: Smallest penetration [m] the model uses (see the module docstring: finite Hessians in flight).
PENETRATION_FLOOR_M = 1e-200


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
    damping_width : float
        Width w [1] of the softplus that keeps the Hunt-Crossley factor ``1 - 1.5 c vz`` positive.
        It switches the damping off within about ``w / (1.5 c)`` [m/s] of ``vz = 1 / (1.5 c)``
        (0.002 m/s around 0.22 m/s at c = 3 s/m), a kink an NLP's Newton steps may not cross;
        continuation can widen it (it is an entry of the plant's ``p``).
    """

    stiffness: float
    exponent: float = 1.5
    damping: float = 1.0
    friction_coefficient: float = 0.8
    friction_velocity: float = 0.01
    smoothing: float = 1e-4
    damping_width: float = 0.01

    def penetration(self, z):
        """Smoothed penetration depth [m] of a point at height ``z`` [m], at least :data:`PENETRATION_FLOOR_M`."""
        return softplus(-z, self.smoothing) + PENETRATION_FLOOR_M

    def normal_force(self, z, vz):
        """Vertical force [N] on a point at height ``z`` [m] moving at ``vz`` [m/s]."""
        d = self.penetration(z)
        return self.stiffness * d**self.exponent * softplus(1.0 - 1.5 * self.damping * vz, self.damping_width)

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
