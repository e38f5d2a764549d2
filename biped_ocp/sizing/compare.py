"""Catalog units side by side on one motion (``biped-ocp compare PROBLEM UNIT [UNIT ...]``).

A unit is ``MOTOR+GEARHEAD`` (catalog keys or order numbers), optionally with its lever ratios per
joint group, ``MOTOR+GEARHEAD@hip=8,knee=4,ankle=4``; without them each group takes the screen's
best n_p of the problem's ``sizing.lever_ratios`` (as ``biped-ocp size`` ranks them). Each unit is
screened at its n_p, simulated by step 3 of the pipeline with that unit on every joint, and checked
on every limit (:mod:`biped_ocp.sizing.confirm`); the supply-side figures come from
:mod:`biped_ocp.sizing.supply`.

>>> parse_unit("310007+166940@hip=3,knee=3,ankle=3")
UnitSpec(motor='310007', gearhead='166940', n_p={'hip': 3.0, 'knee': 3.0, 'ankle': 3.0})
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from biped_ocp.catalog import Catalog, load_catalog
from biped_ocp.model.biped import BipedModel
from biped_ocp.results import PipelineResult
from biped_ocp.sizing import sources
from biped_ocp.sizing.confirm import (
    screen_utilization,
    step3_summary,
    step3_verdict,
    trajectory_supply,
)
from biped_ocp.sizing.job import sizing_options, with_unit
from biped_ocp.sizing.options import SizingError
from biped_ocp.sizing.outcome import UnitComparison
from biped_ocp.sizing.result import summarize_units
from biped_ocp.sizing.screening import screen, unit_signals
from biped_ocp.spec.loader import LoadedProblem
from biped_ocp.spec.problem import LEVER_RATIO_RANGE
from biped_ocp.verify.plausibility import simulation_status

_UNIT = re.compile(r"^\s*(?P<motor>[^+@]+?)\s*\+\s*(?P<gear>[^+@]+?)\s*(?:@(?P<np>.*))?$")


@dataclass(frozen=True)
class UnitSpec:
    """A unit as the user names it: motor and gearhead (key or order number), n_p per group or None."""

    motor: str
    gearhead: str
    n_p: dict[str, float] | None = None


def parse_unit(text: str) -> UnitSpec:
    """``MOTOR+GEARHEAD[@group=n_p,...]`` -> :class:`UnitSpec`.

    Raises
    ------
    SizingError
        Text not of that form, or an n_p that is not a number > 0.
    """
    form = "MOTOR+GEARHEAD or MOTOR+GEARHEAD@hip=8,knee=4,ankle=4 (catalog keys or order numbers)"
    match = _UNIT.match(str(text))
    if match is None:
        raise SizingError(f"unit {text!r}: not of the form {form}")
    n_p = None
    if match.group("np") is not None:
        n_p = {}
        for part in match.group("np").split(","):
            group, sep, value = part.partition("=")
            try:
                number = float(value)
            except ValueError:
                number = math.nan
            lo, hi = LEVER_RATIO_RANGE
            if not sep or not group.strip() or not (math.isfinite(number) and number > 0):
                raise SizingError(
                    f"unit {text!r}: n_p entry {part.strip()!r} is not group=number with a number > 0; allowed: {form}"
                )
            if not lo <= number <= hi:
                raise SizingError(
                    f"unit {text!r}: n_p entry {part.strip()!r}: value {number:g} is outside the physical range of a "
                    f"lever ratio; allowed: {lo:g} <= n_p <= {hi:g} (as actuators.joints.<group>.lever_ratio)"
                )
            if group.strip() in n_p:
                raise SizingError(
                    f"unit {text!r}: n_p entry {part.strip()!r} gives {group.strip()} a second n_p; allowed: one "
                    f"n_p per joint group, {form}"
                )
            n_p[group.strip()] = number
    return UnitSpec(match.group("motor").strip(), match.group("gear").strip(), n_p)


def n_p_mismatch(spec: UnitSpec, groups: list[str]) -> str:
    """What is wrong with a unit's n_p per joint group for a robot of ``groups`` ('' where nothing is)."""
    unknown = sorted(set(spec.n_p or {}) - set(groups))
    missing = [g for g in groups if g not in (spec.n_p or {})]
    if not unknown and not missing:
        return ""
    parts = ([f"n_p for {', '.join(unknown)} that the robot lacks"] if unknown else []) + \
        ([f"none for {', '.join(missing)}"] if missing else [])
    return f"unit {spec.motor}+{spec.gearhead}: {', '.join(parts)}; allowed: one n_p for each of {', '.join(groups)}"


