"""Typed results of an OCP solve: stages, starts, metrics, timing, metadata and the outcome itself.

Everything downstream (the CLI, the reports, batch jobs, the benchmarks) reads these attributes;
nothing reads a dictionary with a default. ``to_dict`` gives the JSON-ready form of summary.json.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from biped_ocp.ocp.codesign_outcome import CodesignOutcome
from biped_ocp.ocp.judge import verdict_margin
from biped_ocp.ocp.nlp import BACKSTOP_TIMING, PROCESS_ENDED_STATUS, WALL_TIME_STATUS, SolveResult
from biped_ocp.ocp.resim import ClosedLoop, Resimulation


def _plain(obj) -> dict:
    """A dataclass as a dict without its None entries."""
    return {k: v for k, v in dataclasses.asdict(obj).items() if v is not None}


#: What each constraint group of the OCP stands for: a ``limit`` of the hardware or the physics, the
#: ``task`` the problem asks for, a ``regularization`` bound that shapes the transcription but is no
#: physical limit (an optimum it decides is the bound's, not the actuators'), or ``structure`` (the
#: dynamics and the cycle's closure, which hold by construction).
GROUP_KINDS = {
    "voltage": "limit", "current_peak": "limit", "current_rms": "limit", "motor_speed": "limit",
    "gearhead_torque_peak": "limit", "gearhead_torque_rms": "limit", "joint_range": "limit",
    "spring_deflection": "limit", "cable_tension": "limit", "friction_cone": "limit", "peak_grf": "limit",
    "flight_contact": "task", "flight_time": "task", "clearance": "task", "apex_height": "task",
    "average_speed": "task", "tracking_tolerance": "task", "swing_clearance": "task", "cycle_duration": "task",
    "stance_time": "regularization", "cycle_time": "regularization", "stance_contact": "regularization",
    "peak_voltage_epigraph": "structure", "clearance_epigraph": "structure",
    "positive_work_epigraph": "structure", "periodicity": "structure", "base_x_anchor": "structure",
}


def group_kind(name: str) -> str:
    """:data:`GROUP_KINDS` of a group (the collocation defects are ``structure``)."""
    return "structure" if name.startswith("defects") else GROUP_KINDS.get(name, "limit")


_LEGS = {"mirror": ", one leg mirrored", "none": ", both legs", "half_cycle": ", half cycle"}


@dataclass(frozen=True)
class StageSetting:
    """The problem one continuation stage solved: its mesh, scheme, legs and contact values.

    Attributes
    ----------
    intervals : int
    transcription : str
        The scheme in words, e.g. ``Radau IIA degree 2``.
    symmetry : str
        ``mirror``, ``none`` or ``half_cycle`` (``ocp.symmetry``).
    smoothing_m : float
        Contact smoothing width [m].
    friction_velocity_m_per_s : float
        Regularized Coulomb friction's velocity scale [m/s].
    stiffness_n_per_m_pow : float
        Contact stiffness [N / m^n].
    damping_width : float
        Contact damping's smoothing width [1].
    cable_smoothing_nm : float or None
        u-SEA cable smoothing width [N m] (None: no u-SEA).
    efficiency_switch_w : float or None
        Width of the gearheads' motoring/back-driven efficiency switch [W] (None: lossless gearheads).
    ratings_lifted : bool
        The stage was solved without the units' rating groups (``ocp.continuation[].ratings: false``).
    solve : str or None
        The co-design's name of the solve (None: a stage of the continuation).
    """

    intervals: int
    transcription: str
    symmetry: str
    smoothing_m: float
    friction_velocity_m_per_s: float
    stiffness_n_per_m_pow: float
    damping_width: float
    cable_smoothing_nm: float | None = None
    efficiency_switch_w: float | None = None
    ratings_lifted: bool = False
    solve: str | None = None

    @property
    def legs(self) -> str:
        """The symmetry in words for the stage lines, e.g. ``", one leg mirrored"``."""
        return _LEGS.get(self.symmetry, f", {self.symmetry}")

    def text(self) -> str:
        """In words, e.g. ``160 intervals (Radau IIA degree 2), one leg mirrored; smoothing 0.1 mm,
        friction velocity 0.01 m/s, stiffness 2e+06 N/m^n, damping width 0.01``."""
        legs = self.legs
        parts = [f"smoothing {self.smoothing_m * 1e3:.3g} mm",
                 f"friction velocity {self.friction_velocity_m_per_s:.3g} m/s",
                 f"stiffness {self.stiffness_n_per_m_pow:.3g} N/m^n", f"damping width {self.damping_width:.3g}"]
        if self.cable_smoothing_nm is not None:
            parts.append(f"cable smoothing {self.cable_smoothing_nm:.3g} N m")
        if self.efficiency_switch_w is not None:
            parts.append(f"efficiency switch {self.efficiency_switch_w:.3g} W")
        if self.ratings_lifted:
            parts.append("without the ratings")
        head = f"{self.solve}: " if self.solve else ""
        return f"{head}{self.intervals} intervals ({self.transcription}){legs}; " + ", ".join(parts)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return _plain(self)


@dataclass(frozen=True)
class StageReport:
    """One solve of the continuation.

    Attributes
    ----------
    setting : StageSetting
        Mesh, scheme, legs and contact values of the stage.
    status : str
        IPOPT's return status.
    iterations : int
    objective : float
    wall_time_s : float
        Solve time [s].
    start : str
        Where the stage started: the initial guess, the previous mesh's solution interpolated, or
        the previous stage warm (primal point only, or primal-dual with IPOPT's warm start).
    peak_voltage_v : dict of str -> float
        Peak |U| per actuated joint of the solved model (both legs of a mirrored OCP equal) [V].
    kept : bool
        The stage belongs to the continuation whose result is reported (False: another start of a
        multi-start, ``ocp.starts``, that reached a worse optimum or failed).
    function_eval_s : float
        Of ``wall_time_s``, the time in the NLP's function evaluations (IPOPT's ``t_wall_nlp_*``) [s].
    """

    setting: StageSetting
    status: str
    iterations: int
    objective: float
    wall_time_s: float
    start: str = ""
    peak_voltage_v: dict = field(default_factory=dict)
    kept: bool = True
    function_eval_s: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready form (the setting's entries under ``contact``)."""
        out = dataclasses.asdict(self)
        out["contact"] = self.setting.to_dict()
        del out["setting"]
        return out


