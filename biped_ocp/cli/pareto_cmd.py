"""``biped-ocp pareto PROBLEM [KEY=VALUE ...]``: actuator mass against the task's energy, the motion
re-optimized for each catalog unit.

Exit codes: 0 at least one point is a valid result (its optimized motion found and feasible), 1 none
is (or the demand simulation is failed or implausible: nothing was solved), 2 bad input.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app, demand_failed


def _echo(text: str) -> None:
    typer.echo(text)


def _table(front) -> None:
    """One line per point, lightest first: place, unit, mass, energy, margin, start or reason."""
    _echo(f"{'place':<24} {'unit':<40} {'mass [kg]':>9} {'energy [J]':>10} {'margin':>8}  start / why")
    for p in front.points:
        margin = "-" if p.unit.verdict is None else f"{p.unit.verdict.margin:+.3f}"
        energy = f"{p.energy_j:.4g}" if math.isfinite(p.energy_j) else "-"
        _echo(f"{p.place:<24} {p.label:<40} {p.mass_kg:9.3f} {energy:>10} {margin:>8}  "
              + (p.unit.start if p.valid else p.reason))


@app.command(epilog=example("biped-ocp pareto problems/pareto_hopping.yaml pareto.points=4"))
def pareto(
    file: Annotated[Path, typer.Argument(help="problem YAML file with an 'ocp' section", show_default=False)],
    overrides: Annotated[Optional[list[str]], typer.Argument(
        help="key=value overrides, e.g. pareto.points=4 ocp.mesh.intervals=40", show_default=False)] = None,
    out: Annotated[Optional[Path], typer.Option(help="report folder (default <report folder>/pareto)")] = None,
) -> int:
    """Solve the problem's OCP for catalog units spread over the actuator mass; the front of mass against energy.

    Exits 0 when at least one unit's optimized motion is found and feasible, 1 when none is (or the
    demand simulation is failed or implausible), 2 on bad input.
    """
    from biped_ocp import api
    from biped_ocp.ocp.pareto import ENERGY_NAMES, MASS_NAME

    loaded = api.load(file, overrides or [])
    api.check_output(out if out is not None else api.report_dir(loaded) / "pareto", "pareto")
    done = api.pareto(loaded, out_dir=out)
    if done.front is None:
        return demand_failed(done.verdicts, "Nothing was screened or solved and no Pareto report was written.")
    front = done.front
    _echo(f"{len(front.points)} points ({front.kinds} motor frame x gearhead kinds, {front.candidates} unit types "
          f"within the screen's margin), {front.intervals} intervals, {front.timing.get('total_s', math.nan):.0f} s")
    _echo(f"mass: {MASS_NAME} [kg]; energy: {ENERGY_NAMES[front.energy]} [J]")
    _table(front)
    _echo("front: " + (", ".join(f"{p.label} ({p.mass_kg:.3f} kg, {p.energy_j:.4g} J)" for p in front.front)
                       or "none (no unit has a feasible optimized motion)"))
    _echo(f"report: {done.report}")
    if not front.valid:
        typer.echo("error: no point is a valid result: no unit's optimized motion is both found and feasible",
                   err=True)
        return 1
    return 0
