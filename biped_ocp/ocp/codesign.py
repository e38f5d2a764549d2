"""Co-design: springs and lever ratios optimized with the motion, a discrete design chosen, checked.

:func:`solve_codesign` runs, for a problem with an ``ocp.design`` section:

1. the **baseline**: the problem's own springs and lever ratios solved as an ordinary problem, with
   the problem's continuation, starts and tolerances (:func:`biped_ocp.ocp.run.solve_ocp`): the
   design the co-design is compared with, solved the same way;
2. the **relaxation**: the same transcription with one log variable per design entry
   (:mod:`biped_ocp.ocp.design`; left and right joints of a group share it), warm-started
   primal-dual from the baseline's optimum at the problem's contact;
3. the **discrete designs**: per lever ratio the available values just below and above the relaxed
   one (:func:`~biped_ocp.ocp.design.discrete_neighbours`); each combination solved on the
   co-design NLP with those lever ratios fixed and the springs free, reached from the relaxation in
   ``rounding_steps`` steps of the lever ratios' bounds (each step warm-started from the last);
4. the **chosen design** (the best discrete one) as an ordinary problem (K and n_p fixed, the
   same NLP as the baseline's), warm-started from its discrete solve, re-simulated open and closed
   loop (step 3's gains following the design: :data:`~biped_ocp.ocp.design.GAINS_RULE`) and
   judged like every optimum; its problem file is part of the result;
5. the **sensitivity check**: d J* / d log p_e of every entry from the multipliers at the chosen
   design (envelope theorem, the rating bounds that scale with n_p included) against a central
   finite difference of warm re-solves with the entry's value changed (its ratings with it). A
   check that disagrees or a re-solve that fails makes the result implausible.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time

import casadi as ca
import numpy as np

from biped_ocp import progress, workers
from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.ocp.codesign_outcome import (
    CodesignOutcome,
    CodesignSolve,
    DesignValue,
    DiscreteCandidate,
    FiniteDifference,
)
from biped_ocp.ocp.continuation import START_WORKERS_ENV, TRANSCRIBED, stage_report
from biped_ocp.ocp.design import (
    BLOCK,
    GAINS_RULE,
    DesignEntry,
    design_gains,
    design_values,
    discrete_neighbours,
)
from biped_ocp.ocp.judge import judge_optimum
from biped_ocp.ocp.nlp import WARM_START_OPTIONS, SolveResult
from biped_ocp.ocp.outcome import OcpOutcome, OcpTiming
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.ratings import follows_n_p, problem_unit_ratings
from biped_ocp.ocp.run import REFINE_MU_INIT, outcome_metadata, refine_mesh, resimulate_optimum, solve_ocp
from biped_ocp.ocp.running import ocp_class
from biped_ocp.ocp.solution import extract
from biped_ocp.ocp.store import OptimumStore
from biped_ocp.pipeline.run import build_reference, run_pipeline
from biped_ocp.spec.loader import LoadedProblem

#: How the sensitivities are computed (said in the report).
SENSITIVITY_METHOD = ("d J*/d log p from IPOPT's multipliers at the chosen design (envelope theorem: the parameter "
                      "gradient of the Lagrangian f + lambda_g^T g at the primal-dual solution, plus the rating "
                      "bounds that scale with n_p times their multipliers), each entry checked by a central finite "
                      "difference of warm-started re-solves with the entry's value (and its ratings) changed")

#: Where a finite difference and the multiplier sensitivity both are this small against the objective
#: (a 10 % change of the entry moves the objective by 0.1 % or less: a spring at its conditional
#: optimum, both zero up to the solves' tolerance), they agree [1].
FD_FLOOR = 1e-2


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


def design_problem(loaded: LoadedProblem, values: dict[tuple[str, str], float],
                   reference: BipedModel | None = None, design: BipedModel | None = None) -> LoadedProblem:
    """The problem of a design: ``actuators.joints.<group>`` with the design's K and n_p, no
    ``ocp.design`` section and, given both models, step 3's gains following the design
    (:func:`~biped_ocp.ocp.design.design_gains`)."""
    field = {"stiffness": "stiffness_nm_per_rad", "lever_ratio": "lever_ratio"}
    p = without_design(loaded).problem
    joints = dict(p.actuators.joints)
    for (kind, group), v in values.items():
        joints[group] = joints[group].model_copy(update={field[kind]: float(v)})
    update = {"actuators": p.actuators.model_copy(update={"joints": joints})}
    if reference is not None and design is not None:
        update["pipeline"] = design_gains(p.pipeline, reference, design)
    return dataclasses.replace(loaded, problem=p.model_copy(update=update))


def parameter_gradient(ocp: PeriodicOcp, res: SolveResult) -> np.ndarray:
    """d J* / d p [objective unit per parameter unit] at a solution, from its multipliers.

    The NLP's parameter vector (the plant's p first, then the rating groups' numbers). IPOPT solves
    min f / s subject to g (scaled groups); CasADi's Lagrangian is f / s + lambda_g^T g, so
    dJ*/dp = df/dp + s lambda_g^T dg/dp.
    """
    nlp = ocp.nlp
    w, p = nlp._w(), nlp._p()
    lam = ca.MX.sym("lam_g", nlp._g().shape[0])
    lag = nlp.objective_expr() + nlp.objective_scale * ca.dot(lam, nlp._g())
    fun = ca.Function("lagrangian_p", [w, p, lam], [ca.gradient(lag, p)])
    return np.asarray(fun(res.w, nlp.parameter_values, res.lam_g).full()).ravel()


def sensitivities(ocp: PeriodicOcp, res: SolveResult, entries: tuple[DesignEntry, ...]) -> dict[str, float]:
    """d J* / d log p_e per design entry at a fixed-design solution (multipliers, envelope theorem).

    A lever ratio also scales the gearhead ratings' bounds on the spring torque (rating x n_p): the
    RMS groups' parameters (their gradient times their value) and the peak groups' bounds (minus
    their multipliers times the active bound) of the entry's joints are added.
    """
    grad = parameter_gradient(ocp, res)
    pv = ocp.nlp.parameter_values
    slices = ocp.nlp.parameter_slices()
    out = {}
    for e in entries:
        value = float(sum(pv[r] * grad[r] for r in e.rows))
        if e.kind == "lever_ratio":
            value += _lever_bound_terms(ocp, res, e, pv, grad, slices)
        out[e.label] = value
    return out


def _lever_bound_terms(ocp: PeriodicOcp, res: SolveResult, e: DesignEntry, pv, grad, slices) -> float:
    """The gearhead rating groups' share of d J* / d log n_p of entry ``e`` (bounds rating x n_p)."""
    total = 0.0
    for g in ocp.rating_groups:
        if not follows_n_p(g.name):
            continue
        mine = [j for j, i in enumerate(g.rows) if ocp.biped.groups[ocp.view.joints[i]] == e.group]
        if not mine:
            continue
        if g.parameter is not None:  # RMS: the parameter is rating x n_p
            sl = slices[g.parameter]
            total += float(sum(pv[sl][j] * grad[sl][j] for j in mine))
        else:  # peak: -rating n_p <= x <= rating n_p; dJ*/d bound = -multiplier
            lam, lb, ub = ocp.nlp.group_multipliers(res, g.name)
            bound = np.where(lam > 0, ub, lb)
            total += float(-np.sum((lam * np.where(np.isfinite(bound), bound, 0.0))[mine, :]))
    return total


