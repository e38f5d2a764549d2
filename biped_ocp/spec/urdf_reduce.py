"""A URDF plus its import declaration -> the robot description of the motion's plane.

The reduction is the one of Pinocchio's ``buildReducedModel``: every locked joint becomes a fixed
placement at its locked value, and the links held together by fixed and locked joints merge into
one body (mass, centre of mass and inertia summed exactly). The joints above the base link
(floating, planar, prismatic or fixed, as a URDF writes a mobile base) give way to the motion's base
joints. A kept joint must turn about the plane's normal (or slide in the plane) at the locked pose,
else the reduction is ill-posed and refused. :mod:`biped_ocp.model.urdf_import` checks the result
against Pinocchio's own parser and reduction.

Pure Python (3x3 matrices as tuples of rows): the spec layer imports no numerics library.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from biped_ocp.spec.base import Loc
from biped_ocp.spec.messages import _did_you_mean
from biped_ocp.spec.robot_schema import LINK_MASS_RANGE_KG, ContactPoint, Inertial, Joint, Link, RobotDescription
from biped_ocp.spec.urdf_schema import UrdfRobot
from biped_ocp.spec.urdf_xml import UrdfDocument, UrdfJoint, UrdfLink, root_link

Mat = tuple[tuple[float, float, float], ...]
Vec = tuple[float, float, float]
Problems = list[tuple[Loc, str]]

_EYE: Mat = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
#: Largest out-of-plane component of a kept joint's unit axis (world frame, locked pose).
PLANAR_TOLERANCE = 1e-9
#: The motion plane's normal (xz plane: y).
_NORMAL = {"xz": 1}
_MOVABLE = ("revolute", "continuous", "prismatic")

# ------------------------------------------------------------------ 3x3 algebra


def _mm(a: Mat, b: Mat) -> Mat:
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def _mv(a: Mat, v: Vec) -> Vec:
    return tuple(sum(a[i][k] * v[k] for k in range(3)) for i in range(3))


def _t(a: Mat) -> Mat:
    return tuple(tuple(a[j][i] for j in range(3)) for i in range(3))


def _add(a: Vec, b: Vec) -> Vec:
    return tuple(x + y for x, y in zip(a, b))


def rpy_matrix(rpy: Vec) -> Mat:
    """URDF roll-pitch-yaw [rad] -> rotation ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def axis_angle_matrix(axis: Vec, angle: float) -> Mat:
    """Rotation by ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    k = 1.0 - c
    return ((c + x * x * k, x * y * k - z * s, x * z * k + y * s),
            (y * x * k + z * s, c + y * y * k, y * z * k - x * s),
            (z * x * k - y * s, z * y * k + x * s, c + z * z * k))


@dataclass(frozen=True)
class _Pose:
    """Rotation and translation of a frame in another: ``p_outer = rot p_inner + trans``."""

    rot: Mat = _EYE
    trans: Vec = (0.0, 0.0, 0.0)

    def then(self, inner: "_Pose") -> "_Pose":
        return _Pose(_mm(self.rot, inner.rot), _add(_mv(self.rot, inner.trans), self.trans))

    def apply(self, v: Vec) -> Vec:
        return _add(_mv(self.rot, v), self.trans)


def _joint_pose(j: UrdfJoint, value: float = 0.0) -> _Pose:
    """Pose of the child link in the parent link with the joint at ``value`` [rad or m]."""
    origin = _Pose(rpy_matrix(j.rpy), j.xyz)
    if value == 0.0 or j.type == "fixed":
        return origin
    if j.type == "prismatic":
        return origin.then(_Pose(_EYE, tuple(a * value for a in j.axis)))
    return origin.then(_Pose(axis_angle_matrix(j.axis, value), (0.0, 0.0, 0.0)))


# ------------------------------------------------------------------ path of the URDF file


def _share_dirs() -> list[Path]:
    """Share folders of installed Python packages (ROS packages shipped in wheels, e.g. cmeel's prefix)."""
    out = []
    for entry in sys.path:
        for sub in ("cmeel.prefix/share", "share"):
            d = Path(entry) / sub
            if d.is_dir():
                out.append(d)
    out.append(Path(sys.prefix) / "share")
    return out


def expand_user(text: str) -> Path:
    """``~`` and ``~user`` expanded where they can be (an unknown user's ``~name`` stays as written)."""
    try:
        return Path(text).expanduser()
    except RuntimeError:
        return Path(text)


def package_search_dirs(decl: UrdfRobot, base_dir: Path) -> list[Path]:
    """Folders searched for ``package://NAME/...``, in order."""
    dirs = [base_dir / expand_user(d) for d in decl.package_dirs]
    dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return dirs + _share_dirs()


def resolve_urdf_path(decl: UrdfRobot, base_dir: Path) -> tuple[Path | None, str]:
    """The URDF file a declaration names, or None and why not.

    ``package://NAME/rest`` is ``DIR/NAME/rest`` (or ``DIR/rest`` for a ``DIR`` named ``NAME``) for
    the first of :func:`package_search_dirs` where that file exists; a plain path is relative to
    ``base_dir``; ``file://`` is stripped.
    """
    text = decl.urdf
    if text.startswith("package://"):
        name, _, rest = text[len("package://"):].partition("/")
        dirs = package_search_dirs(decl, base_dir)
        for d in dirs:
            for cand in (d / name / rest, d / rest if d.name == name else None):
                if cand is not None and cand.is_file():
                    return cand, ""
        shown = ", ".join(str(d) for d in dirs[:6]) + (" ..." if len(dirs) > 6 else "")
        return None, (f"value {text!r}: package {name!r} with {rest!r} was not found in any of the package folders "
                      f"({shown}); allowed: a package:// path found below robot.package_dirs, ROS_PACKAGE_PATH or "
                      "an installed package's share folder, or a path relative to the file")
    path = expand_user(text[len("file://"):] if text.startswith("file://") else text)
    path = path if path.is_absolute() else base_dir / path
    if not path.is_file():
        what = "is a directory" if path.is_dir() else "not found"
        return None, f"value {text!r}: URDF file {what} at {path}; allowed: a URDF file (relative to the file)"
    return path, ""


# ------------------------------------------------------------------ the reduction


@dataclass
class _Reduction:
    """Working state: each link's body and pose in it, the kept joints, statements and problems."""

    doc: UrdfDocument
    decl: UrdfRobot
    body_of: dict[str, str]
    pose_in_body: dict[str, _Pose]
    world: dict[str, _Pose]
    joints: list[Joint]
    statements: list[str]
    problems: Problems


def _at(doc: UrdfDocument, line: int) -> str:
    return f"(URDF {doc.where(line)})"


def _check_names(doc: UrdfDocument, decl: UrdfRobot) -> Problems:
    """Every joint named in ``joints`` and ``locked`` exists, is movable and is named once."""
    out: Problems = []
    names = [j.name for j in doc.joints]
    by_name = {j.name: j for j in doc.joints}
    for key in ("joints", "locked"):
        for name in getattr(decl, key):
            j = by_name.get(name)
            if j is None:
                out.append(((key, name), f"value {name!r} is not a joint of {doc.path}{_did_you_mean(name, names)}; "
                            f"allowed: a revolute, continuous or prismatic joint of the URDF"))
            elif j.type not in _MOVABLE:
                out.append(((key, name), f"joint {name!r} is a {j.type} joint {_at(doc, j.line)}; allowed: a "
                            "revolute, continuous or prismatic joint (a fixed joint is merged by itself; floating "
                            "and planar joints are refused inside the tree)"))
            elif j.mimic is not None:
                out.append(((key, name), f"joint {name!r} mimics {j.mimic.joint!r} {_at(doc, j.mimic.line)}: the tool "
                            "does not model coupled joints; allowed: lock the joint it mimics (the mimic joint then "
                            "follows it) and leave this one out"))
    for name in decl.joints:
        if name in decl.locked:
            out.append((("locked", name), f"joint {name!r} is also in robot.joints; allowed: a joint either kept or "
                        "locked"))
    return out


def base_link_of(doc: UrdfDocument, decl: UrdfRobot) -> str:
    """The declaration's base link, or the default of :func:`_default_base`."""
    return decl.base_link or _default_base(doc)


def _default_base(doc: UrdfDocument) -> str:
    """The root, or the first massive link below a chain of massless links on single base-type joints."""
    link = root_link(doc)
    while doc.link(link).mass == 0.0:
        below = [j for j in doc.joints if j.parent == link]
        if len(below) != 1 or below[0].type not in ("fixed", "prismatic", "planar", "floating"):
            break
        link = below[0].child
    return link


def _base_chain(doc: UrdfDocument, base: str) -> list[UrdfJoint]:
    """Joints from the URDF root down to ``base`` (root first)."""
    parent = {j.child: j for j in doc.joints}
    chain = []
    link = base
    while link in parent:
        chain.append(parent[link])
        link = parent[link].parent
    return chain[::-1]


def _check_base(doc: UrdfDocument, decl: UrdfRobot, base: str, statements: list[str]) -> Problems:
    """The joints above the base link can be replaced by the motion's base joints."""
    out: Problems = []
    chain = _base_chain(doc, base)
    above = {j.parent for j in chain}
    pose = _Pose()
    for j in chain:
        if j.type not in ("fixed", "prismatic", "planar", "floating"):
            out.append((("base_link",), f"value {base!r}: joint {j.name!r} above it is {j.type} {_at(doc, j.line)}; "
                        "allowed: a base link below only fixed, prismatic, planar or floating joints (they give way "
                        "to the motion's base joints), e.g. the URDF's root link"))
        if j.name in decl.joints or j.name in decl.locked:
            out.append((("joints" if j.name in decl.joints else "locked", j.name), f"joint {j.name!r} lies above the "
                        f"base link {base!r}; allowed: joints below it (the motion's base joints replace those above)"))
        pose = pose.then(_joint_pose(j))
    for name in sorted(above):
        lk = doc.link(name)
        if lk.mass > 0.0:
            out.append((("base_link",), f"value {base!r}: link {name!r} above it has mass {lk.mass:g} kg "
                        f"{_at(doc, lk.line)}; allowed: a base link with only massless links above it"))
    for j in doc.joints:
        if j.parent in above and j not in chain:
            out.append((("base_link",), f"value {base!r}: joint {j.name!r} hangs link {j.child!r} from link "
                        f"{j.parent!r} above the base link {_at(doc, j.line)}; allowed: a base link that carries the "
                        "whole robot"))
    if any(abs(pose.rot[i][k] - _EYE[i][k]) > 1e-12 for i in range(3) for k in range(3)):
        out.append((("base_link",), f"value {base!r}: the joints above it rotate it relative to the URDF's root "
                    f"{_at(doc, chain[0].line)}; allowed: a base link whose frame is parallel to the world frame"))
    if chain:
        statements.append(f"base: the motion's base joints move link {base!r}; the URDF's joints above it "
                          f"({', '.join(f'{j.name} ({j.type})' for j in chain)}) are replaced by them")
    return out


def lock_values(doc: UrdfDocument, decl: UrdfRobot, base: str, below: set[str]
                 ) -> tuple[dict[str, float], list[str], Problems]:
    """Value [rad or m] of every locked joint below the base, the statements, and the problems.

    ``below`` is the set of links below the base link (:func:`links_below`).
    """
    out: Problems = []
    values: dict[str, float] = {}
    stated = []
    undeclared = []
    by_name = {j.name: j for j in doc.joints}
    for j in doc.joints:
        if j.child not in below or j.child == base or j.type == "fixed" or j.name in decl.joints:
            continue
        if j.type in ("floating", "planar"):
            out.append((("urdf",), f"joint {j.name!r} is {j.type} {_at(doc, j.line)} inside the tree below the base "
                        f"link {base!r}; allowed: floating and planar joints only above the base link (the motion's "
                        "base joints replace them)"))
            continue
        if j.mimic is not None:
            continue
        if j.name in decl.locked:
            v = decl.locked[j.name]
            values[j.name] = math.radians(v) if j.type != "prismatic" else v
            unit = "m" if j.type == "prismatic" else "deg"
            if j.lower is not None and j.type != "continuous" and not j.lower - 1e-12 <= values[j.name] <= j.upper + 1e-12:
                lo, hi = (j.lower, j.upper) if j.type == "prismatic" else (math.degrees(j.lower), math.degrees(j.upper))
                out.append((("locked", j.name), f"value {v:g} {unit} is outside the URDF limits of {j.name!r} "
                            f"{_at(doc, j.line)}; allowed: {lo:.6g} .. {hi:.6g} {unit}"))
            stated.append(f"{j.name} at {v:g} {unit}")
        elif decl.lock_others:
            values[j.name] = 0.0
            stated.append(f"{j.name} at 0 (lock_others)")
        else:
            undeclared.append(j)
    if undeclared:
        listed = ", ".join(f"{j.name!r} ({j.type}, line {j.line})" for j in undeclared)
        out.append((("joints",), f"the URDF {doc.path} has movable joints neither kept nor locked: {listed}; allowed: "
                    "each in robot.joints (kept) or robot.locked (held at an angle), or lock_others: true"))
    for j in doc.joints:
        if j.child not in below or j.child == base or j.mimic is None or j.name in decl.joints \
                or j.name in decl.locked:
            continue
        master = by_name.get(j.mimic.joint)
        if master is None or master.name in decl.joints or master.name not in values:
            why = "is kept as a degree of freedom" if master is not None and master.name in decl.joints else \
                "is not locked" if master is not None else "is not a joint of the URDF"
            out.append((("urdf",), f"joint {j.name!r} mimics {j.mimic.joint!r}, which {why} {_at(doc, j.mimic.line)}; "
                        "the tool does not model coupled joints; allowed: lock the joint it mimics"))
            continue
        values[j.name] = j.mimic.multiplier * values[master.name] + j.mimic.offset
        stated.append(f"{j.name} at {j.mimic.multiplier:g} x {master.name} + {j.mimic.offset:g} (mimic)")
    return values, stated, out


def links_below(doc: UrdfDocument, base: str) -> set[str]:
    children: dict[str, list[str]] = {}
    for j in doc.joints:
        children.setdefault(j.parent, []).append(j.child)
    out, todo = {base}, [base]
    while todo:
        for c in children.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def _kept_joint(red: _Reduction, j: UrdfJoint, parent_pose: _Pose) -> Joint:
    """The description's joint for kept URDF joint ``j``, whose parent link sits at ``parent_pose`` in its body."""
    use = red.decl.joints[j.name]
    placement = parent_pose.then(_Pose(rpy_matrix(j.rpy), j.xyz))
    rot = None if placement.rot == _EYE else placement.rot
    kind = "prismatic" if j.type == "prismatic" else "revolute"
    range_deg = range_m = None
    if kind == "revolute":
        if use.range_deg is not None:
            range_deg = use.range_deg
        elif j.type == "revolute" and j.lower is not None and j.lower < j.upper:
            range_deg = (math.degrees(j.lower), math.degrees(j.upper))
        if j.type == "continuous":
            red.statements.append(f"continuous joint {j.name} is a revolute joint without limits (exact)")
    else:
        range_m = use.range_m if use.range_m is not None else \
            ((j.lower, j.upper) if j.lower is not None and j.lower < j.upper else None)
    if (kind == "revolute" and use.range_m is not None) or (kind == "prismatic" and use.range_deg is not None):
        red.problems.append((("joints", j.name), f"joint {j.name!r} is {j.type} {_at(red.doc, j.line)}; allowed: "
                             f"{'range_m' if kind == 'prismatic' else 'range_deg'} for it"))
    return Joint(name=j.name, type=kind, parent=red.body_of[j.parent], child=j.child, origin_m=placement.trans,
                 origin_rotation=rot, axis=j.axis, range_deg=range_deg, range_m=range_m, group=use.group)


def _walk(red: _Reduction, base: str, locked: dict[str, float]) -> None:
    """Assign every link below the base to a body, depth first in file order (Pinocchio's order)."""
    children: dict[str, list[UrdfJoint]] = {}
    for j in red.doc.joints:
        children.setdefault(j.parent, []).append(j)
    red.body_of[base] = base
    red.pose_in_body[base] = _Pose()
    red.world[base] = _Pose()

    def visit(link: str) -> None:
        for j in children.get(link, []):
            red.world[j.child] = red.world[link].then(_joint_pose(j, locked.get(j.name, 0.0)))
            if j.name in red.decl.joints:
                red.joints.append(_kept_joint(red, j, red.pose_in_body[link]))
                red.body_of[j.child] = j.child
                red.pose_in_body[j.child] = _Pose()
            else:
                red.body_of[j.child] = red.body_of[link]
                red.pose_in_body[j.child] = red.pose_in_body[link].then(_joint_pose(j, locked.get(j.name, 0.0)))
            visit(j.child)

    visit(base)


def _body_inertia(links: list[tuple[UrdfLink, _Pose]]) -> tuple[float, Vec, Mat]:
    """Mass [kg], centre of mass [m] and inertia about it [kg m^2] of links rigidly joined (body frame)."""
    mass = sum(lk.mass for lk, _ in links)
    if mass <= 0.0:
        return 0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3
    coms = [pose.apply(lk.com_xyz) for lk, pose in links]
    com = tuple(sum(lk.mass * c[i] for (lk, _), c in zip(links, coms)) / mass for i in range(3))
    total = [[0.0] * 3 for _ in range(3)]
    for (lk, pose), c in zip(links, coms):
        ixx, ixy, ixz, iyy, iyz, izz = lk.inertia
        own = ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))
        rot = _mm(pose.rot, rpy_matrix(lk.com_rpy))
        rotated = _mm(_mm(rot, own), _t(rot))
        d = tuple(c[i] - com[i] for i in range(3))
        dd = sum(x * x for x in d)
        for a in range(3):
            for b in range(3):
                total[a][b] += rotated[a][b] + lk.mass * ((dd if a == b else 0.0) - d[a] * d[b])
    return mass, com, tuple(tuple(r) for r in total)


