"""Co-design: springs and lever ratios optimized with the motion, rounded, re-solved fixed.

:func:`solve_codesign` runs, for a problem with an ``ocp.design`` section:

1. the **start**: the ordinary OCP with the problem's own springs and lever ratios (the paper's),
   through the problem's continuation from the pipeline's guess (:func:`biped_ocp.ocp.run.solve_ocp`);
2. the **co-design** NLP: the same transcription with one log variable per design entry
   (:mod:`biped_ocp.ocp.design`; left and right joints of a group share it), warm-started from the
   start's optimum (primal values; the design at the problem's values), at the problem's contact;
3. the **rounded** re-solve: n_p rounded to the nearest available one (in log), K kept at the
   co-design optimum, both fixed (entries of the plant's parameter vector again), warm-started from
   the co-design optimum; re-simulated open and closed loop like every optimum.

Sensitivities at the rounded re-solve: d J* / d log p_e for each design entry e, from the
multipliers (envelope theorem: ``dJ*/dp = d/dp [f + lambda_g^T g](w*, lambda*, p)`` at IPOPT's
primal-dual solution, the bounds on w not depending on p), summed over the joints of the group and
multiplied by p_e; one entry is checked by a central finite difference of warm re-solves.
At the co-design optimum the multipliers of the log bounds say which bounds hold the design back
(objective decrease per unit of log bound relaxation).
"""

from __future__ import annotations

import dataclasses
import math
import time as _time

import casadi as ca
import numpy as np

from biped_ocp import progress
from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.ocp.continuation import stage_report
from biped_ocp.ocp.design import BLOCK, DesignEntry, design_values, round_lever_ratio
from biped_ocp.ocp.judge import judge_optimum
from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.ocp.outcome import OcpOutcome, OcpTiming, StageReport
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.ratings import problem_unit_ratings
from biped_ocp.ocp.run import outcome_metadata, resimulate_optimum, solve_ocp
from biped_ocp.ocp.running import ocp_class
from biped_ocp.ocp.solution import extract
from biped_ocp.pipeline.run import build_reference, run_pipeline
from biped_ocp.results import PipelineResult
from biped_ocp.spec.loader import LoadedProblem

#: How the sensitivities are computed (said in the report).
SENSITIVITY_METHOD = ("d J*/d log p from IPOPT's multipliers at the rounded re-solve (envelope theorem: the "
                      "parameter gradient of the Lagrangian f + lambda_g^T g at the primal-dual solution), "
                      "one entry checked by a central finite difference of warm-started re-solves")


def without_design(loaded: LoadedProblem) -> LoadedProblem:
    """The problem with its ``ocp.design`` section removed (the problem's own springs and lever ratios)."""
    spec = loaded.problem.ocp
    problem = loaded.problem.model_copy(update={"ocp": spec.model_copy(update={"design": None})})
    return dataclasses.replace(loaded, problem=problem)


def with_design(biped: BipedModel, values: dict[tuple[str, str], float]) -> BipedModel:
    """The model with springs / lever ratios set per (plant block, group): ``{("stiffness", "knee"): 150.0}``."""
    units = []
    for group, unit in zip(biped.groups, biped.units):
        tr = unit.transmission
        change = {}
        if ("stiffness", group) in values:
            change["stiffness"] = float(values["stiffness", group])
        if ("lever_ratio", group) in values:
            change["lever_ratio"] = float(values["lever_ratio", group])
        units.append(dataclasses.replace(unit, transmission=dataclasses.replace(tr, **change)) if change else unit)
    return dataclasses.replace(biped, units=tuple(units))


def physical_p(ocp: PeriodicOcp, res: SolveResult) -> np.ndarray:
    """The plant parameter vector the NLP's solution stands for (design entries from ``log_design``)."""
    fun = ocp.nlp.function("plant_p", [ocp.p_expr])
    return np.asarray(fun(res.w, ocp.nlp.parameter_values).full()).ravel()


