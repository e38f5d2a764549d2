"""The Python API: the same verbs as the CLI, returning typed result objects.

>>> from biped_ocp import api
>>> loaded = api.load("problems/biobiped1_hopping.yaml", ["pipeline.duration_s=0.64"])
>>> run = api.run(loaded)                                    # doctest: +SKIP
>>> run.outcome.verdicts.status, run.outcome.verdicts.design  # doctest: +SKIP
('ok', 'feasible')
>>> run.report                                               # doctest: +SKIP
PosixPath('reports/biobiped1_hopping__3f9c2a1b')

Verbs: :func:`load`, :func:`validate`, :func:`model`, :func:`pipeline` (simulate + verify + verdicts),
:func:`run` (the main job: pipeline, tolerance re-run, report), :func:`write_pipeline_report`,
:func:`size` (catalog screen + sizing report), :func:`pareto` (actuator mass against the task's energy),
:func:`json_schema` (of problem, robot and sweep
files), and the catalog queries :func:`catalog_load`, :func:`catalog_list`, :func:`catalog_show`,
:func:`catalog_check`, :func:`catalog_preselect`.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biped_ocp import progress
from biped_ocp.results import PipelineResult, Verdicts, Verification
from biped_ocp.spec.loader import LoadedProblem, load_problem

if TYPE_CHECKING:  # heavy modules are imported by the verbs that need them
    from biped_ocp.catalog import Catalog, Gearhead, Motor
    from biped_ocp.metrics import PipelineMetrics
    from biped_ocp.model.biped import BipedModel
    from biped_ocp.sizing import SizingOutcome


def load(path: str | Path, overrides: list[str] | tuple[str, ...] | None = ()) -> LoadedProblem:
    """Load and validate a problem file, including the build-time checks (catalog keys, driver, gait data).

    ``overrides``: ``key=value`` strings (None: none). Raises :class:`biped_ocp.errors.SpecError`
    listing every problem with file:line (or the override), field, value and what is allowed;
    a single string in place of the list is a :class:`~biped_ocp.errors.UserError` (its characters
    would otherwise be read as overrides one by one). Nothing is compiled.
    """
    from biped_ocp.errors import UserError
    from biped_ocp.model.build_checks import build_problems

    if isinstance(overrides, (str, bytes)):
        raise UserError(f"overrides {overrides!r}: a single string; allowed: a list of key=value strings, e.g. "
                        f"[{overrides!r}]")
    loaded = load_problem(path, list(overrides or ()))
    problems = build_problems(loaded.problem, loaded.base_dir)
    if problems:
        raise loaded.located(problems)
    return loaded


def validate(paths: list[str | Path]) -> dict[str, list[str]]:
    """Validate several problem files; returns the problems found per file (empty list: valid)."""
    from biped_ocp.errors import UserError

    out = {}
    for path in paths:
        try:
            load(path)
            out[str(path)] = []
        except UserError as exc:
            out[str(path)] = getattr(exc, "problems", [str(exc)])
    return out


def json_schema(kind: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a ``problem``, ``robot`` or ``sweep`` file.

    Structure, types, units and ranges; checks across fields are :func:`validate`'s. See
    :func:`biped_ocp.spec.json_schema.json_schema`.
    """
    from biped_ocp.spec.json_schema import json_schema as _json_schema

    return _json_schema(kind)


def json_schema_text(kind: str) -> str:
    """:func:`json_schema` as the text of a ``.schema.json`` file (what ``biped-ocp schema`` writes)."""
    from biped_ocp.spec.json_schema import schema_text

    return schema_text(kind)


def model(loaded: LoadedProblem) -> BipedModel:
    """Build the biped model (Pinocchio tree, CasADi dynamics, actuators, contact)."""
    from biped_ocp.model.biped import build_biped

    with progress.stage("building the model"):
        return build_biped(loaded.problem, loaded.base_dir)


@dataclass(frozen=True)
class PipelineOutcome:
    """The pipeline result with its verification and its two verdicts.

    Attributes
    ----------
    result : PipelineResult
    verification : Verification
        Residuals of eqs. (1)-(5) and of the rigid-body dynamics, and (``run``) the tolerance re-run.
    biped : BipedModel
    verdicts : Verdicts
        Simulation status (ok / failed / implausible) and design verdict (feasible / infeasible),
        every check named with its value and threshold.
    metrics : PipelineMetrics
        Key figures of the result.
    """

    result: PipelineResult
    verification: Verification
    biped: BipedModel
    verdicts: Verdicts
    metrics: PipelineMetrics


def simulate(loaded: LoadedProblem, biped: BipedModel | None = None) -> PipelineResult:
    """The three-step pipeline only (no verification, no verdicts)."""
    from biped_ocp.pipeline.run import run_pipeline

    biped = biped or model(loaded)
    with progress.stage(f"pipeline: {loaded.problem.pipeline.duration_s:g} s of {loaded.problem.motion.kind}"):
        return run_pipeline(loaded, biped)