@dataclass(frozen=True)
class StartRecord:
    """One start of a multi-start (``ocp.starts``).

    Attributes
    ----------
    start : int
        1-based.
    seed : int
        Seed of the guess perturbation (0: the initial guess itself).
    status : str
    objective : float
    success : bool
    iterations : int
        Over every stage of the start.
    reported : bool
        This start's optimum is the outcome's.
    source : str
        Where it started: the initial guess, perturbed with the seed, or a stored optimum.
    """

    start: int
    seed: int | None
    status: str
    objective: float
    success: bool
    iterations: int
    reported: bool
    source: str = "initial guess"


@dataclass(frozen=True)
class GaitMetrics:
    """Figures of a running gait over the full cycle.

    Attributes
    ----------
    step_length_m : float
    average_speed_m_per_s : float
    flight_time_per_step_s : float
        Time with the total vertical GRF below 0.1 % of the weight, per step [s].
    peak_vertical_grf_bw : float
        Peak total vertical GRF [body weights].
    peak_vertical_grf_bw_by_foot : dict of str -> float
        [body weights].
    stance_side_in_horizon : str
        The leg on the ground in the transcribed half cycle's stance phase.
    """

    step_length_m: float
    average_speed_m_per_s: float
    flight_time_per_step_s: float
    peak_vertical_grf_bw: float
    peak_vertical_grf_bw_by_foot: dict
    stance_side_in_horizon: str


