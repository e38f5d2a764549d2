"""The plant as the OCP sees it: all of it, or (synchronous hopping) the base and one leg, mirrored.

For a sagittally symmetric robot hopping with both legs together the left leg's coordinates,
motor states and voltages equal the right leg's, and the residual rows of the left leg equal the
right leg's. :class:`ReducedPlant` keeps the base and the right leg (``x_full = E_x x``,
``u_full = E_u u``) and the residual rows of the kept entries; outputs are selected the same way
and integral costs count each kept joint with its multiplicity (2 for a mirrored joint).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from biped_ocp.model.plant import OUTPUTS, Plant

_LEFT = re.compile(r"_l\b")


def representative_label(label: str) -> str:
    """The right-leg label standing for a label of the left leg (``q[hip_l]`` -> ``q[hip_r]``,
    ``toe_l`` -> ``toe_r``, ``hip_l+U`` -> ``hip_r+U``); other labels are their own."""
    return _LEFT.sub("_r", label)


def _representatives(labels) -> list[str]:
    """Each label's representative among ``labels`` (a left-leg label without a right twin is its own)."""
    return [representative_label(lab) if representative_label(lab) in labels else lab for lab in labels]


def _kept(labels, mirror: bool) -> np.ndarray:
    """Indices of the entries a (mirrored) reduction keeps: those that represent themselves."""
    if not mirror:
        return np.arange(len(labels))
    return np.array([i for i, rep in enumerate(_representatives(labels)) if rep == labels[i]], dtype=int)


def _expansion(labels: tuple[str, ...], mirror: bool) -> tuple[np.ndarray, np.ndarray]:
    """(E, kept): ``full = E @ reduced``; ``kept`` the full indices of the reduced entries."""
    kept = _kept(labels, mirror)
    if not mirror:
        return np.eye(len(labels)), kept
    e = np.zeros((len(labels), len(kept)))
    for i, rep in enumerate(_representatives(labels)):
        e[i, list(kept).index(labels.index(rep))] = 1.0
    return e, kept


@dataclass(frozen=True)
class ReducedPlant:
    """Residual and outputs of a plant on a (possibly mirrored) reduced state.

    Attributes
    ----------
    plant : Plant
    mirror : bool
    """

    plant: Plant
    mirror: bool

    @cached_property
    def _x(self) -> tuple[np.ndarray, np.ndarray]:
        return _expansion(self.plant.x.labels, self.mirror)

    @cached_property
    def _u(self) -> tuple[np.ndarray, np.ndarray]:
        return _expansion(self.plant.u.labels, self.mirror)

    @property
    def expand_x(self) -> np.ndarray:
        """(nx_full, nx): full state = expand_x @ reduced state."""
        return self._x[0]

    @property
    def expand_u(self) -> np.ndarray:
        """(nu_full, nu)."""
        return self._u[0]

    @property
    def x_kept(self) -> np.ndarray:
        """Full-state indices of the reduced state entries."""
        return self._x[1]

    @property
    def u_kept(self) -> np.ndarray:
        """Full-control indices of the reduced controls."""
        return self._u[1]

    @property
    def nx(self) -> int:
        """Reduced state size."""
        return len(self.x_kept)

    @property
    def nu(self) -> int:
        """Reduced control size."""
        return len(self.u_kept)

    @property
    def x_labels(self) -> tuple[str, ...]:
        """Labels of the reduced state entries."""
        return tuple(self.plant.x.labels[i] for i in self.x_kept)

    @property
    def u_labels(self) -> tuple[str, ...]:
        """Labels of the reduced controls."""
        return tuple(self.plant.u.labels[i] for i in self.u_kept)

    @cached_property
    def joints(self) -> np.ndarray:
        """Indices (actuated order) of the kept actuated joints."""
        return _kept(self.plant.biped.actuated, self.mirror)

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the kept actuated joints."""
        return tuple(self.plant.biped.actuated[i] for i in self.joints)

    @cached_property
    def multiplicity(self) -> np.ndarray:
        """How many actuated joints each kept joint stands for (1 or 2)."""
        act = self.plant.biped.actuated
        reps = _representatives(act) if self.mirror else list(act)
        return np.array([reps.count(act[i]) for i in self.joints], dtype=float)

    @cached_property
    def contact_points(self) -> np.ndarray:
        """Indices of the kept contact points."""
        return _kept(self.plant.biped.robot.contact_frames, self.mirror)

    @cached_property
    def feet(self) -> np.ndarray:
        """Indices (sorted foot order) of the kept feet."""
        feet = self.plant.biped.feet
        frames = self.plant.biped.robot.contact_frames
        foot_of = dict(zip(frames, self.plant.biped.robot.contact_feet))
        kept = {foot_of[frames[k]] for k in self.contact_points}
        return np.array([i for i, f in enumerate(feet) if f in kept], dtype=int)

    @cached_property
    def foot_multiplicity(self) -> np.ndarray:
        """Feet each kept foot stands for."""
        return np.full(len(self.feet), len(self.plant.biped.feet) / len(self.feet))

    @cached_property
    def residual(self) -> ca.Function:
        """``r(x, xdot, u, p)`` on the reduced variables (the kept rows of the plant's residual)."""
        x, xd = ca.SX.sym("x", self.nx), ca.SX.sym("xdot", self.nx)
        u, p = ca.SX.sym("u", self.nu), ca.SX.sym("p", self.plant.p.size)
        ex, eu = ca.DM(self.expand_x), ca.DM(self.expand_u)
        r = self.plant.residual(ex @ x, ex @ xd, eu @ u, p)
        return ca.Function("reduced_residual", [x, xd, u, p], [r[list(self.x_kept)]], ["x", "xdot", "u", "p"], ["r"])

    @cached_property
    def outputs(self) -> ca.Function:
        """The plant's named outputs on the reduced variables, restricted to kept joints, feet and points."""
        x, u, p = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("p", self.plant.p.size)
        full = self.plant.outputs(ca.DM(self.expand_x) @ x, ca.DM(self.expand_u) @ u, p)
        names = [n for n, _ in OUTPUTS]
        out = []
        pts3 = [3 * k + c for k in self.contact_points for c in range(3)]
        feet3 = [3 * k + c for k in self.feet for c in range(3)]
        for name, value in zip(names, full):
            if name in ("grf",):
                out.append(value[feet3])
            elif name in ("contact_forces", "contact_positions"):
                out.append(value[pts3])
            else:
                out.append(value[list(self.joints)])
        return ca.Function("reduced_outputs", [x, u, p], out, ["x", "u", "p"], names)

    def full_states(self, x: np.ndarray) -> np.ndarray:
        """(nx_full, M) states of the whole robot from reduced columns (nx, M)."""
        return self.expand_x @ np.asarray(x)

    def full_controls(self, u: np.ndarray) -> np.ndarray:
        """(nu_full, M) controls of the whole robot."""
        return self.expand_u @ np.asarray(u)