def _bodies(red: _Reduction) -> list[Link]:
    """One description link per body, in the order bodies first appear."""
    members: dict[str, list[tuple[UrdfLink, _Pose]]] = {}
    for name, body in red.body_of.items():
        members.setdefault(body, []).append((red.doc.link(name), red.pose_in_body[name]))
    out = []
    lo = LINK_MASS_RANGE_KG[0]
    for body, links in members.items():
        mass, com, i = _body_inertia(links)
        names = [lk.name for lk, _ in links]
        if len(names) > 1:
            red.statements.append(f"body {body}: links {', '.join(names)} merged (fixed and locked joints)")
        where = _at(red.doc, red.doc.link(body).line)
        if mass < lo:
            red.problems.append((("joints",), f"body {body!r} (links {names}) has mass {mass:g} kg {where}; allowed: "
                                 f"at least {lo:g} kg per moving body (lock the joint that carries it, or keep a "
                                 "joint below a link with mass)"))
            continue
        try:
            out.append(Link(name=body, mass_kg=mass, shape=Inertial(center_m=com, inertia_kg_m2=(
                i[0][0], i[0][1], i[0][2], i[1][1], i[1][2], i[2][2]))))
        except ValidationError as exc:
            why = "; ".join(e["msg"].replace("Value error, ", "") for e in exc.errors(include_url=False))
            red.problems.append((("urdf",), f"body {body!r} (links {names}) {where}: {why}"))
    return out


