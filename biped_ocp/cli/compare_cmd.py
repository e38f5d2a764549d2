"""``biped-ocp compare PROBLEM UNIT [UNIT ...] [KEY=VALUE ...]``: catalog units side by side on one motion."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example, split_units
from biped_ocp.cli.main import app, demand_failed


@app.command(epilog=example("biped-ocp compare problems/biobiped1_hopping_catalog.yaml 310007+166940 "
                             "310007+166940@hip=3,knee=3,ankle=3 pipeline.duration_s=0.64"))
def compare(
    file: Annotated[Path, typer.Argument(help="problem YAML file", show_default=False)],
    args: Annotated[
        list[str],
        typer.Argument(
            metavar="UNIT... [KEY=VALUE...]",
            help="units MOTOR+GEARHEAD (catalog keys or order numbers), optionally @hip=8,knee=4,ankle=4 "
            "(n_p per joint group; default the screen's best n_p), and key=value overrides as in every verb, e.g. "
            "pipeline.duration_s=0.64",
            show_default=False,
        ),
    ],
    out: Annotated[Optional[Path], typer.Option(help="report folder (default <report folder>/compare)")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option(
        "--set", help="key=value override: an alias of the positional form (repeatable)")] = None,
) -> int:
    """Screen and simulate catalog units on the problem's motion; write a side-by-side report and CSV.

    Every unit is checked before any work. Exits 1 (one paragraph on stderr) when the demand
    simulation is failed or implausible.
    """
    units, positional = split_units(args)
    from biped_ocp.sizing.compare import parse_unit

    for unit in units:  # a mistyped unit fails at once, before the problem is loaded or simulated
        parse_unit(unit)
    from biped_ocp import api

    loaded = api.load(file, [*positional, *(overrides or [])])
    compared = api.compare(loaded, units, out_dir=out)
    if compared.verdicts is not None and compared.verdicts.status != "ok":
        return demand_failed(compared.verdicts, "Nothing was compared and no comparison report was written.")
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
