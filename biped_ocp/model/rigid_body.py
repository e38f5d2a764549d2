"""CasADi rigid-body dynamics generated from a Pinocchio model's own tree.

PyPI's ``pin`` wheels have no ``pinocchio.casadi``, so the recursive algorithms are written here
over CasADi SX, reading only the tree (parents, joint types and axes, placements, inertias):
the recursive Newton-Euler algorithm (inverse dynamics), the mass matrix (the Jacobian of RNEA
with respect to the acceleration, exact since RNEA is affine in it), bias forces, forward
dynamics (LDL^T solve of the mass matrix), frame kinematics and centre of mass.
Spatial conventions follow Pinocchio: motions (v, w) and forces (f, n), local frames.
Supported joints: revolute and prismatic about any axis (RX/RY/RZ, PX/PY/PZ, *Unaligned).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np
import pinocchio as pin

_REVOLUTE = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
_PRISMATIC = {"JointModelPX": (1, 0, 0), "JointModelPY": (0, 1, 0), "JointModelPZ": (0, 0, 1)}


def _joint_kind_axis(jmodel: pin.JointModel) -> tuple[str, np.ndarray]:
    name = jmodel.shortname()
    if name in _REVOLUTE:
        return "revolute", np.asarray(_REVOLUTE[name], dtype=float)
    if name in _PRISMATIC:
        return "prismatic", np.asarray(_PRISMATIC[name], dtype=float)
    if name == "JointModelRevoluteUnaligned":
        return "revolute", np.asarray(jmodel.extract().axis, dtype=float).ravel()
    if name == "JointModelPrismaticUnaligned":
        return "prismatic", np.asarray(jmodel.extract().axis, dtype=float).ravel()
    raise NotImplementedError(f"joint type {name} is not supported (revolute and prismatic joints only)")


def _skew(a):
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]), ca.horzcat(-a[1], a[0], 0))


def _rotation(axis: np.ndarray, angle):
    """Rodrigues' formula: rotation by ``angle`` about the unit vector ``axis``."""
    k = _skew(ca.DM(axis))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class _Joint:
    parent: int
    kind: str
    axis: np.ndarray
    rot0: np.ndarray
    trans0: np.ndarray
    mass: float
    com: np.ndarray
    inertia_com: np.ndarray
    idx_q: int


def _tree(model: pin.Model) -> list[_Joint]:
    joints = []
    for i in range(1, model.njoints):
        kind, axis = _joint_kind_axis(model.joints[i])
        axis = axis / np.linalg.norm(axis)
        if model.joints[i].nq != 1:  # pragma: no cover - excluded by _joint_kind_axis
            raise NotImplementedError("only one-DoF joints")
        placement = model.jointPlacements[i]
        inertia = model.inertias[i]
        joints.append(_Joint(parent=int(model.parents[i]), kind=kind, axis=axis,
                             rot0=np.asarray(placement.rotation), trans0=np.asarray(placement.translation),
                             mass=float(inertia.mass), com=np.asarray(inertia.lever),
                             inertia_com=np.asarray(inertia.inertia), idx_q=int(model.joints[i].idx_q)))
    return joints


