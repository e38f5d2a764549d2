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

import copy
import difflib
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from pydantic import BaseModel, ValidationError
from pydantic_core import PydanticUndefined
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import YAMLError
from ruamel.yaml.events import AliasEvent, ScalarEvent

from biped_ocp.errors import SpecError
from biped_ocp.spec.base import FieldProblems
from biped_ocp.spec.problem import MAX_NAME_BYTES, Problem, folder_name_problem
from biped_ocp.spec.robot_schema import RobotDescription

#: Deepest nesting of mappings and lists in a YAML file. The deepest path of the schema is 6
#: levels (``robot.links[0].shape.center_m[0]`` inside a problem); 32 leaves room for any sane file
#: and stays far below Python's recursion limit (the YAML composer and the validation recurse about
#: three frames per level; 500 levels raised RecursionError).
MAX_YAML_DEPTH = 32
#: Most values (scalars, mappings and lists) a YAML file may hold once its aliases are expanded.
#: The shipped problem and robot files hold about 300 each; nine nested aliases of nine items
#: each ("billion laughs") expand to 1e9 and hung the loader.
MAX_YAML_VALUES = 100_000
#: Largest YAML file read [bytes]: about 1000x the largest shipped problem or robot file.
MAX_YAML_BYTES = 4 * 1024 * 1024
#: Longest plain integer in a YAML file [digits] (Python refuses to convert more than 4300).
MAX_INT_DIGITS = 4000

