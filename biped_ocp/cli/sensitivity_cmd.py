"""``biped-ocp sensitivity``: the Sec. V verdicts against the derivative filter and the hopping turnaround."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app
from biped_ocp.errors import UserError

FileArg = Annotated[Path, typer.Argument(help="problem YAML file", show_default=False)]
Overrides = Annotated[Optional[list[str]], typer.Argument(help="key=value overrides applied to every run, e.g. "
                                                            "pipeline.duration_s=0.64", show_default=False)]


def _values(text: str, option: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"{option} {text!r}: give comma-separated numbers, e.g. 5,10,20,40") from None
    if not values or any(not v > 0 for v in values):
        raise UserError(f"{option} {text!r}: give one or more positive numbers, e.g. 5,10,20,40")
    return values


@app.command(epilog=example("biped-ocp sensitivity problems/biobiped1_hopping.yaml --cutoffs 10,20 --turnarounds 20"))
def sensitivity(
    file: FileArg,
    overrides: Overrides = None,
    out: Annotated[Optional[Path], typer.Option(help="report folder (default <report folder>/sensitivity)")] = None,
    cutoffs: Annotated[str, typer.Option(help="derivative-filter cut-offs in Hz, comma-separated")] = "5,10,20,40",
    turnarounds: Annotated[str, typer.Option(help="turnarounds of the hopping profile in ms, comma-separated "
                                                  "(hopping only; each new one compiles a step-1 simulator)")
                           ] = "5,10,20,50,100",
    convergence: Annotated[bool, typer.Option(help="make each run's tolerance re-run, as run does (its status "
                                                  "checks need it)")] = True,
) -> None:
    """Run the pipeline over the derivative-filter cut-off and (hopping) the profile turnaround, one axis at a
    time around the problem's values, and write the verdict table of the paper's Sec. V statements."""
    from biped_ocp import api

    cut = _values(cutoffs, "--cutoffs")
    turn = _values(turnarounds, "--turnarounds")
    loaded = api.load(file, overrides or [])
    done = api.sensitivity(loaded, cut, turn, out_dir=out, convergence=convergence)
    study = done.study
    statements = [s.statement for s in study.runs[0].statements]
    for k, s in enumerate(statements, 1):
        typer.echo(f"S{k}: {s}")
    for r in study.runs:
        what = "problem" if r.axis == "problem" else f"{r.axis} {r.value:g}"
        joints = "; ".join(f"{g} {j.time_at_voltage_limit_pct:.1f} % {j.peak_abs_voltage_cmd_v:.1f} V "
                           f"{j.rms_tracking_error_q_deg:.2f} deg" for g, j in r.joints.items())
        verdicts = " ".join(f"S{k}:{s.verdict}" for k, s in enumerate(r.statements, 1))
        typer.echo(f"{what:>16}: {r.status}; {joints}; GRF {r.peak_grf_elastic_bw:.2f} BW; {verdicts}")
    typer.echo(f"report: {done.report}")
