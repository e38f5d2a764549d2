"""``biped-ocp size``: demands of a motion -> catalog screen -> confirmation by full simulation.

The sizing layer's top: it takes the pipeline's result type and runs the pipeline (a layer below)
to confirm units; the report (a layer above) reads :class:`biped_ocp.sizing.result.SizingOutcome`.

Data flow: pipeline result (step 1: q_st, tau_st) -> :class:`biped_ocp.sizing.JointDemand` per joint
group -> :func:`biped_ocp.sizing.screen` over every catalog motor x compatible gearhead x n_p ->
ranking -> the best units re-simulated by steps 2-3 of the pipeline with that unit on every joint.
The problem's own unit is also screened at its n_p, so the analytic verdict per joint can be set
against the step-3 result (which joints reach the voltage limit).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from biped_ocp import progress as _progress
from biped_ocp import workers
from biped_ocp.catalog import Catalog, load_catalog
from biped_ocp.catalog.drivers import DriverLimits, resolve_driver
from biped_ocp.model.actuator import ActuationUnit, ElasticTransmission
from biped_ocp.model.biped import BipedModel
from biped_ocp.model.units import gearhead_from_catalog, motor_from_catalog
from biped_ocp.results import PipelineResult
from biped_ocp.sizing import sources
from biped_ocp.sizing.confirm import (
    screen_utilization,
    step3_summary,
    step3_verdict,
    trajectory_supply,
)
from biped_ocp.sizing.options import (
    CHECKS,
    VOLTAGE_RESERVE,
    VOLTAGE_RESERVE_GROWTH,
    DerivativeFilter,
    SizingOptions,
)
from biped_ocp.sizing.outcome import Confirmation, JointVerdict, ProblemUnitCheck, SizingOutcome
from biped_ocp.sizing.result import CandidateSignals, SizingResult, UnitSummary, summarize_units
from biped_ocp.sizing.screening import screen, unit_signals
from biped_ocp.sizing.sources import demand_joints
from biped_ocp.spec.loader import LoadedProblem
from biped_ocp.verify.plausibility import simulation_status

#: Verdicts: "agree"; "borderline" when screen utilization and step-3 peak command are both within
#: 5 % of the supply (closer than the two models agree with each other); else "disagree".


def driver_limits(loaded: LoadedProblem) -> DriverLimits:
    """The problem's motor driver (``actuators.driver``) resolved against the driver table."""
    a = loaded.problem.actuators
    return resolve_driver(a.driver, a.supply_voltage_v)


def sizing_options(loaded: LoadedProblem, paper_model: bool = False) -> SizingOptions:
    """Screen settings from the problem: the driver's output voltage and current limits (the smaller of
    ``sizing.current_limit_a`` and the driver's peak current), the pipeline's derivative filter."""
    p = loaded.problem
    flt = DerivativeFilter(method="butterworth", cutoff_hz=p.pipeline.derivative_filter.cutoff_hz)
    driver = driver_limits(loaded)
    peaks = [x for x in (p.sizing.current_limit_a, driver.peak_current) if x is not None and math.isfinite(x)]
    cont = driver.continuous_current
    common = dict(supply_voltage=driver.max_output_voltage, current_limit=min(peaks) if peaks else None,
                  continuous_current_limit=cont if math.isfinite(cont) else None,
                  ambient_temperature=p.sizing.ambient_temperature_c, derivative_filter=flt)
    if paper_model:
        return SizingOptions.paper(**common)
    reserve = VOLTAGE_RESERVE if p.sizing.voltage_reserve is None else p.sizing.voltage_reserve
    growth = VOLTAGE_RESERVE_GROWTH if p.sizing.voltage_reserve_growth is None else p.sizing.voltage_reserve_growth
    return SizingOptions(efficiency_model="plant", voltage_reserve=reserve, voltage_reserve_growth=growth, **common)


