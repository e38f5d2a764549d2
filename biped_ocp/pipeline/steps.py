"""The three steps of the paper's Sec. IV-A on the biped model.

1. stiff robot: rigid joints, PD joint control tracking q_d -> tau_st(t), q_st(t);
2. analytic motor signals: theta_c = K^-1 tau_st + q_st (4), tau_mc = I* ddtheta_c + d* dtheta_c + tau_st (5);
3. elastic robot: SEAs, motor PD on theta_c with tau_mc feedforward, voltage by inverting (1),
   limited to the supply.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.signal import butter, filtfilt

from biped_ocp.model.biped import BipedModel
from biped_ocp.model.numeric import softplus
from biped_ocp.pipeline.integrate import IntegrationResult, Simulator
from biped_ocp.results import Trajectory
from biped_ocp.spec.problem import Pipeline


@dataclass(frozen=True)
class Layout:
    """Named slices of a state vector.

    Attributes
    ----------
    slices : dict of str -> slice
    size : int
    """

    slices: dict[str, slice]
    size: int

    @classmethod
    def of(cls, **sizes: int) -> "Layout":
        """Consecutive blocks of the given sizes, in order."""
        out, k = {}, 0
        for name, n in sizes.items():
            out[name] = slice(k, k + n)
            k += n
        return cls(out, k)

    def __getitem__(self, name: str) -> slice:
        return self.slices[name]


def _per_foot(biped: BipedModel, forces: ca.SX) -> ca.SX:
    """Sum contact forces (3, nc) per foot -> (3 * n_feet,) ordered (fx, fy, fz) per foot."""
    feet = sorted(set(biped.robot.contact_feet))
    cols = []
    for foot in feet:
        idx = [k for k, f in enumerate(biped.robot.contact_feet) if f == foot]
        cols.append(sum((forces[:, k] for k in idx), ca.SX.zeros(3)))
    return ca.vertcat(*cols)


def _feet(biped: BipedModel) -> tuple[str, ...]:
    return tuple(sorted(set(biped.robot.contact_feet)))


def _grf_signals(biped: BipedModel, feet_forces: np.ndarray) -> dict[str, np.ndarray]:
    nf = len(_feet(biped))
    arr = feet_forces.reshape(-1, nf, 3)
    return {"grf_x": arr[:, :, 0], "grf_z": arr[:, :, 2]}


# ---------------------------------------------------------------------------------------- step 1


def reference_key(reference) -> tuple:
    """Hashable content of a reference motion (equal references share compiled simulators)."""
    arrays = ("mean", "harmonics", "cos_coeffs", "sin_coeffs", "joint_ranges")
    return (reference.period_s, reference.soft_limit_width,
            *(np.ascontiguousarray(getattr(reference, a)).tobytes() for a in arrays))


def stiff_robot(biped: BipedModel, reference, settings: Pipeline, x0: np.ndarray, tgrid: np.ndarray) -> \
        tuple[Trajectory, IntegrationResult]:
    """Step 1: forward dynamics of the rigid robot under PD joint control.

    Parameters
    ----------
    biped : BipedModel
    reference : ReferenceMotion
        Desired joint angles q_d(t) (``casadi(t)`` gives q, dq, ddq).
    settings : Pipeline
        Gains (``stiff_pd``) and integrator.
    x0 : ndarray (2 nq,)
        Initial (q, v).
    tgrid : ndarray
        Output times [s].

    Returns
    -------
    Trajectory
        Signals q, v, a [coordinates], tau_st [actuated joints], grf_x, grf_z [feet].
    IntegrationResult
    """
    nq, na = biped.nq, biped.na
    lay = Layout.of(q=nq, v=nq)
    dt, n_out = float(tgrid[1] - tgrid[0]), len(tgrid) - 1
    key = ("stiff", reference_key(reference), settings.integrator, dt, n_out)
    if key not in biped._cache:
        x = ca.SX.sym("x", lay.size)
        t = ca.SX.sym("t")
        q, v = x[lay["q"]], x[lay["v"]]
        qd, dqd, _ = reference.casadi(t)
        idx = list(biped.actuated_index)
        kp, kd = ca.SX.sym("kp", na), ca.SX.sym("kd", na)  # gains are inputs: no recompilation
        tau = kp * (qd - q[idx]) + kd * (dqd - v[idx])
        forces, tau_ext = biped.contact_expr(q, v)
        gen = ca.DM(biped.selection) @ tau + tau_ext + biped.passive_expr(q)
        a = biped.dynamics.forward_dynamics_expr(q, v, gen)
        ode = ca.vertcat(v, a)
        gains = ca.vertcat(kp, kd)
        sim = Simulator(x, t, ode, settings.integrator, dt, n_out, p=gains, name="stiff_robot")
        out = ca.Function("stiff_out", [x, t, gains], [a, tau, _per_foot(biped, forces)])
        biped._cache[key] = (sim, out)
    sim, out = biped._cache[key]
    gains_value = np.concatenate([biped.vector(settings.stiff_pd.kp), biped.vector(settings.stiff_pd.kd)])
    res = sim.run(x0, tgrid, gains_value)
    a_n, tau_n, feet_n = (np.array(o).T for o in out.map(len(res.time))(res.states.T, res.time, gains_value))
    q_n, v_n = res.states[:, lay["q"]], res.states[:, lay["v"]]
    signals = {"q": q_n, "v": v_n, "a": a_n, "tau_st": tau_n, **_grf_signals(biped, feet_n)}
    cols = {"q": biped.robot.coordinate_names, "v": biped.robot.coordinate_names, "a": biped.robot.coordinate_names,
            "tau_st": biped.actuated, "grf_x": _feet(biped), "grf_z": _feet(biped)}
    return Trajectory(res.time, signals, cols), res


# ---------------------------------------------------------------------------------------- step 2


def filtered_derivatives(signal: np.ndarray, dt: float, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of sampled signals, low-pass filtered.

    A 4th-order Butterworth low-pass at ``cutoff_hz`` is applied forward and backward
    (zero phase, scipy ``filtfilt`` with odd padding) to the signal, which is then differentiated
    by second-order central differences (``numpy.gradient``, one-sided at the ends).

    Parameters
    ----------
    signal : ndarray (N, k)
        Samples at spacing ``dt`` [s].
    dt : float
        Sample period [s].
    cutoff_hz : float
        Filter cut-off [Hz]; capped just below the Nyquist frequency.

    Returns
    -------
    first, second : ndarray (N, k)
        d/dt and d^2/dt^2 of the filtered signal.
    """
    nyquist = 0.5 / dt
    wn = min(cutoff_hz / nyquist, 0.99)
    b, a = butter(4, wn)
    smooth = filtfilt(b, a, signal, axis=0, padtype="odd", padlen=min(3 * max(len(a), len(b)), len(signal) - 1))
    first = np.gradient(smooth, dt, axis=0, edge_order=2)
    second = np.gradient(first, dt, axis=0, edge_order=2)
    return first, second


