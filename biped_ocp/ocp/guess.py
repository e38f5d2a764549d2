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

from biped_ocp.ocp.periodic import Guess, PeriodicOcp
from biped_ocp.results import PipelineResult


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
    full = np.zeros((len(t), plant.x.size))
    for block in ("q", "v", "theta", "dtheta"):
        full[:, plant.x[block]] = e[block]
    if plant.x.block_size("current"):
        full[:, plant.x["current"]] = e["current"][:, list(np.nonzero(plant.inductive)[0])]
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
    """Guess for ``target`` from a solution of ``source`` on another mesh (mesh continuation).

    Both OCPs have the same phases; states are interpolated linearly in time at the target's
    state columns, controls taken from the source interval containing each target control time,
    phase durations and epigraph variables copied.
    """
    vals = source.evaluator()(result.w, p_value)
    node_t = np.asarray(vals[0].full()).ravel()
    x_src = result.values["x"]
    u_src = result.values["u"]
    ts = source.scheme.state_times(node_t)
    tu = source.scheme.control_times(node_t)
    blocks = {k: v for k, v in result.values.items()
              if k in ("flight_duration", "stance_duration", "cycle_duration", "peak_voltage")}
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
    blocks["x"] = np.vstack([np.interp(ts_new, ts, row) for row in x_src])
    if source.scheme.name == "radau":
        idx = np.clip(np.searchsorted(tu, tu_new, side="right") - 1, 0, u_src.shape[1] - 1)
        blocks["u"] = u_src[:, idx]
    else:
        blocks["u"] = np.vstack([np.interp(tu_new, tu, row) for row in u_src])
    if "xdot" in [b.name for b in target.nlp._blocks]:
        blocks["xdot"] = np.gradient(blocks["x"], ts_new, axis=1)
    return Guess(blocks)