def solve_codesign(loaded: LoadedProblem, biped: BipedModel | None = None, pipeline_result=None,
                   resim: bool = True, check_mesh: bool = False) -> OcpOutcome:
    """Co-design of the problem's ``ocp.design`` entries with the motion (see the module docstring).

    Returns the outcome of the chosen design solved as an ordinary problem, re-simulated; its
    ``metadata.codesign`` (:class:`~biped_ocp.ocp.codesign_outcome.CodesignOutcome`) holds the
    baseline, the relaxation, the discrete designs tried, the sensitivities and their check. A failed
    step is reported there (and in ``success`` / the verdict), not raised. ``check_mesh``: the chosen
    design's optimum is also re-solved on twice the intervals (``outcome.mesh_check``, as ``--check-mesh``
    checks an ordinary problem).
    """
    t_start = _time.perf_counter()
    biped = biped or build_biped(loaded.problem, loaded.base_dir)
    baseline = solve_ocp(without_design(loaded), biped, pipeline_result, resim=False)
    solves = [CodesignSolve("baseline: the problem's own K and n_p, its continuation", baseline.solve.status,
                            baseline.success, sum(s.iterations for s in baseline.stages), baseline.solve.objective,
                            baseline.timing.solve_s)]
    stages = list(baseline.stages)
    cd, res_cd = _relaxation(loaded, biped, baseline, solves, stages)
    entries = cd.design
    relaxed = design_values(entries, res_cd.values[BLOCK])
    design = loaded.problem.ocp.design
    candidates, best = [], None
    if design.resolve_rounded and res_cd.success:
        for combo in discrete_neighbours(entries, relaxed, design.lever_ratio_choices):
            cand, res_k = _discrete(cd, res_cd, relaxed, combo, design.rounding_steps, solves, stages)
            candidates.append(cand)
            if cand.success and (best is None or cand.objective < best[0].objective):
                best = (cand, res_k)
    elif res_cd.success:  # the relaxation's own (continuous) design is the one reported
        best = (DiscreteCandidate({e.label: relaxed[e.label] for e in entries if e.kind == "lever_ratio"},
                                  {e.label: relaxed[e.label] for e in entries if e.kind == "stiffness"},
                                  res_cd.objective, True, res_cd.status, 0, 0.0), res_cd)
    if best is None:  # the relaxation or every discrete design failed: no design to report
        return _relaxation_only(loaded, baseline, entries, relaxed, res_cd, cd, candidates, solves, stages,
                                t_start)
    chosen, res_best = best
    picked = {**relaxed, **chosen.stiffness, **chosen.lever_ratios}  # every entry is in one of the last two
    values = {(e.kind, e.group): picked[e.label] for e in entries}
    final_biped = with_design(biped, values)
    scaled = design.closed_loop_gains == "scaled"
    final_loaded = design_problem(loaded, values, biped if scaled else None, final_biped if scaled else None)
    final, ocp = _solve_chosen(final_loaded, final_biped, cd, res_best, chosen, resim, stages)
    solves.append(CodesignSolve("the chosen design, fixed (an ordinary problem)", final.solve.status, final.success,
                                final.solve.iterations, final.solve.objective, final.timing.solve_s))
    if check_mesh and final.success:
        final = dataclasses.replace(final, mesh_check=refine_mesh(final_loaded, final_biped, final,
                                                                  mu_init=REFINE_MU_INIT)[0])
        ocp.set_stage()  # the checks below re-solve the baseline's NLP at the problem's contact
    sens, fds = _checks(final_loaded, final_biped, entries, final, ocp, design)
    report = CodesignOutcome(
        entries=_entry_values(entries, relaxed, values, cd, res_cd, sens), baseline_objective=baseline.solve.objective,
        relaxed_objective=res_cd.objective, candidates=tuple(candidates), chosen=chosen,
        fixed_objective=final.solve.objective if final.success else None, finite_differences=tuple(fds),
        solves=tuple(solves), lever_ratio_choices=tuple(design.lever_ratio_choices),
        gains_rule=GAINS_RULE if scaled else "the problem's step-3 gains, unchanged (ocp.design.closed_loop_gains)",
        gains={"kp": dict(final_loaded.problem.pipeline.motor_pd.kp), "kd": dict(final_loaded.problem.pipeline.motor_pd.kd)},
        sensitivity_method=SENSITIVITY_METHOD, problem_yaml=design_problem_yaml(final_loaded, loaded))
    timing = dataclasses.replace(final.timing, total_s=_time.perf_counter() - t_start,
                                 solve_s=sum(s.wall_s for s in solves))
    return dataclasses.replace(final, problem_name=loaded.problem.name, stages=tuple(stages), timing=timing,
                               metadata=dataclasses.replace(final.metadata, problem=loaded.problem.name,
                                                            codesign=report),
                               success=final.success and res_cd.success and baseline.success)


