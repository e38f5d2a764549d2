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

from biped_ocp.filters import butter_lowpass, filtfilt
from biped_ocp.model.biped import BipedModel
from biped_ocp.model.cache import expression_key
from biped_ocp.model.layout import Layout
from biped_ocp.model.numeric import softplus
from biped_ocp.model.plant import CONTACT_PARAMETERS
from biped_ocp.pipeline.integrate import IntegrationResult, Simulator
from biped_ocp.results import Trajectory
from biped_ocp.spec.problem import Pipeline


def _grf_signals(biped: BipedModel, feet_forces: np.ndarray) -> dict[str, np.ndarray]:
    nf = len(biped.feet)
    arr = feet_forces.reshape(-1, nf, 3)
    return {"grf_x": arr[:, :, 0], "grf_z": arr[:, :, 2]}


# ---------------------------------------------------------------------------------------- step 1


def _reference_content(reference) -> tuple:
    """Hashable content of a reference motion (equal references give equal right-hand sides)."""
    arrays = ("mean", "harmonics", "cos_coeffs", "sin_coeffs", "joint_ranges")
    return (reference.period_s, reference.soft_limit_width, tuple(reference.joint_names),
            *(np.ascontiguousarray(getattr(reference, a)).tobytes() for a in arrays))


def _stiff_functions(biped: BipedModel, reference, settings: Pipeline, dt: float, n_out: int):
    """The step-1 simulator (from the content-keyed build cache) and its output function."""
    na = biped.na
    lay = Layout.of(q=biped.nq, v=biped.nq)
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
    rhs = ca.Function("stiff_rhs", [x, t, gains], [ode])
    key = ("stiff", expression_key(rhs), settings.integrator.model_dump_json(), dt, n_out)

    def build():
        sim = Simulator(x, t, ode, settings.integrator, dt, n_out, p=gains, name="stiff_robot", cache=biped.cache)
        out = ca.Function("stiff_out", [x, t, gains], [a, tau, biped.per_foot(forces)])
        return sim, out

    sim, out = biped.cache.get_or_build(key, build)
    return sim, out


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
    nq = biped.nq
    lay = Layout.of(q=nq, v=nq)
    dt, n_out = float(tgrid[1] - tgrid[0]), len(tgrid) - 1
    memo_key = ("stiff", _reference_content(reference), settings.integrator.model_dump_json(), dt, n_out)
    sim, out = biped.memo(memo_key, lambda: _stiff_functions(biped, reference, settings, dt, n_out))
    gains_value = np.concatenate([biped.vector(settings.stiff_pd.kp), biped.vector(settings.stiff_pd.kd)])
    res = sim.run(x0, tgrid, gains_value)
    a_n, tau_n, feet_n = (np.array(o).T for o in out.map(len(res.time))(res.states.T, res.time, gains_value))
    q_n, v_n = res.states[:, lay["q"]], res.states[:, lay["v"]]
    signals = {"q": q_n, "v": v_n, "a": a_n, "tau_st": tau_n, **_grf_signals(biped, feet_n)}
    cols = {"q": biped.robot.coordinate_names, "v": biped.robot.coordinate_names, "a": biped.robot.coordinate_names,
            "tau_st": biped.actuated, "grf_x": biped.feet, "grf_z": biped.feet}
    return Trajectory(res.time, signals, cols), res


# ---------------------------------------------------------------------------------------- step 2


