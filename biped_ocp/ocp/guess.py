"""Initial guesses of the periodic OCP: a settled cycle of the pipeline's step 3, or the reference.

The pipeline simulates several hopping cycles on a 1 ms grid. After ``settle_cycles`` cycles
the motion is close to periodic; one cycle of it is resampled at the OCP's state and control
columns:

- anchor ``liftoff``: the cycle starts at the first lift-off (total vertical GRF falling through
  1 % of body weight) after the settling time; the pipeline's flight part is stretched onto the
  flight phase (its guessed duration at least the minimum flight time) and the rest onto the
  stance phase;
- anchor ``reference``: the cycle starts at a whole number of reference cycles, so the OCP's
  t = 0 is the reference's t = 0.
"""

from __future__ import annotations

import math

import numpy as np

from biped_ocp.model.plant import Plant
from biped_ocp.ocp.periodic import Guess, PeriodicOcp
from biped_ocp.results import PipelineResult, Trajectory


def _liftoff_window(time: np.ndarray, grf: np.ndarray, start: float, weight: float) -> tuple[float, float]:
    """(lift-off time, flight duration) of the first flight after ``start`` [s]."""
    thr = 0.01 * weight
    air = grf < thr
    k0 = int(np.searchsorted(time, start))
    for k in range(max(k0, 1), len(time)):
        if air[k] and not air[k - 1]:
            land = np.nonzero(~air[k:])[0]
            if land.size:
                return float(time[k]), float(time[k + land[0]] - time[k])
    return float(time[k0]), 0.0



def plant_states(plant: Plant, elastic: Trajectory) -> np.ndarray:
    """The plant's state x (samples x nx) along a step-3 trajectory: q, v, theta*, dtheta* and, with
    inductance, the currents of the inductive joints."""
    full = np.zeros((len(elastic.time), plant.x.size))
    for block in ("q", "v", "theta", "dtheta"):
        full[:, plant.x[block]] = elastic[block]
    if plant.x.block_size("current"):
        full[:, plant.x["current"]] = elastic["current"][:, list(np.nonzero(plant.inductive)[0])]
    return full


def pipeline_guess(ocp: PeriodicOcp, result: PipelineResult, cycle_s: float) -> Guess:
    """Guess of every decision block from a settled cycle of the pipeline's step 3.

    Parameters
    ----------
    ocp : PeriodicOcp
    result : PipelineResult
        Needs at least ``settle_cycles + 1`` cycles of ``cycle_s``.
    cycle_s : float
        The reference's cycle [s].
    """
    e = result.elastic
    plant = ocp.plant
    t = e.time
    full = plant_states(plant, e)
    volts = e["voltage"]
    skip = ocp.spec.settle_cycles * cycle_s
    spec = ocp.spec
    if spec.anchor == "reference":
        t0 = math.ceil(skip / cycle_s - 1e-9) * cycle_s
        if t0 + cycle_s > t[-1] + 1e-9:
            t0 = math.floor((t[-1] - cycle_s) / cycle_s) * cycle_s
        period = spec.cycle.duration_s or cycle_s
        segments = [(0.0, period, t0, t0 + cycle_s)]
        blocks = {}
        if "cycle_duration" in [b.name for b in ocp.nlp._blocks]:
            blocks["cycle_duration"] = period
    else:
        t0, tf_pipe = _liftoff_window(t, e["grf_z"].sum(axis=1), skip, ocp.biped.weight)
        if t0 + cycle_s > t[-1]:
            t0, tf_pipe = _liftoff_window(t, e["grf_z"].sum(axis=1), t[-1] - 2 * cycle_s, ocp.biped.weight)
        tf_pipe = min(max(tf_pipe, 0.02), 0.8 * cycle_s)
        c = spec.constraints
        tf_guess = max(tf_pipe, c.flight_time.min_s) if ocp.flight else tf_pipe
        ts_guess = cycle_s - tf_pipe
        period = tf_guess + ts_guess
        lo, hi = spec.cycle.min_s, spec.cycle.longest
        if period < lo or period > hi:  # scale both phases into the bounds
            f = min(max(period, lo), hi) / period
            tf_guess, ts_guess = tf_guess * f, ts_guess * f
        blocks = {"flight_duration": tf_guess, "stance_duration": ts_guess}
        segments = [(0.0, tf_guess, t0, t0 + tf_pipe), (tf_guess, tf_guess + ts_guess, t0 + tf_pipe, t0 + cycle_s)]
    # node times of the OCP at the guessed durations
    nodes = []
    for (a, b, _, _), (_, n) in zip(segments, ocp.segments):
        nodes.append(np.linspace(a, b, n + 1)[:-1])
    node_t = np.concatenate(nodes + [[segments[-1][1]]])

    def to_pipeline(tau: np.ndarray) -> np.ndarray:
        out = np.empty_like(tau)
        for i, s in enumerate(tau):
            a, b, pa, pb = next((seg for seg in segments if s <= seg[1] + 1e-12), segments[-1])
            out[i] = pa + (s - a) / (b - a) * (pb - pa)
        return out

    ts = to_pipeline(ocp.scheme.state_times(node_t))
    tu = to_pipeline(ocp.scheme.control_times(node_t))
    xs = np.column_stack([np.interp(ts, t, full[:, i]) for i in range(full.shape[1])]).T
    us = np.column_stack([np.interp(tu, t, volts[:, i]) for i in range(volts.shape[1])]).T
    view = ocp.view
    blocks["x"] = xs[view.x_kept]
    blocks["u"] = us[view.u_kept]
    if "xdot" in [b.name for b in ocp.nlp._blocks]:
        dfull = np.gradient(full, t, axis=0)
        rate = np.gradient(to_pipeline(ocp.scheme.state_times(node_t)), ocp.scheme.state_times(node_t))
        xd = np.column_stack([np.interp(ts, t, dfull[:, i]) for i in range(full.shape[1])]).T * rate[None, :]
        blocks["xdot"] = xd[view.x_kept]
    if "peak_voltage" in [b.name for b in ocp.nlp._blocks]:
        blocks["peak_voltage"] = np.abs(blocks["u"]).max(axis=1) * 1.01 + 1e-3
    return Guess(blocks)


