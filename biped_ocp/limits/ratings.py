"""Ratings of a unit and of the robot, each with its source: the numbers the limits divide by.

A :class:`Rating` is a value with its unit and the place it comes from (a catalog field with its
file:line, the motor driver's table, a problem-file path, or a stated default). A missing value is
NaN with the source saying why: the limit is then "not rated", never passed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from biped_ocp.catalog import Gearhead, Motor
from biped_ocp.catalog.drivers import DriverLimits

#: Winding temperature limit [C] where the catalog lacks it: 125 C, the lowest maxon gives for the
#: families of the catalog.
DEFAULT_MAX_WINDING_TEMPERATURE_C = 125.0

NAN = math.nan


@dataclass(frozen=True)
class Rating:
    """A rating: value [unit] and where it comes from (NaN: not rated, the source says why)."""

    value: float
    unit: str
    source: str

    @property
    def rated(self) -> bool:
        """True when the value is a finite positive number."""
        return math.isfinite(self.value) and self.value > 0


def _missing(unit: str, why: str) -> Rating:
    return Rating(NAN, unit, f"not rated: {why}")


def _record_rating(record: Motor | Gearhead | None, attr: str, unit: str, scale: float = 1.0) -> Rating:
    if record is None:
        return _missing(unit, "the unit is not a catalog entry")
    value = float(getattr(record, attr))
    if not math.isfinite(value) or value <= 0:
        return _missing(unit, f"catalog {record.key} has no {attr}")
    where = record.origin(attr)
    return Rating(value * scale, unit, f"catalog {record.key}.{attr}" + (f" ({where})" if where else ""))


def _smallest(unit: str, candidates: list[tuple[float | None, str]], why: str) -> Rating:
    given = [(float(v), s) for v, s in candidates if v is not None and math.isfinite(v) and v > 0]
    if not given:
        return _missing(unit, why)
    value, source = min(given)
    return Rating(value, unit, source)


@dataclass(frozen=True)
class ThermalData:
    """What the winding-temperature limit needs of a motor (SI; NaN where the catalog lacks it).

    Attributes
    ----------
    resistance_25 : float
        Winding resistance at 25 C [ohm].
    simulated_resistance : float
        The resistance the plant simulated with [ohm] (the voltage check adds (R(T_w) - this) i).
    rth1, rth2 : float
        Thermal resistances winding-housing and housing-ambient [K/W].
    tau_w : float
        Thermal time constant of the winding [s].
    ambient_c : float
        Ambient temperature [C].
    cycle_s : float
        Duration of one cycle of the motion [s] (the ripple's period).
    """

    resistance_25: float
    simulated_resistance: float
    rth1: float = NAN
    rth2: float = NAN
    tau_w: float = NAN
    ambient_c: float = 25.0
    cycle_s: float = NAN

    @property
    def known(self) -> bool:
        """True when R_th1 + R_th2 and the resistance are known."""
        return all(math.isfinite(x) and x > 0 for x in (self.resistance_25, self.rth1 + self.rth2))


@dataclass(frozen=True)
class JointRatings:
    """Every rating of the unit of one joint group.

    Attributes
    ----------
    group : str
        Joint group (``hip``, ``knee``, ...).
    n_p : float
        Lever ratio [1] (the gearhead output carries the spring torque / n_p).
    ratings : Mapping[str, Rating]
        Limit name -> rating (:data:`biped_ocp.limits.definitions.JOINT_LIMITS`).
    thermal : ThermalData
    torque_constant : float
        k_t of the motor [N m/A] (NaN: unknown).
    """

    group: str
    n_p: float
    ratings: Mapping[str, Rating]
    thermal: ThermalData
    torque_constant: float = NAN

    def __getitem__(self, name: str) -> Rating:
        return self.ratings[name]


@dataclass(frozen=True)
class RobotRatings:
    """Ratings of the robot as a whole (the supply bus and the problem's design checks).

    Attributes
    ----------
    ratings : Mapping[str, Rating]
        ``bus_voltage`` [V], ``tracking_error`` [deg], ``peak_grf`` [BW], ``stance`` (contact
        phases per foot needed, [1]).
    supply_voltage : float
        Bus voltage the supply holds [V].
    bus_capacitance : float
        [F] (NaN: none given, the bus voltage is not rated).
    """

    ratings: Mapping[str, Rating] = field(default_factory=lambda: MappingProxyType({}))
    supply_voltage: float = NAN
    bus_capacitance: float = NAN

    def __getitem__(self, name: str) -> Rating:
        return self.ratings[name]


@dataclass(frozen=True)
class UnitRatings:
    """The ratings of a design: one :class:`JointRatings` per joint group, and the robot's."""

    joints: Mapping[str, JointRatings]
    robot: RobotRatings


def joint_ratings(group: str, n_p: float, motor: Motor | None, gearhead: Gearhead | None, *,
                  output_voltage: float, driver: DriverLimits | None = None,
                  peak_current_limits: tuple[tuple[float | None, str], ...] = (),
                  ambient_c: float = 25.0, cycle_s: float = NAN, simulated_resistance: float | None = None,
                  max_spring_deflection_deg: float | None = None,
                  max_winding_default_c: float = DEFAULT_MAX_WINDING_TEMPERATURE_C) -> JointRatings:
    """The ratings of one joint group's unit.

    Parameters
    ----------
    group : str
    n_p : float
        Lever ratio [1].
    motor, gearhead : Motor, Gearhead or None
        Catalog records (None: explicit parameters, whose limits are not rated).
    output_voltage : float
        Voltage the driver can apply at the motor [V] (the supply less the PWM headroom).
    driver : DriverLimits, optional
        Peak and continuous current of the driver.
    peak_current_limits : tuple of (value [A] or None, source)
        Further peak-current limits of the problem (e.g. ``sizing.current_limit_a``); the smallest
        of these and the driver's peak rates ``driver_peak_current``.
    ambient_c : float
        Ambient temperature [C].
    cycle_s : float
        The motion's cycle [s] (winding ripple).
    simulated_resistance : float, optional
        The plant's winding resistance [ohm] (default: the catalog's).
    max_spring_deflection_deg : float, optional
        ``actuators.ratings.max_spring_deflection_deg`` [deg].
    max_winding_default_c : float
        Winding temperature limit where the catalog has none [C].
    """
    r: dict[str, Rating] = {}
    r["supply_voltage"] = Rating(float(output_voltage), "V", "driver output voltage" if driver is not None
                                 else "actuators.supply_voltage_v")
    r["peak_current"] = _record_rating(motor, "stall_current", "A")
    driver_peak = [(driver.peak_current, f"driver {driver.model or '(explicit)'} peak current")] if driver else []
    r["driver_peak_current"] = _smallest("A", [*driver_peak, *peak_current_limits],
                                         "no driver peak current (actuators.driver)")
    cont = driver.continuous_current if driver is not None else None
    r["driver_continuous_current"] = _smallest(
        "A", [(cont, f"driver {driver.model or '(explicit)'} continuous current" if driver else "")],
        "no driver continuous current (actuators.driver)")
    r["rms_torque"] = _record_rating(motor, "nominal_torque", "N m")
    r["motor_speed"] = _record_rating(motor, "max_speed", "rad/s")
    r["gearhead_input_speed"] = _record_rating(gearhead, "max_input_speed", "rad/s")
    r["gearhead_peak_torque"] = _record_rating(gearhead, "max_intermittent_torque", "N m")
    r["gearhead_rms_torque"] = _record_rating(gearhead, "max_continuous_torque", "N m")
    r["spring_deflection"] = (_missing("rad", "no actuators.ratings.max_spring_deflection_deg")
                              if max_spring_deflection_deg is None else
                              Rating(math.radians(max_spring_deflection_deg), "rad",
                                     "actuators.ratings.max_spring_deflection_deg"))
    thermal = _thermal(motor, ambient_c, cycle_s, simulated_resistance)
    r["winding_temperature"] = _winding_rating(motor, thermal, max_winding_default_c)
    k_t = float(motor.torque_constant) if motor is not None else NAN
    return JointRatings(group=group, n_p=float(n_p), ratings=MappingProxyType(r), thermal=thermal,
                        torque_constant=k_t)


def _thermal(motor: Motor | None, ambient_c: float, cycle_s: float, simulated: float | None) -> ThermalData:
    if motor is None:
        r = NAN if simulated is None else float(simulated)
        return ThermalData(resistance_25=r, simulated_resistance=r, ambient_c=ambient_c, cycle_s=cycle_s)
    return ThermalData(resistance_25=float(motor.resistance),
                       simulated_resistance=float(motor.resistance if simulated is None else simulated),
                       rth1=float(motor.thermal_resistance_winding_housing),
                       rth2=float(motor.thermal_resistance_housing_ambient),
                       tau_w=float(motor.thermal_time_constant_winding), ambient_c=float(ambient_c),
                       cycle_s=float(cycle_s))


def _winding_rating(motor: Motor | None, thermal: ThermalData, default_c: float) -> Rating:
    """T_max - T_ambient [K]: the rise the winding may take."""
    if motor is None:
        return _missing("K", "the unit is not a catalog entry")
    if not thermal.known:
        return _missing("K", f"catalog {motor.key} has no thermal resistances")
    t_max = float(motor.max_winding_temperature)
    source = f"catalog {motor.key}.max_winding_temperature - ambient"
    if not math.isfinite(t_max):
        t_max, source = default_c, f"default max. winding temperature {default_c:g} C - ambient"
    return Rating(t_max - thermal.ambient_c, "K", source)


def robot_ratings(*, supply_voltage: float, bus_capacitance_f: float | None = None,
                  max_bus_voltage_v: float | None = None, driver: DriverLimits | None = None,
                  max_rms_tracking_error_deg: float, max_peak_grf_bw: float,
                  min_stances_per_foot: int) -> RobotRatings:
    """The robot's ratings: the bus (with a capacitance) and the problem's design checks."""
    r: dict[str, Rating] = {}
    record = driver.record if driver is not None else None
    if bus_capacitance_f is None:
        r["bus_voltage"] = _missing("V", "no actuators.ratings.bus_capacitance_f")
    elif max_bus_voltage_v is not None:
        r["bus_voltage"] = Rating(float(max_bus_voltage_v), "V", "actuators.ratings.max_bus_voltage_v")
    elif record is not None:
        r["bus_voltage"] = Rating(float(record.supply_voltage_range[1]), "V",
                                  f"driver {record.key} max. supply voltage ({record.location})")
    else:
        r["bus_voltage"] = _missing("V", "no actuators.ratings.max_bus_voltage_v and no driver model")
    r["tracking_error"] = Rating(float(max_rms_tracking_error_deg), "deg",
                                 "checks.design.max_rms_tracking_error_deg")
    r["peak_grf"] = Rating(float(max_peak_grf_bw), "BW", "checks.design.max_peak_grf_bw")
    r["stance"] = Rating(float(min_stances_per_foot), "contact phases", "checks.design.min_stances_per_foot")
    return RobotRatings(ratings=MappingProxyType(r), supply_voltage=float(supply_voltage),
                        bus_capacitance=NAN if bus_capacitance_f is None else float(bus_capacitance_f))


def describe(ratings: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """name -> {value, unit, source} (JSON-ready)."""
    return {k: {"value": v.value if v.rated else None, "unit": v.unit, "source": v.source}
            for k, v in ratings.items()}