def computed_motor_signals(biped: BipedModel, stiff: Trajectory, settings: Pipeline) -> Trajectory:
    """Step 2: theta_c (eq. 4), its filtered derivatives, and tau_mc (eq. 5), joint side.

    Returns
    -------
    Trajectory
        theta_c, dtheta_c, ddtheta_c, tau_mc (actuated joints), reflected to the joint side.
    """
    q_st = stiff["q"][:, biped.actuated_index]
    tau_st = stiff["tau_st"]
    theta_c = tau_st / biped.stiffness + q_st
    dt = float(stiff.time[1] - stiff.time[0])
    dtheta_c, ddtheta_c = filtered_derivatives(theta_c, dt, settings.derivative_filter.cutoff_hz)
    tau_mc = biped.reflected_inertia * ddtheta_c + biped.reflected_damping * dtheta_c + tau_st
    cols = {k: biped.actuated for k in ("theta_c", "dtheta_c", "ddtheta_c", "tau_mc")}
    return Trajectory(stiff.time, {"theta_c": theta_c, "dtheta_c": dtheta_c, "ddtheta_c": ddtheta_c,
                                   "tau_mc": tau_mc}, cols)


# ---------------------------------------------------------------------------------------- step 3


def smooth_clip(x, limit: float, width: float):
    """Clip ``x`` to [-limit, limit]; with ``width`` > 0 the corners are rounded by softplus.

    The rounded clip differs from the exact one by at most ``width * log 2`` [same unit as x] and
    is infinitely differentiable, which keeps the stiff integrator from stalling at every
    saturation switch.
    """
    if width <= 0:
        return ca.fmin(ca.fmax(x, -limit), limit)
    return x - softplus(x - limit, width) + softplus(-x - limit, width)



