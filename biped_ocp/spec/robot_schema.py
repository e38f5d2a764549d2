"""Schema of a robot description: links, joints, limits, masses, inertias, contact points.

Lengths in metres, masses in kilograms, angles in degrees at this boundary (``*_deg`` keys);
:mod:`biped_ocp.model.robot` converts to SI radians when it builds the Pinocchio model.
"""

from __future__ import annotations

import difflib
import math
from typing import Annotated, Literal

from pydantic import AllowInfNan, Field, FiniteFloat, Strict, field_validator, model_validator

from biped_ocp.spec.base import Frozen, Loc, Vec3, raise_problems

JointType = Literal["revolute", "prismatic"]

#: Plausible mass of one link [kg]. Lower bound 1 g: a lighter link adds nothing to a legged robot's
#: dynamics but makes its mass matrix ill-conditioned next to the reflected rotor inertias
#: (~1e-2 kg m^2 at the joint). Upper bound 500 kg: above the trunk of any legged robot this tool
#: sizes maxon units for (BioBiped1's trunk is 4.7 kg, full-size humanoids weigh 50-150 kg in all);
#: a 1e6 kg trunk passed validation and broke the report's figures.
LINK_MASS_RANGE_KG: tuple[float, float] = (1.0e-3, 500.0)
#: Largest size or offset in a robot file [m]: 5 m is several times the longest leg of any legged
#: robot this tool sizes units for (a 100 kg humanoid's leg is about 1 m); a larger number is a
#: millimetre value written in metres.
MAX_LENGTH_M = 5.0
#: Joint limits [deg]: within two turns either way (URDF files write "no stop" as a few radians more
#: than a turn, e.g. +-10 rad = +-573 deg; beyond that a number is a unit mistake).
MAX_JOINT_ANGLE_DEG = 720.0

_Size = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_LENGTH_M)]
_Coordinate = Annotated[float, Strict(), AllowInfNan(False), Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M)]
_Position = tuple[_Coordinate, _Coordinate, _Coordinate]
_Angle = Annotated[float, Strict(), AllowInfNan(False), Field(ge=-MAX_JOINT_ANGLE_DEG, le=MAX_JOINT_ANGLE_DEG)]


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
    radius_m: _Size
    length_m: _Size
    axis: Vec3 = (0.0, 0.0, 1.0)
    center_m: _Position = (0.0, 0.0, 0.0)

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
    size_m: tuple[_Size, _Size, _Size]
    center_m: _Position = (0.0, 0.0, 0.0)


