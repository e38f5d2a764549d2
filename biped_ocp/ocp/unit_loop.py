"""The OCP in the loop of sizing: the screen's units, each with the motion re-optimized for it.

``biped-ocp size --ocp`` (the problem's ``sizing.ocp``), after the screen and the step-3 confirmations:

1. candidates (:func:`candidate_units`): the screen's unit types (one unit on every joint, each joint
   at its best n_p) whose screen margin is at least ``-sizing.ocp.screen_margin``, the best of each
   motor frame x gearhead family in the screen's order, the first ``sizing.ocp.units``;
2. each candidate's OCP solved as ``optimize`` solves the problem with that unit on every joint
   (:func:`biped_ocp.ocp.run.solve_ocp`): the first cold (the pipeline's guess through the problem's
   continuation and starts), every other from the first unit's optimum (one source for all: a unit's
   result does not depend on the order of the others), and cold as well where that fails; the
   transcription store keys by the NLP's structure, so every unit runs on the NLP built for the first
   (its plant parameters and ratings change, :meth:`PeriodicOcp.use_unit`);
3. (the fixed motion's step 3 with the unit, where ``size`` did not confirm it already);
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
from dataclasses import dataclass, field, replace

import numpy as np

from biped_ocp import progress
from biped_ocp.catalog import Catalog
from biped_ocp.model.biped import BipedModel
from biped_ocp.ocp.outcome import OcpOutcome
from biped_ocp.results import DesignVerdict, PipelineResult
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

    def ranked(self, objective: str) -> list[OptimizedUnit]:
        """The units by the optimized motion: those feasible on it first, then by ``objective`` (the
        problem's ``sizing.objective``): ``mass`` lightest first, ``energy`` the lowest OCP objective
        (the task's electrical energy), ``margin`` the largest margin; ties in the screen's order."""
        def key(u: OptimizedUnit) -> tuple:
            value = {"mass": u.mass_per_leg_kg, "energy": u.objective,
                     "margin": -(u.verdict.margin if u.verdict is not None else -math.inf)}[objective]
            return (not u.optimized_feasible, value, u.screen_rank)
        return sorted(self.units, key=key)

    def to_dict(self, objective: str = "mass") -> dict:
        """JSON-ready form (``ranked``: the labels by the optimized motion and ``objective``)."""
        return {"intervals": self.intervals, "task": self.task, "fixed_task": self.fixed_task,
                "ranked_by": objective, "ranked": [u.label for u in self.ranked(objective)],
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


def unit_problem(loaded: LoadedProblem, unit: UnitSummary, intervals: int | None = None) -> LoadedProblem:
    """The problem with ``unit`` (catalog keys, its n_p per group) on every joint, the springs kept, no
    co-design, the loop's mesh (``intervals``, default the problem's)."""
    p = loaded.problem
    joints = {g: j.model_copy(update={"motor": unit.motor, "gearhead": unit.gearhead,
                                      "lever_ratio": float(unit.n_p[g])})
              for g, j in p.actuators.joints.items()}
    ocp = p.ocp.model_copy(update={"design": None})
    if intervals is not None:
        ocp = ocp.model_copy(update={"mesh": ocp.mesh.model_copy(update={"intervals": intervals})})
    problem = p.model_copy(update={"actuators": p.actuators.model_copy(update={"joints": joints}), "ocp": ocp})
    return replace(loaded, problem=problem)


#: How the loop names its warm start (the first unit's optimum).
FIRST_UNIT = "the first unit's optimum"


def solve_unit(loaded: LoadedProblem, unit: UnitSummary, intervals: int | None, pipeline_result: PipelineResult,
               source: OcpOutcome | None, source_label: str = FIRST_UNIT) -> tuple[OcpOutcome, BipedModel]:
    """The unit's OCP through :func:`biped_ocp.ocp.run.solve_ocp`, as ``optimize`` solves a problem: cold
    (the problem's continuation and starts) without ``source``, else from that optimum (``source_label``
    names it) and cold where that fails; re-simulated and judged there.

    The model is built from the problem with the unit on every joint (:func:`unit_problem`), so where the
    robot file has actuator mounts the unit's mass enters its dynamics."""
    from biped_ocp.model.biped import build_biped
    from biped_ocp.ocp.run import solve_ocp

    mine = unit_problem(loaded, unit, intervals)
    biped = build_biped(mine.problem, mine.base_dir)
    warm = None if source is None else (dict(source.solve.values), source_label)
    return solve_ocp(mine, biped, pipeline_result, warm=warm), biped


def optimize_units(loaded: LoadedProblem, biped: BipedModel, pipeline_result: PipelineResult,
                   units: list[UnitSummary], catalog: Catalog,
                   fixed: dict[tuple[str, str], DesignVerdict] | None = None) -> UnitLoop:
    """Re-optimize the problem's ``ocp`` task for the screen's candidates (``sizing.ocp``) and judge each.

    Parameters
    ----------
    loaded : LoadedProblem
        A problem with an ``ocp`` section and ``sizing.ocp``.
    biped : BipedModel
        The problem's model (the fixed-motion task's geometry).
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
    cycle_s = float(p.reference.cycle_s)
    ranked = candidate_units(units, catalog, opts.units, opts.screen_margin)
    passed = sum(1 for u in units if u.margin >= -opts.screen_margin)
    task, fixed_task = ocp_task(p.ocp), fixed_motion_task(pipeline_result, biped, cycle_s)
    notes = [f"every unit's OCP as `optimize` solves the problem with that unit: the problem's continuation to "
             f"{n} intervals, its ratings imposed, re-simulated and judged by the same limits",
             f"candidates: unit types with a screen margin >= {-opts.screen_margin:+g}, the best of each motor frame x "
             f"gearhead family ({passed} passed, {len(ranked)} kept)",
             "the first unit solved cold; every other from the first unit's optimum on the same NLP (the unit "
             "enters through the plant's parameters and the rating groups' numbers), cold as well where that fails"]
    rows, first = [], None
    for k, (rank, unit) in enumerate(ranked, 1):
        label = f"{unit.motor} + {unit.gearhead}"
        with progress.stage(f"unit {k}/{len(ranked)}: {label} ({'cold' if first is None else 'warm'})"):
            out, model = solve_unit(loaded, unit, opts.intervals, pipeline_result, first)
        known = (fixed or {}).get((unit.motor, unit.gearhead))
        rows.append(optimized_row(rank, unit, catalog, known or _fixed_verdict(loaded, unit, model, catalog), out,
                                  warm=None if first is None else FIRST_UNIT))
        if first is None and out.success:
            first = out
    return UnitLoop(tuple(rows), n, task, fixed_task, passed, tuple(notes),
                    {"total_s": _time.perf_counter() - t_start})


def _fixed_verdict(loaded: LoadedProblem, unit: UnitSummary, model: BipedModel, catalog: Catalog) -> DesignVerdict:
    """The fixed motion's step-3 design verdict with the unit (as ``size`` confirms one)."""
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.sizing.confirm import step3_verdict

    with progress.stage(f"step 3 of the fixed motion with {unit.motor} + {unit.gearhead}"):
        res = run_pipeline(loaded, model)
    return step3_verdict(loaded, res, model, catalog, (catalog.motor(unit.motor), catalog.gearhead(unit.gearhead)),
                         unit.n_p)


def start_of(out: OcpOutcome, warm: str | None) -> str:
    """How the reported optimum was started: cold (the problem's continuation; its stored neighbour, if
    the store had one, solved beside it), from the optimum ``warm`` names (None: not warm-started), or
    cold after that failed."""
    kept = next((st for st in out.metadata.starts if st.reported), None)
    if warm is None:
        return "cold" if kept is None or kept.source.startswith("initial guess") else f"cold, best start: {kept.source}"
    if kept is not None:
        return "warm" if warm in kept.source else "cold after a failed warm start"
    return "warm"


def _why(out: OcpOutcome) -> str:
    """Why no motion was found in ``out``."""
    if not out.success:
        return f"the OCP did not solve ({out.solve.status})"
    rs = out.resimulation
    if rs is not None and not rs.within_tolerance:
        return "the optimum's open-loop re-simulation departs from it: " + rs.line()
    return f"the optimum is {out.verdict}" if out.verdict != "ok" else "no ratings to judge by"


def optimized_row(rank: int, s: UnitSummary, catalog: Catalog, fixed: DesignVerdict | None, out: OcpOutcome,
                  warm: str | None) -> OptimizedUnit:
    """The unit's row from its outcome (``warm``: the label of its warm start, None: cold)."""
    found = out.verdict == "ok" and out.design is not None
    peak = max(out.metrics.peak_voltage_v.values(), default=math.nan) if out.success else math.nan
    return OptimizedUnit(
        motor=s.motor, gearhead=s.gearhead, frame=motor_frame(s.motor), family=catalog.gearhead(s.gearhead).family,
        n_p={g: float(v) for g, v in s.n_p.items()}, mass_per_leg_kg=float(s.mass), screen_rank=rank,
        screen_margin=float(s.margin), screen_binding=s.binding, fixed_verdict=fixed,
        outcome=FOUND if found else NOT_FOUND, ocp_status=out.solve.status, start=start_of(out, warm),
        objective=float(out.solve.objective), iterations=int(sum(st.iterations for st in out.stages)),
        wall_s=float(out.timing.solve_s), peak_voltage_v=float(peak),
        resimulation_ok=out.resimulation is not None and out.resimulation.within_tolerance,
        verdict=out.design if found else None, why="" if found else _why(out))
