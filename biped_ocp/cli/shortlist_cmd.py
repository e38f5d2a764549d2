"""``biped-ocp ocp-shortlist``: catalog units screened on the OCP optimum's demands, each confirmed by an OCP."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app

FileArg = Annotated[Path, typer.Argument(help="problem YAML file with an 'ocp' section", show_default=False)]
Overrides = Annotated[Optional[list[str]], typer.Argument(help="key=value overrides, e.g. sizing.objective=energy",
                                                            show_default=False)]


@app.command("ocp-shortlist", epilog=example("biped-ocp ocp-shortlist problems/ocp_hopping.yaml --units 3 --intervals 40"))
def ocp_shortlist(file: FileArg, overrides: Overrides = None,
                  units: Annotated[int, typer.Option(min=1, help="feasible units of the screen to solve")] = 10,
                  intervals: Annotated[Optional[int], typer.Option(min=2, help="mesh of every OCP (default the "
                                                                   "problem's)")] = None,
                  cold: Annotated[int, typer.Option(min=0, help="units also solved cold, for the timing")] = 1,
                  out: Annotated[Optional[Path], typer.Option(help="report folder (default reports/<file stem>/"
                                                              "ocp_shortlist)")] = None) -> None:
    """Screen the catalog on FILE's OCP optimum and solve the OCP for the best units (warm-started); exit 1
    if the problem's own OCP does not solve."""
    from biped_ocp import api

    loaded = api.load(file, overrides or [])
    folder = out if out is not None else api.report_dir(loaded) / "ocp_shortlist"
    outcome = api.ocp_shortlist(loaded, units=units, intervals=intervals, cold=cold, out_dir=folder)
    b = outcome.base
    typer.echo(f"own unit (cold, {outcome.intervals} intervals): {b['status']}, {b['iterations']} iterations, "
               f"objective {b['objective']:.6g}, {b['wall_s']:.1f} s")
    typer.echo(f"screen on the OCP optimum's demands: {outcome.screened} candidates, {outcome.feasible_units} "
               "feasible unit types")
    typer.echo(f"{'screen':>6} {'OCP':>4} {'mass':>4}  {'motor + gearhead':<44} {'mass kg':>8} {'objective':>10} "
               f"{'status':<22} {'it':>5} {'warm s':>7} {'cold s':>7}")
    for r in outcome.rows:
        cold_s = f"{r.cold['wall_s']:.1f}" if r.cold else ""
        typer.echo(f"{r.screen_rank:>6} {r.ocp_rank if r.ocp_rank else '-':>4} {r.mass_rank:>4}  "
                   f"{(r.motor + ' + ' + r.gearhead)[:44]:<44} {r.mass_kg:>8.3f} {r.objective:>10.5g} "
                   f"{r.status[:22]:<22} {r.iterations:>5} {r.wall_s:>7.1f} {cold_s:>7}")
    for n in outcome.notes:
        typer.echo(f"note: {n}")
    typer.echo(f"report: {folder / 'index.html'}")
    if not b["success"]:
        typer.echo(f"The problem's own OCP did not solve ({b['status']}): no demands to screen.", err=True)
        sys.exit(1)
