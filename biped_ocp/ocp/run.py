"""Solve a problem's OCP: initial guess, continuation, final solve, elastic diagnosis, re-simulation.

:func:`solve_ocp` is the one entry point (``api.optimize`` and ``biped-ocp optimize`` call it).
A solve that fails is an :class:`OcpOutcome` with ``success`` False, IPOPT's status and the most
violated named groups; nothing is raised for it.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from biped_ocp import progress, workers
from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.model.plant import CABLE_SMOOTHING_SCALE
from biped_ocp.ocp.guess import solution_guess
from biped_ocp.ocp.nlp import SolveResult
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.reduced import representative_label
from biped_ocp.ocp.resim import ClosedLoop, Resimulation, closed_loop, resimulate
from biped_ocp.ocp.running import RunningOcp, initial_guess, ocp_class
from biped_ocp.pipeline.run import build_reference, run_pipeline
from biped_ocp.results import PipelineResult, Trajectory
from biped_ocp.spec.loader import LoadedProblem
from biped_ocp.spec.ocp import ContinuationStage, StepControl


@dataclass(frozen=True)
class StageReport:
    """One solve of the continuation.

    Attributes
    ----------
    contact : dict
        Contact parameters of the stage, its mesh (``intervals``), ``transcription`` (the scheme in
        words) and ``symmetry``.
    status : str
    iterations : int
    objective : float
    wall_time_s : float
    start : str
        Where the stage started: the initial guess, the previous mesh's solution interpolated, or
        the previous stage warm (primal point only, or primal-dual with IPOPT's warm start).
    peak_voltage_v : dict
        Peak |U| per actuated joint of the solved model (both legs of a mirrored OCP equal) [V].
    kept : bool
        The stage belongs to the continuation whose result is reported (False: another start of a
        multi-start, ``ocp.starts``, that reached a worse optimum or failed).
    function_eval_s : float
        Of ``wall_time_s``, the time in the NLP's function evaluations (IPOPT's ``t_wall_nlp_*``) [s].
    """

    contact: dict
    status: str
    iterations: int
    objective: float
    wall_time_s: float
    start: str = ""
    peak_voltage_v: dict = field(default_factory=dict)
    kept: bool = True
    function_eval_s: float = 0.0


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
        States at the interval boundaries and the interval voltages.
    metrics : dict
        Cycle and flight time, clearance, peak voltage per joint, energies.
    resimulation : Resimulation or None
    elastic : dict or None
        Slack of each group from the elastic problem (when the solve failed).
    limits : dict
        Bounds of the groups and where they came from.
    guess : Trajectory
        The initial guess's states at the nodes (for the report).
    timing : dict
    metadata : dict
    closed_loop : ClosedLoop or None
    mesh_check : MeshRefinement or None
        The optimum re-solved on twice the intervals (``api.optimize(check_mesh=True)``, ``biped-ocp
        optimize --check-mesh``): how much the objective and each peak voltage move on a finer mesh.
    """

    problem_name: str
    success: bool
    solve: SolveResult
    stages: tuple[StageReport, ...]
    points: Trajectory
    nodes: Trajectory
    metrics: dict
    resimulation: Resimulation | None
    elastic: dict | None
    limits: dict
    timing: dict
    metadata: dict = field(default_factory=dict)
    closed_loop: ClosedLoop | None = None
    mesh_check: MeshRefinement | None = None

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
        rs, cl = self.resimulation, self.closed_loop
        if (rs is not None and not rs.within_tolerance) or (cl is not None and not cl.within_tolerance):
            return "implausible"
        return "unchecked" if rs is None else "ok"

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
            parts.append(f"the open-loop re-simulation of one cycle departs from the optimum by "
                         f"{rs.max_joint_error_deg:.2f} deg (joints) and {rs.max_base_error_m * 1e3:.1f} mm (base), "
                         f"beyond {rs.tolerances['joint_deg']:g} deg / {rs.tolerances['base_m'] * 1e3:g} mm")
        if cl is not None and not cl.within_tolerance:
            parts.append(f"the closed-loop re-simulation over {cl.cycles} cycles departs by {cl.max_joint_error_deg:.2f} "
                         f"deg and {cl.max_base_error_m * 1e3:.1f} mm, beyond {cl.tolerances['joint_deg']:g} deg / "
                         f"{cl.tolerances['base_m'] * 1e3:g} mm")
        open_loop_bad = rs is not None and not rs.within_tolerance
        cause = (" The transcription does not resolve the motion it claims (refine the mesh, bound the stance time "
                 "or the peak GRF)." if open_loop_bad else
                 " The open loop reproduces the optimum, so the transcription resolves it; the step-3 controller does "
                 "not hold the motion over the cycles (a gait the feedback cannot stabilize, or no voltage left for "
                 "the feedback: see the peak voltages).")
        return (f"The OCP {self.problem_name} solved ({self.solve.status}) but the optimum is implausible: "
                + "; ".join(parts) + "." + cause)

    def failure_paragraph(self) -> str:
        """One paragraph naming IPOPT's status and the violated groups with where."""
        bad = self.solve.violated(1e-6)
        groups = "; ".join(f"{g.name} (by {g.max_violation:.3g}, at {g.where})" for g in bad) or "none above 1e-6"
        text = (f"The OCP {self.problem_name} did not solve: IPOPT returned {self.solve.status} after "
                f"{self.solve.iterations} iterations. Most violated constraint groups at the returned point: {groups}.")
        if self.elastic:
            nz = [f"{k} (slack {v:.3g})" for k, v in self.elastic.get("slack", {}).items() if v > 1e-6]
            text += (" The elastic problem (one penalized slack per group) "
                     f"{'keeps nonzero slack on: ' + ', '.join(nz) if nz else 'needs no slack'}"
                     f" (elastic solve: {self.elastic.get('status')}).")
        return text