def _sphere_point(red: _Reduction, k: int, link: UrdfLink, index: int) -> Vec | None:
    """Lowest point [m, link frame] of collision sphere ``index`` at the zero configuration (None: a problem)."""
    spheres = link.spheres
    where = _at(red.doc, link.line)
    if index >= len(spheres):
        allowed = f"0 .. {len(spheres) - 1}" if spheres else "a link with <collision><geometry><sphere/></geometry>"
        red.problems.append((("contacts", k, "index"), f"value {index}: link {link.name!r} has {len(spheres)} "
                             f"collision sphere(s) {where}; allowed: {allowed}"))
        return None
    s = spheres[index]
    return _add(s.center, _mv(_t(red.world[link.name].rot), (0.0, 0.0, -s.radius)))


def _contacts(red: _Reduction) -> list[ContactPoint]:
    """The declared contact points on their bodies."""
    doc, out = red.doc, []
    links = {lk.name: lk for lk in doc.links}
    joint_child = {j.name: j.child for j in doc.joints}
    for k, c in enumerate(red.decl.contacts):
        key = "frame" if c.frame is not None else "sphere"
        name = getattr(c, key)
        link = name if name in links else joint_child.get(name) if key == "frame" else None
        if link is None:
            allowed = sorted(links) + sorted(joint_child) if key == "frame" else \
                sorted(lk.name for lk in doc.links if lk.spheres)
            shown = ", ".join(allowed[:12]) + (" ..." if len(allowed) > 12 else "")
            red.problems.append((("contacts", k, key), f"value {name!r} is not a "
                                 f"{'link or joint' if key == 'frame' else 'link'} of {doc.path}"
                                 f"{_did_you_mean(name, allowed)}; allowed: one of {shown}"))
            continue
        if link not in red.body_of:
            red.problems.append((("contacts", k, key), f"value {name!r} is above the base link; allowed: a frame "
                                 "of the robot below its base link"))
            continue
        point = (0.0, 0.0, 0.0) if key == "frame" else _sphere_point(red, k, links[link], c.index)
        if point is None:
            continue
        out.append(ContactPoint(name=c.name, link=red.body_of[link],
                                position_m=red.pose_in_body[link].apply(_add(point, c.offset_m)), foot=c.foot))
    return out