def problem_catalog(loaded: LoadedProblem) -> Catalog:
    """The catalog of the problem (``actuators.catalog``, default the shipped one)."""
    p = loaded.problem
    return load_catalog(loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)


def check_units(loaded: LoadedProblem, units: Sequence[str | UnitSpec], catalog: Catalog) -> list[UnitSpec]:
    """Parse the units and check them against the catalog and the problem's joint groups (no simulation).

    Raises
    ------
    SizingError, CatalogError
        No unit, a unit that cannot be parsed, an unknown key, a gearhead that does not fit the
        motor, or n_p not given for exactly the problem's joint groups.
    """
    specs = [u if isinstance(u, UnitSpec) else parse_unit(u) for u in units]
    if not specs:
        raise SizingError("compare needs at least one unit (MOTOR+GEARHEAD)")
    groups = list(loaded.problem.actuators.joints)
    for spec in specs:
        catalog.require_fit(catalog.motor(spec.motor), catalog.gearhead(spec.gearhead))
        if spec.n_p is None:
            continue
        why = n_p_mismatch(spec, groups)
        if why:
            raise SizingError(why)
    return specs


def compare_units(
    loaded: LoadedProblem,
    biped: BipedModel,
    result: PipelineResult,
    units: Sequence[str | UnitSpec],
    catalog: Catalog | None = None,
) -> list[UnitComparison]:
    """Screen and simulate each unit on the problem's motion (demands: step 1 of ``result``).

    Raises
    ------
    SizingError, CatalogError
        A unit that cannot be parsed, an unknown key, a gearhead that does not fit the motor, or an
        n_p for a group the robot does not have.
    """
    from biped_ocp.pipeline.run import run_pipeline

    p = loaded.problem
    catalog = catalog or problem_catalog(loaded)
    specs = check_units(loaded, units, catalog)
    demands = sources.problem_demands(result, biped, p)
    groups = [d.name for d in demands]
    options = sizing_options(loaded)
    out = []
    for spec in specs:
        motor, gear = catalog.motor(spec.motor), catalog.gearhead(spec.gearhead)
        if spec.n_p is not None:
            grid = {g: [spec.n_p[g]] for g in groups}
        else:
            grid = {g: list(p.sizing.lever_ratios) for g in groups}
        res = screen(demands, catalog.subset([motor]), grid, options)
        unit = next(u for u in summarize_units(res, p.sizing.objective) if u.gearhead == gear.key)
        candidate = with_unit(biped, catalog, motor.key, gear.key, dict(unit.n_p))
        run = run_pipeline(loaded, candidate)
        status, _ = simulation_status(run, p.checks)
        verdict = step3_verdict(loaded, run, candidate, catalog, (motor, gear), unit.n_p)
        summary = step3_summary(run, candidate)
        e = run.elastic
        out.append(
            UnitComparison(
                label=f"{motor.key} + {gear.key}",
                motor=motor.key,
                gearhead=gear.key,
                n_p=dict(unit.n_p),
                mass=float((motor.mass + gear.mass) * biped.na),
                mass_per_joint=float(motor.mass + gear.mass),
                mass_per_leg=float((motor.mass + gear.mass) * len(groups)),
                screen_energy=unit.energy,
                screen_utilization=screen_utilization(res, unit),
                step3_utilization=verdict.utilization(),
                screen_margin=unit.margin,
                step3_margin=verdict.margin,
                screen_binding=unit.binding,
                step3_binding=verdict.binding,
                status=status,
                confirmed=status == "ok" and verdict.feasible,
                step3=verdict,
                time_at_voltage_limit_pct=summary.time_at_voltage_limit_pct,
                rms_tracking_error_deg=summary.rms_tracking_error_deg,
                peak_abs_current_a=summary.peak_abs_current_a,
                supply=trajectory_supply(run, candidate),
                joints=tuple(biped.actuated),
                time=np.asarray(e.time),
                voltage=np.asarray(e["voltage"]),
                current=np.asarray(e["current"]),
                signals=unit_signals(unit, demands, catalog, options),
            )
        )
    return out
