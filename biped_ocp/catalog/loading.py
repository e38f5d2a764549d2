"""Reading catalog files into parts, merging records of one product, building records and the
:class:`Catalog`; the public loading functions."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType

import numpy as np

from biped_ocp.catalog.checks import (
    Finding,
    check_catalog,
    range_findings,
)
from biped_ocp.catalog.curated import (
    YAML_TOP_KEYS,
    _CompatRule,
    _parse_yaml_compat,
    _parse_yaml_gearhead,
    _parse_yaml_motor,
    _read_yaml,
    _unknown_key_error,
)
from biped_ocp.catalog.parsers import (
    MGDB_GEARHEAD_COLUMNS,
    MGDB_MOTOR_COLUMNS,
    _parse_mgdb_compat,
    _parse_mgdb_gearheads,
    _parse_mgdb_motors,
    _Raw,
    _read_csv,
)
from biped_ocp.catalog.queries import (
    Catalog,
    _Index,
)
from biped_ocp.catalog.records import (
    CATALOG_FILES,
    GEARHEAD_FLOAT_FIELDS,
    MOTOR_FLOAT_FIELDS,
    NAN,
    Gearhead,
    Motor,
)
from biped_ocp.errors import CatalogError
from biped_ocp.paths import catalog_dir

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
        raise CatalogError(
            f"catalog file {path} is empty; an MGDB-format CSV has a header line (key,...) and one row per item."
        )
    header = [cell.strip() for cell in rows[0]]
    if header and header[0] == "key" and not any(any(c.strip() for c in row) for row in rows[1:]):
        raise CatalogError(
            f"catalog file {path} has a header (line 1) but no rows; allowed: one row per motor or "
            "gearhead below the header."
        )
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
    parts.gearheads += [
        _parse_yaml_gearhead(path, lines, i, e, origin) for i, e in enumerate(data.get("gearheads") or [])
    ]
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
        raise CatalogError(
            f"catalog file {path} does not exist; give a catalog YAML (.yaml), an MGDB-format CSV (.csv) or a "
            "catalog directory."
        )
    else:
        raise CatalogError(
            f"catalog file {path}: unknown file type {suffix!r}; allowed: .yaml, .yml (curated form), "
            ".csv (MGDB format), or a directory."
        )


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
            v[name] = float(value)
            raw.provenance[name] = f"derived: {formula}"

    def get(name: str) -> np.float64:
        # NumPy floats: a division by zero gives inf or NaN (not an exception), and put() skips those
        return np.float64(v.get(name, NAN))

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        put("back_emf_constant", get("torque_constant"), "k_e = k_t (SI)")
        put("speed_constant", 1.0 / get("back_emf_constant"), "k_n = 1 / k_e")
        put("stall_current", get("nominal_voltage") / get("resistance"), "U / R")
        put("stall_torque", get("torque_constant") * get("nominal_voltage") / get("resistance"), "k_t U / R")
        put("nominal_torque", get("torque_constant") * (get("nominal_current") - get("no_load_current")), "k_t (I_N - I_0)")
        put(
            "nominal_speed",
            get("no_load_speed")
            - get("resistance") * get("nominal_torque") / (get("torque_constant") * get("back_emf_constant")),
            "omega_0 - R tau_N / (k_t k_e)",
        )
        put(
            "mechanical_time_constant",
            get("resistance") * get("rotor_inertia") / (get("torque_constant") * get("back_emf_constant")),
            "R I_m / (k_t k_e)",
        )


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
            raise CatalogError(
                f"unknown gearhead family {family!r}" + (f"; close matches: {', '.join(close)}" if close else "")
            )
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
            raise CatalogError(
                f"catalog file {path} does not exist; a catalog directory must hold {', '.join(CATALOG_FILES)}."
            )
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
    _check_user_records(user, parts)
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
    _raise_out_of_range(catalog)
    if strict:
        _raise_user_findings(catalog)
    return catalog


def _raise_out_of_range(catalog: Catalog) -> None:
    """A user row with a value outside its physical range is refused, strict or not."""
    records = [r for r in list(catalog.motors) + list(catalog.gearheads) if "user" in r.locations]
    findings = [f for r in records for f in range_findings(r)]
    if findings:
        raise CatalogError(
            f"{len(findings)} catalog value(s) outside their physical range: "
            + "; ".join(f"{f.kind} {f.key} [{f.row}] {f.field}: value {f.found:.6g}, allowed {f.tolerance}"
                        for f in findings)
            + ". A value this far out is a unit mistake or a typo; fix it in the file."
        )


def _names(raw: _Raw) -> list[str]:
    """Key and order numbers a record answers to (MGDB keys are ``MM_<order number>``)."""
    names = [raw.key, *raw.aliases, str(raw.values.get("order_number", ""))]
    out = []
    for name in names:
        name = name.strip()
        for variant in (name, name[3:] if name.startswith("MM_") else ""):
            if variant and variant not in out:
                out.append(variant)
    return out


def _location(raw: _Raw) -> str:
    return ", ".join(raw.locations.values())


def _check_user_records(user: _Parts, shipped: _Parts) -> None:
    """User records: no key or order number twice in the user files, and none of the shipped catalog's
    unless the record says ``overrides: true`` (then its name carries where it came from, so that the
    model summary names the user's record)."""
    for kind, user_raws, shipped_raws in (
        ("motor", user.motors, shipped.motors),
        ("gearhead", user.gearheads, shipped.gearheads),
    ):
        seen: dict[str, _Raw] = {}
        for raw in user_raws:
            for name in _names(raw):
                first = seen.get(name)
                if first is not None and first is not raw:
                    what = "key" if name in (raw.key, first.key) else "order number"
                    raise CatalogError(
                        f"catalog file row {_location(raw)}: {kind} {what} {name!r} is also the {what} of the "
                        f"{kind} at {_location(first)}; allowed: each key and order number once in the user "
                        "catalog files."
                    )
                seen.setdefault(name, raw)
        if not shipped_raws:
            continue
        index: dict[str, _Raw] = {}
        for raw in shipped_raws:
            for name in _names(raw):
                index.setdefault(name, raw)
        for raw in user_raws:
            hit = next(((n, index[n]) for n in _names(raw) if n in index), None)
            if hit is None:
                continue
            name, ship = hit
            if not raw.overrides:
                raise CatalogError(
                    f"catalog file row {_location(raw)}: {kind} {raw.key!r} has the key or order number {name!r} "
                    f"of the shipped {kind} {ship.key!r} ({_location(ship)}), which it would silently replace; "
                    f"allowed: a key and order number of its own, or 'overrides: true' on the entry (an "
                    f"'overrides' column with 1 in a CSV) to replace the shipped record."
                )
            label = str(raw.values.get("name") or ship.values.get("name") or raw.key)
            raw.values["name"] = f"{label} [user record {_location(raw)}, replaces {ship.key}]"
            raw.provenance["name"] = "user override"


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
