"""Cell parsing with file:line:column errors, the raw record form, and the MGDB CSV tables."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from biped_ocp.catalog.records import (
    CATALOG_FILES,
    NAN,
)
from biped_ocp.errors import CatalogError

# ---------------------------------------------------------------------------------------------
# Value parsing with file/line/column errors
# ---------------------------------------------------------------------------------------------

Requirement = Literal["positive", "nonnegative", "any", "fraction"]

_ALLOWED = {
    "positive": "a number > 0",
    "nonnegative": "a number >= 0",
    "any": "a number",
    "fraction": "a number in (0, 1]",
}


@dataclass(frozen=True)
class _Where:
    """Position of a value in a catalog file, for error messages."""

    file: str
    line: int | None
    column: str
    row: str = ""

    def text(self) -> str:
        parts = [f"catalog file {self.file}"]
        if self.line is not None:
            parts.append(f"line {self.line}")
        if self.row:
            parts.append(f"row {self.row}")
        parts.append(f"column '{self.column}'")
        return ", ".join(parts)


def _bad_value(where: _Where, value: object, allowed: str, unit: str = "") -> CatalogError:
    unit_text = f" [{unit}]" if unit else ""
    return CatalogError(
        f"{where.text()}: value {value!r} cannot be used; allowed: {allowed}{unit_text}. "
        "Fix the value in the file (unknown values may be written NaN, 'no limit' as Inf, where "
        "the column is optional)."
    )


def _parse_number(raw: object, where: _Where, *, required: bool, need: Requirement, unit: str = "") -> float:
    """Parse one catalog number; ``nan`` for an empty/unknown optional value."""
    if raw is None or (isinstance(raw, str) and raw.strip() == ""):
        if required:
            raise _bad_value(where, raw, _ALLOWED[need] + " (the value is required)", unit)
        return NAN
    if isinstance(raw, bool):
        raise _bad_value(where, raw, _ALLOWED[need], unit)
    try:
        value = float(raw.strip()) if isinstance(raw, str) else float(raw)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _bad_value(where, raw, _ALLOWED[need], unit) from None
    if math.isnan(value):
        if required:
            raise _bad_value(where, raw, _ALLOWED[need] + " (the value is required)", unit)
        return value
    _check_range(value, raw, where, need, unit)
    return value


def _check_range(value: float, raw: object, where: _Where, need: Requirement, unit: str) -> None:
    bad = (
        (need == "positive" and not value > 0.0)
        or (need == "nonnegative" and not value >= 0.0)
        or (need == "fraction" and not 0.0 < value <= 1.0)
    )
    if bad:
        raise _bad_value(where, raw, _ALLOWED[need], unit)


# ---------------------------------------------------------------------------------------------
# Raw rows: field -> (value, provenance) before merging
# ---------------------------------------------------------------------------------------------


@dataclass
class _Raw:
    """A record under construction: values with their provenance, from one or more sources."""

    kind: Literal["motor", "gearhead"]
    key: str
    values: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, str] = field(default_factory=dict)
    locations: dict[str, str] = field(default_factory=dict)
    aliases: list[str] = field(default_factory=list)
    #: A user record that may replace a shipped one with the same key or order number.
    overrides: bool = False

    def set(self, name: str, value: Any, prov: str) -> None:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return
        self.values[name] = value
        self.provenance[name] = prov

    def fill_from(self, other: _Raw) -> None:
        """Take every value of ``other`` that this record lacks (curated first, MGDB fills gaps)."""
        for name, value in other.values.items():
            if name not in self.values:
                self.values[name] = value
                if name in other.provenance:
                    self.provenance[name] = other.provenance[name]
        self.locations.update({k: v for k, v in other.locations.items() if k not in self.locations})
        for alias in [other.key, *other.aliases]:
            if alias != self.key and alias not in self.aliases:
                self.aliases.append(alias)


# ---------------------------------------------------------------------------------------------
# MGDB CSV format
# ---------------------------------------------------------------------------------------------

#: MGDB motor column -> (field, requirement, required, unit)
MGDB_MOTOR_COLUMNS: dict[str, tuple[str, Requirement, bool, str]] = {
    "V": ("nominal_voltage", "positive", True, "V"),
    "k_t": ("torque_constant", "positive", True, "N m/A"),
    "R": ("resistance", "positive", True, "ohm"),
    "L": ("inductance", "nonnegative", False, "H"),
    "mass": ("mass", "positive", True, "kg"),
    "inertia": ("rotor_inertia", "positive", True, "kg m^2"),
    "omega_nl": ("no_load_speed", "positive", True, "rad/s"),
    "I_nl": ("no_load_current", "nonnegative", True, "A"),
    "I_nom": ("nominal_current", "positive", True, "A"),
    "max_int_speed": ("max_speed", "positive", False, "rad/s"),
    "viscous_friction": ("viscous_damping", "nonnegative", False, "N m s/rad"),
    "Rth1": ("thermal_resistance_winding_housing", "positive", False, "K/W"),
    "Rth2": ("thermal_resistance_housing_ambient", "positive", False, "K/W"),
}
#: MGDB motor columns that are read but not used (all Inf or NaN in the maxon tables).
MGDB_MOTOR_IGNORED = ("manufacturer", "max_int_torque", "max_cont_speed", "max_cont_power", "coulomb_friction")

#: MGDB gearhead column -> (field, requirement, required, unit)
MGDB_GEARHEAD_COLUMNS: dict[str, tuple[str, Requirement, bool, str]] = {
    "ratio": ("ratio", "positive", True, "1"),
    "mass": ("mass", "positive", True, "kg"),
    "inertia": ("inertia", "nonnegative", True, "kg m^2"),
    "efficiency": ("efficiency", "fraction", True, "1"),
    "max_int_torque": ("max_intermittent_torque", "positive", True, "N m"),
    "max_cont_torque": ("max_continuous_torque", "positive", True, "N m"),
}


def _read_csv(path: Path) -> list[list[str]]:
    try:
        with path.open(newline="", encoding="utf-8-sig") as handle:
            return [row for row in csv.reader(handle)]
    except FileNotFoundError:
        raise CatalogError(
            f"catalog file {path} does not exist; give the path of a catalog YAML (curated form), an "
            f"MGDB-format CSV or a catalog directory holding {', '.join(CATALOG_FILES)}."
        ) from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CatalogError(f"catalog file {path} cannot be read as CSV: {exc}.") from None


def _header_index(path: Path, header: list[str], required: Iterable[str], kind: str) -> dict[str, int]:
    index = {name.strip(): i for i, name in enumerate(header)}
    if "key" not in index:
        required = ["key", *required]
    missing = [name for name in required if name not in index]
    if missing:
        raise CatalogError(
            f"catalog file {path}, line 1 (header): column '{missing[0]}' is missing"
            + (f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else "")
            + f"; an MGDB-format {kind} CSV needs the columns {', '.join(['key', *required])}."
        )
    return index


def _csv_key(path: Path, row: list[str], index: Mapping[str, int], line: int, seen: dict[str, int]) -> str:
    key = row[index["key"]].strip() if index["key"] < len(row) else ""
    where = _Where(str(path), line, "key")
    if not key:
        raise _bad_value(where, key, "a non-empty key")
    if key in seen:
        raise CatalogError(
            f"{where.text()}: duplicate key {key!r} (first defined on line {seen[key]}); every row needs a unique key."
        )
    seen[key] = line
    return key


def _cell(row: list[str], index: Mapping[str, int], column: str) -> str:
    i = index.get(column)
    return row[i] if i is not None and i < len(row) else ""


def _mgdb_family(key: str) -> str:
    code = key[3:] if key.startswith("MM_") else key
    for prefix, family in (("DC-MAX", "DC-MAX"), ("DCX", "DCX"), ("ECX", "ECX"), ("GPX", "GPX")):
        if code.startswith(prefix):
            return family
    return ""


def _mgdb_order_number(row: list[str], index: Mapping[str, int], key: str) -> str:
    order = _cell(row, index, "ID").strip()
    if order:
        return order
    return key[3:] if key.startswith("MM_") else key


def _parse_mgdb_items(
    path: Path,
    rows: list[list[str]],
    origin: str,
    kind: str,
    columns: Mapping[str, tuple],
    required_columns: list[str],
    finish,
) -> list[_Raw]:
    """Rows of an MGDB-format motor or gearhead CSV -> raw records (numbers, order number, family).

    ``finish(raw, row, index, line, key)`` adds the kind-specific fields.
    """
    index = _header_index(path, rows[0], required_columns, kind)
    seen: dict[str, int] = {}
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        key = _csv_key(path, row, index, line, seen)
        raw = _Raw(kind, key, locations={origin: f"{path.name}:{line}"})
        for column, (name, need, required, unit) in columns.items():
            if column not in index:
                continue
            where = _Where(str(path), line, column, key)
            raw.set(
                name, _parse_number(_cell(row, index, column), where, required=required, need=need, unit=unit), "MGDB"
            )
        raw.values["order_number"] = _mgdb_order_number(row, index, key)
        raw.values["family"] = _mgdb_family(key)
        if "overrides" in index:
            raw.overrides = _parse_flag(_cell(row, index, "overrides"), _Where(str(path), line, "overrides", key))
        finish(raw, row, index, line, key)
        raw.aliases.append(raw.values["order_number"])
        out.append(raw)
    return out


_TRUE, _FALSE = ("1", "true", "yes"), ("", "0", "false", "no")


def _parse_flag(text: str, where: _Where) -> bool:
    """An ``overrides`` cell: 1/true/yes or 0/false/no/empty."""
    value = text.strip().casefold()
    if value in _TRUE or value in _FALSE:
        return value in _TRUE
    raise _bad_value(where, text, "true/1/yes or false/0/no (or empty)")


def _parse_mgdb_motors(path: Path, rows: list[list[str]], origin: str) -> list[_Raw]:
    def finish(raw: _Raw, row: list[str], index: Mapping[str, int], line: int, key: str) -> None:
        raw.values["commutation"] = _cell(row, index, "type").strip()

    required = [c for c, spec in MGDB_MOTOR_COLUMNS.items() if spec[2]]
    return _parse_mgdb_items(path, rows, origin, "motor", MGDB_MOTOR_COLUMNS, required, finish)


def _parse_mgdb_gearheads(path: Path, rows: list[list[str]], origin: str) -> list[_Raw]:
    def finish(raw: _Raw, row: list[str], index: Mapping[str, int], line: int, key: str) -> None:
        if "stages" in index:
            stages = _parse_number(
                _cell(row, index, "stages"), _Where(str(path), line, "stages", key), required=False, need="positive"
            )
            if math.isinf(stages):
                raise _bad_value(_Where(str(path), line, "stages", key), stages, "a finite number of stages (or empty)")
            raw.set("stages", None if math.isnan(stages) else int(round(stages)), "MGDB")
        raw.values["kind"] = _cell(row, index, "type").strip()

    return _parse_mgdb_items(path, rows, origin, "gearhead", MGDB_GEARHEAD_COLUMNS, list(MGDB_GEARHEAD_COLUMNS), finish)


def _parse_mgdb_compat(path: Path, rows: list[list[str]]) -> list[tuple[str, list[str], str]]:
    """Rows ``motor_key, gearhead_key, ...`` -> (motor key, gearhead keys, file:line)."""
    out = []
    for line, row in enumerate(rows, start=1):
        cells = [cell.strip() for cell in row]
        if not any(cells):
            continue
        if any(not cell for cell in cells):
            column = cells.index("") + 1
            raise CatalogError(
                f"catalog file {path}, line {line}, column {column}: empty cell in a compatibility row; "
                "allowed: a motor key followed by the keys of its compatible gearheads, comma separated."
            )
        out.append((cells[0], cells[1:], f"{path.name}:{line}"))
    return out


# ---------------------------------------------------------------------------------------------
# Curated YAML format
# ---------------------------------------------------------------------------------------------

#: Curated YAML motor key -> (field, requirement, required, unit)
YAML_MOTOR_KEYS: dict[str, tuple[str, Requirement, bool, str]] = {
    "nominal_voltage_v": ("nominal_voltage", "positive", True, "V"),
    "torque_constant_nm_per_a": ("torque_constant", "positive", True, "N m/A"),
    "back_emf_constant_v_s_per_rad": ("back_emf_constant", "positive", False, "V s/rad"),
    "speed_constant_rad_per_s_per_v": ("speed_constant", "positive", False, "rad/s/V"),
    "terminal_resistance_ohm": ("resistance", "positive", True, "ohm"),
    "terminal_inductance_h": ("inductance", "nonnegative", False, "H"),
    "rotor_inertia_kg_m2": ("rotor_inertia", "positive", True, "kg m^2"),
    "no_load_speed_rad_per_s": ("no_load_speed", "positive", False, "rad/s"),
    "no_load_current_a": ("no_load_current", "nonnegative", False, "A"),
    "nominal_current_a": ("nominal_current", "positive", False, "A"),
    "nominal_torque_nm": ("nominal_torque", "positive", False, "N m"),
    "nominal_speed_rad_per_s": ("nominal_speed", "nonnegative", False, "rad/s"),
    "stall_torque_nm": ("stall_torque", "positive", False, "N m"),
    "stall_current_a": ("stall_current", "positive", False, "A"),
    "max_speed_rad_per_s": ("max_speed", "positive", False, "rad/s"),
    "thermal_resistance_winding_housing_k_per_w": ("thermal_resistance_winding_housing", "positive", False, "K/W"),
    "thermal_resistance_housing_ambient_k_per_w": ("thermal_resistance_housing_ambient", "positive", False, "K/W"),
    "thermal_time_constant_winding_s": ("thermal_time_constant_winding", "positive", False, "s"),
    "thermal_time_constant_motor_s": ("thermal_time_constant_motor", "positive", False, "s"),
    "max_winding_temperature_c": ("max_winding_temperature", "any", False, "C"),
    "mass_kg": ("mass", "positive", False, "kg"),
    "viscous_damping_nm_s_per_rad": ("viscous_damping", "nonnegative", False, "N m s/rad"),
    "max_efficiency": ("max_efficiency", "fraction", False, "1"),
    "mechanical_time_constant_s": ("mechanical_time_constant", "positive", False, "s"),
}
