"""Problem commands: validate, model, pipeline, run."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.main import app

FileArg = Annotated[Path, typer.Argument(help="problem YAML file", show_default=False)]
Overrides = Annotated[Optional[list[str]], typer.Argument(help="key=value overrides, e.g. pipeline.duration_s=0.64",
                                                            show_default=False)]


def _echo(text: str) -> None:
    typer.echo(text)


@app.command()
def validate(files: Annotated[list[Path], typer.Argument(help="problem YAML files")]) -> None:
    """Validate problem files; prints every problem found and exits 2 if any file is invalid."""
    from biped_ocp import api

    bad = 0
    for path, problems in api.validate(files).items():
        if problems:
            bad += 1
            for p in problems:
                typer.echo(f"error: {p}", err=True)
        else:
            _echo(f"ok: {path}")
    if bad:
        typer.echo(f"{bad} of {len(files)} files invalid", err=True)
        sys.exit(2)


@app.command()
def model(file: FileArg, overrides: Overrides = None,
          urdf: Annotated[Optional[Path], typer.Option(help="also write the robot as URDF to this path")] = None) -> None:
    """Build the model of a problem and print its summary (DoF, masses, actuators, limits)."""
    from biped_ocp import api
    from biped_ocp.model.robot import write_urdf

    loaded = api.load(file, overrides or [])
    biped = api.model(loaded)
    _echo(biped.summary())
    if urdf is not None:
        write_urdf(biped.robot, urdf)
        _echo(f"wrote {urdf}")


def _pipeline(file: Path, overrides: list[str] | None, out: Path | None, animation: bool | None,
              convergence: bool) -> None:
    from biped_ocp import api

    loaded = api.load(file, overrides or [])
    biped = api.model(loaded)
    _echo(biped.summary())
    _echo(f"running the three-step pipeline on {loaded.problem.pipeline.duration_s:g} s of {loaded.problem.motion.kind} ...")
    outcome = api.pipeline(loaded, biped, convergence=convergence)
    res = outcome.result
    st = res.stats
    _echo(f"status {res.status}: step 1 {st['stiff'].wall_time_s:.3f} s ({st['stiff'].steps} steps), "
          f"step 3 {st['elastic'].wall_time_s:.3f} s ({st['elastic'].steps} steps), total "
          f"{res.metadata['wall_time_s']:.3f} s")
    for msg in res.metadata.get("messages", []):
        typer.echo(f"warning: {msg}", err=True)
    e = res.elastic
    us = biped.supply_voltage
    for j, name in enumerate(biped.actuated):
        _echo(f"  {name:8s} peak |U| {abs(e['voltage'][:, j]).max():5.1f} V, at limit "
              f"{100 * e['saturated'][:, j].mean():5.1f} % of the time (supply {us:g} V)")
    path = api.write_pipeline_report(loaded, outcome, out, animation)
    _echo(f"report: {path / 'index.html'}")
    if not res.success:
        sys.exit(1)


@app.command()
def pipeline(file: FileArg, overrides: Overrides = None,
             out: Annotated[Optional[Path], typer.Option(help="report folder (default reports/<file stem>)")] = None,
             animation: Annotated[Optional[bool], typer.Option(help="write the stick-figure GIF")] = None,
             convergence: Annotated[bool, typer.Option(help="re-run at 100x tighter tolerance and compare")] = True,
             ) -> None:
    """Run the paper's three-step pipeline, verify it and write the report."""
    _pipeline(file, overrides, out, animation, convergence)


@app.command()
def run(file: FileArg, overrides: Overrides = None,
        out: Annotated[Optional[Path], typer.Option(help="report folder (default reports/<file stem>)")] = None,
        animation: Annotated[Optional[bool], typer.Option(help="write the stick-figure GIF")] = None) -> None:
    """The main job: validate, build the model, run and verify the pipeline, write the report."""
    _pipeline(file, overrides, out, animation, True)


@app.command()
def size(file: FileArg, overrides: Overrides = None,
         out: Annotated[Optional[Path], typer.Option(help="report folder (default reports/<file stem>/sizing)")] = None,
         ) -> None:
    """Screen every catalog motor x compatible gearhead x n_p against the motion's demands."""
    from biped_ocp import api
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.report.sizing_report import write_sizing
    from biped_ocp.sizing.job import run_sizing

    loaded = api.load(file, overrides or [])
    biped = api.model(loaded)
    _echo(f"demands: step 1 of the pipeline on {loaded.problem.pipeline.duration_s:g} s of {loaded.problem.motion.kind}")
    result = run_pipeline(loaded, biped)
    if not result.success:
        typer.echo(f"warning: the pipeline stopped early ({'; '.join(result.metadata['messages'])}); "
                   "the demands cover the part simulated", err=True)
    outcome = run_sizing(loaded, biped, result, progress=sys.stderr.isatty())
    res = outcome.screen
    _echo(f"screened {len(res)} candidates ({res.n_feasible} feasible); {sum(u.feasible for u in outcome.units)} of "
          f"{len(outcome.units)} unit types feasible on every joint")
    for u in outcome.units[:5]:
        n_p = ", ".join(f"{k} {v:g}" for k, v in u.n_p.items())
        _echo(f"  {'ok ' if u.feasible else 'NO '} {u.motor} + {u.gearhead}: {u.mass:.2f} kg, margin {u.margin:.2f} "
              f"(binding {u.binding}), n_p {n_p}")
    for c in outcome.confirmations:
        _echo(f"  step-3 check {c['motor']} + {c['gearhead']}: {'confirmed' if c['confirmed'] else 'NOT confirmed'}"
              f" (joints at the limit: {', '.join(c['saturating_joints']) or 'none'})")
    pu = outcome.problem_unit
    if pu:
        for r in pu["joints"]:
            _echo(f"  problem unit, {r['group']}: screen voltage utilization {r['screen_voltage_utilization']:.2f} "
                  f"(binding {r['screen_binding']}), step 3 peak U_cmd {r['step3_peak_voltage_cmd_v']:.2f} V, at the "
                  f"limit {r['step3_time_at_limit_pct']:.1f} % -> "
                  f"{r['verdict']}")
    folder = out if out is not None else api.report_dir(loaded) / "sizing"
    report = write_sizing(outcome, folder, title=f"{loaded.problem.name}: actuator sizing",
                          shortlist_size=loaded.problem.sizing.shortlist, objective=loaded.problem.sizing.objective)
    _echo(f"report: {report.html}")
