"""Solve a problem's OCP: initial guess, continuation, final solve, elastic diagnosis, re-simulation.

:func:`solve_ocp` is the one entry point (``api.optimize`` and ``biped-ocp optimize`` call it): it
runs the problem's :class:`~biped_ocp.ocp.continuation.Continuation` from every start, keeps the
best, and re-simulates it. A solve that fails is an :class:`~biped_ocp.ocp.outcome.OcpOutcome` with
``success`` False, IPOPT's status and the most violated named groups; nothing is raised for it.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable

import numpy as np

from biped_ocp import progress
from biped_ocp.environment import signature
from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.ocp.continuation import (
    TRANSCRIBED,
    UNSOLVED_STATUSES,
    Continuation,
    StartRun,
    all_stages,
    best_run,
    start_records,
)
from biped_ocp.ocp.guess import solution_guess
from biped_ocp.ocp.judge import judge_optimum
from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.ocp.outcome import (
    ElasticDiagnosis,
    MeshRefinement,
    OcpMetadata,
    OcpOutcome,
    OcpTiming,
    StageReport,
    StartRecord,
)
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.ratings import problem_unit_ratings
from biped_ocp.ocp.resim import ClosedLoop, Resimulation, closed_loop, resimulate
from biped_ocp.ocp.running import RunningOcp, ocp_class
from biped_ocp.ocp.solution import extract
from biped_ocp.ocp.store import OptimumStore
from biped_ocp.pipeline.run import build_reference, run_pipeline
from biped_ocp.results import PipelineResult, Trajectory
from biped_ocp.spec.loader import LoadedProblem


def elastic_diagnosis(ocp: PeriodicOcp, warm: SolveResult) -> ElasticDiagnosis:
    """Re-solve with one penalized slack per inequality group; the groups whose slack stays > 0."""
    from biped_ocp.ocp.elastic import solve_elastic

    return solve_elastic(ocp, warm)


def solve_ocp(loaded: LoadedProblem, biped: BipedModel | None = None,
              pipeline_result: PipelineResult | None = None, resim: bool = True,
              check: Callable[[str], None] | None = None,
              warm: tuple[dict, str] | None = None, cold_fallback: bool = True,
              with_pipeline: bool = True, check_mesh: bool = False) -> OcpOutcome:
    """Solve the problem's ``ocp`` section.

    Parameters
    ----------
    loaded : LoadedProblem
        Must have an ``ocp`` section.
    biped : BipedModel, optional
    pipeline_result : PipelineResult, optional
        Reuse a pipeline run for the initial guess.
    resim : bool
        Re-simulate the optimum open loop (and closed loop where the problem asks).
    check : callable, optional
        Called with a stage name before each continuation stage and before the re-simulations
        (a batch job's wall-time limit raises from it).
    warm : (dict, str), optional
        Another optimum's decision blocks and where they come from: the problem is solved from them
        (its final stage only) and, where that fails, cold as well; the store of optima is not used,
        so the answer depends on this source alone (a batch sweep's ``job.warm_start``).
    cold_fallback : bool
        With ``warm``: where the warm-started solve fails, solve cold as well (False: the failure is
        the result, its cost bounded by the one solve).
    with_pipeline : bool
        Run the pipeline on the problem's reference first (for the guess and the record) when
        ``pipeline_result`` is not given; False: not at all (a guess that does not need it, e.g. the
        retargeting's).
    check_mesh : bool
        A solved optimum is also re-solved on twice the intervals (:func:`refine_mesh`: the outcome's
        ``mesh_check``; a co-design checks its chosen design's).
    """
    from biped_ocp.errors import UserError

    spec = loaded.problem.ocp
    if spec is None:
        raise UserError(f"{loaded.path}: the problem has no 'ocp' section; add one (see problems/ocp_hopping.yaml)")
    if spec.design is not None:  # co-design: start, free design, rounded re-solve (ocp/codesign.py)
        from biped_ocp.ocp.codesign import solve_codesign

        return solve_codesign(loaded, biped, pipeline_result, resim, check_mesh)
    t_start = _time.perf_counter()
    biped = biped or build_biped(loaded.problem, loaded.base_dir)
    compiled_before = biped.cache.compile_s + TRANSCRIBED.compile_s()
    reference = build_reference(loaded, biped)
    t0 = _time.perf_counter()
    if pipeline_result is None and with_pipeline:
        pipeline_result = run_pipeline(loaded, biped, reference)
    pipeline_s = _time.perf_counter() - t0
    t0 = _time.perf_counter()
    cont = Continuation(loaded, biped, reference, pipeline_result, check)
    transcription_s = _time.perf_counter() - t0
    best, starts, stages, n_workers = _solve_starts(cont, loaded, warm, cold_fallback)
    res, ocp = best.result, best.ocp
    final_p = ocp.unit_p
    points, nodes, metrics = extract(ocp, res, final_p)
    elastic = _elastic_if_unsolved(ocp, res, spec.elastic.enabled)
    if check is not None:
        check("OCP re-simulation")
    rs, cl, rs_s, cl_s = resimulate_optimum(ocp, biped, loaded, nodes, points, final_p) \
        if resim and res.success else (None, None, None, None)
    design = judge_optimum(ocp.plant, rs, final_p, ocp.ratings)
    timing = OcpTiming(total_s=_time.perf_counter() - t_start, pipeline_s=pipeline_s, transcription_s=transcription_s,
                       setup_s=cont.setup_s, solve_s=sum(st.wall_time_s for st in stages), reused_solver=cont.reused,
                       start_workers=n_workers, resimulation_s=rs_s, closed_loop_s=cl_s,
                       compile_s=biped.cache.compile_s + TRANSCRIBED.compile_s() - compiled_before)
    meta = outcome_metadata(loaded, ocp, biped, pipeline_result, starts)
    outcome = OcpOutcome(problem_name=loaded.problem.name, success=res.success, solve=res, stages=stages,
                         points=points, nodes=nodes, metrics=metrics, resimulation=rs, elastic=elastic,
                         limits=ocp.limits, timing=timing, metadata=meta, closed_loop=cl, design=design)
    if check_mesh and outcome.success:
        outcome = dataclasses.replace(outcome, mesh_check=refine_mesh(loaded, biped, outcome, mu_init=REFINE_MU_INIT)[0])
    return outcome


def _solve_starts(cont: Continuation, loaded: LoadedProblem, warm: tuple[dict, str] | None,
                  cold_fallback: bool) -> tuple[StartRun, tuple[StartRecord, ...], tuple[StageReport, ...], int]:
    """Solve every start (from ``warm``, or cold and stored) and pick the best; a solved best goes to the store.

    Returns
    -------
    best : StartRun
        The start reported.
    starts : tuple of StartRecord
        Every start's record.
    stages : tuple of StageReport
        Every start's stages, the best's marked kept.
    n_workers : int
        Starts solved at a time.
    """
    runs, n_workers, store, source = _warm_runs(cont, warm, cold_fallback) if warm is not None else \
        _cold_runs(cont, loaded)
    best = best_run(runs)
    starts = start_records(runs, best, cont.count, loaded.problem.ocp.starts.spread, source)
    if store is not None and best.solved:
        store.put(loaded, best.result, best.ocp.nlp.physical_multipliers(best.result))
    return best, starts, all_stages(runs, best), n_workers


def _cold_runs(cont: Continuation, loaded: LoadedProblem) -> tuple[list, int, OptimumStore | None, str]:
    """The cold starts and, where the problem asks for it and the store has one, the nearest stored optimum.

    Returns
    -------
    runs : list
        One per start.
    n_workers : int
        Starts solved at a time.
    store : OptimumStore or None
        The store of optima, where the problem uses it.
    source : str
        Where the stored start came from ("" without one).
    """
    runs, n_workers = cont.run()
    store = OptimumStore() if loaded.problem.ocp.starts.from_store else None
    stored = store.nearest(loaded) if store is not None else None
    source = stored.source() if stored is not None else ""
    if stored is not None:
        runs.append(cont.run_stored(stored.values, source, multipliers=stored.multipliers))
    return runs, n_workers, store, source


def _elastic_if_unsolved(ocp: PeriodicOcp, res: SolveResult, enabled: bool) -> ElasticDiagnosis | None:
    """The elastic diagnosis of a failed solve, where enabled and the solve ended on its own."""
    # no diagnosis (one more solve of this size) once the wall-time limit is spent or the process ended
    if not res.success and enabled and res.status not in UNSOLVED_STATUSES:
        ocp.nlp.release()  # the elastic problem builds its own solver: do not hold two at once
        return elastic_diagnosis(ocp, res)
    return None


def _warm_runs(cont: Continuation, warm: tuple[dict, str], cold_fallback: bool) -> tuple[list, int, None, str]:
    """The start from ``warm`` and, where it fails (and ``cold_fallback``), the cold starts before it (the
    records' order)."""
    first = cont.run_stored(*warm, label="the warm start")
    if first.solved or not cold_fallback:
        return [first], 1, None, warm[1]
    runs, n_workers = cont.run()
    return [*runs, first], n_workers, None, warm[1]


def resimulate_optimum(ocp: PeriodicOcp, biped: BipedModel, loaded: LoadedProblem, nodes: Trajectory,
                       points: Trajectory, p_value: np.ndarray, closed: bool = True
                       ) -> tuple[Resimulation, ClosedLoop | None, float, float | None]:
    """Open-loop re-simulation of an optimum over one cycle and, if the problem asks (and ``closed``),
    the closed loop.

    Returns ``(open_loop, closed_loop, open_loop_s, closed_loop_s)``: the closed loop and its wall
    time None without ``closed_loop_cycles``.
    """
    r = ocp.spec.resimulation
    t0 = _time.perf_counter()
    with progress.stage("open-loop re-simulation of one cycle"):
        rs = resimulate(ocp.plant, nodes.time, nodes["x"], ocp.scheme.interval_controls(nodes["u"]), p_value,
                        r.joint_tolerance_deg, r.base_tolerance_m, r.rtol, r.atol, r.velocity_tolerance,
                        r.current_tolerance, r.current_floor_a, r.rating_tolerance)
    rs_s = _time.perf_counter() - t0
    cl, cl_s = None, None
    if r.closed_loop_cycles and closed:
        t0 = _time.perf_counter()
        with progress.stage(f"closed-loop re-simulation over {r.closed_loop_cycles} cycles"):
            cl = closed_loop(biped, loaded.problem.pipeline, nodes.time, nodes["x"], points.time,
                             points["joint_motor_torque"], r.closed_loop_cycles, r.closed_loop_joint_tolerance_deg,
                             r.closed_loop_base_tolerance_m,
                             advance=nodes["x"][-1, ocp.plant.x["q"]] - nodes["x"][0, ocp.plant.x["q"]]
                             if isinstance(ocp, RunningOcp) else None)
        cl_s = _time.perf_counter() - t0
    return rs, cl, rs_s, cl_s


def outcome_metadata(loaded: LoadedProblem, ocp: PeriodicOcp, biped: BipedModel,
                     pipeline_result: PipelineResult | None = None, starts: tuple = ()) -> OcpMetadata:
    """What an OCP outcome solved: transcription, mesh, NLP size, robot, weights, the pipeline's
    peaks beside it and the starts."""
    spec = ocp.spec
    pipe_u, pipe_e = {}, {}
    if pipeline_result is not None:
        cycle_s, settle = loaded.problem.reference.cycle_s, spec.settle_cycles
        pipe_u = _pipeline_peaks(pipeline_result, biped, cycle_s, settle)
        pipe_e = _pipeline_tracking(pipeline_result, biped, cycle_s, settle)
    return OcpMetadata(
        problem=loaded.problem.name, transcription=spec.transcription.model_dump(), intervals=spec.mesh.intervals,
        symmetry=spec.symmetry, segments=[list(s) for s in ocp.segments], variables=int(ocp.nlp._w().numel()),
        constraints=int(ocp.nlp._g_open().numel()), actuated=list(biped.actuated), feet=list(biped.feet),
        mass_kg=biped.mass, supply_voltage_v=biped.supply_voltage, objective_weights=spec.objective.model_dump(),
        hessian=spec.solver.hessian if ocp.nlp.point_derivatives_used in (None, "yes") else
        f"expanded (per_point asked: {ocp.nlp.point_derivatives_used})",
        pipeline_peak_voltage_v=pipe_u, pipeline_tracking_error_deg=pipe_e, starts=starts,
        start_tolerance=spec.starts.tolerance, signature=signature())


def _cycle_window(result: PipelineResult, cycle_s: float, settle: int) -> np.ndarray:
    t = result.elastic.time
    t0 = min(settle * cycle_s, max(t[-1] - cycle_s, 0.0))
    t0 = math.floor(t0 / cycle_s + 1e-9) * cycle_s
    return (t >= t0 - 1e-9) & (t <= t0 + cycle_s + 1e-9)


def _pipeline_peaks(result: PipelineResult, biped: BipedModel, cycle_s: float, settle: int) -> dict:
    """Peak |U| per joint of the pipeline's step 3 over the settled cycle [V] (the commanded, clipped voltage)."""
    sel = _cycle_window(result, cycle_s, settle)
    u = result.elastic["voltage"][sel]
    return {j: float(np.max(np.abs(u[:, i]))) for i, j in enumerate(biped.actuated)}


def _pipeline_tracking(result: PipelineResult, biped: BipedModel, cycle_s: float, settle: int) -> dict:
    """Largest |q_el - q_d| per joint of step 3 over the settled cycle [deg]."""
    sel = _cycle_window(result, cycle_s, settle)
    q = result.elastic["q"][sel][:, biped.actuated_index]
    qd = result.reference["q_d"][sel]
    return {j: float(np.degrees(np.max(np.abs(q[:, i] - qd[:, i])))) for i, j in enumerate(biped.actuated)}


#: Barrier start of a refinement from an optimum (:func:`refine_mesh`, ``--check-mesh``): measured on
#: ocp_hopping, 160 -> 320 intervals, 1e-5 converged (44 iterations) where the problem's 1e-3 did not.
REFINE_MU_INIT = 1e-5


def refine_mesh(loaded: LoadedProblem, biped: BipedModel, outcome: OcpOutcome, factor: int = 2,
                mu_init: float | None = None, levels: int = 1) -> tuple[MeshRefinement, ...]:
    """The problem of ``outcome`` (solved on the problem's mesh, at its own contact) re-solved on
    ``factor`` times the intervals, started from that optimum interpolated (:func:`solution_guess`)
    with the problem's start from another mesh (a monotone barrier from ``mu_init``, default the
    problem's ``ocp.solver.mesh_start_mu_init``); ``levels`` > 1 refines each fine optimum again
    (N, 2 N, 4 N, ...: each :class:`MeshRefinement` against the level before it).

    A start close to an optimum wants a small ``mu_init``: measured on ocp_hopping (160 -> 320
    intervals, Radau IIA degree 3), 1e-3 wandered off (1000 iterations, objective 26.7 from 4.575)
    where 1e-5 reached IPOPT's acceptable level in 130 iterations (4.527).
    """
    spec = loaded.problem.ocp
    n = spec.mesh.intervals
    reference = build_reference(loaded, biped)
    src, _ = TRANSCRIBED.get(loaded, biped, reference, n, spec.symmetry)  # the one that solved it, if kept
    src.set_stage()
    kept = src
    coarse_res, coarse_metrics = outcome.solve, outcome.metrics
    out = []
    for _ in range(levels):
        fine = spec.model_copy(update={"mesh": spec.mesh.model_copy(update={"intervals": factor * n})})
        if mu_init is not None:
            fine = fine.model_copy(update={"solver": fine.solver.model_copy(update={"mesh_start_mu_init": mu_init})})
        t0 = _time.perf_counter()
        tgt = ocp_class(fine)(biped, fine, reference, problem_unit_ratings(loaded, biped))
        p = tgt.set_stage()
        with progress.stage(f"mesh refinement: {n} -> {factor * n} intervals (its NLP built, then solved)"):
            tgt.set_guess(solution_guess(src, coarse_res, p, tgt))
            res = tgt.solve(interpolated=True)
        progress.note(f"  {res.status}, {res.iterations} iterations, objective {res.objective:.6g}")
        _, _, metrics = extract(tgt, res, p)
        out.append(MeshRefinement((n, factor * n), res, metrics, _time.perf_counter() - t0, coarse_res.objective,
                                  coarse_metrics.peak_voltage_v, coarse_metrics.peak_current_a, spec.mesh.check))
        if not res.success:
            break
        if src is not kept:
            src.nlp.release()  # an intermediate level's solver (the problem's own stays kept)
        src, coarse_res, coarse_metrics, n = tgt, res, metrics, factor * n
    return tuple(out)


def multiplier_check(ocp: PeriodicOcp, res: SolveResult, group: str, delta: float) -> dict:
    """Finite-difference check of a group's multipliers: relax its bounds by ``delta`` and re-solve.

    The first-order prediction of the objective change is ``-delta * sum |lambda|`` (every bound
    of the group moved outward by ``delta``, physical units). The problem is restored afterwards.

    Returns
    -------
    dict
        ``predicted``, ``measured`` objective changes, their ``ratio``, the re-solve's status.
    """
    g = res.group(group)
    ocp.nlp.relax(group, delta)
    try:
        relaxed = ocp.solve(res)
    finally:
        ocp.nlp.relax(group, -delta)
    predicted = -delta * g.multiplier_sum
    measured = relaxed.objective - res.objective
    return {"group": group, "delta": delta, "predicted": predicted, "measured": measured,
            "ratio": measured / predicted if predicted else float("nan"), "status": relaxed.status,
            "iterations": relaxed.iterations}
