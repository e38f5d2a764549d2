"""``biped-ocp catalog``: list, show, check the motor catalog and run the Sec. IV-B pre-selection.

Argument parsing and printing only; the work is done by the ``catalog_*`` verbs of
:mod:`biped_ocp.api` (the catalog package's formatting helpers print the records). User mistakes
raise :class:`biped_ocp.errors.CatalogError` / :class:`biped_ocp.errors.UserError` (printed by
``main``, exit code 2).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer

from biped_ocp import api
from biped_ocp.catalog import (
    FIELD_UNITS,
    Catalog,
    format_findings,
)
from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app
from biped_ocp.errors import CatalogError, UserError
from biped_ocp.sizing.preselect import PAPER_DERATING, PAPER_SPEED_TARGETS_RPM, RPM, problem_notes

catalog_app = typer.Typer(
    help="Query and check the maxon motor/gearhead catalog; Sec. IV-B motor pre-selection.",
    no_args_is_help=True,
)
app.add_typer(catalog_app, name="catalog")

CatalogOpt = Annotated[
    Optional[Path],
    typer.Option(
        "--catalog", help="catalog YAML (curated form), MGDB-format CSV or catalog directory; default: shipped"
    ),
]


def _fmt(value: float, scale: float = 1.0, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if math.isinf(value):
        return "inf"
    return f"{value * scale:.{digits}g}"


def _filter_value(option: str, value: float | None, unit: str, zero_ok: bool = False) -> None:
    """A list filter must be a finite number > 0 (>= 0 with ``zero_ok``): a negative or NaN one matches nothing."""
    if value is None:
        return
    if not (math.isfinite(value) and (value >= 0 if zero_ok else value > 0)):
        raise UserError(f"{option}: value {value:g}: allowed: a finite number {'>=' if zero_ok else '>'} 0 {unit} "
                        "(a negative, zero or NaN filter matches no motor)")


@catalog_app.command("list", epilog=example("biped-ocp catalog list --family RE --voltage 24",
                                            "biped-ocp catalog list --gearheads --family 'GP 32 C'"))
def list_motors(
    family: Annotated[Optional[str], typer.Option(help="family, e.g. RE, DCX, 'EC flat', EC-4pole")] = None,
    voltage: Annotated[Optional[float], typer.Option(help="nominal voltage [V]")] = None,
    max_mass: Annotated[Optional[float], typer.Option(help="max. motor mass [kg]")] = None,
    min_power: Annotated[Optional[float], typer.Option(help="min. continuous power tau_N omega_N [W]")] = None,
    gearheads: Annotated[bool, typer.Option("--gearheads", help="list gearheads instead of motors")] = False,
    catalog: CatalogOpt = None,
) -> None:
    """List motors (or gearheads) matching the filters."""
    _filter_value("--voltage", voltage, "V")
    _filter_value("--max-mass", max_mass, "kg")
    _filter_value("--min-power", min_power, "W", zero_ok=True)
    cat = api.catalog_load(catalog)
    if gearheads:
        _list_gearheads(cat, family)
        return
    motors = api.catalog_list(cat, family=family, voltage_v=voltage, max_mass_kg=max_mass, min_power_w=min_power)
    typer.echo(
        f"{'key':34} {'family':9} {'order':16} {'U [V]':>6} {'k_t [mNm/A]':>11} {'R [ohm]':>8} "
        f"{'mass [g]':>8} {'P_N [W]':>8} {'gearheads':>9}"
    )
    for m in motors:
        typer.echo(
            f"{m.key:34} {m.family or '-':9} {m.order_number or '-':16} {_fmt(m.nominal_voltage):>6} "
            f"{_fmt(m.torque_constant, 1e3):>11} {_fmt(m.resistance):>8} {_fmt(m.mass, 1e3):>8} "
            f"{_fmt(m.nominal_power):>8} {len(cat.compatible_gearheads(m)):>9}"
        )
    typer.echo(f"{len(motors)} of {len(cat.motors)} motors")


def _list_gearheads(cat: Catalog, family: str | None) -> None:
    gears = [g for g in cat.gearheads if family is None or g.family.casefold() == family.strip().casefold()]
    typer.echo(
        f"{'key':30} {'family':10} {'order':10} {'ratio':>9} {'stages':>6} {'eta':>5} {'cont [Nm]':>9} "
        f"{'int [Nm]':>8} {'mass [g]':>8}"
    )
    for g in gears:
        typer.echo(
            f"{g.key:30} {g.family or '-':10} {g.order_number:10} {_fmt(g.ratio):>9} {g.stages or '-':>6} "
            f"{_fmt(g.efficiency, 1, 2):>5} {_fmt(g.max_continuous_torque):>9} {_fmt(g.max_intermittent_torque):>8} "
            f"{_fmt(g.mass, 1e3):>8}"
        )
    typer.echo(f"{len(gears)} of {len(cat.gearheads)} gearheads")


@catalog_app.command("show", epilog=example("biped-ocp catalog show 310007"))
def show(
    key: Annotated[str, typer.Argument(help="motor or gearhead key or order number")],
    as_json: Annotated[bool, typer.Option("--json", help="print as JSON")] = False,
    catalog: CatalogOpt = None,
) -> None:
    """Show every field of one motor or gearhead with its provenance."""
    data = api.catalog_show(key, api.catalog_load(catalog))
    if as_json:
        typer.echo(json.dumps(data, indent=2))
        return
    provenance = data.pop("provenance")
    for name, value in data.items():
        mark = f"   [{provenance[name]}]" if name in provenance else ""
        unit = f" {FIELD_UNITS[name]}" if name in FIELD_UNITS and isinstance(value, (int, float)) else ""
        rpm = f" ({value * 30 / math.pi:.5g} rpm)" if unit == " rad/s" and not isinstance(value, bool) else ""
        typer.echo(f"{name:38} {value}{unit}{rpm}{mark}")


@catalog_app.command("check", epilog=example("biped-ocp catalog check"))
def check(
    catalog: CatalogOpt = None,
    strict: Annotated[bool, typer.Option("--strict", help="exit 2 if any row breaks a rule")] = False,
) -> None:
    """Check every motor and gearhead against the datasheet consistency rules; list the rows that break them."""
    cat = api.catalog_load(catalog)
    findings = api.catalog_check(cat)
    if findings:
        typer.echo(format_findings(findings))
    typer.echo(f"{len(findings)} finding(s) in {len(cat.motors)} motors and {len(cat.gearheads)} gearheads")
    if strict and findings:
        raise CatalogError(
            f"{len(findings)} catalog row(s) break the consistency rules (listed above); --strict was given."
        )


def _parse_speeds(items: list[str] | None) -> dict[str, float]:
    if not items:
        return {name: rpm * RPM for name, rpm in PAPER_SPEED_TARGETS_RPM.items()}
    speeds = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            rpm = float(value)
        except ValueError:
            rpm = math.nan
        if not sep or not name.strip() or not (math.isfinite(rpm) and rpm > 0):
            raise UserError(f"--speed {item!r}: expected JOINT=RPM with a number > 0, e.g. --speed hip=16.")
        speeds[name.strip()] = rpm * RPM
    return speeds


@catalog_app.command("preselect", epilog=example("biped-ocp catalog preselect --speed hip=16 --speed knee=33 --speed ankle=33"))
def preselect_cmd(
    motor: Annotated[
        Optional[str], typer.Option(help="motor key or order number (default: the paper's RE 30 310007)")
    ] = None,
    gearhead: Annotated[
        Optional[str], typer.Option(help="gearhead key or order number (default: GP 32 C 166940)")
    ] = None,
    speed: Annotated[
        Optional[list[str]], typer.Option(help="target joint speed JOINT=RPM (repeat); default hip=16 knee=33 ankle=33")
    ] = None,
    derating: Annotated[float, typer.Option(help="preventive derating of the no-load speed")] = PAPER_DERATING,
    nominal_ratio: Annotated[
        bool, typer.Option("--nominal-ratio", help="use maxon's rounded ratio (66) instead of the exact one")
    ] = False,
    catalog: CatalogOpt = None,
    problem: Annotated[
        Optional[Path],
        typer.Option(help="also compare with this problem: its n_p per joint and its reference's peak joint speeds"),
    ] = None,
) -> None:
    """Sec. IV-B pre-selection: derated motor speed and the lever ratio n_p for target joint speeds."""
    cat = api.catalog_load(catalog)
    result = api.catalog_preselect(motor, gearhead, _parse_speeds(speed), derating=derating,
                                   nominal_ratio=nominal_ratio, catalog=cat)
    typer.echo(
        f"motor {result.motor_key}: no-load speed {result.no_load_speed / RPM:.0f} rpm, "
        f"derated by {100 * derating:g} %: {result.derated_speed / RPM:.0f} rpm"
    )
    typer.echo(f"gearhead {result.gearhead_key}: n_g = {result.gear_ratio:.4g} ({result.ratio})")
    typer.echo(
        f"{'joint':8} {'target [rpm]':>12} {'n_p':>6} {'n_p ~':>6} {'joint speed [rpm]':>17} "
        f"{'cont. torque [Nm]':>17} {'peak torque [Nm]':>16}"
    )
    for j in result.joints.values():
        typer.echo(
            f"{j.joint:8} {j.target_speed / RPM:>12.1f} {j.lever_ratio:>6.2f} {j.lever_ratio_rounded:>6d} "
            f"{j.max_joint_speed / RPM:>17.1f} {j.continuous_torque:>17.2f} {j.peak_torque:>16.2f}"
        )
    if problem is not None:
        n_p, peaks = _problem_speeds(problem)
        notes = problem_notes(result, n_p, peaks)
        typer.echo(f"problem {problem}: " + ("as the rule" if not notes else f"{len(notes)} note(s)"))
        for note in notes:
            typer.echo(f"  note: {note}")


def _problem_speeds(path: Path) -> tuple[dict[str, float], dict[str, float]]:
    """The problem's n_p per joint group and its reference's peak joint speed per group [rad/s]."""
    from biped_ocp import api
    from biped_ocp.pipeline.run import build_reference

    loaded = api.load(path)
    biped = api.model(loaded)
    dq, _ = build_reference(loaded, biped).peak_rates()  # peak |dq/dt|, peak |d2q/dt2| per actuated joint
    peaks: dict[str, float] = {}
    for group, value in zip(biped.groups, np.asarray(dq, dtype=float)):
        peaks[group] = max(peaks.get(group, 0.0), float(value))
    return {g: a.lever_ratio for g, a in loaded.problem.actuators.joints.items()}, peaks


@catalog_app.command("drivers", epilog=example("biped-ocp catalog drivers"))
def drivers_cmd() -> None:
    """List the motor drivers of catalogs/maxon_drivers.yaml (use one with actuators.driver.model)."""
    from biped_ocp.catalog.drivers import load_drivers

    typer.echo(
        f"{'key':20} {'order no.':10} {'supply [V]':>11} {'U_max/U_s':>9} {'I_cont [A]':>10} {'I_peak [A]':>10} "
        f"{'t_peak [s]':>10}  provenance"
    )
    for d in load_drivers():
        lo, hi = d.supply_voltage_range
        marks = sorted(set(d.provenance.values()))
        typer.echo(
            f"{d.key:20} {d.order_number or '-':10} {f'{lo:g}-{hi:g}':>11} {d.max_output_voltage_fraction:>9.2f} "
            f"{d.continuous_current:>10g} {d.peak_current:>10g} {d.peak_current_duration:>10g}  {', '.join(marks)}"
        )