def solution_guess(source: PeriodicOcp, result, p_value: np.ndarray, target: PeriodicOcp) -> Guess:
    """Guess for ``target`` from a solution of ``source`` on another mesh or symmetry (continuation).

    Both OCPs have the same phases; states are interpolated linearly in time at the target's
    state columns, controls taken from the source interval containing each target control time,
    phase durations and epigraph variables copied; on the same mesh the columns are copied. A
    mirrored source is expanded to both legs (the left leg copies the right) and a both-legs
    source reduced to the base and the right leg, as the target's symmetry asks.
    """
    vals = source.evaluator()(result.w, p_value)
    node_t = np.asarray(vals[0].full()).ravel()
    # another symmetry (a mirrored stage before a both-legs one): through the full plant's state
    x_src = (source.view.expand_x @ result.values["x"])[target.view.x_kept]
    u_src = (source.view.expand_u @ result.values["u"])[target.view.u_kept]
    ts = source.scheme.state_times(node_t)
    tu = source.scheme.control_times(node_t)
    blocks = {k: v for k, v in result.values.items() if k in ("flight_duration", "stance_duration", "cycle_duration")}
    if "peak_voltage" in result.values:  # per kept joint: through the full plant's joints
        full = source.view.expand_u @ np.asarray(result.values["peak_voltage"]).reshape(-1, 1)
        blocks["peak_voltage"] = full[target.view.u_kept]
    # target node times at the same phase durations
    spans = []
    k = 0
    for _, n in source.segments:
        spans.append((node_t[k], node_t[k + n]))
        k += n
    nodes = [np.linspace(a, b, n + 1)[:-1] for (a, b), (_, n) in zip(spans, target.segments)]
    t_nodes = np.concatenate(nodes + [[spans[-1][1]]])
    ts_new = target.scheme.state_times(t_nodes)
    tu_new = target.scheme.control_times(t_nodes)
    if list(source.segments) == list(target.segments) and source.scheme == target.scheme:
        # the same mesh (another symmetry): the columns themselves, not re-interpolated (a control
        # time rounded below its interval's start would pick the previous interval's voltage)
        blocks["x"], blocks["u"] = x_src, u_src
    else:
        blocks["x"] = np.vstack([np.interp(ts_new, ts, row) for row in x_src])
        blocks["u"] = source.scheme.resample_controls(tu, u_src, tu_new, float(node_t[-1] - node_t[0]))
    if "positive_power" in result.values and "positive_power" in [b.name for b in target.nlp._blocks]:
        s_src = (source.view.expand_u @ result.values["positive_power"])[target.view.u_kept]
        same = list(source.segments) == list(target.segments) and source.scheme == target.scheme
        tp, tp_new = source.scheme.point_times(node_t), target.scheme.point_times(t_nodes)
        blocks["positive_power"] = s_src if same else np.vstack([np.interp(tp_new, tp, row) for row in s_src])
    if "xdot" in [b.name for b in target.nlp._blocks]:
        blocks["xdot"] = np.gradient(blocks["x"], ts_new, axis=1)
    return Guess(blocks)