def elastic_layout(biped: BipedModel) -> Layout:
    """State layout of the elastic robot: q, v, theta (reflected motor angles), dtheta, [current]."""
    n_l = sum(1 for u in biped.units if u.motor.inductance > 0)
    return Layout.of(q=biped.nq, v=biped.nq, theta=biped.na, dtheta=biped.na, current=n_l)


_UNIT_FIELDS = (("motor", ("torque_constant", "back_emf_constant", "resistance", "rotor_inertia", "inductance",
                            "viscous_damping")),
                ("gearhead", ("ratio", "inertia", "viscous_damping", "efficiency")),
                ("transmission", ("lever_ratio", "stiffness", "damping")))


def symbolic_units(units) -> tuple[list, ca.SX, np.ndarray]:
    """Copies of the actuation units whose numeric parameters are CasADi symbols.

    The compiled step-3 right-hand side then takes motor, gearhead and spring parameters as
    inputs, so every candidate unit of a sizing or batch run reuses one compiled library.

    Returns
    -------
    sym_units : list of ActuationUnit
        Same structure (SEA kind, pull direction), symbolic numbers.
    p : casadi.SX
        The parameter vector.
    p_value : ndarray
        Its numeric value for ``units``.
    """
    from dataclasses import replace

    syms, vals, out = [], [], []
    for i, unit in enumerate(units):
        parts = {}
        for part, fields in _UNIT_FIELDS:
            obj = getattr(unit, part)
            changes = {}
            for f in fields:
                sym = ca.SX.sym(f"{part}_{f}_{i}")
                syms.append(sym)
                vals.append(float(getattr(obj, f)))
                changes[f] = sym
            parts[part] = replace(obj, **changes)
        out.append(replace(unit, **parts))
    return out, ca.vertcat(*syms), np.array(vals)


def elastic_robot(biped: BipedModel, computed: Trajectory, settings: Pipeline, x0: np.ndarray,
                  tgrid: np.ndarray) -> tuple[Trajectory, IntegrationResult]:
    """Step 3: forward dynamics of the elastic robot driven by voltage-limited motor PD control.

    The controller computes the joint-side motor torque command
    ``tau_cmd = tau_mc + kp (theta_c - theta) + kd (dtheta_c - dtheta)``, inverts eq. (1) for the
    voltage ``U = R / k_t * tau_cmd / (eta z) + k_v z dtheta`` and clips it to +/- the supply.
    With inductance, the current is a state (``L di/dt = U - R i - k_v w``).

    Returns
    -------
    Trajectory
        q, v, a, theta, dtheta, ddtheta, tau_el (spring), tau_m (joint-side motor torque), voltage,
        voltage_cmd, current, motor_speed [rad/s at the motor], saturated (0/1), grf_x, grf_z.
    IntegrationResult
    """
    lay = elastic_layout(biped)
    signals = np.hstack([computed["theta_c"], computed["dtheta_c"], computed["tau_mc"]])
    dt, n_out = float(tgrid[1] - tgrid[0]), len(tgrid) - 1
    structure = tuple((u.motor.inductance > 0, u.transmission.kind, u.transmission.pull_direction)
                      for u in biped.units)
    key = ("elastic", structure, settings.feedforward, settings.voltage_clip_smoothing_v, settings.integrator, dt,
           n_out, len(computed.time), float(computed.time[0]), float(computed.time[-1]))
    if key not in biped._cache:
        biped._cache[key] = _elastic_functions(biped, computed.time, settings, dt, n_out)
    sim, out = biped._cache[key]
    _, _, p_units_value = symbolic_units(biped.units)
    p_ctrl_value = np.concatenate([biped.vector(settings.motor_pd.kp), biped.vector(settings.motor_pd.kd),
                                   [biped.supply_voltage]])
    params_value = np.concatenate([p_ctrl_value, p_units_value])
    res = sim.run(x0, tgrid, np.concatenate([params_value, signals.ravel(order="C")]))
    vals = [np.array(o).T for o in out.map(len(res.time))(res.states.T, signals[:len(res.time)].T, params_value)]
    a_n, ddth_n, tau_el_n, tau_m_n, u_n, uc_n, i_n, w_n, sat_n, feet_n, thc_n, dthc_n, taumc_n = vals
    names = biped.robot.coordinate_names
    signals = {"q": res.states[:, lay["q"]], "v": res.states[:, lay["v"]], "a": a_n,
               "theta": res.states[:, lay["theta"]], "dtheta": res.states[:, lay["dtheta"]], "ddtheta": ddth_n,
               "tau_el": tau_el_n, "tau_m": tau_m_n, "voltage": u_n, "voltage_cmd": uc_n, "current": i_n,
               "motor_speed": w_n, "saturated": sat_n, **_grf_signals(biped, feet_n),
               "theta_c_used": thc_n, "dtheta_c_used": dthc_n, "tau_mc_used": taumc_n}
    cols = {k: names for k in ("q", "v", "a")}
    cols.update({k: biped.actuated for k in ("theta", "dtheta", "ddtheta", "tau_el", "tau_m", "voltage", "voltage_cmd",
                                             "current", "motor_speed", "saturated", "theta_c_used", "dtheta_c_used",
                                             "tau_mc_used")})
    cols.update({"grf_x": _feet(biped), "grf_z": _feet(biped)})
    return Trajectory(res.time, signals, cols), res


