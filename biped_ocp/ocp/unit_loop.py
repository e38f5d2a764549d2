"""The OCP in the loop of sizing: the screen's units, each with the motion re-optimized for it.

``biped-ocp size --ocp`` (the problem's ``sizing.ocp``), after the screen and the step-3 confirmations:

1. candidates (:func:`candidate_units`): the screen's unit types (one unit on every joint, each joint
   at its best n_p) whose screen margin is at least ``-sizing.ocp.screen_margin``, the best of each
   motor frame x gearhead family in the screen's order, the first ``sizing.ocp.units``;
2. one NLP, built for the first candidate (its plant parameters and ratings); every other candidate
   enters through the plant's parameter vector and :meth:`PeriodicOcp.set_ratings` (no rebuild);
3. the first candidate solved cold (the pipeline's guess through the problem's continuation, on one
   mesh), every other warm-started from that optimum (one source for all: a unit's result does not
   depend on the order of the others), and cold where the warm start fails;
4. each optimum re-simulated open loop and judged by the one design verdict
   (:func:`biped_ocp.ocp.judge.judge_optimum`), as any simulated trajectory is.

The task is the problem's ``ocp`` section (its flight time, clearance and cycle); the fixed motion's
own task (step 1 of the pipeline: the reference on the stiff robot) is measured beside it
(:func:`fixed_motion_task`), so both sides of the comparison are stated. An OCP that does not solve
reads "no feasible motion found", not "infeasible".
"""

from __future__ import annotations

import math
import re
import time as _time
from dataclasses import dataclass, field

import numpy as np

from biped_ocp import progress
from biped_ocp.catalog import Catalog
from biped_ocp.limits.problem import problem_ratings
from biped_ocp.model.biped import BipedModel
from biped_ocp.ocp.judge import judge_optimum
from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.running import ocp_class
from biped_ocp.ocp.shortlist import cold_solve
from biped_ocp.ocp.solution import extract
from biped_ocp.results import DesignVerdict, PipelineResult
from biped_ocp.sizing.job import with_unit
from biped_ocp.sizing.result import UnitSummary
from biped_ocp.spec.loader import LoadedProblem

#: What a unit's optimized motion gives: a solved, plausible optimum judged feasible or infeasible;
#: or no feasible motion found (the OCP did not solve, or its optimum's re-simulation departs).
FOUND, NOT_FOUND = "motion found", "no feasible motion found"


@dataclass(frozen=True)
class OptimizedUnit:
    """One catalog unit with the motion re-optimized for it.

    Attributes
    ----------
    motor, gearhead : str
        Catalog keys.
    frame, family : str
        Motor frame (family and size, e.g. ``RE30``) and gearhead family.
    n_p : dict of str -> float
        The screen's lever ratio per joint group [1].
    mass_per_leg_kg : float
        Motor + gearhead mass of the units of one leg (the screen's figure) [kg].
    screen_rank : int
        1-based rank among the screen's unit types (the problem's ``sizing.objective``).
    screen_margin : float
        The screen's margin on the fixed motion [1] (1 - the largest utilization).
    screen_binding : str
    fixed_verdict : DesignVerdict or None
        The step-3 verdict of the fixed motion where ``size`` confirmed this unit (None: not confirmed).
    outcome : str
        :data:`FOUND` or :data:`NOT_FOUND`.
    ocp_status : str
        IPOPT's status of the solve reported.
    start : str
        ``cold``, ``warm`` (from the first unit's optimum) or ``cold after a failed warm start``.
    objective : float
        The OCP's objective [problem units, J for the energy objectives].
    iterations : int
    wall_s : float
        Solve wall time [s] (every solve of the unit).
    peak_voltage_v : float
        Largest |U| at the optimum's collocation points [V].
    resimulation_ok : bool
        The open-loop re-simulation holds the optimum within the problem's tolerances.
    verdict : DesignVerdict or None
        The design verdict of the optimized motion (its re-simulation); None when no motion was found.
    why : str
        Why no motion was found (empty otherwise).
    """

    motor: str
    gearhead: str
    frame: str
    family: str
    n_p: dict
    mass_per_leg_kg: float
    screen_rank: int
    screen_margin: float
    screen_binding: str
    fixed_verdict: DesignVerdict | None
    outcome: str
    ocp_status: str
    start: str
    objective: float
    iterations: int
    wall_s: float
    peak_voltage_v: float
    resimulation_ok: bool
    verdict: DesignVerdict | None
    why: str = ""

    @property
    def label(self) -> str:
        """``motor + gearhead``."""
        return f"{self.motor} + {self.gearhead}"

    @property
    def optimized_feasible(self) -> bool:
        """A motion was found and every limit of the unit holds on it."""
        return self.outcome == FOUND and self.verdict is not None and self.verdict.status == "feasible"

    @property
    def fixed_feasible(self) -> bool | None:
        """The fixed motion's step-3 verdict (None: not confirmed by step 3)."""
        return None if self.fixed_verdict is None else self.fixed_verdict.status == "feasible"

    def to_dict(self) -> dict:
        """JSON-ready form."""
        def verdict(v: DesignVerdict | None) -> dict | None:
            return None if v is None else {"status": v.status, "margin": v.margin, "binding": v.binding,
                                           "reason": v.reason}
        out = {k: getattr(self, k) for k in ("motor", "gearhead", "frame", "family", "n_p", "mass_per_leg_kg", "screen_rank",
                                             "screen_margin", "screen_binding", "outcome", "ocp_status", "start",
                                             "objective", "iterations", "wall_s", "peak_voltage_v",
                                             "resimulation_ok", "why")}
        return {**out, "fixed_motion": verdict(self.fixed_verdict), "optimized_motion": verdict(self.verdict)}


