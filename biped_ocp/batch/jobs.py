"""What one job runs, on whichever worker: the screen, the pipeline or the OCP of one design.

:func:`run_job` is the only entry point the engines call. It takes a :class:`JobSpec` (plain data)
and returns a plain dict (JSON-serializable): never raises for a failing design, so a local
process, a Dask worker and the parent's warm-up run behave the same. Time limits are cooperative:
the wall time is checked between the stages of a job, and where the job runs in the main thread
of a process (local workers, the warm-up) a ``SIGALRM`` timer interrupts Python code in between
compiled calls; the local engine additionally ends a worker process that overruns its limit.
"""

from __future__ import annotations

import math
import os
import resource
import signal
import socket
import threading
import time
import traceback
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from biped_ocp.batch.plan import JobSpec
from biped_ocp.errors import UserError
from biped_ocp.spec.loader import LoadedProblem

#: Job statuses: the job ran to its end (the design may still be infeasible), raised, or overran its limit.
STATUSES = ("ok", "failed", "timeout")
#: Share of the record at the voltage limit above which a step-3 joint counts as saturating [1]
#: (as ``biped-ocp size`` confirms units).
SATURATION_SHARE = 0.005


class JobTimeout(Exception):
    """The job exceeded its wall-time limit."""


class JobError(UserError):
    """A design that cannot be run as this kind of job (recorded as failed, with this message)."""


Check = Callable[[str], None]
_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # noqa: NPY201 - numpy < 2 has only trapz


@contextmanager
def _wall_limit(seconds: float) -> Iterator[Check]:
    """A ``check(stage)`` that raises :class:`JobTimeout` past the limit, plus SIGALRM where possible."""
    start = time.perf_counter()

    def check(stage: str) -> None:
        elapsed = time.perf_counter() - start
        if elapsed > seconds:
            raise JobTimeout(f"time limit of {seconds:g} s exceeded after {elapsed:.1f} s (at: {stage})")

    use_alarm = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    old = None
    if use_alarm:
        def on_alarm(signum: int, frame: Any) -> None:
            raise JobTimeout(f"time limit of {seconds:g} s exceeded (interrupted)")

        old = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield check
    finally:
        if use_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)


def _rss_mb() -> float:
    """Peak resident memory of this process [MB] (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _num(x: Any) -> float | None:
    """A JSON number (None for NaN/inf/None)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, (UserError, JobTimeout)):
        return f"{type(exc).__name__}: {exc}"
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno} in {frames[-1].name})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def preload() -> None:
    """Import what the jobs need (CasADi, Pinocchio, the pipeline, the screen), so that a worker's start-up
    is not counted against its first job's time limit."""
    import biped_ocp.catalog  # noqa: F401
    import biped_ocp.model.biped  # noqa: F401
    import biped_ocp.pipeline.run  # noqa: F401
    import biped_ocp.sizing  # noqa: F401
    import biped_ocp.sizing.job  # noqa: F401