_INT_RE = re.compile(r"[-+]?[0-9][0-9_]*")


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
    """

    problem: Problem
    path: Path
    overrides: tuple[str, ...] = ()
    locator: Any = field(default=None, compare=False, repr=False)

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
        p = Path(relative).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)


# --------------------------------------------------------------------------------------------
# YAML with line numbers, bounded


class _BoundedComposer(Composer):
    """The YAML composer, refusing deep nesting, alias bombs, recursive aliases and huge integers.

    It counts, while composing (before anything is expanded or recursed into further), how many
    values the document would hold with every alias expanded: each anchored node's expanded size
    is counted once and added at every use of its alias.
    """

    where: Callable[[int | None], str] = staticmethod(lambda line: f"line {line}")

    def __init__(self, loader: Any = None):
        super().__init__(loader=loader)
        self.warn_double_anchors = False  # a reused anchor name is valid YAML (the later one counts)
        self._open: list[str | None] = []  # anchors of the collections being composed (None: no anchor)
        self._sizes: dict[str, int] = {}  # anchor -> values once expanded
        self._total = 0

    def _count(self, n: int, line: int, alias: str | None = None) -> None:
        self._total += n
        if self._total > MAX_YAML_VALUES:
            why = f" once the alias *{alias} is expanded" if alias is not None else ""
            raise SpecError([f"{self.where(line)}: the YAML holds more than {MAX_YAML_VALUES} values{why}; allowed: at "
                             f"most {MAX_YAML_VALUES} values, aliases counted as often as they are used"])

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.parser.peek_event()
        line = event.start_mark.line + 1 if event.start_mark is not None else None
        if isinstance(event, AliasEvent):
            if event.anchor in self._open:
                raise SpecError([f"{self.where(line)}: the alias *{event.anchor} refers to a mapping or list that "
                                 "contains it (a recursive structure); allowed: aliases of complete values"])
            self._count(self._sizes.get(event.anchor, 1), line, event.anchor)  # undefined: the composer's error
            return super().compose_node(parent, index)
        if isinstance(event, ScalarEvent):
            value = event.value
            if event.style is None and len(value) > MAX_INT_DIGITS and _INT_RE.fullmatch(value):
                raise SpecError([f"{self.where(line)}: an integer of {len(value)} digits; allowed: a number of at most "
                                 f"{MAX_INT_DIGITS} digits"])
            self._count(1, line)
            if event.anchor is not None:
                self._sizes[event.anchor] = 1
            return super().compose_node(parent, index)
        if len(self._open) >= MAX_YAML_DEPTH:
            raise SpecError([f"{self.where(line)}: the YAML nests mappings and lists more than {MAX_YAML_DEPTH} levels "
                             f"deep; allowed: at most {MAX_YAML_DEPTH} levels (a problem file needs 6)"])
        before = self._total
        self._count(1, line)
        self._open.append(event.anchor)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._open.pop()
        if event.anchor is not None:
            self._sizes[event.anchor] = self._total - before
        return node


def _locate_bad_scalar(text: str) -> int | None:
    """Line of the first plain scalar that cannot be constructed on its own (e.g. a date 2021-13-45)."""
    try:
        for event in YAML(typ="rt").parse(text):
            if isinstance(event, ScalarEvent) and event.style is None:
                try:
                    YAML(typ="rt").load(event.value)
                except Exception:  # noqa: BLE001 - whatever ruamel raises for it
                    return event.start_mark.line + 1
    except YAMLError:
        return None
    return None


def _parse_yaml(text: str, where: Callable[[int | None], str]) -> Any:
    """Parse YAML text within the bounds; ``where(line)`` names the source in messages."""
    yaml = YAML(typ="rt")
    yaml.Composer = type("Composer", (_BoundedComposer,), {"where": staticmethod(where)})
    try:
        return yaml.load(text)
    except YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError([f"{where(mark.line + 1 if mark is not None else None)}: not valid YAML: {what}"]) from None
    except SpecError:
        raise
    except Exception as exc:  # noqa: BLE001 - ruamel's constructor on a scalar it cannot read (a bad date, "-_")
        raise SpecError([f"{where(_locate_bad_scalar(text))}: not valid YAML: cannot read a value "
                         f"({type(exc).__name__}: {exc})"]) from None
    except RecursionError:  # pragma: no cover - the depth bound above prevents it
        raise SpecError([f"{where(None)}: the YAML nests too deeply; allowed: at most {MAX_YAML_DEPTH} "
                         "levels"]) from None


def _read_yaml(path: Path) -> Any:
    """Read a YAML file that must hold a mapping (the line of every node is kept)."""
    if not path.exists():
        raise SpecError([f"{path}: file not found"])
    if path.is_dir():
        raise SpecError([f"{path}: is a directory, not a YAML file"])
    size = path.stat().st_size
    if size > MAX_YAML_BYTES:
        raise SpecError([f"{path}: the file has {size} bytes; allowed: a YAML file of at most {MAX_YAML_BYTES} bytes"])
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError([f"{path}: not a text file ({exc.reason} at byte {exc.start}); expected YAML"]) from None
    data = _parse_yaml(text, lambda line: f"{path}:{line}" if line else f"{path}")
    if data is None:
        raise SpecError([f"{path}: the file is empty; expected a YAML mapping of problem fields"])
    if not isinstance(data, dict):
        raise SpecError([f"{path}:1: the top level must be a mapping of fields, got {_short(data)}"])
    return data


def _line_of(node: Any, loc: tuple) -> int | None:
    """1-based line of the deepest existing node along ``loc``."""
    line = None
    cur = node
    for key in loc:
        try:
            if isinstance(cur, CommentedMap) and key in cur:
                line = cur.lc.key(key)[0] + 1
                cur = cur[key]
            elif isinstance(cur, CommentedSeq) and isinstance(key, int) and 0 <= key < len(cur):
                line = cur.lc.item(key)[0] + 1
                cur = cur[key]
            else:
                break
        except (KeyError, AttributeError, TypeError, IndexError):
            break
    if line is None and isinstance(node, CommentedMap) and node.lc.line is not None:
        line = node.lc.line + 1
    return line


def _short(value: Any, limit: int = 60) -> str:
    if isinstance(value, dict):
        text = "{" + ", ".join(str(k) for k in list(value)[:6]) + ("..." if len(value) > 6 else "") + "}"
        return f"a mapping with keys {_clip(text, limit)}"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} items"
    text = repr(value)
    if isinstance(value, float) and len(text) > 10 and float(f"{value:g}") == value:
        text = f"{value:g}"  # 1e+12, not 1000000000000.0
    return _clip(text, limit)


def _clip(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _plain(value: Any) -> Any:
    """ruamel containers -> plain dict/list (pydantic validates these)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# --------------------------------------------------------------------------------------------