def _relaxation(loaded, biped, baseline: OcpOutcome, solves: list, stages: list) -> tuple[PeriodicOcp, SolveResult]:
    """The co-design NLP at the problem's contact, warm-started primal-dual from the baseline's optimum on
    the same mesh (the design block inserted at the problem's values with zero bound multipliers: from a
    KKT point of the fixed problem IPOPT moves the design)."""
    spec = loaded.problem.ocp
    cd = ocp_class(spec)(biped, spec, build_reference(loaded, biped), problem_unit_ratings(loaded, biped))
    pv = cd.set_stage()
    with progress.stage(f"co-design relaxation: {len(cd.design)} design variables "
                        f"({', '.join(e.label for e in cd.design)}), building the NLP's derivatives"):
        res = cd.solve(_with_block(cd, baseline.solve))
    stages.append(stage_report(cd, pv, res, solve="co-design relaxation"))
    solves.append(CodesignSolve("relaxation: K and n_p free within their bounds", res.status, res.success,
                                res.iterations, res.objective, res.timing["solve"]))
    return cd, res


def _discrete(cd: PeriodicOcp, res_cd: SolveResult, relaxed: dict, combo: dict, steps: int, solves: list,
              stages: list) -> tuple[DiscreteCandidate, SolveResult]:
    """One discrete design on the co-design NLP: the lever ratios of ``combo`` reached from the relaxed
    values in ``steps`` geometric steps of their bounds (warm-started each), the springs free."""
    lb0, ub0 = cd.nlp.variable_bounds(BLOCK)
    index = {e.label: k for k, e in enumerate(cd.design)}
    warm, res, iterations, wall = res_cd, res_cd, 0, 0.0
    name = DiscreteCandidate(combo, {}, math.nan, False, "", 0, 0.0).name()
    try:
        with progress.stage(f"discrete design {name}: the lever ratios fixed in {steps} steps, the springs free"):
            for s in range(1, steps + 1):
                lb, ub = lb0.copy(), ub0.copy()
                for label, v in combo.items():
                    y = math.log(relaxed[label]) + s / steps * (math.log(v) - math.log(relaxed[label]))
                    lb[index[label]], ub[index[label]] = y, y
                cd.nlp.set_variable_bounds(BLOCK, lb, ub)
                res = cd.solve(warm)
                iterations, wall = iterations + res.iterations, wall + res.timing["solve"]
                if not res.success:
                    break
                warm = res
    finally:
        cd.nlp.set_variable_bounds(BLOCK, lb0, ub0)
    stages.append(stage_report(cd, cd.nlp.parameter_value("p"), res, solve=f"discrete design {name}"))
    solves.append(CodesignSolve(f"discrete design {name} (K free)", res.status, res.success, iterations,
                                res.objective, wall))
    got = design_values(cd.design, res.values[BLOCK])
    stiffness = {e.label: got[e.label] for e in cd.design if e.kind == "stiffness"}
    return DiscreteCandidate(dict(combo), stiffness, res.objective, res.success, res.status, iterations, wall), res


