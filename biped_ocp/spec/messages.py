"""Validation errors as messages: file:line or override, field path, value, what is allowed, "did you mean"."""

from __future__ import annotations

import difflib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from biped_ocp.spec.base import FieldProblems
from biped_ocp.spec.yaml_io import _line_of, _plain, _short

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
        return f"allowed: {what} {op} {bound}{_unit(loc)}{_range_text(root, loc)}"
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


_BOUND_OPS = (("gt", "<"), ("ge", "<="), ("lt", "<"), ("le", "<="))


def _bounds_of(tp: Any) -> dict[str, Any]:
    """The ``gt``/``ge``/``lt``/``le`` constraints of a (possibly Annotated or Optional) type."""
    out: dict[str, Any] = {}
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        for meta in typing.get_args(tp)[1:]:
            for item in [meta, *getattr(meta, "metadata", ())]:
                for name, _ in _BOUND_OPS:
                    if getattr(item, name, None) is not None:
                        out[name] = getattr(item, name)
        return out
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        for a in typing.get_args(tp):
            out.update(_bounds_of(a))
    return out


def _field_bounds(root: type[BaseModel], loc: tuple) -> dict[str, Any]:
    """Lower and upper bounds of the number at ``loc`` (empty when unknown)."""
    if not loc:
        return {}
    key, parent = loc[-1], loc[:-1]
    model = _model_at(root, parent)
    if isinstance(key, str) and model is not None and key in model.model_fields:
        info = model.model_fields[key]
        bounds = _bounds_of(info.annotation)
        for item in info.metadata:
            for name, _ in _BOUND_OPS:
                if getattr(item, name, None) is not None:
                    bounds[name] = getattr(item, name)
        return bounds
    if len(parent) >= 1:  # an item of a dict or list field: the item type's bounds
        model = _model_at(root, parent[:-1])
        field = parent[-1]
        if model is not None and isinstance(field, str) and field in model.model_fields:
            ann = model.model_fields[field].annotation
            for tp in _unwrap(ann):
                args = typing.get_args(tp)
                origin = typing.get_origin(tp)
                if origin in (list, dict) and args:
                    return _bounds_of(args[-1])
                if origin is tuple and args and isinstance(key, int):
                    return _bounds_of(args[key] if key < len(args) and args[-1] is not Ellipsis else args[0])
    return {}


def _range_text(root: type[BaseModel], loc: tuple) -> str:
    """`` (range 0.01 <= x <= 100)`` when the field has both a lower and an upper bound."""
    bounds = _field_bounds(root, loc)
    lower = next(((bounds[k], op) for k, op in _BOUND_OPS[:2] if k in bounds), None)
    upper = next(((bounds[k], op) for k, op in _BOUND_OPS[2:] if k in bounds), None)
    if lower is None or upper is None:
        return ""
    return f" (range {lower[0]:g} {lower[1]} x {upper[1]} {upper[0]:g}{_unit(loc)})"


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


_TAGS = {"hopping", "running", "cylinder", "box", "inertial"}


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


def _union_member_locations(errors: list[dict], plain: Any) -> set[tuple]:
    """Locations with an error further down (inside one member of a union such as ``str | MotorParameters``).

    A wrong-type error at such a location is the other member's ("allowed: a string" for a
    mapping of motor parameters with one bad field) and says nothing the deeper errors do not.
    """
    out: set[tuple] = set()
    for err in errors:
        loc = _clean_loc(tuple(err["loc"]), data=plain)
        out.update(loc[:k] for k in range(len(loc)))
    return out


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
    errors = exc.errors(include_url=False)
    deeper = _union_member_locations(errors, plain)
    for err in errors:
        raw = tuple(err["loc"])
        loc = _clean_loc(raw, data=plain)
        if skip is not None and loc[: len(skip)] == skip:
            continue
        kind = err["type"]
        if kind in _TYPE_WORDS and loc in deeper:
            continue  # the value has the other member's type of a union (a mapping for str | model): its errors say why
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