def _check_planar(red: _Reduction, plane: str) -> None:
    """Every kept joint turns about the plane's normal (or slides in the plane) at the locked pose."""
    normal = _NORMAL[plane]
    names = {j.name: j for j in red.doc.joints}
    for j in red.joints:
        u = names[j.name]
        axis = _mv(red.world[u.child].rot, u.axis)
        off = [abs(axis[i]) for i in range(3) if i != normal] if j.type == "revolute" else [abs(axis[normal])]
        if max(off) > PLANAR_TOLERANCE:
            what = "turns about" if j.type == "revolute" else "slides along"
            allowed = "a joint turning about y" if j.type == "revolute" else "a joint sliding in the x-z plane"
            red.problems.append((("joints", j.name), f"joint {j.name!r} {what} ({axis[0]:.4g}, {axis[1]:.4g}, "
                                 f"{axis[2]:.4g}) in the world frame at the locked pose {_at(red.doc, u.line)}: the "
                                 f"{plane} (sagittal) reduction is ill-posed; allowed: {allowed}, or lock it "
                                 "(robot.locked)"))


def _check_legs(red: _Reduction, contacts: list[ContactPoint]) -> None:
    children: dict[str, list[str]] = {}
    for j in red.joints:
        children.setdefault(j.parent, []).append(j.child)
    for j in red.joints:
        leg = red.decl.joints[j.name].leg
        if leg is None:
            continue
        below, todo = set(), [j.child]
        while todo:
            cur = todo.pop()
            below.add(cur)
            todo.extend(children.get(cur, []))
        feet = sorted({c.foot for c in contacts if c.link in below})
        if feet != [leg]:
            red.problems.append((("joints", j.name, "leg"), f"value {leg!r}: the contact points below joint "
                                 f"{j.name!r} belong to {feet or 'no foot'}; allowed: the one foot below the joint"))


