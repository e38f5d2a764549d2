"""Robot description -> Pinocchio model (and URDF), with the base joints of the motion.

This module is the only place that builds Pinocchio models; :mod:`biped_ocp.model.rigid_body`
turns the resulting tree into CasADi expressions. A link carrying motor-gear units whose masses
differ from the ones its mass holds gets the difference as point masses
(:mod:`biped_ocp.model.mounts`); every other link is the robot file's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from biped_ocp.model.mounts import UnitMass, added_by_link, with_point_masses
from biped_ocp.spec.robot_schema import Box, Cylinder, Inertial, Joint, Link, RobotDescription

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def link_inertia(link: Link) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass [m] and rotational inertia about it [kg m^2] of a uniform link.

    Parameters
    ----------
    link : Link
        Link with mass and shape.

    Returns
    -------
    com : ndarray (3,)
        Centre of mass in the link frame [m].
    inertia : ndarray (3, 3)
        Inertia tensor about the centre of mass, link-frame axes [kg m^2].
    """
    m = link.mass_kg
    shape = link.shape
    if isinstance(shape, Cylinder):
        r, h = shape.radius_m, shape.length_m
        axial = 0.5 * m * r**2
        transverse = m * (3.0 * r**2 + h**2) / 12.0
        a = np.asarray(shape.axis, dtype=float)
        a = a / np.linalg.norm(a)
        inertia = transverse * np.eye(3) + (axial - transverse) * np.outer(a, a)
    elif isinstance(shape, Box):
        x, y, z = shape.size_m
        inertia = m / 12.0 * np.diag([y**2 + z**2, x**2 + z**2, x**2 + y**2])
    elif isinstance(shape, Inertial):
        ixx, ixy, ixz, iyy, iyz, izz = shape.inertia_kg_m2
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    else:  # pragma: no cover - schema guarantees the kinds
        raise TypeError(type(shape))
    return np.asarray(shape.center_m, dtype=float), inertia


