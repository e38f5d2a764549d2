"""The curated catalog YAML form (``maxon_catalog.yaml``, ``curated_compat.yaml`` and user files of
that form): keys, provenance, order numbers, compatibility rules."""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import os
import re
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from biped_ocp.catalog.parsers import (
    YAML_MOTOR_KEYS,
    Requirement,
    _bad_value,
    _parse_number,
    _Raw,
    _Where,
)
from biped_ocp.catalog.records import (
    CATALOG_FILES,
)
from biped_ocp.errors import CatalogError

#: Curated YAML motor keys that duplicate an SI key above in other units or are documentation.
YAML_MOTOR_OTHER_KEYS = frozenset(
    {
        "overrides",
        "id",
        "kind",
        "family",
        "name",
        "order_number",
        "role",
        "no_load_speed_rpm",
        "nominal_speed_rpm",
        "speed_constant_rpm_per_v",
        "speed_torque_gradient_rpm_per_mnm",
        "max_speed_rpm",
        "diameter_m",
        "length_m",
        "provenance",
        "source",
        "confidence",
        "consistency_checks_pct",
        "consistency_flags",
        "notes",
        "commutation",
    }
)

#: Curated YAML gearhead key -> (field, requirement, required, unit)
YAML_GEARHEAD_KEYS: dict[str, tuple[str, Requirement, bool, str]] = {
    "reduction_absolute": ("ratio", "positive", False, "1"),
    "reduction_nominal": ("ratio_nominal", "positive", False, "1"),
    "max_efficiency": ("efficiency", "fraction", True, "1"),
    "backdrive_efficiency": ("backdrive_efficiency", "fraction", False, "1"),
    "max_continuous_torque_nm": ("max_continuous_torque", "positive", True, "N m"),
    "max_intermittent_torque_nm": ("max_intermittent_torque", "positive", True, "N m"),
    "mass_inertia_kg_m2": ("inertia", "nonnegative", True, "kg m^2"),
    "mass_kg": ("mass", "positive", False, "kg"),
    "max_continuous_input_speed_rad_per_s": ("max_input_speed", "positive", False, "rad/s"),
    "viscous_damping_nm_s_per_rad": ("viscous_damping", "nonnegative", False, "N m s/rad"),
    "average_backlash_no_load_deg": ("backlash_deg", "nonnegative", False, "deg"),
}
YAML_GEARHEAD_OTHER_KEYS = frozenset(
    {
        "overrides",
        "id",
        "kind",
        "family",
        "order_number",
        "reduction_absolute_fraction",
        "number_of_stages",
        "outer_diameter_m",
        "max_continuous_input_speed_rpm",
        "provenance",
        "source",
        "confidence",
        "type",
        "notes",
    }
)
YAML_TOP_KEYS = frozenset(
    {"description", "gearhead_family_note", "reference_drive", "sources", "motors", "gearheads", "compatibility"}
)
YAML_COMPAT_KEYS = frozenset({"families", "gearheads", "like", "source"})

#: Provenance keys of the curated YAML that describe an SI key by its non-SI twin.
_YAML_PROVENANCE_TWINS = {
    "no_load_speed_rad_per_s": "no_load_speed_rpm",
    "nominal_speed_rad_per_s": "nominal_speed_rpm",
    "speed_constant_rad_per_s_per_v": "speed_constant_rpm_per_v",
    "max_speed_rad_per_s": "max_speed_rpm",
    "max_continuous_input_speed_rad_per_s": "max_continuous_input_speed_rpm",
}


class _YamlLines:
    """Line numbers of list entries and their keys in a block-style catalog YAML.

    The safe loader of ruamel.yaml is used for speed (the round-trip loader is slower on the 400 kB
    curated file); line numbers for messages come from this light scan of the text, which understands
    the block layout of the curated file (``section:`` then ``- key: ...`` entries, keys indented by
    two spaces). Positions it cannot find are reported without a line number.
    """

    _entry = re.compile(r"^- ")
    _key = re.compile(r"^(?:- |  )([A-Za-z_][A-Za-z0-9_]*):")

    def __init__(self, text: str):
        self.entries: dict[str, list[dict[str, int]]] = {}
        self.top: dict[str, int] = {}
        section = None
        for number, line in enumerate(text.splitlines(), start=1):
            top = re.match(r"^([A-Za-z_][A-Za-z0-9_]*):", line)
            if top:
                section = top.group(1)
                self.top[section] = number
                self.entries.setdefault(section, [])
                continue
            if section is None:
                continue
            if self._entry.match(line):
                self.entries[section].append({"": number})
            match = self._key.match(line)
            if match and self.entries[section]:
                self.entries[section][-1].setdefault(match.group(1), number)

    def line(self, section: str, index: int | None = None, key: str = "") -> int | None:
        """Line of ``section[index].key`` (or of the entry, or of the section) if found."""
        if index is None:
            return self.top.get(section)
        entries = self.entries.get(section, [])
        if index >= len(entries):
            return None
        entry = entries[index]
        return entry.get(key, entry[""])