def with_unit(biped: BipedModel, catalog: Catalog, motor: str, gearhead: str, n_p: dict[str, float]) -> BipedModel:
    """The biped with one catalog motor-gear unit on every joint, n_p per group, springs kept.

    The robot model stays the problem's, so a robot whose link masses carry the units' masses
    (``actuator_mount``) is refused: a candidate judged here on the problem's masses would get
    another verdict than the same unit in ``run`` or ``optimize``.
    """
    refuse_unit_masses(biped)
    m = motor_from_catalog(catalog.motor(motor))
    g = gearhead_from_catalog(catalog.gearhead(gearhead))
    units = []
    for group, old in zip(biped.groups, biped.units):
        tr = old.transmission
        units.append(ActuationUnit(m, g, ElasticTransmission(lever_ratio=float(n_p[group]), stiffness=tr.stiffness,
                                                             damping=tr.damping, kind=tr.kind,
                                                             pull_direction=tr.pull_direction)))
    return dataclasses.replace(biped, units=tuple(units))


def refuse_unit_masses(biped: BipedModel) -> None:
    """Raise a :class:`~biped_ocp.errors.UserError` where the robot declares actuator mounts (see :func:`with_unit`)."""
    from biped_ocp.errors import UserError

    mounted = [j.name for j in biped.robot.description.joints if j.actuator_mount is not None]
    if mounted:
        raise UserError(f"robot {biped.robot.description.name}: joints {', '.join(mounted)} declare actuator_mount (the "
                        "units' masses enter its dynamics); the sizing screen, size's confirmations, compare and unit "
                        "sweeps judge candidate units on the problem's own link masses, so they refuse such a robot: "
                        "size with a robot file without mounts (e.g. problems/robots/biobiped1.yaml), and run or "
                        "optimize the chosen unit on the mounted robot")


def confirm_units(
    loaded: LoadedProblem,
    biped: BipedModel,
    catalog: Catalog,
    units: list[UnitSummary],
    count: int,
    screen_result: SizingResult,
) -> list[Confirmation]:
    """Re-simulate steps 2-3 with each of the first ``count`` feasible units on every joint and check
    every limit of the screen on the trajectory (:mod:`biped_ocp.sizing.confirm`).

    The runs are independent: with more than one CPU they run in forked worker processes (one per
    CPU, ``BIPED_OCP_SIZING_WORKERS`` overrides, 0 or 1: here), which inherit the compiled model.
    """
    return Confirmations(loaded, biped, catalog, units, count, screen_result).collect()


class Confirmations:
    """:func:`confirm_units` in two halves: the worker processes start confirming at construction,
    :meth:`collect` waits for them, so that the caller can work meanwhile (without workers,
    :meth:`collect` runs them here). Use it as a context manager: leaving it early stops the workers.
    """

    def __init__(self, loaded: LoadedProblem, biped: BipedModel, catalog: Catalog, units: list[UnitSummary],
                 count: int, screen_result: SizingResult) -> None:
        chosen = [u for u in units if u.feasible][:count]
        _CONFIRM_JOB.update(loaded=loaded, biped=biped, catalog=catalog, units=chosen, screen=screen_result)
        self._count = len(chosen)
        self._pool = workers.forked_pool(self._count, "BIPED_OCP_SIZING_WORKERS", quiet=True)
        self._pending = [self._pool.apply_async(_confirm, (k,)) for k in range(self._count)] if self._pool else []
        self._done = False

    def collect(self) -> list[Confirmation]:
        """The confirmations, in the units' order (progress: one line per confirmation)."""
        failed = True
        try:
            label = "step-3 confirmation of the best units"
            if self._pool is None:
                out = [_confirm(k) for k in _progress.track(range(self._count), label)]
            else:
                out = [workers.result(self._pool, job)
                       for job in _progress.track(self._pending, label)]
            failed = False
        finally:
            self._close(failed)
        return out

    def _close(self, failed: bool) -> None:
        if not self._done:
            self._done = True
            workers.close(self._pool, failed)
            _CONFIRM_JOB.clear()

    def __enter__(self) -> Confirmations:
        return self

    def __exit__(self, *exc: object) -> None:
        self._close(failed=exc[0] is not None)


#: What the confirmation workers run from (set before the fork; only the unit's index is sent).
_CONFIRM_JOB: dict = {}