@dataclass(frozen=True)
class CasadiDynamics:
    """Named, cached CasADi functions of the rigid-body dynamics of a Pinocchio model.

    Parameters
    ----------
    model : pinocchio.Model
        A tree of one-DoF revolute/prismatic joints (nq == nv).

    Notes
    -----
    Every function takes and returns column vectors, SI units: q [m or rad], v [m/s or rad/s],
    a [m/s^2 or rad/s^2], tau [N or N m]. Results are cached per instance.
    """

    model: pin.Model
    _joints: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.model.nq != self.model.nv:
            raise NotImplementedError("configuration and velocity dimensions differ (free flyer?)")
        object.__setattr__(self, "_joints", _tree(self.model))

    @property
    def nq(self) -> int:
        """Number of coordinates."""
        return self.model.nq

    # ------------------------------------------------------------------ symbolic algorithms
    def _placements(self, q):
        """Parent-to-child rotations and translations for configuration q."""
        out = []
        for j in self._joints:
            qi = q[j.idx_q]
            if j.kind == "revolute":
                rot = ca.DM(j.rot0) @ _rotation(j.axis, qi)
                trans = ca.DM(j.trans0)
            else:
                rot = ca.DM(j.rot0)
                trans = ca.DM(j.trans0) + ca.DM(j.rot0) @ (ca.DM(j.axis) * qi)
            out.append((rot, trans))
        return out

    def _world_poses(self, q):
        """World rotation and position of every joint frame (index 0 = universe)."""
        rots = [ca.DM.eye(3)]
        poss = [ca.DM.zeros(3)]
        for j, (rot, trans) in zip(self._joints, self._placements(q)):
            rots.append(rots[j.parent] @ rot)
            poss.append(poss[j.parent] + rots[j.parent] @ trans)
        return rots, poss

    def rnea_expr(self, q, v, a, gravity: bool = True):
        """Joint efforts tau = M(q) a + C(q, v) v + g(q) as an SX expression."""
        g = np.asarray(self.model.gravity.linear, dtype=float) if gravity else np.zeros(3)
        n = len(self._joints)
        vel_lin, vel_ang = [ca.SX.zeros(3)], [ca.SX.zeros(3)]
        acc_lin, acc_ang = [ca.SX(-g)], [ca.SX.zeros(3)]
        f_lin, f_ang = [], []
        placements = self._placements(q)
        for j, (rot, trans) in zip(self._joints, placements):
            rt = rot.T
            s_lin = ca.DM(j.axis) if j.kind == "prismatic" else ca.DM.zeros(3)
            s_ang = ca.DM(j.axis) if j.kind == "revolute" else ca.DM.zeros(3)
            vi, ai, qd = v[j.idx_q], a[j.idx_q], None
            qd = vi
            wp, vp = vel_ang[j.parent], vel_lin[j.parent]
            w = rt @ wp + s_ang * qd
            vl = rt @ (vp + ca.cross(wp, trans)) + s_lin * qd
            awp, avp = acc_ang[j.parent], acc_lin[j.parent]
            aw = rt @ awp + s_ang * ai + ca.cross(w, s_ang * qd)
            av = rt @ (avp + ca.cross(awp, trans)) + s_lin * ai + ca.cross(w, s_lin * qd) + ca.cross(vl, s_ang * qd)
            vel_lin.append(vl)
            vel_ang.append(w)
            acc_lin.append(av)
            acc_ang.append(aw)
            c = ca.DM(j.com)
            ic = ca.DM(j.inertia_com)
            # spatial inertia times motion: h = (m (v - c x w), Ic w + c x h_lin)
            h_lin = j.mass * (vl - ca.cross(c, w))
            h_ang = ic @ w + ca.cross(c, h_lin)
            ia_lin = j.mass * (av - ca.cross(c, aw))
            ia_ang = ic @ aw + ca.cross(c, ia_lin)
            # f = I a + v x* (I v)
            f_lin.append(ia_lin + ca.cross(w, h_lin))
            f_ang.append(ia_ang + ca.cross(w, h_ang) + ca.cross(vl, h_lin))
        tau = [None] * n
        for k in range(n - 1, -1, -1):
            j = self._joints[k]
            s_lin = j.axis if j.kind == "prismatic" else np.zeros(3)
            s_ang = j.axis if j.kind == "revolute" else np.zeros(3)
            tau[j.idx_q] = ca.dot(ca.DM(s_lin), f_lin[k]) + ca.dot(ca.DM(s_ang), f_ang[k])
            if j.parent > 0:
                rot, trans = placements[k]
                fl = rot @ f_lin[k]
                f_lin[j.parent - 1] = f_lin[j.parent - 1] + fl
                f_ang[j.parent - 1] = f_ang[j.parent - 1] + rot @ f_ang[k] + ca.cross(trans, fl)
        return ca.vertcat(*tau)

    # ------------------------------------------------------------------ functions
    def _sym(self, name: str):
        return ca.SX.sym(name, self.nq)

    @cached_property
    def inverse_dynamics(self) -> ca.Function:
        """``tau = inverse_dynamics(q, v, a)`` (RNEA with gravity)."""
        q, v, a = self._sym("q"), self._sym("v"), self._sym("a")
        return ca.Function("inverse_dynamics", [q, v, a], [self.rnea_expr(q, v, a)], ["q", "v", "a"], ["tau"])

    @cached_property
    def mass_matrix(self) -> ca.Function:
        """``M = mass_matrix(q)``, the joint-space inertia matrix [kg, kg m, kg m^2]."""
        q, a = self._sym("q"), self._sym("a")
        expr = self.rnea_expr(q, ca.SX.zeros(self.nq), a, gravity=False)
        m = ca.jacobian(expr, a)
        m = 0.5 * (m + m.T)
        return ca.Function("mass_matrix", [q], [ca.densify(m)], ["q"], ["M"])

    @cached_property
    def bias_forces(self) -> ca.Function:
        """``b = bias_forces(q, v)`` = C(q, v) v + g(q) (RNEA with zero acceleration)."""
        q, v = self._sym("q"), self._sym("v")
        return ca.Function("bias_forces", [q, v], [self.rnea_expr(q, v, ca.SX.zeros(self.nq))], ["q", "v"], ["b"])

    @cached_property
    def gravity_forces(self) -> ca.Function:
        """``g = gravity_forces(q)``, generalized gravity [N or N m]."""
        q = self._sym("q")
        z = ca.SX.zeros(self.nq)
        return ca.Function("gravity_forces", [q], [self.rnea_expr(q, z, z)], ["q"], ["g"])

    def forward_dynamics_expr(self, q, v, tau):
        """SX expression of a = M(q)^-1 (tau - b(q, v)), by an unrolled LDL^T solve."""
        m = self.mass_matrix(q)
        rhs = tau - self.bias_forces(q, v)
        return ldl_solve(m, rhs)

    @cached_property
    def forward_dynamics(self) -> ca.Function:
        """``a = forward_dynamics(q, v, tau)``."""
        q, v, tau = self._sym("q"), self._sym("v"), self._sym("tau")
        return ca.Function("forward_dynamics", [q, v, tau], [self.forward_dynamics_expr(q, v, tau)],
                           ["q", "v", "tau"], ["a"])

    def frame_position_expr(self, q, frame: str):
        """World position [m] of a Pinocchio frame's origin as an SX expression."""
        fid = self.model.getFrameId(frame)
        if fid >= len(self.model.frames):
            raise KeyError(f"no frame {frame!r}")
        fr = self.model.frames[fid]
        rots, poss = self._world_poses(q)
        j = int(fr.parentJoint)
        return poss[j] + rots[j] @ ca.DM(np.asarray(fr.placement.translation))

    def frame_rotation_expr(self, q, frame: str):
        """World rotation of a Pinocchio frame as an SX expression."""
        fr = self.model.frames[self.model.getFrameId(frame)]
        rots, _ = self._world_poses(q)
        return rots[int(fr.parentJoint)] @ ca.DM(np.asarray(fr.placement.rotation))

    def points_function(self, frames: tuple[str, ...]) -> ca.Function:
        """``p, dp, J = f(q, v)``: positions (3, n), velocities (3, n) and stacked Jacobian (3n, nq)."""
        q, v = self._sym("q"), self._sym("v")
        pos = ca.horzcat(*[self.frame_position_expr(q, f) for f in frames])
        flat = ca.vec(pos)
        jac = ca.jacobian(flat, q)
        vel = ca.reshape(jac @ v, 3, len(frames))
        return ca.Function("contact_points", [q, v], [pos, vel, jac], ["q", "v"], ["p", "dp", "J"])

    def com_expr(self, q):
        """Centre of mass [m] as an SX expression."""
        rots, poss = self._world_poses(q)
        total = 0.0
        acc = ca.SX.zeros(3)
        for k, j in enumerate(self._joints):
            acc += j.mass * (poss[k + 1] + rots[k + 1] @ ca.DM(j.com))
            total += j.mass
        root = self.model.inertias[0]
        if root.mass > 0:
            acc += root.mass * ca.DM(np.asarray(root.lever))
            total += root.mass
        return acc / total

    @cached_property
    def center_of_mass(self) -> ca.Function:
        """``c = center_of_mass(q)`` [m]."""
        q = self._sym("q")
        return ca.Function("center_of_mass", [q], [self.com_expr(q)], ["q"], ["com"])


def ldl_solve(m, b):
    """Solve ``m x = b`` for symmetric positive-definite ``m`` by an unrolled LDL^T factorization.

    Works on SX, MX-free symbolic and numeric (DM) inputs; n^3/6 operations, no pivoting
    (mass matrices are positive definite).
    """
    n = m.shape[0]
    L = [[None] * n for _ in range(n)]
    d = [None] * n
    for i in range(n):
        for j in range(i):
            s = m[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k] * d[k]
            L[i][j] = s / d[j]
        s = m[i, i]
        for k in range(i):
            s = s - L[i][k] * L[i][k] * d[k]
        d[i] = s
    y = [None] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y[i] = s
    x = [None] * n
    for i in range(n - 1, -1, -1):
        s = y[i] / d[i]
        for k in range(i + 1, n):
            s = s - L[k][i] * x[k]
        x[i] = s
    return ca.vertcat(*x)