def _read_yaml(path: Path) -> tuple[Any, _YamlLines]:
    try:
        stat = path.stat()
    except FileNotFoundError:
        raise CatalogError(
            f"catalog file {path} does not exist; give the path of a catalog YAML (curated form), an "
            f"MGDB-format CSV or a catalog directory holding {', '.join(CATALOG_FILES)}."
        ) from None
    return _parse_yaml_cached(str(path), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=8)
def _parse_yaml_cached(name: str, mtime_ns: int, size: int) -> tuple[Any, _YamlLines]:
    """Parse a catalog YAML once per content version (the 400 kB curated file takes ~2 s)."""
    path = Path(name)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CatalogError(f"catalog file {path} cannot be read: {exc}.") from None
    cached = _parsed_cache_path(text)
    data = _read_parsed(cached)
    if data is not None:
        return data, _YamlLines(text)
    try:
        data = YAML(typ="safe", pure=True).load(text)
    except YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise CatalogError(f"catalog file {path}{where}: not valid YAML ({getattr(exc, 'problem', exc)}).") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise CatalogError(
            f"catalog file {path}, line 1: the top level must be a mapping with keys such as "
            f"{', '.join(sorted(YAML_TOP_KEYS))}."
        )
    _write_parsed(cached, data)
    return data, _YamlLines(text)