@dataclass(frozen=True)
class WorkSmoothing:
    """The objective's positive work as a softplus of width ``width_w`` against the exact integral.

    Attributes
    ----------
    width_w : float
        ``ocp.objective.work_smoothing_w`` [W].
    smoothed_j, exact_j : float
        int softplus(U i, width) dt and int max(U i, 0) dt per cycle, both legs, at the collocation
        points [J].
    bound_j : float
        The largest possible difference: width x ln 2 x (joints x cycle time) [J].
    """

    width_w: float
    smoothed_j: float
    exact_j: float
    bound_j: float

    @property
    def excess_j(self) -> float:
        """How much the objective's term exceeds the exact positive work [J]."""
        return self.smoothed_j - self.exact_j

    def line(self) -> str:
        """One sentence for the console and the report."""
        return (f"positive work smoothed in the objective (softplus, width {self.width_w:g} W): objective term "
                f"{self.smoothed_j:.4g} J, exact {self.exact_j:.4g} J (+{self.excess_j:.3g} J, "
                f"{100 * self.excess_j / max(abs(self.exact_j), 1e-12):.1f} %; at most {self.bound_j:.3g} J)")


@dataclass(frozen=True)
class OcpMetrics:
    """Figures of an optimum (full robot, full cycle).

    Attributes
    ----------
    cycle_time_s : float
    flight_time_s : float
        Time with the total vertical GRF below 0.1 % of the weight (resolution: one point spacing) [s].
    flight_phase_s : float
        Duration of the transcribed flight phase (0 without one) [s].
    peak_voltage_v, peak_current_a : dict of str -> float
        Per actuated joint, at the collocation points [V], [A].
    peak_grf_bw : float
        Peak total vertical GRF [body weights].
    energy_j : dict of str -> float
        Cost integrals per cycle, both legs [J].
    objective : float
    min_contact_height_in_flight_m : float or None
        Lowest contact point while in the air (None: never in the air) [m].
    max_lowest_contact_height_m : float
        Highest the lowest contact point gets [m].
    base_height_range_m : float or None
        Peak-to-peak base height (None: no vertical base joint) [m].
    clearance_mid_flight_m : float or None
        Lowest contact point at the middle node of the flight phase (None: no flight phase) [m].
    gait : GaitMetrics or None
        Running only.
    work_smoothing : WorkSmoothing or None
        The objective's smoothed positive work beside the exact one (None: the objective is exact).
    """

    cycle_time_s: float
    flight_time_s: float
    flight_phase_s: float
    peak_voltage_v: dict
    peak_current_a: dict
    peak_grf_bw: float
    energy_j: dict
    objective: float
    min_contact_height_in_flight_m: float | None
    max_lowest_contact_height_m: float
    base_height_range_m: float | None
    clearance_mid_flight_m: float | None = None
    gait: GaitMetrics | None = None
    work_smoothing: WorkSmoothing | None = None

    def to_dict(self) -> dict:
        """JSON-ready form: one flat dict (the gait's figures beside the others)."""
        out = dataclasses.asdict(self)
        gait = out.pop("gait")
        return {**out, **(gait or {})}


@dataclass(frozen=True)
class OcpTiming:
    """Wall times of a solve [s].

    Attributes
    ----------
    total_s : float
    pipeline_s : float
        The pipeline run that gives the initial guess.
    transcription_s : float
        Transcribing the first stage and its guess.
    setup_s : float
        Building solvers and their derivative Functions (every stage, every start).
    solve_s : float
        IPOPT, summed over every stage and start (also those run in parallel).
    reused_solver : bool
        Every stage's solver came from an earlier solve in this process.
    start_workers : int
        Worker processes of a multi-start (0: the starts ran in this process).
    resimulation_s, closed_loop_s : float or None
        The open- and closed-loop re-simulations (None: not run).
    compile_s : float
        Part of the total spent compiling C code (simulators and the NLPs' per-point functions not
        in the compile cache) in this process.
    """

    total_s: float
    pipeline_s: float
    transcription_s: float
    setup_s: float
    solve_s: float
    reused_solver: bool = False
    start_workers: int = 0
    resimulation_s: float | None = None
    closed_loop_s: float | None = None
    compile_s: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return _plain(self)


