"""YAML reading with line numbers, bounded: nesting depth, alias expansion, file size and integer size.

A plain number written with underscores (``1_0``, which the YAML reader takes as 10) is refused.

Alias expansion (``&anchor`` / ``*alias``) beyond :data:`MAX_YAML_VALUES` values, nesting deeper than
:data:`MAX_YAML_DEPTH` levels and files larger than :data:`MAX_YAML_BYTES` are refused with the file
and line, before anything is expanded or recursed into. Also the small helpers every loader of
the spec layer uses to name locations and values in its messages.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any, Callable

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import YAMLError
from ruamel.yaml.events import AliasEvent, ScalarEvent

from biped_ocp.errors import SpecError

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
#: A plain number with digit-group underscores, which the YAML reader takes as a number (1_0 is 10).
_UNDERSCORED_RE = re.compile(r"[-+]?[0-9][0-9_]*(\.[0-9_]*)?([eE][-+]?[0-9_]+)?")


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
            if event.style is None and "_" in value and _UNDERSCORED_RE.fullmatch(value):
                raise SpecError([f"{self.where(line)}: value {value!r}: a number with '_' in it (YAML reads 1_0 as "
                                 "10); allowed: a plain number such as 10 or 0.5, or a quoted string"])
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


def dump_yaml(data) -> str:
    """Plain data (dicts, lists, numbers, strings) as block-style YAML text, keys in their order."""
    yaml = YAML()  # round trip: keys in their insertion order
    yaml.default_flow_style = False
    yaml.allow_unicode = True
    buf = io.StringIO()
    yaml.dump(data, buf)
    return buf.getvalue()