def body_inertia(link: Link, masses: tuple[UnitMass, ...] = ()) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass [m] and inertia about it [kg m^2] of a link with its units' net masses.

    Parameters
    ----------
    link : Link
        Link with mass and shape.
    masses : tuple of UnitMass
        The robot's unit masses; those on ``link`` with a non-zero net mass are added as point masses.

    Returns
    -------
    mass, com, inertia
        As :func:`link_inertia`, with the mass; the link's own values, unchanged, when no unit on it
        adds or removes mass.

    Raises
    ------
    biped_ocp.errors.SpecError
        The net masses leave the link lighter than 1 g, or with an inertia no body has.
    """
    com, inertia = link_inertia(link)
    points = [(m.net, np.asarray(m.position, dtype=float)) for m in masses if m.link == link.name and m.net != 0.0]
    if not points:
        return link.mass_kg, com, inertia
    return with_point_masses(link.name, link.mass_kg, com, inertia, points)


def joint_rotation(joint: Joint) -> np.ndarray:
    """Rotation (3, 3) of a joint frame in its parent link frame (identity when the description has none)."""
    return np.eye(3) if joint.origin_rotation is None else np.asarray(joint.origin_rotation, dtype=float)


def _joint_model(kind: str, axis: np.ndarray) -> pin.JointModel:
    a = axis / np.linalg.norm(axis)
    for name, unit in _AXES.items():
        if np.allclose(a, unit, atol=1e-12):
            return (pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)["xyz".index(name)]() if kind == "revolute" \
                else (pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ)["xyz".index(name)]()
    return pin.JointModelRevoluteUnaligned(a) if kind == "revolute" else pin.JointModelPrismaticUnaligned(a)


@dataclass(frozen=True)
class RobotModel:
    """A Pinocchio model of the robot with named base, joint and contact layouts.

    Attributes
    ----------
    description : RobotDescription
        The validated description it was built from.
    model : pinocchio.Model
        The kinematic tree; configuration = velocity coordinates (no free flyer).
    base_axes : tuple of str
        Translational base coordinates (``("z",)`` or ``("x", "z")``), the first ``nq`` entries.
    joint_names : tuple of str
        The robot's own joints in configuration order, after the base coordinates.
    contact_frames : tuple of str
        Operational frames of the contact points.
    contact_feet : tuple of str
        Foot label of each contact frame.
    unit_masses : tuple of UnitMass
        The mounted units' masses the links carry (empty: the robot file's link masses).
    """

    description: RobotDescription
    model: pin.Model
    base_axes: tuple[str, ...]
    joint_names: tuple[str, ...]
    contact_frames: tuple[str, ...]
    contact_feet: tuple[str, ...]
    unit_masses: tuple[UnitMass, ...] = field(default=())

    @property
    def added_mass(self) -> dict[str, float]:
        """Net unit mass added to each link carrying a mounted unit [kg]."""
        return added_by_link(self.unit_masses)

    def link_mass(self, name: str) -> float:
        """Mass of a link with its units' net masses [kg]."""
        link = next(lk for lk in self.description.links if lk.name == name)
        return link.mass_kg + self.added_mass.get(name, 0.0)

    @property
    def nq(self) -> int:
        """Number of generalized coordinates (base + joints)."""
        return self.model.nq

    @property
    def n_base(self) -> int:
        """Number of base coordinates."""
        return len(self.base_axes)

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(self.model.inertias[i].mass for i in range(self.model.njoints)))

    def q_index(self, joint: str) -> int:
        """Configuration index of a robot joint or base axis (``"base_z"``)."""
        names = tuple(f"base_{a}" for a in self.base_axes) + self.joint_names
        try:
            return names.index(joint)
        except ValueError:
            raise KeyError(f"{joint!r} is not a coordinate; coordinates are {names}") from None

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Names of all coordinates in configuration order."""
        return tuple(f"base_{a}" for a in self.base_axes) + self.joint_names

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower position limits [m or rad] (-inf for base coordinates)."""
        return np.asarray(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper position limits [m or rad] (+inf for base coordinates)."""
        return np.asarray(self.model.upperPositionLimit, dtype=float)


def build_robot_model(description: RobotDescription, base_axes: tuple[str, ...] = (),
                      unit_masses: tuple[UnitMass, ...] = ()) -> RobotModel:
    """Build the Pinocchio model of a robot moved by translational base joints.

    Parameters
    ----------
    description : RobotDescription
        Links, joints and contacts.
    base_axes : tuple of {"x", "y", "z"}
        World-frame prismatic joints, in order, that carry the base link (empty: fixed base).
        Rotations of the base are held (e.g. the trunk pitch on a boom).
    unit_masses : tuple of UnitMass
        The mounted units' masses (:func:`biped_ocp.model.mounts.unit_masses`): each link gets its
        units' net masses as point masses (:func:`body_inertia`). Empty: the file's link masses.

    Returns
    -------
    RobotModel

    Raises
    ------
    biped_ocp.errors.SpecError
        A link that the units' net masses leave lighter than 1 g or with an inertia no body has.
    """
    model = pin.Model()
    model.name = description.name
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
    links = {link.name: link for link in description.links}
    link_joint: dict[str, int] = {}
    parent = 0
    big = 1e3
    for axis in base_axes:
        jm = _joint_model("prismatic", np.asarray(_AXES[axis]))
        parent = model.addJoint(parent, jm, pin.SE3.Identity(), f"base_{axis}", np.array([big]), np.array([big]),
                                np.array([-big]), np.array([big]))
    link_joint[description.base_link] = parent

    def add_inertia(joint_id: int, link: Link) -> None:
        mass, com, inertia = body_inertia(link, unit_masses)
        model.appendBodyToJoint(joint_id, pin.Inertia(mass, com, inertia), pin.SE3.Identity())

    add_inertia(parent, links[description.base_link])
    model.addFrame(pin.Frame(description.base_link, parent, 0, pin.SE3.Identity(), pin.FrameType.BODY))

    # depth-first order, as the URDF parser does: Pinocchio's CRBA needs every subtree to occupy
    # consecutive velocity indices
    joint_names: list[str] = []

    def add_children(link_name: str) -> None:
        for joint in description.joints:
            if joint.parent != link_name:
                continue
            axis = np.asarray(joint.axis, dtype=float)
            jm = _joint_model(joint.type, axis)
            if joint.type == "revolute":
                lo, hi = (math.radians(v) for v in (joint.range_deg or (-360.0, 360.0)))
            else:
                lo, hi = joint.range_m or (-big, big)
            placement = pin.SE3(joint_rotation(joint), np.asarray(joint.origin_m, dtype=float))
            jid = model.addJoint(link_joint[joint.parent], jm, placement, joint.name, np.array([big]),
                                 np.array([big]), np.array([lo]), np.array([hi]))
            link_joint[joint.child] = jid
            add_inertia(jid, links[joint.child])
            model.addFrame(pin.Frame(joint.child, jid, 0, pin.SE3.Identity(), pin.FrameType.BODY))
            joint_names.append(joint.name)
            add_children(joint.child)

    add_children(description.base_link)
    frames, feet = [], []
    for c in description.contacts:
        jid = link_joint[c.link]
        model.addFrame(pin.Frame(c.name, jid, 0, pin.SE3(np.eye(3), np.asarray(c.position_m, dtype=float)),
                                 pin.FrameType.OP_FRAME))
        frames.append(c.name)
        feet.append(c.foot)
    # configuration order follows pinocchio's joint order
    ordered = [model.names[i] for i in range(1, model.njoints) if not model.names[i].startswith("base_")]
    return RobotModel(description=description, model=model, base_axes=tuple(base_axes),
                      joint_names=tuple(ordered), contact_frames=tuple(frames), contact_feet=tuple(feet),
                      unit_masses=tuple(unit_masses))


def _xyz(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def _rpy(rotation: np.ndarray) -> str:
    return _xyz(pin.rpy.matrixToRpy(rotation))


def contact_frame_names(robot: RobotModel) -> dict[str, tuple[str, str]]:
    """Contact point -> (URDF link, URDF fixed joint) names that :func:`to_urdf` writes for it.

    The link is named after the point; a point whose name a link or joint of the robot already
    has gets the suffix ``_contact``.
    """
    d = robot.description
    taken = {link.name for link in d.links} | {j.name for j in d.joints} | {"world", "base_fixed"} \
        | {f"base_{a}" for a in robot.base_axes} | {f"base_{a}_link" for a in robot.base_axes}
    out = {}
    for c in d.contacts:
        link = c.name if c.name not in taken else f"{c.name}_contact"
        out[c.name] = (link, f"{link}_fixed")
    return out


def to_urdf(robot: RobotModel) -> str:
    """URDF text of the model (base joints as prismatic joints between massless links).

    Each contact point is a massless link on a fixed joint (named by :func:`contact_frame_names`),
    so that it is a frame of the model that :func:`pinocchio.buildModelFromUrdf` builds. Loading
    the text gives the same mass matrix, RNEA and contact positions.
    """
    d = robot.description
    out = ['<?xml version="1.0"?>', f"<robot name={quoteattr(d.name)}>"]
    if robot.base_axes:
        out.append('  <link name="world"/>')
    parent = "world"
    for axis in robot.base_axes:
        name = f"base_{axis}_link"
        out.append(f'  <link name="{name}"/>')
        out.append(f'  <joint name="base_{axis}" type="prismatic"><parent link="{parent}"/><child link="{name}"/>'
                   f'<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="{_xyz(_AXES[axis])}"/>'
                   '<limit lower="-1000" upper="1000" effort="1000" velocity="1000"/></joint>')
        parent = name
    for link in d.links:
        mass, com, inertia = body_inertia(link, robot.unit_masses)
        out.append(f'  <link name={quoteattr(link.name)}><inertial><origin xyz="{_xyz(com)}" rpy="0 0 0"/>'
                   f'<mass value="{mass:.17g}"/><inertia ixx="{inertia[0, 0]:.17g}" ixy="{inertia[0, 1]:.17g}" '
                   f'ixz="{inertia[0, 2]:.17g}" iyy="{inertia[1, 1]:.17g}" iyz="{inertia[1, 2]:.17g}" '
                   f'izz="{inertia[2, 2]:.17g}"/></inertial></link>')
    if robot.base_axes:
        out.append(f'  <joint name="base_fixed" type="fixed"><parent link="{parent}"/>'
                   f'<child link={quoteattr(d.base_link)}/>'
                   '<origin xyz="0 0 0" rpy="0 0 0"/></joint>')
    for joint in d.joints:
        if joint.type == "revolute":
            lo, hi = (math.radians(v) for v in (joint.range_deg or (-360.0, 360.0)))
        else:
            lo, hi = joint.range_m or (-1000.0, 1000.0)
        axis = np.asarray(joint.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        out.append(f'  <joint name={quoteattr(joint.name)} type="{joint.type}"><parent link={quoteattr(joint.parent)}/>'
                   f'<child link={quoteattr(joint.child)}/><origin xyz="{_xyz(joint.origin_m)}" '
                   f'rpy="{_rpy(joint_rotation(joint))}"/>'
                   f'<axis xyz="{_xyz(axis)}"/><limit lower="{lo:.17g}" upper="{hi:.17g}" effort="1000" '
                   f'velocity="1000"/></joint>')
    frames = contact_frame_names(robot)
    for c in d.contacts:
        link, joint_name = frames[c.name]
        out.append(f'  <link name={quoteattr(link)}/>')
        out.append(f'  <joint name={quoteattr(joint_name)} type="fixed"><parent link={quoteattr(c.link)}/>'
                   f'<child link={quoteattr(link)}/><origin xyz="{_xyz(c.position_m)}" rpy="0 0 0"/></joint>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


def write_urdf(robot: RobotModel, path: str | Path) -> Path:
    """Write :func:`to_urdf` to ``path`` and return it."""
    path = Path(path)
    path.write_text(to_urdf(robot), encoding="utf-8")
    return path
