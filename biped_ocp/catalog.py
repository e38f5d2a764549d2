"""Maxon motor and gearhead catalog: typed records, loading, queries and consistency checks.

The shipped catalog (``catalogs/``, see its README) joins two sources:

* the Motor-Gearbox Database (MGDB) tables ``mgdb_maxon_motors.csv`` (640 motors),
  ``mgdb_maxon_gearboxes.csv`` (1897 gearheads, one row per ratio) and
  ``mgdb_maxon_compat.csv`` (which gearheads mount on which motor);
* the curated ``maxon_catalog.yaml`` (34 motors, 303 gearhead ratios with full datasheet fields and a
  provenance mark per field) and ``curated_compat.yaml`` (compatibility of curated motors that have
  no MGDB row).

A curated record and an MGDB row with the same order number are one product: they are merged into
one record (curated value first, MGDB value where the curated one is missing) that answers to the
curated key, the MGDB key and the order number, e.g. ``catalog.motor("310007")``,
``catalog.motor("RE30_60W_24V_310007")``, ``catalog.gearhead("166940")``,
``catalog.gearhead("MM_166940")``.

Every physical quantity is SI: V, A, ohm, H, N m, N m/A, V s/rad, rad/s, kg, kg m^2, K/W, s;
temperatures in degrees Celsius. Unknown values are ``nan``, "no limit" is ``inf``. Each record keeps
``provenance`` (field -> where the value came from: ``source:<ID>``, ``MGDB``, ``derived: ...``,
``recalled``) and ``locations`` (origin -> ``file:line``).

User mistakes (a missing file or column, a value that is not a number, a negative or zero value where
a positive one is required, a duplicate key, an unknown key) raise
:class:`biped_ocp.errors.CatalogError` with one paragraph naming the file, line and column.
"""

from __future__ import annotations

import csv
import difflib
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from fractions import Fraction
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from biped_ocp.errors import CatalogError
from biped_ocp.paths import catalog_dir

NAN = float("nan")
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm

#: File names of the shipped catalog directory.
MGDB_MOTORS_FILE = "mgdb_maxon_motors.csv"
MGDB_GEARHEADS_FILE = "mgdb_maxon_gearboxes.csv"
MGDB_COMPAT_FILE = "mgdb_maxon_compat.csv"
CURATED_FILE = "maxon_catalog.yaml"
CURATED_COMPAT_FILE = "curated_compat.yaml"
CATALOG_FILES = (MGDB_MOTORS_FILE, MGDB_GEARHEADS_FILE, MGDB_COMPAT_FILE, CURATED_FILE, CURATED_COMPAT_FILE)

# ---------------------------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------------------------


def _frozen_map(data: Mapping[str, str] | None = None) -> Mapping[str, str]:
    return MappingProxyType(dict(data or {}))


@dataclass(frozen=True)
class Motor:
    """One maxon motor (one winding), SI units.

    Attributes
    ----------
    key : str
        Catalog key (curated id such as ``RE30_60W_24V_310007`` or MGDB key ``MM_<order>``).
    order_number : str
        maxon order number (``""`` where unknown).
    family : str
        Product family (``RE``, ``DCX``, ``EC flat``, ``EC-4pole``, ``EC-i``, ``DC-MAX``, ``ECX``);
        ``""`` for MGDB rows whose family is not known.
    name : str
        Human-readable name.
    commutation : str
        ``"DC"`` (brushed) or ``"BLDC"`` (electronically commutated); ``""`` if unknown.
    nominal_voltage : float
        Nominal (datasheet) voltage [V].
    torque_constant : float
        k_t [N m/A].
    back_emf_constant : float
        k_e [V s/rad] (equal to k_t in SI for an ideal motor; ``derived`` where not printed).
    speed_constant : float
        k_n [rad/s/V] (maxon prints rpm/V); ``nan`` where unknown.
    resistance : float
        Terminal resistance R at 25 C [ohm].
    inductance : float
        Terminal inductance L [H].
    rotor_inertia : float
        Rotor inertia I_m [kg m^2].
    no_load_speed : float
        No-load speed at nominal voltage [rad/s].
    no_load_current : float
        No-load current I_0 [A].
    nominal_current : float
        Nominal (max. continuous) current I_N [A].
    nominal_torque : float
        Nominal (max. continuous) torque [N m].
    nominal_speed : float
        Nominal speed [rad/s].
    stall_torque : float
        Stall torque at nominal voltage [N m].
    stall_current : float
        Stall (starting) current at nominal voltage [A].
    max_speed : float
        Max. permissible speed [rad/s] (``nan`` where unknown: the speed check is then skipped).
    thermal_resistance_winding_housing : float
        R_th1 [K/W].
    thermal_resistance_housing_ambient : float
        R_th2 [K/W].
    thermal_time_constant_winding : float
        Winding thermal time constant [s].
    thermal_time_constant_motor : float
        Motor (housing) thermal time constant [s].
    max_winding_temperature : float
        Max. permissible winding temperature [C].
    mass : float
        Motor mass [kg].
    viscous_damping : float
        Viscous damping d_m [N m s/rad] (``nan`` where unknown).
    max_efficiency : float
        Max. efficiency [1].
    mechanical_time_constant : float
        Mechanical time constant [s].
    aliases : tuple of str
        Other names the record answers to (order numbers, MGDB key).
    provenance : Mapping[str, str]
        Field name -> origin of its value (``source:<ID>``, ``MGDB``, ``derived: ...``, ...).
    locations : Mapping[str, str]
        Origin (``curated``, ``mgdb``, ``user``) -> ``file:line`` of the row it came from.
    notes : str
        Free-text notes of the curated catalog.
    """

    key: str
    order_number: str
    family: str
    name: str
    commutation: str
    nominal_voltage: float
    torque_constant: float
    back_emf_constant: float
    speed_constant: float
    resistance: float
    inductance: float
    rotor_inertia: float
    no_load_speed: float
    no_load_current: float
    nominal_current: float
    nominal_torque: float
    nominal_speed: float
    stall_torque: float
    stall_current: float
    max_speed: float
    thermal_resistance_winding_housing: float
    thermal_resistance_housing_ambient: float
    thermal_time_constant_winding: float
    thermal_time_constant_motor: float
    max_winding_temperature: float
    mass: float
    viscous_damping: float
    max_efficiency: float
    mechanical_time_constant: float
    aliases: tuple[str, ...] = ()
    provenance: Mapping[str, str] = field(default_factory=_frozen_map, compare=False, hash=False)
    locations: Mapping[str, str] = field(default_factory=_frozen_map, compare=False, hash=False)
    notes: str = ""

    @property
    def nominal_power(self) -> float:
        """Continuous mechanical output power at the nominal point, tau_N * omega_N [W].

        maxon's assigned power rating (the "60 W" of RE 30 60 W) is usually a little lower.
        """
        return self.nominal_torque * self.nominal_speed

    @property
    def thermal_resistance(self) -> float:
        """Winding-to-ambient thermal resistance R_th1 + R_th2 [K/W]."""
        return self.thermal_resistance_winding_housing + self.thermal_resistance_housing_ambient

    def origin(self, field_name: str) -> str:
        """``file:line`` of the row the value of ``field_name`` came from (``""`` if unknown)."""
        return _origin(self.provenance, self.locations, field_name)

    def is_measured(self, field_name: str) -> bool:
        """True if ``field_name`` holds a catalog value (not derived from other fields, not missing)."""
        return _is_measured(self, field_name)