def verify(loaded: LoadedProblem, biped: BipedModel, result: PipelineResult, convergence: bool = True,
           tolerance_rerun: Callable[[], dict] | None = None) -> PipelineOutcome:
    """Verification (residuals, optionally the tolerance re-run) and the two verdicts of a result.

The design verdict is that of every limit of the unit (:func:`biped_ocp.limits.judge_pipeline`).

    ``tolerance_rerun`` returns the re-run's figures (default: run it here); :func:`run` passes one
    that waits for the re-run made in a report worker process.
    """
    from biped_ocp.limits import judge_pipeline, problem_ratings
    from biped_ocp.limits.problem import problem_catalog
    from biped_ocp.limits.verdict import with_design
    from biped_ocp.metrics import pipeline_metrics
    from biped_ocp.pipeline.tolerance import convergence_check
    from biped_ocp.verify import verify_pipeline
    from biped_ocp.verify.plausibility import assess

    data: dict[str, Any] = {}
    if len(result.elastic.time) > 2:
        with progress.stage("verification: residuals of eqs. (1)-(5) and of the rigid-body dynamics"):
            data = verify_pipeline(biped, result)
    if convergence and result.success:
        with progress.stage("verification: tolerance re-run (tolerances / 100)"):
            data["tolerance_convergence"] = (tolerance_rerun or (lambda: convergence_check(loaded, biped, result)))()
    verification = Verification.from_dict(data)
    metrics = pipeline_metrics(result, verification)
    verdicts = with_design(assess(result, verification, metrics, loaded.problem.checks),
                           judge_pipeline(result, biped, problem_ratings(loaded, biped, problem_catalog(loaded))),
                           dict(zip(biped.actuated, biped.groups)))
    return PipelineOutcome(result=result, verification=verification, biped=biped, verdicts=verdicts, metrics=metrics)


def pipeline(loaded: LoadedProblem, biped: BipedModel | None = None, convergence: bool = True) -> PipelineOutcome:
    """Run the three-step pipeline, verify it with the CasADi model and give its verdicts."""
    biped = biped or model(loaded)
    return verify(loaded, biped, simulate(loaded, biped), convergence)


def overrides_hash(overrides: tuple[str, ...] | list[str]) -> str:
    """Short hash (8 hex digits) of the overrides, in the order given (a later one wins)."""
    return hashlib.sha256("\n".join(overrides).encode("utf-8")).hexdigest()[:8]


def report_dir(loaded: LoadedProblem, root: str | Path | None = None) -> Path:
    """Default report folder: ``<report.directory>/<file stem>``, with overrides ``<stem>__<hash>``.

    A run with overrides never writes over the report of the problem as written; its folder name
    carries :func:`overrides_hash` and its summary.json lists the overrides. Relative directories
    resolve against the current directory.
    """
    base = Path(root) if root is not None else Path(loaded.problem.report.directory)
    stem = loaded.path.stem
    if loaded.overrides:
        stem = f"{stem}__{overrides_hash(loaded.overrides)}"
    return base / stem


def check_output(folder: str | Path, kind: str) -> Path:
    """Refuse an output folder before any work: one holding another command's report or files no report wrote.

    ``kind`` is the report to be written (:data:`biped_ocp.report.staging.KINDS`); the writer checks
    again when it writes. Raises :class:`biped_ocp.report.staging.OutputRefused` (exit 2).
    """
    from biped_ocp.report.staging import check_target

    check_target(folder, kind)
    return Path(folder)


def _fixed_motion(loaded: LoadedProblem, biped: BipedModel | None, folder: Path, kind: str, write: bool
                  ) -> tuple[BipedModel, PipelineResult, Verdicts]:
    """What a verb that judges units by the fixed motion's demands (``size``, ``compare``, ``pareto``)
    starts from: its output folder checked (``kind``, where it writes), the model, the pipeline run and
    its verdicts (no tolerance re-run). Demands of a failed or implausible run are not demands: the
    caller stops where ``verdicts.status`` is not ``ok``."""
    if write:
        check_output(folder, kind)
    biped = biped or model(loaded)
    result = simulate(loaded, biped)
    return biped, result, verify(loaded, biped, result, convergence=False).verdicts


def _reproduction(outcome: PipelineOutcome) -> str:
    from biped_ocp.reproduction import reproduction_html

    return reproduction_html(outcome.result, outcome.biped, outcome.metrics, outcome.verdicts)


def write_pipeline_report(loaded: LoadedProblem, outcome: PipelineOutcome, out_dir: str | Path | None = None,
                          animation: bool | None = None) -> Path:
    """Write the pipeline report folder (only its own files are replaced); returns its path."""
    from biped_ocp.report.pipeline_report import ReportWriter

    out = check_output(out_dir if out_dir is not None else report_dir(loaded), "pipeline")
    anim = loaded.problem.report.animation if animation is None else animation
    with progress.stage(f"report: {out}"), ReportWriter(outcome.result, out, animation=anim) as writer:
        return writer.finish(outcome.verification, outcome.verdicts, outcome.metrics, _reproduction(outcome))


@dataclass(frozen=True)
class RunOutcome:
    """What ``biped-ocp run`` produced.

    Attributes
    ----------
    outcome : PipelineOutcome
    report : Path
        The report folder.
    """

    outcome: PipelineOutcome
    report: Path


def run(loaded: LoadedProblem, biped: BipedModel | None = None, out_dir: str | Path | None = None,
        animation: bool | None = None, convergence: bool = True) -> RunOutcome:
    """The main job: pipeline, verification with the tolerance re-run, verdicts, report.

    The tolerance re-run and the report's figures and time series run in worker processes while
    this process computes the residuals (on one CPU, one after the other).

    Parameters
    ----------
    loaded : LoadedProblem
    biped : BipedModel, optional
    out_dir : str or Path, optional
        Default :func:`report_dir`.
    animation : bool, optional
        Write the GIFs; default the problem's ``report.animation``.
    convergence : bool
        Make the tolerance re-run (and its plausibility checks).

    Returns
    -------
    RunOutcome
    """
    from biped_ocp.report.pipeline_report import ReportWriter

    out = check_output(out_dir if out_dir is not None else report_dir(loaded), "pipeline")
    biped = biped or model(loaded)
    result = simulate(loaded, biped)
    anim = loaded.problem.report.animation if animation is None else animation
    background = {}
    if convergence and result.success:
        from biped_ocp.pipeline.tolerance import convergence_check

        background["tolerance"] = functools.partial(convergence_check, loaded, biped, result)
    with ReportWriter(result, out, animation=anim, background=background) as writer:
        outcome = verify(loaded, biped, result, convergence,
                         tolerance_rerun=(lambda: writer.background_result("tolerance")) if background else None)
        with progress.stage(f"report: {out}"):
            path = writer.finish(outcome.verification, outcome.verdicts, outcome.metrics, _reproduction(outcome))
    return RunOutcome(outcome=outcome, report=path)


