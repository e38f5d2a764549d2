"""``key=value`` overrides of problem (and robot-file) fields, checked against the schema and the file."""

from __future__ import annotations

import copy
import re
import typing
from typing import Any

from pydantic import BaseModel
from pydantic_core import PydanticUndefined
from ruamel.yaml.comments import CommentedMap, CommentedSeq

from biped_ocp.errors import SpecError
from biped_ocp.spec.messages import _did_you_mean, _element_types, _format_loc, _is_model, _unwrap
from biped_ocp.spec.problem import Problem
from biped_ocp.spec.yaml_io import _parse_yaml, _plain, _short

# --------------------------------------------------------------------------------------------
# Overrides


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """Split ``a.b.c=value`` into the key path and the YAML-parsed value.

    Raises
    ------
    SpecError
        Without ``=``, with an empty field name, or with a value beyond the YAML bounds.
    """
    if "=" not in text:
        raise SpecError([f"command-line override {text!r}: expected key=value, e.g. pipeline.duration_s=2.0"])
    key, raw = text.split("=", 1)
    keys = tuple(k.strip() for k in key.strip().split("."))
    if not key.strip() or any(not k for k in keys):
        raise SpecError([f"command-line override {text!r}: empty field name in {key!r}; allowed: dotted field "
                         "names such as actuators.joints.knee.lever_ratio"])
    if not raw.strip():
        return keys, ""
    try:
        value = _parse_yaml(raw, lambda line: f"command-line override {text!r}")
    except SpecError as exc:
        if "not valid YAML" not in str(exc):
            raise
        value = raw  # not YAML: the text itself (e.g. description=a: b)
    return keys, value


class _OverrideError(Exception):
    def __init__(self, message: str):
        super().__init__(message)
        self.message = message


def _types_word(types: list[Any]) -> str:
    words = []
    for tp in types:
        if tp is float:
            words.append("a number")
        elif tp is int:
            words.append("an integer")
        elif tp is bool:
            words.append("true or false")
        elif tp is str or typing.get_origin(tp) is typing.Literal:
            words.append("a string")
    return " or ".join(dict.fromkeys(words)) or "a single value"


def _pick_models(types: list[Any], node: Any) -> list[type[BaseModel]]:
    models = [tp for tp in types if _is_model(tp)]
    if isinstance(node, dict) and "kind" in node and len(models) > 1:
        tagged = [m for m in models if "kind" in m.model_fields and m.model_fields["kind"].default == node["kind"]]
        if tagged:
            return tagged
    return models


def _unshare(node: Any, seen: set[int] | None = None) -> None:
    """Give every use of a YAML alias its own copy, so that an override changes one place only.

    (``knee: {motor: *re30}`` and ``hip: {motor: &re30 ...}`` are one object after loading;
    ``actuators.joints.knee.motor.resistance_ohm=1`` would otherwise change the hip too.)
    """
    seen = set() if seen is None else seen
    items = list(node.items()) if isinstance(node, dict) else list(enumerate(node))
    for key, child in items:
        if isinstance(child, (dict, list)):
            if id(child) in seen:
                child = copy.deepcopy(child)  # keeps the line numbers
                node[key] = child
            seen.add(id(child))
            _unshare(child, seen)


def _default_container(model: type[BaseModel], key: str) -> Any:
    """The default of field ``key`` as YAML-like data (mapping or list), or None if it has none."""
    info = model.model_fields[key]
    if info.default_factory is not None:
        value = info.default_factory()
    elif info.default is not PydanticUndefined:
        value = info.default
    else:
        return None
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="python")
    return _plain(value) if isinstance(value, (dict, list, tuple)) else None


def _apply_override(data: Any, keys: tuple[str, ...], value: Any, text: str,
                    root: type[BaseModel] = Problem, shown_prefix: str = "") -> tuple:
    """Set ``keys`` in ``data`` to ``value``, following the schema.

    Returns the location the override is answerable for: the value set, or the outermost section
    it had to create (errors inside that section name the override, not the file).

    A key must be a field of the schema model at its place (else "did you mean"); under a mapping
    of free keys (joint groups, gains) it must already exist; a list index must lie within the
    list. Sections absent from the file are filled with their defaults on the way down.

    Raises
    ------
    _OverrideError
        Naming the override, the path and what is allowed there.
    """
    node = data
    types: list[Any] = [root]
    loc: list = []
    created: tuple | None = None
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        here = _shown_path(shown_prefix, loc)
        if isinstance(node, list):
            index = _list_index(node, key, keys[:i], here, shown_prefix)
            types = [t for tp in types for t in _element_types(tp, index)]
            loc.append(index)
            if last:
                node[index] = value
            else:
                node = node[index]
            continue
        if not isinstance(node, dict):
            raise _OverrideError(f"{here}: holds {_short(node)}, which has no field {key!r}; allowed: replace the "
                                 f"whole value, {shown_prefix}{'.'.join(keys[:i])}=...")
        child_types, made = _field_step(node, types, key, keys[:i], last, loc, here, shown_prefix)
        created = created or made
        loc.append(key)
        if last:
            node[key] = value
            break
        node, made = _container_child(node, key, child_types, keys[i + 1], keys[:i + 1], loc, shown_prefix)
        created = created or made
        types = child_types
    return created or tuple(loc)


