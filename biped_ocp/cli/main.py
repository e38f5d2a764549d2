"""The ``biped-ocp`` command: argument parsing, progress and exit codes only.

Every sub-command lives in its own module and calls the Python API; user mistakes arrive here
as :class:`biped_ocp.errors.UserError` and leave as one message on stderr and exit code 2.

Exit codes
----------
0  done (for ``run``: the simulation is ok; an infeasible design is a valid result)
1  the simulation failed or is implausible (one paragraph on stderr says why)
2  bad input (the message names the file, line, field and what is allowed)
3  ``--require-feasible`` and the design is infeasible
130  interrupted by Ctrl-C (SIGINT); 143  terminated (SIGTERM). Either way nothing half-written is
     left: temporary folders are removed and an earlier report stays as it was.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
from typing import Annotated, Optional

import typer

from biped_ocp.errors import Interrupted, UserError

app = typer.Typer(
    name="biped-ocp",
    help="Trajectory optimization and actuator sizing for elastic legged robots.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def demand_failed(verdicts, nothing: str) -> int:
    """The error line of a verb that judges units by the fixed motion's demands when that motion's
    simulation failed or is implausible (``nothing``: what was not done, a sentence); exit 1."""
    typer.echo(f"error: the demand simulation is {verdicts.status}: {verdicts.status_reason} {nothing}", err=True)
    return 1


def _on_signal(signum: int, frame: object) -> None:
    # a second signal while cleaning up must not interrupt the cleanup
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    Interrupted.last_signal = signum
    raise Interrupted(signum)


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        try:
            v = version("biped_ocp")
        except PackageNotFoundError:  # pragma: no cover - running from a source tree
            from biped_ocp import __version__ as v
        typer.echo(f"biped-ocp {v}")
        raise typer.Exit(0)


@app.callback()
def _root(version: Annotated[Optional[bool], typer.Option("--version", callback=_version, is_eager=True,
                                                          help="print the version and exit")] = None) -> None:
    """Trajectory optimization and actuator sizing for elastic legged robots."""


#: Command groups whose module is imported only when the group is asked for (``biped-ocp catalog ...``)
#: or for the full help: the catalog commands import the sizing package and the catalog (about 0.5 s),
#: which ``run`` does not need before its pipeline step.
_LAZY_GROUPS = {"catalog": "catalog_cmd"}


def _register(argv: list[str] | None = None) -> None:
    """Import the command modules (each registers itself on ``app``).

    ``argv`` (default ``sys.argv[1:]``) names the command; a lazy group's module is imported only
    when that group is the command, or when no command is given (the help lists every command).
    """
    args = sys.argv[1:] if argv is None else argv
    first = next((a for a in args if not a.startswith("-")), None)
    if first in _LAZY_GROUPS:
        __import__(f"biped_ocp.cli.{_LAZY_GROUPS[first]}")
        return
    # imported here so that each command module registers itself on ``app``
    from biped_ocp.cli import (
        batch_cmd,  # noqa: F401
        compare_cmd,  # noqa: F401
        ocp_cmd,  # noqa: F401
        pareto_cmd,  # noqa: F401
        problem_cmd,  # noqa: F401
        retarget_cmd,  # noqa: F401
        schema_cmd,  # noqa: F401
        sensitivity_cmd,  # noqa: F401
        shortlist_cmd,  # noqa: F401
    )

    if first is None or first not in app_command_names():
        for module in _LAZY_GROUPS.values():
            __import__(f"biped_ocp.cli.{module}")


def app_command_names() -> set[str]:
    """Names of the commands registered so far."""
    return {c.name or (c.callback.__name__ if c.callback else "") for c in app.registered_commands}


def blank_argument(args: list[str]) -> str | None:
    """What is wrong with the first empty or blank argument of ``args`` (None: there is none).

    An empty path would mean the current folder (``--out ""`` would write a report into it, a
    problem file ``""`` is the folder itself): no verb takes an empty value, so it is refused
    before any work.
    """
    for i, arg in enumerate(args):
        option, eq, value = arg.partition("=") if arg.startswith("--") else ("", "", arg)
        if option and not eq:
            continue
        if value.strip():
            continue
        named = option or (args[i - 1] if i and args[i - 1].startswith("--") else "")
        what = f"{named} {value!r}" if named else f"argument {i + 1} ({value!r})"
        return (f"{what}: an empty value; allowed: a value that is not blank (an empty path would mean the "
                f"current folder){'; or leave ' + named + ' out' if named else ''}")
    return None


def main(argv: list[str] | None = None) -> None:
    """Entry point of the console script; exits with the codes listed in the module docstring."""
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    from biped_ocp import progress

    progress.enable("auto")  # stderr: tqdm on a terminal, plain lines otherwise (CI, pipes)
    code = 0
    try:
        blank = blank_argument(sys.argv[1:] if argv is None else argv)
        if blank is not None:
            raise UserError(blank)
        _register(argv)
        rv = app(args=argv, standalone_mode=False)
        code = rv if isinstance(rv, int) else 0
    except Interrupted as exc:
        what = "interrupted (Ctrl-C)" if exc.signum == signal.SIGINT else "terminated (SIGTERM)"
        print(f"biped-ocp: {what}; nothing half-written was left", file=sys.stderr)
        code = exc.exit_code
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = exc.exit_code
    except OSError as exc:  # a path the user gave cannot be read or written
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"error: {exc.strerror or exc}{where}", file=sys.stderr)
        code = 2
    except typer.Abort:
        print("biped-ocp: aborted", file=sys.stderr)
        code = 130
    except KeyboardInterrupt:
        print("biped-ocp: interrupted (Ctrl-C); nothing half-written was left", file=sys.stderr)
        code = 130
    except Exception as exc:  # usage errors of click (typer may vendor its own copy)
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):  # ClickException: bad usage
            exc.show()
            code = 2
        elif type(exc).__name__ == "Exit" and hasattr(exc, "exit_code"):  # --help and the like
            code = exc.exit_code
        else:
            raise
    finally:  # a call of main() in a Python process leaves no global state behind
        progress.disable()
        Interrupted.last_signal = None
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    sys.stdout.flush()
    sys.exit(code)


def console() -> None:
    """The ``biped-ocp`` console script (and ``python -m biped_ocp``): :func:`main`, then a quick exit.

    When the command is over, everything written and the standard streams flushed, the exit
    handlers run (logging, the multiprocessing finalizers that remove the IPOPT log folders) and
    the process ends with ``os._exit``: the interpreter's teardown of the cached CasADi Functions,
    the catalog and the model is skipped (0.1 s after ``validate``, 0.35-0.4 s after ``size``,
    measured). With a thread other than the main one still running it exits normally, so that
    thread is joined as usual. An in-process call of :func:`main` (tests, notebooks) is unchanged.
    """
    try:
        main()
    except SystemExit as exc:
        code = exc.code
    else:  # pragma: no cover - main() always exits
        code = 0
    if not isinstance(code, int):  # sys.exit(message): Python prints it and exits 1
        if code is not None:
            print(code, file=sys.stderr)
        code = 0 if code is None else 1
    if any(t is not threading.main_thread() and t.is_alive() and not t.daemon for t in threading.enumerate()):
        sys.exit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (biped-ocp ... | head): nothing left to say
            pass
    os._exit(code)
