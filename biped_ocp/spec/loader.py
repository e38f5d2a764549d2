"""Load problem and robot YAML files into validated, frozen objects.

Every problem is reported at once, each as one paragraph naming the file, the line, the field
path, the bad value and what is allowed. ``key=value`` overrides apply before validation.
"""

from __future__ import annotations

import difflib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import YAMLError

from biped_ocp.errors import SpecError
from biped_ocp.spec.problem import Problem
from biped_ocp.spec.robot_schema import RobotDescription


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
        The ``key=value`` overrides applied.
    """

    problem: Problem
    path: Path
    overrides: tuple[str, ...] = ()

    @property
    def base_dir(self) -> Path:
        """Directory relative paths of the problem are resolved against."""
        return self.path.parent

    def resolve(self, relative: str) -> Path:
        """Resolve a path written in the problem file."""
        p = Path(relative).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)


# --------------------------------------------------------------------------------------------
# YAML with line numbers


def _read_yaml(path: Path) -> Any:
    if not path.exists():
        raise SpecError([f"{path}: file not found"])
    if path.is_dir():
        raise SpecError([f"{path}: is a directory, not a YAML file"])
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError([f"{path}: not a text file ({exc.reason} at byte {exc.start}); expected YAML"]) from None
    yaml = YAML(typ="rt")
    try:
        data = yaml.load(text)
    except YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else f"{path}"
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError([f"{where}: not valid YAML: {what}"]) from None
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
        except (KeyError, AttributeError, TypeError):
            break
    if line is None and isinstance(node, CommentedMap) and node.lc.line is not None:
        line = node.lc.line + 1
    return line


def _short(value: Any, limit: int = 60) -> str:
    if isinstance(value, dict):
        text = "{" + ", ".join(str(k) for k in list(value)[:6]) + ("..." if len(value) > 6 else "") + "}"
        return f"a mapping with keys {text}"
    if isinstance(value, list):
        return f"a list of {len(value)} items"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _plain(value: Any) -> Any:
    """ruamel containers -> plain dict/list (pydantic validates these)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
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