# ---------------------------------------------------------------------- running (half cycle, see running.py)
def _running_blocks(ocp: PeriodicOcp, t_f: float, t_s: float, x_fun, u_fun) -> Guess:
    """Guess blocks of a running OCP from state and voltage functions of the horizon time [s]."""
    t_f, t_s = _fit_durations(ocp, t_f, t_s)
    n_f, n_s = (n for _, n in ocp.segments)
    node_t = np.concatenate([np.linspace(0.0, t_f, n_f + 1)[:-1], np.linspace(t_f, t_f + t_s, n_s + 1)])
    ts = ocp.scheme.state_times(node_t)
    tu = ocp.scheme.control_times(node_t)
    view = ocp.view
    blocks = {"flight_duration": t_f, "stance_duration": t_s, "x": x_fun(ts, t_f, t_s)[view.x_kept],
              "u": u_fun(tu, t_f, t_s)[view.u_kept]}
    names = [b.name for b in ocp.nlp._blocks]
    if "xdot" in names:
        blocks["xdot"] = np.gradient(blocks["x"], ts, axis=1)
    if "peak_voltage" in names:
        blocks["peak_voltage"] = np.abs(blocks["u"]).max(axis=1) * 1.01 + 1e-3
    return Guess(blocks)


def _fit_durations(ocp: PeriodicOcp, t_f: float, t_s: float) -> tuple[float, float]:
    """Phase durations scaled so that the cycle 2 (t_f + t_s) lies within the problem's bounds."""
    c = ocp.spec.constraints
    t_f = max(t_f, c.flight_time.min_s * 1.05)
    if c.stance_time.enabled:
        t_s = max(t_s, c.stance_time.min_s * 1.05)
    cyc = ocp.spec.cycle
    lo, hi = (cyc.duration_s, cyc.duration_s) if cyc.duration_s else (cyc.min_s, cyc.max_s)
    period = 2 * (t_f + t_s)
    f = min(max(period, lo), hi) / period
    return t_f * f, t_s * f


def _voltage_for(ocp: PeriodicOcp, x: np.ndarray) -> np.ndarray:
    """Voltages that hold the motor states' speeds against back-EMF and supply the springs' torques (no
    acceleration): U = k_e w + R tau_spring / (z k_t), from the plant's outputs at zero voltage."""
    plant = ocp.plant
    p = ocp.unit_p
    m = x.shape[1]
    outs = dict(zip(plant.outputs.name_out(), plant.outputs.map(m)(x, np.zeros((plant.u.size, m)), p)))
    w = np.asarray(outs["motor_speed"].full())
    tau = np.asarray(outs["spring_torque"].full())
    lay = plant.p
    ke, kt, r = (p[lay[k]][:, None] for k in ("back_emf_constant", "torque_constant", "resistance"))
    z = (p[lay["gear_ratio"]] * p[lay["lever_ratio"]])[:, None]
    supply = ocp.limits.values["voltage"]
    return np.clip(ke * w + r * tau / (z * kt), -0.9 * supply, 0.9 * supply)


def running_template_guess(ocp: PeriodicOcp, penetration_m: float = 0.004, leg=None,
                           timing: tuple[float, float] | None = None) -> Guess:
    """A template running gait at the target speed, from the robot's kinematics alone.

    The right leg's angles over the full cycle (stance on [t_f, T/2], swing until the next
    touchdown at T + t_f): hip swept linearly from 25 deg (touchdown) to -8 deg (lift-off) in
    stance and back along a half cosine in swing; knee -15 deg with a 20 deg (stance) or 70 deg
    (swing) half-sine flexion; ankle -10 deg with a 15 deg dorsiflexion at mid-stance. The left leg
    is the right half a cycle later. The base moves forward at the target speed; its height puts
    the stance foot's lowest contact point ``penetration_m`` into the ground and follows a
    ballistic arc in flight. Motor states equal the joints (springs undeflected); voltages from
    :func:`_voltage_for`. The stance time is the time the foot's sweep under the hip takes at the
    target speed; the flight time 1.5 x its minimum.

    ``leg``: another right-leg gait, ``leg(tau, t_f, t_s) -> ({group: angles [rad]}, in stance)``
    (the retargeting's human angles); ``timing``: its (flight, stance) durations [s].
    """
    v_target = float(np.mean(ocp.spec.running.speed_bounds))
    leg = leg or _template_leg

    def states(tau, t_f, t_s, with_v=True):
        return _template_states(ocp, leg, v_target, penetration_m, tau, t_f, t_s, with_v)

    if timing is not None:
        return _running_blocks(ocp, *timing, lambda tau, a, b: states(np.asarray(tau, dtype=float), a, b),
                               lambda tau, a, b: _voltage_for(ocp, states(np.asarray(tau, dtype=float), a, b)))
    t_s = _template_stance_time(ocp, states, v_target)
    t_f = 1.5 * ocp.spec.constraints.flight_time.min_s

    def xf(tau, a, b):
        return states(np.asarray(tau, dtype=float), a, b)

    def uf(tau, a, b):
        return _voltage_for(ocp, xf(tau, a, b))

    return _running_blocks(ocp, t_f, t_s, xf, uf)