#: The transcribed OCP (and its IPOPT solver) of the last problem solved in this process, keyed by
#: everything it embeds (robot, actuators, contact structure, the ocp section); a second solve of the
#: same problem (another guess, another contact stage) skips the set-up.
_BUILT: dict[str, PeriodicOcp] = {}
#: Environment variable overriding the worker processes of a multi-start (default one per CPU, at
#: most one per start; 0 or 1: the starts run one after another in this process).
START_WORKERS_ENV = "BIPED_OCP_START_WORKERS"
#: What the multi-start workers run (set before the fork; only the start's index is sent).
_STARTS_JOB: dict = {}


def _problem_key(loaded: LoadedProblem) -> str:
    """What a transcribed problem embeds (robot, actuators, contact, the ocp section), as the prefix of
    its key in :data:`_BUILT`."""
    return loaded.problem.model_dump_json(exclude={"pipeline", "report", "description", "name", "sizing"}) + \
        repr(loaded.problem.sizing.current_limit_a)


def _transcribed(loaded: LoadedProblem, biped: BipedModel, reference, intervals: int,
                 symmetry: str, transcription=None) -> tuple[PeriodicOcp, bool]:
    """The problem's OCP on ``intervals`` with ``symmetry`` and ``transcription`` (None: the
    problem's), from :data:`_BUILT` or built and kept there; and whether it was built now."""
    spec = loaded.problem.ocp
    transcription = transcription or spec.transcription
    scheme = transcription.kind + (str(transcription.degree) if transcription.kind == "radau" else "")
    k = f"{_problem_key(loaded)}|{intervals}|{symmetry}|{scheme}"
    if k in _BUILT:
        return _BUILT[k], False
    own = (intervals, symmetry, transcription) == (spec.mesh.intervals, spec.symmetry, spec.transcription)
    sp = spec if own else spec.model_copy(
        update={"mesh": spec.mesh.model_copy(update={"intervals": intervals}), "symmetry": symmetry,
                "transcription": transcription})
    _BUILT[k] = ocp_class(sp)(biped, sp, reference, loaded.problem.sizing.current_limit_a)
    return _BUILT[k], True


def _parallel_starts(run_plan, count: int, n_workers: int, plan: list, ocp_for, setup: dict,
                     built_before: set) -> list[tuple[list[StageReport], SolveResult, PeriodicOcp]]:
    """The starts of a multi-start in ``n_workers`` forked processes.

    Every stage's NLP is transcribed and its derivative Functions generated here first (the set-up
    that dominates a cold start), so that the workers inherit them; each worker then runs whole
    continuations (:func:`solve_ocp`'s ``run_plan``) and sends back their stage reports and final
    result. The final stage's problem is the same object for every start.
    """
    with progress.stage(f"multi-start: every stage's NLP built once for {n_workers} worker processes"):
        prev = None
        for st in plan:
            ocp = ocp_for(st)
            if id(ocp) not in built_before:
                before = ocp.nlp.setup_time
                ocp.prepare(None if st is None else st.max_iter, interpolated=prev is not None and ocp is not prev)
                setup["s"] += ocp.nlp.setup_time - before
                built_before.add(id(ocp))
            prev = ocp
    final = ocp_for(plan[-1])
    _STARTS_JOB.update(run=run_plan, setup=setup, count=count)
    pool = workers.forked_pool(count, START_WORKERS_ENV)  # plain progress lines of each start
    failed = True
    runs = []
    try:
        pending = [pool.apply_async(_run_start, (k,)) for k in range(count)]
        # no bar here: the workers' lines would break it; a line per start as it is collected
        progress.note(f"multi-start: {count} starts in {n_workers} worker processes")
        for k, job in enumerate(pending):
            reports, res, built_s = workers.result(pool, job)
            setup["s"] += built_s
            runs.append((reports, res, final))
            progress.note(f"  start {k + 1} of {count} done: {res.status}, {sum(st.iterations for st in reports)} "
                          f"iterations in {len(reports)} stages, objective {res.objective:.6g}")
        failed = False
    finally:
        workers.close(pool, failed)
        _STARTS_JOB.clear()
    return runs


def _run_start(k: int) -> tuple[list[StageReport], SolveResult, float]:
    """A worker's start ``k``: its stage reports, final result and the solver set-up it added [s]."""
    setup = _STARTS_JOB["setup"]
    before = setup["s"]
    for ocp in _BUILT.values():  # solvers of an earlier solve in the parent write the parent's log files
        ocp.nlp.detach_logs()
    with progress.tagged(f"start {k + 1} of {_STARTS_JOB['count']}"):
        reports, res, _ = _STARTS_JOB["run"](k)
    return reports, res, setup["s"] - before


def multi_start_line(starts: list[dict]) -> str:
    """One line on a multi-start (``metadata["starts"]``): each start's final and which is reported."""
    finals = ", ".join((f"{st['objective']:.6g}" if st["success"] else st["status"])
                       + (" (reported)" if st["reported"] else "") for st in starts)
    return (f"multi-start: {len(starts)} runs of the continuation, finals {finals}; the result is the best of these "
            "local optima, not a global one")