def _check_contact_names(red: _Reduction, bodies: list[Link]) -> None:
    """A contact point may not share its name with a body or a kept joint (the model's frames of those)."""
    taken = {b.name for b in bodies} | {j.name for j in red.joints}
    for k, c in enumerate(red.decl.contacts):
        if c.name in taken:
            red.problems.append((("contacts", k, "name"), f"value {c.name!r} is also the name of a body or joint of "
                                 "the reduced robot; allowed: a name of its own (e.g. foot_l)"))


def reduce_urdf(doc: UrdfDocument, decl: UrdfRobot) -> tuple[RobotDescription | None, Problems]:
    """Reduce a URDF to the robot description of the declaration's plane.

    Parameters
    ----------
    doc : UrdfDocument
        The URDF as read by :func:`biped_ocp.spec.urdf_xml.read_urdf`.
    decl : UrdfRobot
        Kept joints (with groups), locked joints, base link, contact points.

    Returns
    -------
    description : RobotDescription or None
        None when there are problems. Its ``reduction`` states what was locked, merged and converted.
    problems : list of (field path in the declaration, message)
        Each message names the URDF line it is about.
    """
    problems = _check_names(doc, decl)
    links = [lk.name for lk in doc.links]
    base = base_link_of(doc, decl)
    if base not in links:
        return None, problems + [(("base_link",), f"value {base!r} is not a link of {doc.path}"
                                  f"{_did_you_mean(base, links)}")]
    statements = [f"read {doc.path} (robot {doc.name!r}: {len(doc.links)} links, {len(doc.joints)} joints)"]
    problems += _check_base(doc, decl, base, statements)
    locked, stated, lock_problems = lock_values(doc, decl, base, links_below(doc, base))
    problems += lock_problems
    if problems:
        return None, problems
    if stated:
        statements.append("locked: " + ", ".join(stated))
    red = _Reduction(doc=doc, decl=decl, body_of={}, pose_in_body={}, world={}, joints=[], statements=statements,
                     problems=[])
    _walk(red, base, locked)
    bodies = _bodies(red)
    contacts = _contacts(red)
    _check_planar(red, decl.plane)
    if len(contacts) == len(decl.contacts):  # a leg is checked against the feet only when every contact is known
        _check_legs(red, contacts)
    _check_contact_names(red, bodies)
    if red.problems:
        return None, red.problems
    return RobotDescription(name=decl.name or doc.name, source=f"URDF {doc.path}", base_link=base, links=bodies,
                            joints=red.joints, contacts=contacts, passive_springs=list(decl.passive_springs),
                            reduction=red.statements), []
