"""Catalog records: :class:`Motor` and :class:`Gearhead` (SI units, provenance per field), the
catalog file names, and conversion of records to plain dicts."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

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
    backdrive_efficiency : float
        Efficiency eta_back (0, 1] [1] when the load drives the motor (the motor then needs eta_back
        times the lossless torque); ``nan`` where not given, and then :attr:`back_efficiency` is
        ``efficiency``: maxon datasheets give one "max. efficiency" figure per gearhead and no
        separate back-driving value (maxon gearhead catalog pages, e.g. GP 32 C 166940), so the
        plant (:class:`biped_ocp.model.actuator.Gearhead`) and the screen assume the same loss
        both ways unless a curated or user catalog row gives ``backdrive_efficiency``.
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
    backdrive_efficiency: float = math.nan
    aliases: tuple[str, ...] = ()
    provenance: Mapping[str, str] = field(default_factory=_frozen_map, compare=False, hash=False)
    locations: Mapping[str, str] = field(default_factory=_frozen_map, compare=False, hash=False)

    @property
    def back_efficiency(self) -> float:
        """eta_back in use: :attr:`backdrive_efficiency`, or :attr:`efficiency` where not given."""
        return self.efficiency if math.isnan(self.backdrive_efficiency) else self.backdrive_efficiency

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


#: SI unit of every numeric record field (for display; the values are stored in these units).
FIELD_UNITS: Mapping[str, str] = MappingProxyType(
    {
        "nominal_voltage": "V",
        "torque_constant": "N m/A",
        "back_emf_constant": "V s/rad",
        "speed_constant": "rad/(V s)",
        "resistance": "ohm",
        "inductance": "H",
        "rotor_inertia": "kg m^2",
        "no_load_speed": "rad/s",
        "no_load_current": "A",
        "nominal_current": "A",
        "nominal_torque": "N m",
        "nominal_speed": "rad/s",
        "stall_torque": "N m",
        "stall_current": "A",
        "max_speed": "rad/s",
        "thermal_resistance_winding_housing": "K/W",
        "thermal_resistance_housing_ambient": "K/W",
        "thermal_time_constant_winding": "s",
        "thermal_time_constant_motor": "s",
        "max_winding_temperature": "C",
        "mass": "kg",
        "viscous_damping": "N m s/rad",
        "max_efficiency": "1",
        "mechanical_time_constant": "s",
        "ratio": "1",
        "ratio_nominal": "1",
        "inertia": "kg m^2",
        "efficiency": "1",
        "max_continuous_torque": "N m",
        "max_intermittent_torque": "N m",
        "max_input_speed": "rad/s",
        "backlash_deg": "deg",
        "backdrive_efficiency": "1",
    }
)
MOTOR_FLOAT_FIELDS = tuple(f.name for f in fields(Motor) if f.type == "float")
GEARHEAD_FLOAT_FIELDS = tuple(f.name for f in fields(Gearhead) if f.type == "float")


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