# Schema walking for "what is allowed"


def _unwrap(tp: Any) -> list[Any]:
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        out = []
        for a in typing.get_args(tp):
            out.extend(_unwrap(a))
        return out
    return [tp]


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """Schema model reached by following ``loc`` (for listing allowed keys)."""
    current: list[Any] = [root]
    for key in loc:
        nxt: list[Any] = []
        for tp in current:
            if _is_model(tp):
                if isinstance(key, str) and key in _TAGS and "kind" in tp.model_fields:
                    if tp.model_fields["kind"].default == key:  # discriminated-union tag
                        nxt.append(tp)
                elif isinstance(key, str) and key in tp.model_fields:
                    nxt.extend(_unwrap(tp.model_fields[key].annotation))
            else:
                nxt.extend(_element_types(tp, key))
        current = nxt
    models = [tp for tp in current if _is_model(tp)]
    # discriminated unions: which member the tag picks is not knowable here; use the first
    return models[0] if models else None


def _element_types(tp: Any, key: Any) -> list[Any]:
    """Types of item ``key`` of a list, tuple or dict type (empty for anything else)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is list and args:
        return _unwrap(args[0])
    if origin is tuple and args:
        if len(args) == 2 and args[1] is Ellipsis:
            return _unwrap(args[0])
        return _unwrap(args[key]) if isinstance(key, int) and 0 <= key < len(args) else []
    if origin is dict and len(args) == 2:
        return _unwrap(args[1])
    return []


_TYPE_WORDS = {
    "float_type": "a number",
    "int_type": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "dict_type": "a mapping",
    "list_type": "a list",
    "tuple_type": "a list",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
}


def _allowed(err: dict, root: type[BaseModel], loc: tuple) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    if kind == "extra_forbidden" and loc:
        model = _model_at(root, loc[:-1])
        if model is not None:
            names = list(model.model_fields)
            return f"unknown key{_did_you_mean(loc[-1], names)}; allowed keys here: {', '.join(names)}"
        return "unknown key"
    if kind == "missing":
        return "this required field is missing"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = ctx.get("gt", ctx.get("ge", ctx.get("lt", ctx.get("le"))))
        what = "an integer" if isinstance(err.get("input"), int) and isinstance(bound, int) else "a finite number"
        return f"allowed: {what} {op} {bound}{_unit(loc)}"
    if kind == "finite_number":
        return "allowed: a finite number (not NaN or infinity)"
    if kind in _TYPE_WORDS:
        return f"allowed: {_TYPE_WORDS[kind]}"
    if kind == "literal_error":
        return f"allowed: {ctx.get('expected')}"
    if kind == "union_tag_invalid" or kind == "union_tag_not_found":
        tags = ctx.get("expected_tags", "one of the known kinds")
        return f"allowed: {tags} for the field {ctx.get('discriminator', '')}"
    return f"allowed: {err['msg'].replace('Value error, ', '')}"


#: Units named by key suffixes (the schema's convention), for "allowed: ... >= 0.05 s".
_UNITS = {"_s": "s", "_hz": "Hz", "_kg": "kg", "_m": "m", "_v": "V", "_a": "A", "_c": "C", "_deg": "deg",
          "_ohm": "ohm", "_h": "H", "_rpm": "rpm", "_nm_per_rad": "N m/rad", "_kg_m2": "kg m^2",
          "_m_per_s": "m/s", "_s_per_m": "s/m", "_n_per_m": "N/m", "_nm_per_a": "N m/A",
          "_nm_s_per_rad": "N m s/rad", "_v_s_per_rad": "V s/rad", "_n_per_m_pow": "N/m^n"}


def _unit(loc: tuple) -> str:
    key = next((k for k in reversed(loc) if isinstance(k, str)), "")
    for suffix, unit in sorted(_UNITS.items(), key=lambda kv: -len(kv[0])):
        if key.endswith(suffix):
            return f" {unit}"
    return ""


def _did_you_mean(key: Any, names: list[str]) -> str:
    close = difflib.get_close_matches(str(key), [str(n) for n in names], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _format_loc(loc: tuple) -> str:
    parts: list[str] = []
    for key in loc:
        if isinstance(key, int) and not isinstance(key, bool):
            parts.append(f"[{key}]")
        else:
            parts.append(("." if parts else "") + str(key))
    return "".join(parts) or "(top level)"


_TAGS = {"hopping", "running", "cylinder", "box"}


def _is_tag(key: Any, previous: Any, keep_tags: bool) -> bool:
    """Whether a location element is one of pydantic's union-member tags rather than a key of the input."""
    if key in _TAGS and previous in ("reference", "shape"):
        return not keep_tags
    return isinstance(key, str) and (key[:1].isupper() or key in ("str", "float", "int", "bool")
                                     or "[" in key or key.startswith("function-"))