def _solve_chosen(loaded: LoadedProblem, biped: BipedModel, cd: PeriodicOcp, res_cd: SolveResult,
                  chosen: DiscreteCandidate, resim: bool, stages: list) -> tuple[OcpOutcome, PeriodicOcp]:
    """The chosen design as an ordinary problem on the baseline's NLP (the same structure: its unit's
    parameters and ratings imposed), warm-started primal-dual from its discrete solve, re-simulated."""
    spec = loaded.problem.ocp
    ocp, _ = TRANSCRIBED.get(loaded, biped, build_reference(loaded, biped), spec.mesh.intervals, spec.symmetry)
    pv = ocp.set_stage()
    with progress.stage(f"the chosen design ({chosen.name()}) as an ordinary problem, warm-started"):
        res = ocp.solve(_without_block(cd, res_cd))
    stages.append(stage_report(ocp, pv, res, solve="the chosen design, fixed"))
    if res.success and spec.starts.from_store:  # a later solve of the design's problem file starts from it too
        OptimumStore().put(loaded, res)
    with progress.stage("the paper's pipeline on the chosen design (its step-3 peaks beside the optimum's)"):
        pipeline_result = run_pipeline(loaded, biped, build_reference(loaded, biped))
    return _finish(loaded, ocp, res, biped, resim, pipeline_result), ocp


def _finish(loaded: LoadedProblem, ocp: PeriodicOcp, res: SolveResult, biped: BipedModel, resim: bool,
            pipeline_result=None) -> OcpOutcome:
    """The outcome of a fixed-design solve: trajectories, metrics, re-simulations and the design verdict (as
    :func:`~biped_ocp.ocp.run.solve_ocp` makes them)."""
    p_value = ocp.unit_p
    points, nodes, metrics = extract(ocp, res, p_value)
    rs, cl, rs_s, cl_s = resimulate_optimum(ocp, biped, loaded, nodes, points, p_value) \
        if resim and res.success else (None, None, None, None)
    timing = OcpTiming(total_s=math.nan, pipeline_s=0.0, transcription_s=0.0, setup_s=ocp.nlp.setup_time,
                       solve_s=res.timing["solve"], resimulation_s=rs_s, closed_loop_s=cl_s)
    return OcpOutcome(problem_name=loaded.problem.name, success=res.success, solve=res, stages=(), points=points,
                      nodes=nodes, metrics=metrics, resimulation=rs, elastic=None, limits=ocp.limits,
                      timing=timing, metadata=outcome_metadata(loaded, ocp, biped, pipeline_result), closed_loop=cl,
                      design=judge_optimum(ocp.plant, rs, p_value, ocp.ratings))