def _elastic_functions(biped: BipedModel, times: np.ndarray, settings: Pipeline, dt: float, n_out: int):
    """Build (once per structure) the step-3 simulator and its output function."""
    lay = elastic_layout(biped)
    na = biped.na
    x = ca.SX.sym("x", lay.size)
    t = ca.SX.sym("t")
    q, v, th, dth = x[lay["q"]], x[lay["v"]], x[lay["theta"]], x[lay["dtheta"]]
    cur = x[lay["current"]]
    idx = list(biped.actuated_index)
    # theta_c, dtheta_c and tau_mc enter as sampled parameters of a linear interpolant, so the
    # compiled right-hand side does not depend on the data (one compilation per problem)
    grid = [list(np.asarray(times, dtype=float))]
    table = ca.interpolant("computed_signals", "linear", grid, 3 * na)
    data = ca.SX.sym("data", len(times) * 3 * na)
    sig = ca.SX.sym("signals", 3 * na)
    th_c, dth_c, tau_mc = sig[:na], sig[na:2 * na], sig[2 * na:]
    # gains, supply and unit parameters are inputs too: one compiled library serves every candidate
    units, p_units, _ = symbolic_units(biped.units)
    kp, kd, us = ca.SX.sym("kp", na), ca.SX.sym("kd", na), ca.SX.sym("supply")
    ff = 1.0 if settings.feedforward else 0.0
    tau_cmd = ff * tau_mc + kp * (th_c - th) + kd * (dth_c - dth)
    u_cmd, u, tau_m, current, w_m, dcur = [], [], [], [], [], []
    li = 0
    for i, unit in enumerate(units):
        uc = unit.voltage(tau_cmd[i], dth[i])
        ui = smooth_clip(uc, us, settings.voltage_clip_smoothing_v)
        wi = unit.motor_speed(dth[i])
        if biped.units[i].motor.inductance > 0:
            ii = cur[li]
            dcur.append(unit.motor.current_rate(ui, ii, wi))
            li += 1
        else:
            ii = unit.motor.torque_from_voltage(ui, wi) / unit.motor.torque_constant
        u_cmd.append(uc)
        u.append(ui)
        current.append(ii)
        w_m.append(wi)
        tau_m.append(unit.reflected_torque(unit.motor.torque_constant * ii))
    u_cmd, u, current, w_m, tau_m = (ca.vertcat(*s) for s in (u_cmd, u, current, w_m, tau_m))
    tau_el = ca.vertcat(*[u.transmission.torque(th[i], q[idx[i]], dth[i], v[idx[i]]) for i, u in enumerate(units)])
    i_star = ca.vertcat(*[u.reflected_inertia for u in units])
    d_star = ca.vertcat(*[u.reflected_damping for u in units])
    ddth = (tau_m - tau_el - d_star * dth) / i_star
    forces, tau_ext = biped.contact_expr(q, v)
    gen = ca.DM(biped.selection) @ tau_el + tau_ext + biped.passive_expr(q)
    a = biped.dynamics.forward_dynamics_expr(q, v, gen)
    ode = ca.vertcat(v, a, dth, ddth, *dcur)
    ode_t = ca.substitute(ode, sig, table(t, data))
    params = ca.vertcat(kp, kd, us, p_units)
    sim = Simulator(x, t, ode_t, settings.integrator, dt, n_out, p=ca.vertcat(params, data), name="elastic_robot")
    sat = ca.fabs(u_cmd) > us
    out = ca.Function("elastic_out", [x, sig, params], [a, ddth, tau_el, tau_m, u, u_cmd, current, w_m, sat,
                                                         _per_foot(biped, forces), th_c, dth_c, tau_mc])
    return sim, out
