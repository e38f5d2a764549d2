"""Schema of a robot description: links, joints, limits, masses, inertias, contact points.

Lengths in metres, masses in kilograms, angles in degrees at this boundary (``*_deg`` keys);
:mod:`biped_ocp.model.robot` converts to SI radians when it builds the Pinocchio model.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from biped_ocp.spec.base import FiniteFloat, Frozen, PositiveFloat, Vec3

JointType = Literal["revolute", "prismatic"]


def _nonzero_axis(v: tuple[float, float, float]) -> tuple[float, float, float]:
    """Reject a zero axis vector."""
    if math.hypot(*v) < 1e-9:
        raise ValueError("axis must be a non-zero vector")
    return v


class Cylinder(Frozen):
    """Solid cylinder of uniform density.

    Attributes
    ----------
    radius_m : float
        Radius [m].
    length_m : float
        Length along ``axis`` [m].
    axis : tuple of 3 floats
        Direction of the cylinder axis in the link frame (normalised on use).
    center_m : tuple of 3 floats
        Centre of the cylinder (= centre of mass) in the link frame [m].
    """

    kind: Literal["cylinder"] = "cylinder"
    radius_m: PositiveFloat
    length_m: PositiveFloat
    axis: Vec3 = (0.0, 0.0, 1.0)
    center_m: Vec3 = (0.0, 0.0, 0.0)

    _axis_nonzero = field_validator("axis")(_nonzero_axis)


class Box(Frozen):
    """Solid box of uniform density, edges along the link frame's axes.

    Attributes
    ----------
    size_m : tuple of 3 floats
        Edge lengths along x, y, z [m].
    center_m : tuple of 3 floats
        Centre of the box (= centre of mass) in the link frame [m].
    """

    kind: Literal["box"] = "box"
    size_m: tuple[PositiveFloat, PositiveFloat, PositiveFloat]
    center_m: Vec3 = (0.0, 0.0, 0.0)


class Link(Frozen):
    """A rigid body with uniform mass distribution over ``shape``.

    Attributes
    ----------
    name : str
        Unique link name.
    mass_kg : float
        Mass [kg], strictly positive.
    shape : Cylinder or Box
        Geometry giving the centre of mass and the inertia tensor.
    """

    name: str = Field(min_length=1)
    mass_kg: PositiveFloat
    shape: Annotated[Cylinder | Box, Field(discriminator="kind")]


class Joint(Frozen):
    """A one-degree-of-freedom joint between ``parent`` and ``child`` links.

    Attributes
    ----------
    name : str
        Unique joint name.
    type : {"revolute", "prismatic"}
        Joint kind.
    parent, child : str
        Link names (``parent`` may be ``"world"`` for base joints).
    origin_m : tuple of 3 floats
        Position of the joint frame in the parent link frame [m] (no rotation offset).
    axis : tuple of 3 floats
        Joint axis in the joint frame (any direction; normalised on use).
    range_deg : (float, float), optional
        Lower and upper limit [deg] of a revolute joint.
    range_m : (float, float), optional
        Lower and upper limit [m] of a prismatic joint.
    group : str, optional
        Actuator group (e.g. ``"knee"``): joints of one group share the actuator settings of the
        problem file. Joints without a group are passive.
    """

    name: str = Field(min_length=1)
    type: JointType
    parent: str
    child: str
    origin_m: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3
    range_deg: tuple[FiniteFloat, FiniteFloat] | None = None
    range_m: tuple[FiniteFloat, FiniteFloat] | None = None
    group: str | None = None

    _axis_nonzero = field_validator("axis")(_nonzero_axis)

    @model_validator(mode="after")
    def _range_fits_type(self) -> "Joint":
        rng = self.range_deg if self.type == "revolute" else self.range_m
        wrong = self.range_m if self.type == "revolute" else self.range_deg
        if wrong is not None:
            need = "range_deg" if self.type == "revolute" else "range_m"
            raise ValueError(f"a {self.type} joint takes {need}, not the other unit")
        if rng is not None and not rng[0] < rng[1]:
            raise ValueError(f"range is inverted or empty: lower {rng[0]} must be < upper {rng[1]}")
        return self


class ContactPoint(Frozen):
    """A point of a link that can touch the ground (heel, toe).

    Attributes
    ----------
    name : str
        Unique contact point name.
    link : str
        Link carrying the point.
    position_m : tuple of 3 floats
        Position in the link frame [m].
    foot : str
        Foot label used to sum ground reaction forces per foot (e.g. ``"right"``).
    """

    name: str
    link: str
    position_m: Vec3
    foot: str


class RobotDescription(Frozen):
    """A tree of links and joints, rooted at the world by the base joints of the motion.

    The base joints (floating-base constraint of the motion, e.g. vertical only for hopping) are
    not part of the robot: :class:`biped_ocp.spec.problem.Motion` adds them.

    Attributes
    ----------
    name : str
        Robot name.
    source : str
        Provenance of the figures.
    base_link : str
        Root link that the base joints move.
    links, joints, contacts : lists
        The bodies, the joints between them, and the ground contact points.
    """

    name: str
    source: str = ""
    base_link: str
    links: list[Link] = Field(min_length=1)
    joints: list[Joint] = Field(default_factory=list)
    contacts: list[ContactPoint] = Field(default_factory=list)

    @model_validator(mode="after")
    def _tree(self) -> "RobotDescription":
        names = [link.name for link in self.links]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"duplicate link names {sorted(dup)}")
        jn = [j.name for j in self.joints]
        dupj = {n for n in jn if jn.count(n) > 1}
        if dupj:
            raise ValueError(f"duplicate joint names {sorted(dupj)}")
        if self.base_link not in names:
            raise ValueError(f"base_link {self.base_link!r} is not a link; links are {names}")
        children = {}
        for j in self.joints:
            if j.parent not in names:
                raise ValueError(f"joint {j.name!r}: parent {j.parent!r} is not a link of {names}")
            if j.child not in names:
                raise ValueError(f"joint {j.name!r}: child {j.child!r} is not a link of {names}")
            if j.child in children:
                raise ValueError(f"link {j.child!r} is the child of two joints ({children[j.child]}, {j.name})")
            if j.child == self.base_link:
                raise ValueError(f"joint {j.name!r}: the base link {self.base_link!r} cannot be a child")
            children[j.child] = j.name
        orphans = [n for n in names if n != self.base_link and n not in children]
        if orphans:
            raise ValueError(f"links {orphans} are not connected to the base link by any joint")
        for c in self.contacts:
            if c.link not in names:
                raise ValueError(f"contact {c.name!r}: link {c.link!r} is not a link of {names}")
        return self

    @property
    def total_mass_kg(self) -> float:
        """Sum of link masses [kg]."""
        return float(sum(link.mass_kg for link in self.links))