# ------------------------------------------------------------------------------------------ sizing


@dataclass(frozen=True)
class SizeOutcome:
    """What ``biped-ocp size`` produced.

    Attributes
    ----------
    result : PipelineResult
        Step 1-3 of the problem as written (the demands come from step 1 or step 3).
    sizing : SizingOutcome or None
        Screen, ranked units, confirmations, the problem's own unit; None when the demand
        simulation is not a result (``verdicts.status`` not ok: nothing was screened).
    report : Path or None
        The sizing report's page (None when not written).
    verdicts : Verdicts or None
        Plausibility of the demand simulation (its checks without the tolerance re-run).
    optimized : UnitLoop or None
        The OCP in the loop (``sizing.ocp``): the candidates with the motion re-optimized for each
        (:mod:`biped_ocp.ocp.unit_loop`); None when not asked.
    """

    result: PipelineResult
    sizing: SizingOutcome | None
    report: Path | None
    verdicts: Verdicts | None = None
    optimized: Any = None


def sizing_report_dir(loaded: LoadedProblem, root: str | Path | None = None) -> Path:
    """Default folder of the sizing report: ``<report folder>/sizing``."""
    return report_dir(loaded, root) / "sizing"


def size(loaded: LoadedProblem, biped: BipedModel | None = None, out_dir: str | Path | None = None,
         write: bool = True, show_progress: bool = False, all_candidates: bool = False) -> SizeOutcome:
    """Screen every catalog motor x compatible gearhead x n_p against the motion's demands.

    Parameters
    ----------
    loaded : LoadedProblem
    biped : BipedModel, optional
    out_dir : str or Path, optional
        Sizing report folder (default :func:`sizing_report_dir`).
    write : bool
        Write the sizing report.
    show_progress : bool
        Progress bar of the screen.
    all_candidates : bool
        Also write the full candidate table (``candidates_all.parquet`` with pyarrow, else
        ``candidates_all.csv.gz``); default the feasible candidates only.

    Returns
    -------
    SizeOutcome
    """
    from biped_ocp.sizing.job import run_sizing

    folder = Path(out_dir) if out_dir is not None else sizing_report_dir(loaded)
    biped, result, verdicts = _fixed_motion(loaded, biped, folder, "sizing", write)
    if verdicts.status != "ok":
        return SizeOutcome(result=result, sizing=None, report=None, verdicts=verdicts)
    p = loaded.problem
    started: list = []

    def start_report(screen: Any, units: Any, shortlist: Any) -> None:
        # while the workers confirm: the report's figures and tables need no confirmation
        with progress.stage("sizing report: tables and figures begun"):
            from biped_ocp.report.sizing_report import start_sizing

            started.append(start_sizing(screen, units, shortlist, folder, p.sizing.shortlist, p.sizing.objective,
                                        all_candidates))

    try:
        with progress.stage("sizing: catalog screen and step-3 confirmations"):
            outcome = run_sizing(loaded, biped, result, progress=show_progress,
                                 meanwhile=start_report if write else None)
        optimized = _units_optimized(loaded, biped, result, outcome) if p.sizing.ocp.enabled else None
        report = None
        if write:
            from biped_ocp.report.sizing_report import write_sizing

            with progress.stage(f"sizing report: {folder}"):
                report = write_sizing(outcome, folder, title=f"{p.name}: actuator sizing",
                                      shortlist_size=p.sizing.shortlist, objective=p.sizing.objective,
                                      all_candidates=all_candidates, started=started[0] if started else None,
                                      ocp_loop=optimized).html
    finally:  # an error or Ctrl-C before the report was finished: its workers stop, its partial folder goes
        for writer in started:
            writer.close()
    return SizeOutcome(result=result, sizing=outcome, report=report, verdicts=verdicts, optimized=optimized)


def _units_optimized(loaded: LoadedProblem, biped: BipedModel, result: PipelineResult, outcome: Any) -> Any:
    """The OCP in the loop of sizing on the screen's units (the confirmed ones' step-3 verdicts reused)."""
    from biped_ocp.ocp.unit_loop import optimize_units

    fixed = {(c.motor, c.gearhead): c.step3 for c in outcome.confirmations if c.step3 is not None}
    with progress.stage("sizing: the OCP in the loop (the motion re-optimized for each unit)"):
        return optimize_units(loaded, biped, result, outcome.units, outcome.catalog, fixed)


# ------------------------------------------------------------------------------------------ pareto


@dataclass(frozen=True)
class ParetoOutcome:
    """What ``biped-ocp pareto`` produced.

    Attributes
    ----------
    result : PipelineResult
        The fixed motion (steps 1-3 of the problem as written): the screen's demands and the cold start's guess.
    front : ParetoFront or None
        The points and their front (:mod:`biped_ocp.ocp.pareto`); None when the demand simulation is not a
        result (``verdicts.status`` not ok: nothing was screened or solved).
    report : Path or None
        The report's index.html (None when not written).
    verdicts : Verdicts
        Plausibility of the demand simulation (its checks without the tolerance re-run).
    """

    result: PipelineResult
    front: Any
    report: Path | None
    verdicts: Verdicts


