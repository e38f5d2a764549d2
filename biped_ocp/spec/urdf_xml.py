"""Read a URDF file into plain records that remember their file line.

Pinocchio's URDF parser reports no line numbers, so the import reads the XML itself (expat, with
the line of every element) and names ``file:line`` in every error. Only what the dynamics needs is
read: links (inertial, collision spheres), joints (type, parent, child, origin, axis, limits,
mimic). Visual and mesh elements are skipped. Document type declarations (and so entity
expansion) are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from biped_ocp.errors import SpecError
from biped_ocp.spec.messages import _did_you_mean

#: Largest URDF file read [bytes] (generated URDFs of full humanoids are a few hundred kB).
MAX_URDF_BYTES = 20_000_000

#: URDF joint types (the URDF specification's list).
URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass
class _Element:
    tag: str
    attrib: dict[str, str]
    line: int
    children: list["_Element"] = field(default_factory=list)

    def all(self, tag: str) -> list["_Element"]:
        return [c for c in self.children if c.tag == tag]

    def first(self, tag: str) -> "_Element | None":
        found = self.all(tag)
        return found[0] if found else None


@dataclass(frozen=True)
class UrdfSphere:
    """A collision sphere of a link: centre [m] in the link frame, radius [m], file line."""

    center: tuple[float, float, float]
    radius: float
    line: int


@dataclass(frozen=True)
class UrdfLink:
    """A URDF link: inertial parameters in the link frame and collision spheres.

    ``mass`` [kg] is 0 for a link without ``<inertial>``; ``com_xyz`` [m] and ``com_rpy`` [rad] are the
    inertial origin, ``inertia`` the tensor ``(ixx, ixy, ixz, iyy, iyz, izz)`` [kg m^2] about the centre
    of mass in the inertial frame.
    """

    name: str
    line: int
    mass: float = 0.0
    com_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    com_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    spheres: tuple[UrdfSphere, ...] = ()


@dataclass(frozen=True)
class UrdfMimic:
    """``q = multiplier * q_joint + offset`` of a mimic joint."""

    joint: str
    multiplier: float
    offset: float
    line: int


@dataclass(frozen=True)
class UrdfJoint:
    """A URDF joint: type, links, origin (xyz [m], rpy [rad]), unit axis, limits [rad or m], mimic."""

    name: str
    line: int
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    lower: float | None = None
    upper: float | None = None
    mimic: UrdfMimic | None = None


@dataclass(frozen=True)
class UrdfDocument:
    """A parsed URDF file: robot name, links and joints in file order."""

    path: Path
    name: str
    line: int
    links: tuple[UrdfLink, ...]
    joints: tuple[UrdfJoint, ...]

    def where(self, line: int) -> str:
        """``file:line`` of a line of this document."""
        return f"{self.path}:{line}"

    def link(self, name: str) -> UrdfLink:
        """The link called ``name``."""
        return next(lk for lk in self.links if lk.name == name)

    def joint(self, name: str) -> UrdfJoint:
        """The joint called ``name``."""
        return next(j for j in self.joints if j.name == name)


class _Problems:
    """Problems found while reading, each ``file:line: message``."""

    def __init__(self, path: Path):
        self.path = path
        self.items: list[str] = []

    def add(self, line: int, text: str) -> None:
        self.items.append(f"{self.path}:{line}: {text}")


def _parse_xml(path: Path, text: bytes) -> _Element:
    """XML -> element tree with lines; malformed XML and DOCTYPEs are a SpecError naming file:line."""
    parser = expat.ParserCreate()
    stack: list[_Element] = []
    root: list[_Element] = []

    def start(tag: str, attrib: dict[str, str]) -> None:
        el = _Element(tag, dict(attrib), parser.CurrentLineNumber)
        (stack[-1].children if stack else root).append(el)
        stack.append(el)

    def end(_tag: str) -> None:
        stack.pop()

    def doctype(*_args) -> None:
        raise SpecError([f"{path}:{parser.CurrentLineNumber}: the URDF has a document type declaration "
                         "(<!DOCTYPE ...>); allowed: plain URDF XML without DOCTYPE or entities"])

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = doctype
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        raise SpecError([f"{path}:{exc.lineno}: the URDF is not well-formed XML: {expat.ErrorString(exc.code)} "
                         f"(column {exc.offset + 1})"]) from None
    return root[0]


def _floats(el: _Element, key: str, n: int, default: tuple[float, ...] | None, problems: _Problems,
            what: str) -> tuple[float, ...] | None:
    raw = el.attrib.get(key)
    if raw is None:
        if default is None:
            problems.add(el.line, f"{what}: <{el.tag}> has no {key}=\"...\"; allowed: {n} number(s)")
        return default
    try:
        vals = tuple(float(x) for x in raw.split())
    except ValueError:
        vals = ()
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        problems.add(el.line, f"{what}: <{el.tag} {key}={raw!r}>; allowed: {n} finite number(s) separated by spaces")
        return default
    return vals


def _origin(el: _Element, problems: _Problems, what: str) -> tuple[tuple, tuple]:
    origin = el.first("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz = _floats(origin, "xyz", 3, (0.0, 0.0, 0.0), problems, what)
    rpy = _floats(origin, "rpy", 3, (0.0, 0.0, 0.0), problems, what)
    return xyz, rpy


def _positive_semidefinite(inertia: tuple[float, ...]) -> bool:
    """Whether ``(ixx, ixy, ixz, iyy, iyz, izz)`` is positive semi-definite (relative tolerance 1e-12)."""
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    scale = max(abs(x) for x in inertia) or 1.0
    tol = 1e-12
    minors2 = (ixx * iyy - ixy * ixy, ixx * izz - ixz * ixz, iyy * izz - iyz * iyz)
    det = ixx * (iyy * izz - iyz * iyz) - ixy * (ixy * izz - iyz * ixz) + ixz * (ixy * iyz - iyy * ixz)
    return min(ixx, iyy, izz) >= -tol * scale and min(minors2) >= -tol * scale**2 and det >= -tol * scale**3


def _read_link(el: _Element, problems: _Problems) -> UrdfLink | None:
    name = el.attrib.get("name")
    if not name:
        problems.add(el.line, "<link> has no name=\"...\"; allowed: a unique link name")
        return None
    what = f"link {name!r}"
    mass, com_xyz, com_rpy, inertia = 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 6
    inertial = el.first("inertial")
    if inertial is not None:
        com_xyz, com_rpy = _origin(inertial, problems, what)
        m = inertial.first("mass")
        if m is None:
            problems.add(inertial.line, f"{what}: <inertial> has no <mass>; allowed: <mass value=\"...\"/> in kg")
        else:
            mass = (_floats(m, "value", 1, (0.0,), problems, what) or (0.0,))[0]
            if mass < 0:
                problems.add(m.line, f"{what}: mass {mass:g} kg is negative; allowed: a mass >= 0 kg")
        i = inertial.first("inertia")
        if i is None:
            problems.add(inertial.line, f"{what}: <inertial> has no <inertia>; allowed: <inertia ixx=... izz=.../>")
        else:
            inertia = tuple((_floats(i, k, 1, (0.0,), problems, what) or (0.0,))[0]
                            for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            if not _positive_semidefinite(inertia):
                problems.add(i.line, f"{what}: the inertia tensor {inertia} is not positive semi-definite; allowed: "
                             "the inertia of a physical body (ixx, iyy, izz >= 0 and every principal minor >= 0)")
    spheres = []
    for col in el.all("collision"):
        geom = col.first("geometry")
        sphere = geom.first("sphere") if geom is not None else None
        if sphere is None:
            continue
        xyz, _ = _origin(col, problems, what)
        radius = (_floats(sphere, "radius", 1, (0.0,), problems, what) or (0.0,))[0]
        spheres.append(UrdfSphere(center=xyz, radius=radius, line=sphere.line))
    return UrdfLink(name=name, line=el.line, mass=mass, com_xyz=com_xyz, com_rpy=com_rpy, inertia=inertia,
                    spheres=tuple(spheres))


def _read_joint(el: _Element, problems: _Problems) -> UrdfJoint | None:
    name = el.attrib.get("name")
    if not name:
        problems.add(el.line, "<joint> has no name=\"...\"; allowed: a unique joint name")
        return None
    what = f"joint {name!r}"
    kind = el.attrib.get("type", "")
    if kind not in URDF_JOINT_TYPES:
        problems.add(el.line, f"{what}: type {kind!r} is not a URDF joint type; allowed: one of {list(URDF_JOINT_TYPES)}")
        return None
    ends = {}
    for end in ("parent", "child"):
        e = el.first(end)
        ends[end] = e.attrib.get("link", "") if e is not None else ""
        if not ends[end]:
            problems.add(e.line if e is not None else el.line, f"{what}: no <{end} link=\"...\"/>; allowed: a link name")
    xyz, rpy = _origin(el, problems, what)
    axis = (1.0, 0.0, 0.0)
    ax = el.first("axis")
    if ax is not None:
        axis = _floats(ax, "xyz", 3, axis, problems, what)
        norm = math.sqrt(sum(a * a for a in axis))
        if norm < 1e-9 and kind not in ("fixed", "floating"):
            problems.add(ax.line, f"{what}: the axis is the zero vector; allowed: a non-zero direction")
            axis = (1.0, 0.0, 0.0)
        elif norm >= 1e-9:
            axis = tuple(a / norm for a in axis)
    lower = upper = None
    limit = el.first("limit")
    if limit is not None and kind in ("revolute", "prismatic"):
        lower = (_floats(limit, "lower", 1, (0.0,), problems, what) or (0.0,))[0]
        upper = (_floats(limit, "upper", 1, (0.0,), problems, what) or (0.0,))[0]
        if lower > upper:
            problems.add(limit.line, f"{what}: limit lower {lower:g} > upper {upper:g}; allowed: lower <= upper")
    elif limit is None and kind in ("revolute", "prismatic"):
        problems.add(el.line, f"{what}: a {kind} joint needs <limit lower=... upper=.../> (URDF specification)")
    mimic = None
    mim = el.first("mimic")
    if mim is not None:
        mult = (_floats(mim, "multiplier", 1, (1.0,), problems, what) or (1.0,))[0]
        off = (_floats(mim, "offset", 1, (0.0,), problems, what) or (0.0,))[0]
        mimic = UrdfMimic(joint=mim.attrib.get("joint", ""), multiplier=mult, offset=off, line=mim.line)
    return UrdfJoint(name=name, line=el.line, type=kind, parent=ends["parent"], child=ends["child"], xyz=xyz,
                     rpy=rpy, axis=axis, lower=lower, upper=upper, mimic=mimic)


def _duplicates(items, what: str, problems: _Problems) -> None:
    first: dict[str, int] = {}
    for it in items:
        if it.name in first:
            problems.add(it.line, f"{what} {it.name!r} is defined twice (also at line {first[it.name]}); "
                         f"allowed: unique {what} names")
        else:
            first[it.name] = it.line


def read_urdf(path: Path) -> UrdfDocument:
    """Read and check a URDF file.

    Parameters
    ----------
    path : Path
        The URDF file.

    Returns
    -------
    UrdfDocument

    Raises
    ------
    SpecError
        Every problem found, each ``file:line: ...``: not XML, no ``<robot>``, a bad number, an
        unknown joint type, a duplicate name, a joint naming a link that does not exist, a link
        with two parents.
    """
    try:
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise SpecError([f"{path}: the URDF is {size} bytes; allowed: at most {MAX_URDF_BYTES} bytes"])
        text = path.read_bytes()
    except OSError as exc:
        raise SpecError([f"{path}: the URDF cannot be read: {exc.strerror or exc}"]) from None
    root = _parse_xml(path, text)
    if root.tag != "robot":
        raise SpecError([f"{path}:{root.line}: the root element is <{root.tag}>; allowed: <robot> (a URDF file)"])
    problems = _Problems(path)
    links = tuple(x for x in (_read_link(e, problems) for e in root.all("link")) if x is not None)
    joints = tuple(x for x in (_read_joint(e, problems) for e in root.all("joint")) if x is not None)
    _duplicates(links, "link", problems)
    _duplicates(joints, "joint", problems)
    names = [lk.name for lk in links]
    known = set(names)
    parent_joint: dict[str, str] = {}
    for j in joints:
        for end in ("parent", "child"):
            link = getattr(j, end)
            if link and link not in known:
                problems.add(j.line, f"joint {j.name!r}: {end} link {link!r} is not a link of the URDF"
                             f"{_did_you_mean(link, names)}")
        if j.child in parent_joint:
            problems.add(j.line, f"joint {j.name!r}: link {j.child!r} is already the child of joint "
                         f"{parent_joint[j.child]!r}; allowed: a tree (every link has at most one parent joint)")
        parent_joint.setdefault(j.child, j.name)
    if not links:
        problems.add(root.line, "the URDF has no <link>; allowed: a robot with at least one link")
    roots = [n for n in names if n not in parent_joint]
    if links and len(roots) != 1 and not problems.items:
        problems.add(root.line, f"the URDF has {len(roots)} root links {roots} (links that are no joint's child); "
                     "allowed: exactly one (a tree)")
    if links and len(roots) == 1 and not problems.items:
        _check_connected(roots[0], links, joints, problems)
    if problems.items:
        raise SpecError(problems.items)
    return UrdfDocument(path=path, name=root.attrib.get("name", path.stem), line=root.line, links=links,
                        joints=joints)


def _check_connected(root: str, links: tuple[UrdfLink, ...], joints: tuple[UrdfJoint, ...],
                     problems: _Problems) -> None:
    """Every link must hang below the root (a loop of joints never reaches it)."""
    children: dict[str, list[str]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j.child)
    reached, todo = {root}, [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    for lk in links:
        if lk.name not in reached:
            problems.add(lk.line, f"link {lk.name!r} is not connected to the root link {root!r} (its joints form a "
                         "loop); allowed: a tree")


def root_link(doc: UrdfDocument) -> str:
    """The link that is no joint's child."""
    children = {j.child for j in doc.joints}
    return next(lk.name for lk in doc.links if lk.name not in children)