def _model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """Schema model reached by following ``loc`` (for listing allowed keys)."""
    current: list[Any] = [root]
    for key in loc:
        nxt: list[Any] = []
        for tp in current:
            if isinstance(tp, type) and issubclass(tp, BaseModel):
                if isinstance(key, str) and key in _TAGS and "kind" in tp.model_fields:
                    if tp.model_fields["kind"].default == key:  # discriminated-union tag
                        nxt.append(tp)
                elif isinstance(key, str) and key in tp.model_fields:
                    nxt.extend(_unwrap(tp.model_fields[key].annotation))
            else:
                origin = typing.get_origin(tp)
                args = typing.get_args(tp)
                if origin in (list, tuple) and args:
                    nxt.extend(_unwrap(args[0]))
                elif origin is dict and len(args) == 2:
                    nxt.extend(_unwrap(args[1]))
        current = nxt
    models = [tp for tp in current if isinstance(tp, type) and issubclass(tp, BaseModel)]
    if len(models) > 1:
        # discriminated unions: pick the one whose tag matches is not knowable here; use the first
        return models[0]
    return models[0] if models else None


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
    if kind == "extra_forbidden":
        model = _model_at(root, loc[:-1])
        if model is not None:
            names = list(model.model_fields)
            close = difflib.get_close_matches(str(loc[-1]), names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            return f"unknown key{hint}; allowed keys here: {', '.join(names)}"
        return "unknown key"
    if kind == "missing":
        return "this required field is missing"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = ctx.get("gt", ctx.get("ge", ctx.get("lt", ctx.get("le"))))
        return f"allowed: a finite number {op} {bound}"
    if kind == "finite_number":
        return "allowed: a finite number (not NaN or infinity)"
    if kind in _TYPE_WORDS:
        return f"allowed: {_TYPE_WORDS[kind]}"
    if kind == "literal_error":
        return f"allowed: {ctx.get('expected')}"
    if kind == "union_tag_invalid" or kind == "union_tag_not_found":
        return f"allowed: {ctx.get('expected_tags', 'one of the known kinds')} for the field {ctx.get('discriminator', '')}"
    return f"allowed: {err['msg'].replace('Value error, ', '')}"


def _format_loc(loc: tuple) -> str:
    parts: list[str] = []
    for key in loc:
        if isinstance(key, int):
            parts.append(f"[{key}]")
        else:
            parts.append(("." if parts else "") + str(key))
    return "".join(parts) or "(top level)"


_TAGS = {"hopping", "running", "cylinder", "box"}


def _clean_loc(loc: tuple, keep_tags: bool = False) -> tuple:
    """Drop pydantic's union-member tags (``float``, ``MotorParameters``, ``hopping``...) from a location."""
    out: list = []
    for key in loc:
        if not keep_tags and key in _TAGS and out and out[-1] in ("reference", "shape"):
            continue
        if isinstance(key, str) and (key[:1].isupper() or key in ("str", "float", "int", "bool")):
            continue
        if isinstance(key, str) and ("[" in key or key.startswith("function-")):
            continue
        out.append(key)
    return tuple(out)


def _errors_to_messages(exc: ValidationError, data: Any, path: Path, root: type[BaseModel], prefix: tuple = (),
                        overrides: dict[tuple, str] | None = None) -> list[str]:
    messages = []
    seen = set()
    for err in exc.errors(include_url=False):
        raw = tuple(err["loc"])
        loc = _clean_loc(raw)
        full = prefix + loc
        if (full, err["type"]) in seen:
            continue
        seen.add((full, err["type"]))
        where = _where(path, data, loc, overrides, full)
        kind = err["type"]
        value = "" if kind == "missing" else f" value {_short(err.get('input'))}:"
        if kind == "value_error":
            reason = err["msg"].replace("Value error, ", "")
        else:
            reason = _allowed(err, root, _clean_loc(raw, keep_tags=True))
        messages.append(f"{where}: {_format_loc(full)}:{value} {reason}")
    return messages


def _where(path: Path, data: Any, loc: tuple, overrides: dict[tuple, str] | None, full: tuple) -> str:
    if overrides:
        for key, text in overrides.items():
            if full[: len(key)] == key:
                return f"command-line override {text!r}"
    line = _line_of(data, loc)
    return f"{path}:{line}" if line else f"{path}"


# --------------------------------------------------------------------------------------------
# Overrides


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """Split ``a.b.c=value`` into the key path and the YAML-parsed value."""
    if "=" not in text:
        raise SpecError([f"command-line override {text!r}: expected key=value, e.g. pipeline.duration_s=2.0"])
    key, raw = text.split("=", 1)
    keys = tuple(k for k in key.strip().split("."))
    if not key.strip() or any(not k for k in keys):
        raise SpecError([f"command-line override {text!r}: empty field name in {key!r}"])
    try:
        value = YAML(typ="safe").load(raw) if raw.strip() else ""
    except YAMLError:
        value = raw
    return keys, value


def _apply_override(data: CommentedMap, keys: tuple[str, ...], value: Any, text: str) -> None:
    node = data
    for i, key in enumerate(keys[:-1]):
        if isinstance(node, list):
            try:
                node = node[int(key)]
                continue
            except (ValueError, IndexError):
                raise SpecError([f"command-line override {text!r}: {'.'.join(keys[:i + 1])} is a list; use an index 0..{len(node) - 1}"]) from None
        if key not in node or not isinstance(node[key], (dict, list)):
            node[key] = CommentedMap()
        node = node[key]
    if isinstance(node, list):
        try:
            node[int(keys[-1])] = value
        except (ValueError, IndexError):
            raise SpecError([f"command-line override {text!r}: bad list index {keys[-1]!r}"]) from None
    else:
        node[keys[-1]] = value


# --------------------------------------------------------------------------------------------
# Public API


def load_robot(path: str | Path) -> RobotDescription:
    """Load and validate a robot description file.

    Raises
    ------
    SpecError
        With every problem of the file, one paragraph each.
    """
    path = Path(path)
    data = _read_yaml(path)
    try:
        return RobotDescription.model_validate(_plain(data))
    except ValidationError as exc:
        raise SpecError(_errors_to_messages(exc, data, path, RobotDescription)) from None


def load_problem(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> LoadedProblem:
    """Load, override and validate a problem file, then run the cross-field checks.

    Parameters
    ----------
    path : str or Path
        The problem YAML file.
    overrides : list of str
        ``key=value`` strings, e.g. ``pipeline.duration_s=0.64``.

    Returns
    -------
    LoadedProblem

    Raises
    ------
    SpecError
        Listing every problem found, each naming file, line, field path, value and what is allowed.
    """
    from biped_ocp.spec.checks import cross_field_problems

    path = Path(path)
    data = _read_yaml(path)
    override_locs: dict[tuple, str] = {}
    for text in overrides:
        keys, value = parse_override(text)
        _apply_override(data, keys, value, text)
        override_locs[keys] = text

    problems: list[str] = []
    plain = _plain(data)
    robot_ref = plain.get("robot")
    if isinstance(robot_ref, str):
        robot_path = (path.parent / robot_ref) if not Path(robot_ref).is_absolute() else Path(robot_ref)
        if not robot_path.exists():
            line = _line_of(data, ("robot",))
            problems.append(f"{path}:{line}: robot: value {robot_ref!r}: robot file not found at {robot_path}; "
                            "allowed: a path (relative to the problem file) to a robot YAML, or an inline mapping")
            plain.pop("robot")
        else:
            try:
                plain["robot"] = load_robot(robot_path)
            except SpecError as exc:
                problems.extend(exc.problems)
                plain.pop("robot")
    if not plain.get("name"):
        plain["name"] = path.stem
    try:
        problem = Problem.model_validate(plain)
    except ValidationError as exc:
        msgs = _errors_to_messages(exc, data, path, Problem, overrides=override_locs)
        if "robot" not in plain and robot_ref is not None:
            msgs = [m for m in msgs if not m.split(": ", 2)[1].startswith("robot")]
        problems.extend(msgs)
        raise SpecError(problems) from None
    if problems:
        raise SpecError(problems)
    loaded = LoadedProblem(problem=problem, path=path, overrides=tuple(overrides))
    cross = cross_field_problems(loaded)
    if cross:
        msgs = [f"{_where(path, data, loc, override_locs, loc)}: {_format_loc(loc)}: {text}" for loc, text in cross]
        raise SpecError(msgs)
    return loaded