def filtered_derivatives(signal: np.ndarray, dt: float, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of sampled signals, low-pass filtered.

    A 4th-order Butterworth low-pass at ``cutoff_hz`` is applied forward and backward (zero phase,
    ``filtfilt`` with odd padding, :mod:`biped_ocp.filters`: scipy's numbers) to the signal, which is
    then differentiated by second-order central differences (``numpy.gradient``, one-sided at the ends).

    Parameters
    ----------
    signal : ndarray (N, k)
        Samples at spacing ``dt`` [s].
    dt : float
        Sample period [s].
    cutoff_hz : float
        Filter cut-off [Hz], below the Nyquist frequency 1 / (2 dt).

    Returns
    -------
    first, second : ndarray (N, k)
        d/dt and d^2/dt^2 of the filtered signal.
    """
    nyquist = 0.5 / dt
    wn = cutoff_hz / nyquist  # below 0.99 (the schema refuses cut-offs at or above that)
    if not 0.0 < wn < 1.0:
        raise ValueError(f"derivative filter cut-off {cutoff_hz:g} Hz must lie below the Nyquist frequency "
                         f"{nyquist:g} Hz of the {dt:g} s sampling")
    b, a = butter_lowpass(4, wn)
    smooth = filtfilt(b, a, signal, axis=0, padlen=min(3 * max(len(a), len(b)), len(signal) - 1))
    first = np.gradient(smooth, dt, axis=0, edge_order=2)
    second = np.gradient(first, dt, axis=0, edge_order=2)
    return first, second


def computed_motor_signals(biped: BipedModel, stiff: Trajectory, settings: Pipeline) -> Trajectory:
    """Step 2: theta_c (eq. 4), its filtered derivatives, and tau_mc (eq. 5), joint side.

    For a unidirectional SEA (a cable that only pulls, direction s) the cable is asked for
    ``tau_c = s max(0, s tau_st)`` instead of tau_st: where the stiff robot's actuator pushed, the
    motor follows the joint (theta_c = q_st, the cable just slack) and the passive springs of the
    robot (its flexors, which the stiff robot's dynamics already contain) must do the rest.

    Returns
    -------
    Trajectory
        theta_c, dtheta_c, ddtheta_c, tau_mc (actuated joints), reflected to the joint side; with
        u-SEAs also tau_unreachable = tau_st - tau_c [N m], the torque no cable could give.
    """
    q_st = stiff["q"][:, biped.actuated_index]
    tau_st = stiff["tau_st"]
    # a u-SEA cable only pulls: it is asked for the pulling part of tau_st and left just slack
    # (theta_c = q_st) where the stiff robot's actuator pushed; what it cannot give is recorded
    tau_cable = tau_st.copy()
    for i, unit in enumerate(biped.units):
        if unit.transmission.kind == "unidirectional":
            s = float(unit.transmission.pull_direction)
            tau_cable[:, i] = s * np.maximum(s * tau_st[:, i], 0.0)
    theta_c = tau_cable / biped.stiffness + q_st
    dt = float(stiff.time[1] - stiff.time[0])
    dtheta_c, ddtheta_c = filtered_derivatives(theta_c, dt, settings.derivative_filter.cutoff_hz)
    tau_mc = biped.reflected_inertia * ddtheta_c + biped.reflected_damping * dtheta_c + tau_cable
    signals = {"theta_c": theta_c, "dtheta_c": dtheta_c, "ddtheta_c": ddtheta_c, "tau_mc": tau_mc}
    if any(u.transmission.kind == "unidirectional" for u in biped.units):
        signals["tau_unreachable"] = tau_st - tau_cable
    cols = {k: biped.actuated for k in signals}
    return Trajectory(stiff.time, signals, cols)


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
    """State layout of the elastic robot: the plant's (q, v, theta, dtheta, [current])."""
    return biped.plant("voltage").x


@dataclass(frozen=True)
class ControllerLimits:
    """What the motor driver lets the step-3 controller apply.

    Attributes
    ----------
    supply_voltage : float or None
        Voltage limit [V]; None: the model's supply; ``math.inf``: no clipping (limits lifted).
    peak_current : ndarray (na,) or None
        Driver current limit per actuated joint [A]; None: no current limiting. The controller
        keeps the commanded voltage within ``k_v w +/- R I_max`` (the steady-state current
        window of eq. 1), rounded like the supply clip.
    """

    supply_voltage: float | None = None
    peak_current: np.ndarray | None = None


def elastic_robot(biped: BipedModel, computed: Trajectory, settings: Pipeline, x0: np.ndarray,
                  tgrid: np.ndarray, limits: ControllerLimits | None = None) -> tuple[Trajectory, IntegrationResult]:
    """Step 3: the elastic plant driven by voltage-limited motor PD control.

    The controller computes the joint-side motor torque command
    ``tau_cmd = tau_mc + kp (theta_c - theta) + kd (dtheta_c - dtheta)``, inverts eq. (1) for the
    voltage (:attr:`biped_ocp.model.plant.Plant.inverse_motor`: ``U = R / k_t * tau_cmd / (e z) + k_v z dtheta``
    with the gearhead efficiency law e) and clips it to +/- the supply; the plant
    (:attr:`~biped_ocp.model.plant.Plant.f`) does the rest. With inductance, the current is a state.

    Returns
    -------
    Trajectory
        q, v, a, theta, dtheta, ddtheta, tau_el (spring), tau_m (joint-side motor torque), voltage,
        voltage_cmd, current, motor_speed [rad/s at the motor], saturated (0/1), grf_x, grf_z, and
        with a driver current limit current_limited (0/1).
    IntegrationResult
    """
    limits = limits or ControllerLimits()
    plant = biped.plant("voltage")
    lay = plant.x
    signals = np.hstack([computed["theta_c"], computed["dtheta_c"], computed["tau_mc"]])
    dt, n_out = float(tgrid[1] - tgrid[0]), len(tgrid) - 1
    current_limited = limits.peak_current is not None
    times = np.ascontiguousarray(computed.time, dtype=float)
    memo_key = ("elastic", times.tobytes(), settings.feedforward, settings.voltage_clip_smoothing_v,
                settings.integrator.model_dump_json(), dt, n_out, current_limited)
    sim, out = biped.memo(memo_key, lambda: _elastic_functions(biped, times, settings, dt, n_out, current_limited))
    supply = biped.supply_voltage if limits.supply_voltage is None else limits.supply_voltage
    supply = min(supply, 1e12)  # "lifted": far beyond any back-EMF, so the rounded clip is the identity
    p_ctrl_value = np.concatenate([biped.vector(settings.motor_pd.kp), biped.vector(settings.motor_pd.kd),
                                   [supply]])
    if current_limited:
        p_ctrl_value = np.concatenate([p_ctrl_value, np.broadcast_to(limits.peak_current, (biped.na,))])
    params_value = np.concatenate([p_ctrl_value, plant.p_value()])
    res = sim.run(x0, tgrid, np.concatenate([params_value, signals.ravel(order="C")]))
    vals = [np.array(o).T for o in out.map(len(res.time))(res.states.T, signals[:len(res.time)].T, params_value)]
    a_n, ddth_n, tau_el_n, tau_m_n, u_n, uc_n, i_n, w_n, sat_n, feet_n, thc_n, dthc_n, taumc_n = vals[:13]
    names = biped.robot.coordinate_names
    signals = {"q": res.states[:, lay["q"]], "v": res.states[:, lay["v"]], "a": a_n,
               "theta": res.states[:, lay["theta"]], "dtheta": res.states[:, lay["dtheta"]], "ddtheta": ddth_n,
               "tau_el": tau_el_n, "tau_m": tau_m_n, "voltage": u_n, "voltage_cmd": uc_n, "current": i_n,
               "motor_speed": w_n, "saturated": sat_n, **_grf_signals(biped, feet_n),
               "theta_c_used": thc_n, "dtheta_c_used": dthc_n, "tau_mc_used": taumc_n}
    if current_limited:
        signals["current_limited"] = vals[13]
    cols = {k: names for k in ("q", "v", "a")}
    cols.update({k: biped.actuated for k in ("theta", "dtheta", "ddtheta", "tau_el", "tau_m", "voltage", "voltage_cmd",
                                             "current", "motor_speed", "saturated", "theta_c_used", "dtheta_c_used",
                                             "tau_mc_used", "current_limited")})
    cols.update({"grf_x": biped.feet, "grf_z": biped.feet})
    return Trajectory(res.time, signals, cols), res


def _elastic_functions(biped: BipedModel, times: np.ndarray, settings: Pipeline, dt: float, n_out: int,
                       current_limited: bool = False):
    """The step-3 simulator (plant + controller) and its output function, from the model's cache.

    theta_c, dtheta_c and tau_mc enter as sampled parameters of a linear interpolant, gains,
    supply and every plant parameter are inputs too: one compiled library serves every candidate
    unit and every motion sampled on the same grid.
    """
    plant = biped.plant("voltage")
    lay = plant.x
    na = biped.na
    x = ca.SX.sym("x", lay.size)
    t = ca.SX.sym("t")
    th, dth = x[lay["theta"]], x[lay["dtheta"]]
    grid = [list(np.asarray(times, dtype=float))]
    table = ca.interpolant("computed_signals", "linear", grid, 3 * na)
    data = ca.SX.sym("data", len(times) * 3 * na)
    sig = ca.SX.sym("signals", 3 * na)
    th_c, dth_c, tau_mc = sig[:na], sig[na:2 * na], sig[2 * na:]
    p_plant = ca.SX.sym("p", plant.p.size)
    kp, kd, us = ca.SX.sym("kp", na), ca.SX.sym("kd", na), ca.SX.sym("supply")
    ff = 1.0 if settings.feedforward else 0.0
    tau_cmd = ff * tau_mc + kp * (th_c - th) + kd * (dth_c - dth)
    u_cmd = plant.inverse_motor(tau_cmd, dth, p_plant)
    width = settings.voltage_clip_smoothing_v
    extra_params, extra_out = [], []
    u_drive = u_cmd
    if current_limited:  # keep the steady-state current within the driver's limit
        i_max = ca.SX.sym("peak_current", na)
        r = p_plant[plant.p["resistance"]]
        z = p_plant[plant.p["gear_ratio"]] * p_plant[plant.p["lever_ratio"]]
        emf = p_plant[plant.p["back_emf_constant"]] * z * dth
        window = r * i_max
        u_drive = emf + ca.vertcat(*[smooth_clip(u_cmd[i] - emf[i], window[i], width) for i in range(na)])
        extra_params.append(i_max)
        extra_out.append(ca.fabs(u_cmd - emf) > window)
    u = smooth_clip(u_drive, us, width)
    xdot = plant.f(x, u, p_plant)
    outputs = dict(zip(plant.outputs.name_out(), plant.outputs(x, u, p_plant)))
    # the ground and passive-spring parameters are compiled in as constants (one compilation per
    # ground model, as before the plant existed); motor, gear and SEA parameters stay inputs
    fixed = [name for name, *_ in CONTACT_PARAMETERS] + ["biarticular_stiffness", "passive_stiffness"]
    p_fixed = ca.vertcat(*[p_plant[plant.p[name]] for name in fixed])
    p_fixed_value = ca.vertcat(*[plant.p_value()[plant.p[name]] for name in fixed])
    xdot = ca.substitute(xdot, p_fixed, p_fixed_value)
    ode_t = ca.substitute(xdot, sig, table(t, data))
    params = ca.vertcat(kp, kd, us, *extra_params, p_plant)
    out = ca.Function("elastic_out", [x, sig, params],
                      [xdot[lay["v"]], xdot[lay["dtheta"]], outputs["spring_torque"], outputs["joint_motor_torque"],
                       u, u_cmd, outputs["current"], outputs["motor_speed"], ca.fabs(u_cmd) > us, outputs["grf"],
                       th_c, dth_c, tau_mc, *extra_out])
    rhs = ca.Function("elastic_rhs", [x, t, params, data], [ode_t])
    key = ("elastic", expression_key(rhs), settings.integrator.model_dump_json(), dt, n_out)

    def build():
        return Simulator(x, t, ode_t, settings.integrator, dt, n_out, p=ca.vertcat(params, data),
                         name="elastic_robot", cache=biped.cache)

    return biped.cache.get_or_build(key, build), out
