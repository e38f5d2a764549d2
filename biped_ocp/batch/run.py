"""Drive a sweep: plan, skip what is recorded, warm up, fan out, commit each record, write the results.

Output folder (default ``reports/<sweep name>/``): ``batch.sqlite`` (the records),
``results.csv`` (and ``results.parquet`` with pyarrow), ``index.html`` with its figures, and
``designs/<id>/`` full pipeline reports of the best designs. The folder is the sweep's own
(:func:`biped_ocp.report.staging.claim`, before any job runs): one holding another command's report
or other files is refused. The results are written into a staging folder and moved in when complete
(the database stays where it is).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from biped_ocp.batch.engines import DaskEngine, LocalEngine
from biped_ocp.batch.export import write_csv, write_parquet
from biped_ocp.batch.jobs import run_job
from biped_ocp.batch.plan import JobSpec, plan_jobs
from biped_ocp.batch.store import Store, StoreError, holds_data
from biped_ocp.errors import UserError
from biped_ocp.report.staging import MARKER, StagedReport, claim, read_owner
from biped_ocp.spec.sweep import LoadedSweep

#: Name of the database file in the output folder.
DB_NAME = "batch.sqlite"
#: The database and SQLite's files beside it: the folder's own, never staged or replaced.
DB_FILES = (DB_NAME, f"{DB_NAME}-wal", f"{DB_NAME}-shm")
#: What a sweep folder written before folders recorded their owner holds.
_LEGACY_FILES = (*DB_FILES, "results.csv", "results.parquet", "index.html", "figures", "designs")

Event = Callable[..., None]


@dataclass(frozen=True)
class BatchOptions:
    """How to run a sweep.

    Attributes
    ----------
    workers : int, optional
        Local worker processes (default: every core).
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``); local processes when None.
    resume : bool
        Continue a sweep whose database exists: run only the jobs without a record.
    retry_failed : bool
        Also re-run failed and timed-out jobs (implies ``resume``).
    timeout_s : float, optional
        Per-job wall-time limit [s] (default: the sweep's ``job.timeout_s``).
    out_dir : Path, optional
        Output folder (default ``reports/<sweep name>``).
    warm : bool
        Run the first pending job of each problem file in this process before fanning out, so
        the compiled code is built once and the workers load it from the disk cache.
    report : bool
        Write the CSV/Parquet tables, the HTML report and the best designs' reports.
    wait_s : float
        How long to wait for another driver of the same store to finish [s] (0: refuse at once).
    """

    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    retry_failed: bool = False
    timeout_s: float | None = None
    out_dir: Path | None = None
    warm: bool = True
    report: bool = True
    wait_s: float = 0.0


@dataclass
class BatchSummary:
    """What a sweep run did.

    Attributes
    ----------
    name : str
    out_dir, database : Path
    total : int
        Jobs in the sweep.
    skipped : int
        Jobs already recorded (not run).
    ran : int
        Jobs run now.
    counts : dict
        Records of the sweep's jobs by status (``ok``, ``failed``, ``timeout``).
    feasible : int
        Feasible designs among the ``ok`` records.
    wall_s : float
        Wall time of this run [s].
    engine : str
    files : dict
        ``csv``, ``parquet``, ``html`` paths written.
    job_wall_s : float
        Sum of the jobs' own wall times run now [s].
    """

    name: str
    out_dir: Path
    database: Path
    total: int
    skipped: int
    ran: int = 0
    counts: dict = field(default_factory=dict)
    feasible: int = 0
    wall_s: float = 0.0
    engine: str = "local"
    files: dict = field(default_factory=dict)
    job_wall_s: float = 0.0


def _pending(jobs: list[JobSpec], store: Store, retry_failed: bool) -> list[JobSpec]:
    done = store.statuses(j.id for j in jobs)
    return [j for j in jobs if j.id not in done or (retry_failed and done[j.id] != "ok")]


#: Problem sections that only change parameters of the compiled code, never the code itself
#: (catalog units, n_p, stiffness and damping enter the plant as entries of its parameter vector).
PARAMETER_SECTIONS = ("actuators", "sizing", "report", "description", "name", "solver", "checks")


def code_key(spec: JobSpec) -> str:
    """What decides which compiled code a job needs: its problem file and every section but the parameters.

    A motion axis (hopping cycle, running speed, reference file) or a robot or contact change gives
    a new key: new reference and simulator functions to compile (about 25 s each on the 2-core
    machine; then cached on disk by content hash).
    """
    data = json.loads(spec.problem_json)
    for k in PARAMETER_SECTIONS:
        data.pop(k, None)
    return hashlib.sha256(json.dumps([spec.kind, spec.problem_path, data], sort_keys=True).encode()).hexdigest()


def _phases(todo: list[JobSpec]) -> tuple[list[JobSpec], list[JobSpec], list[JobSpec]]:
    """(warm-up here, first job of every other code key, the rest): each compiled function is built once."""
    firsts: dict[str, JobSpec] = {}
    for j in todo:
        firsts.setdefault(code_key(j), j)
    reps = list(firsts.values())
    chosen = {j.id for j in reps}
    return reps[:1], reps[1:], [j for j in todo if j.id not in chosen]


def run_sweep(sweep: LoadedSweep, options: BatchOptions = BatchOptions(), on_event: Event | None = None,
              jobs: list[JobSpec] | None = None) -> BatchSummary:
    """Run a validated sweep.

    Parameters
    ----------
    sweep : LoadedSweep
    options : BatchOptions
    on_event : callable, optional
        ``on_event(kind, **info)`` for progress: ``"start"`` (``total``, ``skipped``, ``todo``,
        ``engine``), ``"result"`` (``spec``, ``outcome``, ``done``, ``todo``), ``"writing"``,
        ``"end"`` (``summary``).
    jobs : list of JobSpec, optional
        The planned jobs (default: :func:`plan_jobs` of the sweep).

    Returns
    -------
    BatchSummary

    Raises
    ------
    UserError
        The database exists and neither ``resume`` nor ``retry_failed`` is set, or the scheduler
        cannot be reached.
    """
    emit = on_event or (lambda kind, **info: None)
    start = time.perf_counter()
    engine = _engine(options)  # a bad --workers or --scheduler fails before the plan and before any job
    out = Path(options.out_dir) if options.out_dir is not None else Path("reports") / sweep.name
    db_path = out / DB_NAME
    resume = options.resume or options.retry_failed
    if holds_data(db_path) and not resume:
        raise UserError(f"{db_path} exists (a previous run of this sweep); continue it with --resume (and "
                        "--retry-failed to re-run its failed jobs), or choose another --out folder")
    _claim(out)
    jobs = jobs if jobs is not None else plan_jobs(sweep, options.timeout_s)
    if isinstance(engine, DaskEngine):
        engine.connect()
    try:
        return _drive(sweep, options, jobs, engine, out, emit, start)
    finally:
        if isinstance(engine, DaskEngine):
            engine.close()


def _engine(options: BatchOptions) -> LocalEngine | DaskEngine:
    if options.scheduler is not None:  # an empty address is refused, not taken for "local"
        return DaskEngine(options.scheduler)
    return LocalEngine(options.workers if options.workers is not None else os.cpu_count() or 1)


def _claim(out: Path) -> None:
    """Make ``out`` the sweep's folder (refused if it holds another command's report or other files)."""
    if read_owner(out) is None and (out / DB_NAME).is_file() and not (out / MARKER).exists():
        # a sweep folder of an earlier release: its own entries are the known names
        foreign = [p.name for p in out.iterdir() if p.name not in _LEGACY_FILES]
        if not foreign:
            claim(out, "batch", files=[p.name for p in out.iterdir()])
            return
    claim(out, "batch", files=[DB_NAME])


def _same_sweep(store: Store, sweep: LoadedSweep) -> None:
    """Refuse a store another sweep wrote (its jobs, facts and report would be mixed with this one's)."""
    facts = store.meta()
    other = facts.get("sweep")
    if other is not None and other != sweep.name:
        raise StoreError(f"{store.path} holds the sweep {other!r} (from {facts.get('file', 'an unknown file')}), not "
                         f"{sweep.name!r}: the file was not modified; resume that sweep with its own file, or run this "
                         "one into another folder (--out)")


def _drive(sweep: LoadedSweep, options: BatchOptions, jobs: list[JobSpec], engine: LocalEngine | DaskEngine,
           out: Path, emit: Event, start: float) -> BatchSummary:
    """Run the pending jobs of a claimed folder (see :func:`run_sweep`)."""
    db_path = out / DB_NAME
    with Store(db_path, options.wait_s) as store:
        _same_sweep(store, sweep)
        store.set_meta(sweep=sweep.name, file=str(sweep.path), description=sweep.sweep.description,
                       jobs=len(jobs))
        todo = _pending(jobs, store, options.retry_failed)
        summary = BatchSummary(name=sweep.name, out_dir=out, database=db_path, total=len(jobs),
                               skipped=len(jobs) - len(todo), engine=engine.name)
        emit("start", total=len(jobs), skipped=summary.skipped, todo=len(todo), engine=engine.name)
        state = {"done": 0}

        def on_result(spec: JobSpec, outcome: dict[str, Any]) -> None:
            store.record(spec, sweep.name, outcome)
            state["done"] += 1
            summary.ran += 1
            summary.job_wall_s += outcome.get("wall_s") or 0.0
            emit("result", spec=spec, outcome=outcome, done=state["done"], todo=len(todo))

        if options.warm and todo:
            here, firsts, rest = _phases(todo)
            for spec in here:
                on_result(spec, run_job(spec))
            phases = [firsts, rest]
        else:
            phases = [todo]
        if any(phases):
            engine.run([p for p in phases if p], on_result)
        rows = store.rows(j.id for j in jobs)
    for r in rows:
        summary.counts[r["status"]] = summary.counts.get(r["status"], 0) + 1
    summary.feasible = sum(1 for r in rows if r["status"] == "ok" and r.get("feasible"))
    if options.report:
        emit("writing")
        summary.files = write_results(sweep, rows, out, summary, jobs)
    summary.wall_s = time.perf_counter() - start
    emit("end", summary=summary)
    return summary


def _full_reports(sweep: LoadedSweep, rows: list[dict[str, Any]], out: Path, jobs: list[JobSpec]) -> dict[str, str]:
    """Pipeline reports of the best designs (re-run here), job id -> relative link."""
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.report.batch_report import rank
    from biped_ocp.report.pipeline_report import write_pipeline_report

    s = sweep.sweep
    if s.job.kind != "pipeline" or s.report.full_reports == 0:
        return {}
    by_id = {j.id: j for j in jobs}
    links = {}
    for r in rank(rows, s.report.objective)[:s.report.full_reports]:
        spec = by_id.get(r["id"])
        if spec is None:
            continue
        folder = out / "designs" / r["id"][:16]
        result = run_pipeline(spec.loaded())
        write_pipeline_report(result, folder, animation=False, command="batch")
        links[r["id"]] = f"designs/{r['id'][:16]}/index.html"
    return links


def write_results(sweep: LoadedSweep, rows: list[dict[str, Any]], out: Path, summary: BatchSummary,
                  jobs: list[JobSpec]) -> dict[str, Path]:
    """CSV, Parquet (with pyarrow), the best designs' reports and the HTML report of the sweep's records."""
    with StagedReport(out, "batch", keep=DB_FILES) as staged:
        files = _write_results(sweep, rows, staged.folder, summary, jobs)
        staged.commit()
    return {k: out / p.relative_to(staged.folder) for k, p in files.items()}


def _write_results(sweep: LoadedSweep, rows: list[dict[str, Any]], out: Path, summary: BatchSummary,
                   jobs: list[JobSpec]) -> dict[str, Path]:
    from biped_ocp.report.batch_report import write_batch_report

    files: dict[str, Path] = {"csv": write_csv(rows, out / "results.csv")}
    parquet = write_parquet(rows, out / "results.parquet")
    if parquet is not None:
        files["parquet"] = parquet
    links = _full_reports(sweep, rows, out, jobs)
    s = sweep.sweep
    listed = {"results (CSV)": "results.csv", "database (SQLite)": DB_NAME}
    if parquet is not None:
        listed["results (Parquet)"] = "results.parquet"
    facts = {"sweep file": str(sweep.path), "job kind": s.job.kind, "engine": summary.engine,
             "jobs run now": summary.ran, "already recorded": summary.skipped,
             "job time [s]": round(summary.job_wall_s, 1)}
    files["html"] = write_batch_report(rows, out, title=f"{sweep.name}: batch sweep", description=s.description,
                                       objective=s.report.objective, best=s.report.best, links=links, files=listed,
                                       summary=facts)
    return files