def parameter_gradient(ocp: PeriodicOcp, res: SolveResult) -> np.ndarray:
    """d J* / d p [objective unit per parameter unit] at a solution, from its multipliers.

    The NLP's parameter is the plant's p (before design substitution, so entries set by design
    variables have gradient 0). IPOPT solves min f / s subject to g (scaled groups); CasADi's
    Lagrangian is f / s + lambda_g^T g, so dJ*/dp = df/dp + s lambda_g^T dg/dp.
    """
    nlp = ocp.nlp
    w, p = nlp._w(), nlp._p()
    lam = ca.MX.sym("lam_g", nlp._g().shape[0])
    lag = nlp.objective_expr() + nlp.objective_scale * ca.dot(lam, nlp._g())
    fun = ca.Function("lagrangian_p", [w, p, lam], [ca.gradient(lag, p)])
    return np.asarray(fun(res.w, nlp.parameter_values, res.lam_g).full()).ravel()


def _fixed_ocp(biped: BipedModel, loaded: LoadedProblem, reference) -> PeriodicOcp:
    spec = loaded.problem.ocp.model_copy(update={"design": None})
    return ocp_class(spec)(biped, spec, reference, problem_unit_ratings(loaded, biped))


def _guess_from(ocp: PeriodicOcp, res: SolveResult) -> None:
    names = {b.name for b in ocp.nlp._blocks}
    for name, value in res.values.items():
        if name in names and name != BLOCK:
            ocp.nlp.set_guess(name, value)


def _stage(what: str, ocp: PeriodicOcp, pv: np.ndarray, res: SolveResult) -> StageReport:
    return stage_report(ocp, pv, res, solve=what)


def _solve_record(what: str, res: SolveResult, ocp: PeriodicOcp) -> dict:
    return {"solve": what, "status": res.status, "success": res.success, "iterations": res.iterations,
            "objective": res.objective, "wall_s": res.timing["solve"], "setup_s": ocp.nlp.setup_time,
            "variables": int(ocp.nlp._w().numel()), "constraints": int(ocp.nlp._g_open().numel())}


def sensitivities(ocp: PeriodicOcp, res: SolveResult, entries: tuple[DesignEntry, ...]) -> dict[str, float]:
    """d J* / d log p_e per design entry at a fixed-design solution (multipliers, envelope theorem)."""
    grad = parameter_gradient(ocp, res)
    pv = ocp.nlp.parameter_values  # the plant's parameters first (the NLP's first parameter)
    return {e.label: float(sum(pv[r] * grad[r] for r in e.rows)) for e in entries}


def finite_difference(ocp: PeriodicOcp, res: SolveResult, entry: DesignEntry, step: float) -> dict:
    """Central difference of J* in log p_e: warm re-solves at p_e * exp(+-step); the parameter is restored."""
    base = ocp.nlp.parameter_value("p")
    out = {}
    try:
        for sign in (1, -1):
            pv = base.copy()
            pv[list(entry.rows)] *= math.exp(sign * step)
            ocp.nlp.set_parameter("p", pv)
            out[sign] = ocp.solve(res)  # primal-dual warm start (ocp.solver.warm_start)
    finally:
        ocp.nlp.set_parameter("p", base)
    ok = out[1].success and out[-1].success
    return {"entry": entry.label, "step_log": step, "measured": (out[1].objective - out[-1].objective) / (2 * step),
            "status": [out[1].status, out[-1].status], "iterations": [out[1].iterations, out[-1].iterations],
            "success": ok}