def _contact_of(ocp: PeriodicOcp, p: np.ndarray) -> dict:
    lay = ocp.plant.p
    out = {"smoothing_m": float(p[lay["contact_smoothing"]][0]),
           "friction_velocity_m_per_s": float(p[lay["friction_velocity"]][0]),
           "stiffness_n_per_m_pow": float(p[lay["contact_stiffness"]][0]),
           "damping_width": float(p[lay["contact_damping_width"]][0])}
    if ocp.nlp_plant is not ocp.plant:  # smooth u-SEA cables
        out["cable_smoothing_nm"] = float(p[lay[CABLE_SMOOTHING_SCALE]][0]) * ocp.spec.cable_smoothing_nm
    return out


def _legs_text(symmetry: str | None) -> str:
    """``ocp.symmetry`` in words for the stage lines, e.g. ``", one leg mirrored"``."""
    if not symmetry:
        return ""
    return {"mirror": ", one leg mirrored", "none": ", both legs", "half_cycle": ", half cycle"}.get(
        symmetry, f", {symmetry}")


def stage_text(contact: dict) -> str:
    """A stage report's ``contact`` in words: mesh, scheme, legs, and the contact values, e.g. ``160
    intervals (Radau IIA degree 2), one leg mirrored; smoothing 0.1 mm, friction velocity 0.01 m/s,
    stiffness 2e+06 N/m^n, damping width 0.01`` (n the contact's exponent)."""
    legs = _legs_text(contact.get("symmetry"))
    parts = [f"smoothing {contact['smoothing_m'] * 1e3:.3g} mm",
             f"friction velocity {contact['friction_velocity_m_per_s']:.3g} m/s",
             f"stiffness {contact['stiffness_n_per_m_pow']:.3g} N/m^n", f"damping width {contact['damping_width']:.3g}"]
    if "cable_smoothing_nm" in contact:
        parts.append(f"cable smoothing {contact['cable_smoothing_nm']:.3g} N m")
    scheme = f" ({contact['transcription']})" if "transcription" in contact else ""
    mesh = f"{contact['intervals']} intervals{scheme}{legs}; " if "intervals" in contact else ""
    return mesh + ", ".join(parts)


#: Contact values of a stage report (:func:`_contact_of`) -> the ContinuationStage fields that set them.
_STAGE_FIELDS = {"smoothing_m": "contact_smoothing_m", "friction_velocity_m_per_s": "friction_velocity_m_per_s",
                 "stiffness_n_per_m_pow": "contact_stiffness_n_per_m_pow", "damping_width": "contact_damping_width",
                 "cable_smoothing_nm": "cable_smoothing_nm"}


def _midway(ocp: PeriodicOcp, p_from: np.ndarray, p_to: np.ndarray) -> ContinuationStage:
    """The stage halfway between two plant parameter vectors of ``ocp``: each contact value (and the
    u-SEA cable width) the geometric mean of the two, which halves the step in its logarithm (the
    shipped continuations divide them by about 3 per stage)."""
    a, b = _contact_of(ocp, p_from), _contact_of(ocp, p_to)
    return ContinuationStage(**{field: math.sqrt(a[key] * b[key]) for key, field in _STAGE_FIELDS.items()
                                if key in a})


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


def halve_contact_step(ocp: PeriodicOcp, st: ContinuationStage | None, warm: SolveResult, warm_p: np.ndarray,
                       res: SolveResult, pv: np.ndarray, control: StepControl,
                       attempt: Callable[[ContinuationStage | None, SolveResult, int, str, int | None],
                                         tuple[SolveResult, np.ndarray]],
                       cap: int | None = None) -> tuple[SolveResult, np.ndarray]:
    """Step control (``ocp.step_control``) of one contact step on one mesh, from ``warm`` (plant
    parameters ``warm_p``) to stage ``st``, whose first attempt gave ``res`` at parameters ``pv``.

    While the step's result fails or jumps (:class:`~biped_ocp.spec.ocp.StepControl`), a stage
    halfway (:func:`_midway`: each contact value the geometric mean of the two) is solved from the
    last accepted point and, where that one is accepted, ``st`` again from it; at most
    ``max_halvings`` halfway stages (none where the two parameter vectors are the same).
    ``attempt(stage, warm, h, why, cap)`` solves one of them (the halfway stage, or ``st`` itself) warm
    from ``warm`` with at most ``cap`` iterations (None: the stage's own limit) and returns its result
    and parameters (``h`` counts the halvings, ``why`` says what the step did). ``cap`` is the limit the
    first attempt had (:func:`step_iteration_cap`); every later attempt has it too, and where no
    attempt at ``st`` succeeded and one was stopped by it, ``st`` is solved once more from the last
    accepted point with its own limit. Returns the best successful attempt at ``st`` (none: the last one), also
    where an accepted halfway point is better: continuing from that point instead was measured
    worse (ocp_hopping's 4-start run, start 4: its final then failed after 1000 + 757 iterations,
    10 min instead of 6.5, against 10.21 from the best attempt). The NLP may be left at a halfway
    stage's parameters: the caller sets ``st``'s again.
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
    good = [a for a in attempts if a[0].success and math.isfinite(a[0].objective)]
    if not good and cut:  # the iteration limit may have cut a step that converges: once more, uncut
        res, pv = attempt(st, base, h, f"not solved within {cap} iterations per attempt", None)
        attempts.append((res, pv))
        good = [a for a in attempts[-1:] if a[0].success and math.isfinite(a[0].objective)]
    return min(good, key=lambda a: a[0].objective) if good else attempts[-1]


def stage_report(ocp: PeriodicOcp, pv: np.ndarray, res: SolveResult, start: str = "", **contact) -> StageReport:
    """The :class:`StageReport` of a solve of ``ocp`` at plant parameters ``pv``: its contact values,
    mesh and scheme (and the ``contact`` entries given), status, time and peak voltages."""
    return StageReport(contact={**_contact_of(ocp, pv), "intervals": ocp.spec.mesh.intervals,
                                "transcription": ocp.scheme.label, **contact},
                       status=res.status, iterations=res.iterations, objective=res.objective,
                       wall_time_s=res.timing["solve"], start=start, peak_voltage_v=_stage_peaks(ocp, res),
                       function_eval_s=sum(v for k, v in res.timing.items() if k.startswith("t_wall_nlp")))


def _stage_peaks(ocp: PeriodicOcp, res: SolveResult) -> dict:
    """Peak |U| per joint of the OCP's own (reduced) controls [V]."""
    u = np.asarray(res.values.get("u", np.zeros((0, 0))))
    return {j: float(np.max(np.abs(u[i]))) for i, j in enumerate(ocp.view.joint_names)} if u.size else {}