@dataclass(frozen=True)
class UnitLoop:
    """Result of :func:`optimize_units`.

    Attributes
    ----------
    units : tuple of OptimizedUnit
        In the screen's order.
    intervals : int
        Mesh of every OCP here.
    task : dict
        What the OCP asks (from the problem's ``ocp`` section): cycle, flight time, clearance.
    fixed_task : dict
        What the fixed motion does (step 1, the reference on the stiff robot): cycle, longest flight per
        cycle, clearance at mid-flight.
    candidates : int
        Unit types the screen passed within the margin (before one per frame x family was kept).
    notes : tuple of str
    timing : dict
    """

    units: tuple[OptimizedUnit, ...]
    intervals: int
    task: dict
    fixed_task: dict
    candidates: int
    notes: tuple[str, ...]
    timing: dict = field(default_factory=dict)

    def only_optimized(self) -> list[OptimizedUnit]:
        """Units feasible with the optimized motion that the fixed motion's step 3 judged infeasible."""
        return [u for u in self.units if u.optimized_feasible and u.fixed_feasible is False]

    def only_fixed(self) -> list[OptimizedUnit]:
        """Units feasible on the fixed motion (step 3) for which no feasible optimized motion was found."""
        return [u for u in self.units if u.fixed_feasible and not u.optimized_feasible]

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"intervals": self.intervals, "task": self.task, "fixed_task": self.fixed_task,
                "candidates": self.candidates, "units": [u.to_dict() for u in self.units],
                "only_optimized": [u.label for u in self.only_optimized()],
                "only_fixed": [u.label for u in self.only_fixed()], "notes": list(self.notes), "timing": self.timing}


def motor_frame(key: str) -> str:
    """The motor frame of a catalog key: its family and size, the key's first part (``RE30_60W_24V_310007``
    -> ``RE30``)."""
    return re.split(r"_", key, maxsplit=1)[0]


def candidate_units(units: list[UnitSummary], catalog: Catalog, count: int, margin: float) -> list[tuple[int, UnitSummary]]:
    """(screen rank, unit) of the best unit of each motor frame x gearhead family with a screen margin of at
    least ``-margin``, in the screen's order, the first ``count``."""
    seen, out = set(), []
    for rank, u in enumerate(units, 1):
        if not (u.margin >= -margin) or not all(math.isfinite(float(v)) for v in u.n_p.values()):
            continue
        kind = (motor_frame(u.motor), catalog.gearhead(u.gearhead).family)
        if kind in seen:
            continue
        seen.add(kind)
        out.append((rank, u))
        if len(out) == count:
            break
    return out


