"""Discrete unit choice: the sizing screen's shortlist confirmed by warm-started OCPs.

:func:`ocp_shortlist`:

1. solves the problem's OCP (its own unit, springs and lever ratios; a design section is ignored)
   cold, from the pipeline's guess through the problem's contact continuation, all on one mesh of
   ``intervals`` (a coarser mesh than the problem's is allowed, and said);
2. takes the optimum's demands (joint angles and spring torques of one cycle,
   :func:`biped_ocp.sizing.sources.demands_from_trajectory`, periodic) and screens the catalog
   (every motor x compatible gearhead x the problem's ``sizing.lever_ratios``) with the problem's
   sizing options, ranked as one unit type for all joints (:func:`biped_ocp.sizing.summarize_units`);
3. solves the OCP for each of the best ``k`` feasible units in screen order, the unit entering
   through the plant's parameter vector (motor and gearhead blocks, the screen's n_p per group,
   the problem's springs; the NLP is built once), each warm-started from the previous optimum;
4. solves the first ``cold`` of them again cold (pipeline guess + continuation) for the timing
   comparison.

The plant's structure is the problem's: a catalog motor's terminal inductance is not a state here
(the problem's units have none); with L / R below 0.2 ms against 2.5 ms intervals the current is
algebraic to the mesh's resolution.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from biped_ocp import progress
from biped_ocp.catalog import Catalog, load_catalog
from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.ocp.continuation import halve_contact_step, step_iteration_cap
from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.running import initial_guess, ocp_class
from biped_ocp.ocp.solution import extract
from biped_ocp.pipeline.run import build_reference, run_pipeline
from biped_ocp.results import PipelineResult, Trajectory
from biped_ocp.sizing.job import sizing_options, with_unit
from biped_ocp.sizing.result import UnitSummary, summarize_units
from biped_ocp.sizing.screening import screen
from biped_ocp.sizing.sources import demands_from_trajectory
from biped_ocp.spec.loader import LoadedProblem


@dataclass(frozen=True)
class ShortlistRow:
    """One unit of the shortlist.

    Attributes
    ----------
    screen_rank : int
        1-based rank in the screen's order (the problem's ``sizing.objective``, feasible units).
    motor, gearhead : str
        Catalog keys.
    n_p : dict of str -> float
        The screen's lever ratio per joint group.
    mass_kg : float
        Mass of the units on all joints (screen) [kg].
    screen_margin : float
        Smallest margin over the joints (screen) [1].
    screen_binding : str
    status : str
        IPOPT status of the warm-started OCP.
    success : bool
    objective : float
        OCP objective (problem's weights) [J for the shipped energy objectives].
    iterations : int
    wall_s : float
        Solve time warm-started from the previous optimum [s].
    peak_voltage_v : float
        Largest |U| of any joint at the optimum [V].
    cold : dict or None
        The cold solve (pipeline guess + continuation): status, iterations, objective, wall_s.
    ocp_rank : int or None
        1-based rank by OCP objective among the solved units.
    mass_rank : int
        1-based rank by mass.
    """

    screen_rank: int
    motor: str
    gearhead: str
    n_p: dict
    mass_kg: float
    screen_margin: float
    screen_binding: str
    status: str
    success: bool
    objective: float
    iterations: int
    wall_s: float
    peak_voltage_v: float
    cold: dict | None = None
    ocp_rank: int | None = None
    mass_rank: int = 0

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class ShortlistOutcome:
    """Result of :func:`ocp_shortlist`.

    Attributes
    ----------
    problem_name : str
    intervals : int
        Mesh of every OCP here.
    base : dict
        The problem's own unit: cold solve status, iterations, objective, wall_s, peak voltages.
    rows : tuple of ShortlistRow
        Screen order.
    screened : int
        Candidates screened; ``feasible_units``: feasible unit types.
    feasible_units : int
    notes : tuple of str
        What this comparison assumes (mesh, inductance, limits).
    timing : dict
    """

    problem_name: str
    intervals: int
    base: dict
    rows: tuple[ShortlistRow, ...]
    screened: int
    feasible_units: int
    notes: tuple[str, ...]
    timing: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"problem": self.problem_name, "intervals": self.intervals, "base": self.base,
                "rows": [r.to_dict() for r in self.rows], "screened": self.screened,
                "feasible_units": self.feasible_units, "notes": list(self.notes), "timing": self.timing}


def _record(res: SolveResult, wall: float, ocp: PeriodicOcp) -> dict:
    u = res.values["u"]
    return {"status": res.status, "success": res.success, "iterations": res.iterations,
            "objective": res.objective, "wall_s": wall, "peak_voltage_v": float(np.max(np.abs(u)))}


def cold_solve(ocp: PeriodicOcp, pipeline_result: PipelineResult, cycle_s: float, pv: np.ndarray) -> tuple[
        SolveResult, float, int]:
    """From the pipeline's guess through the problem's contact continuation on this mesh, at parameters ``pv``,
    with the problem's step control.

    Returns the final solve, the summed wall time [s] and the summed iterations.
    """
    ocp.set_guess(initial_guess(ocp, pipeline_result, cycle_s))
    totals = {"wall": 0.0, "iterations": 0}

    def attempt(stage, warm: SolveResult | None, h: int = 0, why: str = "",
                cap: int | None = None) -> tuple[SolveResult, np.ndarray]:
        p_stage = ocp.set_stage(stage, pv)
        res = ocp.solve(warm, cap or (stage.max_iter if stage is not None else None))
        totals["wall"] += res.timing["solve"]
        totals["iterations"] += res.iterations
        return res, p_stage

    warm, warm_p = None, None
    control = ocp.spec.step_control
    for st in list(ocp.spec.continuation) + [None]:
        cap = step_iteration_cap(control, st.max_iter if st is not None else None, ocp.spec.solver.max_iter) \
            if warm is not None else None
        res, p_stage = attempt(st, warm, cap=cap)
        if warm is not None:  # a contact step on this mesh: step control (ocp.step_control)
            res, p_stage = halve_contact_step(ocp, st, warm, warm_p, res, p_stage, control, attempt, cap)
            ocp.set_stage(st, pv)
        if res.success or warm is None:
            warm, warm_p = res, p_stage
    return res, totals["wall"], totals["iterations"]


def optimum_demands(ocp: PeriodicOcp, res: SolveResult, pv: np.ndarray, biped: BipedModel) -> list:
    """The screen's joint demands from an OCP optimum: q and the spring torque over one cycle (periodic)."""
    points, nodes, metrics = extract(ocp, res, pv)
    t = np.concatenate([[0.0], points.time])
    q = np.vstack([points["q"][-1:], points["q"]])  # x(0) = x(T): the point at T stands for t = 0
    tau = np.vstack([points["spring_torque"][-1:], points["spring_torque"]])
    traj = Trajectory(t, {"q": q, "tau_el": tau}, {"q": points.columns["q"], "tau_el": points.columns["spring_torque"]})
    return demands_from_trajectory(traj, biped, "tau_el", period_s=metrics.cycle_time_s)


def _unit_parameters(ocp: PeriodicOcp, biped: BipedModel, catalog: Catalog, unit: UnitSummary) -> np.ndarray:
    groups = dict.fromkeys(biped.groups)
    n_p = {g: float(unit.n_p[g]) for g in groups}
    model = with_unit(biped, catalog, unit.motor, unit.gearhead, n_p)
    return ocp.plant.p_value(units=model.units)


def ocp_shortlist(loaded: LoadedProblem, k: int = 10, intervals: int | None = None, cold: int = 1,
                  biped: BipedModel | None = None, pipeline_result: PipelineResult | None = None) -> ShortlistOutcome:
    """Screen the catalog on the OCP optimum's demands and solve the OCP for the best ``k`` feasible units.

    Parameters
    ----------
    loaded : LoadedProblem
        A problem with an ``ocp`` section (a ``design`` section is ignored: the problem's own K, n_p).
    k : int
        Units of the shortlist (the best feasible ones by the problem's ``sizing.objective``).
    intervals : int, optional
        Mesh of every OCP here (default the problem's).
    cold : int
        How many of the shortlisted units are also solved cold, for the timing comparison.
    """
    t_start = _time.perf_counter()
    p = loaded.problem
    spec = p.ocp.model_copy(update={"design": None})
    n = intervals or spec.mesh.intervals
    spec = spec.model_copy(update={"mesh": spec.mesh.model_copy(update={"intervals": n}),
                                   "continuation": [st.model_copy(update={"intervals": None, "symmetry": None,
                                                                          "transcription": None})
                                                    for st in spec.continuation]})
    biped = biped or build_biped(p, loaded.base_dir)
    reference = build_reference(loaded, biped)
    if pipeline_result is None:
        pipeline_result = run_pipeline(loaded, biped, reference)
    ocp = ocp_class(spec)(biped, spec, reference, None)  # one NLP for every unit: no unit's ratings imposed
    pv_own = ocp.plant.p_value()
    with progress.stage(f"OCP with the problem's own unit, cold ({n} intervals, continuation)"):
        base, wall, iters = cold_solve(ocp, pipeline_result, p.reference.cycle_s, pv_own)
    base_rec = {**_record(base, wall, ocp), "iterations": iters, "setup_s": ocp.nlp.setup_time}
    timing = {"base_s": wall}
    if not base.success:
        return ShortlistOutcome(p.name, n, base_rec, (), 0, 0, ("the problem's own OCP did not solve: no demands",),
                                timing)
    demands = optimum_demands(ocp, base, pv_own, biped)
    catalog = load_catalog(loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)
    if p.sizing.motor_families:
        catalog = catalog.subset([m for fam in p.sizing.motor_families for m in catalog.filter_motors(family=fam)])
    t0 = _time.perf_counter()
    with progress.stage(f"screen on the OCP optimum's demands: {len(catalog.pairs())} pairs x "
                        f"{len(p.sizing.lever_ratios)} n_p"):
        result = screen(demands, catalog, p.sizing.lever_ratios, sizing_options(loaded))
        units = summarize_units(result, p.sizing.objective)
    timing["screen_s"] = _time.perf_counter() - t0
    feasible = [u for u in units if u.feasible]
    chosen = feasible[:k]
    rows, prev = [], base
    for rank, unit in enumerate(chosen, 1):
        pv = _unit_parameters(ocp, biped, catalog, unit)
        ocp.nlp.set_parameter("p", pv)
        with progress.stage(f"unit {rank}/{len(chosen)}: {unit.motor} + {unit.gearhead}, warm-started"):
            res = ocp.solve(prev)
        rec = _record(res, res.timing["solve"], ocp)
        rows.append(dict(screen_rank=rank, motor=unit.motor, gearhead=unit.gearhead,
                         n_p={g: float(v) for g, v in unit.n_p.items()}, mass_kg=float(unit.mass),
                         screen_margin=float(unit.margin), screen_binding=unit.binding, status=rec["status"],
                         success=rec["success"], objective=rec["objective"], iterations=rec["iterations"],
                         wall_s=rec["wall_s"], peak_voltage_v=rec["peak_voltage_v"], cold=None))
        if res.success:
            prev = res
    for row, unit in list(zip(rows, chosen))[:cold]:
        pv = _unit_parameters(ocp, biped, catalog, unit)
        with progress.stage(f"unit {row['screen_rank']}: {unit.motor} + {unit.gearhead}, cold"):
            res, wall, iters = cold_solve(ocp, pipeline_result, p.reference.cycle_s, pv)
        row["cold"] = {**_record(res, wall, ocp), "iterations": iters}
    solved = sorted((r for r in rows if r["success"]), key=lambda r: r["objective"])
    by_obj = {id(r): i + 1 for i, r in enumerate(solved)}
    by_mass = {id(r): i + 1 for i, r in enumerate(sorted(rows, key=lambda r: (math.isnan(r["mass_kg"]), r["mass_kg"])))}
    out_rows = tuple(ShortlistRow(**r, ocp_rank=by_obj.get(id(r)), mass_rank=by_mass[id(r)]) for r in rows)
    notes = (f"every OCP on {n} intervals (the problem's mesh: {p.ocp.mesh.intervals})",
             "the unit enters through the plant's parameter vector: motor and gearhead blocks, the screen's n_p per "
             "group, the problem's springs; the catalog motors' inductance is not a state (the problem's plant has none)",
             "the units' ratings are not imposed on these OCPs (one NLP, the unit a parameter): the screen judges "
             "them on the optimum's demands",
             f"screen objective {p.sizing.objective!r} over sizing.lever_ratios {list(p.sizing.lever_ratios)}")
    timing["total_s"] = _time.perf_counter() - t_start
    return ShortlistOutcome(p.name, n, base_rec, out_rows, len(result), len(feasible), notes, timing)
