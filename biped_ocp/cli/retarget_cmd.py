"""``biped-ocp retarget``: a human gait file retargeted onto the robot, its report and the pipeline on it."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app

GaitArg = Annotated[Path, typer.Argument(help="human gait CSV of the shipped form (gait_cycle_pct, hip_flexion_r_deg, "
                                              "knee_flexion_r_deg, ankle_dorsiflexion_r_deg)", show_default=False)]
Overrides = Annotated[Optional[list[str]], typer.Argument(help="key=value overrides of the problem, e.g. "
                                                               "ocp.retarget.human_speed_m_per_s=2.5",
                                                          show_default=False)]


def _default_problem() -> Path:
    from biped_ocp.paths import problems_dir

    return problems_dir() / "retarget_running.yaml"


@app.command(epilog=example("biped-ocp retarget biped_ocp/data/gait/running_mean_cycle.csv",
                            "biped-ocp retarget biped_ocp/data/gait/running_bmc_subject01.csv reference.cycle_s=0.7652 "
                            "ocp.retarget.human_speed_m_per_s=2.5 --out /tmp/rt"))
def retarget(gait: GaitArg, overrides: Overrides = None,
             problem: Annotated[Optional[Path], typer.Option(help="problem file with the robot, its units and an "
                                                             "ocp.retarget section (default: the shipped "
                                                             "problems/retarget_running.yaml)")] = None,
             out: Annotated[Optional[Path], typer.Option(help="report folder (default reports/<problem>__<hash>/"
                                                         "retarget)")] = None,
             pipeline: Annotated[bool, typer.Option(help="run the paper's pipeline on the retargeted reference")]
             = True) -> None:
    """Retarget GAIT's running cycle onto the robot: the periodic running closest to the human's angles at the
    human's (or its Froude-scaled) speed; writes the retargeted gait file, its report and the pipeline's run on it.
    Exit 1 when no running motion within the ratings is found (the binding constraints named) or the result is
    implausible; exit 2 for a malformed gait file (file:line)."""
    from biped_ocp import api
    from biped_ocp.errors import UserError
    from biped_ocp.reference.gait import load_gait_csv

    problem = problem or _default_problem()
    load_gait_csv(gait)  # a malformed file: file:line, before any work
    loaded = api.load(problem, [*(overrides or []), f"reference.file={gait.resolve()}"])
    if loaded.problem.ocp is None or loaded.problem.ocp.retarget is None:
        raise UserError(f"{problem}: the problem has no 'ocp.retarget' section; allowed: a problem with one "
                        "(see problems/retarget_running.yaml)")
    rt = api.retarget(loaded, out_dir=out, with_pipeline=pipeline)
    typer.echo(f"status {rt.status}: {rt.reason}")
    typer.echo(f"task: {rt.task.line()}")
    typer.echo(f"retargeting (model, OCP, re-simulations) {rt.wall_time_s:.1f} s; pipeline {rt.pipeline_s:.1f} s")
    if rt.ocp is not None and rt.ocp.success:
        typer.echo(rt.ocp.design_line())
    if rt.cycle is not None:
        for g, c in rt.cycle.changes_deg.items():
            typer.echo(f"  {g}: robot - human RMS {c['rms']:.2f} deg, largest {c['max']:.2f} deg, mean {c['mean']:+.2f} deg")
        typer.echo(f"retargeted gait file: {rt.gait}")
    if rt.pipeline is not None:
        summary = rt.pipeline_summary()
        typer.echo(f"pipeline on it: {summary['line']}")
        for r in summary["reproduction"]:
            typer.echo(f"  [{r['verdict']}] {r['statement']}: {r['measured']}")
    typer.echo(f"report: {rt.report / 'index.html'}")
    if rt.status != "ok":
        typer.echo(rt.reason, err=True)
        sys.exit(1)