def _checks(loaded: LoadedProblem, biped: BipedModel, entries: tuple, final: OcpOutcome, ocp: PeriodicOcp, design
            ) -> tuple[dict, list[FiniteDifference]]:
    """Multiplier sensitivities at the chosen design and their finite-difference check, every entry (its
    two re-solves per entry in forked workers where there are cores for them)."""
    if not final.success:
        return {}, []
    sens = sensitivities(ocp, final.solve, entries)
    step = design.finite_difference_step
    if step <= 0:
        return sens, []
    global _FD
    opts = {**ocp._solver_options(None, False), "ipopt.tol": FD_TOL}
    ocp.nlp.build(opts)  # the re-solves' solver, built once here for every worker
    _FD = (loaded, biped, ocp, final.solve, entries, step, opts)
    tasks = [(k, sign) for k in range(len(entries)) for sign in (1, -1)]
    pool = workers.forked_pool(len(tasks), START_WORKERS_ENV, quiet=True)
    failed = True
    try:
        with progress.stage(f"finite-difference check of every design entry ({len(tasks)} warm re-solves"
                            + (f", {pool._processes} at a time)" if pool is not None else ")")):
            if pool is None:
                done = [_fd_solve(t) for t in tasks]
            else:
                jobs = [pool.apply_async(_fd_solve, (t,)) for t in tasks]
                done = [workers.result(pool, job) for job in jobs]
        failed = False
    finally:
        workers.close(pool, failed)
        _FD = None
    by = dict(zip(tasks, done))
    fds = []
    for k, e in enumerate(entries):
        (jp, sp, ip), (jm, sm, im) = by[k, 1], by[k, -1]
        fds.append(FiniteDifference(e.label, step, float((jp - jm) / (2 * step)), float(sens[e.label]), (sp, sm),
                                    (ip, im), design.finite_difference_tolerance, FD_FLOOR * abs(final.solve.objective)))
    return sens, fds


#: IPOPT's tolerance and initial barrier of the finite-difference re-solves: from the chosen design's
#: primal-dual solution, close to it, so that each re-solve follows the optimum it starts from (a
#: barrier restarted at the problem's warm-start value, 1e-4, can carry a contact problem to a
#: neighbouring local optimum within a 2 % change of a spring) and its objective is accurate to
#: well below the difference it measures.
FD_TOL = 1e-8
FD_MU_INIT = 1e-7

#: What the finite-difference re-solves need (set in the parent before the fork; a worker gets a task).
_FD: tuple | None = None


def _fd_solve(task: tuple[int, int]) -> tuple[float, str, int]:
    """One re-solve of the check: entry ``k`` at p_e exp(sign step), its ratings with it, warm-started from
    the chosen design's solution; the design restored after. Returns (objective, status, iterations)."""
    loaded, biped, ocp, res, entries, step, opts = _FD
    k, sign = task
    e = entries[k]
    value = next(getattr(u.transmission, e.kind) for g, u in zip(biped.groups, biped.units) if g == e.group)
    moved = with_design(biped, {(e.kind, e.group): value * math.exp(sign * step)})
    try:
        ocp.use_unit(moved, problem_unit_ratings(_at_design(loaded, moved), moved))
        warm = {**WARM_START_OPTIONS, "ipopt.mu_init": FD_MU_INIT, "ipopt.mu_strategy": "monotone"}
        out = ocp.nlp.solve(opts, warm=res, warm_multipliers=warm)
    finally:
        ocp.use_unit(biped, problem_unit_ratings(loaded, biped))
    return float(out.objective), out.status, int(out.iterations)


def _at_design(loaded: LoadedProblem, biped: BipedModel) -> LoadedProblem:
    """``loaded`` with its actuators' K and n_p those of ``biped`` (the ratings follow n_p)."""
    values = {}
    for g, u in zip(biped.groups, biped.units):
        values["stiffness", g] = u.transmission.stiffness
        values["lever_ratio", g] = u.transmission.lever_ratio
    return design_problem(loaded, values)


def _entry_values(entries, relaxed: dict, chosen: dict, cd: PeriodicOcp, res_cd: SolveResult,
                  sens: dict) -> tuple[DesignValue, ...]:
    lam = dict(zip([e.label for e in entries], _block_multipliers(cd, res_cd)))
    out = []
    for e in entries:
        value = float(chosen.get((e.kind, e.group), relaxed[e.label]))
        out.append(DesignValue(e.label, e.kind, e.group, e.unit, e.lower, e.upper, e.start, relaxed[e.label], value,
                               _at_bound(e, value), float(lam[e.label]), sens.get(e.label)))
    return tuple(out)