@dataclass(frozen=True)
class ElasticDiagnosis:
    """The elastic problem of a failed solve: one penalized slack per inequality group.

    Attributes
    ----------
    status : str
    iterations : int
    penalty : float
    slack : dict of str -> float
        Slack per softened group [1] (scaled: the group's rows divided by their scales).
    physical : dict of str -> float
        The same slack as the largest relaxation of the group's limit [the group's physical unit].
    units : dict of str -> str
        That unit, as the group's description names it ("" when it does not).
    """

    status: str
    iterations: int
    penalty: float
    slack: dict
    physical: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)

    def slack_text(self, group: str) -> str:
        """The slack of ``group`` as printed: physical, with its unit, and the scaled value beside it."""
        if group not in self.physical:
            return f"slack {self.slack[group]:.3g} (scaled)"
        unit = self.units.get(group, "")
        return (f"slack {self.physical[group]:.3g}{' ' + unit if unit else ' in the group unit'} "
                f"({self.slack[group]:.3g} scaled)")

    def nonzero(self, tol: float = 1e-6) -> dict:
        """The groups whose slack exceeds ``tol``."""
        return {k: v for k, v in self.slack.items() if v > tol}


@dataclass(frozen=True)
class OcpMetadata:
    """What was solved.

    Attributes
    ----------
    problem : str
    transcription : dict
        The final stage's ``ocp.transcription``.
    intervals : int
    symmetry : str
    segments : list
        Phases of the final mesh, ``[name, intervals]``.
    variables, constraints : int
        NLP size.
    actuated, feet : list of str
    mass_kg : float
        Robot mass [kg].
    supply_voltage_v : float
    objective_weights : dict
    hessian : str
    pipeline_peak_voltage_v : dict of str -> float
        Peak |U| of the pipeline's step 3 over its settled cycle [V].
    pipeline_tracking_error_deg : dict of str -> float
        Largest |q_el - q_d| of step 3 over its settled cycle [deg].
    starts : tuple of StartRecord
        Empty for a single start.
    start_tolerance : float
        A start within this fraction of the best final reached it (``ocp.starts.tolerance``).
    codesign : CodesignOutcome or None
        What the co-design found (co-design problems only).
    signature : dict
        Machine and library versions the optimum was computed with (:func:`biped_ocp.environment.signature`).
    """

    problem: str
    transcription: dict
    intervals: int
    symmetry: str
    segments: list
    variables: int
    constraints: int
    actuated: list
    feet: list
    mass_kg: float
    supply_voltage_v: float
    objective_weights: dict
    hessian: str
    pipeline_peak_voltage_v: dict = field(default_factory=dict)
    pipeline_tracking_error_deg: dict = field(default_factory=dict)
    starts: tuple = ()
    start_tolerance: float = 0.01
    codesign: CodesignOutcome | None = None
    signature: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        out = _plain(self)
        out["starts"] = [dataclasses.asdict(s) for s in self.starts]
        if self.codesign is not None:
            out["codesign"] = self.codesign.to_dict()
        return out

    def starts_line(self) -> str:
        """How the optimum was found, in one line: the best over the starts, every start's final and how
        many reached the best within the tolerance ('' for a single start)."""
        if not self.starts:
            return ""
        best = next(s for s in self.starts if s.reported)
        solved = [s for s in self.starts if s.success and math.isfinite(s.objective)]
        near = [s for s in solved if abs(s.objective - best.objective) <= self.start_tolerance * abs(best.objective)]
        finals = ", ".join(f"{s.objective:.6g}" if s.success else s.status for s in self.starts)
        stored = [s for s in self.starts if s.seed is None]
        if stored:
            finals += f"; the last from {stored[0].source}"
        return (f"best found over {len(self.starts)} starts: {best.objective:.6g} (finals {finals}; {len(near)} of "
                f"{len(self.starts)} within {100 * self.start_tolerance:g} % of the best): a local optimum, the best of "
                "these starts, not a certified global one")

    @property
    def starts_agree(self) -> bool:
        """Every start solved and reached the best within the tolerance (True for a single start)."""
        best = [s for s in self.starts if s.reported]
        return not best or all(s.success and abs(s.objective - best[0].objective) <=
                               self.start_tolerance * abs(best[0].objective) for s in self.starts)


