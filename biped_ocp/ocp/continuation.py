"""The continuation of an OCP solve: its stages, the step control between them, and the starts.

A problem's ``ocp.continuation`` is a list of stages (contact values, mesh, scheme, legs), then the
problem itself. :class:`Continuation` runs that plan from the initial guess (a start), or from the
guess perturbed with a seed (the further starts of ``ocp.starts``), in this process or in forked
worker processes; :func:`best_run` picks the reported start. The transcribed problems of a
continuation are kept in a :class:`TranscribedProblems` store, so a second solve of the same problem
(another start, another stage on the same mesh, a benchmark's second call) reuses them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from biped_ocp import progress, workers
from biped_ocp.model.biped import BipedModel
from biped_ocp.model.plant import CABLE_SMOOTHING_SCALE, EFFICIENCY_SWITCH
from biped_ocp.ocp.guess import solution_guess
from biped_ocp.ocp.nlp import PROCESS_ENDED_STATUS, WALL_TIME_STATUS, SolveResult
from biped_ocp.ocp.outcome import StageReport, StageSetting, StartRecord
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.ratings import problem_unit_ratings
from biped_ocp.ocp.reduced import representative_label
from biped_ocp.ocp.running import initial_guess, ocp_class
from biped_ocp.ocp.solution import stage_peaks
from biped_ocp.ocp.transcription import make_transcription
from biped_ocp.spec.loader import LoadedProblem
from biped_ocp.spec.ocp import ContinuationStage, StepControl

#: Statuses that end a start's plan: the wall-time limit is spent, or the solver's process ended.
UNSOLVED_STATUSES = (WALL_TIME_STATUS, PROCESS_ENDED_STATUS)

#: Environment variable overriding the worker processes of a multi-start (default one per CPU, at
#: most one per start; 0 or 1: the starts run one after another in this process).
START_WORKERS_ENV = "BIPED_OCP_START_WORKERS"


# ---------------------------------------------------------------------- the store of transcribed problems
#: Fields of an actuated joint that only set the plant's parameters (and the ratings' numbers): an NLP
#: built for one unit serves another through PeriodicOcp.use_unit, unless the robot mounts the units and
#: their masses differ (the links' inertias are in the NLP: :func:`structure_key` holds them).
_UNIT_FIELDS = {"motor", "gearhead", "lever_ratio", "stiffness_nm_per_rad", "damping_nm_s_per_rad"}


def problem_key(loaded: LoadedProblem) -> str:
    """What a transcribed problem embeds (robot, actuators but their units' numbers, contact, the ocp
    section); :func:`structure_key` adds what the units shape (the plant's states, the rated limits)."""
    p = loaded.problem
    data = json.loads(p.model_dump_json(exclude={"pipeline", "report", "description", "name", "sizing"}))
    data["actuators"]["joints"] = {g: {k: v for k, v in j.items() if k not in _UNIT_FIELDS}
                                   for g, j in data["actuators"]["joints"].items()}
    return json.dumps(data, sort_keys=True) + repr((p.sizing.current_limit_a, p.sizing.ambient_temperature_c))


def structure_key(loaded: LoadedProblem, biped: BipedModel, ratings) -> str:
    """:func:`problem_key` and what the units shape in the NLP: the plant's states (a motor's inductance
    may be one), which limit is rated where (each a constraint row) and, on a robot with actuator
    mounts, the units' net masses by joint (exact, as hex floats: they are in the links' inertias, so
    units of other masses need their own NLP, units of equal mass share one)."""
    rated = () if ratings is None else tuple(
        (g, name, bool(r[name].rated), bool(r.thermal.known)) for g, r in sorted(ratings.joints.items())
        for name in r.ratings)
    masses = tuple((m.joint, m.net.hex()) for m in biped.robot.unit_masses)
    return f"{problem_key(loaded)}|{biped.plant('voltage').x.labels}|{rated}" + (f"|{masses}" if masses else "")


class TranscribedProblems:
    """The transcribed OCPs (and their IPOPT solvers) of the last problem solved in this process, keyed
    by everything they embed and their mesh, symmetry and scheme."""

    def __init__(self) -> None:
        self._store: dict[str, PeriodicOcp] = {}

    def keep_only(self, loaded: LoadedProblem) -> None:
        """Forget every problem but ``loaded``'s (solvers hold expanded graphs: one problem kept)."""
        key = problem_key(loaded)
        if not any(k.startswith(key) for k in self._store):
            self._store.clear()

    def get(self, loaded: LoadedProblem, biped: BipedModel, reference, intervals: int, symmetry: str,
            transcription=None, rated: bool = True) -> tuple[PeriodicOcp, bool]:
        """The problem's OCP on ``intervals`` with ``symmetry`` and ``transcription`` (None: the
        problem's), without its rating groups where not ``rated`` (a continuation stage without the
        ratings: an NLP of its own), kept or built now; and whether it was built now."""
        spec = loaded.problem.ocp
        transcription = transcription or spec.transcription
        scheme = make_transcription(transcription.kind, transcription.degree).key
        ratings = problem_unit_ratings(loaded, biped)
        lifted = not rated and spec.constraints.ratings.enabled and ratings is not None
        k = f"{structure_key(loaded, biped, ratings)}|{intervals}|{symmetry}|{scheme}" + ("|unrated" if lifted else "")
        if k in self._store:  # the same structure, maybe another unit: its parameters and ratings
            ocp = self._store[k]
            ocp.use_unit(biped, ratings)
            return ocp, False
        own = (intervals, symmetry, transcription, lifted) == (spec.mesh.intervals, spec.symmetry, spec.transcription,
                                                               False)
        update = {"mesh": spec.mesh.model_copy(update={"intervals": intervals}), "symmetry": symmetry,
                  "transcription": transcription}
        if lifted:
            cons = spec.constraints
            update["constraints"] = cons.model_copy(update={"ratings": cons.ratings.model_copy(update={"enabled": False})})
        sp = spec if own else spec.model_copy(update=update)
        ocp = ocp_class(sp)(biped, sp, reference, ratings)
        ocp.ratings_lifted = lifted
        self._store[k] = ocp
        return ocp, True

    def compile_s(self) -> float:
        """C compilation time of every kept problem's per-point functions [s] (a difference of two calls
        is what was compiled in between)."""
        return sum(ocp.nlp.compile_s for ocp in self._store.values())

    def values(self) -> list[PeriodicOcp]:
        """Every kept OCP."""
        return list(self._store.values())

    def clear(self) -> None:
        """Forget every kept OCP."""
        self._store.clear()


#: The one store of this process (the benchmarks' second call and the starts' workers reuse it).
TRANSCRIBED = TranscribedProblems()


# ---------------------------------------------------------------------- stages in words and numbers
#: Contact values of a stage (:func:`contact_values`) -> the ContinuationStage fields that set them.
_STAGE_FIELDS = {"smoothing_m": "contact_smoothing_m", "friction_velocity_m_per_s": "friction_velocity_m_per_s",
                 "stiffness_n_per_m_pow": "contact_stiffness_n_per_m_pow", "damping_width": "contact_damping_width",
                 "cable_smoothing_nm": "cable_smoothing_nm", "efficiency_switch_w": "efficiency_switch_w"}


def contact_values(ocp: PeriodicOcp, p: np.ndarray) -> dict:
    """The contact values (and the u-SEA cable width, where the NLP smooths cables, and the gearheads'
    efficiency switch, where one is lossy) of plant parameters ``p``."""
    lay = ocp.plant.p
    out = {"smoothing_m": float(p[lay["contact_smoothing"]][0]),
           "friction_velocity_m_per_s": float(p[lay["friction_velocity"]][0]),
           "stiffness_n_per_m_pow": float(p[lay["contact_stiffness"]][0]),
           "damping_width": float(p[lay["contact_damping_width"]][0])}
    if ocp.nlp_plant is not ocp.plant:  # smooth u-SEA cables
        out["cable_smoothing_nm"] = float(p[lay[CABLE_SMOOTHING_SCALE]][0]) * ocp.spec.cable_smoothing_nm
    if any(u.gearhead.efficiency < 1.0 or u.gearhead.back_efficiency < 1.0 for u in ocp.biped.units):
        out["efficiency_switch_w"] = float(p[lay[EFFICIENCY_SWITCH]][0])
    return out


def stage_setting(ocp: PeriodicOcp, pv: np.ndarray, solve: str | None = None) -> StageSetting:
    """The :class:`StageSetting` of ``ocp`` at plant parameters ``pv``."""
    return StageSetting(intervals=ocp.spec.mesh.intervals, transcription=ocp.scheme.label, symmetry=ocp.spec.symmetry,
                        solve=solve, ratings_lifted=ocp.ratings_lifted, **contact_values(ocp, pv))


def stage_report(ocp: PeriodicOcp, pv: np.ndarray, res: SolveResult, start: str = "",
                 solve: str | None = None) -> StageReport:
    """The :class:`StageReport` of a solve of ``ocp`` at plant parameters ``pv``."""
    return StageReport(setting=stage_setting(ocp, pv, solve), status=res.status, iterations=res.iterations,
                       objective=res.objective, wall_time_s=res.timing["solve"], start=start,
                       peak_voltage_v=stage_peaks(ocp, res),
                       function_eval_s=sum(v for k, v in res.timing.items() if k.startswith("t_wall_nlp")))


def _stage_line(ocp: PeriodicOcp, pv: np.ndarray) -> str:
    """A stage's progress line: mesh, scheme, legs, contact smoothing (and cable smoothing, efficiency switch)."""
    s = stage_setting(ocp, pv)
    cable = f", cable smoothing {s.cable_smoothing_nm:g} N m" if s.cable_smoothing_nm is not None else ""
    switch = f", efficiency switch {s.efficiency_switch_w:g} W" if s.efficiency_switch_w is not None else ""
    lifted = ", without the ratings" if s.ratings_lifted else ""
    return (f"{s.intervals} intervals ({s.transcription}){s.legs}, contact smoothing {s.smoothing_m:g} m"
            f"{cable}{switch}{lifted}")


# ---------------------------------------------------------------------- step control of one contact step
def _midway(ocp: PeriodicOcp, p_from: np.ndarray, p_to: np.ndarray) -> ContinuationStage:
    """The stage halfway between two plant parameter vectors of ``ocp``: each contact value (and the
    u-SEA cable width, the efficiency switch) the geometric mean of the two, which halves the step in its logarithm."""
    a, b = contact_values(ocp, p_from), contact_values(ocp, p_to)
    return ContinuationStage(**{f: math.sqrt(a[key] * b[key]) for key, f in _STAGE_FIELDS.items() if key in a})


def _jumped(res: SolveResult, base: SolveResult, control: StepControl) -> bool:
    """A stage failed, or its objective rose by more than ``objective_rise`` over ``base``'s."""
    return not res.success or not math.isfinite(res.objective) or \
        res.objective > base.objective + control.objective_rise * max(abs(base.objective), 1e-12)


def step_iteration_cap(control: StepControl, own: int | None, default: int) -> int | None:
    """The iteration limit of an attempt at a controlled contact step (``ocp.step_control.max_iter``)
    where it is below the stage's own limit ``own`` (None: ``default``, the solver's) and a halving is
    allowed; None: the attempt has the stage's own limit."""
    if control.max_iter is None or control.max_halvings == 0:
        return None
    return control.max_iter if control.max_iter < (own if own is not None else default) else None


def _cut(res: SolveResult, cap: int | None) -> bool:
    """The attempt was stopped by the step control's iteration limit ``cap``."""
    return cap is not None and res.status == "Maximum_Iterations_Exceeded"


def _solved(attempt: tuple[SolveResult, np.ndarray]) -> bool:
    return attempt[0].success and math.isfinite(attempt[0].objective)


def halve_contact_step(ocp: PeriodicOcp, st: ContinuationStage | None, warm: SolveResult, warm_p: np.ndarray,
                       res: SolveResult, pv: np.ndarray, control: StepControl,
                       attempt: Callable[[ContinuationStage | None, SolveResult, int, str, int | None],
                                         tuple[SolveResult, np.ndarray]],
                       cap: int | None = None) -> tuple[SolveResult, np.ndarray]:
    """Step control (``ocp.step_control``) of one contact step on one mesh, from ``warm`` (plant
    parameters ``warm_p``) to stage ``st``, whose first attempt gave ``res`` at parameters ``pv``.

    While the step's result fails or jumps (:class:`~biped_ocp.spec.ocp.StepControl`), a stage
    halfway (each contact value the geometric mean of the two) is solved from the last accepted
    point and, where that one is accepted, ``st`` again from it; at most ``max_halvings`` halfway
    stages (none where the two parameter vectors are the same). ``attempt(stage, warm, h, why, cap)``
    solves one of them warm from ``warm`` with at most ``cap`` iterations (None: the stage's own
    limit) and returns its result and parameters (``h`` counts the halvings, ``why`` says what the
    step did). ``cap`` is the limit the first attempt had (:func:`step_iteration_cap`); every later
    attempt has it too, and where no attempt at ``st`` succeeded and one was stopped by it, ``st`` is
    solved once more from the last accepted point with its own limit. Returns the best successful
    attempt at ``st`` (none: the last one): continuing from an accepted halfway point instead was
    measured worse. The NLP may be left at a halfway stage's parameters: the caller sets ``st``'s again.
    """
    attempts = [(res, pv)]
    base, base_p = warm, warm_p
    cut = _cut(res, cap)
    h = 0
    for h in range(1, control.max_halvings + 1):
        if not _jumped(res, base, control) or np.array_equal(base_p, pv):  # accepted, or no contact step
            break
        why = f"stopped at {cap} iterations" if _cut(res, cap) else "failed" if not res.success else \
            f"objective {res.objective:.6g} from {base.objective:.6g}"
        m_res, m_p = attempt(_midway(ocp, base_p, pv), base, h, why, cap)
        cut = cut or _cut(m_res, cap)
        if _jumped(m_res, base, control):
            break
        base, base_p = m_res, m_p
        res, pv = attempt(st, base, h, why, cap)
        cut = cut or _cut(res, cap)
        attempts.append((res, pv))
    good = [a for a in attempts if _solved(a)]
    if not good and cut:  # the iteration limit may have cut a step that converges: once more, uncut
        attempts.append(attempt(st, base, h, f"not solved within {cap} iterations per attempt", None))
        good = [a for a in attempts[-1:] if _solved(a)]
    return min(good, key=lambda a: a[0].objective) if good else attempts[-1]


# ---------------------------------------------------------------------- the continuation
@dataclass(frozen=True)
class StartRun:
    """One start's run of the continuation: its stages, the final stage's result and problem."""

    reports: tuple[StageReport, ...]
    result: SolveResult
    ocp: PeriodicOcp

    @property
    def solved(self) -> bool:
        """The final stage solved to a finite objective."""
        return self.result.success and math.isfinite(self.result.objective)


@dataclass
class _Stage:
    """Where a start is in its plan: the last accepted solve, its problem and plant parameters."""

    warm: SolveResult | None
    ocp: PeriodicOcp
    p: np.ndarray | None


class Continuation:
    """The plan of a problem's continuation, run from its starts.

    Parameters
    ----------
    loaded : LoadedProblem
        Has an ``ocp`` section.
    biped : BipedModel
    reference : ReferenceMotion
    pipeline_result : PipelineResult
        The initial guess's source.
    check : callable, optional
        Called with a stage name before each stage (a batch job's wall-time limit raises from it).
    store : TranscribedProblems
        Where the transcribed problems are kept.
    """

    def __init__(self, loaded: LoadedProblem, biped: BipedModel, reference, pipeline_result,
                 check: Callable[[str], None] | None = None, store: TranscribedProblems = TRANSCRIBED) -> None:
        self.loaded, self.biped, self.reference, self.check, self.store = loaded, biped, reference, check, store
        self.spec = loaded.problem.ocp
        self.plan: list[ContinuationStage | None] = list(self.spec.continuation) + [None]
        self.setup_s = 0.0
        self.reused = True
        self._built: set[int] = set()  # ids of the OCPs whose solver was built
        store.keep_only(loaded)
        self.first = self.ocp_for(self.plan[0])
        self.first.set_guess(initial_guess(self.first, pipeline_result, loaded.problem.reference.cycle_s))
        self._start_guess = self.first.nlp.guesses()  # every block, also those the guess leaves at their defaults

    @property
    def count(self) -> int:
        """Starts (``ocp.starts.count``)."""
        return self.spec.starts.count

    def ocp_for(self, st: ContinuationStage | None) -> PeriodicOcp:
        """The transcribed problem of a stage (its mesh, symmetry and scheme; None: the problem's own)."""
        n = st.intervals if st is not None and st.intervals else self.spec.mesh.intervals
        sym = st.symmetry if st is not None and st.symmetry else self.spec.symmetry
        ocp, built = self.store.get(self.loaded, self.biped, self.reference, n, sym,
                                    None if st is None else st.transcription,
                                    rated=st is None or st.ratings is not False)
        self.reused = self.reused and not built
        return ocp

    # ------------------------------------------------------------------ running the starts
    def run(self) -> tuple[list[StartRun], int]:
        """Every start's run, and the worker processes they ran in (0: this process)."""
        n_workers = workers.worker_count(self.count, START_WORKERS_ENV) if self.count > 1 else 0
        if n_workers:
            return self._run_forked(n_workers), n_workers
        return [self.run_start(k) for k in range(self.count)], 0

    def run_start(self, k: int) -> StartRun:
        """The whole plan from start ``k``: the initial guess itself (k = 0), or perturbed with the
        seed k (:meth:`Nlp.perturb_guess`, ``ocp.starts.spread``)."""
        spread = self.spec.starts.spread
        for name, value in self._start_guess.items():
            self.first.nlp.set_guess(name, value)
        if k:
            self.first.nlp.perturb_guess(spread, seed=k)
        origin = f"initial guess perturbed ({spread:g} of each scale, seed {k})" if k else "initial guess"
        of = f" (start {k + 1} of {self.count})" if self.count > 1 else ""
        reports: list[StageReport] = []
        at = _Stage(None, self.first, None)
        res = None
        for st in self.plan:
            self._check(f"OCP stage {len(reports) + 1}{of}")
            ocp = self.ocp_for(st)
            res, pv, warm = self._step(at, ocp, st, origin, of, reports)
            if res.status in UNSOLVED_STATUSES:  # the wall-time limit spent (or the solver's process ended)
                break
            if res.success or warm is None:  # a failed stage from a warm start: the next starts where this one did
                at = _Stage(res, ocp, pv)
        return StartRun(tuple(reports), res, ocp)

    def run_stored(self, values: dict, source: str, label: str = "the nearest stored optimum",
                   multipliers: dict | None = None) -> StartRun:
        """The problem itself (the plan's last stage) from another optimum's decision blocks (those of this
        NLP's names and shapes; ``label`` names it in the progress lines): primal-dual where its physical
        ``multipliers`` fit this NLP (IPOPT's warm start), else with the start from another mesh's barrier
        (``ocp.solver.mesh_start_mu_init``)."""
        ocp = self.ocp_for(None)
        shapes = {b.name: b.shape for b in ocp.nlp._blocks}
        for name, value in values.items():
            if name in shapes and tuple(np.shape(value)) == tuple(shapes[name]):
                ocp.nlp.set_guess(name, value)
        warm = ocp.nlp.multiplier_start(multipliers) if multipliers and self.spec.solver.warm_start else None
        reports: list[StageReport] = []
        self._check(f"OCP stage from {label}")
        start = source + (", with its multipliers" if warm is not None else "")
        res, _ = self._solve(ocp, None, f"final, from {label}", warm, warm is None, start, reports)
        return StartRun(tuple(reports), res, ocp)

    def _step(self, at: _Stage, ocp: PeriodicOcp, st: ContinuationStage | None, origin: str, of: str,
              reports: list[StageReport]) -> tuple[SolveResult, np.ndarray, SolveResult | None]:
        """One stage of the plan from where the start is: entered (interpolated or warm), solved and,
        for a contact step on one mesh, step-controlled; its result, plant parameters and the warm
        start it had (None: a cold or interpolated start)."""
        warm = at.warm
        start = origin if warm is None else ("warm, primal-dual" if self.spec.solver.warm_start else "warm, primal only")
        interpolated = ocp is not at.ocp
        if interpolated:
            start, warm = self._enter(at, ocp)
            interpolated = warm is None
        label = "final" if st is None else f"continuation {len(reports) + 1}"
        stepped = not interpolated and warm is not None and ocp is at.ocp
        cap = step_iteration_cap(self.spec.step_control, None if st is None else st.max_iter,
                                 self.spec.solver.max_iter) if stepped else None
        res, pv = self._solve(ocp, st, label + of, warm, interpolated, start, reports, cap)
        if stepped and res.status not in UNSOLVED_STATUSES:  # a contact step on one mesh: halve it where it fails
            # or jumps (ocp.step_control)
            res, pv = self._halve(ocp, st, label, of, warm, at.p, res, pv, reports, cap)
        return res, pv, warm

    def _enter(self, at: _Stage, ocp: PeriodicOcp) -> tuple[str, SolveResult | None]:
        """Start ``ocp`` (another mesh, scheme or symmetry) from the previous stage's solution
        interpolated; the start in words, and the warm start that carries the multipliers over where
        they can (the same mesh and scheme: mirrored -> both legs, or without -> with the ratings), else None."""
        prev = at.ocp
        ocp.set_guess(solution_guess(prev, at.warm, at.p, ocp))
        n = ocp.spec.mesh.intervals
        was = ([f"{prev.spec.mesh.intervals} intervals"] if prev.spec.mesh.intervals != n else []) + \
            ([prev.scheme.label] if prev.scheme != ocp.scheme else [])
        parts = ["interpolated from " + " of ".join(was)] if was else []
        if prev.spec.symmetry != ocp.spec.symmetry:
            parts.append("the mirrored solution, left leg copied" if prev.spec.symmetry == "mirror"
                         else "the both-legs solution, right leg kept")
        rated_now = prev.ratings_lifted and not ocp.ratings_lifted
        if rated_now:
            parts.append("the solution without the ratings")
        start = "; ".join(parts)
        same = prev.spec.mesh.intervals == n and prev.scheme == ocp.scheme and self.spec.solver.warm_start
        legs = (prev.spec.symmetry, ocp.spec.symmetry)
        warm = None
        if same and rated_now and legs[0] == legs[1]:  # the rating groups' multipliers start at zero
            warm = ocp.nlp.represented_warm_start(prev.nlp, at.warm, lambda label: label, new_groups=True)
        elif same and legs == ("mirror", "none"):
            warm = ocp.nlp.represented_warm_start(prev.nlp, at.warm, representative_label)
        return (start + ", with its multipliers" if warm is not None else start), warm

    def _solve(self, ocp: PeriodicOcp, st: ContinuationStage | None, label: str, warm: SolveResult | None,
               interpolated: bool, start: str, reports: list[StageReport],
               cap: int | None = None) -> tuple[SolveResult, np.ndarray]:
        """One stage solved and reported (progress and a StageReport); its result and plant parameters.
        ``cap``: the step control's iteration limit of this attempt (None: the stage's own)."""
        pv = ocp.set_stage(st)
        was_built = id(ocp) in self._built
        built_s = ocp.nlp.setup_time  # grows by every solver built (a warm start builds its own once)
        with progress.stage(f"OCP {label}: {_stage_line(ocp, pv)}" + ("" if was_built else
                                                                      " (building the NLP's derivatives)")):
            res = ocp.solve(warm, cap or (None if st is None else st.max_iter), interpolated=interpolated)
        # Ctrl-C inside IPOPT without the CLI's handler (library use): CasADi swallows it; under the
        # CLI, Nlp.solve raises the recorded signal first
        if res.status == "User_Requested_Stop":
            raise KeyboardInterrupt
        progress.note(f"  {res.status}, {res.iterations} iterations, objective {res.objective:.6g}")
        why = ocp.nlp.point_derivatives_used
        if not was_built and why not in (None, "yes"):  # once per NLP: slower derivatives, and why
            progress.note(f"  per-point derivatives not used: {why}; CasADi's derivatives of the expanded NLP instead")
        self.setup_s += ocp.nlp.setup_time - built_s
        self._built.add(id(ocp))
        reports.append(stage_report(ocp, pv, res, start=start))
        return res, pv

    def _halve(self, ocp: PeriodicOcp, st: ContinuationStage | None, label: str, of: str, warm: SolveResult,
               warm_p: np.ndarray, res: SolveResult, pv: np.ndarray, reports: list[StageReport],
               first_cap: int | None) -> tuple[SolveResult, np.ndarray]:
        """:func:`halve_contact_step` with each attempt reported; ``of`` is the start's "(start k of K)"
        suffix, ``first_cap`` the iteration cap the first attempt had."""
        def attempt(stage, base: SolveResult, h: int, why: str, cap: int | None) -> tuple[SolveResult, np.ndarray]:
            self._check(f"OCP stage {len(reports) + 1}{of}")
            if stage is st:
                start = f"warm, from the halfway stage ({h})" if base is not warm else "warm"
                if cap is None and first_cap is not None:  # the last attempt, without the step control's cap
                    start += f"; {why}: its own iteration limit"
                return self._solve(ocp, st, f"{label}{of}", base, False, start, reports, cap)
            return self._solve(ocp, stage, f"{label}, step halved ({h}){of}", base, False,
                               f"warm; the step to {label} {why}: halfway", reports, cap)

        out = halve_contact_step(ocp, st, warm, warm_p, res, pv, self.spec.step_control, attempt, first_cap)
        ocp.set_stage(st)  # the stage's own parameters again
        return out

    def _check(self, what: str) -> None:
        if self.check is not None:
            self.check(what)

    # ------------------------------------------------------------------ starts in forked workers
    def _run_forked(self, n_workers: int) -> list[StartRun]:
        """The starts in ``n_workers`` forked processes.

        Every stage's NLP is transcribed and its derivative Functions generated here first (the set-up
        that dominates a cold start), so that the workers inherit them; each worker then runs whole
        starts and sends back their stage reports and final result. The final stage's problem is the
        same object for every start.
        """
        with progress.stage(f"multi-start: every stage's NLP built once for {n_workers} worker processes"):
            prev = None
            for st in self.plan:
                ocp = self.ocp_for(st)
                if id(ocp) not in self._built:
                    before = ocp.nlp.setup_time
                    ocp.prepare(None if st is None else st.max_iter, interpolated=prev is not None and ocp is not prev)
                    self.setup_s += ocp.nlp.setup_time - before
                    self._built.add(id(ocp))
                prev = ocp
        final = self.ocp_for(self.plan[-1])
        global _FORKED
        _FORKED = self
        pool = workers.forked_pool(self.count, START_WORKERS_ENV)  # plain progress lines of each start
        failed = True
        runs = []
        try:
            pending = [pool.apply_async(_run_forked_start, (k,)) for k in range(self.count)]
            # no bar here: the workers' lines would break it; a line per start as it is collected
            progress.note(f"multi-start: {self.count} starts in {n_workers} worker processes")
            for k, job in enumerate(pending):
                reports, res, built_s = workers.result(pool, job)
                self.setup_s += built_s
                runs.append(StartRun(reports, res, final))
                progress.note(f"  start {k + 1} of {self.count} done: {res.status}, "
                              f"{sum(st.iterations for st in reports)} iterations in {len(reports)} stages, "
                              f"objective {res.objective:.6g}")
            failed = False
        finally:
            workers.close(pool, failed)
            _FORKED = None
        return runs


#: The continuation whose starts forked workers run (set in the parent just before the fork; a
#: worker is sent only its start's index).
_FORKED: Continuation | None = None


def _run_forked_start(k: int) -> tuple[tuple[StageReport, ...], SolveResult, float]:
    """A worker's start ``k``: its stage reports, final result and the solver set-up it added [s]."""
    cont = _FORKED
    before = cont.setup_s
    for ocp in cont.store.values():  # solvers of an earlier solve in the parent write the parent's log files
        ocp.nlp.detach_logs()
    with progress.tagged(f"start {k + 1} of {cont.count}"):
        run = cont.run_start(k)
    return run.reports, run.result, cont.setup_s - before


# ---------------------------------------------------------------------- the reported start
def best_run(runs: list[StartRun]) -> StartRun:
    """The start with the lowest solved final objective (none solved: the first)."""
    solved = [r for r in runs if r.solved]
    return min(solved, key=lambda r: r.result.objective) if solved else runs[0]


def start_records(runs: list[StartRun], best: StartRun, count: int, spread: float,
                  stored_source: str = "") -> tuple[StartRecord, ...]:
    """One record per start (empty for a single start): the first ``count`` from the initial guess
    (perturbed by ``spread`` with the seed k > 0), a further one from the stored optimum ``stored_source``."""
    if len(runs) < 2:
        return ()

    def source(k: int) -> str:
        return stored_source if k >= count else ("initial guess" if k == 0 else
                                                 f"initial guess perturbed ({spread:g} of each scale, seed {k})")

    return tuple(StartRecord(start=k + 1, seed=k if k < count else None, status=r.result.status,
                             objective=float(r.result.objective), success=bool(r.result.success),
                             iterations=int(sum(st.iterations for st in r.reports)), reported=r is best,
                             source=source(k)) for k, r in enumerate(runs))


def all_stages(runs: list[StartRun], best: StartRun) -> tuple[StageReport, ...]:
    """Every start's stages, those of the reported start marked kept."""
    return tuple(st if r is best else replace(st, kept=False) for r in runs for st in r.reports)