class Inertial(Frozen):
    """Explicit inertial parameters of a link, as a URDF ``<inertial>`` element gives them.

    Attributes
    ----------
    center_m : tuple of 3 floats
        Centre of mass in the link frame [m].
    inertia_kg_m2 : tuple of 6 floats
        ``(ixx, ixy, ixz, iyy, iyz, izz)`` about the centre of mass, link-frame axes [kg m^2]; the
        tensor must be positive semi-definite.
    """

    kind: Literal["inertial"] = "inertial"
    center_m: Vec3 = (0.0, 0.0, 0.0)
    inertia_kg_m2: tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]

    @field_validator("inertia_kg_m2")
    @classmethod
    def _positive_semidefinite(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        ixx, ixy, ixz, iyy, iyz, izz = v
        rows = ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
        minors = (ixx, ixx * iyy - ixy * ixy, _det3(rows))
        scale = max(abs(x) for x in v) or 1.0
        if ixx < -1e-12 * scale or iyy < -1e-12 * scale or izz < -1e-12 * scale or minors[1] < -1e-12 * scale**2 \
                or minors[2] < -1e-12 * scale**3:
            raise ValueError("the inertia tensor is not positive semi-definite")
        return v


def _det3(m: tuple[tuple[float, float, float], ...]) -> float:
    """Determinant of a 3x3 matrix given by rows."""
    (a, b, c), (d, e, f), (g, h, i) = m
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


class Link(Frozen):
    """A rigid body with uniform mass distribution over ``shape``.

    Attributes
    ----------
    name : str
        Unique link name.
    mass_kg : float
        Mass [kg], within :data:`LINK_MASS_RANGE_KG` (1 g to 500 kg).
    shape : Cylinder, Box or Inertial
        Geometry giving the centre of mass and the inertia tensor (or both given explicitly).
    """

    name: str = Field(min_length=1)
    mass_kg: Annotated[float, Strict(), AllowInfNan(False),
                       Field(ge=LINK_MASS_RANGE_KG[0], le=LINK_MASS_RANGE_KG[1])]
    shape: Annotated[Cylinder | Box | Inertial, Field(discriminator="kind")]


class ActuatorMount(Frozen):
    """Where the motor-gear unit of an actuated joint sits on the robot.

    Attributes
    ----------
    link : str
        The link carrying the unit (e.g. the trunk for a hip unit).
    position_m : tuple of 3 floats
        Centre of mass of the unit in that link's frame [m].
    """

    link: str = Field(min_length=1)
    position_m: _Position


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
        Position of the joint frame in the parent link frame [m].
    origin_rotation : 3 rows of 3 floats, optional
        Rotation of the joint frame in the parent link frame (rows of the matrix; None: none).
        Written by the URDF import for a joint whose frame is rotated.
    axis : tuple of 3 floats
        Joint axis in the joint frame (any direction; normalised on use).
    range_deg : (float, float), optional
        Lower and upper limit [deg] of a revolute joint.
    range_m : (float, float), optional
        Lower and upper limit [m] of a prismatic joint.
    group : str, optional
        Actuator group (e.g. ``"knee"``): joints of one group share the actuator settings of the
        problem file. Joints without a group are passive.
    actuator_mount : ActuatorMount, optional
        Where this joint's motor-gear unit sits (an actuated joint only); with it, the problem's unit
        mass replaces the :attr:`RobotDescription.included_actuator_mass_kg` the link masses hold.
    """

    name: str = Field(min_length=1)
    type: JointType
    parent: str
    child: str
    origin_m: _Position = (0.0, 0.0, 0.0)
    origin_rotation: tuple[Vec3, Vec3, Vec3] | None = None
    axis: Vec3
    range_deg: tuple[_Angle, _Angle] | None = None
    range_m: tuple[_Coordinate, _Coordinate] | None = None
    group: str | None = None
    actuator_mount: ActuatorMount | None = None

    _axis_nonzero = field_validator("axis")(_nonzero_axis)

    @field_validator("origin_rotation")
    @classmethod
    def _orthonormal(cls, rows: tuple | None) -> tuple | None:
        if rows is None:
            return rows
        for i in range(3):
            for j in range(3):
                dot = sum(rows[i][k] * rows[j][k] for k in range(3))
                if abs(dot - (1.0 if i == j else 0.0)) > 1e-9:
                    raise ValueError("origin_rotation is not a rotation matrix (rows must be orthonormal)")
        if _det3(rows) < 0:
            raise ValueError("origin_rotation is a reflection (determinant -1), not a rotation")
        return rows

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
    position_m: _Position
    foot: str


#: Mass of one motor-gear unit [kg]: from 0 up to the heaviest link accepted (a unit lies within its link).
_UnitMass = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0.0, le=LINK_MASS_RANGE_KG[1])]

#: Stiffest passive spring accepted [N m/rad]: as the SEA bound of the problem schema, 1000x the paper's
#: springs (a stiffer spring makes the integration stall like a 1e12 gain).
MAX_PASSIVE_STIFFNESS_NM_PER_RAD = 3.0e5


class PassiveSpring(Frozen):
    """A passive monoarticular spring across one joint (e.g. the flexor springs of BioBiped1's u-SEA joints).

    The joint torque is ``-K (q - q_rest)`` (``acts: both``), or only where the spring is stretched:
    ``acts: above_rest`` gives ``-K max(0, q - q_rest)`` (a spring pulling the joint back below its rest
    angle, e.g. a knee flexor stretched by extension), ``acts: below_rest`` gives ``K max(0, q_rest - q)``.

    Attributes
    ----------
    name : str
        Spring name.
    joint : str
        The joint it spans (a revolute joint of the robot).
    stiffness_nm_per_rad : float
        K [N m/rad].
    rest_angle_deg : float
        q_rest [deg].
    acts : {"both", "above_rest", "below_rest"}
        Where the spring produces torque.
    """

    name: str = Field(min_length=1)
    joint: str
    stiffness_nm_per_rad: Annotated[float, Strict(), AllowInfNan(False),
                                    Field(gt=0, le=MAX_PASSIVE_STIFFNESS_NM_PER_RAD)]
    rest_angle_deg: _Angle = 0.0
    acts: Literal["both", "above_rest", "below_rest"] = "both"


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
    passive_springs : list of PassiveSpring
        Passive monoarticular springs (none on the simulated BioBiped1 of the paper).
    reduction : list of str
        How a robot imported from a URDF was reduced (joints locked, links merged, joints
        converted), one statement each; empty for a robot written as YAML.
    included_actuator_mass_kg : dict of str to float
        Mass of the motor-gear unit [kg] that the link masses already hold, per joint group or per
        joint name (a joint's own entry before its group's), for every joint with an
        ``actuator_mount``; at most :data:`LINK_MASS_RANGE_KG`'s upper bound. The units on one link
        must weigh less than the link. Empty (no mounts): the link masses are the robot's whatever
        the units.
    """

    name: str
    source: str = ""
    base_link: str
    links: list[Link] = Field(min_length=1)
    joints: list[Joint] = Field(default_factory=list)
    contacts: list[ContactPoint] = Field(default_factory=list)
    passive_springs: list[PassiveSpring] = Field(default_factory=list)
    reduction: list[str] = Field(default_factory=list)
    included_actuator_mass_kg: dict[str, _UnitMass] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _tree(self) -> "RobotDescription":
        raise_problems(tree_problems(self))
        return self

    @property
    def total_mass_kg(self) -> float:
        """Sum of link masses [kg]."""
        return float(sum(link.mass_kg for link in self.links))


def _duplicates(names: list[str], what: str, key: str) -> list[tuple[Loc, str]]:
    first: dict[str, int] = {}
    out: list[tuple[Loc, str]] = []
    for i, n in enumerate(names):
        if n in first:
            out.append(((key, i, "name"), f"value {n!r}: duplicate {what} name (also {key}[{first[n]}]); "
                        f"allowed: a name no other {what} has"))
        else:
            first[n] = i
    return out


def tree_problems(robot: RobotDescription) -> list[tuple[Loc, str]]:
    """Structural problems of a robot description, each at its field path.

    Checks: unique link, joint and contact-point names; the base link exists; every joint
    connects two known links; every link but the base is the child of exactly one joint; the
    joints form a tree rooted at the base link (no loops, nothing disconnected); every contact
    point sits on a known link.

    Parameters
    ----------
    robot : RobotDescription
        The description (field values already validated one by one).

    Returns
    -------
    list of (field path, message)
        Empty when the structure is sound.
    """
    out: list[tuple[Loc, str]] = []
    names = [link.name for link in robot.links]
    known = set(names)
    out += _duplicates(names, "link", "links")
    out += _duplicates([j.name for j in robot.joints], "joint", "joints")
    out += _duplicates([c.name for c in robot.contacts], "contact point", "contacts")
    if robot.base_link not in known:
        out.append((("base_link",), f"value {robot.base_link!r} is not a link; allowed: one of {names}"))
    joint_out, parent_of, joint_of = _joint_problems(robot, names)
    out += joint_out
    if robot.base_link in known:
        out += _connection_problems(robot, names, parent_of, joint_of)
    for i, c in enumerate(robot.contacts):
        if c.link not in known:
            out.append((("contacts", i, "link"), f"value {c.link!r} is not a link; allowed: one of {names}"))
    revolute = [j.name for j in robot.joints if j.type == "revolute"]
    for i, spring in enumerate(robot.passive_springs):
        if spring.joint not in revolute:
            out.append((("passive_springs", i, "joint"), f"value {spring.joint!r} is not a revolute joint of the "
                        f"robot; allowed: one of {revolute}"))
    out += _duplicates([sp.name for sp in robot.passive_springs], "passive spring", "passive_springs")
    return out + mount_problems(robot)


def _joint_problems(robot: RobotDescription,
                    names: list[str]) -> tuple[list[tuple[Loc, str]], dict[str, str], dict[str, int]]:
    """Joints that name unknown links, make the base or an already attached link a child, or join a link to itself.

    Returns
    -------
    problems : list of (field path, message)
    parent_of : dict
        Parent link of every link attached by a sound joint.
    joint_of : dict
        Index of that joint, per child link.
    """
    out: list[tuple[Loc, str]] = []
    known = set(names)
    parent_of: dict[str, str] = {}
    joint_of: dict[str, int] = {}
    for i, j in enumerate(robot.joints):
        for end in ("parent", "child"):
            link = getattr(j, end)
            if link not in known:
                out.append((("joints", i, end), f"value {link!r} is not a link; allowed: one of {names}"))
        if j.child == robot.base_link:
            out.append((("joints", i, "child"), f"value {j.child!r}: the base link cannot be a joint's child; "
                        "allowed: any other link"))
        elif j.child in joint_of:
            out.append((("joints", i, "child"), f"value {j.child!r}: this link is already the child of joint "
                        f"{robot.joints[joint_of[j.child]].name!r} (joints[{joint_of[j.child]}]); allowed: a link "
                        "with no parent joint yet (the joints must form a tree)"))
        elif j.parent == j.child:
            out.append((("joints", i, "child"), f"value {j.child!r}: a joint cannot connect a link to itself"))
        elif j.child in known:
            parent_of[j.child] = j.parent
            joint_of[j.child] = i
    return out, parent_of, joint_of


def _reached_from(base_link: str, parent_of: dict[str, str]) -> set[str]:
    """The links whose chain of parents reaches ``base_link`` (itself included)."""
    children: dict[str, list[str]] = {}
    for child, parent in parent_of.items():
        children.setdefault(parent, []).append(child)
    reached = {base_link}
    todo = [base_link]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    return reached


def _connection_problems(robot: RobotDescription, names: list[str], parent_of: dict[str, str],
                         joint_of: dict[str, int]) -> list[tuple[Loc, str]]:
    """Links not connected to the base link: each unconnected link, and each loop of joints once."""
    out: list[tuple[Loc, str]] = []
    reached = _reached_from(robot.base_link, parent_of)
    loops_seen: set[str] = set()
    for n in names:
        if n in reached or n in loops_seen:
            continue
        if n not in parent_of:
            out.append((("links", names.index(n), "name"), f"value {n!r}: this link is not connected to the "
                        f"base link {robot.base_link!r} by any joint; allowed: a link that is the child of a "
                        "joint whose chain of parents reaches the base link"))
            continue
        path = [n]  # follow the parents; each link has at most one, so this ends at an orphan or in a loop
        while path[-1] in parent_of and parent_of[path[-1]] not in path:
            path.append(parent_of[path[-1]])
        if path[-1] not in parent_of:
            continue  # hangs below an unconnected link, which is reported itself
        loop = path[path.index(parent_of[path[-1]]):]
        if loops_seen.isdisjoint(loop):
            loops_seen.update(loop)
            out.append(_loop_problem(robot, names, loop, parent_of, joint_of))
    return out


def _loop_problem(robot: RobotDescription, names: list[str], loop: list[str], parent_of: dict[str, str],
                  joint_of: dict[str, int]) -> tuple[Loc, str]:
    """The problem of a loop of joints, at the parent of its first link in file order."""
    first = min(loop, key=names.index)
    chain = [first]
    while len(chain) <= len(loop):
        chain.append(parent_of[chain[-1]])
    return (("joints", joint_of[first], "parent"), f"value {parent_of[first]!r}: the joints form a "
            f"loop (child -> parent: {' -> '.join(chain)}) that never reaches the base link "
            f"{robot.base_link!r}; allowed: a tree rooted at the base link")


def _hint(name: str, names: list[str]) -> str:
    close = difflib.get_close_matches(name, names, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def included_mass(robot: RobotDescription, joint: Joint) -> float | None:
    """Unit mass [kg] the link masses hold for ``joint``: its own entry, else its group's, else None."""
    table = robot.included_actuator_mass_kg
    if joint.name in table:
        return table[joint.name]
    return table.get(joint.group) if joint.group is not None else None


def mount_problems(robot: RobotDescription) -> list[tuple[Loc, str]]:
    """Problems of the actuator mounts and included unit masses, each at its field path.

    Checks: a mount sits on a known link of an actuated joint (one with a ``group``), and the joint
    has an included mass; every ``included_actuator_mass_kg`` key names a joint or group with a
    mount; the included masses on one link are less than the link's mass (it holds them).

    Parameters
    ----------
    robot : RobotDescription
        The description (field values already validated one by one).

    Returns
    -------
    list of (field path, message)
        Empty when the mounts are sound (and when there are none).
    """
    out: list[tuple[Loc, str]] = []
    names = [link.name for link in robot.links]
    mounted = [(i, j) for i, j in enumerate(robot.joints) if j.actuator_mount is not None]
    held: dict[str, float] = {}
    for i, j in mounted:
        link = j.actuator_mount.link
        if link not in names:
            out.append((("joints", i, "actuator_mount", "link"), f"value {link!r} is not a link"
                        f"{_hint(link, names)}; allowed: one of {names}"))
        if j.group is None:
            out.append((("joints", i, "actuator_mount"), f"joint {j.name!r} has no group, so no unit to mount; "
                        "allowed: a mount on an actuated joint (one with a group)"))
        m = included_mass(robot, j)
        if m is None and j.group is not None:
            out.append((("joints", i, "actuator_mount"), f"joint {j.name!r} has a mount but no "
                        f"included_actuator_mass_kg entry; allowed: an entry for {j.name!r} or its group "
                        f"{j.group!r} (the unit mass its link mass holds [kg], 0 if none)"))
        held[link] = held.get(link, 0.0) + (m or 0.0)
    keys = sorted({j.name for _, j in mounted} | {j.group for _, j in mounted if j.group is not None})
    for key in robot.included_actuator_mass_kg:
        if key not in keys:
            out.append((("included_actuator_mass_kg", key), f"key {key!r} is not a joint or group with an "
                        f"actuator_mount{_hint(key, keys)}; allowed: one of {keys}"))
    for k, link in enumerate(robot.links):
        if held.get(link.name, 0.0) >= link.mass_kg:
            out.append((("links", k, "mass_kg"), f"value {link.mass_kg:g} kg: the units mounted on {link.name!r} "
                        f"hold {held[link.name]:g} kg of it (included_actuator_mass_kg); allowed: a link mass "
                        "above the included unit masses"))
    return out