def pareto(loaded: LoadedProblem, biped: BipedModel | None = None, out_dir: str | Path | None = None,
           write: bool = True) -> ParetoOutcome:
    """The Pareto front of actuator mass against the task's energy (``biped-ocp pareto``).

    The screen's unit types (``pareto``: how many, within which screen margin) each get the problem's
    ``ocp`` task solved with that unit on every joint, its ratings imposed (with actuator mounts, its
    mass in the dynamics), re-simulated and judged by the one design verdict; the front is the set of
    feasible points no other beats on both mass and energy. The report goes to ``out_dir`` (default
    ``<report folder>/pareto``).
    """
    from biped_ocp.errors import UserError
    from biped_ocp.ocp.pareto import run_pareto
    from biped_ocp.sizing.job import screen_unit_types

    if loaded.problem.ocp is None:
        raise UserError(f"{loaded.path}: the problem has no 'ocp' section, and the Pareto front re-optimizes its task "
                        "for each unit; add one (see problems/pareto_hopping.yaml)")
    folder = Path(out_dir) if out_dir is not None else report_dir(loaded) / "pareto"
    biped, result, verdicts = _fixed_motion(loaded, biped, folder, "pareto", write)
    if verdicts.status != "ok":
        return ParetoOutcome(result=result, front=None, report=None, verdicts=verdicts)
    with progress.stage("pareto: catalog screen of the fixed motion (the shortlist)"):
        screened, units, catalog, _ = screen_unit_types(loaded, biped, result)
    with progress.stage("pareto: the task re-optimized for each unit"):
        front = run_pareto(loaded, result, units, catalog, biped.na)
    report = None
    if write:
        from biped_ocp.report.pareto_report import write_pareto_report

        summary = {"problem": loaded.problem.name, "file": str(loaded.path), "overrides": list(loaded.overrides),
                   "screened": len(screened), "unit_types": len(units)}
        with progress.stage(f"Pareto report: {folder}"):
            report = write_pareto_report(front, folder, f"{loaded.problem.name}: actuator mass against energy",
                                         summary)
    return ParetoOutcome(result=result, front=front, report=report, verdicts=verdicts)


# ------------------------------------------------------------------------------------------ catalog


def catalog_load(path: str | Path | None = None) -> Catalog:
    """The shipped catalog, or a catalog YAML / MGDB-format CSV / catalog directory."""
    from biped_ocp.catalog import load_catalog_path

    return load_catalog_path(Path(path) if path is not None else None)


def catalog_list(catalog: Catalog | None = None, family: str | None = None, voltage_v: float | None = None,
                 max_mass_kg: float | None = None, min_power_w: float | None = None,
                 gearheads: bool = False) -> list[Motor] | list[Gearhead]:
    """Motors matching the filters (or gearheads of a family when ``gearheads``).

    Parameters
    ----------
    catalog : Catalog, optional
        Default: the shipped catalog.
    family : str, optional
        Family, e.g. ``RE``, ``DCX``.
    voltage_v : float, optional
        Nominal voltage [V].
    max_mass_kg : float, optional
        Largest motor mass [kg].
    min_power_w : float, optional
        Smallest continuous power tau_N omega_N [W].
    gearheads : bool
        List gearheads instead of motors (only ``family`` applies).
    """
    cat = catalog or catalog_load()
    if gearheads:
        return [g for g in cat.gearheads if family is None or (g.family or "").casefold() == family.strip().casefold()]
    return cat.filter_motors(family=family, voltage=voltage_v, max_mass=max_mass_kg, min_power=min_power_w)


def catalog_show(key: str, catalog: Catalog | None = None) -> dict[str, Any]:
    """Every field of one motor or gearhead (SI units) with its provenance; motors add compatible gearheads."""
    from biped_ocp.catalog import Motor, gearhead_as_dict, motor_as_dict
    from biped_ocp.errors import CatalogError

    cat = catalog or catalog_load()
    try:
        record: Any = cat.motor(key)
    except CatalogError as motor_error:
        try:
            record = cat.gearhead(key)
        except CatalogError:
            raise motor_error from None
    data = motor_as_dict(record) if isinstance(record, Motor) else gearhead_as_dict(record)
    if isinstance(record, Motor):
        compatible = cat.compatible_gearheads(record)
        data["compatible_gearheads"] = len(compatible)
        data["compatible_families"] = sorted({g.family or "(unknown family)" for g in compatible})
    return data


def catalog_check(catalog: Catalog | None = None) -> list[Any]:
    """Datasheet consistency findings of every motor and gearhead."""
    from biped_ocp.catalog import check_catalog

    return check_catalog(catalog or catalog_load())


def catalog_preselect(motor: str | None = None, gearhead: str | None = None,
                      speeds_rad_per_s: dict[str, float] | None = None, derating: float | None = None,
                      nominal_ratio: bool = False, catalog: Catalog | None = None) -> Any:
    """The paper's Sec. IV-B pre-selection: derated motor speed and n_p for target joint speeds.

    Parameters
    ----------
    motor, gearhead : str, optional
        Keys or order numbers (default: the catalog's reference drive, RE 30 310007 + GP 32 C 166940).
    speeds_rad_per_s : dict of str -> float, optional
        Target joint speeds [rad/s] (default: the paper's 16 / 33 / 33 rpm).
    derating : float, optional
        Preventive derating of the no-load speed (default the paper's 20 %).
    nominal_ratio : bool
        Use maxon's rounded ratio instead of the exact one.
    """
    from biped_ocp.errors import UserError
    from biped_ocp.sizing.preselect import PAPER_DERATING, PAPER_SPEED_TARGETS_RPM, RPM, preselect

    cat = catalog or catalog_load()
    ref = cat.reference_drive
    if (motor is None or gearhead is None) and ref is None:
        raise UserError("this catalog names no reference drive; give the motor and the gearhead.")
    m = cat.motor(motor) if motor is not None else ref[0]
    g = cat.gearhead(gearhead) if gearhead is not None else ref[1]
    cat.require_fit(m, g)
    speeds = speeds_rad_per_s or {name: rpm * RPM for name, rpm in PAPER_SPEED_TARGETS_RPM.items()}
    return preselect(m, g, speeds, derating=PAPER_DERATING if derating is None else derating,
                     ratio="nominal" if nominal_ratio else "absolute")