def solve_codesign(loaded: LoadedProblem, biped: BipedModel | None = None,
                   pipeline_result: PipelineResult | None = None, resim: bool = True) -> OcpOutcome:
    """Co-design of the problem's ``ocp.design`` entries with the motion (see the module docstring).

    Returns the outcome of the rounded re-solve (the design one would build), re-simulated; its
    ``metadata["codesign"]`` holds the start / optimum / rounded values of every entry, the bound
    multipliers at the optimum, the sensitivities at the rounded re-solve, the objective of each
    solve and their statistics. A failed step is reported there (and in ``success``), not raised.
    """
    spec = loaded.problem.ocp
    design = spec.design
    t_start = _time.perf_counter()
    biped = biped or build_biped(loaded.problem, loaded.base_dir)
    reference = build_reference(loaded, biped)
    t0 = _time.perf_counter()
    if pipeline_result is None:
        pipeline_result = run_pipeline(loaded, biped, reference)
    pipeline_s = _time.perf_counter() - t0
    # 1. the start: the problem's own design
    start = solve_ocp(without_design(loaded), biped, pipeline_result, resim=False)
    stages = list(start.stages)
    records = [{"solve": "start (the problem's K and n_p, full continuation)", "status": start.solve.status,
                "success": start.success, "iterations": sum(s.iterations for s in start.stages),
                "objective": start.solve.objective, "wall_s": start.timing.solve_s,
                "setup_s": start.timing.setup_s, "variables": start.metadata.variables,
                "constraints": start.metadata.constraints}]
    # 2. the co-design NLP at the problem's contact, warm-started primal-dual from the start's optimum
    #    on the same mesh (the same constraints; the design block inserted at the start's values with
    #    zero bound multipliers): from a KKT point of the fixed problem IPOPT moves the design. (A
    #    primal-only start from the start's optimum, or from a coarse co-design interpolated onto the
    #    mesh, left IPOPT at its default barrier parameter 0.1 far from it: 1000 iterations, diverged,
    #    at 160 and at 48 intervals.)
    cd = ocp_class(spec)(biped, spec, reference, problem_unit_ratings(loaded, biped))
    pv = cd.set_stage()
    with progress.stage(f"co-design solve: {len(cd.design)} design variables "
                        f"({', '.join(e.label for e in cd.design)}), building the NLP's derivatives"):
        res_cd = cd.solve(_with_block(cd, start.solve))
    stages.append(_stage("co-design", cd, pv, res_cd))
    records.append(_solve_record("co-design (K and n_p free)", res_cd, cd))
    entries = cd.design
    optimum = design_values(entries, res_cd.values[BLOCK])
    lam = dict(zip([e.label for e in entries], _block_multipliers(cd, res_cd)))
    # 3. rounded and fixed
    fixed_values = {}
    rounded = {}
    for e in entries:
        v = optimum[e.label]
        if e.kind == "lever_ratio":
            v = round_lever_ratio(v, design.lever_ratio_choices)
        rounded[e.label] = v
        fixed_values[e.kind, e.group] = v
    final, final_res, final_biped = cd, res_cd, biped
    sens, fd = {}, None
    if design.resolve_rounded and res_cd.success:
        final_biped = with_design(biped, fixed_values)
        fx = _fixed_ocp(final_biped, loaded, reference)
        _guess_from(fx, res_cd)
        pv = fx.set_stage()
        with progress.stage("re-solve with the rounded lever ratios fixed (building the NLP's derivatives)"):
            res_fx = fx.solve(_without_block(cd, res_cd))
        stages.append(_stage("rounded, fixed", fx, pv, res_fx))
        records.append(_solve_record("rounded n_p, K at the optimum, fixed", res_fx, fx))
        final, final_res = fx, res_fx
        if res_fx.success:
            sens = sensitivities(fx, res_fx, entries)
            if design.finite_difference_step > 0:
                pick = max(entries, key=lambda e: abs(sens[e.label]))
                with progress.stage(f"finite-difference check of d J / d log {pick.label}"):
                    fd = finite_difference(fx, res_fx, pick, design.finite_difference_step)
                fd["predicted"] = sens[pick.label]
                fd["ratio"] = fd["measured"] / fd["predicted"] if fd["predicted"] else float("nan")
    outcome = _finish(loaded, final, final_res, final_biped, resim)
    table = [{"label": e.label, "kind": e.kind, "group": e.group, "unit": e.unit, "lower": e.lower, "upper": e.upper,
              "start": e.start, "optimum": optimum[e.label], "rounded": rounded[e.label],
              "bound_multiplier": lam[e.label], "at_bound": _at_bound(e, optimum[e.label]),
              "sensitivity_dlog": sens.get(e.label)} for e in entries]
    codesign = {"entries": table, "objective": {"start": start.solve.objective, "optimum": res_cd.objective,
                                                "rounded": final_res.objective if final is not cd else None},
                "success": {"start": start.success, "optimum": res_cd.success,
                            "rounded": final_res.success if final is not cd else None},
                "solves": records, "sensitivity_method": SENSITIVITY_METHOD, "finite_difference": fd,
                "lever_ratio_choices": list(design.lever_ratio_choices),
                "start_metrics": start.metrics.to_dict(),
                "optimum_metrics": extract(cd, res_cd, physical_p(cd, res_cd))[2].to_dict()}
    total = dataclasses.replace(outcome.timing, total_s=_time.perf_counter() - t_start, pipeline_s=pipeline_s,
                                setup_s=outcome.timing.setup_s + start.timing.setup_s + cd.nlp.setup_time,
                                solve_s=sum(st.wall_time_s for st in stages))
    return dataclasses.replace(outcome, stages=tuple(stages),
                               metadata=dataclasses.replace(outcome.metadata, codesign=codesign),
                               success=outcome.success and res_cd.success and start.success, timing=total)