def extract(ocp: PeriodicOcp, res: SolveResult, p_value: np.ndarray) -> tuple[Trajectory, Trajectory, dict]:
    """Full-robot trajectories and figures of a solution."""
    view, plant, biped = ocp.view, ocp.plant, ocp.biped
    fun = ocp.evaluator()
    vals = fun(res.w, p_value)
    names = view.outputs.name_out()
    node_t, node_x, u_t, u, pt_t, pt_x = (np.asarray(v.full()) for v in vals[:6])
    energies = {k: float(v) for k, v in zip(ocp.cost_exprs, vals[6 + len(names):])}
    node_t, u_t, pt_t = node_t.ravel(), u_t.ravel(), pt_t.ravel()
    xf_nodes = view.full_states(node_x).T
    xf_pts = view.full_states(pt_x).T
    uf = view.full_controls(u).T
    # full outputs at the points (both legs) from the full plant on the expanded states
    n_pts = len(pt_t)
    u_pts = uf[ocp.disc.points.interval] if ocp.scheme.name == "radau" else uf
    if isinstance(ocp, RunningOcp):  # the full cycle from the half (legs swapped)
        node_t, xf_nodes, uf, pt_t, xf_pts, u_pts = ocp.unroll(node_t, xf_nodes, uf, pt_t, xf_pts, u_pts, u_t)
        n_pts = len(pt_t)
    full = plant.outputs.map(n_pts)(xf_pts.T, u_pts.T, p_value)
    fo = {n: np.asarray(v.full()).T for n, v in zip(plant.outputs.name_out(), full)}
    lay = plant.x
    act = biped.actuated
    coords = biped.robot.coordinate_names
    frames = biped.robot.contact_frames
    sig = {"q": xf_pts[:, lay["q"]], "v": xf_pts[:, lay["v"]], "theta": xf_pts[:, lay["theta"]],
           "dtheta": xf_pts[:, lay["dtheta"]], "voltage": fo["voltage"], "current": fo["current"],
           "motor_speed": fo["motor_speed"], "joint_motor_torque": fo["joint_motor_torque"],
           "spring_torque": fo["spring_torque"], "electrical_power": fo["electrical_power"],
           "grf_z": fo["grf"][:, 2::3], "grf_x": fo["grf"][:, 0::3], "contact_z": fo["contact_positions"][:, 2::3]}
    cols = {"q": coords, "v": coords, "grf_z": biped.feet, "grf_x": biped.feet, "contact_z": frames}
    cols.update({k: act for k in ("theta", "dtheta", "voltage", "current", "motor_speed", "joint_motor_torque",
                                  "spring_torque", "electrical_power")})
    points = Trajectory(pt_t, sig, cols)
    nodes = Trajectory(node_t, {"x": xf_nodes, "u": np.vstack([uf, uf[:1]]) if ocp.scheme.name == "radau" else uf},
                       {"x": plant.x.labels, "u": act})
    period = float(node_t[-1])
    grf_tot = sig["grf_z"].sum(axis=1)
    air = grf_tot < 1e-3 * biped.weight
    # flight time: quadrature weights of the points in the air (resolution: one point spacing)
    wts = np.diff(np.concatenate([[0.0], pt_t]))
    flight = float(np.sum(wts[air]))
    n_f = ocp.n_flight
    mid = int(ocp.scheme.node_columns(ocp.spec.mesh.intervals)[n_f // 2]) if ocp.flight else None
    metrics = {"cycle_time_s": period, "flight_time_s": flight,
               "flight_phase_s": float(node_t[n_f]) if ocp.flight else 0.0,
               "peak_voltage_v": {j: float(np.max(np.abs(uf[:, i]))) for i, j in enumerate(act)},
               "peak_current_a": {j: float(np.max(np.abs(sig["current"][:, i]))) for i, j in enumerate(act)},
               "peak_grf_bw": float(grf_tot.max() / biped.weight),
               "energy_j": energies, "objective": res.objective,
               "min_contact_height_in_flight_m": float(sig["contact_z"][air].min()) if air.any() else None,
               "max_lowest_contact_height_m": float(sig["contact_z"].min(axis=1).max()),
               "base_height_range_m": float(np.ptp(sig["q"][:, coords.index("base_z")])) if "base_z" in coords
               else None}
    if mid is not None:
        mid_out = ocp.view.outputs(node_x[:, n_f // 2], u[:, 0], p_value)
        lowest = mid_out[list(names).index("contact_positions")].full().ravel()[2::3]
        metrics["clearance_mid_flight_m"] = float(lowest.min())
    if isinstance(ocp, RunningOcp):
        metrics.update(ocp.gait_metrics(points, nodes))
    return points, nodes, metrics


def elastic_diagnosis(ocp: PeriodicOcp, warm: SolveResult) -> dict:
    """Re-solve with one penalized slack per inequality group; the groups whose slack stays > 0."""
    from biped_ocp.ocp.elastic import solve_elastic

    return solve_elastic(ocp, warm)


def solve_ocp(loaded: LoadedProblem, biped: BipedModel | None = None,
              pipeline_result: PipelineResult | None = None, resim: bool = True,
              check: Callable[[str], None] | None = None) -> OcpOutcome:
    """Solve the problem's ``ocp`` section.

    Parameters
    ----------
    loaded : LoadedProblem
        Must have an ``ocp`` section.
    biped : BipedModel, optional
    pipeline_result : PipelineResult, optional
        Reuse a pipeline run for the initial guess.
    resim : bool
        Re-simulate the optimum open loop.
    check : callable, optional
        Called with a stage name before each continuation stage and before the re-simulations
        (a batch job's wall-time limit raises from it).
    """
    from biped_ocp.errors import UserError

    spec = loaded.problem.ocp
    if spec is None:
        raise UserError(f"{loaded.path}: the problem has no 'ocp' section; add one (see problems/ocp_hopping.yaml)")
    if spec.design is not None:  # co-design: start, free design, rounded re-solve (ocp/codesign.py)
        from biped_ocp.ocp.codesign import solve_codesign

        return solve_codesign(loaded, biped, pipeline_result, resim)
    t_start = _time.perf_counter()
    biped = biped or build_biped(loaded.problem, loaded.base_dir)
    reference = build_reference(loaded, biped)
    timing = {}
    t0 = _time.perf_counter()
    if pipeline_result is None:
        pipeline_result = run_pipeline(loaded, biped, reference)
    timing["pipeline_s"] = _time.perf_counter() - t0
    t0 = _time.perf_counter()
    key = _problem_key(loaded)
    if not any(k.startswith(key) for k in _BUILT):
        _BUILT.clear()  # the transcribed problems of one problem kept per process (solvers hold expanded graphs)
    setup = {"s": 0.0, "reused": True}

    def ocp_for(st) -> PeriodicOcp:
        """The transcribed problem of a stage (its mesh and symmetry; None: the problem's own)."""
        n = st.intervals if st is not None and st.intervals else spec.mesh.intervals
        sym = st.symmetry if st is not None and st.symmetry else spec.symmetry
        ocp, built = _transcribed(loaded, biped, reference, n, sym, None if st is None else st.transcription)
        if built:
            setup["reused"] = False
        return ocp

    plan = list(spec.continuation) + [None]
    first = ocp_for(plan[0])
    guess = initial_guess(first, pipeline_result, loaded.problem.reference.cycle_s)
    timing["transcription_s"] = _time.perf_counter() - t0
    final_p = first.plant.p_value()
    built_before = set()
    count = spec.starts.count
    first.set_guess(guess)
    start_guess = first.nlp.guesses()  # every block, also those the guess leaves at their defaults

    def solve_stage(ocp: PeriodicOcp, st, label: str, warm: SolveResult | None, interpolated: bool, start: str,
                    reports: list[StageReport], cap: int | None = None) -> tuple[SolveResult, np.ndarray]:
        """One stage solved, reported (progress and a StageReport); its result and plant parameters.
        ``cap``: the step control's iteration limit of this attempt (None: the stage's own)."""
        pv = ocp.set_stage(st)
        n = ocp.spec.mesh.intervals
        was_built = id(ocp) in built_before
        built_s = ocp.nlp.setup_time  # grows by every solver built (a warm start builds its own once)
        contact = _contact_of(ocp, pv)
        cable = f", cable smoothing {contact['cable_smoothing_nm']:g} N m" if "cable_smoothing_nm" in contact else ""
        legs = _legs_text(ocp.spec.symmetry)
        with progress.stage(f"OCP {label}: {n} intervals ({ocp.scheme.label}){legs}, contact smoothing {contact['smoothing_m']:g} m"
                            f"{cable}" + ("" if was_built else " (building the NLP's derivatives)")):
            res = ocp.solve(warm, cap or (None if st is None else st.max_iter), interpolated=interpolated)
        # Ctrl-C inside IPOPT without the CLI's handler (library use): CasADi swallows it; under the
        # CLI, Nlp.solve raises the recorded signal first
        if res.status == "User_Requested_Stop":
            raise KeyboardInterrupt
        progress.note(f"  {res.status}, {res.iterations} iterations, objective {res.objective:.6g}")
        why = ocp.nlp.point_derivatives_used
        if not was_built and why not in (None, "yes"):  # once per NLP: slower derivatives, and why
            progress.note(f"  per-point derivatives not used: {why}; CasADi's derivatives of the expanded NLP instead")
        setup["s"] += ocp.nlp.setup_time - built_s
        built_before.add(id(ocp))
        reports.append(stage_report(ocp, pv, res, start=start, symmetry=ocp.spec.symmetry))
        return res, pv

    def halve_steps(ocp: PeriodicOcp, st, label: str, of: str, warm: SolveResult, warm_p: np.ndarray,
                    res: SolveResult, pv: np.ndarray, reports: list[StageReport],
                    first_cap: int | None) -> tuple[SolveResult, np.ndarray]:
        """:func:`halve_contact_step` with each attempt reported (progress, StageReport); ``of`` is the
        start's "(start k of K)" suffix, ``first_cap`` the iteration cap the first attempt had."""
        def attempt(stage, base: SolveResult, h: int, why: str, cap: int | None) -> tuple[SolveResult, np.ndarray]:
            if check is not None:
                check(f"OCP stage {len(reports) + 1}{of}")
            if stage is st:
                start = f"warm, from the halfway stage ({h})" if base is not warm else "warm"
                if cap is None and first_cap is not None:  # the last attempt, without the step control's cap
                    start += f"; {why}: its own iteration limit"
                return solve_stage(ocp, st, f"{label}{of}", base, False, start, reports, cap)
            return solve_stage(ocp, stage, f"{label}, step halved ({h}){of}", base, False,
                               f"warm; the step to {label} {why}: halfway", reports, cap)

        out = halve_contact_step(ocp, st, warm, warm_p, res, pv, spec.step_control, attempt, first_cap)
        ocp.set_stage(st)  # the stage's own parameters again
        return out

    def run_plan(k: int) -> tuple[list[StageReport], SolveResult, PeriodicOcp]:
        """The whole continuation from start k: the initial guess itself (k = 0), or perturbed with
        the seed k (:meth:`Nlp.perturb_guess`, ``ocp.starts``)."""
        for name, value in start_guess.items():
            first.nlp.set_guess(name, value)
        if k:
            first.nlp.perturb_guess(spec.starts.spread, seed=k)
        origin = f"initial guess perturbed ({spec.starts.spread:g} of each scale, seed {k})" if k else "initial guess"
        of = f" (start {k + 1} of {count})" if count > 1 else ""
        reports = []
        warm, prev, prev_p, res = None, first, None, None
        for st in plan:
            if check is not None:
                check(f"OCP stage {len(reports) + 1}{of}")
            ocp = ocp_for(st)
            n = ocp.spec.mesh.intervals
            start = origin if warm is None else ("warm, primal-dual" if spec.solver.warm_start else "warm, primal only")
            interpolated = ocp is not prev
            if interpolated:  # mesh or symmetry continuation: interpolate the previous stage's solution
                ocp.set_guess(solution_guess(prev, warm, prev_p, ocp))
                was = ([f"{prev.spec.mesh.intervals} intervals"] if prev.spec.mesh.intervals != n else []) + \
                    ([prev.scheme.label] if prev.scheme != ocp.scheme else [])
                parts = ["interpolated from " + " of ".join(was)] if was else []
                if prev.spec.symmetry != ocp.spec.symmetry:
                    parts.append("the mirrored solution, left leg copied" if prev.spec.symmetry == "mirror"
                                 else "the both-legs solution, right leg kept")
                start = "; ".join(parts)
                # same mesh, mirrored -> both legs: the multipliers carry over too (halved per leg row)
                warm = ocp.nlp.represented_warm_start(prev.nlp, warm, representative_label) \
                    if prev.spec.mesh.intervals == n and prev.scheme == ocp.scheme \
                    and (prev.spec.symmetry, ocp.spec.symmetry) == ("mirror", "none") and spec.solver.warm_start else None
                if warm is not None:
                    start += ", with its multipliers"
                interpolated = warm is None
            label = "final" if st is None else f"continuation {len(reports) + 1}"
            stepped = not interpolated and warm is not None and ocp is prev
            cap = step_iteration_cap(spec.step_control, None if st is None else st.max_iter,
                                     spec.solver.max_iter) if stepped else None
            res, pv = solve_stage(ocp, st, label + of, warm, interpolated, start, reports, cap)
            if stepped:  # a contact step on one mesh: halve it where it fails or jumps (ocp.step_control)
                res, pv = halve_steps(ocp, st, label, of, warm, prev_p, res, pv, reports, cap)
            if res.success or warm is None:
                warm, prev, prev_p = res, ocp, pv
        return reports, res, ocp

    n_workers = workers.worker_count(count, START_WORKERS_ENV) if count > 1 else 0
    if n_workers:
        runs = _parallel_starts(run_plan, count, n_workers, plan, ocp_for, setup, built_before)
    else:
        runs = [run_plan(k) for k in range(count)]
    # multi-start: the best successful final objective; none successful: the first start's result
    solved = [r for r in runs if r[1].success and math.isfinite(r[1].objective)]
    best = min(solved, key=lambda r: r[1].objective) if solved else runs[0]
    _, res, ocp = best
    starts = [{"start": k + 1, "seed": k, "status": r[1].status, "objective": float(r[1].objective),
               "success": bool(r[1].success), "iterations": int(sum(st.iterations for st in r[0])),
               "reported": r is best} for k, r in enumerate(runs)] if count > 1 else None
    if starts is not None:
        progress.note(multi_start_line(starts))
    stages = [st if r is best else replace(st, kept=False) for r in runs for st in r[0]]
    timing["setup_s"] = setup["s"]
    timing["reused_solver"] = setup["reused"]
    timing["solve_s"] = sum(s_.wall_time_s for s_ in stages)  # summed over the starts, also those run in parallel
    if n_workers:
        timing["start_workers"] = n_workers
    points, nodes, metrics = extract(ocp, res, final_p)
    elastic = None
    if not res.success and spec.elastic.enabled:
        try:
            ocp.nlp.release()  # the elastic problem builds its own solver: do not hold two at once
            elastic = elastic_diagnosis(ocp, res)
        except ImportError:  # pragma: no cover
            elastic = None
    if check is not None:
        check("OCP re-simulation")
    rs, cl = resimulate_optimum(ocp, biped, loaded, nodes, points, final_p, timing) if resim and res.success else \
        (None, None)
    timing["total_s"] = _time.perf_counter() - t_start
    meta = {**outcome_metadata(loaded, ocp, biped),
            "pipeline_peak_voltage_v": _pipeline_peaks(pipeline_result, biped, loaded.problem.reference.cycle_s,
                                                       spec.settle_cycles),
            "pipeline_tracking_error_deg": _pipeline_tracking(pipeline_result, biped, loaded.problem.reference.cycle_s,
                                                              spec.settle_cycles)}
    if starts is not None:
        meta["starts"] = starts
    limits = {"values": ocp.limits.values, "sources": ocp.limits.sources}
    return OcpOutcome(problem_name=loaded.problem.name, success=res.success, solve=res, stages=tuple(stages),
                      points=points, nodes=nodes, metrics=metrics, resimulation=rs, elastic=elastic, limits=limits,
                      timing=timing, metadata=meta, closed_loop=cl)


def resimulate_optimum(ocp: PeriodicOcp, biped: BipedModel, loaded: LoadedProblem, nodes: Trajectory,
                       points: Trajectory, p_value: np.ndarray, timing: dict) -> tuple:
    """Open-loop re-simulation of an optimum over one cycle and, if the problem asks, the closed loop.

    Returns ``(open_loop, closed_loop)`` (the latter None without ``closed_loop_cycles``); the wall
    times go into ``timing`` (``resimulation_s``, ``closed_loop_s``).
    """
    r = ocp.spec.resimulation
    t0 = _time.perf_counter()
    u_int = nodes["u"][:len(nodes.time) - 1] if ocp.scheme.name == "radau" else nodes["u"][1::2]
    rs = resimulate(ocp.plant, nodes.time, nodes["x"], u_int, p_value, r.joint_tolerance_deg, r.base_tolerance_m,
                    r.rtol, r.atol)
    timing["resimulation_s"] = _time.perf_counter() - t0
    cl = None
    if r.closed_loop_cycles:
        t0 = _time.perf_counter()
        with progress.stage(f"closed-loop re-simulation over {r.closed_loop_cycles} cycles"):
            cl = closed_loop(biped, loaded.problem.pipeline, nodes.time, nodes["x"], points.time,
                             points["joint_motor_torque"], r.closed_loop_cycles, r.closed_loop_joint_tolerance_deg,
                             r.closed_loop_base_tolerance_m,
                             advance=nodes["x"][-1, ocp.plant.x["q"]] - nodes["x"][0, ocp.plant.x["q"]]
                             if isinstance(ocp, RunningOcp) else None)
        timing["closed_loop_s"] = _time.perf_counter() - t0
    return rs, cl


def outcome_metadata(loaded: LoadedProblem, ocp: PeriodicOcp, biped: BipedModel) -> dict:
    """The metadata every OCP outcome carries: transcription, mesh, NLP size, robot, weights."""
    spec = ocp.spec
    return {"problem": loaded.problem.name, "transcription": spec.transcription.model_dump(),
            "intervals": spec.mesh.intervals, "symmetry": spec.symmetry, "segments": [list(s) for s in ocp.segments],
            "variables": int(ocp.nlp._w().numel()), "constraints": int(ocp.nlp._g_open().numel()),
            "actuated": list(biped.actuated), "feet": list(biped.feet), "mass_kg": biped.mass,
            "supply_voltage_v": biped.supply_voltage, "objective_weights": spec.objective.model_dump(),
            "hessian": spec.solver.hessian if ocp.nlp.point_derivatives_used in (None, "yes") else
            f"expanded (per_point asked: {ocp.nlp.point_derivatives_used})"}


def _cycle_window(result: PipelineResult, cycle_s: float, settle: int) -> np.ndarray:
    t = result.elastic.time
    t0 = min(settle * cycle_s, max(t[-1] - cycle_s, 0.0))
    t0 = math.floor(t0 / cycle_s + 1e-9) * cycle_s
    return (t >= t0 - 1e-9) & (t <= t0 + cycle_s + 1e-9)


def _pipeline_peaks(result: PipelineResult, biped: BipedModel, cycle_s: float, settle: int) -> dict:
    """Peak |U| per joint of the pipeline's step 3 over the settled cycle [V] (the commanded, clipped voltage)."""
    sel = _cycle_window(result, cycle_s, settle)
    u = result.elastic["voltage"][sel]
    return {j: float(np.max(np.abs(u[:, i]))) for i, j in enumerate(biped.actuated)}


def _pipeline_tracking(result: PipelineResult, biped: BipedModel, cycle_s: float, settle: int) -> dict:
    """Largest |q_el - q_d| per joint of step 3 over the settled cycle [deg]."""
    sel = _cycle_window(result, cycle_s, settle)
    q = result.elastic["q"][sel][:, biped.actuated_index]
    qd = result.reference["q_d"][sel]
    return {j: float(np.degrees(np.max(np.abs(q[:, i] - qd[:, i])))) for i, j in enumerate(biped.actuated)}


@dataclass(frozen=True)
class MeshRefinement:
    """The problem re-solved on a finer mesh from an optimum (:func:`refine_mesh`).

    Attributes
    ----------
    intervals : tuple of int
        Coarse and fine interval counts.
    solve : SolveResult
        The fine mesh's solve.
    metrics : dict
        Its figures (as :attr:`OcpOutcome.metrics`).
    wall_time_s : float
        Set-up and solve of the fine mesh [s].
    coarse_objective : float
        The refined optimum's objective.
    coarse_peak_voltage_v : dict of str -> float
        Its peak |U| per actuated joint [V].
    """

    intervals: tuple[int, int]
    solve: SolveResult
    metrics: dict
    wall_time_s: float
    coarse_objective: float
    coarse_peak_voltage_v: dict

    @property
    def objective_change(self) -> float:
        """|J_fine - J_coarse| / |J_coarse| [1]."""
        return abs(self.solve.objective - self.coarse_objective) / abs(self.coarse_objective)

    @property
    def peak_voltage_change_v(self) -> dict:
        """|peak |U|_fine - peak |U|_coarse| per actuated joint [V]."""
        fine = self.metrics["peak_voltage_v"]
        return {j: abs(fine[j] - v) for j, v in self.coarse_peak_voltage_v.items()}

    def within(self, rel_objective: float, volts: float) -> bool:
        """Solved, and objective and every peak voltage within the tolerances."""
        return self.solve.success and self.objective_change <= rel_objective and \
            max(self.peak_voltage_change_v.values()) <= volts

    def summary(self) -> dict:
        """Plain figures for summary.json: meshes, the fine solve's status, iterations, objective and
        peak voltages, and the changes against the coarse mesh."""
        return {"intervals": list(self.intervals), "status": self.solve.status, "success": self.solve.success,
                "iterations": self.solve.iterations, "objective": self.solve.objective,
                "objective_change": self.objective_change, "peak_voltage_v": self.metrics.get("peak_voltage_v"),
                "peak_voltage_change_v": self.peak_voltage_change_v, "wall_time_s": self.wall_time_s}

    def line(self) -> str:
        """The check in one line: both meshes' objectives and peak voltages."""
        n, n2 = self.intervals
        head = f"mesh check ({n} -> {n2} intervals, from this optimum): {self.solve.status}"
        if not self.solve.success:
            return head + "; the finer mesh gives no figures"
        u1, u2 = self.coarse_peak_voltage_v, self.metrics["peak_voltage_v"]
        volts = ", ".join(f"{j} {u1[j]:.2f} -> {u2[j]:.2f} V" for j in u1)
        return (f"{head}, objective {self.coarse_objective:.6g} -> {self.solve.objective:.6g} "
                f"({100 * self.objective_change:.2f} %), peak |U| {volts}")


#: Barrier start of a refinement from an optimum (:func:`refine_mesh`, ``--check-mesh``): measured on
#: ocp_hopping, 160 -> 320 intervals, 1e-5 converged (44 iterations) where the problem's 1e-3 did not.
REFINE_MU_INIT = 1e-5


def refine_mesh(loaded: LoadedProblem, biped: BipedModel, outcome: OcpOutcome, factor: int = 2,
                mu_init: float | None = None, levels: int = 1) -> tuple[MeshRefinement, ...]:
    """The problem of ``outcome`` (solved on the problem's mesh, at its own contact) re-solved on
    ``factor`` times the intervals, started from that optimum interpolated (:func:`solution_guess`)
    with the problem's start from another mesh (a monotone barrier from ``mu_init``, default the
    problem's ``ocp.solver.mesh_start_mu_init``); ``levels`` > 1 refines each fine optimum again
    (N, 2 N, 4 N, ...: each :class:`MeshRefinement` against the level before it).

    A start close to an optimum wants a small ``mu_init``: measured on ocp_hopping (160 -> 320
    intervals, Radau IIA degree 3), 1e-3 wandered off (1000 iterations, objective 26.7 from 4.575)
    where 1e-5 reached IPOPT's acceptable level in 130 iterations (4.527).
    """
    spec = loaded.problem.ocp
    n = spec.mesh.intervals
    reference = build_reference(loaded, biped)
    src, _ = _transcribed(loaded, biped, reference, n, spec.symmetry)  # the one that solved it, if kept
    src.set_stage()
    kept = src
    coarse_res, coarse_metrics = outcome.solve, outcome.metrics
    out = []
    for _ in range(levels):
        fine = spec.model_copy(update={"mesh": spec.mesh.model_copy(update={"intervals": factor * n})})
        if mu_init is not None:
            fine = fine.model_copy(update={"solver": fine.solver.model_copy(update={"mesh_start_mu_init": mu_init})})
        t0 = _time.perf_counter()
        tgt = ocp_class(fine)(biped, fine, reference, loaded.problem.sizing.current_limit_a)
        p = tgt.set_stage()
        with progress.stage(f"mesh refinement: {n} -> {factor * n} intervals (its NLP built, then solved)"):
            tgt.set_guess(solution_guess(src, coarse_res, p, tgt))
            res = tgt.solve(interpolated=True)
        progress.note(f"  {res.status}, {res.iterations} iterations, objective {res.objective:.6g}")
        _, _, metrics = extract(tgt, res, p)
        out.append(MeshRefinement((n, factor * n), res, metrics, _time.perf_counter() - t0, coarse_res.objective,
                                  coarse_metrics["peak_voltage_v"]))
        if not res.success:
            break
        if src is not kept:
            src.nlp.release()  # an intermediate level's solver (the problem's own stays kept)
        src, coarse_res, coarse_metrics, n = tgt, res, metrics, factor * n
    return tuple(out)


def multiplier_check(ocp: PeriodicOcp, res: SolveResult, group: str, delta: float) -> dict:
    """Finite-difference check of a group's multipliers: relax its bounds by ``delta`` and re-solve.

    The first-order prediction of the objective change is ``-delta * sum |lambda|`` (every bound
    of the group moved outward by ``delta``, physical units). The problem is restored afterwards.

    Returns
    -------
    dict
        ``predicted``, ``measured`` objective changes, their ``ratio``, the re-solve's status.
    """
    g = res.group(group)
    ocp.nlp.relax(group, delta)
    try:
        relaxed = ocp.solve(res)
    finally:
        ocp.nlp.relax(group, -delta)
    predicted = -delta * g.multiplier_sum
    measured = relaxed.objective - res.objective
    return {"group": group, "delta": delta, "predicted": predicted, "measured": measured,
            "ratio": measured / predicted if predicted else float("nan"), "status": relaxed.status,
            "iterations": relaxed.iterations}