# ------------------------------------------------------------------------------------------ batch


def batch(sweep: str | Path, workers: int | None = None, scheduler: str | None = None, resume: bool = False,
          retry_failed: bool = False, timeout_s: float | None = None, out_dir: str | Path | None = None,
          on_event: Any = None, wait_s: float = 0.0) -> Any:
    """Run a sweep file (:mod:`biped_ocp.batch`): jobs in parallel, each recorded in SQLite as it finishes.

    Parameters
    ----------
    sweep : str or Path
        Sweep YAML file.
    workers : int, optional
        Local worker processes (default: every core).
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``).
    resume, retry_failed : bool
        Run only the jobs without a record (and also the failed ones).
    timeout_s : float, optional
        Per-job wall-time limit [s].
    out_dir : str or Path, optional
        Output folder (default ``reports/<sweep name>``).
    on_event : callable, optional
        Progress callback ``on_event(kind, **info)`` (see :func:`biped_ocp.batch.run_sweep`).
    wait_s : float
        Wait up to this long for another driver of the same store to finish [s] (0: refuse at once).

    Returns
    -------
    BatchSummary
    """
    from biped_ocp.batch import BatchOptions, run_sweep
    from biped_ocp.spec.sweep import load_sweep

    options = BatchOptions(workers=workers, scheduler=scheduler, resume=resume or retry_failed,
                           retry_failed=retry_failed, timeout_s=timeout_s,
                           out_dir=Path(out_dir) if out_dir is not None else None, wait_s=wait_s)
    return run_sweep(load_sweep(sweep), options, on_event=on_event)


def optimize(loaded: LoadedProblem, biped: BipedModel | None = None, resimulate: bool = True,
             out_dir: str | Path | None = None, write_report: bool = True, check_mesh: bool = False):
    """Solve the problem's periodic OCP (``ocp`` section) and write ``reports/<problem>/ocp/``.

    Returns an :class:`biped_ocp.ocp.outcome.OcpOutcome`; a failed solve is an outcome with ``success``
    False (IPOPT status, violated groups), not an exception; its ``verdict`` is ``ok`` only when the
    re-simulations reproduce the optimum (``unchecked`` with ``resimulate`` False). The report folder
    is ``out_dir`` or ``report_dir(loaded) / "ocp"`` (the pipeline report's files are not touched).
    ``check_mesh``: a solved optimum is also re-solved on twice the intervals from itself
    (:func:`biped_ocp.ocp.run.refine_mesh`), ``outcome.mesh_check``: how far its objective and peak
    voltages and currents are from mesh-converged: beyond ``ocp.mesh.check`` the verdict is ``implausible``.
    """
    from biped_ocp.ocp.run import solve_ocp
    from biped_ocp.report.ocp_report import write_ocp_report

    folder = Path(out_dir) if out_dir is not None else report_dir(loaded) / "ocp"
    if write_report:
        check_output(folder, "ocp")
    biped = biped or model(loaded)
    outcome = solve_ocp(loaded, biped, resim=resimulate, check_mesh=check_mesh)
    if write_report:
        with progress.stage(f"OCP report: {folder}"):
            write_ocp_report(outcome, folder)
    return outcome


@dataclass(frozen=True)
class CompareOutcome:
    """Result of :func:`compare`: the pipeline run whose step 1 gave the demands, each unit's
    :class:`~biped_ocp.sizing.outcome.UnitComparison`, and the report's index.html (None if not written)."""

    result: PipelineResult
    units: list[Any]
    report: Path | None
    verdicts: Verdicts | None = None


def compare(loaded: LoadedProblem, units: list[str], biped: BipedModel | None = None,
            out_dir: str | Path | None = None, write: bool = True) -> CompareOutcome:
    """Catalog units side by side on the problem's motion (``biped-ocp compare``).

    ``units``: ``MOTOR+GEARHEAD`` (keys or order numbers), optionally ``@hip=8,knee=4,ankle=4``;
    each is screened at its n_p (default: the screen's best), simulated by step 3 with that unit on
    every joint and checked on every limit. The report goes to ``out_dir`` (default
    ``<report folder>/compare``). As :func:`size`, nothing is compared (no units, no report) when
    the demand simulation is failed or implausible: ``verdicts`` says why.
    """
    from biped_ocp.sizing.compare import check_units, compare_units, problem_catalog
    from biped_ocp.sizing.options import SizingError

    if isinstance(units, str) or not units:
        raise SizingError(f"compare needs a list of one or more units MOTOR+GEARHEAD, got {units!r}")
    catalog = problem_catalog(loaded)
    specs = check_units(loaded, units, catalog)  # a mistyped or unknown unit is refused before any simulation
    twice = [u for k, u in enumerate(units) if specs[k] in specs[:k]]
    if twice:
        raise SizingError(f"unit {twice[0]!r} is given twice; allowed: each unit (motor, gearhead and n_p) once")
    folder = Path(out_dir) if out_dir is not None else report_dir(loaded) / "compare"
    biped, result, verdicts = _fixed_motion(loaded, biped, folder, "compare", write)
    if verdicts.status != "ok":
        return CompareOutcome(result=result, units=[], report=None, verdicts=verdicts)
    with progress.stage(f"comparing {len(units)} units: screen and step 3 each"):
        compared = compare_units(loaded, biped, result, specs, catalog)
    report = None
    if write:
        from biped_ocp.report.compare_report import write_compare_report

        with progress.stage(f"comparison report: {folder}"):
            report = write_compare_report(compared, folder, title=f"{loaded.problem.name}: unit comparison")
    return CompareOutcome(result=result, units=compared, report=report, verdicts=verdicts)


