"""The ``biped-ocp`` command: argument parsing and exit codes only.

Every sub-command lives in its own module and calls the Python API; user mistakes arrive here
as :class:`biped_ocp.errors.UserError` and leave as one message on stderr and exit code 2.
"""

from __future__ import annotations

import sys

import typer

from biped_ocp.errors import UserError

app = typer.Typer(
    name="biped-ocp",
    help="Trajectory optimization and actuator sizing for elastic legged robots.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _register() -> None:
    # imported here so that each command module registers itself on ``app``
    from biped_ocp.cli import problem_cmd  # noqa: F401
    from biped_ocp.cli import batch_cmd  # noqa: F401

    try:
        from biped_ocp.cli import catalog_cmd  # noqa: F401
    except ImportError:  # pragma: no cover - catalog commands not built yet
        pass


def main(argv: list[str] | None = None) -> None:
    """Entry point of the console script; exits with 0 (ok), 1 (run failed) or 2 (bad input)."""
    _register()
    try:
        app(args=argv, standalone_mode=False)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(exc.exit_code)
    except OSError as exc:  # a path the user gave cannot be read or written
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"error: {exc.strerror or exc}{where}", file=sys.stderr)
        sys.exit(2)
    except typer.Abort:
        print("aborted", file=sys.stderr)
        sys.exit(130)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    except Exception as exc:  # usage errors of click (typer may vendor its own copy)
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):  # ClickException: bad usage
            exc.show()
            sys.exit(2)
        if type(exc).__name__ == "Exit" and hasattr(exc, "exit_code"):  # --help and the like
            sys.exit(exc.exit_code)
        raise
    sys.exit(0)