@dataclass(frozen=True)
class Gearhead:
    """One maxon gearhead ratio, SI units.

    Attributes
    ----------
    key : str
        Catalog key (``GP32C_166940`` for curated rows, ``MM_<order>`` for MGDB-only rows).
    order_number : str
        maxon order number.
    family : str
        Family (``GP 32 C``, ...); ``""`` where unknown (MGDB has no family names).
    kind : str
        ``planetary``, ``spur``, ``koaxdrive`` or ``""``.
    stages : int
        Number of stages (0 if unknown).
    ratio : float
        Absolute reduction n_g = input speed / output speed [1].
    ratio_nominal : float
        Rounded ratio printed by maxon (66 for 16224/245); ``nan`` where unknown.
    ratio_fraction : str
        Exact ratio as a fraction (``"16224/245"``), ``""`` where unknown.
    inertia : float
        Mass moment of inertia at the input (motor side) I_g [kg m^2].
    efficiency : float
        Max. efficiency eta (0, 1] [1].
    max_continuous_torque : float
        Max. continuous output torque [N m].
    max_intermittent_torque : float
        Max. intermittent output torque [N m].
    max_input_speed : float
        Max. continuous input speed [rad/s]; ``nan`` where unknown.
    mass : float
        Mass [kg].
    viscous_damping : float
        Viscous damping at the input d_g [N m s/rad]; ``nan`` where unknown.
    backlash_deg : float
        Average backlash, no load [deg]; ``nan`` where unknown.
    aliases, provenance, locations
        As for :class:`Motor`.
    """

    key: str
    order_number: str
    family: str
    kind: str
    stages: int
    ratio: float
    ratio_nominal: float
    ratio_fraction: str
    inertia: float
    efficiency: float
    max_continuous_torque: float
    max_intermittent_torque: float
    max_input_speed: float
    mass: float
    viscous_damping: float
    backlash_deg: float
    aliases: tuple[str, ...] = ()
    provenance: Mapping[str, str] = field(default_factory=_frozen_map, compare=False, hash=False)
    locations: Mapping[str, str] = field(default_factory=_frozen_map, compare=False, hash=False)

    def origin(self, field_name: str) -> str:
        """``file:line`` of the row the value of ``field_name`` came from (``""`` if unknown)."""
        return _origin(self.provenance, self.locations, field_name)

    def is_measured(self, field_name: str) -> bool:
        """True if ``field_name`` holds a catalog value (not derived, not missing)."""
        return _is_measured(self, field_name)


def _origin(provenance: Mapping[str, str], locations: Mapping[str, str], field_name: str) -> str:
    prov = provenance.get(field_name, "")
    if prov.startswith("MGDB") and "mgdb" in locations:
        return locations["mgdb"]
    for tag in ("curated", "user", "mgdb"):
        if tag in locations:
            return locations[tag]
    return ""


def _is_measured(record: Motor | Gearhead, field_name: str) -> bool:
    value = getattr(record, field_name)
    if isinstance(value, float) and math.isnan(value):
        return False
    prov = record.provenance.get(field_name, "")
    return not (prov.startswith("derived") or prov.startswith("unknown"))


MOTOR_FLOAT_FIELDS = tuple(f.name for f in fields(Motor) if f.type == "float")
GEARHEAD_FLOAT_FIELDS = tuple(f.name for f in fields(Gearhead) if f.type == "float")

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
        or (need == "fraction" and not value > 0.0)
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
        with path.open(newline="", encoding="utf-8") as handle:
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
            f"{where.text()}: duplicate key {key!r} (first defined on line {seen[key]}); every row needs a "
            "unique key."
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


def _parse_mgdb_items(path: Path, rows: list[list[str]], origin: str, kind: str, columns: Mapping[str, tuple],
                      required_columns: list[str], finish) -> list[_Raw]:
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
            raw.set(name, _parse_number(_cell(row, index, column), where, required=required, need=need, unit=unit), "MGDB")
        raw.values["order_number"] = _mgdb_order_number(row, index, key)
        raw.values["family"] = _mgdb_family(key)
        finish(raw, row, index, line, key)
        raw.aliases.append(raw.values["order_number"])
        out.append(raw)
    return out


def _parse_mgdb_motors(path: Path, rows: list[list[str]], origin: str) -> list[_Raw]:
    def finish(raw: _Raw, row: list[str], index: Mapping[str, int], line: int, key: str) -> None:
        raw.values["commutation"] = _cell(row, index, "type").strip()

    required = [c for c, spec in MGDB_MOTOR_COLUMNS.items() if spec[2]]
    return _parse_mgdb_items(path, rows, origin, "motor", MGDB_MOTOR_COLUMNS, required, finish)


def _parse_mgdb_gearheads(path: Path, rows: list[list[str]], origin: str) -> list[_Raw]:
    def finish(raw: _Raw, row: list[str], index: Mapping[str, int], line: int, key: str) -> None:
        if "stages" in index:
            stages = _parse_number(_cell(row, index, "stages"), _Where(str(path), line, "stages", key), required=False,
                                   need="positive")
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
#: Curated YAML motor keys that duplicate an SI key above in other units or are documentation.
YAML_MOTOR_OTHER_KEYS = frozenset(
    {
        "id", "kind", "family", "name", "order_number", "role", "no_load_speed_rpm", "nominal_speed_rpm",
        "speed_constant_rpm_per_v", "speed_torque_gradient_rpm_per_mnm", "max_speed_rpm", "diameter_m",
        "length_m", "provenance", "source", "confidence", "consistency_checks_pct", "consistency_flags",
        "notes", "commutation",
    }
)