# ------------------------------------------------------------------------------------------ sensitivity


def sensitivity(loaded: LoadedProblem, cutoffs_hz: tuple[float, ...] | list[float] = (5.0, 10.0, 20.0, 40.0),
                turnarounds_ms: tuple[float, ...] | list[float] = (5.0, 10.0, 20.0, 50.0, 100.0),
                biped: BipedModel | None = None, out_dir: str | Path | None = None, write: bool = True,
                convergence: bool = True) -> Any:
    """Sensitivity of the Sec. V verdicts to the derivative filter and the hopping turnaround.

    Runs the pipeline with the problem as written, then once per cut-off and (hopping only) per
    turnaround, one axis at a time with the other at the problem's value; a value equal to the
    problem's is not run again. Each run is verified and judged like ``run`` (with the tolerance
    re-run unless ``convergence`` is false) and set against the paper by
    :func:`biped_ocp.reproduction.reproduction_rows`. The report goes to ``out_dir`` (default
    ``<report folder>/sensitivity``).

    Cost: a cut-off only changes step 2 (step 3 takes theta_c as sampled parameters), so it reuses
    the compiled simulators; each new turnaround changes the reference inside step 1's right-hand
    side and compiles a new step-1 simulator (about 25 s on a 2-core machine, then kept in the
    compiled-code cache). Each run's wall time is in the report.

    Parameters
    ----------
    loaded : LoadedProblem
    cutoffs_hz : sequence of float
        Derivative-filter cut-offs [Hz].
    turnarounds_ms : sequence of float
        Turnarounds of the hopping profile [ms] (ignored for running).
    biped : BipedModel, optional
        Shared by every run (neither axis changes the model).
    out_dir : str or Path, optional
    write : bool
        Write the report.
    convergence : bool
        Make each run's tolerance re-run, as ``run`` does (about 1 s per 1.5 s hopping run).

    Returns
    -------
    SensitivityOutcome
    """
    import time

    from biped_ocp.report.sensitivity_report import SensitivityOutcome, SensitivityStudy
    from biped_ocp.spec.problem import HoppingReference

    p = loaded.problem
    folder = Path(out_dir) if out_dir is not None else report_dir(loaded) / "sensitivity"
    if write:
        check_output(folder, "sensitivity")
    hopping = isinstance(p.reference, HoppingReference)
    base, plan = _sensitivity_plan(loaded, cutoffs_hz, turnarounds_ms, hopping)
    variants = _sensitivity_variants(loaded, plan)  # every variant is validated before the first run
    t0 = time.perf_counter()
    biped = biped or model(loaded)
    build_s = time.perf_counter() - t0
    runs, supply = _sensitivity_runs(variants, biped, convergence, build_s)
    notes = (f"{p.pipeline.duration_s:g} s of {p.motion.kind} per run; "
             + ("with" if convergence else "without") + " the tolerance re-run",
             "a new cut-off reuses the compiled simulators (only step 2 changes); each new turnaround compiles a "
             "new step-1 simulator (its reference is part of the right-hand side); the first run includes the "
             "model build")
    if not hopping:
        notes += ("no turnaround axis: the reference is not a hopping profile",)
    study = SensitivityStudy(problem=p.name, motion=p.motion.kind, supply_voltage_v=float(supply), base=base,
                             overrides=tuple(loaded.overrides), runs=tuple(runs), notes=notes)
    report = None
    if write:
        from biped_ocp.report.sensitivity_report import write_sensitivity_report

        with progress.stage(f"sensitivity report: {folder}"):
            report = write_sensitivity_report(study, folder)
    return SensitivityOutcome(study=study, report=report)


def _sensitivity_plan(loaded: LoadedProblem, cutoffs_hz: tuple[float, ...] | list[float],
                      turnarounds_ms: tuple[float, ...] | list[float],
                      hopping: bool) -> tuple[dict[str, float], list[tuple[str, float]]]:
    """The problem's value per axis, and the runs: the problem as written, then each other value of each axis.

    Parameters
    ----------
    loaded : LoadedProblem
    cutoffs_hz : sequence of float
        Derivative-filter cut-offs [Hz].
    turnarounds_ms : sequence of float
        Turnarounds of the hopping profile [ms] (used only if ``hopping``).
    hopping : bool
        The reference is a hopping profile.

    Returns
    -------
    base : dict
        The problem's cut-off [Hz] and (hopping) turnaround [ms].
    plan : list of (axis, value)
        ``("problem", cut-off)`` first; a value equal to the problem's is left out.
    """
    from biped_ocp.report.sensitivity_report import AXES

    p = loaded.problem
    base = {"cutoff": float(p.pipeline.derivative_filter.cutoff_hz)}
    if hopping:
        base["turnaround"] = float(p.reference.turnaround_s) * AXES["turnaround"][2]
    plan: list[tuple[str, float]] = [("problem", base["cutoff"])]
    plan += [("cutoff", float(v)) for v in dict.fromkeys(cutoffs_hz) if float(v) != base["cutoff"]]
    if hopping:
        plan += [("turnaround", float(v)) for v in dict.fromkeys(turnarounds_ms) if float(v) != base["turnaround"]]
    return base, plan


