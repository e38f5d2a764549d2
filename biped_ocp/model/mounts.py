"""The motor-gear units' masses on the links that carry them.

A robot file may say where each actuated joint's unit sits (``Joint.actuator_mount``: a link and a
position in its frame) and how much unit mass its link masses already hold
(``included_actuator_mass_kg``). When the problem's unit has a known mass (motor plus gearhead, from
the catalog or an explicit block's ``mass_kg``), the link carrying it gets the difference, unit mass
minus included mass, as a point mass at the mount: the link's mass, centre of mass and rotational
inertia follow by the parallel-axis theorem. The point mass has no rotational inertia of its own:
the rotor and gearhead inertias enter the dynamics as the reflected inertia of the unit
(:mod:`biped_ocp.model.actuator`), not twice. A unit of unknown mass changes nothing (its included
mass stays in the link), and so does a unit whose mass equals the included mass (to
:data:`NET_MASS_ZERO_KG`): such a robot's model is the one its file alone gives, bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from biped_ocp.errors import SpecError
from biped_ocp.spec.robot_schema import LINK_MASS_RANGE_KG, RobotDescription, included_mass

#: A net unit mass within this of zero [kg] is zero: 1 ug, far below a datasheet's gram, above the
#: rounding of a motor's and a gearhead's mass added (e.g. 0.01 + 0.05 - 0.06 = 6.9e-18 in floating point).
NET_MASS_ZERO_KG = 1e-9


@dataclass(frozen=True)
class UnitMass:
    """The mass one joint's unit brings to the link it is mounted on.

    Attributes
    ----------
    joint : str
        The actuated joint.
    link : str
        The link carrying the unit.
    position : tuple of 3 floats
        The unit's centre of mass in that link's frame [m].
    included : float
        Unit mass the link's mass already holds [kg].
    unit : float or None
        The problem's unit mass, motor plus gearhead [kg]; None where either is not known.
    """

    joint: str
    link: str
    position: tuple[float, float, float]
    included: float
    unit: float | None

    @property
    def net(self) -> float:
        """Mass added to the link [kg]: ``unit - included``; 0 where the unit mass is not known or the
        difference is within :data:`NET_MASS_ZERO_KG`."""
        net = 0.0 if self.unit is None else self.unit - self.included
        return 0.0 if abs(net) <= NET_MASS_ZERO_KG else net

    def describe(self) -> str:
        """One line: the unit, where it sits and what it adds."""
        where = f"{self.joint} unit on {self.link} at ({', '.join(f'{x:g}' for x in self.position)}) m"
        if self.unit is None:
            return f"{where}: mass not known: the link masses' own ({self.included:g} kg included)"
        return f"{where}: {self.unit:.4g} kg, {self.included:.4g} kg included: {self.net:+.4g} kg"


def unit_masses(description: RobotDescription, units: Mapping[str, object]) -> tuple[UnitMass, ...]:
    """The unit masses of a robot's mounted joints, in the robot file's joint order.

    Parameters
    ----------
    description : RobotDescription
        The robot (mounts and included masses).
    units : mapping of str to ActuationUnit
        The unit of each actuated joint, by joint name (a joint missing here keeps its included mass).

    Returns
    -------
    tuple of UnitMass
        Empty for a robot without mounts.
    """
    out = []
    for joint in description.joints:
        mount = joint.actuator_mount
        if mount is None:
            continue
        unit = units.get(joint.name)
        out.append(UnitMass(joint=joint.name, link=mount.link, position=tuple(mount.position_m),
                            included=float(included_mass(description, joint) or 0.0),
                            unit=None if unit is None else unit.mass))
    return tuple(out)


def added_by_link(masses: tuple[UnitMass, ...]) -> dict[str, float]:
    """Net added mass per link [kg], links with a mounted unit only (in order of first mount)."""
    out: dict[str, float] = {}
    for m in masses:
        out[m.link] = out.get(m.link, 0.0) + m.net
    return out


def _parallel_axis(mass: float, offset: np.ndarray) -> np.ndarray:
    """Inertia (3, 3) [kg m^2] of a point ``mass`` [kg] at ``offset`` [m] about the origin."""
    return mass * (float(offset @ offset) * np.eye(3) - np.outer(offset, offset))


def with_point_masses(link: str, mass: float, com: np.ndarray, inertia: np.ndarray,
                      points: list[tuple[float, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """A body's mass, centre of mass and inertia after adding (or removing) point masses.

    Parameters
    ----------
    link : str
        The body's name, for the error message.
    mass : float
        Mass [kg].
    com : ndarray (3,)
        Centre of mass in the body frame [m].
    inertia : ndarray (3, 3)
        Inertia about ``com`` [kg m^2].
    points : list of (float, ndarray (3,))
        Point masses [kg] (negative: removed) at positions in the body frame [m].

    Returns
    -------
    mass, com, inertia
        The combined body: ``M = m + sum m_k``, ``c' = (m c + sum m_k p_k) / M`` and
        ``I' = I + m S(c - c') + sum m_k S(p_k - c')`` with ``S(d) = |d|^2 1 - d d^T``.

    Raises
    ------
    biped_ocp.errors.SpecError
        The combined mass is below :data:`LINK_MASS_RANGE_KG`'s lower bound, or its inertia is not
        that of a body (a negative principal moment, or one larger than the other two together).
    """
    total = mass + sum(m for m, _ in points)
    if not total >= LINK_MASS_RANGE_KG[0]:
        raise SpecError([f"link {link!r}: its mass {mass:g} kg with the units' net masses "
                        f"{[round(m, 6) for m, _ in points]} kg is {total:.6g} kg; allowed: at least "
                        f"{LINK_MASS_RANGE_KG[0]:g} kg (a lighter unit than the included mass removes at most that)"])
    centre = (mass * com + sum(m * p for m, p in points)) / total
    out = inertia + _parallel_axis(mass, com - centre)
    for m, p in points:
        out = out + _parallel_axis(m, p - centre)
    moments = np.linalg.eigvalsh(0.5 * (out + out.T))
    tol = 1e-12 * max(float(np.max(np.abs(moments))), 1e-12)
    if moments[0] < -tol or moments[2] > moments[0] + moments[1] + tol:
        shown = ", ".join(f"{x:.3g}" for x in moments)
        raise SpecError([f"link {link!r}: with the units' net masses {[round(m, 6) for m, _ in points]} kg its "
                        f"principal moments of inertia are ({shown}) kg m^2, not a body's; allowed: "
                        "included masses and mounts that leave the link a body (mount the unit nearer the "
                        "link's centre of mass, or include less of its mass)"])
    return total, centre, out
