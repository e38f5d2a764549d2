"""Re-simulation of an optimum with the forward simulator (STYLE 9; dymos ``simulate()``).

Open loop: the plant's explicit dynamics ``xdot = f(x, u, p)`` (mass-matrix solve, not the
residual the OCP used) integrated by CVODES (BDF, the pipeline's
:class:`biped_ocp.pipeline.integrate.Simulator`) from the optimum's x(0) with the optimal
voltages held piecewise constant on each interval (exactly the Radau transcription's control;
for Hermite-Simpson the midpoint value is held over the interval). The state differences at the
interval boundaries are the result; they measure the transcription error and, over a cycle of
an unstable hopping motion, its growth.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from biped_ocp.model.plant import Plant
from biped_ocp.pipeline.integrate import Simulator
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

    def summary(self) -> dict:
        """JSON-ready figures."""
        return {"max_joint_error_deg": self.max_joint_error_deg, "max_base_error_m": self.max_base_error_m,
                "success": self.success, "within_tolerance": self.within_tolerance, "tolerances": self.tolerances,
                "message": self.message, "max_error_by_label": self.max_error_by_label}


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
               atol: float = 1e-10) -> Resimulation:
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
    """
    settings = Integrator(rtol=rtol, atol=atol)
    h = np.diff(node_t)
    sims: dict = {}
    states = np.full_like(node_x, np.nan)
    states[0] = node_x[0]
    ok, msg = True, ""
    for k in range(len(h)):
        key = round(float(h[k]), 12)
        if key not in sims:
            sims[key] = _simulator(plant, float(h[k]), settings)
        out = sims[key].run(states[k], np.array([node_t[k], node_t[k] + h[k]]),
                            np.concatenate([u_interval[k], p_value]))
        if not out.stats.success:
            ok, msg = False, out.stats.message
            break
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
    tol = {"joint_deg": joint_tolerance_deg, "base_m": base_tolerance_m, "rtol": rtol, "atol": atol}
    return Resimulation(time=np.asarray(node_t), states=states, optimum=np.asarray(node_x), max_joint_error_deg=je,
                        max_base_error_m=be, max_error_by_label=by_label, success=ok,
                        within_tolerance=ok and je <= joint_tolerance_deg and be <= base_tolerance_m,
                        tolerances=tol, message=msg)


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