def fixed_motion_task(result: PipelineResult, biped: BipedModel, cycle_s: float) -> dict:
    """The task the fixed motion performs on the stiff robot (step 1) over its last cycle: the longest
    flight (every contact point above the ground) [s] and the lowest contact point at its middle [m]."""
    stiff = result.stiff
    t = stiff.time
    cols = list(stiff.columns["skeleton_z"])
    feet = [cols.index(c) for c in cols if c.startswith(("heel", "toe"))]
    last = t >= t[-1] - cycle_s - 1e-9
    z = stiff["skeleton_z"][last][:, feet]
    air = np.all(z > 0.0, axis=1)
    best = (0.0, 0.0)
    idx = np.flatnonzero(air)
    for run in (np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if idx.size else []):
        dt = float(t[last][run[-1]] - t[last][run[0]])
        if dt > best[0]:
            best = (dt, float(z[run[len(run) // 2]].min()))
    return {"cycle_s": float(cycle_s), "flight_s": best[0], "clearance_m": best[1]}


def ocp_task(spec) -> dict:
    """What the ``ocp`` section asks: cycle (fixed or bounds), minimum flight, minimum clearance."""
    c, cyc = spec.constraints, spec.cycle
    return {"cycle_s": cyc.duration_s if cyc.duration_s is not None else [cyc.min_s, cyc.max_s],
            "flight_s": c.flight_time.min_s if c.flight_time.enabled else None,
            "clearance_m": c.clearance.min_m if c.clearance.enabled else None}


def _loop_spec(spec, intervals: int):
    """The ``ocp`` section on one mesh of ``intervals`` (continuation stages on it too), no design."""
    return spec.model_copy(update={
        "design": None, "mesh": spec.mesh.model_copy(update={"intervals": intervals}),
        "continuation": [st.model_copy(update={"intervals": None, "symmetry": None, "transcription": None})
                         for st in spec.continuation]})


@dataclass
class _Unit:
    """A candidate's model, parameters and ratings."""

    rank: int
    summary: UnitSummary
    biped: BipedModel
    p_value: np.ndarray
    ratings: object


def _prepare(loaded: LoadedProblem, biped: BipedModel, catalog: Catalog, ranked: list, plant) -> list[_Unit]:
    out = []
    for rank, u in ranked:
        n_p = {g: float(u.n_p[g]) for g in dict.fromkeys(biped.groups)}
        model = with_unit(biped, catalog, u.motor, u.gearhead, n_p)
        ratings = problem_ratings(loaded, model, catalog, (catalog.motor(u.motor), catalog.gearhead(u.gearhead)), n_p)
        out.append(_Unit(rank, u, model, plant.p_value(units=model.units), ratings))
    return out


def _solve_unit(ocp: PeriodicOcp, unit: _Unit, first: SolveResult | None, pipeline_result: PipelineResult,
                cycle_s: float) -> tuple[SolveResult, str, float, int]:
    """(solve, how it was started, wall time [s], iterations) of one unit: warm from ``first`` (the first
    unit's optimum) where there is one, cold (the problem's continuation) otherwise or if that fails."""
    ocp.use_unit(unit.biped, unit.ratings)
    wall, iters, start = 0.0, 0, "cold"
    if first is not None:
        res = ocp.solve(first)
        if res.success:
            return res, "warm", res.timing["solve"], res.iterations
        wall, iters, start = res.timing["solve"], res.iterations, "cold after a failed warm start"
    res, w, i = cold_solve(ocp, pipeline_result, cycle_s, unit.p_value)
    return res, start, wall + w, iters + i


def _judge(ocp: PeriodicOcp, loaded: LoadedProblem, unit: _Unit, res: SolveResult) -> tuple:
    """(resimulation ok, verdict, peak |U|, why) of a unit's solve."""
    from biped_ocp.ocp.run import resimulate_optimum

    if not res.success:
        return False, None, math.nan, f"the OCP did not solve ({res.status})"
    points, nodes, _ = extract(ocp, res, unit.p_value)
    peak = float(np.max(np.abs(points["voltage"])))
    rs, _, _, _ = resimulate_optimum(ocp, unit.biped, loaded, nodes, points, unit.p_value, closed=False)
    verdict = judge_optimum(ocp.plant, rs, unit.p_value, unit.ratings)
    if not rs.within_tolerance:
        return False, verdict, peak, "the optimum's open-loop re-simulation departs from it: " + rs.line()
    return True, verdict, peak, ""


def optimize_units(loaded: LoadedProblem, biped: BipedModel, pipeline_result: PipelineResult,
                   units: list[UnitSummary], catalog: Catalog,
                   fixed: dict[tuple[str, str], DesignVerdict] | None = None) -> UnitLoop:
    """Re-optimize the problem's ``ocp`` task for the screen's candidates (``sizing.ocp``) and judge each.

    Parameters
    ----------
    loaded : LoadedProblem
        A problem with an ``ocp`` section and ``sizing.ocp``.
    biped : BipedModel
        The problem's model (its plant's structure serves every unit).
    pipeline_result : PipelineResult
        The fixed motion (the cold start's guess and the fixed-motion task).
    units : list of UnitSummary
        The screen's ranked unit types.
    catalog : Catalog
    fixed : dict, optional
        (motor, gearhead) -> the step-3 design verdict of the fixed motion (the confirmed units).
    """
    t_start = _time.perf_counter()
    p = loaded.problem
    opts = p.sizing.ocp
    n = opts.intervals or p.ocp.mesh.intervals
    spec = _loop_spec(p.ocp, n)
    cycle_s = float(p.reference.cycle_s)
    ranked = candidate_units(units, catalog, opts.units, opts.screen_margin)
    passed = sum(1 for u in units if u.margin >= -opts.screen_margin)
    task, fixed_task = ocp_task(spec), fixed_motion_task(pipeline_result, biped, cycle_s)
    notes = [f"every OCP on {n} intervals (the problem's mesh: {p.ocp.mesh.intervals}), its ratings imposed",
             f"candidates: unit types with a screen margin >= {-opts.screen_margin:+g}, the best of each motor frame x "
             f"gearhead family ({passed} passed, {len(ranked)} kept)",
             "the unit enters through the plant's parameters (motor, gearhead, the screen's n_p; the problem's "
             "springs) and its ratings through the rating groups' parameters: one NLP for all"]
    if not ranked:
        return UnitLoop((), n, task, fixed_task, passed, (*notes, "no unit passed the screen within the margin"),
                        {"total_s": _time.perf_counter() - t_start})
    from biped_ocp.pipeline.run import build_reference

    reference = build_reference(loaded, biped)
    prepared = _prepare(loaded, biped, catalog, ranked, biped.plant("voltage"))
    with progress.stage(f"OCP in the loop: building the NLP ({n} intervals) for {len(prepared)} units"):
        ocp = ocp_class(spec)(prepared[0].biped, spec, reference, prepared[0].ratings)
    if not ocp.rating_groups:
        notes.append("no rating of the units is imposed (ocp.constraints.ratings is off): judged after the "
                     "re-simulation only")
    rows, first = [], None
    for k, unit in enumerate(prepared, 1):
        label = f"{unit.summary.motor} + {unit.summary.gearhead}"
        with progress.stage(f"unit {k}/{len(prepared)}: {label} ({'cold' if first is None else 'warm'})"):
            res, start, wall, iters = _solve_unit(ocp, unit, first, pipeline_result, cycle_s)
            ok, verdict, peak, why = _judge(ocp, loaded, unit, res)
        if k == 1 and res.success:
            first = res
        known = (fixed or {}).get((unit.summary.motor, unit.summary.gearhead))
        rows.append(_row(unit, catalog, known or _fixed_verdict(loaded, unit, catalog), res, start, wall, iters, ok,
                         verdict, peak, why))
    return UnitLoop(tuple(rows), n, task, fixed_task, passed, tuple(notes),
                    {"total_s": _time.perf_counter() - t_start, "setup_s": ocp.nlp.setup_time})


def _fixed_verdict(loaded: LoadedProblem, unit: _Unit, catalog: Catalog) -> DesignVerdict:
    """The fixed motion's step-3 design verdict with the unit (as ``size`` confirms one)."""
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.sizing.confirm import step3_verdict

    s = unit.summary
    with progress.stage(f"step 3 of the fixed motion with {s.motor} + {s.gearhead}"):
        res = run_pipeline(loaded, unit.biped)
    return step3_verdict(loaded, res, unit.biped, catalog, (catalog.motor(s.motor), catalog.gearhead(s.gearhead)),
                         s.n_p)


def _row(unit: _Unit, catalog: Catalog, fixed: DesignVerdict | None, res: SolveResult, start: str, wall: float,
         iters: int, ok: bool, verdict: DesignVerdict | None, peak: float, why: str) -> OptimizedUnit:
    s = unit.summary
    found = res.success and ok
    return OptimizedUnit(
        motor=s.motor, gearhead=s.gearhead, frame=motor_frame(s.motor), family=catalog.gearhead(s.gearhead).family,
        n_p={g: float(v) for g, v in s.n_p.items()}, mass_per_leg_kg=float(s.mass), screen_rank=unit.rank,
        screen_margin=float(s.margin), screen_binding=s.binding, fixed_verdict=fixed,
        outcome=FOUND if found else NOT_FOUND, ocp_status=res.status, start=start, objective=float(res.objective),
        iterations=int(iters), wall_s=float(wall), peak_voltage_v=peak, resimulation_ok=ok,
        verdict=verdict if found else None, why=why)
