"""``biped-ocp optimize``: solve a problem's OCP and write reports/<problem>/ocp/."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app

if TYPE_CHECKING:
    from biped_ocp.ocp.outcome import OcpOutcome, OcpTiming

FileArg = Annotated[Path, typer.Argument(help="problem YAML file with an 'ocp' section", show_default=False)]
Overrides = Annotated[Optional[list[str]], typer.Argument(help="key=value overrides, e.g. ocp.mesh.intervals=200",
                                                            show_default=False)]


#: The first line of ``optimize``'s summary after ``status <verdict>:``.
_VERDICT_GLOSS = {"ok": "solved, and the re-simulations reproduce the optimum within their tolerances",
                  "failed": "IPOPT did not solve the problem (the reason below)",
                  "implausible": "solved, but a re-simulation departs from the optimum (below)",
                  "unchecked": "solved, not re-simulated (--no-resimulate; below)"}


@app.command(epilog=example("biped-ocp optimize problems/ocp_hopping.yaml ocp.mesh.intervals=80"))
def optimize(file: FileArg, overrides: Overrides = None,
             out: Annotated[Optional[Path], typer.Option(help="report folder (default reports/<file stem>/ocp)")] = None,
             resimulate: Annotated[bool, typer.Option(help="re-simulate the optimum (open loop over one cycle, closed "
                                                      "loop over ocp.resimulation.closed_loop_cycles); without it "
                                                      "the status is 'unchecked'")] = True,
             check_mesh: Annotated[bool, typer.Option(help="re-solve the optimum on twice the intervals, started "
                                                      "from it: the status is 'implausible' where the objective or "
                                                      "a peak voltage or current moves beyond ocp.mesh.check")]
             = False) -> None:
    """Solve the periodic optimal-control problem of FILE; exit 1 (one paragraph) if IPOPT fails."""
    from biped_ocp import api

    loaded = api.load(file, overrides or [])
    spec = loaded.problem.ocp
    if spec is None:
        from biped_ocp.errors import UserError

        raise UserError(f"{file}: the problem has no 'ocp' section; allowed: a problem with one "
                        "(see problems/ocp_hopping.yaml)")
    typer.echo(f"OCP {loaded.problem.name}: {spec.transcription.kind} (degree {spec.transcription.degree}), "
               f"{spec.mesh.intervals} intervals, symmetry {spec.symmetry}, {len(spec.continuation)} continuation "
               "stage(s) + final")
    folder = out if out is not None else api.report_dir(loaded) / "ocp"
    outcome = api.optimize(loaded, resimulate=resimulate, out_dir=folder, check_mesh=check_mesh)
    typer.echo(f"status {outcome.verdict}: {_VERDICT_GLOSS[outcome.verdict]}")
    _echo_stages(outcome)
    if outcome.metadata.starts:
        typer.echo(outcome.metadata.starts_line())
    _echo_timing(outcome.timing)
    if outcome.success:
        _echo_optimum(outcome)
    if outcome.metadata.codesign is not None:
        for line in outcome.metadata.codesign.lines():
            typer.echo(line)
    typer.echo(f"report: {folder / 'index.html'}")
    _echo_paragraphs_and_exit(outcome)


def _echo_stages(outcome: OcpOutcome) -> None:
    """One line per continuation stage of every start."""
    for st in outcome.stages:
        step = f" ({st.start})" if "halfway" in st.start else ""  # a stage step control inserted
        typer.echo(f"  stage {st.setting.text()}: {st.status}, {st.iterations} iterations, objective "
                   f"{st.objective:.6g}, {st.wall_time_s:.1f} s{step}"
                   + ("" if st.kept else " (another start's; not reported)"))


def _echo_timing(t: OcpTiming) -> None:
    """Where the wall time went [s]: set-up, solve, re-simulations, compiling."""
    summed = f" (summed over the starts, {t.start_workers} at a time)" if t.start_workers else ""
    resim = "".join(f", {what} {v:.1f} s" for what, v in (("open-loop re-simulation", t.resimulation_s),
                                                            ("closed loop", t.closed_loop_s)) if v is not None)
    typer.echo(f"set-up {t.setup_s:.1f} s, solve {t.solve_s:.1f} s{summed}{resim}, total {t.total_s:.1f} s, of which "
               f"compiling C code {t.compile_s:.1f} s")


def _echo_optimum(outcome: OcpOutcome) -> None:
    """A solved optimum's figures, its most active constraint groups, re-simulations, mesh check and design."""
    m = outcome.metrics
    clear = m.clearance_mid_flight_m
    clear = "not computed (no flight segment in the mesh)" if clear is None else f"{clear * 100:.2f} cm"
    typer.echo(f"cycle {m.cycle_time_s * 1e3:.1f} ms, flight {m.flight_time_s * 1e3:.1f} ms, clearance at "
               f"mid-flight {clear}, peak GRF {m.peak_grf_bw:.2f} BW")
    typer.echo("peak |U| [V]: " + ", ".join(f"{j} {v:.2f}" for j, v in m.peak_voltage_v.items()))
    sim = outcome.resimulation.energy_j if outcome.resimulation is not None else {}
    typer.echo("energy per cycle [J]: " + ", ".join(f"{k} {v:.4g}" + (f" (re-simulated {sim[k]:.4g})" if k in sim
                                                                     else "") for k, v in m.energy_j.items()))
    if m.work_smoothing is not None:
        typer.echo(m.work_smoothing.line())
    _echo_active_groups(outcome.solve.groups)
    if outcome.regularization_line():
        typer.echo(outcome.regularization_line())
    rs = outcome.resimulation
    if rs is not None:
        typer.echo(f"re-simulation (open loop, one cycle): {rs.line()}")
    cl = outcome.closed_loop
    if cl is not None:
        typer.echo(f"closed loop ({cl.cycles} cycles, step-3 controller): joint error max {cl.max_joint_error_deg:.2f} "
                   f"deg, RMS {cl.rms_joint_error_deg:.2f} deg, base {cl.max_base_error_m * 1e3:.1f} mm -> "
                   f"{'within' if cl.within_tolerance else 'OUTSIDE'} tolerance ({cl.tolerances['joint_deg']:g} deg, "
                   f"{cl.tolerances['base_m'] * 1e3:g} mm)")
    if outcome.mesh_check is not None:
        typer.echo(outcome.mesh_check.line())
    typer.echo(outcome.design_line())


def _echo_active_groups(groups: tuple) -> None:
    """The five constraint groups of largest multiplier sum, structure left out."""
    from biped_ocp.ocp.outcome import group_kind

    active = sorted((g for g in groups  # groups with active entries (not a multiplier's round-off)
                     if g.active and g.multiplier_sum > 0 and group_kind(g.name) != "structure"),
                    key=lambda g: -g.multiplier_sum)[:5]
    for g in active:
        typer.echo(f"  active {g.name} ({group_kind(g.name)}): sum |lambda| {g.multiplier_sum:.4g} ({g.active} "
                   f"entries, largest at {g.where_active})")


def _echo_paragraphs_and_exit(outcome: OcpOutcome) -> None:
    """The paragraphs on the starts and the verdict to stderr; exit 1 where the optimum failed or is implausible."""
    if outcome.starts_paragraph():
        typer.echo(outcome.starts_paragraph(), err=True)
    if outcome.verdict == "unchecked":
        typer.echo(outcome.unchecked_paragraph(), err=True)
    if outcome.verdict == "failed":
        typer.echo(outcome.failure_paragraph(), err=True)
        sys.exit(1)
    if outcome.verdict == "implausible":
        typer.echo(outcome.implausible_paragraph(), err=True)
        sys.exit(1)
