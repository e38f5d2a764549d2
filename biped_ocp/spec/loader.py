"""Load problem and robot YAML files into validated, frozen objects.

Every problem is reported at once, each as one paragraph naming the file, the line, the field
path, the bad value and what is allowed. ``key=value`` overrides apply before validation and
errors they cause name the override instead of a file line.

YAML is read defensively: alias expansion (``&anchor`` / ``*alias``) beyond
:data:`MAX_YAML_VALUES` values, nesting deeper than :data:`MAX_YAML_DEPTH` levels and files
larger than :data:`MAX_YAML_BYTES` are refused with the file and line, before anything is
expanded or recursed into.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from biped_ocp.errors import SpecError
from biped_ocp.spec.messages import (  # noqa: F401  (re-exported: the sweep loader and tests use them)
    _allowed,
    _clean_loc,
    _did_you_mean,
    _errors_to_messages,
    _format_loc,
    _Source,
)
from biped_ocp.spec.overrides import _apply_override, _OverrideError, _unshare, parse_override  # noqa: F401
from biped_ocp.spec.problem import MAX_NAME_BYTES, Problem, folder_name_problem
from biped_ocp.spec.robot_schema import RobotDescription
from biped_ocp.spec.urdf_loader import declaration_locator, imported_urdf, load_urdf_robot, urdf_file_problem
from biped_ocp.spec.urdf_reduce import expand_user
from biped_ocp.spec.urdf_schema import UrdfRobot, is_urdf_import
from biped_ocp.spec.yaml_io import (  # noqa: F401  (re-exported)
    MAX_INT_DIGITS,
    MAX_YAML_BYTES,
    MAX_YAML_DEPTH,
    MAX_YAML_VALUES,
    _clip,
    _line_of,
    _parse_yaml,
    _plain,
    _read_yaml,
    _short,
)


@dataclass(frozen=True)
class LoadedProblem:
    """A validated problem with where it came from.

    Attributes
    ----------
    problem : Problem
        The validated, frozen problem.
    path : Path
        The problem file.
    overrides : tuple of str
        The ``key=value`` overrides applied (``robot.*`` ones to the robot file's content).
    robot_import : (UrdfRobot, Path) or None
        The import declaration and URDF file of a robot read from a URDF (set by :func:`load_problem`).
    """

    problem: Problem
    path: Path
    overrides: tuple[str, ...] = ()
    locator: Any = field(default=None, compare=False, repr=False)
    #: (declaration, URDF file) of a robot imported from a URDF, else None
    robot_import: Any = field(default=None, compare=False, repr=False)

    def located(self, problems: list[tuple[tuple, str]]) -> SpecError:
        """Checks found after loading (at model build: catalog keys, gait files) as file:line errors.

        Parameters
        ----------
        problems : list of (field path, message)
            Field paths as the schema names them (``("actuators", "joints", "knee", "motor")``).
        """
        msgs = []
        for loc, text in problems:
            where = self.locator(loc) if self.locator is not None else str(self.path)
            msgs.append(f"{where}: {_format_loc(loc)}: {text}")
        return SpecError(msgs)

    @property
    def base_dir(self) -> Path:
        """Directory relative paths of the problem are resolved against."""
        return self.path.parent

    def resolve(self, relative: str) -> Path:
        """Resolve a path written in the problem file."""
        p = expand_user(relative)
        return p if p.is_absolute() else (self.base_dir / p)


# --------------------------------------------------------------------------------------------
# Public API


def _load_robot(path: Path, overrides: list[tuple[str, tuple[str, ...], Any]] = ()
                ) -> tuple[RobotDescription | None, list[str], _Source]:
    """Robot file -> (description or None, problems, where its values came from).

    ``overrides`` are (override text, keys below ``robot.``, value).
    """
    try:
        data = _read_yaml(path)
    except SpecError as exc:
        return None, list(exc.problems), _Source(path, None, {})
    problems = []
    locs: dict[tuple, str] = {}
    if overrides:
        _unshare(data)
    schema = UrdfRobot if is_urdf_import(data) else RobotDescription
    for text, keys, value in overrides:
        try:
            locs[_apply_override(data, keys, value, text, schema, shown_prefix="robot.")] = text
        except _OverrideError as exc:
            problems.append(f"command-line override {text!r}: {exc.message}")
    source = _Source(path, data, locs, ("robot",))
    if problems:
        return None, problems, source
    if schema is UrdfRobot:
        return load_urdf_robot(data, path, locs)
    try:
        return RobotDescription.model_validate(_plain(data)), [], source
    except ValidationError as exc:
        return None, _errors_to_messages(exc, data, path, RobotDescription, overrides=locs,
                                         override_prefix=("robot",)), source


def load_robot(path: str | Path) -> RobotDescription:
    """Load and validate a robot description file.

    Raises
    ------
    SpecError
        With every problem of the file, one paragraph each.
    """
    robot, problems, _ = _load_robot(Path(path))
    if problems or robot is None:
        raise SpecError(problems)
    return robot


def default_name(stem: str) -> str:
    """A problem name from a file stem: the stem itself unless it cannot name a folder."""
    if folder_name_problem(stem) is None and stem:
        return stem
    cleaned = "".join(c if (c.isprintable() and c not in "/\\" and not 0xD800 <= ord(c) <= 0xDFFF) else "_"
                      for c in stem).lstrip(".")
    while len(cleaned.encode("utf-8")) > MAX_NAME_BYTES:
        cleaned = cleaned[:-1]
    return cleaned or "problem"


def _repeated_overrides(parsed: list[tuple[str, tuple[str, ...], Any]]) -> list[str]:
    """One message per field that two overrides set (the later would silently win)."""
    first: dict[tuple[str, ...], str] = {}
    out = []
    for text, keys, _ in parsed:
        if keys in first:
            out.append(f"command-line override {text!r}: {'.'.join(keys)} is set twice (also by {first[keys]!r}); "
                       "allowed: each field once")
        first.setdefault(keys, text)
    return out


def load_problem(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> LoadedProblem:
    """Load, override and validate a problem file, then run the cross-field checks.

    Parameters
    ----------
    path : str or Path
        The problem YAML file.
    overrides : list of str
        ``key=value`` strings, e.g. ``pipeline.duration_s=0.64``. Any field of the problem can be
        set, list items by index (``sizing.lever_ratios.0=2``); ``robot.<field>=...`` sets a field
        of the robot file the problem names (the file itself is not changed), ``robot=<file>``
        replaces the robot file.

    Returns
    -------
    LoadedProblem

    Raises
    ------
    SpecError
        Listing every problem found, each naming file and line (or the override), field path,
        value and what is allowed.
    """
    from biped_ocp.spec.checks import cross_field_problems

    path = Path(path)
    data = _read_yaml(path)
    problems: list[str] = []
    parsed = _parsed_overrides(overrides, problems)
    if parsed:
        _unshare(data)
    override_locs, robot_file_overrides = _apply_overrides(data, parsed, problems)
    plain = _plain(data)
    robot = _resolve_robot(path, data, override_locs, robot_file_overrides, plain, problems)
    if not plain.get("name"):
        plain["name"] = default_name(path.stem)
    try:
        problem = Problem.model_validate(plain)
    except ValidationError as exc:
        # if the robot file failed, its own problems are listed already; "robot is missing" would be noise
        problems.extend(_errors_to_messages(exc, data, path, Problem, overrides=override_locs,
                                            skip=("robot",) if robot.failed else None))
        raise SpecError(problems) from None
    if problems:
        raise SpecError(problems)
    source = _Source(path, data, override_locs)

    def locate(loc: tuple) -> str:
        if loc[:1] == ("robot",) and robot.where is not None:
            return robot.where(loc[1:])
        if loc[:1] == ("robot",) and robot.source is not None:
            return robot.source.where(loc[1:])
        return source.where(loc)

    loaded = LoadedProblem(problem=problem, path=path, overrides=tuple(overrides), locator=locate,
                           robot_import=robot.imported)
    cross = cross_field_problems(loaded)
    if cross:
        raise loaded.located(cross)
    return loaded


def _parsed_overrides(overrides, problems: list[str]) -> list[tuple[str, tuple[str, ...], Any]]:
    """The ``key=value`` overrides parsed as (text, keys, value); the malformed and the repeated ones are
    added to ``problems``."""
    parsed = []
    for text in overrides:
        try:
            parsed.append((text, *parse_override(text)))
        except SpecError as exc:
            problems.extend(exc.problems)
    problems.extend(_repeated_overrides(parsed))
    return parsed


def _apply_overrides(data, parsed: list, problems: list[str]) -> tuple[dict[tuple, str], list]:
    """Apply the overrides to the problem's YAML ``data``: the problem's own fields (and ``robot=<file>``)
    first, then the ``robot.<field>`` ones, into an inline robot (or URDF import) of the problem.

    Returns the override text by the location it set, and the ``robot.<field>`` overrides left for the
    robot file the problem names, as (text, keys within the robot, value); a failed override is added
    to ``problems``.
    """
    override_locs: dict[tuple, str] = {}

    def apply(target, keys, value, text, *args, **kwargs) -> tuple | None:
        try:
            return _apply_override(target, keys, value, text, *args, **kwargs)
        except _OverrideError as exc:
            problems.append(f"command-line override {text!r}: {exc.message}")
            return None

    into_robot = []
    for text, keys, value in parsed:
        if keys[0] == "robot" and len(keys) > 1:
            into_robot.append((text, keys, value))
        elif (loc := apply(data, keys, value, text)) is not None:
            override_locs[loc] = text
    robot_ref = data.get("robot")
    robot_file_overrides = []
    for text, keys, value in into_robot:
        if isinstance(robot_ref, str):
            robot_file_overrides.append((text, keys[1:], value))
        elif is_urdf_import(robot_ref):
            if (loc := apply(robot_ref, keys[1:], value, text, UrdfRobot, shown_prefix="robot.")) is not None:
                override_locs[("robot", *loc)] = text
        elif (loc := apply(data, keys, value, text)) is not None:
            override_locs[loc] = text
    return override_locs, robot_file_overrides


@dataclass
class _RobotOrigin:
    """Where a problem's robot came from: its own file (``source``), a URDF import (``where`` locates
    its fields, ``imported`` describes it), or inline (neither); ``failed``: it could not be loaded."""

    source: _Source | None = None
    where: Any = None
    imported: Any = None
    failed: bool = False


def _resolve_robot(path: Path, data, override_locs: dict[tuple, str], robot_file_overrides: list, plain: dict,
                   problems: list[str]) -> _RobotOrigin:
    """Load the robot the problem names (a robot file, a URDF import) into ``plain["robot"]`` (removed when
    it fails; its problems are added to ``problems``); an inline robot stays as it is."""
    robot_ref = data.get("robot")
    out = _RobotOrigin()
    if isinstance(robot_ref, str) and robot_ref.lower().endswith(".urdf"):
        problems.append(urdf_file_problem(_Source(path, data, override_locs).where(("robot",)), robot_ref))
        out.failed = True
    elif is_urdf_import(robot_ref):
        inline = {loc[1:]: text for loc, text in override_locs.items() if loc[:1] == ("robot",)}
        robot, robot_problems, decl_source = load_urdf_robot(robot_ref, path, inline, prefix=("robot",))
        out.where = declaration_locator(decl_source)
        out.imported = imported_urdf(robot_ref, path) if robot is not None else None
        if robot is None:
            problems.extend(robot_problems)
            out.failed = True
        else:
            plain["robot"] = robot
    elif isinstance(robot_ref, str):
        robot_path = expand_user(robot_ref)
        robot_path = robot_path if robot_path.is_absolute() else path.parent / robot_path
        if not robot_path.is_file():
            what = "is a directory" if robot_path.is_dir() else "not found"
            problems.append(f"{_Source(path, data, override_locs).where(('robot',))}: robot: value {robot_ref!r}: "
                            f"robot file {what} at {robot_path}; allowed: a path (relative to the problem file) to a "
                            "robot YAML, or an inline mapping")
            out.failed = True
        else:
            robot, robot_problems, out.source = _load_robot(robot_path, robot_file_overrides)
            if is_urdf_import(out.source.data):
                out.where = declaration_locator(out.source)
                out.imported = imported_urdf(out.source.data, robot_path) if robot is not None else None
            if robot is None:
                problems.extend(robot_problems)
                out.failed = True
            else:
                plain["robot"] = robot
    if out.failed:
        plain.pop("robot", None)
    return out
