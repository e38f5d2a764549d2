"""``biped-ocp ocp-shortlist``: folded into ``biped-ocp size --ocp`` (the OCP in the loop of sizing)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.main import app


@app.command("ocp-shortlist", hidden=True,
             context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def ocp_shortlist(file: Annotated[Optional[Path], typer.Argument(show_default=False)] = None) -> int:
    """Folded into ``size --ocp``: the screen's units, each with the problem's OCP re-optimized for it."""
    typer.echo("error: ocp-shortlist is now `biped-ocp size FILE --ocp` (the screen's units, one per motor frame x "
               "gearhead family, each with the problem's 'ocp' task re-optimized for it, its ratings imposed, judged "
               "by the same limits; sizing.ocp sets how many); see docs/sizing.md", err=True)
    return 2
