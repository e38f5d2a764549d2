"""The Pareto front of actuator mass against the task's energy (``biped-ocp pareto``).

1. points (:func:`select_points`): the screen's unit types (one motor + gearhead on every joint, each
   joint at its n_p) whose screen margin is at least ``-pareto.screen_margin``, the best of each motor
   frame x gearhead family (:func:`biped_ocp.ocp.unit_loop.candidate_units`); where there are more than
   ``pareto.points``, that many spread evenly over the actuator mass, the lightest and the heaviest kept;
2. each point's OCP (the problem's ``ocp`` task and objective) solved with that unit on every joint,
   its ratings imposed (:func:`biped_ocp.ocp.unit_loop.solve_unit`): the model is built with the unit, so
   where the robot file has actuator mounts the unit's mass enters the dynamics (and its NLP is its own);
3. warm starts fixed in advance (:func:`warm_sources`): the point nearest in mass to the problem's own
   unit (the fixed motion's, the cold start's guess) is solved cold, every other from its neighbour
   in mass towards it (the nearest solved one on that side, cold where none solved), and cold as well
   where the warm start fails: a point's answer does not depend on the order the others ran in;
4. each optimum re-simulated open loop and judged by the one design verdict
   (:func:`biped_ocp.ocp.judge.judge_optimum`);
5. the front (:func:`front_flags`): the points whose optimized motion is found and feasible that no
   other such point beats on both axes (lighter or as light and cheaper or as cheap, better on one).

Axes: the actuator mass per robot (motors + gearheads on every actuated joint, both legs) [kg], and the
energy ``pareto.energy`` of the optimum per cycle, both legs [J].
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

from biped_ocp import progress
from biped_ocp.catalog import Catalog
from biped_ocp.ocp.outcome import OcpOutcome
from biped_ocp.ocp.unit_loop import (
    NOT_FOUND,
    OptimizedUnit,
    candidate_units,
    ocp_task,
    optimized_row,
    solve_unit,
)
from biped_ocp.results import PipelineResult
from biped_ocp.sizing.result import UnitSummary
from biped_ocp.spec.loader import LoadedProblem

#: A point's place: on the front, beaten by a front point, judged infeasible, or no motion found.
FRONT, DOMINATED, INFEASIBLE = "front", "dominated", "infeasible"
#: What the energy axis is, by ``pareto.energy``.
ENERGY_NAMES = {
    "positive_work": "positive electrical work drawn from the supply per cycle, both legs (int max(U i, 0) dt)",
    "objective": "the OCP's objective per cycle (its weighted sum of terms)",
    "joule_losses": "Joule losses per cycle, both legs (int R i^2 dt)",
    "electrical_work": "net electrical work per cycle, both legs (int U i dt, regeneration counted)",
}
#: What the mass axis covers.
MASS_NAME = "actuator mass per robot: motors + gearheads on every actuated joint, both legs"


@dataclass(frozen=True)
class ParetoPoint:
    """One catalog unit on every joint with the task re-optimized for it.

    Attributes
    ----------
    unit : OptimizedUnit
        The unit, its optimum and verdict (no fixed-motion step 3: ``unit.fixed_verdict`` is None).
    mass_kg : float
        Actuator mass per robot, motors + gearheads on every actuated joint, both legs [kg].
    model_mass_kg : float
        The robot's total mass in the model the OCP was solved on [kg] (with actuator mounts it carries
        the unit's mass).
    energy_j : float
        The energy axis (``pareto.energy``) at the optimum, per cycle [J] (NaN without a solved optimum).
    objective : float
        The OCP's objective at the optimum [problem units].
    source : str
        The point solved cold or the label of the point whose optimum started it.
    place : str
        :data:`FRONT`, :data:`DOMINATED`, :data:`INFEASIBLE` or :data:`~biped_ocp.ocp.unit_loop.NOT_FOUND`.
    outcome : OcpOutcome or None
        The point's OCP outcome (not in :meth:`to_dict`).
    """

    unit: OptimizedUnit
    mass_kg: float
    model_mass_kg: float
    energy_j: float
    objective: float
    source: str
    place: str = ""
    outcome: OcpOutcome | None = field(default=None, repr=False, compare=False)

    @property
    def label(self) -> str:
        """``motor + gearhead``."""
        return self.unit.label

    @property
    def valid(self) -> bool:
        """The optimized motion was found and every limit of the unit holds on it."""
        return self.unit.optimized_feasible

    @property
    def reason(self) -> str:
        """Why the point is off the front's candidates (empty when valid)."""
        if self.valid:
            return ""
        if self.unit.outcome == NOT_FOUND:
            return self.unit.why
        v = self.unit.verdict
        return f"the optimized motion is infeasible: {v.reason}" if v is not None else "no design verdict"

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"label": self.label, "mass_kg": self.mass_kg, "model_mass_kg": self.model_mass_kg,
                "energy_j": self.energy_j, "objective": self.objective,
                "energies_j": dict(self.outcome.metrics.energy_j) if self.outcome is not None and self.outcome.success
                else {}, "source": self.source, "place": self.place,
                "valid": self.valid, "reason": self.reason,
                "margin": self.unit.verdict.margin if self.unit.verdict is not None else None,
                "unit": self.unit.to_dict()}


