"""Schema of a robot imported from a URDF file: which joints move, which are locked, where the contacts are.

A problem's ``robot:`` (or a robot file) is this mapping instead of a robot description when it
has the key ``urdf``. The URDF gives the links, joints and inertias; this declaration gives what a
URDF does not: the actuator group of each joint kept as a degree of freedom (the problem's
``actuators.joints`` then say SEA or rigid, lever ratio and unit per group, as for a YAML robot),
the angle of each joint locked for a sagittal study, and the contact points with their foot.
:mod:`biped_ocp.spec.urdf_reduce` turns both into a :class:`~biped_ocp.spec.robot_schema.RobotDescription`.
Angles in degrees, lengths in metres at this boundary.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from biped_ocp.spec.base import FiniteFloat, Frozen, StrictBool, StrictInt, Vec3
from biped_ocp.spec.robot_schema import PassiveSpring


class UrdfJointUse(Frozen):
    """A URDF joint kept as a degree of freedom.

    Attributes
    ----------
    group : str, optional
        Actuator group (a key of the problem's ``actuators.joints``); None: a passive joint.
    leg : str, optional
        The foot label of the contact points below the joint, when given checked against the tree
        (the tool derives it from the tree either way).
    range_deg : (float, float), optional
        Joint range [deg] replacing the URDF's limits (revolute and continuous joints).
    range_m : (float, float), optional
        Joint range [m] replacing the URDF's limits (prismatic joints).
    """

    group: str | None = Field(default=None, min_length=1)
    leg: str | None = None
    range_deg: tuple[FiniteFloat, FiniteFloat] | None = None
    range_m: tuple[FiniteFloat, FiniteFloat] | None = None

    @model_validator(mode="after")
    def _ranges(self) -> "UrdfJointUse":
        for rng in (self.range_deg, self.range_m):
            if rng is not None and not rng[0] < rng[1]:
                raise ValueError(f"range is inverted or empty: lower {rng[0]} must be < upper {rng[1]}")
        if self.range_deg is not None and self.range_m is not None:
            raise ValueError("give range_deg (revolute) or range_m (prismatic), not both")
        return self


class UrdfContact(Frozen):
    """A contact point given by a URDF frame or a collision sphere.

    Attributes
    ----------
    name : str
        Contact point name.
    frame : str, optional
        A URDF link (its frame origin) or joint (its frame origin, in the child link).
    sphere : str, optional
        A URDF link whose collision sphere touches the ground: the point is the sphere's lowest
        point with the robot at its zero configuration (the tool's ground model is a point model,
        so the point stays the same material point of the link as it turns).
    index : int
        Which collision sphere of the ``sphere`` link (in file order).
    offset_m : tuple of 3 floats
        Added to the point, in the frame's (or sphere link's) axes [m].
    foot : str
        Foot label used to sum ground reaction forces per foot.
    """

    name: str = Field(min_length=1)
    frame: str | None = None
    sphere: str | None = None
    index: StrictInt = Field(default=0, ge=0)
    offset_m: Vec3 = (0.0, 0.0, 0.0)
    foot: str = Field(min_length=1)

    @model_validator(mode="after")
    def _one_source(self) -> "UrdfContact":
        if (self.frame is None) == (self.sphere is None):
            raise ValueError("give exactly one of frame (a URDF link or joint) or sphere (a link with a collision "
                             "sphere)")
        return self


class UrdfRobot(Frozen):
    """A robot read from a URDF file and reduced to the motion's plane.

    Attributes
    ----------
    urdf : str
        The URDF file: a path relative to the file that names it, or ``package://NAME/...``.
    package_dirs : list of str
        Folders holding ROS packages (``NAME/...``) for ``package://`` paths, relative to the file
        that names them; searched before ``ROS_PACKAGE_PATH`` and the share folders of the
        installed Python packages.
    name : str, optional
        Robot name (default: the URDF's ``<robot name>``).
    base_link : str, optional
        The link the motion's base joints move (default: the URDF's root link, or the first link
        with mass below a chain of massless links on fixed, prismatic, planar or floating joints,
        such as ``world`` -> ``base_link``).
    plane : {"xz"}
        Plane of the motion (sagittal: x forward, z up, rotations about y).
    joints : dict of str to UrdfJointUse
        URDF joints kept as degrees of freedom (revolute, continuous, prismatic).
    locked : dict of str to float
        URDF joints held at a fixed value [deg for revolute/continuous, m for prismatic].
    lock_others : bool
        Lock every movable joint that is neither in ``joints`` nor in ``locked`` at 0 (a mimic
        joint at its mimic value); each is named in the reduction statement. False: such a joint
        is an error.
    contacts : list of UrdfContact
        The ground contact points.
    passive_springs : list of PassiveSpring
        Passive monoarticular springs across kept joints.
    """

    urdf: str = Field(min_length=1)
    package_dirs: list[str] = Field(default_factory=list)
    name: str | None = None
    base_link: str | None = None
    plane: Literal["xz"] = "xz"
    joints: dict[str, UrdfJointUse] = Field(min_length=1)
    locked: dict[str, FiniteFloat] = Field(default_factory=dict)
    lock_others: StrictBool = False
    contacts: list[UrdfContact] = Field(min_length=1)
    passive_springs: list[PassiveSpring] = Field(default_factory=list)


def is_urdf_import(data: object) -> bool:
    """Whether a robot mapping (plain or YAML node) is a URDF import declaration."""
    return isinstance(data, dict) and "urdf" in data