def _clean_loc(loc: tuple, keep_tags: bool = False, data: Any = None) -> tuple:
    """Drop pydantic's union-member tags (``float``, ``MotorParameters``, ``hopping``...) from a location.

    With ``data`` (the validated input), an element that is a key or index of the input at its
    place is always kept, whatever it looks like (a user's key ``Hip`` or ``a[``).
    """
    out: list = []
    cur = data
    for key in loc:
        present = False
        if isinstance(cur, dict):
            present = key in cur
        elif isinstance(cur, list):
            present = isinstance(key, int) and 0 <= key < len(cur)
        if present:
            out.append(key)
            cur = cur[key]
            continue
        if _is_tag(key, out[-1] if out else None, keep_tags):
            continue
        out.append(key)
        cur = None
    return tuple(out)


@dataclass(frozen=True)
class _Source:
    """Where the values of one validated document came from.

    Attributes
    ----------
    path : Path
        The file.
    data : Any
        Its YAML (ruamel nodes with line numbers), overrides applied.
    overrides : dict
        Location set by each override -> the override's text.
    override_prefix : tuple
        Prefix of the document's locations in override paths (``("robot",)`` for a robot file).
    """

    path: Path
    data: Any
    overrides: dict[tuple, str]
    override_prefix: tuple = ()

    def override_at(self, loc: tuple) -> str | None:
        """The override that set the value at ``loc`` or a value containing it."""
        for key, text in self.overrides.items():
            if loc[: len(key)] == key:
                return text
        return None

    def where(self, loc: tuple, context: tuple | None = None) -> str:
        """``file:line`` of ``loc``, or the override that set it.

        ``context`` is the location of the section a cross-field check looked at (default
        ``loc``): an override inside it is named after the file line.
        """
        text = self.override_at(loc)
        if text is not None:
            return f"command-line override {text!r}"
        line = _line_of(self.data, loc)
        at = f"{self.path}:{line}" if line else f"{self.path}"
        context = loc if context is None else context
        for key, text in self.overrides.items():
            if context and key[: len(context)] == context:
                return f"{at} (with command-line override {text!r})"
        return at

    def shown(self, loc: tuple) -> str:
        """Field path as written: with ``override_prefix`` where an override set it."""
        return _format_loc(self.override_prefix + loc if self.override_at(loc) is not None else loc)