@dataclass(frozen=True)
class ParetoFront:
    """Result of :func:`run_pareto`.

    Attributes
    ----------
    points : tuple of ParetoPoint
        By actuator mass, lightest first.
    energy : str
        ``pareto.energy``: what the energy axis is (:data:`ENERGY_NAMES`).
    intervals : int
        Mesh of every OCP here.
    task : dict
        What the OCP asks: cycle, flight time, clearance.
    candidates : int
        Unit types the screen passed within the margin; ``kinds`` of them distinct motor frame x family.
    kinds : int
    notes : tuple of str
    timing : dict
    """

    points: tuple[ParetoPoint, ...]
    energy: str
    intervals: int
    task: dict
    candidates: int
    kinds: int
    notes: tuple[str, ...]
    timing: dict = field(default_factory=dict)

    @property
    def front(self) -> list[ParetoPoint]:
        """The non-dominated valid points, lightest first."""
        return [p for p in self.points if p.place == FRONT]

    @property
    def valid(self) -> list[ParetoPoint]:
        """Points whose optimized motion was found and is feasible."""
        return [p for p in self.points if p.valid]

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"energy": self.energy, "energy_axis": f"{ENERGY_NAMES[self.energy]} [J]",
                "mass_axis": f"{MASS_NAME} [kg]", "intervals": self.intervals, "task": self.task,
                "candidates": self.candidates, "kinds": self.kinds, "points": [p.to_dict() for p in self.points],
                "front": [p.label for p in self.front], "valid": len(self.valid), "notes": list(self.notes),
                "timing": self.timing}


def front_flags(values: list[tuple[float, float]]) -> list[bool]:
    """Which (mass, energy) pairs no other pair dominates (lower or equal on both, lower on one).

    Equal pairs do not dominate each other: both are on the front. NaN pairs are never on it.

    Parameters
    ----------
    values : list of (float, float)
        (mass [kg], energy [J]) of the valid points.
    """
    def dominates(a: tuple[float, float], b: tuple[float, float]) -> bool:
        return a[0] <= b[0] and a[1] <= b[1] and (a[0] < b[0] or a[1] < b[1])

    finite = [all(math.isfinite(v) for v in pair) for pair in values]
    return [ok and not any(finite[j] and dominates(values[j], pair) for j in range(len(values)) if j != i)
            for i, (pair, ok) in enumerate(zip(values, finite))]


def robot_unit_mass(unit: UnitSummary, catalog: Catalog, joints: int) -> float:
    """Motor + gearhead mass of ``unit`` on ``joints`` actuated joints (the whole robot: both legs) [kg]."""
    return float((catalog.motor(unit.motor).mass + catalog.gearhead(unit.gearhead).mass) * joints)