#: Curated YAML gearhead key -> (field, requirement, required, unit)
YAML_GEARHEAD_KEYS: dict[str, tuple[str, Requirement, bool, str]] = {
    "reduction_absolute": ("ratio", "positive", False, "1"),
    "reduction_nominal": ("ratio_nominal", "positive", False, "1"),
    "max_efficiency": ("efficiency", "fraction", True, "1"),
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
        "id", "kind", "family", "order_number", "reduction_absolute_fraction", "number_of_stages",
        "outer_diameter_m", "max_continuous_input_speed_rpm", "provenance", "source", "confidence", "type",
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
    return data, _YamlLines(text)


def _unknown_key_error(path: Path, line: int | None, key: str, allowed: Iterable[str], what: str) -> CatalogError:
    allowed = sorted(allowed)
    close = difflib.get_close_matches(key, allowed, n=3)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    at = f", line {line}" if line else ""
    return CatalogError(
        f"catalog file {path}{at}: unknown key {key!r} in {what}.{hint} Allowed keys: {', '.join(allowed)}."
    )


def _check_keys(path: Path, lines: _YamlLines, section: str, index: int, entry: Mapping[str, Any], allowed: frozenset[str]) -> None:
    for key in entry:
        if key not in allowed:
            raise _unknown_key_error(path, lines.line(section, index, str(key)), str(key), allowed, f"{section} entry {index + 1}")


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
        raise CatalogError(f"catalog file {path}, line {lines.line('motors', index)}: motors entry {index + 1} must be a mapping.")
    _check_keys(path, lines, "motors", index, entry, frozenset(YAML_MOTOR_KEYS) | YAML_MOTOR_OTHER_KEYS)
    key = _yaml_text(entry, "id").strip()
    if not key:
        raise _bad_value(_Where(str(path), lines.line("motors", index), "id", f"motors entry {index + 1}"), entry.get("id"), "a non-empty motor id")
    raw = _Raw("motor", key, locations={origin: f"{path.name}:{lines.line('motors', index)}"})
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
        raise CatalogError(f"catalog file {path}, line {lines.line('gearheads', index)}: gearheads entry {index + 1} must be a mapping.")
    _check_keys(path, lines, "gearheads", index, entry, frozenset(YAML_GEARHEAD_KEYS) | YAML_GEARHEAD_OTHER_KEYS)
    order = _yaml_text(entry, "order_number").strip()
    family = _yaml_text(entry, "family")
    key = _yaml_text(entry, "id").strip() or (f"{_compact_family(family)}_{order}" if family else order)
    if not key:
        raise _bad_value(_Where(str(path), lines.line("gearheads", index), "order_number", f"gearheads entry {index + 1}"), entry.get("order_number"), "a non-empty order number or id")
    raw = _Raw("gearhead", key, locations={origin: f"{path.name}:{lines.line('gearheads', index)}"})
    source_tag = "source" if origin == "curated" else "user"
    for yaml_key, (name, need, required, unit) in YAML_GEARHEAD_KEYS.items():
        where = _Where(str(path), lines.line("gearheads", index, yaml_key), yaml_key, key)
        value = _parse_number(entry.get(yaml_key), where, required=required, need=need, unit=unit)
        raw.set(name, value, _yaml_provenance(entry, yaml_key, source_tag))
    _set_ratio_fraction(raw, path, lines, index, entry, source_tag)
    if "ratio" not in raw.values and "ratio_nominal" not in raw.values:
        raise _bad_value(_Where(str(path), lines.line("gearheads", index), "reduction_absolute", key), None, "a ratio > 0 in reduction_absolute, reduction_absolute_fraction or reduction_nominal")
    stages = _parse_number(entry.get("number_of_stages"), _Where(str(path), lines.line("gearheads", index, "number_of_stages"), "number_of_stages", key), required=False, need="positive")
    raw.set("stages", None if math.isnan(stages) else int(round(stages)), _yaml_provenance(entry, "number_of_stages", source_tag))
    _set_texts(raw, order_number=order, family=family, kind=_yaml_text(entry, "type"))
    raw.aliases.extend([order] if order and order != key else [])
    return raw


def _set_ratio_fraction(raw: _Raw, path: Path, lines: _YamlLines, index: int, entry: Mapping[str, Any], tag: str) -> None:
    text = _yaml_text(entry, "reduction_absolute_fraction").strip()
    if not text:
        return
    try:
        value = Fraction(text)
    except (ValueError, ZeroDivisionError):
        where = _Where(str(path), lines.line("gearheads", index, "reduction_absolute_fraction"), "reduction_absolute_fraction", raw.key)
        raise _bad_value(where, text, "a fraction such as 16224/245 (> 0)") from None
    if value <= 0:
        where = _Where(str(path), lines.line("gearheads", index, "reduction_absolute_fraction"), "reduction_absolute_fraction", raw.key)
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
        raise CatalogError(f"catalog file {path}, line {line}: 'compatibility' must map motor keys to entries with {', '.join(sorted(YAML_COMPAT_KEYS))}.")
    rules = []
    for motor, entry in data.items():
        if not isinstance(entry, Mapping):
            raise CatalogError(f"catalog file {path}, line {line}: compatibility of {motor!r} must be a mapping with {', '.join(sorted(YAML_COMPAT_KEYS))}.")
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


# ---------------------------------------------------------------------------------------------
# Catalog parts and assembly
# ---------------------------------------------------------------------------------------------


@dataclass
class _Parts:
    """Everything read from one or more files, before merging."""

    motors: list[_Raw] = field(default_factory=list)
    gearheads: list[_Raw] = field(default_factory=list)
    pairs: list[tuple[str, list[str], str]] = field(default_factory=list)
    rules: list[_CompatRule] = field(default_factory=list)
    description: list[str] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    reference: tuple[str, str] | None = None


def _read_csv_file(path: Path, parts: _Parts, origin: str) -> None:
    rows = _read_csv(path)
    if not rows:
        raise CatalogError(f"catalog file {path} is empty; an MGDB-format CSV has a header line (key,...) and one row per item.")
    header = [cell.strip() for cell in rows[0]]
    if header and header[0] == "key" and not any(any(c.strip() for c in row) for row in rows[1:]):
        raise CatalogError(f"catalog file {path} has a header (line 1) but no rows; allowed: one row per motor or "
                           "gearhead below the header.")
    if header and header[0] == "key":
        if "k_t" in header:
            parts.motors += _parse_mgdb_motors(path, rows, origin)
        elif "ratio" in header:
            parts.gearheads += _parse_mgdb_gearheads(path, rows, origin)
        else:
            raise CatalogError(
                f"catalog file {path}, line 1 (header): cannot tell motors from gearheads: a motor CSV has "
                f"the column 'k_t' (and {', '.join(c for c in MGDB_MOTOR_COLUMNS if c != 'k_t')}), a gearhead CSV "
                f"the column 'ratio' (and {', '.join(c for c in MGDB_GEARHEAD_COLUMNS if c != 'ratio')})."
            )
    else:
        parts.pairs += _parse_mgdb_compat(path, rows)


def _read_yaml_file(path: Path, parts: _Parts, origin: str) -> None:
    data, lines = _read_yaml(path)
    for key in data:
        if key not in YAML_TOP_KEYS:
            raise _unknown_key_error(path, lines.line(str(key)), str(key), YAML_TOP_KEYS, "the top level")
    for name in ("motors", "gearheads"):
        if data.get(name) is not None and not isinstance(data[name], list):
            raise CatalogError(f"catalog file {path}, line {lines.line(name)}: '{name}' must be a list of entries.")
    parts.motors += [_parse_yaml_motor(path, lines, i, e, origin) for i, e in enumerate(data.get("motors") or [])]
    parts.gearheads += [_parse_yaml_gearhead(path, lines, i, e, origin) for i, e in enumerate(data.get("gearheads") or [])]
    parts.rules += _parse_yaml_compat(path, lines, data.get("compatibility"))
    if data.get("description"):
        parts.description.append(str(data["description"]))
    if isinstance(data.get("sources"), Mapping):
        parts.sources.update({str(k): str(v) for k, v in data["sources"].items()})
    ref = data.get("reference_drive")
    if isinstance(ref, Mapping) and ref.get("motor_id") and ref.get("gearhead_order_number"):
        parts.reference = (str(ref["motor_id"]), str(ref["gearhead_order_number"]))


def _read_file(path: Path, parts: _Parts, origin: str) -> None:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        _read_yaml_file(path, parts, origin)
    elif suffix == ".csv":
        _read_csv_file(path, parts, origin)
    elif not path.exists():
        raise CatalogError(f"catalog file {path} does not exist; give a catalog YAML (.yaml), an MGDB-format CSV (.csv) or a catalog directory.")
    else:
        raise CatalogError(f"catalog file {path}: unknown file type {suffix!r}; allowed: .yaml, .yml (curated form), .csv (MGDB format), or a directory.")


def _find_target(raw: _Raw, by_name: Mapping[str, _Raw]) -> _Raw | None:
    for name in [raw.key, *raw.aliases]:
        for candidate in (name, "MM_" + name):
            if candidate in by_name:
                return by_name[candidate]
    return None


def _merge_same_product(raws: list[_Raw], kind: str) -> list[_Raw]:
    """Merge records of different origins that name the same product (key or order number).

    A curated (or user) record keeps its key and takes the place of the MGDB row it matches; its
    values come first and the MGDB row fills the gaps. Two records of the same origin with the same
    key are a duplicate (:class:`CatalogError`); two of the same origin that only share an order
    number stay separate records.
    """
    merged: list[_Raw] = []
    by_name: dict[str, _Raw] = {}
    for raw in raws:
        target = _find_target(raw, by_name)
        same_origin = target is not None and bool(target.locations.keys() & raw.locations.keys())
        if target is not None and same_origin and target.key == raw.key:
            first = next(iter(target.locations.values()))
            here = next(iter(raw.locations.values()))
            raise CatalogError(
                f"catalog file row {here}: duplicate {kind} key {raw.key!r} (first defined at {first}); "
                f"every {kind} needs a unique key."
            )
        if target is None or same_origin:
            merged.append(raw)
            for name in [raw.key, *raw.aliases]:
                by_name.setdefault(name, raw)
            continue
        _absorb(target, raw, merged, by_name)
    return merged


def _absorb(target: _Raw, raw: _Raw, merged: list[_Raw], by_name: dict[str, _Raw]) -> None:
    """Merge ``raw`` into ``target``; a curated or user record takes the place (and key) of an MGDB one."""
    if set(target.locations) == {"mgdb"}:
        raw.fill_from(target)
        merged[merged.index(target)] = raw
        for name in [raw.key, *raw.aliases]:
            by_name[name] = raw
    else:
        target.fill_from(raw)
        for name in [raw.key, *raw.aliases]:
            by_name.setdefault(name, target)


def _derive_motor(raw: _Raw) -> None:
    """Fill fields that follow from others (marked ``derived: ...``)."""
    v = raw.values

    def put(name: str, value: float, formula: str) -> None:
        if name not in v and math.isfinite(value):
            v[name] = value
            raw.provenance[name] = f"derived: {formula}"

    def get(name: str) -> float:
        return float(v.get(name, NAN))

    put("back_emf_constant", get("torque_constant"), "k_e = k_t (SI)")
    put("speed_constant", 1.0 / get("back_emf_constant"), "k_n = 1 / k_e")
    put("stall_current", get("nominal_voltage") / get("resistance"), "U / R")
    put("stall_torque", get("torque_constant") * get("nominal_voltage") / get("resistance"), "k_t U / R")
    put("nominal_torque", get("torque_constant") * (get("nominal_current") - get("no_load_current")), "k_t (I_N - I_0)")
    put(
        "nominal_speed",
        get("no_load_speed") - get("resistance") * get("nominal_torque") / (get("torque_constant") * get("back_emf_constant")),
        "omega_0 - R tau_N / (k_t k_e)",
    )
    put("mechanical_time_constant", get("resistance") * get("rotor_inertia") / (get("torque_constant") * get("back_emf_constant")), "R I_m / (k_t k_e)")


def _build_motor(raw: _Raw) -> Motor:
    _derive_motor(raw)
    values = {name: float(raw.values.get(name, NAN)) for name in MOTOR_FLOAT_FIELDS}
    provenance = {name: raw.provenance.get(name, "unknown") for name in MOTOR_FLOAT_FIELDS}
    aliases = tuple(dict.fromkeys(a for a in raw.aliases if a and a != raw.key))
    note = str(raw.values.get("order_number_note", ""))
    notes = str(raw.values.get("notes", ""))
    if note and note != raw.values.get("order_number"):
        notes = f"order number: {note}. {notes}".strip()
    return Motor(
        key=raw.key,
        order_number=str(raw.values.get("order_number", "")),
        family=str(raw.values.get("family", "")),
        name=str(raw.values.get("name", raw.key)),
        commutation=str(raw.values.get("commutation", "")),
        aliases=aliases,
        provenance=MappingProxyType(provenance),
        locations=MappingProxyType(dict(raw.locations)),
        notes=notes,
        **values,
    )


def _build_gearhead(raw: _Raw) -> Gearhead:
    v = raw.values
    if "ratio_fraction" in v:
        exact = float(Fraction(v["ratio_fraction"]))
        if "ratio" not in v or raw.provenance.get("ratio") != "MGDB":
            v["ratio"] = exact
            raw.provenance["ratio"] = f"derived: exact fraction {v['ratio_fraction']}"
    if "ratio" not in v:
        v["ratio"] = float(v["ratio_nominal"])
        raw.provenance["ratio"] = "derived: nominal ratio (absolute ratio unknown)"
    family = str(v.get("family", ""))
    values = {name: float(v.get(name, NAN)) for name in GEARHEAD_FLOAT_FIELDS}
    provenance = {name: raw.provenance.get(name, "unknown") for name in GEARHEAD_FLOAT_FIELDS}
    provenance["stages"] = raw.provenance.get("stages", "unknown")
    return Gearhead(
        key=raw.key,
        order_number=str(v.get("order_number", "")),
        family=family,
        kind=str(v.get("kind", "")),
        stages=int(v.get("stages", 0) or 0),
        ratio_fraction=str(v.get("ratio_fraction", "")),
        aliases=tuple(dict.fromkeys(a for a in raw.aliases if a and a != raw.key)),
        provenance=MappingProxyType(provenance),
        locations=MappingProxyType(dict(raw.locations)),
        **values,
    )


class _Index:
    """Name -> record lookup with aliases, case-insensitive fallback and close-match suggestions."""

    def __init__(self, records: Sequence[Motor | Gearhead], kind: str):
        self.kind = kind
        self.exact: dict[str, Motor | Gearhead] = {}
        for record in records:
            self.exact[record.key] = record
        for record in records:
            for alias in record.aliases:
                self.exact.setdefault(alias, record)
        self.folded = {name.casefold(): rec for name, rec in self.exact.items()}

    def get(self, name: str) -> Motor | Gearhead:
        name = str(name).strip()
        for candidate in (name, "MM_" + name):
            if candidate in self.exact:
                return self.exact[candidate]
            if candidate.casefold() in self.folded:
                return self.folded[candidate.casefold()]
        close = difflib.get_close_matches(name, list(self.exact), n=5, cutoff=0.6)
        hint = f" Close matches: {', '.join(close)}." if close else ""
        raise CatalogError(
            f"unknown {self.kind} {name!r}: not a key or order number of the catalog.{hint} "
            f"List the catalog with 'biped-ocp catalog list'."
        )


class Catalog:
    """Motors, gearheads and which gearheads mount on which motor.

    Parameters
    ----------
    motors, gearheads : sequence of Motor / Gearhead
        The records (keys unique).
    compatibility : Mapping[str, Sequence[str]]
        Motor key -> keys of the gearheads that mount on it.
    description : str
        What the catalog is (shown by the CLI).
    sources : Mapping[str, str]
        Source id -> citation, for the provenance marks.
    reference_drive : tuple of (motor key, gearhead key), optional
        The paper's drive (RE 30 310007 + GP 32 C 166940 in the shipped catalog).
    """

    def __init__(
        self,
        motors: Sequence[Motor],
        gearheads: Sequence[Gearhead],
        compatibility: Mapping[str, Sequence[str]],
        *,
        description: str = "",
        sources: Mapping[str, str] | None = None,
        reference_drive: tuple[str, str] | None = None,
    ):
        self.motors: tuple[Motor, ...] = tuple(motors)
        self.gearheads: tuple[Gearhead, ...] = tuple(gearheads)
        self._motor_index = _Index(self.motors, "motor")
        self._gearhead_index = _Index(self.gearheads, "gearhead")
        self._compat: dict[str, tuple[str, ...]] = {
            m.key: tuple(dict.fromkeys(compatibility.get(m.key, ()))) for m in self.motors
        }
        self.description = description
        self.sources = MappingProxyType(dict(sources or {}))
        self._reference = reference_drive

    def __repr__(self) -> str:
        return f"Catalog({len(self.motors)} motors, {len(self.gearheads)} gearheads, {self.n_pairs} pairs)"

    @property
    def n_pairs(self) -> int:
        """Number of (motor, compatible gearhead) pairs."""
        return sum(len(v) for v in self._compat.values())

    def pairs(self) -> list[tuple[int, int]]:
        """(motor index, gearhead index) into :attr:`motors` / :attr:`gearheads` of every compatible pair."""
        gear_pos = {g.key: i for i, g in enumerate(self.gearheads)}
        return [(i, gear_pos[k]) for i, m in enumerate(self.motors) for k in self._compat[m.key] if k in gear_pos]

    def motor(self, key: str | Motor) -> Motor:
        """Motor by key, alias or order number; unknown names raise :class:`CatalogError` with close matches."""
        if isinstance(key, Motor):
            return key
        return self._motor_index.get(key)  # type: ignore[return-value]

    def gearhead(self, key: str | Gearhead) -> Gearhead:
        """Gearhead by key, alias or order number; unknown names raise :class:`CatalogError`."""
        if isinstance(key, Gearhead):
            return key
        return self._gearhead_index.get(key)  # type: ignore[return-value]

    def compatible_gearheads(self, motor: str | Motor) -> tuple[Gearhead, ...]:
        """Gearheads that mount on ``motor`` (possibly none)."""
        keys = self._compat.get(self.motor(motor).key, ())
        return tuple(self.gearhead(k) for k in keys)

    def fits(self, motor: str | Motor, gearhead: str | Gearhead) -> bool:
        """True if ``gearhead`` mounts on ``motor``."""
        return self.gearhead(gearhead).key in self._compat.get(self.motor(motor).key, ())

    def require_fit(self, motor: str | Motor, gearhead: str | Gearhead) -> None:
        """Raise :class:`CatalogError` if ``gearhead`` does not mount on ``motor``."""
        m, g = self.motor(motor), self.gearhead(gearhead)
        if not self.fits(m, g):
            families = sorted({x.family or "(family unknown)" for x in self.compatible_gearheads(m)})
            raise CatalogError(
                f"gearhead {g.key} ({g.family or 'family unknown'}) does not fit motor {m.key}; "
                + (f"compatible families: {', '.join(families)}." if families else "no compatible gearhead is known for this motor.")
            )

    def filter_motors(
        self,
        *,
        family: str | None = None,
        voltage: float | None = None,
        max_mass: float | None = None,
        min_power: float | None = None,
        commutation: str | None = None,
    ) -> tuple[Motor, ...]:
        """Motors matching every given filter.

        Parameters
        ----------
        family : str, optional
            Family name, case-insensitive (``RE``, ``EC flat``, ...).
        voltage : float, optional
            Nominal voltage [V] (exact match within 1 mV).
        max_mass : float, optional
            Upper bound on the motor mass [kg]; motors of unknown mass are left out.
        min_power : float, optional
            Lower bound on :attr:`Motor.nominal_power` [W]; unknown power is left out.
        commutation : str, optional
            ``DC`` or ``BLDC``.
        """
        out = []
        for m in self.motors:
            if family is not None and m.family.casefold() != family.strip().casefold():
                continue
            if voltage is not None and not abs(m.nominal_voltage - voltage) <= 1e-3:
                continue
            if max_mass is not None and not m.mass <= max_mass:
                continue
            if min_power is not None and not m.nominal_power >= min_power:
                continue
            if commutation is not None and m.commutation.casefold() != commutation.casefold():
                continue
            out.append(m)
        return tuple(out)

    def subset(self, motors: Iterable[str | Motor]) -> Catalog:
        """Catalog restricted to the given motors (with all their compatible gearheads)."""
        chosen = [self.motor(m) for m in motors]
        keys = {m.key for m in chosen}
        gear_keys = {g for k in keys for g in self._compat[k]}
        gearheads = [g for g in self.gearheads if g.key in gear_keys]
        compat = {k: self._compat[k] for k in keys}
        return Catalog(chosen, gearheads, compat, description=self.description, sources=self.sources, reference_drive=self._reference)

    @property
    def reference_drive(self) -> tuple[Motor, Gearhead] | None:
        """The paper's reference drive (motor, gearhead), if the catalog names one."""
        if self._reference is None:
            return None
        return self.motor(self._reference[0]), self.gearhead(self._reference[1])


def _resolve_compat(parts: _Parts, motors: Sequence[Motor], gearheads: Sequence[Gearhead]) -> dict[str, list[str]]:
    motor_index, gear_index = _Index(motors, "motor"), _Index(gearheads, "gearhead")
    compat: dict[str, list[str]] = {m.key: [] for m in motors}
    mgdb_compat: dict[str, list[str]] = {}
    for motor_key, gear_keys, location in parts.pairs:
        try:
            motor = motor_index.get(motor_key)
            gears = [gear_index.get(k).key for k in gear_keys]
        except CatalogError as exc:
            raise CatalogError(f"catalog file row {location}: {exc}") from None
        compat[motor.key].extend(gears)
        mgdb_compat[motor_key] = gears
    for rule in parts.rules:
        try:
            motor = motor_index.get(rule.motor)
            compat[motor.key].extend(_rule_gearheads(rule, gearheads, gear_index, mgdb_compat, motor_index, compat))
        except CatalogError as exc:
            raise CatalogError(f"catalog file {rule.location}: compatibility of {rule.motor!r}: {exc}") from None
    return compat


def _rule_gearheads(
    rule: _CompatRule,
    gearheads: Sequence[Gearhead],
    gear_index: _Index,
    mgdb_compat: Mapping[str, list[str]],
    motor_index: _Index,
    compat: Mapping[str, list[str]],
) -> list[str]:
    known_families = {g.family for g in gearheads}
    for family in rule.families:
        if family not in known_families:
            close = difflib.get_close_matches(family, sorted(known_families), n=3)
            raise CatalogError(f"unknown gearhead family {family!r}" + (f"; close matches: {', '.join(close)}" if close else ""))
    out = [g.key for g in gearheads if g.family in rule.families]
    out += [gear_index.get(k).key for k in rule.gearheads]
    if rule.like:
        like = motor_index.get(rule.like)
        out += mgdb_compat.get(rule.like, compat.get(like.key, []))
    return out


def _assemble(parts: _Parts) -> Catalog:
    motor_raws = _merge_same_product(parts.motors, "motor")
    gear_raws = _merge_same_product(parts.gearheads, "gearhead")
    motors = [_build_motor(r) for r in motor_raws]
    gearheads = [_build_gearhead(r) for r in gear_raws]
    compat = _resolve_compat(parts, motors, gearheads)
    sources = dict(parts.sources)
    sources.setdefault("MGDB", "Motor-Gearbox Database, github.com/ekrimsk/MGDB (scraped maxon datasheets)")
    return Catalog(
        motors,
        gearheads,
        compat,
        description=" ".join(parts.description),
        sources=sources,
        reference_drive=parts.reference,
    )


# ---------------------------------------------------------------------------------------------
# Public loading functions
# ---------------------------------------------------------------------------------------------


def _origin_of(path: Path, shipped: bool) -> str:
    if not shipped:
        return "user"
    return "mgdb" if path.name.startswith("mgdb_") else "curated"


def _directory_parts(directory: Path, shipped: bool) -> _Parts:
    if not directory.is_dir():
        raise CatalogError(f"catalog directory {directory} does not exist; it must hold {', '.join(CATALOG_FILES)}.")
    parts = _Parts()
    for name in CATALOG_FILES:
        path = directory / name
        if not path.exists():
            raise CatalogError(f"catalog file {path} does not exist; a catalog directory must hold {', '.join(CATALOG_FILES)}.")
        _read_file(path, parts, _origin_of(path, shipped))
    return parts


@lru_cache(maxsize=4)
def _load_directory_cached(directory: str) -> Catalog:
    return _assemble(_directory_parts(Path(directory), shipped=True))


def load_catalog(directory: str | Path | None = None) -> Catalog:
    """Load the shipped catalog, a directory of the same layout, or the shipped one plus a user file.

    Parameters
    ----------
    directory : path, optional
        ``None``: the shipped catalog (:func:`biped_ocp.paths.catalog_dir`,
        ``$BIPED_OCP_CATALOG_DIR`` overrides). A directory: the five catalog files there (see
        ``CATALOG_FILES``). A file (curated-form YAML or MGDB-format CSV): the shipped catalog with
        the file's records added (what a problem's ``catalog:`` entry means). Cached per path and
        file version.

    Returns
    -------
    Catalog
        Merged MGDB + curated (+ user) catalog.

    Raises
    ------
    CatalogError
        A missing file or column, an unusable value, a duplicate key.
    """
    path = Path(directory) if directory is not None else catalog_dir()
    if path.is_file():
        stat = path.stat()
        return _load_with_user_file_cached(str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    return _load_directory_cached(str(path.resolve()))


@lru_cache(maxsize=4)
def _load_with_user_file_cached(path: str, mtime_ns: int, size: int) -> Catalog:
    return load_catalog_files([path], include_default=True)


def load_catalog_files(paths: Sequence[str | Path], *, include_default: bool = False, strict: bool = False) -> Catalog:
    """Load user catalog files, optionally on top of the shipped catalog.

    Parameters
    ----------
    paths : sequence of path
        Catalog YAMLs of the curated form (``motors``, ``gearheads``, ``compatibility``, ...),
        MGDB-format CSVs (motors: header with ``k_t``; gearheads: header with ``ratio``;
        compatibility: rows ``motor_key, gearhead_key, ...`` without header) or catalog directories.
    include_default : bool
        Add the shipped catalog first (user records with the same key or order number are merged
        into it, user values first).
    strict : bool
        Raise :class:`CatalogError` listing every row of the user files that breaks a consistency
        rule (:func:`check_catalog`); by default such rows load and are reported by the check only.

    Returns
    -------
    Catalog
    """
    parts = _directory_parts(catalog_dir(), shipped=True) if include_default else _Parts()
    user = _Parts()
    for raw_path in paths:
        path = Path(raw_path)
        if path.is_dir():
            sub = _directory_parts(path, shipped=False)
            _extend_parts(user, sub)
        else:
            _read_file(path, user, "user")
    # user records first so that their values win when merged with shipped ones
    merged = _Parts(
        motors=user.motors + parts.motors,
        gearheads=user.gearheads + parts.gearheads,
        pairs=parts.pairs + user.pairs,
        rules=parts.rules + user.rules,
        description=parts.description + user.description,
        sources={**parts.sources, **user.sources},
        reference=user.reference or parts.reference,
    )
    catalog = _assemble(merged)
    if strict:
        _raise_user_findings(catalog)
    return catalog


def _raise_user_findings(catalog: Catalog) -> None:
    findings = [f for f in check_catalog(catalog) if _is_user_row(catalog, f)]
    if findings:
        raise CatalogError(
            f"{len(findings)} catalog row(s) break the datasheet consistency rules: "
            + "; ".join(str(f) for f in findings)
            + ". Fix the values or load without strict checking."
        )


def _is_user_row(catalog: Catalog, finding: Finding) -> bool:
    record = catalog.motor(finding.key) if finding.kind == "motor" else catalog.gearhead(finding.key)
    return "user" in record.locations


def _extend_parts(into: _Parts, other: _Parts) -> None:
    into.motors += other.motors
    into.gearheads += other.gearheads
    into.pairs += other.pairs
    into.rules += other.rules
    into.description += other.description
    into.sources.update(other.sources)
    into.reference = other.reference or into.reference


def load_catalog_path(path: str | Path | None) -> Catalog:
    """The shipped catalog for ``None``, a catalog directory, or a single user catalog file."""
    if path is None:
        return load_catalog()
    path = Path(path)
    if path.is_dir():
        return load_catalog(path)
    return load_catalog_files([path])


# ---------------------------------------------------------------------------------------------
# Consistency checks
# ---------------------------------------------------------------------------------------------

#: maxon's product rule k_n [rpm/V] * k_t [mN m/A] = 30000/pi (speed and torque constants are one constant in SI).
KN_KT_PRODUCT = 30000.0 / math.pi
#: Families whose motors have iron in the magnetic circuit (slotted or flat EC motors).
IRON_CORE_FAMILIES = ("EC flat", "EC-i", "EC 45 flat", "EC 60 flat", "EC 90 flat", "EC 32 flat", "EC frameless")


@dataclass(frozen=True)
class Finding:
    """One catalog row that breaks a consistency rule.

    Attributes
    ----------
    kind : str
        ``motor`` or ``gearhead``.
    key : str
        Record key.
    field : str
        The checked field.
    rule : str
        Rule name (see :data:`MOTOR_RULES`, :data:`GEARHEAD_RULES`).
    expected : float
        Value the rule expects (SI).
    found : float
        Value in the catalog (SI).
    tolerance : str
        Accepted deviation, as text.
    row : str
        ``file:line`` of the row the checked value came from.
    """

    kind: str
    key: str
    field: str
    rule: str
    expected: float
    found: float
    tolerance: str
    row: str

    @property
    def deviation(self) -> float:
        """Relative deviation found / expected - 1 [1] (``nan`` if expected is 0)."""
        return self.found / self.expected - 1.0 if self.expected else NAN

    def __str__(self) -> str:
        dev = f"{100 * self.deviation:+.1f} %" if math.isfinite(self.deviation) else "n/a"
        return (
            f"{self.kind} {self.key} [{self.row}] {self.field}: found {self.found:.6g}, expected {self.expected:.6g} "
            f"({dev}, allowed {self.tolerance}) rule {self.rule}"
        )


@dataclass(frozen=True)
class Rule:
    """A consistency rule: a name, a doc with the tolerance's justification, and the check."""

    name: str
    doc: str
    check: Callable[[Any], Finding | None]


def _relative(record: Motor | Gearhead, kind: str, field_name: str, rule: str, expected: float, lo: float, hi: float) -> Finding | None:
    """Finding if found/expected - 1 lies outside [lo, hi]; skipped when data are missing/derived."""
    found = float(getattr(record, field_name))
    if not record.is_measured(field_name) or not (math.isfinite(expected) and expected > 0):
        return None
    deviation = found / expected - 1.0
    if lo <= deviation <= hi:
        return None
    tol = f"+/-{100 * hi:g} %" if lo == -hi else f"{100 * lo:+g} % .. {100 * hi:+g} %"
    return Finding(kind, record.key, field_name, rule, expected, found, tol, record.origin(field_name))


def _known(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _rule_kn_kt(m: Motor) -> Finding | None:
    """k_n * k_t = 30000/pi (rpm/V x mN m/A = 9549); tolerance 2 %.

    maxon prints both constants to 3 significant digits (relative rounding up to 0.5 % each, so up to
    1 % on the product); the curated full datasheets agree to 0.5 %. 2 % is twice the rounding
    bound. Skipped when k_n is derived (then it is 1/k_e by construction).
    """
    if not (_known(m.torque_constant) and m.is_measured("speed_constant")):
        return None
    expected = KN_KT_PRODUCT / (m.torque_constant * 1000.0) * RPM
    return _relative(m, "motor", "speed_constant", "speed_constant_x_torque_constant", expected, -0.02, 0.02)


def _rule_stall_torque(m: Motor) -> Finding | None:
    """Stall torque = k_t U / R; tolerance 3 %.

    Three rounded factors (3 significant digits, up to 0.5 % each) bound the rounding at 1.5 %; the
    full datasheets agree to 0.5 %. The EC-i 40 488607 row (2.08 N m printed, 4.39 N m from its own
    k_t, U and R) is the known break.
    """
    if not _known(m.torque_constant, m.nominal_voltage, m.resistance):
        return None
    expected = m.torque_constant * m.nominal_voltage / m.resistance
    return _relative(m, "motor", "stall_torque", "stall_torque_vs_kt_U_over_R", expected, -0.03, 0.03)


def _rule_stall_current(m: Motor) -> Finding | None:
    """Stall current = U / R; tolerance 3 % (two rounded factors, as for the stall torque)."""
    if not _known(m.nominal_voltage, m.resistance):
        return None
    return _relative(m, "motor", "stall_current", "stall_current_vs_U_over_R", m.nominal_voltage / m.resistance, -0.03, 0.03)


def _rule_no_load_speed(m: Motor) -> Finding | None:
    """No-load speed = (U - I_0 R) k_n; tolerance 5 %.

    k_n is the printed speed constant, or 1/k_e. maxon's no-load speed is measured: the brush
    voltage drop of graphite brushes (a few tenths of a volt, several % at 12 V and below), bearing and
    iron losses make it lower than the ideal value; over the 640 MGDB rows and the curated rows the
    deviation spans -3.9 % (RE 65 24 V) to +0.7 % apart from a few rows that are off by 30-50 %
    (a round 4500/6000 rpm speed in place of the no-load speed). 5 % keeps every rounding and
    brush-drop case and flags those.
    """
    kn = m.speed_constant if m.is_measured("speed_constant") else 1.0 / m.back_emf_constant
    if not _known(kn, m.nominal_voltage, m.no_load_current, m.resistance):
        return None
    expected = (m.nominal_voltage - m.no_load_current * m.resistance) * kn
    return _relative(m, "motor", "no_load_speed", "no_load_speed_vs_U_minus_I0_R_times_kn", expected, -0.05, 0.05)


def _is_iron_core(m: Motor) -> bool:
    family = m.family.casefold()
    return any(family.startswith(f.casefold()) for f in IRON_CORE_FAMILIES)


def _rule_nominal_torque(m: Motor) -> Finding | None:
    """Nominal torque = k_t (I_N - I_0); tolerance -3 % .. +3 % (ironless), -3 % .. +20 % (iron-core).

    For ironless windings (RE, DCX, EC-4pole) the relation holds to 1 % in every full datasheet. In
    iron-core motors (EC flat, EC-i) most of I_0 is speed-dependent iron loss, so maxon's printed
    nominal torque lies 9-17 % above k_t (I_N - I_0); up to +20 % is accepted there.
    """
    if not (_known(m.torque_constant, m.nominal_current, m.no_load_current) and m.is_measured("nominal_current")):
        return None
    expected = m.torque_constant * (m.nominal_current - m.no_load_current)
    hi = 0.20 if _is_iron_core(m) else 0.03
    return _relative(m, "motor", "nominal_torque", "nominal_torque_vs_kt_times_IN_minus_I0", expected, -0.03, hi)


def _rule_mechanical_time_constant(m: Motor) -> Finding | None:
    """Mechanical time constant = R I_m / (k_t k_e); tolerance 3 % (four rounded factors, 2 %)."""
    if not _known(m.resistance, m.rotor_inertia, m.torque_constant, m.back_emf_constant):
        return None
    expected = m.resistance * m.rotor_inertia / (m.torque_constant * m.back_emf_constant)
    return _relative(m, "motor", "mechanical_time_constant", "mechanical_time_constant_vs_R_Im_over_kt_ke", expected, -0.03, 0.03)


def _ordering(record: Motor | Gearhead, kind: str, low: str, high: str, rule: str) -> Finding | None:
    a, b = float(getattr(record, low)), float(getattr(record, high))
    if not _known(a, b) or not (record.is_measured(low) or record.is_measured(high)) or a <= b:
        return None
    return Finding(kind, record.key, low, rule, b, a, f"{low} <= {high}", record.origin(low))


def _rule_currents(m: Motor) -> Finding | None:
    """No-load current < nominal current <= stall current (exact ordering, no tolerance)."""
    return _ordering(m, "motor", "no_load_current", "nominal_current", "no_load_current_below_nominal_current") or _ordering(
        m, "motor", "nominal_current", "stall_current", "nominal_current_below_stall_current"
    )


def _rule_speeds(m: Motor) -> Finding | None:
    """Nominal speed <= no-load speed (exact ordering)."""
    return _ordering(m, "motor", "nominal_speed", "no_load_speed", "nominal_speed_below_no_load_speed")


def _rule_efficiency(g: Gearhead) -> Finding | None:
    """Efficiency in (0, 1] (positivity is enforced at load time)."""
    if g.efficiency <= 1.0:
        return None
    return Finding("gearhead", g.key, "efficiency", "efficiency_at_most_1", 1.0, g.efficiency, "<= 1", g.origin("efficiency"))


def _rule_gear_torques(g: Gearhead) -> Finding | None:
    """Max. continuous output torque <= max. intermittent output torque (exact)."""
    return _ordering(g, "gearhead", "max_continuous_torque", "max_intermittent_torque", "continuous_torque_at_most_intermittent")


def _rule_gear_ratio(g: Gearhead) -> Finding | None:
    """Ratio >= 1: a gearhead reduces speed (exact)."""
    if g.ratio >= 1.0:
        return None
    return Finding("gearhead", g.key, "ratio", "ratio_at_least_1", 1.0, g.ratio, ">= 1", g.origin("ratio"))


def _rule_gear_fraction(g: Gearhead) -> Finding | None:
    """Ratio = its exact fraction (e.g. 16224/245), relative tolerance 1e-4 (4-decimal printing)."""
    if not g.ratio_fraction or not g.is_measured("ratio"):
        return None
    return _relative(g, "gearhead", "ratio", "ratio_vs_fraction", float(Fraction(g.ratio_fraction)), -1e-4, 1e-4)


#: Motor rules, in the order they are reported.
MOTOR_RULES: tuple[Rule, ...] = tuple(
    Rule(fn.__name__[6:], fn.__doc__ or "", fn)
    for fn in (
        _rule_kn_kt,
        _rule_stall_torque,
        _rule_stall_current,
        _rule_no_load_speed,
        _rule_nominal_torque,
        _rule_mechanical_time_constant,
        _rule_currents,
        _rule_speeds,
    )
)
#: Gearhead rules.
GEARHEAD_RULES: tuple[Rule, ...] = tuple(
    Rule(fn.__name__[6:], fn.__doc__ or "", fn)
    for fn in (_rule_efficiency, _rule_gear_torques, _rule_gear_ratio, _rule_gear_fraction)
)


def check_catalog(catalog: Catalog) -> list[Finding]:
    """Every row of ``catalog`` that breaks a datasheet consistency rule.

    Motor rules: k_n k_t = 9549 (rpm/V x mN m/A, 2 %), stall torque = k_t U/R (3 %), stall current =
    U/R (3 %), no-load speed = (U - I_0 R) k_n (5 %), nominal torque = k_t (I_N - I_0) (3 %, iron-core
    +20 %), mechanical time constant = R I_m/(k_t k_e) (3 %), current and speed ordering. Gearhead
    rules: efficiency <= 1, continuous <= intermittent torque, ratio >= 1, ratio = its exact fraction. A rule whose inputs are missing, or whose checked value was derived
    from the other fields, is skipped (not reported). See each rule's docstring for its tolerance.

    Parameters
    ----------
    catalog : Catalog

    Returns
    -------
    list of Finding
        Sorted by kind, key and rule.
    """
    findings = [f for m in catalog.motors for rule in MOTOR_RULES if (f := rule.check(m)) is not None]
    findings += [f for g in catalog.gearheads for rule in GEARHEAD_RULES if (f := rule.check(g)) is not None]
    return sorted(findings, key=lambda f: (f.kind != "motor", f.key, f.rule))


def format_findings(findings: Sequence[Finding]) -> str:
    """One line per finding (the text ``biped-ocp catalog check`` prints)."""
    return "\n".join(str(f) for f in findings)


def motor_as_dict(motor: Motor) -> dict[str, Any]:
    """Plain dict of a motor (for JSON output), NaN/inf as None / "inf"."""
    return _record_dict(motor)


def gearhead_as_dict(gearhead: Gearhead) -> dict[str, Any]:
    """Plain dict of a gearhead (for JSON output)."""
    return _record_dict(gearhead)


def _record_dict(record: Motor | Gearhead) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in fields(record):
        value = getattr(record, f.name)
        if isinstance(value, float):
            value = None if math.isnan(value) else ("inf" if math.isinf(value) else value)
        elif isinstance(value, Mapping):
            value = dict(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def with_values(record: Motor | Gearhead, **changes: Any) -> Motor | Gearhead:
    """Copy of ``record`` with fields changed (provenance marked ``user override``)."""
    provenance = dict(record.provenance)
    provenance.update({name: "user override" for name in changes})
    return replace(record, provenance=MappingProxyType(provenance), **changes)