def _errors_to_messages(exc: ValidationError, data: Any, path: Path, root: type[BaseModel], prefix: tuple = (),
                        overrides: dict[tuple, str] | None = None, skip: tuple | None = None,
                        override_prefix: tuple = ()) -> list[str]:
    """One message per validation error: where (file:line or override), field path, value, what is allowed.

    Errors at or below the location ``skip`` are left out.
    """
    source = _Source(path, data, dict(overrides or {}), override_prefix)
    plain = _plain(data)

    def show(loc: tuple) -> str:
        return _format_loc(prefix + loc) if prefix else source.shown(loc)

    messages = []
    seen = set()
    for err in exc.errors(include_url=False):
        raw = tuple(err["loc"])
        loc = _clean_loc(raw, data=plain)
        if skip is not None and loc[: len(skip)] == skip:
            continue
        kind = err["type"]
        located = (err.get("ctx") or {}).get("error")
        if kind == "value_error" and isinstance(located, FieldProblems):
            for sub, text in located.items:
                if (loc + sub, text) not in seen:
                    seen.add((loc + sub, text))
                    messages.append(f"{source.where(loc + sub, context=loc)}: {show(loc + sub)}: {text}")
            continue
        full = prefix + loc
        if (full, kind) in seen:
            continue
        seen.add((full, kind))
        value = "" if kind == "missing" else f" value {_short(err.get('input'))}:"
        if kind == "value_error":
            reason = err["msg"].replace("Value error, ", "")
        else:
            reason = _allowed(err, root, _clean_loc(raw, keep_tags=True, data=plain))
        messages.append(f"{source.where(loc)}: {show(loc)}:{value} {reason}")
    return messages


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

    def path(upto: list) -> str:
        return shown_prefix + (_format_loc(tuple(upto)) if upto else "(top level)")

    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        here = path(loc)
        if isinstance(node, list):
            if not re.fullmatch(r"[0-9]+", key):
                whole = f"{shown_prefix}{'.'.join(keys[:i])}=[...]"
                raise _OverrideError(f"{here}: is a list of {len(node)} items, so {key!r} is not a field; allowed: "
                                     f"an index 0..{len(node) - 1}" if node else
                                     f"{here}: is an empty list; allowed: give the whole list, {whole}")
            index = int(key)
            if index >= len(node):
                allowed = f"an index 0..{len(node) - 1}" if node else "no index (the list is empty)"
                raise _OverrideError(f"{here}: index {index} is out of range, the list has {len(node)} items; "
                                     f"allowed: {allowed}, or the whole list, {shown_prefix}{'.'.join(keys[:i])}=[...]")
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
        models = _pick_models(types, node)
        mappings = [tp for tp in types if typing.get_origin(tp) is dict]
        if models:
            fields = list(dict.fromkeys(f for m in models for f in m.model_fields))
            if key not in fields:
                raise _OverrideError(f"{path([*loc, key])}: unknown field{_did_you_mean(key, fields)}; allowed "
                                     f"fields here: {', '.join(fields)}")
            model = next(m for m in models if key in m.model_fields)
            child_types = _unwrap(model.model_fields[key].annotation)
            if not last and key not in node:
                default = _default_container(model, key)
                node[key] = default if default is not None else CommentedMap()
                created = created or tuple(loc) + (key,)
        elif mappings:
            if key not in node:
                existing = [str(k) for k in node]
                allowed = f"one of {', '.join(existing)}" if existing else "no keys (the mapping is empty)"
                raise _OverrideError(f"{path([*loc, key])}: no such key in the file{_did_you_mean(key, existing)}; "
                                     f"allowed: {allowed} (to add or remove keys give the whole mapping, "
                                     f"{shown_prefix}{'.'.join(keys[:i]) or key}={{...}})")
            child_types = [t for tp in mappings for t in _element_types(tp, key)]
        elif types:
            raise _OverrideError(f"{here}: holds {_types_word(types)}, which has no field {key!r}")
        else:  # beyond what the schema describes
            child_types = []
            if not last and key not in node:
                node[key] = CommentedMap()
                created = created or tuple(loc) + (key,)
        loc.append(key)
        if last:
            node[key] = value
            break
        child = node[key]
        if not isinstance(child, (dict, list)):
            containers = [t for t in child_types if _is_model(t) or typing.get_origin(t) in (dict, list, tuple)]
            if child is None and containers:
                node[key] = child = CommentedMap() if not any(typing.get_origin(t) in (list, tuple)
                                                              for t in containers) else CommentedSeq()
                created = created or tuple(loc)
            else:
                shown = f"holds {_short(child)}" if child is not None else "is empty"
                kind = ("; a catalog key cannot be changed field by field" if key in ("motor", "gearhead")
                        and isinstance(child, str) else "")
                raise _OverrideError(f"{path(loc)}: {shown}, which has no field {keys[i + 1]!r}{kind}; allowed: "
                                     f"replace the whole value, {shown_prefix}{'.'.join(keys[:i + 1])}=...")
        node = child
        types = child_types
    return created or tuple(loc)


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
    for text, keys, value in overrides:
        try:
            locs[_apply_override(data, keys, value, text, RobotDescription, shown_prefix="robot.")] = text
        except _OverrideError as exc:
            problems.append(f"command-line override {text!r}: {exc.message}")
    source = _Source(path, data, locs, ("robot",))
    if problems:
        return None, problems, source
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
    parsed = []
    for text in overrides:
        try:
            parsed.append((text, *parse_override(text)))
        except SpecError as exc:
            problems.extend(exc.problems)
    override_locs: dict[tuple, str] = {}
    if parsed:
        _unshare(data)
    into_robot = []
    for text, keys, value in parsed:  # the problem's own fields (and robot=<file>) first
        if keys[0] == "robot" and len(keys) > 1:
            into_robot.append((text, keys, value))
            continue
        try:
            override_locs[_apply_override(data, keys, value, text)] = text
        except _OverrideError as exc:
            problems.append(f"command-line override {text!r}: {exc.message}")
    robot_ref = data.get("robot")
    robot_file_overrides = []
    for text, keys, value in into_robot:
        if isinstance(robot_ref, str):
            robot_file_overrides.append((text, keys[1:], value))
            continue
        try:
            override_locs[_apply_override(data, keys, value, text)] = text
        except _OverrideError as exc:
            problems.append(f"command-line override {text!r}: {exc.message}")

    plain = _plain(data)
    robot_source: _Source | None = None  # set when the robot comes from its own file
    robot_failed = False
    if isinstance(robot_ref, str):
        robot_path = Path(robot_ref).expanduser()
        robot_path = robot_path if robot_path.is_absolute() else path.parent / robot_path
        if not robot_path.is_file():
            what = "is a directory" if robot_path.is_dir() else "not found"
            problems.append(f"{_Source(path, data, override_locs).where(('robot',))}: robot: value {robot_ref!r}: "
                            f"robot file {what} at {robot_path}; allowed: a path (relative to the problem file) to a "
                            "robot YAML, or an inline mapping")
            robot_failed = True
        else:
            robot, robot_problems, robot_source = _load_robot(robot_path, robot_file_overrides)
            if robot is None:
                problems.extend(robot_problems)
                robot_failed = True
            else:
                plain["robot"] = robot
    if robot_failed:
        plain.pop("robot", None)
    if not plain.get("name"):
        plain["name"] = default_name(path.stem)
    try:
        problem = Problem.model_validate(plain)
    except ValidationError as exc:
        # if the robot file failed, its own problems are listed already; "robot is missing" would be noise
        problems.extend(_errors_to_messages(exc, data, path, Problem, overrides=override_locs,
                                            skip=("robot",) if robot_failed else None))
        raise SpecError(problems) from None
    if problems:
        raise SpecError(problems)
    source = _Source(path, data, override_locs)

    def locate(loc: tuple) -> str:
        if loc[:1] == ("robot",) and robot_source is not None:
            return robot_source.where(loc[1:])
        return source.where(loc)

    loaded = LoadedProblem(problem=problem, path=path, overrides=tuple(overrides), locator=locate)
    cross = cross_field_problems(loaded)
    if cross:
        raise loaded.located(cross)
    return loaded