def select_points(units: list[UnitSummary], catalog: Catalog, count: int, margin: float, joints: int
                  ) -> tuple[list[tuple[int, UnitSummary]], int]:
    """The points: (screen rank, unit) spread over the actuator mass, lightest first; and how many motor
    frame x gearhead family kinds there were to choose from.

    Every kind's best unit (:func:`~biped_ocp.ocp.unit_loop.candidate_units`) of known mass; with more
    than ``count``, the ones at evenly spaced places of the mass order (the lightest and the heaviest
    among them), ties in mass in the screen's order.
    """
    kinds = [(r, u) for r, u in candidate_units(units, catalog, len(units), margin)
             if math.isfinite(robot_unit_mass(u, catalog, joints))]
    kinds.sort(key=lambda ru: (robot_unit_mass(ru[1], catalog, joints), ru[0]))
    if len(kinds) <= count:
        return kinds, len(kinds)
    if count == 1:
        return [kinds[0]], len(kinds)
    picks = sorted({math.floor(k * (len(kinds) - 1) / (count - 1) + 0.5) for k in range(count)})  # halves up
    return [kinds[i] for i in picks], len(kinds)


def anchor_index(masses: list[float], own_mass: float | None) -> int:
    """The point solved cold: the one nearest in mass to the problem's own unit (None: the middle one)."""
    if own_mass is None or not math.isfinite(own_mass):
        return len(masses) // 2
    return min(range(len(masses)), key=lambda i: (abs(masses[i] - own_mass), i))


def warm_sources(n: int, anchor: int) -> list[list[int]]:
    """Per point (in mass order), the points it may start from, nearest first: its neighbours towards
    ``anchor`` (the first one solved is used; none: cold). The anchor has none."""
    return [list(range(i + 1, anchor + 1)) if i < anchor else list(range(i - 1, anchor - 1, -1)) for i in range(n)]


def solve_order(n: int, anchor: int) -> list[int]:
    """The anchor, then outwards (every point after the points it may start from)."""
    order = [anchor]
    for step in range(1, n):
        order += [i for i in (anchor - step, anchor + step) if 0 <= i < n]
    return order


def _energy(out: OcpOutcome, energy: str) -> float:
    """The energy axis of an outcome [J] (NaN without a solved optimum)."""
    if not out.success:
        return math.nan
    return float(out.solve.objective) if energy == "objective" else float(out.metrics.energy_j[energy])


def _own_mass(loaded: LoadedProblem, catalog: Catalog, joints: int) -> float | None:
    """The problem's own unit's actuator mass per robot [kg] (None: not catalog keys or mixed units)."""
    acts = loaded.problem.actuators.joints.values()
    keys = {(a.motor, a.gearhead) for a in acts}
    if len(keys) != 1 or not all(isinstance(k, str) for k in next(iter(keys))):
        return None
    motor, gear = next(iter(keys))
    return float((catalog.motor(motor).mass + catalog.gearhead(gear).mass) * joints)


def run_pareto(loaded: LoadedProblem, pipeline_result: PipelineResult, units: list[UnitSummary], catalog: Catalog,
               joints: int) -> ParetoFront:
    """Solve the problem's ``ocp`` task for the points (``pareto``), judge each and find the front.

    Parameters
    ----------
    loaded : LoadedProblem
        A problem with an ``ocp`` section.
    pipeline_result : PipelineResult
        The fixed motion (the cold start's guess).
    units : list of UnitSummary
        The screen's ranked unit types.
    catalog : Catalog
    joints : int
        Actuated joints of the robot (both legs).
    """
    t_start = _time.perf_counter()
    p = loaded.problem
    opts = p.pareto
    n = opts.intervals or p.ocp.mesh.intervals
    chosen, kinds = select_points(units, catalog, opts.points, opts.screen_margin, joints)
    passed = sum(1 for u in units if u.margin >= -opts.screen_margin)
    if not chosen:
        return ParetoFront((), opts.energy, n, ocp_task(p.ocp), passed, kinds,
                           (f"no unit type has a screen margin >= {-opts.screen_margin:+g}",), {"total_s": 0.0})
    masses = [robot_unit_mass(u, catalog, joints) for _, u in chosen]
    anchor = anchor_index(masses, _own_mass(loaded, catalog, joints))
    sources = warm_sources(len(chosen), anchor)
    outcomes: dict[int, OcpOutcome] = {}
    points: dict[int, ParetoPoint] = {}
    for k, i in enumerate(solve_order(len(chosen), anchor), 1):
        points[i] = _solve_point(loaded, chosen[i], catalog, pipeline_result, sources[i], outcomes, chosen, masses[i],
                                 f"point {k}/{len(chosen)}", i)
    ordered = [points[i] for i in range(len(chosen))]
    return ParetoFront(tuple(_placed(ordered)), opts.energy, n, ocp_task(p.ocp), passed, kinds,
                       tuple(_notes(loaded, n, passed, kinds, chosen, anchor)),
                       {"total_s": _time.perf_counter() - t_start})