@dataclass(frozen=True)
class OcpOutcome:
    """Everything a solve produced.

    Attributes
    ----------
    problem_name : str
    success : bool
        The final stage solved (IPOPT success) at the problem's contact.
    solve : SolveResult
        Final stage.
    stages : tuple of StageReport
    points : Trajectory
        Full-robot signals at the collocation points (q, v, theta, dtheta, voltage, current,
        motor_speed, joint_motor_torque, spring_torque, electrical_power, grf_z, contact_z).
    nodes : Trajectory
        States at the interval boundaries and the voltages.
    metrics : OcpMetrics
    resimulation : Resimulation or None
    elastic : ElasticDiagnosis or None
        When the solve failed and the problem asks for the diagnosis.
    limits : Limits
        Bounds of the groups and where they came from.
    timing : OcpTiming
    metadata : OcpMetadata
    closed_loop : ClosedLoop or None
    mesh_check : MeshRefinement or None
        The optimum re-solved on twice the intervals (``api.optimize(check_mesh=True)``).
    design : DesignVerdict or None
        Every limit of the units on the open-loop re-simulation (:func:`biped_ocp.ocp.judge.judge_optimum`):
        the same verdict as every other verb's (None: not re-simulated, or no ratings).
    """

    problem_name: str
    success: bool
    solve: SolveResult
    stages: tuple[StageReport, ...]
    points: object
    nodes: object
    metrics: OcpMetrics
    resimulation: Resimulation | None
    elastic: ElasticDiagnosis | None
    limits: object
    timing: OcpTiming
    metadata: OcpMetadata
    closed_loop: ClosedLoop | None = None
    mesh_check: MeshRefinement | None = None
    design: object = None

    def design_line(self) -> str:
        """The design verdict in one line: status, margin, binding limit and how many limits are not rated."""
        d = self.design
        if d is None:
            return "design verdict: not assessed (" + ("no re-simulation" if self.resimulation is None else
                                                       "no ratings for the units") + ")"
        head = f"design verdict on the re-simulated cycle: {d.status.upper()}"
        if math.isfinite(d.margin):
            head += f", margin {verdict_margin(d)} (1 - the largest utilization), binding {d.binding}"
        head += f"; not rated: {len(d.not_rated)} limit(s)"
        return head + (f"; {d.reason}" if d.reason else "")

    @property
    def status(self) -> str:
        """IPOPT's status of the final stage."""
        return self.solve.status

    @property
    def verdict(self) -> str:
        """``ok`` (solved, and the re-simulations agree with the optimum within their tolerances),
        ``failed`` (IPOPT did not solve), ``implausible`` (solved, but a re-simulation disagrees beyond
        its stated tolerance) or ``unchecked`` (solved, not re-simulated: asked not to)."""
        if not self.success:
            return "failed"
        if self.metadata.codesign is not None and not self.metadata.codesign.sensitivity_agrees:
            return "implausible"
        rs, cl = self.resimulation, self.closed_loop
        if (rs is not None and not rs.within_tolerance) or (cl is not None and not cl.within_tolerance):
            return "implausible"
        if self.mesh_check is not None and self.mesh_check.holds is False:
            return "implausible"
        if self.unresolved_ratings():
            return "implausible"
        return "unchecked" if rs is None else "ok"

    def unresolved_ratings(self) -> list:
        """The design verdict's rows whose limit the OCP imposed at its collocation points and that its
        open-loop re-simulation exceeds by more than ``ocp.resimulation.rating_tolerance``: the optimum and
        its simulation disagree about that limit (the transcription does not resolve it)."""
        if self.design is None:
            return []
        tolerance = self.resimulation.tolerances["rating"]
        return [r for r in self.design.limits
                if r.utilization > 1.0 + tolerance and self.limits.imposes(f"{r.where}: {r.name}")]

    def unchecked_paragraph(self) -> str:
        """What an ``unchecked`` verdict does not say."""
        return (f"The OCP {self.problem_name} solved ({self.solve.status}), but its optimum was not re-simulated "
                "(--no-resimulate): whether the transcription resolves the motion it claims (open loop) and the "
                "step-3 controller holds it (closed loop) is not checked; a coarse mesh can solve to an optimum "
                "that no simulation reproduces. Run without --no-resimulate to check it.")

    def implausible_paragraph(self) -> str:
        """Why the optimum is implausible (the re-simulations' errors against their tolerances)."""
        parts = []
        rs, cl = self.resimulation, self.closed_loop
        if rs is not None and not rs.within_tolerance:
            parts.append(f"the open-loop re-simulation of one cycle departs from the optimum: {rs.line()}")
        if cl is not None and not cl.within_tolerance:
            parts.append(f"the closed-loop re-simulation over {cl.cycles} cycles departs by {cl.max_joint_error_deg:.2f} "
                         f"deg and {cl.max_base_error_m * 1e3:.1f} mm, beyond {cl.tolerances['joint_deg']:g} deg / "
                         f"{cl.tolerances['base_m'] * 1e3:g} mm")
        if self.mesh_check is not None and self.mesh_check.holds is False:
            parts.append(self.mesh_check.line())
        unresolved = self.unresolved_ratings()
        if unresolved:
            parts.append("the OCP held these limits within their ratings at its collocation points, but its "
                         f"open-loop re-simulation exceeds them by more than the {100 * rs.tolerances['rating']:g} % "
                         "allowed (ocp.resimulation.rating_tolerance; utilization): "
                         + ", ".join(f"{r.where} {r.name} {r.utilization:.3f}" for r in unresolved))
        cd = self.metadata.codesign
        if cd is not None and not cd.sensitivity_agrees and not parts:
            return f"The OCP {self.problem_name} solved ({self.solve.status}) but its co-design is not confirmed. " + \
                cd.disagreement_paragraph()
        open_loop_bad = (rs is not None and not rs.within_tolerance) or bool(unresolved)
        closed_bad = cl is not None and not cl.within_tolerance
        cause = (" The transcription does not resolve the motion it claims (refine the mesh, bound the stance time "
                 "or the peak GRF)." if open_loop_bad else
                 " The open loop reproduces the optimum, so the transcription resolves it; the step-3 controller does "
                 "not hold the motion over the cycles (a gait the feedback cannot stabilize, or no voltage left for "
                 "the feedback: see the peak voltages)." if closed_bad else
                 (" The re-simulations reproduce it, but its figures move on twice the intervals beyond "
                  "ocp.mesh.check: size with the finer mesh's figures, or refine the mesh (ocp.mesh.intervals)."
                  if self.mesh_check is None or self.mesh_check.solve.success else
                  " The re-simulations reproduce it, but the problem on twice the intervals did not solve from it: "
                  "its mesh convergence is not shown (raise ocp.solver.max_iter, or refine the mesh)."))
        return (f"The OCP {self.problem_name} solved ({self.solve.status}) but the optimum is implausible: "
                + "; ".join(parts) + "." + cause)

    def deciding_groups(self, kind: str) -> list:
        """The active groups of one :data:`GROUP_KINDS` kind at the optimum, largest multiplier sum first."""
        return sorted((g for g in self.solve.groups if group_kind(g.name) == kind and g.active and g.multiplier_sum > 0),
                      key=lambda g: -g.multiplier_sum)

    def regularization_line(self) -> str:
        """Where a bound that is no physical limit is active: that it decides the optimum, with its
        multiplier ('' where none is active)."""
        active = self.deciding_groups("regularization")
        if not active:
            return ""
        parts = "; ".join(f"{g.name} ({g.description}; sum |multiplier| {g.multiplier_sum:.4g})" for g in active)
        return ("a regularization bound, not a physical limit, decides the optimum: " + parts +
                " (relaxing it lowers the objective by about the multiplier per unit)")

    def starts_paragraph(self) -> str:
        """Where the starts disagree beyond ``ocp.starts.tolerance``: what that means ('' where they agree)."""
        meta = self.metadata
        if meta.starts_agree:
            return ""
        return (f"The starts of {self.problem_name} disagree: {meta.starts_line()}. The problem has other local "
                "optima on the continuation's way; the reported one is the best found, and more starts "
                "(ocp.starts.count) may find a better one.")

    def failure_paragraph(self) -> str:
        """One paragraph naming IPOPT's status and the violated groups with where."""
        cd = self.metadata.codesign
        if cd is not None and cd.failure:
            return f"The co-design of {self.problem_name} found no design: {cd.failure}."
        bad = self.solve.violated(1e-6)
        groups = "; ".join(f"{g.name} (by {g.max_violation:.3g}, at {g.where})" for g in bad) or "none above 1e-6"
        ended = self.solve.timing.get(BACKSTOP_TIMING)
        how = (f"its IPOPT process was ended {ended:.1f} s after the start of the solve, inside an iteration "
               f"({self.solve.iterations} done; IPOPT checks the limit between iterations only)" if ended is not None
               else "its IPOPT process ended without an answer (killed by a signal, or out of memory)"
               if self.solve.status == PROCESS_ENDED_STATUS else
               f"IPOPT returned {self.solve.status} after {self.solve.iterations} iterations")
        where = "the stage's start point" if ended is not None or self.solve.status == PROCESS_ENDED_STATUS else \
            "the returned point"
        text = (f"The OCP {self.problem_name} did not solve: {how}. Most violated constraint groups at {where}: "
                f"{groups}.")
        if self.solve.status == WALL_TIME_STATUS:
            text += (" It was stopped by the wall-time limit (ocp.solver.max_wall_time_s), the backstop behind the "
                     "iteration limit: this result depends on the machine's speed and is not reproducible.")
        if self.elastic is not None:
            what = {g.name: g.description for g in self.solve.groups}
            nz = [f"{k} ({what[k] + '; ' if what.get(k) else ''}{self.elastic.slack_text(k)})"
                  for k, _ in sorted(self.elastic.nonzero().items(), key=lambda kv: -kv[1])]
            text += (" The elastic problem (one penalized slack per group) "
                     f"{'keeps nonzero slack on: ' + ', '.join(nz) if nz else 'needs no slack'}"
                     f" (elastic solve: {self.elastic.status}).")
        return text


