"""``biped-ocp compare PROBLEM UNIT [UNIT ...]``: catalog units side by side on one motion."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.main import app


@app.command()
def compare(
    file: Annotated[Path, typer.Argument(help="problem YAML file", show_default=False)],
    units: Annotated[
        list[str],
        typer.Argument(
            help="units MOTOR+GEARHEAD (catalog keys or order numbers), optionally @hip=8,knee=4,ankle=4 "
            "(n_p per joint group; default the screen's best n_p)",
            show_default=False,
        ),
    ],
    out: Annotated[Optional[Path], typer.Option(help="report folder (default <report folder>/compare)")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="key=value override (repeatable)")] = None,
) -> int:
    """Screen and simulate catalog units on the problem's motion; write a side-by-side report and CSV.

    Exits 1 (one paragraph on stderr) when the demand simulation is failed or implausible.
    """
    from biped_ocp import api

    loaded = api.load(file, overrides or [])
    compared = api.compare(loaded, units, out_dir=out)
    if compared.verdicts is not None and compared.verdicts.status != "ok":
        v = compared.verdicts
        typer.echo(f"error: the demand simulation is {v.status}: {v.status_reason} Nothing was compared and no "
                   "comparison report was written.", err=True)
        return 1
    for u in compared.units:
        n_p = ", ".join(f"{g} {v:g}" for g, v in u.n_p.items())
        typer.echo(
            f"  {'ok ' if u.confirmed else 'NO '} {u.label} (n_p {n_p}): {u.mass_per_leg:.2f} kg per leg "
            f"({u.mass:.2f} kg robot); screen margin {u.screen_margin:+.3f} ({u.screen_binding}); step 3 "
            f"design {u.step3.status.upper() if u.step3 else '-'}, margin {u.step3_margin:+.3f} "
            f"({u.step3_binding}); supply peak {u.supply.peak_supply_current:.1f} A, regenerated "
            f"{u.supply.regenerated_energy:.3g} J" + (f"; step-3 simulation {u.status.upper()}, not a result"
                                                       if u.status != "ok" else "")
        )
    typer.echo(f"report: {compared.report}")
    return 0
