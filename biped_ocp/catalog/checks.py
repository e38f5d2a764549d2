"""Datasheet consistency checks of catalog records (:func:`check_catalog`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from biped_ocp.catalog.queries import (
    Catalog,
)
from biped_ocp.catalog.records import (
    NAN,
    RPM,
    Gearhead,
    Motor,
)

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


def _relative(
    record: Motor | Gearhead, kind: str, field_name: str, rule: str, expected: float, lo: float, hi: float
) -> Finding | None:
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
    return _relative(
        m, "motor", "stall_current", "stall_current_vs_U_over_R", m.nominal_voltage / m.resistance, -0.03, 0.03
    )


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
    return _relative(
        m, "motor", "mechanical_time_constant", "mechanical_time_constant_vs_R_Im_over_kt_ke", expected, -0.03, 0.03
    )


def _ordering(record: Motor | Gearhead, kind: str, low: str, high: str, rule: str) -> Finding | None:
    a, b = float(getattr(record, low)), float(getattr(record, high))
    if not _known(a, b) or not (record.is_measured(low) or record.is_measured(high)) or a <= b:
        return None
    return Finding(kind, record.key, low, rule, b, a, f"{low} <= {high}", record.origin(low))


def _rule_currents(m: Motor) -> Finding | None:
    """No-load current < nominal current <= stall current (exact ordering, no tolerance)."""
    return _ordering(
        m, "motor", "no_load_current", "nominal_current", "no_load_current_below_nominal_current"
    ) or _ordering(m, "motor", "nominal_current", "stall_current", "nominal_current_below_stall_current")


def _rule_speeds(m: Motor) -> Finding | None:
    """Nominal speed <= no-load speed (exact ordering)."""
    return _ordering(m, "motor", "nominal_speed", "no_load_speed", "nominal_speed_below_no_load_speed")


def _rule_efficiency(g: Gearhead) -> Finding | None:
    """Efficiency in (0, 1] (positivity is enforced at load time)."""
    if g.efficiency <= 1.0:
        return None
    return Finding(
        "gearhead", g.key, "efficiency", "efficiency_at_most_1", 1.0, g.efficiency, "<= 1", g.origin("efficiency")
    )


def _rule_gear_torques(g: Gearhead) -> Finding | None:
    """Max. continuous output torque <= max. intermittent output torque (exact)."""
    return _ordering(
        g, "gearhead", "max_continuous_torque", "max_intermittent_torque", "continuous_torque_at_most_intermittent"
    )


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


#: Physical ranges of catalog values (SI), wide enough for any motor or gearhead a legged robot from
#: 0.5 kg to 100 kg could use, narrow enough to catch a unit mistake (mN m/A written as N m/A, g as
#: kg, percent as a fraction) or a typo. maxon's catalog spans k_t 0.5 mN m/A - 0.8 N m/A, R 0.03 -
#: 400 ohm, rotor inertia 0.01 - 3000 g cm^2, 1 - 48 V, masses 2 g - 3 kg, ratios 3.5 - 6285,
#: gearhead torques 0.01 - 120 N m. A user row outside its range is refused when it is loaded.
MOTOR_RANGES: dict[str, tuple[float, float]] = {
    "nominal_voltage": (0.5, 1000.0),          # V
    "torque_constant": (1.0e-5, 100.0),        # N m/A
    "back_emf_constant": (1.0e-5, 100.0),      # V s/rad
    "resistance": (1.0e-4, 1.0e4),             # ohm
    "inductance": (0.0, 1.0),                  # H
    "rotor_inertia": (1.0e-12, 1.0),           # kg m^2
    "mass": (1.0e-4, 100.0),                   # kg
    "no_load_current": (0.0, 1.0e3),           # A
    "nominal_current": (1.0e-5, 1.0e3),        # A
    "stall_current": (1.0e-5, 1.0e5),          # A
    "nominal_torque": (1.0e-7, 1.0e4),         # N m
    "stall_torque": (1.0e-7, 1.0e5),           # N m
    "no_load_speed": (1.0, 2.0e4),             # rad/s (about 190 000 rpm)
    "nominal_speed": (0.0, 2.0e4),             # rad/s
    "max_speed": (1.0, 2.0e4),                 # rad/s
    "thermal_resistance_winding_housing": (1.0e-3, 1.0e3),  # K/W
    "thermal_resistance_housing_ambient": (1.0e-3, 1.0e3),  # K/W
}
GEARHEAD_RANGES: dict[str, tuple[float, float]] = {
    "ratio": (0.1, 1.0e5),                     # 1
    "inertia": (0.0, 1.0),                     # kg m^2
    "mass": (1.0e-4, 100.0),                   # kg
    "max_continuous_torque": (1.0e-5, 1.0e5),  # N m
    "max_intermittent_torque": (1.0e-5, 1.0e5),  # N m
}


def range_findings(record: Motor | Gearhead) -> list[Finding]:
    """The values of ``record`` outside :data:`MOTOR_RANGES` / :data:`GEARHEAD_RANGES` (rule ``physical_range``).

    Missing values (NaN) and "no limit" (inf for a speed or torque limit) are not findings.
    """
    kind = "motor" if isinstance(record, Motor) else "gearhead"
    ranges = MOTOR_RANGES if kind == "motor" else GEARHEAD_RANGES
    out = []
    for name, (lo, hi) in ranges.items():
        value = float(getattr(record, name, NAN))
        if math.isnan(value) or (math.isinf(value) and value > 0 and name.startswith("max_")) or lo <= value <= hi:
            continue
        bound = lo if value < lo else hi
        out.append(Finding(kind, record.key, name, "physical_range", bound, value, f"{lo:g} .. {hi:g} (SI)",
                           record.origin(name)))
    return out


def check_catalog(catalog: Catalog) -> list[Finding]:
    """Every row of ``catalog`` that breaks a datasheet consistency rule.

    Motor rules: k_n k_t = 9549 (rpm/V x mN m/A, 2 %), stall torque = k_t U/R (3 %), stall current =
    U/R (3 %), no-load speed = (U - I_0 R) k_n (5 %), nominal torque = k_t (I_N - I_0) (3 %, iron-core
    +20 %), mechanical time constant = R I_m/(k_t k_e) (3 %), current and speed ordering. Gearhead
    rules: efficiency <= 1, continuous <= intermittent torque, ratio >= 1, ratio = its exact fraction. A rule
    whose inputs are missing, or whose checked value was derived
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
