"""JSON Schema (draft 2020-12) of problem, robot and sweep files, generated from their pydantic models.

The schema gives the structure, types, units (in the field names and descriptions) and ranges
of each file, so that an editor can complete and check it (``# yaml-language-server: $schema=...``
as a file's first line). It does not replace the loader: checks across fields (joint groups that
exist, catalog keys, a tree of links) stay with ``biped-ocp validate``.

Three things pydantic's ``model_json_schema()`` alone does not say are added here:

- the numpydoc ``Attributes`` of each model as its fields' ``description``;
- the shorthands the models parse before validation (a bare order number as a catalog key, a
  single field path for a list of them), from :data:`SHORTHANDS`;
- what the loader accepts in place of a model: a robot written as a path to a robot file or as a
  URDF import declaration, and the ``kind`` that every tagged union needs to pick its member.

Where the two still differ, the loader decides: JSON has one number type, so ``2.0`` passes an
integer field here while the loader asks for ``2``; and the few float fields without ``Strict``
(``solver.tol``, the OCP's mesh-check tolerances) also take numbers written as text in the loader.
"""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Iterator
from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import GenerateJsonSchema, JsonSchemaValue
from pydantic_core import core_schema

from biped_ocp.errors import UserError
from biped_ocp.spec.problem import Problem
from biped_ocp.spec.robot_schema import RobotDescription
from biped_ocp.spec.sweep import Sweep
from biped_ocp.spec.urdf_schema import UrdfRobot

#: The file kinds with a schema, and the model that validates each.
KINDS: dict[str, type[BaseModel]] = {"problem": Problem, "robot": RobotDescription, "sweep": Sweep}

DRAFT = "https://json-schema.org/draft/2020-12/schema"

_CATALOG_KEY = {"anyOf": [{"type": "string"}, {"type": "integer"}],
                "description": "a catalog key, alias or order number (a bare number such as 310007 is read as text)"}
_CATALOG_KEYS = {"type": "array", "items": _CATALOG_KEY}

#: Shorthands that a model's ``field_validator(mode="before")`` turns into the field's type:
#: (model name, field) -> the schema of the shorthand, accepted besides the field's own schema.
SHORTHANDS: dict[tuple[str, str], dict[str, Any]] = {
    ("JointActuator", "motor"): _CATALOG_KEY,
    ("JointActuator", "gearhead"): _CATALOG_KEY,
    ("ValuesAxis", "field"): {"type": "string", "description": "a single field path"},
    ("RangeAxis", "field"): {"type": "string", "description": "a single field path"},
    ("UnitsAxis", "motors"): _CATALOG_KEYS,
    ("UnitsAxis", "gearheads"): _CATALOG_KEYS,
}

#: A ``key=value`` override as the loader parses it: a dotted field path with no empty part, ``=``, a value.
OVERRIDE_PATTERN = r"^[^=.]*[^=.\s][^=.]*(\.[^=.]*[^=.\s][^=.]*)*="

_SUMMARY = {
    "problem": "A biped_ocp problem file: the robot, the motion and its reference, the actuators, the "
               "simulation pipeline, the sizing, the optional trajectory optimization (ocp).",
    "robot": "A biped_ocp robot file: links, joints and contact points written out, or a robot imported "
             "from a URDF (a mapping with a urdf key).",
    "sweep": "A biped_ocp sweep file (biped-ocp batch): a base problem, the axes whose Cartesian product "
             "gives the designs, the job run per design and what the report shows.",
}
_CROSS_FIELD = ("This schema gives structure, types and ranges; units are in the field names (_m, _kg, "
                "_nm_per_rad, _deg, ...). Checks across fields (joint groups, catalog keys, the link tree, "
                "file paths) are made by 'biped-ocp validate', which a file passing this schema may still fail.")


# --------------------------------------------------------------------------------------------
# numpydoc descriptions