def _shown_path(shown_prefix: str, upto: list) -> str:
    """The location ``upto`` as the override's messages show it."""
    return shown_prefix + (_format_loc(tuple(upto)) if upto else "(top level)")


def _list_index(node: list, key: str, before: tuple[str, ...], here: str, shown_prefix: str) -> int:
    """The list index ``key`` names (``before``: the keys leading to the list), checked against the list."""
    if not re.fullmatch(r"[0-9]+", key):
        whole = f"{shown_prefix}{'.'.join(before)}=[...]"
        raise _OverrideError(f"{here}: is a list of {len(node)} items, so {key!r} is not a field; allowed: "
                             f"an index 0..{len(node) - 1}" if node else
                             f"{here}: is an empty list; allowed: give the whole list, {whole}")
    index = int(key)
    if index >= len(node):
        allowed = f"an index 0..{len(node) - 1}" if node else "no index (the list is empty)"
        raise _OverrideError(f"{here}: index {index} is out of range, the list has {len(node)} items; "
                             f"allowed: {allowed}, or the whole list, {shown_prefix}{'.'.join(before)}=[...]")
    return index


def _field_step(node: dict, types: list[Any], key: str, before: tuple[str, ...], last: bool, loc: list, here: str,
                shown_prefix: str) -> tuple[list[Any], tuple | None]:
    """The schema types of field ``key`` of the mapping ``node`` at ``loc``, and the section created for it.

    A schema model's field absent from the file is created with its default on the way down (or an
    empty mapping); a free key of a mapping must exist already; beyond the schema any key goes.

    Returns
    -------
    child_types : list
        The types the value of ``key`` may have.
    created : tuple or None
        The location of the section created here, None if none was.
    """
    models = _pick_models(types, node)
    mappings = [tp for tp in types if typing.get_origin(tp) is dict]
    created: tuple | None = None
    if models:
        fields = list(dict.fromkeys(f for m in models for f in m.model_fields))
        if key not in fields:
            raise _OverrideError(f"{_shown_path(shown_prefix, [*loc, key])}: unknown field"
                                 f"{_did_you_mean(key, fields)}; allowed fields here: {', '.join(fields)}")
        model = next(m for m in models if key in m.model_fields)
        child_types = _unwrap(model.model_fields[key].annotation)
        if not last and key not in node:
            default = _default_container(model, key)
            node[key] = default if default is not None else CommentedMap()
            created = tuple(loc) + (key,)
    elif mappings:
        if key not in node:
            existing = [str(k) for k in node]
            allowed = f"one of {', '.join(existing)}" if existing else "no keys (the mapping is empty)"
            raise _OverrideError(f"{_shown_path(shown_prefix, [*loc, key])}: no such key in the file"
                                 f"{_did_you_mean(key, existing)}; allowed: {allowed} (to add or remove keys give "
                                 f"the whole mapping, {shown_prefix}{'.'.join(before) or key}={{...}})")
        child_types = [t for tp in mappings for t in _element_types(tp, key)]
    elif types:
        raise _OverrideError(f"{here}: holds {_types_word(types)}, which has no field {key!r}")
    else:  # beyond what the schema describes
        child_types = []
        if not last and key not in node:
            node[key] = CommentedMap()
            created = tuple(loc) + (key,)
    return child_types, created


def _container_child(node: dict, key: str, child_types: list[Any], next_key: str, upto: tuple[str, ...], loc: list,
                     shown_prefix: str) -> tuple[Any, tuple | None]:
    """The mapping or list under ``node[key]`` (at ``loc``) to descend into, and the section created for it.

    An empty value the schema gives a container type becomes an empty one; any other value that is not
    a container cannot hold ``next_key`` (``upto``: the keys up to ``key``).
    """
    child = node[key]
    if isinstance(child, (dict, list)):
        return child, None
    containers = [t for t in child_types if _is_model(t) or typing.get_origin(t) in (dict, list, tuple)]
    if child is None and containers:
        node[key] = child = CommentedMap() if not any(typing.get_origin(t) in (list, tuple)
                                                      for t in containers) else CommentedSeq()
        return child, tuple(loc)
    shown = f"holds {_short(child)}" if child is not None else "is empty"
    kind = ("; a catalog key cannot be changed field by field" if key in ("motor", "gearhead")
            and isinstance(child, str) else "")
    raise _OverrideError(f"{_shown_path(shown_prefix, loc)}: {shown}, which has no field {next_key!r}{kind}; "
                         f"allowed: replace the whole value, {shown_prefix}{'.'.join(upto)}=...")