def _parsed_cache_path(text: str) -> Path:
    """Where the parse of a catalog YAML of this content is kept: ``$BIPED_OCP_CACHE`` (or
    ``~/.cache/biped_ocp``) ``/catalog/<sha256 of the text>.json``. The pure-Python YAML parser takes
    1-4 s on the 400 kB curated file; reading the JSON takes milliseconds."""
    root = os.environ.get("BIPED_OCP_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "biped_ocp")
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return Path(root) / "catalog" / f"yaml-{digest}.json"


def _read_parsed(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _write_parsed(path: Path, data: Any) -> None:
    """Keep the parse if JSON holds it exactly (plain mappings with string keys, lists, numbers, text);
    written atomically, skipped where the cache folder is not writable."""
    try:
        encoded = json.dumps(data, allow_nan=True)
        if json.loads(encoded) != data:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".partial")
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(encoded)
        os.replace(tmp, path)
    except (OSError, TypeError, ValueError):
        return


def _unknown_key_error(path: Path, line: int | None, key: str, allowed: Iterable[str], what: str) -> CatalogError:
    allowed = sorted(allowed)
    close = difflib.get_close_matches(key, allowed, n=3)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    at = f", line {line}" if line else ""
    return CatalogError(
        f"catalog file {path}{at}: unknown key {key!r} in {what}.{hint} Allowed keys: {', '.join(allowed)}."
    )


def _check_keys(
    path: Path, lines: _YamlLines, section: str, index: int, entry: Mapping[str, Any], allowed: frozenset[str]
) -> None:
    for key in entry:
        if key not in allowed:
            raise _unknown_key_error(
                path, lines.line(section, index, str(key)), str(key), allowed, f"{section} entry {index + 1}"
            )


def _yaml_provenance(entry: Mapping[str, Any], yaml_key: str, fallback: str) -> str:
    prov = entry.get("provenance") or {}
    if not isinstance(prov, Mapping):
        return fallback
    for name in (yaml_key, _YAML_PROVENANCE_TWINS.get(yaml_key, "")):
        if name and name in prov:
            return str(prov[name])
    return str(prov.get("all", fallback))


_ORDER_TOKEN = re.compile(r"[A-Za-z0-9][A-Za-z0-9-]*")
_ORDER_NUMBER = re.compile(r"\b\d{6}\b")


def _split_order_number(text: str) -> tuple[str, list[str]]:
    """Primary order number and every order number written in a curated ``order_number`` text.

    ``"310007 (same 24 V winding sold as 268214)"`` -> ``("310007", ["310007", "268214"])``;
    ``"unknown (30 V winding)"`` -> ``("", [])``.
    """
    text = text.strip()
    first = _ORDER_TOKEN.match(text)
    primary = first.group(0) if first and any(ch.isdigit() for ch in first.group(0)) else ""
    numbers = [primary] if primary else []
    numbers += [n for n in _ORDER_NUMBER.findall(text) if n not in numbers]
    return primary, numbers


def _yaml_text(entry: Mapping[str, Any], key: str) -> str:
    value = entry.get(key)
    return "" if value is None else str(value)


def _parse_yaml_motor(path: Path, lines: _YamlLines, index: int, entry: Any, origin: str) -> _Raw:
    if not isinstance(entry, Mapping):
        raise CatalogError(
            f"catalog file {path}, line {lines.line('motors', index)}: motors entry {index + 1} must be a mapping."
        )
    _check_keys(path, lines, "motors", index, entry, frozenset(YAML_MOTOR_KEYS) | YAML_MOTOR_OTHER_KEYS)
    key = _yaml_text(entry, "id").strip()
    if not key:
        raise _bad_value(
            _Where(str(path), lines.line("motors", index), "id", f"motors entry {index + 1}"),
            entry.get("id"),
            "a non-empty motor id",
        )
    raw = _Raw("motor", key, locations={origin: f"{path.name}:{lines.line('motors', index)}"})
    raw.overrides = _yaml_flag(path, lines, "motors", index, entry, key)
    source_tag = "source" if origin == "curated" else "user"
    for yaml_key, (name, need, required, unit) in YAML_MOTOR_KEYS.items():
        where = _Where(str(path), lines.line("motors", index, yaml_key), yaml_key, key)
        value = _parse_number(entry.get(yaml_key), where, required=required, need=need, unit=unit)
        raw.set(name, value, _yaml_provenance(entry, yaml_key, source_tag))
    primary, numbers = _split_order_number(_yaml_text(entry, "order_number"))
    _set_texts(
        raw,
        order_number=primary,
        order_number_note=_yaml_text(entry, "order_number"),
        family=_yaml_text(entry, "family"),
        name=_yaml_text(entry, "name") or key,
        commutation=_yaml_text(entry, "commutation") or _commutation_of_family(_yaml_text(entry, "family")),
        notes=_yaml_text(entry, "notes"),
    )
    raw.aliases.extend(numbers)
    return raw


def _yaml_flag(path: Path, lines: _YamlLines, section: str, index: int, entry: Mapping[str, Any], key: str) -> bool:
    """The entry's ``overrides: true`` (a user record replacing a shipped one of the same key or order number)."""
    value = entry.get("overrides", False)
    if not isinstance(value, bool):
        raise _bad_value(
            _Where(str(path), lines.line(section, index, "overrides"), "overrides", key), value, "true or false"
        )
    return value


def _set_texts(raw: _Raw, **texts: str) -> None:
    """Set the non-empty text fields (empty ones stay free for another source to fill)."""
    raw.values.update({name: text for name, text in texts.items() if text})


def _commutation_of_family(family: str) -> str:
    family = family.strip().upper()
    if not family:
        return ""
    return "BLDC" if family.startswith("EC") else "DC"


def _compact_family(family: str) -> str:
    return re.sub(r"\s+", "", family.split("(")[0])


def _parse_yaml_gearhead(path: Path, lines: _YamlLines, index: int, entry: Any, origin: str) -> _Raw:
    if not isinstance(entry, Mapping):
        raise CatalogError(
            f"catalog file {path}, line {lines.line('gearheads', index)}: "
            f"gearheads entry {index + 1} must be a mapping."
        )
    _check_keys(path, lines, "gearheads", index, entry, frozenset(YAML_GEARHEAD_KEYS) | YAML_GEARHEAD_OTHER_KEYS)
    order = _yaml_text(entry, "order_number").strip()
    family = _yaml_text(entry, "family")
    key = _yaml_text(entry, "id").strip() or (f"{_compact_family(family)}_{order}" if family else order)
    if not key:
        raise _bad_value(
            _Where(str(path), lines.line("gearheads", index), "order_number", f"gearheads entry {index + 1}"),
            entry.get("order_number"),
            "a non-empty order number or id",
        )
    raw = _Raw("gearhead", key, locations={origin: f"{path.name}:{lines.line('gearheads', index)}"})
    raw.overrides = _yaml_flag(path, lines, "gearheads", index, entry, key)
    source_tag = "source" if origin == "curated" else "user"
    for yaml_key, (name, need, required, unit) in YAML_GEARHEAD_KEYS.items():
        where = _Where(str(path), lines.line("gearheads", index, yaml_key), yaml_key, key)
        value = _parse_number(entry.get(yaml_key), where, required=required, need=need, unit=unit)
        raw.set(name, value, _yaml_provenance(entry, yaml_key, source_tag))
    _set_ratio_fraction(raw, path, lines, index, entry, source_tag)
    if "ratio" not in raw.values and "ratio_nominal" not in raw.values:
        raise _bad_value(
            _Where(str(path), lines.line("gearheads", index), "reduction_absolute", key),
            None,
            "a ratio > 0 in reduction_absolute, reduction_absolute_fraction or reduction_nominal",
        )
    stages = _parse_number(
        entry.get("number_of_stages"),
        _Where(str(path), lines.line("gearheads", index, "number_of_stages"), "number_of_stages", key),
        required=False,
        need="positive",
    )
    raw.set(
        "stages",
        None if math.isnan(stages) else int(round(stages)),
        _yaml_provenance(entry, "number_of_stages", source_tag),
    )
    _set_texts(raw, order_number=order, family=family, kind=_yaml_text(entry, "type"))
    raw.aliases.extend([order] if order and order != key else [])
    return raw


def _set_ratio_fraction(
    raw: _Raw, path: Path, lines: _YamlLines, index: int, entry: Mapping[str, Any], tag: str
) -> None:
    text = _yaml_text(entry, "reduction_absolute_fraction").strip()
    if not text:
        return
    try:
        value = Fraction(text)
    except (ValueError, ZeroDivisionError):
        where = _Where(
            str(path),
            lines.line("gearheads", index, "reduction_absolute_fraction"),
            "reduction_absolute_fraction",
            raw.key,
        )
        raise _bad_value(where, text, "a fraction such as 16224/245 (> 0)") from None
    if value <= 0:
        where = _Where(
            str(path),
            lines.line("gearheads", index, "reduction_absolute_fraction"),
            "reduction_absolute_fraction",
            raw.key,
        )
        raise _bad_value(where, text, "a fraction such as 16224/245 (> 0)")
    raw.values["ratio_fraction"] = text
    raw.provenance["ratio_fraction"] = _yaml_provenance(entry, "reduction_absolute", tag)


@dataclass(frozen=True)
class _CompatRule:
    """Compatibility statement of a YAML ``compatibility`` entry (families, gearheads, ``like``)."""

    motor: str
    families: tuple[str, ...]
    gearheads: tuple[str, ...]
    like: str
    source: str
    location: str


def _parse_yaml_compat(path: Path, lines: _YamlLines, data: Any) -> list[_CompatRule]:
    if data is None:
        return []
    line = lines.line("compatibility")
    if not isinstance(data, Mapping):
        raise CatalogError(
            f"catalog file {path}, line {line}: 'compatibility' must map motor keys to entries with "
            f"{', '.join(sorted(YAML_COMPAT_KEYS))}."
        )
    rules = []
    for motor, entry in data.items():
        if not isinstance(entry, Mapping):
            raise CatalogError(
                f"catalog file {path}, line {line}: compatibility of {motor!r} must be a mapping with "
                f"{', '.join(sorted(YAML_COMPAT_KEYS))}."
            )
        for key in entry:
            if key not in YAML_COMPAT_KEYS:
                raise _unknown_key_error(path, line, str(key), YAML_COMPAT_KEYS, f"compatibility of {motor!r}")
        rules.append(
            _CompatRule(
                motor=str(motor),
                families=tuple(str(f) for f in entry.get("families") or ()),
                gearheads=tuple(str(g) for g in entry.get("gearheads") or ()),
                like=str(entry.get("like") or ""),
                source=str(entry.get("source") or ""),
                location=f"{path.name}:{line}",
            )
        )
    return rules