def _relaxation_only(loaded, baseline, entries, relaxed, res_cd, cd, candidates, solves, stages, t_start) -> OcpOutcome:
    """The outcome where the relaxation or every discrete design failed: the baseline's trajectories, the
    failed solves in the co-design record, success False."""
    report = CodesignOutcome(
        entries=_entry_values(entries, relaxed, {}, cd, res_cd, {}), baseline_objective=baseline.solve.objective,
        relaxed_objective=res_cd.objective, candidates=tuple(candidates), chosen=None, fixed_objective=None,
        finite_differences=(), solves=tuple(solves), lever_ratio_choices=tuple(loaded.problem.ocp.design.lever_ratio_choices),
        gains_rule="no closed loop of a changed design (no discrete design solved)", sensitivity_method=SENSITIVITY_METHOD)
    timing = dataclasses.replace(baseline.timing, total_s=_time.perf_counter() - t_start,
                                 solve_s=sum(s.wall_s for s in solves))
    return dataclasses.replace(baseline, stages=tuple(stages), timing=timing, success=False,
                               solve=baseline.solve if res_cd.success else res_cd,
                               metadata=dataclasses.replace(baseline.metadata, codesign=report))


def design_problem_yaml(design: LoadedProblem, source: LoadedProblem) -> str:
    """The chosen design as a problem file (YAML text): the source problem with the design's K and n_p,
    step 3's gains and no ``ocp.design`` section; the robot file by its absolute path."""
    from biped_ocp.spec.yaml_io import _read_yaml, dump_yaml

    data = design.problem.model_dump(mode="json", exclude_unset=True)
    data["name"] = f"{source.problem.name}_codesigned"  # its own report folder, not the co-design's
    data["description"] = f"The co-designed design of {source.problem.name}: {source.problem.description}"
    raw = _read_yaml(source.path)
    robot = raw.get("robot") if isinstance(raw, dict) else None
    if isinstance(robot, str) and not any(o.startswith("robot.") for o in source.overrides):
        data["robot"] = str((source.path.parent / robot).resolve())
    head = (f"# The co-designed design of {source.path.name}: its problem with the chosen springs and lever ratios\n"
            "# (actuators.joints), step 3's gains as the co-design used them, no ocp.design section.\n"
            "# Solve it as an ordinary problem: biped-ocp optimize <this file>\n")
    return head + dump_yaml(data)


def _with_block(ocp: PeriodicOcp, res: SolveResult) -> SolveResult:
    """A solution of the fixed-design NLP as a warm start of the co-design NLP ``ocp`` on the same mesh:
    the log design block inserted at its start values (zero bound multipliers)."""
    at = ocp.nlp.block_slice(BLOCK)
    b = next(b for b in ocp.nlp._blocks if b.name == BLOCK)
    y0 = (b.guess / b.scale).ravel(order="F")
    w = np.concatenate([res.w[:at.start], y0, res.w[at.start:]])
    lam_x = np.concatenate([res.lam_x[:at.start], np.zeros(len(y0)), res.lam_x[at.start:]])
    return dataclasses.replace(res, w=w, lam_x=lam_x)


def _without_block(ocp: PeriodicOcp, res: SolveResult) -> SolveResult:
    """A solution of the co-design NLP as a warm start of the same NLP without the design block (its
    primal and bound-multiplier entries removed; the constraints are the same)."""
    at = ocp.nlp.block_slice(BLOCK)
    keep = np.r_[0:at.start, at.stop:len(res.w)]
    values = {name: v for name, v in res.values.items() if name != BLOCK}
    return dataclasses.replace(res, w=res.w[keep], lam_x=res.lam_x[keep], values=values)


def _at_bound(e: DesignEntry, value: float) -> str:
    if abs(math.log(value / e.lower)) < 1e-4:
        return "lower"
    if abs(math.log(value / e.upper)) < 1e-4:
        return "upper"
    return ""


def _block_multipliers(ocp: PeriodicOcp, res: SolveResult) -> np.ndarray:
    """Bound multipliers of the log design block [objective per unit of log bound] (+: upper bound active)."""
    b = next(b for b in ocp.nlp._blocks if b.name == BLOCK)
    return res.lam_x[ocp.nlp.block_slice(BLOCK)] / b.scale.ravel(order="F") * ocp.nlp.objective_scale