@dataclass(frozen=True)
class MeshRefinement:
    """The problem re-solved on a finer mesh from an optimum (:func:`biped_ocp.ocp.run.refine_mesh`).

    Attributes
    ----------
    intervals : tuple of int
        Coarse and fine interval counts.
    solve : SolveResult
        The fine mesh's solve.
    metrics : OcpMetrics
        Its figures.
    wall_time_s : float
        Set-up and solve of the fine mesh [s].
    coarse_objective : float
        The refined optimum's objective.
    coarse_peak_voltage_v : dict of str -> float
        Its peak |U| per actuated joint [V].
    coarse_peak_current_a : dict of str -> float
        Its peak |i| per actuated joint [A].
    tolerances : MeshCheck or None
        What the check demands (``ocp.mesh.check``; None: figures only).
    """

    intervals: tuple[int, int]
    solve: SolveResult
    metrics: OcpMetrics | None
    wall_time_s: float
    coarse_objective: float
    coarse_peak_voltage_v: dict
    coarse_peak_current_a: dict = field(default_factory=dict)
    tolerances: object = None

    @property
    def objective_change(self) -> float:
        """|J_fine - J_coarse| / |J_coarse| [1]."""
        return abs(self.solve.objective - self.coarse_objective) / abs(self.coarse_objective)

    @property
    def peak_voltage_change_v(self) -> dict:
        """|peak |U|_fine - peak |U|_coarse| per actuated joint [V] (NaN where the fine mesh failed)."""
        if self.metrics is None:
            return {j: math.nan for j in self.coarse_peak_voltage_v}
        fine = self.metrics.peak_voltage_v
        return {j: abs(fine[j] - v) for j, v in self.coarse_peak_voltage_v.items()}

    @property
    def peak_current_change_a(self) -> dict:
        """|peak |i|_fine - peak |i|_coarse| per actuated joint [A] (NaN where the fine mesh failed)."""
        if self.metrics is None:
            return {j: math.nan for j in self.coarse_peak_current_a}
        fine = self.metrics.peak_current_a
        return {j: abs(fine[j] - v) for j, v in self.coarse_peak_current_a.items()}

    def within(self, rel_objective: float, volts: float) -> bool:
        """Solved, and objective and every peak voltage within the tolerances."""
        return self.solve.success and self.objective_change <= rel_objective and \
            max(self.peak_voltage_change_v.values()) <= volts

    @property
    def holds(self) -> bool | None:
        """The check of ``ocp.mesh.check``: the fine mesh solved, the objective within its relative tolerance
        and every peak voltage and current within max(relative x peak, absolute floor) (None: no tolerances)."""
        tol = self.tolerances
        if tol is None:
            return None
        if not self.solve.success or self.objective_change > tol.objective:
            return False
        volts = all(d <= max(tol.peak * self.coarse_peak_voltage_v[j], tol.voltage_v)
                    for j, d in self.peak_voltage_change_v.items())
        amps = all(d <= max(tol.peak * self.coarse_peak_current_a[j], tol.current_a)
                   for j, d in self.peak_current_change_a.items())
        return volts and amps

    def summary(self) -> dict:
        """Plain figures for summary.json: meshes, the fine solve's status, iterations, objective and
        peak voltages, and the changes against the coarse mesh."""
        return {"intervals": list(self.intervals), "status": self.solve.status, "success": self.solve.success,
                "iterations": self.solve.iterations, "objective": self.solve.objective,
                "objective_change": self.objective_change,
                "peak_voltage_v": self.metrics.peak_voltage_v if self.metrics is not None else None,
                "peak_voltage_change_v": self.peak_voltage_change_v,
                "peak_current_change_a": self.peak_current_change_a, "holds": self.holds,
                "tolerances": self.tolerances.model_dump() if self.tolerances is not None else None,
                "wall_time_s": self.wall_time_s}

    def line(self) -> str:
        """The check in one line: both meshes' objectives and peak voltages."""
        n, n2 = self.intervals
        head = f"mesh check ({n} -> {n2} intervals, from this optimum): {self.solve.status}"
        if not self.solve.success or self.metrics is None:
            return head + "; the finer mesh gives no figures"
        u1, u2 = self.coarse_peak_voltage_v, self.metrics.peak_voltage_v
        volts = ", ".join(f"{j} {u1[j]:.2f} -> {u2[j]:.2f} V" for j in u1)
        i1, i2 = self.coarse_peak_current_a, self.metrics.peak_current_a
        amps = ", ".join(f"{j} {i1[j]:.2f} -> {i2[j]:.2f} A" for j in i1)
        verdict = "" if self.holds is None else ("; the check holds" if self.holds else
                                                  "; the check FAILS (ocp.mesh.check): not mesh-converged")
        return (f"{head}, objective {self.coarse_objective:.6g} -> {self.solve.objective:.6g} "
                f"({100 * self.objective_change:.2f} %), peak |U| {volts}, peak |i| {amps}{verdict}")