def _confirm(k: int) -> Confirmation:
    """Step 2-3 run of unit ``k`` of :data:`_CONFIRM_JOB` and every limit checked on it."""
    from biped_ocp.pipeline.run import run_pipeline

    job = _CONFIRM_JOB
    loaded, catalog, unit, screen_result = job["loaded"], job["catalog"], job["units"][k], job["screen"]
    candidate = with_unit(job["biped"], catalog, unit.motor, unit.gearhead, dict(unit.n_p))
    res = run_pipeline(loaded, candidate)
    status, _ = simulation_status(res, loaded.problem.checks)
    verdict = step3_verdict(loaded, res, candidate, catalog, (catalog.motor(unit.motor), catalog.gearhead(unit.gearhead)),
                            unit.n_p)
    return step3_summary(
        res,
        candidate,
        status=status,
        motor=unit.motor,
        gearhead=unit.gearhead,
        n_p=dict(unit.n_p),
        screen_margin=unit.margin,
        screen_binding=unit.binding,
        confirmed=status == "ok" and verdict.feasible,
        screen_utilization=screen_utilization(screen_result, unit),
        step3_utilization=verdict.utilization(),
        step3_margin=verdict.margin,
        step3_binding=verdict.binding,
        supply=trajectory_supply(res, candidate),
        step3=verdict,
    )


def problem_unit_check(loaded: LoadedProblem, biped: BipedModel, result: PipelineResult,
                       catalog: Catalog) -> ProblemUnitCheck | None:
    """Screen the problem's own unit at its n_p and set the verdict per joint against step 3.

    Explicit (Table I) parameters are screened as the catalog's reference drive with the paper's
    model (no efficiency or friction), catalog keys as themselves with the problem's model.
    """
    acts = loaded.problem.actuators.joints
    keyed = all(isinstance(a.motor, str) and isinstance(a.gearhead, str) for a in acts.values())
    if keyed:
        motor = catalog.motor(next(iter(acts.values())).motor)
        gear = catalog.gearhead(next(iter(acts.values())).gearhead)
        options = sizing_options(loaded)
    else:
        ref = catalog.reference_drive
        if ref is None:
            return None
        motor, gear = ref
        options = sizing_options(loaded, paper_model=True)
    demands = sources.problem_demands(result, biped, loaded.problem)
    n_p = {g: acts[g].lever_ratio for g in acts}
    res = screen(demands, catalog.subset([motor]), {g: [n_p[g]] for g in n_p}, options)
    step3 = step3_summary(result, biped)
    # catalog keys: the problem's own ratings, the verdict `run` gives; Table I parameters: the ratings of
    # the reference drive they were screened as
    judged = step3_verdict(loaded, result, biped, catalog, None if keyed else (motor, gear), n_p)
    util3 = judged.utilization()
    rows = []
    joint_of = demand_joints(biped)
    for d in demands:
        row = res.candidate(res.find(d.name, motor.key, gear.key, n_p[d.name]))
        joint = joint_of[d.name]
        sat = step3.time_at_voltage_limit_pct[joint]
        util = row["util_supply_voltage"]
        step3_ratio = util3[d.name]["supply_voltage"]
        screen_says = util > 1.0
        agree = bool(screen_says == (step3_ratio > 1.0))
        # both within 5 % of the limit: the two models differ by less than their own accuracy
        verdict = "agree" if agree else ("borderline" if abs(util - 1) < 0.05 and abs(step3_ratio - 1) < 0.05
                                         else "disagree")
        rows.append(JointVerdict(group=d.name, n_p=n_p[d.name], screen_peak_voltage_v=row["peak_voltage"],
                                 screen_voltage_utilization=row["util_supply_voltage"], screen_binding=row["binding"],
                                 screen_margin=row["margin"], screen_feasible=row["feasible"],
                                 step3_time_at_limit_pct=sat,
                                 step3_peak_voltage_cmd_v=step3.peak_abs_voltage_cmd_v[joint],
                                 agree=agree, verdict=verdict,
                                 screen_utilization={c: _number(row[f"util_{c}"]) for c in CHECKS},
                                 step3_utilization=util3[d.name]))
    return ProblemUnitCheck(motor=motor.key, gearhead=gear.key, model="catalog keys" if keyed else
                            "Table I parameters screened as the catalog reference drive with the paper's model",
                            joints=rows, step3_margin=judged.margin, step3_binding=judged.binding,
                            supply=trajectory_supply(result, biped), step3=judged)


