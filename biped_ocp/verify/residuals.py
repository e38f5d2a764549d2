"""Verification of simulated trajectories with the CasADi model .

Residuals of the paper's eqs. (1)-(5), of the plant's implicit form and of the rigid-body
dynamics, evaluated with CasADi functions of the model along the recorded step-1 and step-3
trajectories. (The tolerance re-run, which needs the pipeline, is
:func:`biped_ocp.pipeline.tolerance.convergence_check`.)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from biped_ocp.model.biped import BipedModel
from biped_ocp.results import PipelineResult, Trajectory


def _map(fun: ca.Function, *columns: np.ndarray) -> np.ndarray:
    """Evaluate ``fun`` on every row of the given (N, k) arrays; returns (N, m)."""
    n = columns[0].shape[0]
    out = fun.map(n)(*[np.atleast_2d(c.T) if c.ndim == 2 else c[None, :] for c in columns])
    return np.array(out).T


def _stat(residual: np.ndarray, scale: float) -> dict[str, float]:
    r = np.abs(residual)
    return {"max_abs": float(r.max()) if r.size else 0.0, "rms": float(np.sqrt(np.mean(r**2))) if r.size else 0.0,
            "scale": float(scale), "max_rel": float(r.max() / scale) if r.size and scale > 0 else 0.0}


def _central_difference(v: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(v, dt, axis=0, edge_order=2)


def rigid_body_residual(biped: BipedModel, traj: Trajectory, joint_torque: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """``M(q) a + b(q, v) - S tau - tau_ext(q, v) - tau_passive(q)`` per sample (N, nq) [N or N m]."""
    q, v = ca.SX.sym("q", biped.nq), ca.SX.sym("v", biped.nq)
    a, tau = ca.SX.sym("a", biped.nq), ca.SX.sym("tau", biped.na)
    _, tau_ext = biped.contact_expr(q, v)
    res = biped.dynamics.rnea_expr(q, v, a) - ca.DM(biped.selection) @ tau - tau_ext - biped.passive_expr(q)
    fun = ca.Function("rigid_body_residual", [q, v, a, tau], [res])
    return _map(fun, traj["q"], traj["v"], accel, joint_torque)


def actuator_residuals(biped: BipedModel, result: PipelineResult) -> dict[str, np.ndarray]:
    """Residuals of eqs. (1)-(5) per sample and actuated joint.

    Returns
    -------
    dict
        ``eq1`` voltage [V], ``eq2`` spring torque [N m], ``eq3`` motor dynamics [N m] (recorded
        accelerations), ``eq3_fd`` (finite-differenced motor accelerations), ``eq4`` [rad], ``eq5`` [N m].
    """
    e, c, s = result.elastic, result.computed, result.stiff
    n = len(e.time)
    out = {k: np.zeros((n, biped.na)) for k in ("eq1", "eq2", "eq3", "eq3_fd")}
    ns = min(len(c.time), len(s.time))
    out["eq4"] = np.zeros((ns, biped.na))
    out["eq5"] = np.zeros((ns, biped.na))
    dt = float(e.time[1] - e.time[0]) if n > 1 else 1.0
    ddth_fd = _central_difference(e["dtheta"], dt) if n > 2 else e["ddtheta"]
    sym = {k: ca.SX.sym(k) for k in ("u", "i", "w", "tau_el", "th", "q", "dth", "dq", "tau_m", "ddth",
                                      "thc", "dthc", "ddthc", "tau_st", "tau_mc")}
    for j, unit in enumerate(biped.units):
        m, tr = unit.motor, unit.transmission
        eq1 = ca.Function("eq1", [sym["u"], sym["i"], sym["w"]],
                          [sym["u"] - m.voltage(m.torque_constant * sym["i"], sym["w"])])
        eq2 = ca.Function("eq2", [sym["tau_el"], sym["th"], sym["q"], sym["dth"], sym["dq"]],
                          [sym["tau_el"] - tr.torque(sym["th"], sym["q"], sym["dth"], sym["dq"])])
        eq3 = ca.Function("eq3", [sym["ddth"], sym["dth"], sym["tau_m"], sym["tau_el"]],
                          [unit.reflected_inertia * sym["ddth"] + unit.reflected_damping * sym["dth"]
                           - (sym["tau_m"] - sym["tau_el"])])
        eq4 = ca.Function("eq4", [sym["thc"], sym["tau_st"], sym["q"]],
                          [sym["thc"] - (sym["tau_st"] / tr.stiffness + sym["q"])])
        eq5 = ca.Function("eq5", [sym["tau_mc"], sym["ddthc"], sym["dthc"], sym["tau_st"]],
                          [sym["tau_mc"] - (unit.reflected_inertia * sym["ddthc"] + unit.reflected_damping * sym["dthc"]
                                            + sym["tau_st"])])
        k = biped.actuated_index[j]

        def col(arr: np.ndarray, j: int = j) -> np.ndarray:
            return arr[:, j]

        out["eq1"][:, j] = np.array(eq1.map(n)(col(e["voltage"]), col(e["current"]), col(e["motor_speed"]))).ravel()
        out["eq2"][:, j] = np.array(eq2.map(n)(col(e["tau_el"]), col(e["theta"]), e["q"][:, k], col(e["dtheta"]),
                                               e["v"][:, k])).ravel()
        out["eq3"][:, j] = np.array(eq3.map(n)(col(e["ddtheta"]), col(e["dtheta"]), col(e["tau_m"]),
                                               col(e["tau_el"]))).ravel()
        out["eq3_fd"][:, j] = np.array(eq3.map(n)(ddth_fd[:, j], col(e["dtheta"]), col(e["tau_m"]),
                                                  col(e["tau_el"]))).ravel()
        out["eq4"][:, j] = np.array(eq4.map(ns)(c["theta_c"][:ns, j], s["tau_st"][:ns, j], s["q"][:ns, k])).ravel()
        out["eq5"][:, j] = np.array(eq5.map(ns)(c["tau_mc"][:ns, j], c["ddtheta_c"][:ns, j], c["dtheta_c"][:ns, j],
                                                s["tau_st"][:ns, j])).ravel()
    return out


def plant_residuals(biped: BipedModel, result: PipelineResult) -> dict:
    """The plant's implicit residual r(x, xdot, U, p) along the step-3 trajectory.

    Evaluated twice: with the state derivative the simulation recorded (q' = v, v' = a,
    theta' = dtheta, dtheta' = ddtheta; checks the explicit forward dynamics the integrator used
    against the implicit form the OCP uses: numerical precision) and with xdot differentiated from
    the recorded states (checks the integration; largest at impacts). Only for motors without
    inductance (with inductance di/dt is not recorded).

    Returns
    -------
    dict
        ``plant_rigid`` [N or N m, scale: body weight] and ``plant_motor`` [N m, scale: peak
        joint-side motor torque], each with ``_fd`` variants.
    """
    plant = biped.plant("voltage")
    if plant.x.block_size("current"):
        return {}
    e = result.elastic
    lay = plant.x
    n = len(e.time)
    x = np.zeros((n, lay.size))
    for k, sig in (("q", "q"), ("v", "v"), ("theta", "theta"), ("dtheta", "dtheta")):
        x[:, lay[k]] = e[sig]
    xdot = np.zeros_like(x)
    xdot[:, lay["q"]], xdot[:, lay["v"]] = e["v"], e["a"]
    xdot[:, lay["theta"]], xdot[:, lay["dtheta"]] = e["dtheta"], e["ddtheta"]
    dt = float(e.time[1] - e.time[0])
    xdot_fd = _central_difference(x, dt)
    p = np.tile(plant.p_value(), (n, 1))
    w = biped.weight
    tau_scale = float(np.abs(e["tau_m"]).max()) or 1.0
    rigid = slice(lay["v"].start, lay["v"].stop)
    motor = slice(lay["dtheta"].start, lay["dtheta"].stop)
    out = {}
    for suffix, xd in (("", xdot), ("_fd", xdot_fd)):
        r = _map(plant.residual, x, xd, e["voltage"], p)
        out[f"plant_rigid{suffix}"] = {**_stat(r[:, rigid], max(w, 1.0)), "unit": "N or N m"}
        out[f"plant_motor{suffix}"] = {**_stat(r[:, motor], tau_scale), "unit": "N m"}
    return out


def verify_pipeline(biped: BipedModel, result: PipelineResult) -> dict:
    """All residuals along the pipeline's trajectories, with maxima and scales (JSON-ready).

    The rigid-body residual is given twice: with the accelerations the integrator's right-hand
    side produced (checks the forward dynamics against RNEA: numerical precision) and with
    accelerations differentiated from the recorded velocities (checks the integration itself:
    consistent with the tolerance and the 1 ms output grid, largest at impacts).
    """
    e, s = result.elastic, result.stiff
    out: dict = {"note": "max_rel = max |residual| / scale; scale = peak magnitude of the balanced terms"}
    act = actuator_residuals(biped, result)
    scales = {"eq1": float(np.abs(e["voltage"]).max()) or 1.0, "eq2": float(np.abs(e["tau_el"]).max()) or 1.0,
              "eq3": float(np.abs(e["tau_m"]).max()) or 1.0, "eq3_fd": float(np.abs(e["tau_m"]).max()) or 1.0,
              "eq4": float(np.abs(result.computed["theta_c"]).max()) or 1.0,
              "eq5": float(np.abs(result.computed["tau_mc"]).max()) or 1.0}
    units = {"eq1": "V", "eq2": "N m", "eq3": "N m", "eq3_fd": "N m", "eq4": "rad", "eq5": "N m"}
    for key, res in act.items():
        out[key] = {**_stat(res, scales[key]), "unit": units[key]}
    if len(e.time) >= 3:
        out.update(plant_residuals(biped, result))
    for label, traj, tau in (("stiff", s, s["tau_st"]), ("elastic", e, e["tau_el"])):
        n = len(traj.time)
        if n < 3:
            continue
        scale_terms = np.abs(tau).max()
        r_exact = rigid_body_residual(biped, traj, tau, traj["a"])
        dt = float(traj.time[1] - traj.time[0])
        r_fd = rigid_body_residual(biped, traj, tau, _central_difference(traj["v"], dt))
        gen_scale = max(float(scale_terms), biped.weight)
        out[f"rigid_body_{label}"] = {**_stat(r_exact, gen_scale), "unit": "N or N m"}
        out[f"rigid_body_{label}_fd"] = {**_stat(r_fd, gen_scale), "unit": "N or N m",
                                         "median_rel": float(np.median(np.abs(r_fd)) / gen_scale),
                                         "p99_rel": float(np.percentile(np.abs(r_fd), 99) / gen_scale)}
    return out
