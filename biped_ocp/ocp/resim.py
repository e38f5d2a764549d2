"""Re-simulation of an optimum with the forward simulator (as dymos' ``simulate()``).

Open loop: the plant's explicit dynamics ``xdot = f(x, u, p)`` (mass-matrix solve, not the
residual the OCP used) integrated by CVODES (BDF, the pipeline's
:class:`biped_ocp.pipeline.integrate.Simulator`) from the optimum's x(0) with the optimal
voltages held piecewise constant on each interval (exactly the Radau transcription's control;
for Hermite-Simpson the midpoint value is held over the interval). The state differences at the
interval boundaries are the result; they measure the transcription error and, over a cycle of
an unstable hopping motion, its growth. Each interval is integrated in :data:`SUBSTEPS` output
steps, so that the energies along the simulated motion are integrated (Simpson's rule) and compared
with the optimum's; joint velocities and motor currents are compared at the interval boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from biped_ocp.model.plant import Plant
from biped_ocp.pipeline.integrate import Simulator
from biped_ocp.results.verdicts import BETWEEN_POINTS_ALLOWANCE
from biped_ocp.spec.problem import Integrator


@dataclass(frozen=True)
class Resimulation:
    """Open-loop re-simulation over one cycle.

    Attributes
    ----------
    time : ndarray (N + 1,)
        Interval boundaries [s].
    states : ndarray (N + 1, nx)
        Simulated full states.
    optimum : ndarray (N + 1, nx)
        The OCP's states at the same times.
    max_joint_error_deg : float
        Largest actuated-joint angle difference [deg].
    max_base_error_m : float
        Largest base-height difference [m].
    max_error_by_label : dict of str -> float
        Largest difference of every q entry [m or rad].
    velocity_error : dict of str -> float
        Per actuated joint, the largest |v_sim - v_opt| at the boundaries over the joint's peak |v_opt| [1].
    current_error : dict of str -> float
        Per actuated joint, the largest |i_sim - i_opt| at the boundaries (the interval's voltage) over the
        joint's peak |i_opt| [1].
    current_error_a : dict of str -> float
        The same difference in amperes [A] (held against the tolerance's absolute floor).
    energy_j : dict of str -> float
        Along the simulated motion over the cycle, every joint: ``positive_work`` int max(U i, 0) dt,
        ``joule_losses`` int R i^2 dt, ``electrical_work`` int U i dt [J].
    fine_time : ndarray (N (SUBSTEPS + 1),)
        Output times of the simulated motion [s], SUBSTEPS + 1 per interval from its start to its end:
        every inner boundary twice, once with each interval's voltage, so that a signal that jumps
        with the voltage (the current where the inductance is neglected) is sampled on both sides of
        the jump and a trapezoidal integral over these samples does not smear it across the boundary.
    fine_states : ndarray (N (SUBSTEPS + 1), nx)
        Its states (NaN after a failure).
    fine_voltage : ndarray (N (SUBSTEPS + 1), nu)
        The voltage applied there [V] (the interval's).
    success : bool
        The integrator reached the end of the cycle.
    within_tolerance : bool
        Both errors within the problem's tolerances.
    tolerances : dict
        The tolerances used.
    message : str
    """

    time: np.ndarray
    states: np.ndarray
    optimum: np.ndarray
    max_joint_error_deg: float
    max_base_error_m: float
    max_error_by_label: dict
    success: bool
    within_tolerance: bool
    tolerances: dict
    message: str = ""
    velocity_error: dict = field(default_factory=dict)
    current_error: dict = field(default_factory=dict)
    energy_j: dict = field(default_factory=dict)
    current_error_a: dict = field(default_factory=dict)
    fine_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fine_states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    fine_voltage: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def summary(self) -> dict:
        """JSON-ready figures."""
        return {"max_joint_error_deg": self.max_joint_error_deg, "max_base_error_m": self.max_base_error_m,
                "velocity_error": self.velocity_error, "current_error": self.current_error,
                "current_error_a": self.current_error_a,
                "energy_j": self.energy_j, "success": self.success, "within_tolerance": self.within_tolerance,
                "tolerances": self.tolerances, "message": self.message, "max_error_by_label": self.max_error_by_label}

    def line(self) -> str:
        """The comparison in one line: angles, base, velocities and currents against their tolerances."""
        tol = self.tolerances
        v, i = max(self.velocity_error.values(), default=0.0), max(self.current_error.values(), default=0.0)
        floor = tol.get("current_floor_a", 0.0)
        amps = max(self.current_error_a.values(), default=0.0)
        held = f" ({amps:.2f} A, within the {floor:g} A floor)" if i > tol["current"] and amps <= floor else ""
        return (f"joint error {self.max_joint_error_deg:.3f} deg, base {self.max_base_error_m * 1e3:.2f} mm, velocity "
                f"{100 * v:.1f} % and current {100 * i:.1f} % of their peaks{held} -> "
                f"{'within' if self.within_tolerance else 'OUTSIDE'} tolerance ({tol['joint_deg']:g} deg, "
                f"{tol['base_m'] * 1e3:g} mm, {100 * tol['velocity']:g} %, {100 * tol['current']:g} % or "
                f"{floor:g} A)")


#: Output steps per interval of the open-loop re-simulation, and Simpson's weights over them (the
#: energies' quadrature on each interval).
SUBSTEPS = 4
_SIMPSON = np.array([1.0, 4.0, 2.0, 4.0, 1.0])

_SIMS: dict = {}


def _simulator(plant: Plant, dt: float, settings: Integrator) -> Simulator:
    key = (id(plant), round(dt, 15), settings)
    if key not in _SIMS:
        x = ca.SX.sym("x", plant.x.size)
        t = ca.SX.sym("t")
        u = ca.SX.sym("u", plant.u.size)
        p = ca.SX.sym("p", plant.p.size)
        ode = plant.f(x, u, p)
        _SIMS[key] = Simulator(x, t, ode, settings, dt, 1, p=ca.vertcat(u, p), chunk=1, name="ocp_resim")
    return _SIMS[key]


def resimulate(plant: Plant, node_t: np.ndarray, node_x: np.ndarray, u_interval: np.ndarray, p_value: np.ndarray,
               joint_tolerance_deg: float, base_tolerance_m: float, rtol: float = 1e-8,
               atol: float = 1e-10, velocity_tolerance: float = 0.1, current_tolerance: float = 0.1,
               current_floor_a: float = 0.0, rating_tolerance: float = BETWEEN_POINTS_ALLOWANCE) -> Resimulation:
    """Integrate the plant open loop with piecewise-constant voltages and compare with the optimum.

    Parameters
    ----------
    plant : Plant
    node_t : ndarray (N + 1,)
        Interval boundaries [s].
    node_x : ndarray (N + 1, nx)
        Optimal full states at the boundaries.
    u_interval : ndarray (N, nu)
        Voltage held on each interval [V].
    p_value : ndarray
        Plant parameters (the problem's contact, not a continuation stage's).
    joint_tolerance_deg, base_tolerance_m : float
        Tolerances that make ``within_tolerance``.
    velocity_tolerance, current_tolerance : float
        Largest velocity and current difference as a fraction of the joint's peak [1].
    current_floor_a : float
        A current difference up to this is accepted whatever the joint's peak [A].
    rating_tolerance : float
        Kept in ``tolerances["rating"]`` for the optimum's judge (:meth:`OcpOutcome.unresolved_ratings`): the
        largest excess over 1 of an imposed limit's utilization on this simulation [1].
    """
    settings = Integrator(rtol=rtol, atol=atol)
    h = np.diff(node_t)
    sims: dict = {}
    states = np.full_like(node_x, np.nan)
    states[0] = node_x[0]
    fine = np.full((len(h), SUBSTEPS + 1, node_x.shape[1]), np.nan)
    ok, msg = True, ""
    for k in range(len(h)):
        key = round(float(h[k]), 12)
        if key not in sims:
            sims[key] = _simulator(plant, float(h[k]) / SUBSTEPS, settings)
        out = sims[key].run(states[k], np.linspace(node_t[k], node_t[k] + h[k], SUBSTEPS + 1),
                            np.concatenate([u_interval[k], p_value]))
        if not out.stats.success:
            ok, msg = False, out.stats.message
            break
        fine[k] = out.states
        states[k + 1] = out.states[-1]
    lay = plant.x
    q_sim, q_opt = states[:, lay["q"]], node_x[:, lay["q"]]
    err = np.abs(q_sim - q_opt)
    names = plant.biped.robot.coordinate_names
    by_label = {n: float(np.nanmax(err[:, i])) for i, n in enumerate(names)}
    joints = [names.index(j) for j in plant.biped.actuated]
    base = [i for i, n in enumerate(names) if n.startswith("base")]
    je = float(np.degrees(np.nanmax(err[:, joints]))) if ok else float("inf")
    be = float(np.nanmax(err[:, base])) if ok and base else (0.0 if ok else float("inf"))
    tol = {"joint_deg": joint_tolerance_deg, "base_m": base_tolerance_m, "velocity": velocity_tolerance,
           "current": current_tolerance, "current_floor_a": current_floor_a, "rtol": rtol, "atol": atol,
           "rating": rating_tolerance}
    verr, ierr, ierr_a, energy = _rate_errors(plant, states, node_x, u_interval, p_value, ok) + \
        (_energies(plant, node_t, fine, u_interval, p_value) if ok else {},)
    within = ok and je <= joint_tolerance_deg and be <= base_tolerance_m and \
        max(verr.values(), default=0.0) <= velocity_tolerance and currents_held(ierr, ierr_a, current_tolerance,
                                                                                current_floor_a)
    fine_t = np.concatenate([np.linspace(node_t[k], node_t[k + 1], SUBSTEPS + 1) for k in range(len(h))])
    fine_u = np.repeat(u_interval, SUBSTEPS + 1, axis=0)
    return Resimulation(time=np.asarray(node_t), states=states, optimum=np.asarray(node_x), max_joint_error_deg=je,
                        max_base_error_m=be, max_error_by_label=by_label, success=ok, within_tolerance=within,
                        tolerances=tol, message=msg, velocity_error=verr, current_error=ierr, energy_j=energy,
                        current_error_a=ierr_a,
                        fine_time=fine_t, fine_states=fine.reshape(-1, node_x.shape[1]), fine_voltage=fine_u)


def currents_held(relative: dict, amperes: dict, tolerance: float, floor_a: float) -> bool:
    """Every joint's current difference within ``tolerance`` of its peak [1] or within ``floor_a`` [A]."""
    return all(relative[j] <= tolerance or amperes[j] <= floor_a for j in relative)


def _rate_errors(plant: Plant, states: np.ndarray, node_x: np.ndarray, u_interval: np.ndarray, p_value: np.ndarray,
                 ok: bool) -> tuple[dict, dict, dict]:
    """Per actuated joint: the largest velocity and current difference at the interval boundaries, each
    over the joint's peak on the optimum [1], and the current difference in amperes (inf where the
    simulation did not reach the end)."""
    act = plant.biped.actuated
    if not ok:
        return tuple({j: float("inf") for j in act} for _ in range(3))
    vidx = [plant.biped.robot.coordinate_names.index(j) for j in act]
    v_sim, v_opt = states[:, plant.x["v"]][:, vidx], node_x[:, plant.x["v"]][:, vidx]
    n = len(u_interval)
    names = plant.outputs.name_out()
    cur = names.index("current")
    i_sim = np.asarray(plant.outputs.map(n)(states[:n].T, u_interval.T, p_value)[cur].full()).T
    i_opt = np.asarray(plant.outputs.map(n)(node_x[:n].T, u_interval.T, p_value)[cur].full()).T

    def rel(a, b):
        return {j: float(np.max(np.abs(a[:, c] - b[:, c])) / max(np.max(np.abs(b[:, c])), 1e-12))
                for c, j in enumerate(act)}

    amps = {j: float(np.max(np.abs(i_sim[:, c] - i_opt[:, c]))) for c, j in enumerate(act)}
    return rel(v_sim, v_opt), rel(i_sim, i_opt), amps


def _energies(plant: Plant, node_t: np.ndarray, fine: np.ndarray, u_interval: np.ndarray,
              p_value: np.ndarray) -> dict:
    """The energy integrals along the simulated motion [J]: Simpson's rule on each interval's output steps
    ``fine`` (N, SUBSTEPS + 1, nx), from its start to its end, all with the interval's voltage (the
    integrand is one-sided at each boundary)."""
    n, m, nx = fine.shape
    names = plant.outputs.name_out()
    outs = plant.outputs.map(n * m)(fine.reshape(-1, nx).T, np.repeat(u_interval, m, axis=0).T, p_value)
    power = np.asarray(outs[names.index("electrical_power")].full()).T.reshape(n, m, -1)
    cur = np.asarray(outs[names.index("current")].full()).T.reshape(n, m, -1)
    res = np.asarray(p_value)[plant.p["resistance"]]
    terms = {"positive_work": np.maximum(power, 0.0), "joule_losses": res * cur**2, "electrical_work": power}
    h = np.diff(np.asarray(node_t, dtype=float)) / SUBSTEPS
    return {name: sum(float(np.sum(_SIMPSON[:, None] * f[k]) * h[k] / 3.0) for k in range(n))
            for name, f in terms.items()}


@dataclass(frozen=True)
class ClosedLoop:
    """The pipeline's step-3 controller tracking the optimal motion over several cycles.

    Attributes
    ----------
    time : ndarray
        Output times [s] (the pipeline's output step).
    q : ndarray (M, nq)
        Simulated coordinates.
    q_opt : ndarray (M, nq)
        The optimum's coordinates repeated periodically.
    max_joint_error_deg, rms_joint_error_deg : float
        Over all actuated joints and cycles.
    max_base_error_m : float
    max_voltage_v : float
        Largest |U| the controller commanded (after the supply clip).
    cycles : int
    success : bool
    within_tolerance : bool
    tolerances : dict
    """

    time: np.ndarray
    q: np.ndarray
    q_opt: np.ndarray
    max_joint_error_deg: float
    rms_joint_error_deg: float
    max_base_error_m: float
    max_voltage_v: float
    cycles: int
    success: bool
    within_tolerance: bool
    tolerances: dict

    def summary(self) -> dict:
        """JSON-ready figures."""
        return {k: getattr(self, k) for k in ("max_joint_error_deg", "rms_joint_error_deg", "max_base_error_m",
                                              "max_voltage_v", "cycles", "success", "within_tolerance",
                                              "tolerances")}


def closed_loop(biped, settings, node_t: np.ndarray, node_x: np.ndarray, point_t: np.ndarray,
                tau_m_points: np.ndarray, cycles: int, joint_tolerance_deg: float,
                base_tolerance_m: float, advance: np.ndarray | None = None) -> ClosedLoop:
    """Step 3 of the pipeline (motor PD + feedforward, voltage from eq. 1, supply clip) on the optimum.

    The optimum's reflected motor angles and rates (theta_c, dtheta_c) and joint-side motor torques
    (feedforward tau_mc) are repeated ``cycles`` times on the pipeline's output grid; the robot
    starts from the optimum's x(0).

    Parameters
    ----------
    biped : BipedModel
    settings : Pipeline
        The problem's pipeline settings (gains, integrator, output step).
    node_t, node_x : ndarray
        Optimal boundary times [s] and full states.
    point_t, tau_m_points : ndarray
        Collocation-point times [s] and joint-side motor torques (M, na) [N m].
    advance : ndarray (nq,), optional
        Change of q over one cycle (running: the base's step; default none): the optimum repeated
        is ``q(t mod T) + floor(t / T) advance``.
    """
    from biped_ocp.pipeline.steps import elastic_robot
    from biped_ocp.results import Trajectory

    period = float(node_t[-1])
    dt = settings.integrator.output_step_s
    n = int(round(cycles * period / dt))
    t = np.arange(n + 1) * dt
    phase = np.mod(t, period)
    lay = biped.plant("voltage").x

    def periodic(tk, yk):
        tt = np.concatenate([tk - period, tk, tk + period])
        yy = np.concatenate([yk, yk, yk])
        return np.column_stack([np.interp(phase, tt, yy[:, i]) for i in range(yy.shape[1])])

    theta_c = periodic(node_t, node_x[:, lay["theta"]])
    dtheta_c = periodic(node_t, node_x[:, lay["dtheta"]])
    tau_mc = periodic(point_t, tau_m_points)
    q_opt = periodic(node_t, node_x[:, lay["q"]])
    if advance is not None:
        q_opt = q_opt + np.floor(t / period + 1e-9)[:, None] * np.asarray(advance)[None, :]
    computed = Trajectory(t, {"theta_c": theta_c, "dtheta_c": dtheta_c, "tau_mc": tau_mc,
                              "ddtheta_c": np.gradient(dtheta_c, dt, axis=0)},
                          {k: biped.actuated for k in ("theta_c", "dtheta_c", "tau_mc", "ddtheta_c")})
    traj, res = elastic_robot(biped, computed, settings, node_x[0].copy(), t)
    m = len(traj.time)
    q = traj["q"]
    err = np.abs(q - q_opt[:m])
    joints = [biped.robot.coordinate_names.index(j) for j in biped.actuated]
    base = [i for i, c in enumerate(biped.robot.coordinate_names) if c.startswith("base")]
    ok = bool(res.stats.success)
    je = float(np.degrees(err[:, joints].max()))
    rms = float(np.degrees(np.sqrt(np.mean(err[:, joints] ** 2))))
    be = float(err[:, base].max()) if base else 0.0
    tol = {"joint_deg": joint_tolerance_deg, "base_m": base_tolerance_m}
    return ClosedLoop(time=traj.time, q=q, q_opt=q_opt[:m], max_joint_error_deg=je, rms_joint_error_deg=rms,
                      max_base_error_m=be, max_voltage_v=float(np.abs(traj["voltage"]).max()), cycles=cycles,
                      success=ok, within_tolerance=ok and je <= joint_tolerance_deg and be <= base_tolerance_m,
                      tolerances=tol)
