"""``biped-ocp batch``: run a sweep file with progress; exit 0 (every job ran), 1 (some failed), 2 (bad input).

Ctrl-C or SIGTERM stop the sweep with the signal's exit code (130, 143, see :mod:`biped_ocp.cli.main`);
every job finished by then is in the database, the workers are ended, and ``--resume`` runs the rest.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from biped_ocp.cli.grammar import example
from biped_ocp.cli.main import Interrupted, app


class _Progress:
    """tqdm bar on a terminal (counts, rate, ETA), one plain line per job otherwise."""

    def __init__(self, tty: bool):
        self.tty = tty
        self.bar = None
        self.start = time.perf_counter()
        self.todo = 0
        self.bad = 0

    def __call__(self, kind: str, **info: Any) -> None:
        if kind == "start":
            self.todo = info["todo"]
            typer.echo(f"{info['total']} jobs, {info['skipped']} already recorded, {info['todo']} to run "
                       f"({info['engine']})", err=True)
            if self.tty and self.todo:
                from tqdm import tqdm

                self.bar = tqdm(total=self.todo, unit="job", dynamic_ncols=True, file=sys.stderr)
        elif kind == "result":
            out = info["outcome"]
            self.bad += out["status"] != "ok"
            if self.bar is not None:
                self.bar.set_postfix_str(f"failed {self.bad}", refresh=False)
                self.bar.update(1)
            else:
                done, elapsed = info["done"], time.perf_counter() - self.start
                rate = done / elapsed if elapsed > 0 else 0.0
                eta = (self.todo - done) / rate if rate > 0 else float("nan")
                verdict = out["status"] if out["status"] != "ok" else ("feasible" if out.get("feasible") else
                                                                       "infeasible")
                params = ", ".join(f"{k}={v}" for k, v in info["spec"].params.items())
                typer.echo(f"[{done}/{self.todo}] {verdict} {out.get('wall_s', 0):.2f} s | {params} | "
                           f"{rate * 60:.1f} jobs/min, ETA {eta:.0f} s", err=True)
        elif kind == "writing":
            self.close()
            typer.echo("writing the results table and report ...", err=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


@app.command(epilog=example("biped-ocp batch problems/sweeps/problem_files_screen.yaml --workers 2",
                            "biped-ocp batch problems/sweeps/problem_files_screen.yaml --resume"))
def batch(sweep: Annotated[Path, typer.Argument(help="sweep YAML file", show_default=False)],
          workers: Annotated[Optional[int], typer.Option(help="local worker processes (default: every core)")] = None,
          scheduler: Annotated[Optional[str], typer.Option(help="Dask scheduler address, tcp://HOST:PORT")] = None,
          resume: Annotated[bool, typer.Option(help="run only the jobs without a record")] = False,
          retry_failed: Annotated[bool, typer.Option(help="also re-run failed and timed-out jobs")] = False,
          timeout: Annotated[Optional[float], typer.Option(help="per-job wall-time limit [s]")] = None,
          out: Annotated[Optional[Path], typer.Option(help="output folder (default reports/<sweep name>)")] = None,
          wait: Annotated[float, typer.Option(help="wait up to this long [s] for another driver of the same store "
                                                   "to finish (default 0: refuse at once)")] = 0.0,
          ) -> None:
    """Run a sweep of designs in parallel, each recorded in SQLite as it finishes; report at the end."""
    from biped_ocp import api
    from biped_ocp.spec.sweep import MAX_JOB_TIMEOUT_S

    if timeout is not None and not 0 < timeout <= MAX_JOB_TIMEOUT_S:
        typer.echo(f"error: --timeout {timeout:g}: allowed: a number of seconds > 0 and <= {MAX_JOB_TIMEOUT_S:g} "
                   "(a week)", err=True)
        sys.exit(2)
    if not 0 <= wait <= 86400:
        typer.echo(f"error: --wait {wait:g}: allowed: 0 to 86400 seconds", err=True)
        sys.exit(2)
    progress = _Progress(sys.stderr.isatty())
    try:
        summary = api.batch(sweep, workers=workers, scheduler=scheduler, resume=resume, retry_failed=retry_failed,
                            timeout_s=timeout, out_dir=out, on_event=progress, wait_s=wait)
    except (KeyboardInterrupt, Interrupted):  # main() prints what stopped it and exits with the signal's code
        progress.close()
        typer.echo("every finished job is recorded; run the same command with --resume to finish the sweep",
                   err=True)
        raise
    progress.close()
    c = summary.counts
    rate = 60 * summary.ran / summary.wall_s if summary.wall_s > 0 else 0.0
    typer.echo(f"{summary.name}: {summary.total} jobs ({summary.ran} run now, {summary.skipped} already recorded) in "
               f"{summary.wall_s:.1f} s ({rate:.1f} jobs/min, {summary.engine}); ok {c.get('ok', 0)}, failed "
               f"{c.get('failed', 0)}, timed out {c.get('timeout', 0)}; feasible designs {summary.feasible}")
    typer.echo(f"database: {summary.database}")
    for label, path in summary.files.items():
        typer.echo(f"{label}: {path}")
    if c.get("failed", 0) or c.get("timeout", 0):
        sys.exit(1)