def _solve_point(loaded: LoadedProblem, ranked: tuple[int, UnitSummary], catalog: Catalog,
                 pipeline_result: PipelineResult, candidates: list[int], outcomes: dict[int, OcpOutcome],
                 chosen: list[tuple[int, UnitSummary]], mass_kg: float, step: str, index: int) -> ParetoPoint:
    """One point: its OCP from its first solved source (or cold), its row and its axes."""
    rank, unit = ranked
    src = next((j for j in candidates if j in outcomes and outcomes[j].success), None)
    label = None if src is None else f"the optimum of {chosen[src][1].motor} + {chosen[src][1].gearhead}"
    with progress.stage(f"{step}: {unit.motor} + {unit.gearhead}, {mass_kg:.3f} kg "
                        f"({'cold' if label is None else 'warm from ' + label[len('the optimum of '):]})"):
        out, model = solve_unit(loaded, unit, loaded.problem.pareto.intervals, pipeline_result,
                                None if src is None else outcomes[src], label or "")
    outcomes[index] = out
    row = optimized_row(rank, unit, catalog, None, out, warm=label)
    energy = loaded.problem.pareto.energy
    progress.note(f"  {row.outcome}" + (f", design {row.verdict.status}" if row.verdict is not None else "")
                  + (f", {energy} {_energy(out, energy):.4g} J" if out.success else "")
                  + (f" ({row.why})" if row.why else ""))
    return ParetoPoint(unit=row, mass_kg=mass_kg, model_mass_kg=float(model.mass), energy_j=_energy(out, energy),
                       objective=float(out.solve.objective) if out.success else math.nan,
                       source="cold" if label is None else label, outcome=out)


def _placed(points: list[ParetoPoint]) -> list[ParetoPoint]:
    """The points with their place: the front among the valid ones, the others by why."""
    from dataclasses import replace

    valid = [p for p in points if p.valid]
    flags = dict(zip(map(id, valid), front_flags([(p.mass_kg, p.energy_j) for p in valid])))
    out = []
    for p in points:
        if p.valid:
            place = FRONT if flags[id(p)] else DOMINATED
        else:
            place = NOT_FOUND if p.unit.outcome == NOT_FOUND else INFEASIBLE
        out.append(replace(p, place=place))
    return out


def _notes(loaded: LoadedProblem, n: int, passed: int, kinds: int, chosen: list, anchor: int) -> list[str]:
    """What was solved, in words."""
    opts = loaded.problem.pareto
    a = chosen[anchor][1]
    return [f"every point's OCP as `optimize` solves the problem with that unit on every joint: {n} intervals, "
            "its ratings imposed, its open-loop re-simulation judged by the unit's limits",
            f"candidates: unit types with a screen margin >= {-opts.screen_margin:+g} ({passed} passed), the best of "
            f"each motor frame x gearhead family ({kinds}), {len(chosen)} spread over the actuator mass",
            f"{a.motor} + {a.gearhead} (nearest in mass to the problem's own unit) solved cold; every other from "
            "its neighbour in mass towards it (the nearest solved one), cold as well where that fails",
            f"mass axis: {MASS_NAME}; energy axis: {ENERGY_NAMES[opts.energy]}, at the optimum's collocation points"]