def _sensitivity_variants(loaded: LoadedProblem,
                          plan: list[tuple[str, float]]) -> list[tuple[str, float, tuple[str, ...], LoadedProblem]]:
    """Each planned run as (axis, value, its override, the problem loaded with it); a bad value fails here."""
    from biped_ocp.report.sensitivity_report import AXES

    variants = []
    for axis, value in plan:
        extra: tuple[str, ...] = ()
        if axis in AXES:
            key, _, factor = AXES[axis]
            extra = (f"{key}={value / factor:g}",)
        variants.append((axis, value, extra, load(loaded.path, [*loaded.overrides, *extra]) if extra else loaded))
    return variants


def _sensitivity_runs(variants: list[tuple[str, float, tuple[str, ...], LoadedProblem]], biped: BipedModel,
                      convergence: bool, build_s: float) -> tuple[list, float]:
    """Run the pipeline on each variant; the runs' summaries and the supply voltage [V] of the last one.

    Parameters
    ----------
    variants : list
        From :func:`_sensitivity_variants`.
    biped : BipedModel
        Shared by every run.
    convergence : bool
        Make each run's tolerance re-run.
    build_s : float
        Time the model build took [s], added to the first run's wall time.

    Returns
    -------
    runs : list of SensitivityRun
    supply_voltage_v : float
    """
    import time

    from biped_ocp.report.sensitivity_report import AXES, AXIS_TITLES, summarize_run

    runs = []
    for k, (axis, value, extra, variant) in enumerate(variants, 1):
        what = "problem as written" if axis == "problem" else f"{AXIS_TITLES[axis]} {value:g} {AXES[axis][1]}"
        with progress.stage(f"sensitivity run {k} of {len(variants)}: {what}"):
            t = time.perf_counter()
            outcome = pipeline(variant, biped, convergence=convergence)
            runs.append(summarize_run(axis, value, extra, outcome.result, outcome.metrics, outcome.verdicts,
                                      time.perf_counter() - t + (build_s if k == 1 else 0.0)))
    return runs, outcome.result.metadata.supply_voltage_v


# ------------------------------------------------------------------------------------------ retargeting


@dataclass(frozen=True)
class RetargetOutcome:
    """What ``biped-ocp retarget`` produced (see :func:`retarget`).

    Attributes
    ----------
    status : {"ok", "no motion found", "implausible"}
        ``ok``: the OCP solved, its re-simulations reproduce it and the pipeline on the retargeted
        reference is ok; ``no motion found``: no running motion within the task and the units' limits
        (``reason`` names the binding constraint groups); ``implausible``: a re-simulation or the pipeline
        is not a result.
    reason : str
        One paragraph (the figures for ``ok``).
    source : Path
        The human gait file.
    task : biped_ocp.ocp.retarget.RetargetTask
    ocp : biped_ocp.ocp.outcome.OcpOutcome
    cycle : biped_ocp.ocp.retarget_gait.RetargetedCycle or None
    gait : Path or None
        The retargeted gait file (None when no motion was found).
    pipeline : PipelineOutcome or None
        The pipeline's run on the retargeted reference.
    reproduction : list
        Its reproduction table's rows (:mod:`biped_ocp.reproduction`).
    reproduction_html : str
    report : Path or None
    wall_time_s : float
        The retargeting's wall time (model, OCP, re-simulations; not the pipeline) [s].
    pipeline_s : float
    """

    status: str
    reason: str
    source: Path
    task: Any
    ocp: Any
    cycle: Any = None
    gait: Path | None = None
    pipeline: PipelineOutcome | None = None
    reproduction: tuple = ()
    reproduction_html: str = ""
    report: Path | None = None
    wall_time_s: float = 0.0
    pipeline_s: float = 0.0

    def pipeline_summary(self) -> dict:
        """The pipeline's figures on the retargeted reference (step 3, the elastic robot)."""
        from biped_ocp.reproduction import row_label, row_verdict

        p = self.pipeline
        m = p.metrics
        peak = max((f.elastic.peak_grf_z_bw or 0.0) for f in m.feet.values())
        humps = [h for f in m.feet.values() for h in f.elastic.humps_per_stance]
        volts = max(j.peak_abs_voltage_cmd_v for j in m.joints.values())
        line = (f"status {p.verdicts.status}, design {p.verdicts.design}; step 3: peak GRF {peak:.2f} BW, humps per "
                f"stance {humps}, highest peak |U_cmd| {volts:.2f} V of {m.supply_voltage_v:g} V")
        return {"status": p.verdicts.status, "design": p.verdicts.design, "peak_grf_bw": peak,
                "humps_per_stance": humps, "peak_voltage_cmd_v": volts, "line": line,
                "reproduction": [{"statement": r.statement, "measured": r.measured, "verdict": row_verdict(r),
                                  "label": row_label(r)} for r in self.reproduction]}


def _binding_groups(ocp_outcome: Any) -> str:
    """The constraint groups a failed retargeting could not keep: the elastic diagnosis's, else the violated."""
    what = {g.name: g.description for g in ocp_outcome.solve.groups}
    if ocp_outcome.elastic is not None and ocp_outcome.elastic.nonzero():
        named = sorted(ocp_outcome.elastic.nonzero().items(), key=lambda kv: -kv[1])
        return "; ".join(f"{k} ({what.get(k, '')}, slack {v:.3g})" for k, v in named)
    bad = ocp_outcome.solve.violated(1e-6)
    return "; ".join(f"{g.name} ({g.description}, by {g.max_violation:.3g} at {g.where})" for g in bad) or \
        f"none named (IPOPT: {ocp_outcome.solve.status})"


def _pipeline_on(loaded: LoadedProblem, gait: Path, task: Any, out: Path) -> tuple[PipelineOutcome, Path]:
    """The paper's pipeline on the retargeted gait file, at its cycle time and speed (``biped-ocp run``)."""
    own = {"reference.file": str(gait.resolve()), "reference.cycle_s": repr(task.cycle_s),
           "reference.clip_to_range": "false", "motion.initial_speed_m_per_s": repr(task.speed_m_per_s)}
    kept = [o for o in loaded.overrides if o.partition("=")[0].strip() not in own]
    over = [*kept, *(f"{k}={v}" for k, v in own.items())]
    replay = load(loaded.path, over)
    done = run(replay, out_dir=out, animation=False)
    return done.outcome, done.report


