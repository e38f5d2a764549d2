"""Load a URDF import declaration (a problem's inline ``robot:`` or a robot file) into a robot description.

Errors name the declaration's file:line and field path, and the URDF's file:line where they are
about the URDF (unknown names with "did you mean", unsupported or ill-posed joints).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from biped_ocp.errors import SpecError
from biped_ocp.spec.messages import _errors_to_messages, _format_loc, _Source
from biped_ocp.spec.robot_schema import RobotDescription
from biped_ocp.spec.urdf_reduce import reduce_urdf, resolve_urdf_path
from biped_ocp.spec.urdf_schema import UrdfRobot
from biped_ocp.spec.urdf_xml import read_urdf
from biped_ocp.spec.yaml_io import _plain


def load_urdf_robot(node: Any, file: Path, overrides: dict[tuple, str] | None = None, prefix: tuple = ()
                    ) -> tuple[RobotDescription | None, list[str], _Source]:
    """Declaration -> (description or None, problems, where its values came from).

    Parameters
    ----------
    node : mapping
        The declaration as read from YAML (line numbers kept), overrides applied.
    file : Path
        The file it is written in; relative paths in it resolve against its folder.
    overrides : dict
        Location in the declaration -> the command-line override that set it.
    prefix : tuple
        Field path of the declaration in its file (``("robot",)`` inline in a problem, ``()`` for a
        robot file).
    """
    source = _Source(file, node, dict(overrides or {}), ("robot",) if not prefix else ())

    def located(items: list[tuple[tuple, str]]) -> list[str]:
        return [f"{source.where(loc)}: {_format_loc(prefix + loc)}: {text}" for loc, text in items]

    try:
        decl = UrdfRobot.model_validate(_plain(node))
    except ValidationError as exc:
        return None, _errors_to_messages(exc, node, file, UrdfRobot, prefix=prefix, overrides=overrides), source
    path, why = resolve_urdf_path(decl, file.parent)
    if path is None:
        return None, located([(("urdf",), why)]), source
    try:
        doc = read_urdf(path)
    except SpecError as exc:
        head = f"{source.where(('urdf',))}: {_format_loc(prefix + ('urdf',))}: the URDF {path} cannot be used:"
        return None, [head] + list(exc.problems), source
    robot, problems = reduce_urdf(doc, decl)
    if problems:
        return None, located(problems), source
    try:
        return RobotDescription.model_validate(robot.model_dump()), [], source
    except ValidationError as exc:  # e.g. a passive spring on a joint that is not kept
        return None, located([(("passive_springs",) if "passive" in str(exc) else (), e["msg"].replace(
            "Value error, ", "")) for e in exc.errors(include_url=False)]), source


def imported_urdf(node: Any, file: Path) -> tuple[UrdfRobot, Path] | None:
    """The declaration and URDF file of a robot that :func:`load_urdf_robot` imported (None if it cannot be)."""
    try:
        decl = UrdfRobot.model_validate(_plain(node))
    except ValidationError:
        return None
    path, _ = resolve_urdf_path(decl, file.parent)
    return (decl, path) if path is not None else None


def declaration_locator(source: _Source):
    """``where(loc)`` for checks that name fields of the imported description: the declaration's nearest key.

    The description's fields (``joints[3].group``) have no line of their own; a check about them is
    reported at the declaration's key of the same name (``joints``, ``contacts``) or at ``urdf``.
    """

    def where(loc: tuple) -> str:
        key = loc[0] if loc and loc[0] in ("joints", "contacts", "passive_springs", "base_link") else "urdf"
        return source.where((key,))

    return where


def urdf_file_problem(where: str, ref: str) -> str:
    """The message for ``robot: FILE.urdf``: a URDF needs its declaration."""
    return (f"{where}: robot: value {ref!r}: a URDF file alone does not say which joints are actuated, which are "
            "locked and where the contacts are; allowed: a robot YAML, or a mapping with urdf: "
            f"{ref!r} and joints, locked, contacts (see docs/urdf.md)")