def run_job(spec: JobSpec) -> dict[str, Any]:
    """Run one job and return its record (never raises for a failing design).

    Returns
    -------
    dict
        ``id``, ``status`` (``ok``, ``failed``, ``timeout``), ``feasible``, ``margin``,
        ``binding``, ``mass_kg``, ``energy_j``, ``figures`` (dict), ``error``, ``wall_s``,
        ``worker`` (host:pid), ``rss_mb`` (peak resident memory of the worker process).
    """
    start = time.perf_counter()
    out: dict[str, Any] = {"id": spec.id, "status": "ok", "feasible": None, "margin": None, "binding": None,
                           "mass_kg": None, "energy_j": None, "figures": {}, "error": None}
    try:
        with _wall_limit(spec.timeout_s) as check:
            runner = _KINDS.get(spec.kind)
            if runner is None:
                raise JobError(f"unknown job kind {spec.kind!r}; allowed: {', '.join(_KINDS)}")
            loaded = spec.loaded()
            out.update(runner(loaded, spec, check))
            check("end")
    except JobTimeout as exc:
        out.update(status="timeout", error=_error_text(exc))
    except Exception as exc:  # noqa: BLE001 - a failing design is a record, not a crash of the sweep
        out.update(status="failed", error=_error_text(exc))
    out["wall_s"] = time.perf_counter() - start
    out["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    out["rss_mb"] = _rss_mb()
    return out


# --------------------------------------------------------------------------------------------
# Pipeline jobs


def _actuator_mass(loaded: LoadedProblem, biped: Any, catalog: Any) -> float | None:
    """Motor + gearhead mass over every actuated joint of the robot, both legs [kg] (None where a unit is
    not a catalog entry)."""
    total = 0.0
    acts = loaded.problem.actuators.joints
    for group in biped.groups:
        act = acts[group]
        if not (isinstance(act.motor, str) and isinstance(act.gearhead, str)) or catalog is None:
            return None
        m, g = catalog.motor(act.motor).mass, catalog.gearhead(act.gearhead).mass
        if not (math.isfinite(m) and math.isfinite(g)):
            return None
        total += m + g
    return total


def _catalog_of(loaded: LoadedProblem) -> Any:
    from biped_ocp.catalog import load_catalog

    p = loaded.problem
    return load_catalog(loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)


def _unit_names(loaded: LoadedProblem, group: str) -> tuple[str, str]:
    act = loaded.problem.actuators.joints[group]
    motor = act.motor if isinstance(act.motor, str) else act.motor.name
    gear = act.gearhead if isinstance(act.gearhead, str) else act.gearhead.name
    return motor, gear


def _summarize_joints(per_joint: dict[str, dict[str, Any]]) -> tuple[float | None, str | None]:
    worst, binding = None, None
    for group, j in per_joint.items():
        if j["margin"] is not None and (worst is None or j["margin"] < worst):
            worst, binding = j["margin"], f"{group}: {j['binding']}"
    return worst, binding


def _require_plausible(loaded: LoadedProblem, biped: Any, result: Any) -> None:
    """Raise :class:`JobError` when the simulation is implausible (the checks of ``run`` without the
    tolerance re-run): its figures are not a design's, the job is recorded as failed with the reason."""
    from biped_ocp.metrics import pipeline_metrics
    from biped_ocp.results import Verification
    from biped_ocp.verify import verify_pipeline
    from biped_ocp.verify.plausibility import assess

    if result.status != "ok" or len(result.elastic.time) <= 2:
        return  # a failed integration is recorded as such by the job itself
    verification = Verification.from_dict(verify_pipeline(biped, result))
    verdicts = assess(result, verification, pipeline_metrics(result, verification), loaded.problem.checks)
    if verdicts.status == "implausible":
        raise JobError(f"simulation implausible: {verdicts.status_reason}")


def pipeline_job(loaded: LoadedProblem, spec: JobSpec, check: Check) -> dict[str, Any]:
    """The three-step pipeline of a design, judged by every limit of its units (:mod:`biped_ocp.limits`,
    the verdict ``run`` gives for the same trajectory).

    ``feasible``, ``margin`` (1 - the largest utilization) and ``binding`` (``group: limit``) are the
    design verdict's; ``figures["joints"]`` holds every limit's utilization per joint group
    (``util_<limit>``, None: not rated) with the step-3 peaks; ``figures["limits"]`` the robot's rows.
    Energy: electrical energy drawn, the integral of sum(max(U i, 0)) over the simulated time [J].
    ``mass_kg``: motor + gearhead of every actuated joint, both legs (``figures["mass"]`` adds per
    joint and per leg).
    """
    from biped_ocp.limits import judge_pipeline, problem_ratings
    from biped_ocp.model.biped import build_biped
    from biped_ocp.pipeline.run import run_pipeline

    biped = build_biped(loaded.problem, loaded.base_dir)
    check("model")
    result = run_pipeline(loaded, biped)
    check("pipeline")
    _require_plausible(loaded, biped, result)
    check("plausibility")
    catalog = _catalog_of(loaded)
    verdict = judge_pipeline(result, biped, problem_ratings(loaded, biped, catalog))
    e = result.elastic
    t = np.asarray(e.time)
    power = np.sum(np.maximum(np.asarray(e["voltage"]) * np.asarray(e["current"]), 0.0), axis=1) if len(t) else t
    util = verdict.utilization()
    joints = {}
    for group in dict.fromkeys(biped.groups):
        act = loaded.problem.actuators.joints[group]
        motor, gear = _unit_names(loaded, group)
        legs = [k for k, g in enumerate(biped.groups) if g == group]
        joints[group] = {"motor": motor, "gearhead": gear, "n_p": act.lever_ratio, "k": act.stiffness_nm_per_rad,
                         **{f"util_{k}": _num(v) for k, v in util.get(group, {}).items()},
                         "peak_voltage_cmd_v": _num(np.abs(e["voltage_cmd"][:, legs]).max()) if len(t) else None,
                         "peak_current_a": _num(np.abs(e["current"][:, legs]).max()) if len(t) else None,
                         "time_at_voltage_limit_pct": _num(100 * np.mean(e["saturated"][:, legs], axis=0).max())
                         if len(t) else None}
    binding = verdict.binding
    if result.status != "ok":
        binding = "simulation stopped early: " + "; ".join(result.metadata.get("messages", []))
    energy = float(_trapezoid(power, t)) if len(t) > 1 else None
    mass = _actuator_mass(loaded, biped, catalog)
    figures = _select(spec.record, {
        "joints": {"joints": joints, "limits": {f"{r.where}: {r.name}": _num(r.utilization) for r in verdict.limits
                                                if r.where == "robot"},
                   "not_rated": list(verdict.not_rated), "design": verdict.status},
        "peaks": {"peak_voltage_cmd_v": max((j["peak_voltage_cmd_v"] or 0.0) for j in joints.values()),
                  "peak_current_a": max((j["peak_current_a"] or 0.0) for j in joints.values())},
        "energy": {"energy_j": energy, "mean_power_w": energy / t[-1] if energy is not None and t[-1] > 0 else None},
        "mass": {"actuator_mass_kg": mass, "actuator_mass_scope": "every actuated joint, both legs",
                 "actuator_mass_per_leg_kg": _num(mass * len(joints) / biped.na) if mass is not None else None,
                 "robot_mass_kg": biped.mass},
        "tracking": {"max_rms_tracking_error_deg": max((_num(r.demand) or 0.0) for r in verdict.limits
                                                       if r.name == "tracking_error") if verdict.limits else None,
                     "saturating_joints": [g for g, j in joints.items()
                                           if (j["time_at_voltage_limit_pct"] or 0) > 100 * SATURATION_SHARE]},
    })
    figures.update({"simulation_status": result.status, "simulated_s": float(t[-1]) if len(t) else 0.0})
    return {"feasible": verdict.feasible, "margin": _num(verdict.margin), "binding": binding, "mass_kg": mass,
            "energy_j": _num(energy), "figures": figures}


def _select(groups: tuple[str, ...], available: dict[str, dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for g in groups:
        out.update(available.get(g, {}))
    return out


# --------------------------------------------------------------------------------------------
# Screen jobs


def screen_job(loaded: LoadedProblem, spec: JobSpec, check: Check) -> dict[str, Any]:
    """The analytic screen of a design's motion demands (step 1 of the pipeline).

    ``screen_scope="catalog"``: every catalog motor (the problem's ``sizing.motor_families``, if
    given) x compatible gearhead x the problem's n_p grid, ranked by its ``sizing.objective``; the
    record is the best unit (one unit type on all joints). ``"unit"``: the design's own unit on
    each joint at its n_p (the motors and gearheads must be catalog keys). ``mass_kg`` is the motor +
    gearhead mass on every actuated joint of both legs (as for pipeline jobs); ``energy_j`` is the
    screen's electrical energy per motion cycle of one leg (pipeline jobs: over the simulated time,
    both legs).
    """
    p = loaded.problem
    acts = p.actuators.joints
    if spec.screen_scope == "unit" and not all(isinstance(a.motor, str) and isinstance(a.gearhead, str)
                                               for a in acts.values()):
        raise JobError("screen_scope 'unit' needs catalog keys for the motor and gearhead of every joint; this design "
                       "gives explicit parameters (use screen_scope 'catalog', or a pipeline job)")
    from biped_ocp.model.biped import build_biped
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.sizing import screen, summarize_units
    from biped_ocp.sizing.job import sizing_options
    from biped_ocp.sizing.sources import problem_demands

    biped = build_biped(loaded.problem, loaded.base_dir)
    check("model")
    result = run_pipeline(loaded, biped)
    check("pipeline")
    demands = problem_demands(result, biped, p)
    legs = len(biped.actuated) / len(demands)  # the screen takes one leg; the unit is on every leg
    catalog = _catalog_of(loaded)
    options = sizing_options(loaded)
    if spec.screen_scope == "unit":
        motors = list(dict.fromkeys(catalog.motor(a.motor).key for a in acts.values()))
        grid = {d.name: [acts[d.name].lever_ratio] for d in demands}
        res = screen(demands, catalog.subset(motors), grid, options)
        check("screen")
        joints = {}
        for d in demands:
            a = acts[d.name]
            row = res.candidate(res.find(d.name, catalog.motor(a.motor).key, catalog.gearhead(a.gearhead).key,
                                         a.lever_ratio))
            joints[d.name] = {"motor": a.motor, "gearhead": a.gearhead, "n_p": a.lever_ratio,
                              "k": a.stiffness_nm_per_rad, "margin": _num(row["margin"]), "binding": row["binding"],
                              "feasible": bool(row["feasible"]), "mass_kg": _num(row["mass"]),
                              "energy_j": _num(row["energy"]), "peak_voltage_v": _num(row["peak_voltage"]),
                              "peak_current_a": _num(row["peak_current"])}
        margin, binding = _summarize_joints(joints)
        known = all(j["mass_kg"] is not None for j in joints.values())
        mass = legs * sum(j["mass_kg"] for j in joints.values()) if known else None
        energy = sum(j["energy_j"] or 0.0 for j in joints.values())
        figures = _select(spec.record, {"joints": {"joints": joints}})
        figures.update({"simulation_status": result.status, "actuator_mass_scope": "every actuated joint, both legs"})
        return {"feasible": all(j["feasible"] for j in joints.values()), "margin": margin, "binding": binding,
                "mass_kg": mass, "energy_j": energy, "figures": figures}
    scope = catalog
    if p.sizing.motor_families:
        chosen = [m for fam in p.sizing.motor_families for m in catalog.filter_motors(family=fam)]
        if not chosen:
            raise JobError(f"sizing.motor_families {p.sizing.motor_families}: no motor of these families in the "
                           "catalog")
        scope = catalog.subset(chosen)
    res = screen(demands, scope, p.sizing.lever_ratios, options)
    check("screen")
    units = summarize_units(res, p.sizing.objective)
    best = units[0] if units else None
    joints = {}
    if best is not None:
        for d in demands:
            row = res.candidate(best.rows[d.name])
            joints[d.name] = {"motor": best.motor, "gearhead": best.gearhead, "n_p": best.n_p[d.name],
                              "k": acts[d.name].stiffness_nm_per_rad, "margin": _num(row["margin"]),
                              "binding": row["binding"], "feasible": bool(row["feasible"])}
    figures = _select(spec.record, {"joints": {"joints": joints}})
    figures.update({"candidates": len(res), "feasible_candidates": res.n_feasible, "units": len(units),
                    "feasible_units": sum(u.feasible for u in units),
                    "best_unit": f"{best.motor}+{best.gearhead}" if best else None,
                    "simulation_status": result.status})
    return {"feasible": bool(best is not None and best.feasible), "margin": _num(best.margin) if best else None,
            "binding": best.binding if best else None, "mass_kg": _num(legs * best.mass) if best else None,
            "energy_j": _num(best.energy) if best else None, "figures": figures}


# --------------------------------------------------------------------------------------------
# OCP jobs


#: Constraint groups that hold by construction (dynamics, periodicity): never named as a binding limit.
_STRUCTURAL_GROUPS = ("defects", "periodicity")


def ocp_job(loaded: LoadedProblem, spec: JobSpec, check: Check) -> dict[str, Any]:
    """The optimal-control problem of a design (its ``ocp`` section) through :func:`biped_ocp.ocp.run.solve_ocp`.

    Recorded: IPOPT's status and the verdict (``ok`` / ``failed`` / ``implausible``, see
    :class:`~biped_ocp.ocp.outcome.OcpOutcome`), iterations over every stage, objective, energies [J],
    peak voltage and current per joint, cycle and flight time, clearance. ``feasible``, ``margin`` and
    ``binding`` are the design verdict of the optimum's re-simulation (:func:`biped_ocp.ocp.judge.judge_optimum`,
    the same as ``optimize``'s and every other verb's): feasible when the solve is ok and every rated
    limit holds; an OCP that did not solve or whose optimum is implausible is "no feasible motion
    found" (margin None). ``figures["ocp_binding"]``: the inequality group with the largest multiplier
    sum (its cost per unit of relaxation), or the most violated group of a failed solve.
    ``energy_j`` the positive electrical work per cycle. The time limit is checked between the
    continuation stages; in the main thread the job's SIGALRM also stops a running IPOPT solve
    (IPOPT returns, the next check records the timeout).
    """
    from biped_ocp.model.biped import build_biped
    from biped_ocp.ocp.run import solve_ocp

    if loaded.problem.ocp is None:
        raise JobError(f"job kind 'ocp' needs a problem with an 'ocp' section; {loaded.path} has none")
    biped = build_biped(loaded.problem, loaded.base_dir)
    check("model")
    warm = _warm_source(spec, check) if spec.warm_json else None
    out = solve_ocp(loaded, biped, check=check, warm=warm, cold_fallback=False)
    check("ocp")
    res, m = out.solve, out.metrics
    groups = [g for g in res.groups if not g.name.startswith(_STRUCTURAL_GROUPS)]
    if out.success:
        top = max(groups, key=lambda g: g.multiplier_sum, default=None)
        binding = f"{top.name} (at {top.where_active}; multiplier sum {top.multiplier_sum:.3g})" \
            if top is not None and top.active else None
        if out.verdict == "implausible":
            binding = "ocp: implausible (re-simulation beyond tolerance)"
    else:
        bad = res.violated(1e-6, top=1)
        binding = f"ocp: {res.status}" + (f"; most violated {bad[0].name} at {bad[0].where}" if bad else "")
    figures = {"ocp_status": res.status, "verdict": out.verdict, "objective": _num(res.objective),
               "iterations": int(sum(st.iterations for st in out.stages)),
               "stage_iterations": [int(st.iterations) for st in out.stages],
               "solve_s": _num(out.timing.solve_s), "setup_s": _num(out.timing.setup_s),
               "cycle_time_s": _num(m.cycle_time_s), "flight_time_s": _num(m.flight_time_s),
               "clearance_mid_flight_m": _num(m.clearance_mid_flight_m),
               "peak_voltage_v": {k: _num(v) for k, v in m.peak_voltage_v.items()},
               "peak_current_a": {k: _num(v) for k, v in m.peak_current_a.items()},
               "energy_j": {k: _num(v) for k, v in m.energy_j.items()},
               "peak_grf_bw": _num(m.peak_grf_bw)}
    if out.elastic is not None:
        figures["elastic_slack"] = {k: _num(v) for k, v in out.elastic.slack.items()}
    figures["ocp_binding"] = binding
    if loaded.problem.ocp.objective.clearance > 0:
        figures["maximized"] = "clearance"  # the highest hop found for the design (best found, not a bound)
    figures["start"] = "cold" if warm is None else warm[1]
    design = out.design if out.verdict == "ok" else None
    figures["design"] = design.status if design is not None else "no feasible motion found"
    return {"feasible": design is not None and design.status == "feasible",
            "mass_kg": _actuator_mass(loaded, biped, _catalog_of(loaded)),
            "margin": _num(design.margin) if design is not None else None,
            "binding": design.binding if design is not None else f"no feasible motion found ({binding})",
            "energy_j": _num(m.energy_j["positive_work"]) if out.success else None,
            "figures": figures}


#: This process's cold optima of warm-start sources: problem JSON digest -> (decision blocks, source).
_WARM_SOURCES: dict[str, tuple[dict, str]] = {}


def _warm_source(spec: JobSpec, check: Check) -> tuple[dict, str]:
    """The decision blocks of the sweep's base design, solved cold once per process (``job.warm_start``);
    the same in every worker (the solve is deterministic), so the records do not depend on the worker."""
    import hashlib

    from biped_ocp.model.biped import build_biped
    from biped_ocp.ocp.run import solve_ocp
    from biped_ocp.spec.problem import Problem

    key = hashlib.sha256(spec.warm_json.encode()).hexdigest()
    if key not in _WARM_SOURCES:
        problem = Problem.model_validate_json(spec.warm_json)
        ocp = problem.ocp.model_copy(update={"starts": problem.ocp.starts.model_copy(update={"from_store": False})})
        base = LoadedProblem(problem=problem.model_copy(update={"ocp": ocp}), path=Path(spec.problem_path))
        out = solve_ocp(base, build_biped(base.problem, base.base_dir), resim=False, check=check)
        if not out.success:
            raise JobError(f"the sweep's warm-start source (its base design) did not solve: {out.solve.status}")
        _WARM_SOURCES[key] = (dict(out.solve.values), f"the sweep's base design (cold optimum, objective "
                                                      f"{out.solve.objective:.6g}, problem {key[:12]})")
    return _WARM_SOURCES[key]


_KINDS: dict[str, Callable[[LoadedProblem, JobSpec, Check], dict[str, Any]]] = {
    "screen": screen_job, "pipeline": pipeline_job, "ocp": ocp_job,
}