def _template_leg(tau: np.ndarray, t_f: float, t_s: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The template's right-leg angles [rad] at the times ``tau`` [s] (flight ``t_f``, stance ``t_s`` [s]).

    Returns
    -------
    angles : dict
        Per joint group (hip, knee, ankle), the angles at ``tau``.
    in_stance : ndarray of bool
        The right foot is in stance.
    """
    deg = np.radians
    half = t_f + t_s
    s = np.mod(tau - t_f, 2 * half)  # time since the right touchdown
    st = s <= t_s
    sig = np.where(st, s / t_s, (s - t_s) / (2 * half - t_s))
    bump = np.sin(np.pi * sig)
    hip = np.where(st, deg(25) + (deg(-8) - deg(25)) * sig, deg(-8) + deg(33) * (1 - np.cos(np.pi * sig)) / 2)
    knee = deg(-15) - np.where(st, deg(20), deg(70)) * bump
    ankle = deg(-10) + np.where(st, deg(15) * bump, 0.0)
    return {"hip": hip, "knee": knee, "ankle": ankle}, st


def _template_states(ocp: PeriodicOcp, leg, v_target: float, penetration_m: float, tau: np.ndarray, t_f: float,
                     t_s: float, with_v: bool = True) -> np.ndarray:
    """The plant states of the gait ``leg`` at the times ``tau`` [s] (left leg half a cycle later).

    Parameters
    ----------
    ocp : PeriodicOcp
    leg : callable
        ``leg(tau, t_f, t_s) -> ({group: angles [rad]}, in stance)``, the right leg.
    v_target : float
        Forward speed of the base [m/s].
    penetration_m : float
        Depth of the stance foot's lowest contact point in the ground [m].
    tau : ndarray
        Times [s].
    t_f, t_s : float
        Flight and stance durations [s].
    with_v : bool
        Also the velocities (central differences of the positions); False: they stay zero.

    Returns
    -------
    ndarray
        The states, one column per time; motors equal to the joints.
    """
    plant = ocp.plant
    lab = plant.x.labels
    half = t_f + t_s
    x = np.zeros((plant.x.size, len(tau)))
    right, _ = leg(tau, t_f, t_s)
    left, _ = leg(tau + half, t_f, t_s)
    for j in ocp.biped.actuated:
        ang = (right if j.endswith("_r") else left)[j[:-2]]
        x[lab.index(f"q[{j}]")] = ang
        x[lab.index(f"theta[{j}]")] = ang
    x[lab.index("q[base_x]")] = v_target * tau
    x[lab.index("q[base_z]")] = _template_height(ocp, x, tau, t_f, penetration_m)
    if with_v:
        _set_rates(x, lab, tau, lambda tt: _template_states(ocp, leg, v_target, penetration_m, tt, t_f, t_s, False))
    return x


def _template_height(ocp: PeriodicOcp, x: np.ndarray, tau: np.ndarray, t_f: float,
                     penetration_m: float) -> np.ndarray:
    """The base height [m] at ``tau`` [s]: the stance foot ``penetration_m`` [m] in the ground, a ballistic arc in flight."""
    plant = ocp.plant
    outs = dict(zip(plant.outputs.name_out(),
                    plant.outputs.map(len(tau))(x, np.zeros((plant.u.size, len(tau))), plant.p_value())))
    cz = np.asarray(outs["contact_positions"].full())[2::3]
    right_pts = [k for k, f in enumerate(ocp.biped.robot.contact_frames) if f.endswith("_r")]
    z_st = -cz[right_pts].min(axis=0) - penetration_m
    in_st = tau >= t_f
    z = z_st.copy()
    if (~in_st).any() and in_st.any():
        z0, z1 = z_st[-1], z_st[in_st][0]  # left lift-off (= the right's at T/2) and right touchdown
        vz0 = (z1 - z0 + 0.5 * 9.81 * t_f**2) / t_f
        tt = tau[~in_st]
        z[~in_st] = z0 + vz0 * tt - 0.5 * 9.81 * tt**2
    return z


def _set_rates(x: np.ndarray, lab, tau: np.ndarray, positions) -> None:
    """Fill the joint and motor velocities of ``x`` with central differences (1e-4 s) of ``positions(tau)``."""
    dt = 1e-4
    fwd = positions(tau + dt)
    bwd = positions(np.maximum(tau - dt, 0.0))
    rate = (fwd - bwd) / (tau + dt - np.maximum(tau - dt, 0.0))
    q = [i for i, n in enumerate(lab) if n.startswith("q[")]
    th = [i for i, n in enumerate(lab) if n.startswith("theta[")]
    x[[lab.index(n.replace("q[", "v[", 1)) for n in (lab[i] for i in q)]] = rate[q]
    x[[lab.index(n.replace("theta[", "dtheta[", 1)) for n in (lab[i] for i in th)]] = rate[th]


def _template_stance_time(ocp: PeriodicOcp, states, v_target: float) -> float:
    """The stance time [s]: the right foot's sweep under the hip at ``v_target`` [m/s]."""
    plant = ocp.plant
    probe = np.linspace(0.2, 0.3, 2)
    t_f0, t_s0 = 0.1, 0.2
    xs = states(np.array([t_f0, t_f0 + t_s0]), t_f0, t_s0, False)
    outs = dict(zip(plant.outputs.name_out(), plant.outputs.map(2)(xs, np.zeros((plant.u.size, 2)), plant.p_value())))
    cx = np.asarray(outs["contact_positions"].full())[0::3]
    right_pts = [k for k, f in enumerate(ocp.biped.robot.contact_frames) if f.endswith("_r")]
    sweep = float(np.mean(cx[right_pts, 0] - cx[right_pts, 1])) + v_target * t_s0  # base moved v t_s0 meanwhile
    return max(sweep / v_target, float(probe[0]) * 0.5)


def running_pipeline_guess(ocp: PeriodicOcp, result: PipelineResult, cycle_s: float) -> Guess:
    """Guess from the pipeline's running: the half cycle from a lift-off of the left foot after the
    settling time, through the right foot's touchdown, to the right foot's lift-off, mapped onto the
    flight and stance phases; the base's forward motion scaled to the target speed."""
    e = result.elastic
    plant = ocp.plant
    t = e.time
    full = plant_states(plant, e)
    feet = list(ocp.biped.feet)
    on = e["grf_z"] > 0.01 * ocp.biped.weight
    left, right = on[:, feet.index("left")], on[:, feet.index("right")]
    k0 = int(np.searchsorted(t, ocp.spec.settle_cycles * cycle_s / 2))

    def edges(mask, rising):
        return np.nonzero((mask[1:] != mask[:-1]) & (mask[1:] == rising))[0] + 1

    try:  # right touchdown b; the left's last lift-off before it; the right's last lift-off before the left lands
        b = next(k for k in edges(right, True) if k >= k0)
        a = max(k for k in edges(left, False) if k < b)
        d = next(k for k in edges(left, True) if k > b)
        c = max(k for k in edges(right, False) if k < d)
    except (StopIteration, ValueError):
        raise ValueError("the pipeline's running has no lift-off / touchdown sequence after the settling time; "
                         "use running.guess: template") from None
    t0, t1, t2 = t[a], t[b], t[c]
    bx = plant.x.labels.index("q[base_x]")
    vx = plant.x.labels.index("v[base_x]")
    v_target = float(np.mean(ocp.spec.running.speed_bounds))

    def mapped(tau, t_f, t_s):
        src = np.where(tau <= t_f, t0 + tau / t_f * (t1 - t0), t1 + (tau - t_f) / t_s * (t2 - t1))
        rate = np.where(tau <= t_f, (t1 - t0) / t_f, (t2 - t1) / t_s)
        return src, rate

    def xf(tau, t_f, t_s):
        src, rate = mapped(np.asarray(tau, dtype=float), t_f, t_s)
        x = np.vstack([np.interp(src, t, full[:, i]) for i in range(full.shape[1])])
        vel = [i for i, n in enumerate(plant.x.labels) if n.startswith(("v[", "dtheta["))]
        x[vel] *= rate[None, :]
        stretch = v_target * (t_f + t_s) / (full[c, bx] - full[a, bx])
        x[bx] = (x[bx] - full[a, bx]) * stretch
        x[vx] *= stretch
        return x

    def uf(tau, t_f, t_s):
        return _voltage_for(ocp, xf(tau, t_f, t_s))

    return _running_blocks(ocp, t1 - t0, t2 - t1, xf, uf)