def _number(value: Any) -> float:
    """A candidate-row value as a float (the row holds None for NaN)."""
    return math.nan if value is None else float(value)


def screen_unit_types(loaded: LoadedProblem, biped: BipedModel, result: PipelineResult, progress: bool = False
                      ) -> tuple[SizingResult, list[UnitSummary], Catalog, list]:
    """The catalog screen alone (no step-3 confirmation): every motor x compatible gearhead x n_p of the
    problem's catalog (``sizing.motor_families``) against the demands of ``result``, ranked as unit types.

    The screen judges each candidate by its demands on the problem's own robot; nothing here swaps a
    unit into the model, so a robot with actuator mounts is screened as well (the callers that simulate
    a candidate on the problem's masses refuse it: :func:`with_unit`).

    Returns
    -------
    screen : SizingResult
    units : list of UnitSummary
        The unit types, ranked by ``sizing.objective``.
    catalog : Catalog
        The problem's whole catalog.
    demands : list of JointDemand
    """
    p = loaded.problem
    catalog = load_catalog(loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)
    scope = catalog
    if p.sizing.motor_families:
        chosen = [m for fam in p.sizing.motor_families for m in catalog.filter_motors(family=fam)]
        if not chosen:
            from biped_ocp.errors import UserError

            families = sorted({m.family for m in catalog.motors})
            raise UserError(f"sizing.motor_families {p.sizing.motor_families}: no motor of these families in the "
                            f"catalog; allowed: {', '.join(families)}")
        scope = catalog.subset(chosen)
    demands = sources.problem_demands(result, biped, p)
    with _progress.stage(f"screen: {len(scope.pairs())} motor-gearhead pairs x {len(p.sizing.lever_ratios)} n_p x "
                         f"{len(demands)} joints"):
        res = screen(demands, scope, p.sizing.lever_ratios, sizing_options(loaded), progress=progress)
    with _progress.stage(f"ranking {len(res)} candidates as unit types"):
        units = summarize_units(res, p.sizing.objective)
    return res, units, catalog, demands


def run_sizing(loaded: LoadedProblem, biped: BipedModel, result: PipelineResult,
               progress: bool = False,
               meanwhile: Callable[[SizingResult, list[UnitSummary], list[list[CandidateSignals]]], object] | None = None,
               ) -> SizingOutcome:
    """Screen the catalog against the demands of ``result`` and confirm the best units.

    ``progress``: a tqdm bar over the screen's candidates; the stages report through
    :mod:`biped_ocp.progress` (silent unless a front end enabled it). ``meanwhile(screen, units,
    shortlist)``: the caller's work to do here while the worker processes confirm (``size`` starts
    its report: the figures and tables need no confirmation).
    """
    p = loaded.problem
    res, units, catalog, demands = screen_unit_types(loaded, biped, result, progress)
    # the workers confirm the best units while this process checks the problem's unit and draws up
    # the shortlist's signals (about 0.6 s of the 2-3 s the confirmations take on 2 CPUs)
    with Confirmations(loaded, biped, catalog, units, p.sizing.confirm, res) as pending:
        with _progress.stage("the problem's own unit: screen vs step 3"):
            check = problem_unit_check(loaded, biped, result, catalog)
        options = res.options
        with _progress.stage(f"signals of the {min(len(units), p.sizing.shortlist)} units of the shortlist"):
            shortlist = [unit_signals(unit, demands, catalog, options) for unit in units[:p.sizing.shortlist]]
        if meanwhile is not None:
            meanwhile(res, units, shortlist)
        confirmations = pending.collect()
    return SizingOutcome(screen=res, units=units, confirmations=confirmations, problem_unit=check, demands=demands,
                         catalog=catalog, shortlist=shortlist)
