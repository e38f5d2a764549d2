"""Problem commands: validate, model, run (and its alias pipeline), size (each through :mod:`biped_ocp.api`)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app, demand_failed

FileArg = Annotated[Path, typer.Argument(help="problem YAML file", show_default=False)]
Overrides = Annotated[Optional[list[str]], typer.Argument(help="key=value overrides, e.g. pipeline.duration_s=0.64",
                                                            show_default=False)]


def _echo(text: str) -> None:
    typer.echo(text)


@app.command(epilog=example("biped-ocp validate problems/*.yaml"))
def validate(files: Annotated[list[Path], typer.Argument(help="problem YAML files")]) -> None:
    """Validate problem files; prints every problem found and exits 2 if any file is invalid."""
    from biped_ocp import api
    from biped_ocp.errors import UserError

    overrides = [str(f) for f in files if "=" in str(f) and not f.exists()]
    if overrides:
        raise UserError(f"validate takes problem files only; {', '.join(repr(o) for o in overrides)} "
                        f"{'is an override' if len(overrides) == 1 else 'are overrides'} (key=value): allowed: "
                        "problem files here; overrides are checked by the verbs that take them, e.g. 'biped-ocp model "
                        "FILE key=value', which validates and builds the model without simulating")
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


@app.command(epilog=example("biped-ocp model problems/biobiped1_hopping.yaml --urdf biobiped1.urdf"))
def model(file: FileArg, overrides: Overrides = None,
          urdf: Annotated[Optional[Path], typer.Option(help="also write the robot as URDF to this path")] = None,
          ) -> None:
    """Build the model of a problem and print its summary (DoF, masses, actuators, limits)."""
    from biped_ocp import api
    from biped_ocp.model.robot import write_urdf

    loaded = api.load(file, overrides or [])
    if urdf is not None:
        _check_urdf_target(urdf)
    biped = api.model(loaded)
    _echo(biped.summary())
    if loaded.robot_import is not None:
        from biped_ocp.model.urdf_import import pinocchio_agreement

        decl, path = loaded.robot_import
        a = pinocchio_agreement(biped.robot, decl, path)
        _echo(f"  imported: against Pinocchio's buildModelFromUrdf + buildReducedModel of {path} at {a.states} random "
              f"states: max |dM| {a.mass_matrix:.1e}, |dRNEA| {a.rnea:.1e}, |dp contacts| {a.contacts:.1e}")
    if urdf is not None:
        write_urdf(biped.robot, urdf)
        _echo(f"wrote {urdf}")


def _check_urdf_target(path: Path) -> None:
    """Refuse ``--urdf`` onto an existing file that is no URDF (the problem file itself, a robot file):
    biped-ocp never replaces a file it did not write."""
    from biped_ocp.errors import UserError

    if not path.exists():
        return
    if path.is_dir():
        raise UserError(f"--urdf {path}: a folder; allowed: a file path (e.g. {path / 'robot.urdf'})")
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise UserError(f"--urdf {path}: cannot be read ({exc.strerror}); allowed: a new file or an earlier "
                        "URDF export") from None
    if b"<robot" not in head:
        raise UserError(f"--urdf {path} exists and is not a URDF (no <robot> element at its start); biped-ocp never "
                        "replaces a file it did not write: allowed: a new file or an earlier URDF export")


def _print_verdicts(outcome) -> None:
    from biped_ocp.report.pipeline_report import verdict_lines

    for line in verdict_lines(outcome.verdicts, outcome.result.metadata.supply_voltage_v):
        _echo(line)


def _exit_code(outcome, require_feasible: bool) -> int:
    """1 failed / implausible (reason on stderr), 3 infeasible with --require-feasible, else 0."""
    v = outcome.verdicts
    if v.status != "ok":
        typer.echo(f"error: simulation {v.status}: {v.status_reason}", err=True)
        return 1
    if v.design in ("infeasible", "not rated") and require_feasible:
        typer.echo(f"error: --require-feasible: {v.design_reason}", err=True)
        return 3
    return 0


def _pipeline(file: Path, overrides: list[str] | None, out: Path | None, animation: bool | None,
              convergence: bool, require_feasible: bool) -> int:
    from biped_ocp import api

    loaded = api.load(file, overrides or [])
    where = api.check_output(out if out is not None else api.report_dir(loaded), "pipeline")
    biped = api.model(loaded)
    _echo(biped.summary())
    if out is None and loaded.overrides:
        _echo(f"overrides {' '.join(loaded.overrides)}: the report goes to {where} (not the problem's own folder)")
    run = api.run(loaded, biped, where, animation=animation, convergence=convergence)
    outcome = run.outcome
    res = outcome.result
    st = res.stats
    _echo(f"solver: {res.status}: step 1 {st['stiff'].wall_time_s:.3f} s ({st['stiff'].steps} steps), "
          f"step 3 {st['elastic'].wall_time_s:.3f} s ({st['elastic'].steps} steps) of integration; "
          f"{res.timing_text()}")
    for msg in res.metadata.messages:
        typer.echo(f"warning: {msg}", err=True)
    _print_verdicts(outcome)
    _echo(f"report: {run.report / 'index.html'}")
    return _exit_code(outcome, require_feasible)


OutOpt = Annotated[Optional[Path], typer.Option(help="report folder (default reports/<file stem>, with overrides "
                                                     "reports/<file stem>__<hash of the overrides>)")]
AnimOpt = Annotated[Optional[bool], typer.Option(help="write the stick-figure GIFs (default: the problem's "
                                                      "report.animation)")]
FeasibleOpt = Annotated[bool, typer.Option("--require-feasible", help="exit 3 when the design is not feasible (infeasible or not rated)")]


ConvergenceOpt = Annotated[bool, typer.Option(help="re-run at 100x tighter tolerance and compare (the status "
                                                    "checks need it)")]
_RUN_EXAMPLE = "biped-ocp run problems/biobiped1_hopping.yaml pipeline.duration_s=0.64 --no-animation"


@app.command(epilog=example(_RUN_EXAMPLE))
def run(file: FileArg, overrides: Overrides = None, out: OutOpt = None, animation: AnimOpt = None,
        convergence: ConvergenceOpt = True, require_feasible: FeasibleOpt = False) -> int:
    """The main job: validate, build the model, run and verify the pipeline, give both verdicts, write the report.

    Exit 0 when the simulation is ok (an infeasible design is a valid result), 1 when it failed or is
    implausible, 3 with --require-feasible and an infeasible design.
    """
    return _pipeline(file, overrides, out, animation, convergence, require_feasible)


@app.command("pipeline", epilog=example(_RUN_EXAMPLE.replace(" run ", " pipeline ")))
def pipeline(file: FileArg, overrides: Overrides = None, out: OutOpt = None, animation: AnimOpt = None,
             convergence: ConvergenceOpt = True, require_feasible: FeasibleOpt = False) -> int:
    """An alias of 'run': the same arguments, options, output and exit codes."""
    return _pipeline(file, overrides, out, animation, convergence, require_feasible)


@app.command(epilog=example("biped-ocp size problems/biobiped1_hopping.yaml sizing.motor_families=[RE] "
                             "sizing.lever_ratios=[3.0]"))
def size(file: FileArg, overrides: Overrides = None,
         out: Annotated[Optional[Path], typer.Option(help="report folder (default <report folder>/sizing)")] = None,
         all_candidates: Annotated[bool, typer.Option(
             "--all-candidates", help="also write every screened candidate (candidates_all.parquet with pyarrow, "
                                      "else candidates_all.csv.gz); default the feasible ones only")] = False,
         ocp: Annotated[bool, typer.Option(
             "--ocp", help="also re-optimize the problem's 'ocp' task for the screen's units (sizing.ocp: one unit "
                           "per motor frame x gearhead family), each judged by the same limits")] = False,
         ) -> int:
    """Screen every catalog motor x compatible gearhead x n_p against the motion's demands.

    Exits 1 (one paragraph on stderr) when the demand simulation is failed or implausible.
    """
    from biped_ocp import api
    from biped_ocp.results import margin_text

    loaded = api.load(file, [*(overrides or []), *(["sizing.ocp.enabled=true"] if ocp else [])])
    api.check_output(out if out is not None else api.sizing_report_dir(loaded), "sizing")
    biped = api.model(loaded)
    step = "step 1" if loaded.problem.sizing.demand_source == "stiff" else "step 3"
    _echo(f"demands: {step} of the pipeline on {loaded.problem.pipeline.duration_s:g} s of "
          f"{loaded.problem.motion.kind}")
    sized = api.size(loaded, biped, out, show_progress=sys.stderr.isatty(), all_candidates=all_candidates)
    if sized.sizing is None:
        return demand_failed(sized.verdicts, "Nothing was screened and no sizing report was written.")
    outcome = sized.sizing
    res = outcome.screen
    _echo(f"screened {len(res)} candidates ({res.n_feasible} feasible); {sum(u.feasible for u in outcome.units)} of "
          f"{len(outcome.units)} unit types feasible on every joint")
    legs = biped.na // max(1, len(set(biped.groups)))
    for u in outcome.units[:5]:
        n_p = ", ".join(f"{k} {v:g}" for k, v in u.n_p.items())
        _echo(f"  {'ok ' if u.feasible else 'NO '} {u.motor} + {u.gearhead}: {u.mass:.2f} kg per leg "
              f"({legs * u.mass:.2f} kg robot), screen margin {u.margin:+.3f} (binding {u.binding}), n_p {n_p}")
    for c in outcome.confirmations:
        _echo(f"  step-3 check {c.motor} + {c.gearhead}: {'confirmed' if c.confirmed else 'NOT confirmed'}, margin "
              f"{c.step3_margin:+.3f} (binding {c.step3_binding})"
              + (f"; step-3 simulation {c.status.upper()}, not a result" if c.status != "ok" else ""))
    pu = outcome.problem_unit
    if pu:
        v = pu.step3
        if v is not None:
            how = "the verdict of run" if pu.model == "catalog keys" else "rated as the reference drive"
            _echo(f"  problem unit, step 3 ({how}): design {v.status.upper()}, margin {margin_text(v.margin)}, "
                  f"binding {v.binding}")
        for r in pu.joints:
            _echo(f"  problem unit, {r.group}: screen margin {r.screen_margin:+.3f} (binding {r.screen_binding}); "
                  f"supply voltage utilization screen {r.screen_voltage_utilization:.3f}, step 3 "
                  f"{r.step3_utilization.get('supply_voltage', float('nan')):.3f} -> {r.verdict}")
    if sized.optimized is not None:
        _echo_unit_loop(sized.optimized, loaded.problem.sizing.objective)
    _echo(f"report: {sized.report}")
    return 0


def _echo_unit_loop(loop, objective: str) -> None:
    """The OCP in the loop on the console: per unit, the fixed and the optimized motion's verdicts."""
    from biped_ocp.results import margin_text

    def word(v) -> str:
        return "-" if v is None else f"{v.status.upper()} {margin_text(v.margin)} ({v.binding})"

    _echo(f"OCP in the loop: {len(loop.units)} units ({loop.candidates} passed the screen's margin), "
          f"{loop.intervals} intervals, {loop.timing.get('total_s', float('nan')):.0f} s")
    for u in loop.units:
        opt = word(u.verdict) if u.verdict is not None else u.outcome
        _echo(f"  {u.label}: fixed motion {word(u.fixed_verdict)}; optimized motion {opt}"
              + (f", objective {u.objective:.4g}" if u.verdict is not None else f" ({u.why})"))
    only = loop.only_optimized()
    _echo("  feasible only with the optimized motion: " + (", ".join(u.label for u in only) or "none"))
    best = next((u for u in loop.ranked(objective) if u.optimized_feasible), None)
    _echo(f"  best by the optimized motion ({objective}): " + (best.label if best is not None else
                                                                "none (no unit has a feasible optimized motion)"))