def _with_block(ocp: PeriodicOcp, res: SolveResult) -> SolveResult:
    """A solution of the fixed-design NLP as a warm start of the co-design NLP ``ocp`` on the same mesh:
    the log design block inserted at its start values (zero bound multipliers)."""
    k = 0
    for b in ocp.nlp._blocks:
        size = b.shape[0] * b.shape[1]
        if b.name == BLOCK:
            y0 = (b.guess / b.scale).ravel(order="F")
            w = np.concatenate([res.w[:k], y0, res.w[k:]])
            lam_x = np.concatenate([res.lam_x[:k], np.zeros(size), res.lam_x[k:]])
            return dataclasses.replace(res, w=w, lam_x=lam_x)
        k += size
    return res


def _without_block(ocp: PeriodicOcp, res: SolveResult) -> SolveResult:
    """A solution of the co-design NLP as a warm start of the same NLP without the design block
    (its primal and bound-multiplier entries removed; the constraints are the same)."""
    k = 0
    for b in ocp.nlp._blocks:
        size = b.shape[0] * b.shape[1]
        if b.name == BLOCK:
            keep = np.r_[0:k, k + size:len(res.w)]
            values = {name: v for name, v in res.values.items() if name != BLOCK}
            return dataclasses.replace(res, w=res.w[keep], lam_x=res.lam_x[keep], values=values)
        k += size
    return res


def _at_bound(e: DesignEntry, value: float) -> str:
    if abs(math.log(value / e.lower)) < 1e-4:
        return "lower"
    if abs(math.log(value / e.upper)) < 1e-4:
        return "upper"
    return ""


def _block_multipliers(ocp: PeriodicOcp, res: SolveResult) -> np.ndarray:
    """Bound multipliers of the log design block [objective per unit of log bound] (+: upper bound active)."""
    k = 0
    for b in ocp.nlp._blocks:
        n = b.shape[0] * b.shape[1]
        if b.name == BLOCK:
            return res.lam_x[k:k + n] / b.scale.ravel(order="F") * ocp.nlp.objective_scale
        k += n
    return np.zeros(0)


def _finish(loaded: LoadedProblem, ocp: PeriodicOcp, res: SolveResult, biped: BipedModel, resim: bool) -> OcpOutcome:
    """The outcome of a final solve: trajectories, metrics, re-simulations (as :func:`solve_ocp` makes them)."""
    p_value = physical_p(ocp, res)
    points, nodes, metrics = extract(ocp, res, p_value)
    rs, cl, rs_s, cl_s = resimulate_optimum(ocp, biped, loaded, nodes, points, p_value) \
        if resim and res.success else (None, None, None, None)
    timing = OcpTiming(total_s=math.nan, pipeline_s=0.0, transcription_s=0.0, setup_s=ocp.nlp.setup_time,
                       solve_s=res.timing["solve"], resimulation_s=rs_s, closed_loop_s=cl_s)
    return OcpOutcome(problem_name=loaded.problem.name, success=res.success, solve=res, stages=(), points=points,
                      nodes=nodes, metrics=metrics, resimulation=rs, elastic=None, limits=ocp.limits,
                      timing=timing, metadata=outcome_metadata(loaded, ocp, biped), closed_loop=cl,
                      design=judge_optimum(ocp.plant, rs, p_value, ocp.ratings))