_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``([^`]+)``")


def _plain_text(text: str) -> str:
    """reStructuredText roles and literals as plain text (``x`` -> `x`)."""
    return _LITERAL.sub(r"`\1`", _ROLE.sub(r"`\1`", text)).strip()


def _sections(doc: str) -> tuple[str, list[str]]:
    """(summary before the first numpydoc section, lines of the ``Attributes`` section)."""
    lines = [line.rstrip() for line in doc.expandtabs().splitlines()]
    indent = min((len(x) - len(x.lstrip()) for x in lines[1:] if x.strip()), default=0)
    lines = [lines[0].strip()] + [x[indent:] for x in lines[1:]]
    heads = [i for i in range(len(lines) - 1) if lines[i].strip() and set(lines[i + 1].strip()) == {"-"}]
    summary = "\n".join(lines[:heads[0]] if heads else lines).strip()
    attributes: list[str] = []
    for n, i in enumerate(heads):
        if lines[i].strip() == "Attributes":
            end = heads[n + 1] if n + 1 < len(heads) else len(lines)
            attributes = lines[i + 2:end]
    return summary, attributes


def attribute_descriptions(model: type) -> tuple[str, dict[str, str]]:
    """A model's summary and its fields' descriptions from the numpydoc ``Attributes`` section.

    Parameters
    ----------
    model : type
        A class with a numpydoc docstring; ``start, stop : float`` describes both names.

    Returns
    -------
    summary : str
        The docstring before its first section.
    descriptions : dict
        Field name -> description (the entry's type, then its text).
    """
    summary, lines = _sections(model.__doc__ or "")
    out: dict[str, str] = {}
    names: list[str] = []
    for line in lines + [""]:
        if line and not line[0].isspace():
            head, _, kind = line.partition(" : ")
            names = [n.strip() for n in head.split(",")]
            for name in names:
                out[name] = f"({kind.strip()})" if kind.strip() else ""
        elif line.strip():
            for name in names:
                out[name] = f"{out[name]} {line.strip()}".strip()
    return _plain_text(summary), {k: _plain_text(v) for k, v in out.items() if v}


class _Generator(GenerateJsonSchema):
    """Pydantic's generator with each model's numpydoc summary and attribute descriptions."""

    def model_schema(self, schema: core_schema.ModelSchema) -> JsonSchemaValue:
        out = super().model_schema(schema)
        summary, fields = attribute_descriptions(schema["cls"])
        target = self.get_schema_from_definitions(out) if "$ref" in out else out
        if target is None:
            return out
        if summary:
            target["description"] = summary
        for name, prop in target.get("properties", {}).items():
            if name in fields and "description" not in prop:
                prop["description"] = fields[name]
        return out


# --------------------------------------------------------------------------------------------
# Schemas of the models


def _defs(model: type[BaseModel]) -> dict[str, Any]:
    """Every model a model's schema refers to, itself included, by model name."""
    schema = model.model_json_schema(schema_generator=_Generator, mode="validation")
    defs = schema.pop("$defs", {})
    defs[model.__name__] = schema
    return defs


def _merge(*parts: dict[str, Any]) -> dict[str, Any]:
    """Union of definition tables; a name defined twice must mean the same model."""
    out: dict[str, Any] = {}
    for part in parts:
        for name, schema in part.items():
            if name in out and out[name] != schema:
                raise ValueError(f"two different models named {name!r} in one schema")
            out[name] = schema
    return out


def _walk(node: Any) -> Iterator[dict[str, Any]]:
    """Every mapping inside a schema, depth first."""
    if isinstance(node, dict):
        yield node
        for value in node.values():
            yield from _walk(value)
    elif isinstance(node, list):
        for value in node:
            yield from _walk(value)


def _require_tags(root: dict[str, Any], defs: dict[str, Any]) -> None:
    """Make ``kind`` required in the members of each union that picks its member by ``kind``.

    The models give ``kind`` a default, but a tagged union reads the tag before any default
    applies, so the loader refuses a member without it.
    """
    for node in list(_walk([root, defs])):
        members = node.get("oneOf")
        if not isinstance(members, list) or not all(isinstance(m, dict) and "$ref" in m for m in members):
            continue
        targets = [defs[m["$ref"].rsplit("/", 1)[-1]] for m in members]
        if all("const" in t.get("properties", {}).get("kind", {}) for t in targets):
            for t in targets:
                if "kind" not in t.setdefault("required", []):
                    t["required"].insert(0, "kind")


def _add_shorthands(defs: dict[str, Any]) -> None:
    """Accept, besides each field's own schema, the shorthand its before-validator parses."""
    for (model, field), shorthand in SHORTHANDS.items():
        if model not in defs:
            continue
        prop = defs[model]["properties"][field]
        keep = {k: prop.pop(k) for k in ("title", "description", "default") if k in prop}
        defs[model]["properties"][field] = {"anyOf": [prop, copy.deepcopy(shorthand)], **keep}


_ROBOT_FORMS = {"anyOf": [
    {"type": "string", "pattern": r"^(?![\s\S]*\.[uU][rR][dD][fF]$)",
     "description": "path to a robot YAML file, relative to the problem file (a URDF is imported with a "
                    "mapping: urdf, joints, contacts)"},
    {"$ref": "#/$defs/RobotDescription"},
    {"$ref": "#/$defs/UrdfRobot"},
]}

_ROBOT_DESCRIPTION = ("The robot: a path to a robot YAML file (relative to the problem file), the robot written "
                      "out (links, joints, contacts), or a robot imported from a URDF (a mapping with a urdf key).")


def _document(kind: str, defs: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    """The schema document: draft, title, description, the root schema and the definitions."""
    _require_tags(root, defs)
    _add_shorthands(defs)
    root = {k: v for k, v in root.items() if k not in ("title", "description")}
    return {"$schema": DRAFT, "title": f"biped_ocp {kind} file",
            "description": f"{_SUMMARY[kind]} {_CROSS_FIELD}", **root,
            "$defs": dict(sorted(defs.items()))}


def json_schema(kind: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a problem, robot or sweep file.

    Parameters
    ----------
    kind : {"problem", "robot", "sweep"}
        Which file.

    Returns
    -------
    dict
        The schema, ready for ``json.dump``.

    Raises
    ------
    UserError
        For an unknown kind.
    """
    if kind not in KINDS:
        raise UserError(f"schema kind {kind!r}: allowed: {', '.join(KINDS)}")
    if kind == "sweep":
        defs = _defs(Sweep)
        root = defs.pop("Sweep")
        root["properties"]["overrides"]["items"]["pattern"] = OVERRIDE_PATTERN
        return _document(kind, defs, root)
    if kind == "robot":
        defs = _merge(_defs(RobotDescription), _defs(UrdfRobot))
        return _document(kind, defs, {"anyOf": [{"$ref": "#/$defs/RobotDescription"}, {"$ref": "#/$defs/UrdfRobot"}]})
    defs = _merge(_defs(Problem), _defs(RobotDescription), _defs(UrdfRobot))
    root = defs.pop("Problem")
    root["properties"]["robot"] = {**_ROBOT_FORMS, "description": _ROBOT_DESCRIPTION}
    return _document(kind, defs, root)


def schema_text(kind: str) -> str:
    """:func:`json_schema` as the text of a ``.schema.json`` file (indented, sorted, newline-terminated)."""
    return json.dumps(json_schema(kind), indent=2, ensure_ascii=False) + "\n"
