"""Motor drivers (servo controllers): the table ``catalogs/maxon_drivers.yaml`` and the limits of a
problem's ``actuators.driver``.

What the screen and step 3 use is a :class:`DriverLimits` (all SI): the voltage the output stage can
apply to the motor, the peak current it clips to, the continuous current rating, and the supply (bus)
voltage for the supply-side figures (bus current, regeneration). :func:`resolve_driver` makes it from
the problem's fields and the table, explicit figures first.

>>> limits = resolve_driver(None, 24.0)          # no driver in the problem: the paper's model
>>> limits.max_output_voltage, limits.peak_current
(24.0, inf)
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from biped_ocp.errors import CatalogError
from biped_ocp.paths import catalog_dir
from biped_ocp.spec.driver import Driver

#: File name of the driver table in the catalog directory.
DRIVERS_FILE = "maxon_drivers.yaml"
_ENTRY_KEYS = frozenset(
    {
        "key",
        "name",
        "order_number",
        "supply_voltage_v",
        "max_output_voltage_fraction",
        "continuous_current_a",
        "peak_current_a",
        "peak_current_duration_s",
        "pwm_frequency_hz",
        "provenance",
    }
)
_NUMBERS = (
    "max_output_voltage_fraction",
    "continuous_current_a",
    "peak_current_a",
    "peak_current_duration_s",
    "pwm_frequency_hz",
)


@dataclass(frozen=True)
class DriverRecord:
    """One driver of the table.

    Attributes
    ----------
    key, name, order_number : str
    supply_voltage_range : tuple of float
        Nominal supply voltage range (min, max) [V].
    max_output_voltage_fraction : float
        Max. output voltage / supply voltage [1] (PWM duty-cycle limit).
    continuous_current : float
        Continuous output current [A].
    peak_current : float
        Peak output current [A].
    peak_current_duration : float
        How long the peak current may flow [s].
    pwm_frequency : float
        [Hz]
    provenance : Mapping[str, str]
        Field -> ``source:<ID>`` or ``recalled``.
    location : str
        ``file:line`` of the entry.
    """

    key: str
    name: str
    order_number: str
    supply_voltage_range: tuple[float, float]
    max_output_voltage_fraction: float
    continuous_current: float
    peak_current: float
    peak_current_duration: float
    pwm_frequency: float
    provenance: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    location: str = ""


@dataclass(frozen=True)
class DriverLimits:
    """What the driver imposes on every motor (SI units).

    Attributes
    ----------
    supply_voltage : float
        Supply (bus) voltage [V].
    pwm_headroom : float
        Share of the supply the output stage cannot apply [1].
    max_output_voltage : float
        Voltage limit at the motor terminals, (1 - pwm_headroom) x supply [V]: the clip of step 3
        and the screen's voltage limit.
    peak_current : float
        Current the driver limits the motor to [A] (``inf``: no driver limit).
    continuous_current : float
        Continuous current rating [A], compared with the RMS current (``inf``: unchecked).
    model : str
        Key of the table's driver, or "" for explicit figures only.
    record : DriverRecord or None
        The table's entry, if one was named.
    """

    supply_voltage: float
    pwm_headroom: float = 0.0
    max_output_voltage: float = math.nan
    peak_current: float = math.inf
    continuous_current: float = math.inf
    model: str = ""
    record: DriverRecord | None = None

    def __post_init__(self) -> None:
        if math.isnan(self.max_output_voltage):
            object.__setattr__(self, "max_output_voltage", (1.0 - self.pwm_headroom) * self.supply_voltage)

    def describe(self) -> str:
        """One line for summaries, e.g.
        ``ESCON 50/5 (409510): 24 V supply, 23.52 V at the motor (PWM headroom 2 %), 15 A peak, 5 A continuous``."""
        name = (
            f"{self.model} ({self.record.order_number})"
            if self.record and self.record.order_number
            else (self.model or "driver")
        )
        peak = f"{self.peak_current:g} A peak" if math.isfinite(self.peak_current) else "no peak-current limit"
        cont = (
            f"{self.continuous_current:g} A continuous"
            if math.isfinite(self.continuous_current)
            else ("continuous current unchecked")
        )
        return (
            f"{name}: {self.supply_voltage:g} V supply, {self.max_output_voltage:.4g} V at the motor "
            f"(PWM headroom {100 * self.pwm_headroom:g} %), {peak}, {cont}"
        )


def load_drivers(path: str | Path | None = None) -> tuple[DriverRecord, ...]:
    """Read the driver table (default ``catalogs/maxon_drivers.yaml`` of :func:`biped_ocp.paths.catalog_dir`).

    Raises
    ------
    CatalogError
        Missing file, YAML errors, unknown keys, values that are not positive numbers, duplicate
        keys or order numbers (naming both lines).
    """
    path = Path(path) if path is not None else catalog_dir() / DRIVERS_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CatalogError(f"driver table {path} cannot be read ({exc.strerror}).") from None
    try:
        data = YAML(typ="rt").load(text)
    except YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}" if mark is not None else ""
        raise CatalogError(f"driver table {path}{where}: not valid YAML ({getattr(exc, 'problem', exc)}).") from None
    entries = data.get("drivers") if isinstance(data, Mapping) else None
    if not isinstance(entries, Sequence) or isinstance(entries, str):
        raise CatalogError(f"driver table {path}, line 1: needs a 'drivers:' list of entries.")
    records: list[DriverRecord] = []
    seen: dict[str, str] = {}
    for i, entry in enumerate(entries):
        line = entries.lc.item(i)[0] + 1 if hasattr(entries, "lc") else 0
        record = _record(path, line, entry)
        for name in (record.key.casefold(), record.order_number):
            if name and name in seen:
                raise CatalogError(
                    f"driver table {path}, line {line}: {name!r} duplicates the entry at {seen[name]}; "
                    "allowed: each key and order number once."
                )
            if name:
                seen[name] = record.location
        records.append(record)
    return tuple(records)


def _record(path: Path, line: int, entry: Any) -> DriverRecord:
    where = f"driver table {path}, line {line}"
    if not isinstance(entry, Mapping):
        raise CatalogError(f"{where}: an entry must be a mapping of {', '.join(sorted(_ENTRY_KEYS))}.")
    unknown = sorted(set(map(str, entry)) - _ENTRY_KEYS)
    if unknown:
        close = difflib.get_close_matches(unknown[0], sorted(_ENTRY_KEYS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise CatalogError(f"{where}: unknown key {unknown[0]!r}{hint}; allowed: {', '.join(sorted(_ENTRY_KEYS))}.")
    values: dict[str, float] = {}
    for name in _NUMBERS:
        value = entry.get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise CatalogError(f"{where}, {name}: value {value!r} is not a number > 0; allowed: a positive number.")
        values[name] = float(value)
    if values["max_output_voltage_fraction"] > 1.0:
        raise CatalogError(
            f"{where}, max_output_voltage_fraction: value {values['max_output_voltage_fraction']} "
            "is above 1; allowed: a fraction in (0, 1]."
        )
    supply = entry.get("supply_voltage_v")
    if (
        not isinstance(supply, Sequence)
        or len(supply) != 2
        or not all(isinstance(v, (int, float)) for v in supply)
        or not 0 < supply[0] <= supply[1]
    ):
        raise CatalogError(f"{where}, supply_voltage_v: value {supply!r}; allowed: [min, max] with 0 < min <= max [V].")
    key = str(entry.get("key") or "").strip()
    if not key:
        raise CatalogError(f"{where}, key: missing; allowed: a short name such as 'ESCON 50/5'.")
    return DriverRecord(
        key=key,
        name=str(entry.get("name", "")),
        order_number=str(entry.get("order_number") or "").strip(),
        supply_voltage_range=(float(supply[0]), float(supply[1])),
        max_output_voltage_fraction=values["max_output_voltage_fraction"],
        continuous_current=values["continuous_current_a"],
        peak_current=values["peak_current_a"],
        peak_current_duration=values["peak_current_duration_s"],
        pwm_frequency=values["pwm_frequency_hz"],
        provenance=MappingProxyType({str(k): str(v) for k, v in (entry.get("provenance") or {}).items()}),
        location=f"{path.name}:{line}",
    )


def find_driver(name: str, drivers: Sequence[DriverRecord] | None = None) -> DriverRecord:
    """The table's driver by key (case-insensitive, spaces ignored) or order number.

    Raises
    ------
    CatalogError
        Unknown name, with close matches.
    """
    drivers = load_drivers() if drivers is None else drivers
    folded = str(name).strip().casefold().replace(" ", "")
    for record in drivers:
        if folded in (record.key.casefold().replace(" ", ""), record.order_number):
            return record
    names = [d.key for d in drivers]
    close = difflib.get_close_matches(str(name), names, n=3, cutoff=0.5)
    hint = f" Close matches: {', '.join(close)}." if close else ""
    raise CatalogError(
        f"unknown driver {name!r}: not a key or order number of {DRIVERS_FILE}.{hint} Allowed: {', '.join(names)}."
    )


def resolve_driver(
    driver: Driver | None, supply_voltage_v: float, drivers: Sequence[DriverRecord] | None = None
) -> DriverLimits:
    """Limits of a problem's ``actuators.driver`` (None: the paper's model, full supply, no driver limits).

    Parameters
    ----------
    driver : biped_ocp.spec.driver.Driver or None
    supply_voltage_v : float
        ``actuators.supply_voltage_v`` [V], the supply when the driver does not give one.
    drivers : sequence of DriverRecord, optional
        The table (default :func:`load_drivers`), read only when ``driver.model`` is set.

    Raises
    ------
    CatalogError
        Unknown model, or a supply voltage outside the model's rated range.
    """
    if driver is None:
        return DriverLimits(supply_voltage=float(supply_voltage_v))
    record = find_driver(driver.model, drivers) if driver.model else None
    supply = float(driver.supply_voltage_v or supply_voltage_v)
    if record is not None:
        lo, hi = record.supply_voltage_range
        if not lo <= supply <= hi:
            raise CatalogError(
                f"actuators.driver: supply voltage {supply:g} V is outside the rated range of "
                f"{record.key} ({record.location}); allowed: {lo:g}-{hi:g} V."
            )
    if driver.pwm_headroom == "datasheet":
        if record is None:
            raise CatalogError(
                "actuators.driver.pwm_headroom: 'datasheet' needs a driver model from "
                f"{DRIVERS_FILE}; allowed: a number in [0, 0.5) or a model."
            )
        headroom = 1.0 - record.max_output_voltage_fraction
    else:
        headroom = float(driver.pwm_headroom)

    def pick(explicit: float | None, table: float | None) -> float:
        if explicit is not None:
            return float(explicit)
        return float(table) if table is not None else math.inf

    return DriverLimits(
        supply_voltage=supply,
        pwm_headroom=headroom,
        peak_current=pick(driver.peak_current_a, record.peak_current if record else None),
        continuous_current=pick(driver.continuous_current_a, record.continuous_current if record else None),
        model=record.key if record else "",
        record=record,
    )
