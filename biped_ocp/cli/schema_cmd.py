"""``biped-ocp schema``: the JSON Schema of problem, robot and sweep files, for editors and validators."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import app


class SchemaKind(str, Enum):
    """The file kinds with a schema."""

    problem = "problem"
    robot = "robot"
    sweep = "sweep"


def _is_schema(path: Path) -> bool:
    """``path`` holds a JSON Schema (an earlier one of this command), judged by its start."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return True  # the write says what is wrong
    return head.lstrip().startswith(b"{") and b'"$schema"' in head


@app.command(epilog=example("biped-ocp schema problem --out schemas/problem.schema.json"))
def schema(kind: Annotated[SchemaKind, typer.Argument(help="which file: problem, robot or sweep",
                                                      show_default=False)],
           out: Annotated[Optional[Path], typer.Option(help="write the schema to this file (default: print "
                                                       "it)")] = None) -> None:
    """Write the JSON Schema (draft 2020-12) of problem, robot or sweep files: structure, types, units
    and ranges (checks across fields stay with 'biped-ocp validate').

    Editors using the YAML language server then complete and check a file whose first line is
    '# yaml-language-server: $schema=../schemas/problem.schema.json'.
    """
    from biped_ocp import api
    from biped_ocp.errors import UserError

    text = api.json_schema_text(kind.value)
    if out is None:
        typer.echo(text, nl=False)
        return
    if out.is_file() and not _is_schema(out):
        raise UserError(f"--out {out} exists and is not a JSON Schema; biped-ocp never replaces a file it did not "
                        "write: allowed: a new file or an earlier schema file")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise UserError(f"--out {out}: cannot write the schema: {exc.strerror or exc}; allowed: a file in a "
                        "writable folder") from None
    typer.echo(f"wrote {out}")