def retarget(loaded: LoadedProblem, out_dir: str | Path | None = None, with_pipeline: bool = True) -> RetargetOutcome:
    """Retarget the problem's human gait file onto its robot (``ocp.retarget``) and run the pipeline on it.

    Solves the retargeting OCP (:mod:`biped_ocp.ocp.retarget`), writes the retargeted gait file of the
    shipped form with its provenance (``<gait stem>_retargeted.csv`` and ``.meta.json``), the OCP report
    (``ocp/``), the pipeline's run on the retargeted reference (``pipeline/``) and the page
    (``index.html``, ``summary.json``) into ``out_dir`` (default ``report_dir(loaded) / "retarget"``).
    No running motion within the task and limits is an outcome ``no motion found`` naming the binding
    constraint groups, not an exception.
    """
    import time
    from dataclasses import replace

    from biped_ocp.ocp.retarget import resolve_retarget
    from biped_ocp.ocp.run import solve_ocp
    from biped_ocp.paths import DATA_DIR
    from biped_ocp.pipeline.run import build_reference
    from biped_ocp.report.ocp_report import write_ocp_report
    from biped_ocp.report.retarget_report import write_retarget_page
    from biped_ocp.report.staging import StagedReport

    folder = Path(out_dir) if out_dir is not None else report_dir(loaded) / "retarget"
    ref_file = loaded.problem.reference.file
    source = loaded.resolve(ref_file) if ref_file else DATA_DIR / "gait" / "running_mean_cycle.csv"
    stem = f"{source.stem}_retargeted"
    subfolders = ("ocp", "pipeline")
    with StagedReport(folder, "retarget", keep=subfolders) as staged:  # checks the folder before any work
        t0 = time.perf_counter()
        biped = model(loaded)
        reference = build_reference(loaded, biped)
        resolved, task = resolve_retarget(loaded, biped, reference)
        outcome = solve_ocp(resolved, biped, resim=True, with_pipeline=False)
        wall = time.perf_counter() - t0
        write_ocp_report(outcome, folder / "ocp")
        gait = cycle = None
        if outcome.success:
            cycle, gait = _write_retargeted(loaded, biped, reference, outcome, task, source, staged.folder, stem)
        staged.commit()  # the gait file in place before the pipeline reads it
    if not outcome.success:
        imposed = outcome.limits.imposed_limits()
        within = ("within the ratings" if imposed - {"supply_voltage"} else
                  "within the supply voltage (no other rating imposed)" if imposed else
                  "within the problem's constraints (no rating imposed)")
        rt = RetargetOutcome("no motion found", f"no running motion {within} was found (" + task.line()
                             + "); binding: " + _binding_groups(outcome), source, task, outcome, wall_time_s=wall)
    else:
        rt = _retargeted(loaded, outcome, task, source, folder, folder / gait.name, cycle, wall, with_pipeline)
    own = (*subfolders, f"{stem}.csv", f"{stem}.meta.json")
    with StagedReport(folder, "retarget", keep=own) as staged:
        write_retarget_page(rt, staged.folder)
        return replace(rt, report=staged.commit())


def _write_retargeted(loaded, biped, reference, outcome, task, source, folder, stem):
    """The retargeted cycle and its gait file (with provenance) written into ``folder``."""
    from biped_ocp.ocp.retarget_gait import provenance, retargeted_cycle, write_gait

    cycle = retargeted_cycle(task, reference, biped, outcome)
    meta = provenance(source, task, cycle, outcome.metrics, loaded.problem.name, loaded.problem.robot.name)
    return cycle, write_gait(folder, stem, cycle, meta)


def _retargeted(loaded, outcome, task, source, folder, gait, cycle, wall, with_pipeline) -> RetargetOutcome:
    """The outcome of a solved retargeting: the pipeline run on its gait file, the status."""
    import time

    from biped_ocp.reproduction import reproduction_html, reproduction_rows

    pipe, rows, rows_html, pipe_s = None, (), "", 0.0
    if with_pipeline:
        t0 = time.perf_counter()
        pipe, _ = _pipeline_on(loaded, gait, task, folder / "pipeline")
        pipe_s = time.perf_counter() - t0
        rows = tuple(reproduction_rows(pipe.result, pipe.metrics, pipe.verdicts))
        rows_html = reproduction_html(pipe.result, pipe.biped, pipe.metrics, pipe.verdicts)
    m = outcome.metrics
    changes = ", ".join(f"{g} {c['rms']:.1f}" for g, c in cycle.changes_deg.items())
    reason = (f"{m.gait.average_speed_m_per_s:.3f} m/s, cycle {m.cycle_time_s:.4f} s, flight "
              f"{m.gait.flight_time_per_step_s * 1e3:.0f} ms per step, peak GRF {m.peak_grf_bw:.2f} BW; RMS distance to "
              f"the human [deg]: {changes}")
    bad = [] if outcome.verdict == "ok" else [f"the OCP's re-simulation: {outcome.verdict}"]
    if pipe is not None and pipe.verdicts.status != "ok":
        bad.append(f"the pipeline on it: {pipe.verdicts.status} ({pipe.verdicts.status_reason})")
    status = "ok" if not bad else "implausible"
    reason = reason if not bad else reason + "; not a result: " + "; ".join(bad)
    return RetargetOutcome(status, reason, source, task, outcome, cycle, gait, pipe, rows, rows_html,
                           wall_time_s=wall, pipeline_s=pipe_s)
