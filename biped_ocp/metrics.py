"""Key figures of a pipeline result: the numbers behind the paper's Fig. 5 and Sec. V statements.

:func:`pipeline_metrics` reads a :class:`~biped_ocp.results.PipelineResult` and returns a
JSON-ready dict in SI units (every key carries its unit suffix: ``_v``, ``_a``, ``_nm``, ``_rpm``,
``_deg``, ``_s``, ``_pct``, ``_bw`` = body weights). :func:`summary_table` turns that dict into
rows for the HTML report. Both read results only (no model, no CasADi).

Definitions
-----------
* Time averages (RMS, time at the voltage limit) are trapezoidal time integrals over the record
  divided by its duration, so they do not depend on the output step as long as it resolves the signal.
* Time at the voltage limit: fraction of the record during which the commanded voltage reaches the
  supply, ``|U_cmd| >= U_supply`` (the pipeline's ``saturated`` flag).
* Contact phase of a foot: a maximal run of samples with vertical GRF above
  ``contact_threshold_bw`` body weights. A GRF hump is a local maximum inside a contact phase whose
  height and prominence are both at least ``hump_fraction`` of that phase's peak
  (``scipy.signal.find_peaks``; the phase is zero-padded so a maximum at its edge counts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.signal import find_peaks

from biped_ocp.results import PipelineResult, Trajectory

#: Standard gravity [m/s^2], for body weights.
GRAVITY = 9.81
#: rad/s -> rpm.
RAD_PER_S_TO_RPM = 60.0 / (2.0 * math.pi)

_JOINT_KEYS: tuple[tuple[str, str, str], ...] = (
    # key, label, format
    ("peak_abs_voltage_v", "peak |U| [V]", "{:.1f}"),
    ("peak_abs_voltage_cmd_v", "peak |U_cmd| (before clipping) [V]", "{:.1f}"),
    ("time_at_voltage_limit_pct", "time at voltage limit [%]", "{:.1f}"),
    ("peak_motor_speed_rpm", "peak motor speed [rpm]", "{:.0f}"),
    ("peak_motor_speed_joint_side_rpm", "peak motor speed, joint side [rpm]", "{:.1f}"),
    ("peak_reference_speed_rpm", "peak joint speed, reference q_d [rpm]", "{:.1f}"),
    ("peak_joint_speed_rpm", "peak joint speed, elastic robot [rpm]", "{:.1f}"),
    ("peak_abs_motor_torque_joint_side_nm", "peak |tau_m|, joint side [N m]", "{:.1f}"),
    ("rms_motor_torque_joint_side_nm", "RMS tau_m, joint side [N m]", "{:.2f}"),
    ("peak_abs_motor_torque_nm", "peak |tau_m|, motor side [N m]", "{:.3f}"),
    ("rms_motor_torque_nm", "RMS tau_m, motor side [N m]", "{:.3f}"),
    ("peak_abs_current_a", "peak |I| [A]", "{:.1f}"),
    ("rms_current_a", "RMS I [A]", "{:.2f}"),
    ("rms_tracking_error_q_deg", "RMS(q_el - q_d) [deg]", "{:.2f}"),
    ("max_abs_tracking_error_q_deg", "max |q_el - q_d| [deg]", "{:.2f}"),
    ("rms_tracking_error_theta_deg", "RMS(theta - theta_c) [deg]", "{:.2f}"),
    ("peak_abs_tau_st_nm", "peak |tau_st| [N m]", "{:.1f}"),
    ("peak_abs_tau_el_nm", "peak |tau_el| [N m]", "{:.1f}"),
    ("rms_tau_st_minus_tau_el_nm", "RMS(tau_st - tau_el) [N m]", "{:.2f}"),
    ("rms_tau_st_nm", "RMS tau_st [N m]", "{:.2f}"),
)

_FOOT_KEYS: tuple[tuple[str, str, str], ...] = (
    ("peak_grf_z_stiff_bw", "peak GRF, stiff robot [BW]", "{:.2f}"),
    ("peak_grf_z_elastic_bw", "peak GRF, elastic robot [BW]", "{:.2f}"),
    ("peak_grf_z_human_bw", "peak GRF, human [BW]", "{:.2f}"),
    ("humps_per_stance_stiff", "GRF humps per stance, stiff", "{}"),
    ("humps_per_stance_elastic", "GRF humps per stance, elastic", "{}"),
    ("humps_per_stance_human", "GRF humps per stance, human", "{}"),
    ("mean_contact_time_stiff_s", "mean contact time, stiff [s]", "{:.3f}"),
    ("mean_contact_time_elastic_s", "mean contact time, elastic [s]", "{:.3f}"),
    ("mean_swing_time_stiff_s", "mean time off the ground, stiff [s]", "{:.3f}"),
    ("mean_swing_time_elastic_s", "mean time off the ground, elastic [s]", "{:.3f}"),
)


@dataclass(frozen=True)
class SummaryTable:
    """A table for the HTML report.

    Attributes
    ----------
    title : str
    header : tuple of str
        Column headings (first column: the quantity with its unit).
    rows : tuple of tuple of str
        Formatted cells; ``"-"`` where a value is not available.
    """

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


# ------------------------------------------------------------------------------------------ helpers


def _finite_or_none(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def time_weights(time: np.ndarray) -> np.ndarray:
    """Trapezoidal quadrature weights of a sample grid.

    Parameters
    ----------
    time : ndarray (N,)
        Sample times [s], increasing.

    Returns
    -------
    ndarray (N,)
        Weights [s] with ``sum(w * f) = trapz(f, time)``; all ones for a single sample.
    """
    t = np.asarray(time, dtype=float)
    if t.size < 2:
        return np.ones(t.size)
    dt = np.diff(t)
    w = np.zeros(t.size)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w


def time_rms(time: np.ndarray, signal: np.ndarray) -> float:
    """Root mean square over time, ``sqrt(trapz(x^2, t) / (t[-1] - t[0]))``.

    Parameters
    ----------
    time : ndarray (N,)
        Sample times [s].
    signal : ndarray (N,)
        Samples [any unit].

    Returns
    -------
    float
        RMS [unit of ``signal``]; NaN for an empty record, ``|x|`` for a single sample.
    """
    x = np.asarray(signal, dtype=float)
    if x.size == 0:
        return math.nan
    w = time_weights(time)
    return math.sqrt(float(np.sum(w * x * x) / np.sum(w)))


def time_fraction(time: np.ndarray, flag: np.ndarray) -> float:
    """Fraction of the record's duration during which ``flag`` is true (trapezoidal weights).

    Parameters
    ----------
    time : ndarray (N,)
        Sample times [s].
    flag : ndarray (N,)
        Truth values (non-zero = true).

    Returns
    -------
    float
        Fraction in [0, 1]; NaN for an empty record.
    """
    f = np.asarray(flag, dtype=float) != 0
    if f.size == 0:
        return math.nan
    w = time_weights(time)
    return float(np.sum(w * f) / np.sum(w))


def _peak_abs(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else math.nan


def contact_phases(force: np.ndarray, threshold: float) -> list[tuple[int, int]]:
    """Maximal runs of samples with ``force > threshold``.

    Parameters
    ----------
    force : ndarray (N,)
        Vertical ground reaction force [any unit].
    threshold : float
        Contact threshold [same unit].

    Returns
    -------
    list of (start, stop)
        Half-open sample index ranges, in time order.
    """
    on = np.asarray(force, dtype=float) > threshold
    if on.size == 0:
        return []
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def count_humps(force: np.ndarray, fraction: float = 0.1) -> int:
    """Number of humps of one contact phase's force profile.

    A hump is a local maximum whose height and prominence are both at least ``fraction`` times
    the phase's peak. The profile is zero-padded, so a maximum at the phase's first or last sample
    (a phase cut by the start or end of the record) counts.

    Parameters
    ----------
    force : ndarray (n,)
        Force samples of one contact phase [any unit].
    fraction : float
        Minimum height and prominence relative to the phase's peak.

    Returns
    -------
    int
        0 for an empty or non-positive profile.
    """
    f = np.asarray(force, dtype=float)
    if f.size == 0 or not np.any(f > 0):
        return 0
    peak = float(np.max(f))
    padded = np.concatenate([[0.0], f, [0.0]])
    idx, _ = find_peaks(padded, height=fraction * peak, prominence=fraction * peak)
    return int(idx.size)


def gait_phases(time: np.ndarray, force: np.ndarray, threshold: float, hump_fraction: float) -> dict[str, Any]:
    """Contact phases, their humps and durations for one foot.

    Parameters
    ----------
    time : ndarray (N,)
        Sample times [s].
    force : ndarray (N,)
        Vertical GRF [body weights].
    threshold : float
        Contact threshold [body weights].
    hump_fraction : float
        See :func:`count_humps`.

    Returns
    -------
    dict
        ``humps_per_stance`` (list of int, every phase incl. ones cut by the record's ends),
        ``contact_times_s`` (complete phases), ``swing_times_s`` (complete gaps between phases),
        their means (``None`` if there is none), ``n_stances``, ``stance_start_times_s``.
    """
    t = np.asarray(time, dtype=float)
    phases = contact_phases(force, threshold)
    n = t.size
    humps = [count_humps(np.asarray(force)[a:b], hump_fraction) for a, b in phases]
    complete = [(a, b) for a, b in phases if a > 0 and b < n]
    contact = [float(t[b - 1] - t[a]) for a, b in complete]
    swing = [float(t[phases[k + 1][0]] - t[phases[k][1] - 1]) for k in range(len(phases) - 1)]
    return {
        "n_stances": len(phases),
        "stance_start_times_s": [float(t[a]) for a, _ in phases],
        "humps_per_stance": humps,
        "max_humps_per_stance": max(humps) if humps else None,
        "contact_times_s": contact,
        "mean_contact_time_s": float(np.mean(contact)) if contact else None,
        "swing_times_s": swing,
        "mean_swing_time_s": float(np.mean(swing)) if swing else None,
    }


def _flight_times(time: np.ndarray, forces: np.ndarray, threshold: float) -> list[float]:
    """Durations of complete intervals with no foot on the ground [s]."""
    t = np.asarray(time, dtype=float)
    if t.size == 0:
        return []
    airborne = np.all(np.asarray(forces) <= threshold, axis=1)
    runs = contact_phases(airborne.astype(float), 0.5)
    return [float(t[min(b, t.size - 1)] - t[max(a - 1, 0)]) for a, b in runs if a > 0 and b < t.size]


def _on_grid(traj: Trajectory, name: str, label: str, time: np.ndarray) -> np.ndarray:
    """Column ``label`` of ``traj[name]`` at ``time`` (linear interpolation when the grids differ)."""
    col = traj.column(name, label)
    if traj.time.shape == time.shape and np.array_equal(traj.time, time):
        return col
    return np.interp(time, traj.time, col, left=np.nan, right=np.nan)


def _common_time(*trajs: Trajectory) -> np.ndarray:
    """The sample times common to the trajectories (the shortest record's grid, clipped to the others)."""
    shortest = min(trajs, key=lambda tr: tr.time.size)
    t = shortest.time
    end = min(float(tr.time[-1]) if tr.time.size else -math.inf for tr in trajs)
    return t[t <= end + 1e-12]


def _motor_side(metadata: dict[str, Any], joint: str) -> tuple[float, float] | None:
    """(total ratio z, gear efficiency eta) of a joint's unit from ``metadata["actuators"]``, if present."""
    act = metadata.get("actuators")
    if not isinstance(act, dict) or joint not in act:
        return None
    rec = act[joint]
    try:
        z = float(rec["total_ratio"])
        eta = float(rec.get("efficiency", 1.0))
    except (KeyError, TypeError, ValueError):
        return None
    return (z, eta) if z > 0 and eta > 0 else None


# ------------------------------------------------------------------------------------------ metrics


def joint_metrics(result: PipelineResult, joint: str) -> dict[str, Any]:
    """Key figures of one actuated joint.

    Parameters
    ----------
    result : PipelineResult
    joint : str
        Actuated joint name (e.g. ``"knee_r"``).

    Returns
    -------
    dict
        See the module docstring; keys listed in ``summary_table``. Motor-side torques are present
        only when ``result.metadata["actuators"][joint]`` gives ``total_ratio`` (and ``efficiency``).
    """
    md = result.metadata
    el, st, ref = result.elastic, result.stiff, result.reference
    t = el.time
    supply = float(md["supply_voltage_v"])
    out: dict[str, Any] = {"group": md["groups"][list(md["actuated"]).index(joint)]}

    u = el.column("voltage", joint)
    u_cmd = el.column("voltage_cmd", joint) if "voltage_cmd" in el.signals else u
    sat = el.column("saturated", joint) if "saturated" in el.signals else (np.abs(u_cmd) >= supply)
    tau_m = el.column("tau_m", joint)
    cur = el.column("current", joint)
    w_m = el.column("motor_speed", joint)
    dth = el.column("dtheta", joint)
    out["peak_abs_voltage_v"] = _peak_abs(u)
    out["peak_abs_voltage_cmd_v"] = _peak_abs(u_cmd)
    out["peak_abs_voltage_over_supply"] = _peak_abs(u) / supply
    out["time_at_voltage_limit_pct"] = 100.0 * time_fraction(t, sat)
    out["time_at_voltage_limit_s"] = time_fraction(t, sat) * float(t[-1] - t[0]) if t.size > 1 else 0.0
    out["peak_motor_speed_rpm"] = _peak_abs(w_m) * RAD_PER_S_TO_RPM
    out["peak_motor_speed_joint_side_rpm"] = _peak_abs(dth) * RAD_PER_S_TO_RPM
    out["peak_joint_speed_rpm"] = _peak_abs(el.column("v", joint)) * RAD_PER_S_TO_RPM
    out["peak_reference_speed_rpm"] = _peak_abs(ref.column("dq_d", joint)) * RAD_PER_S_TO_RPM \
        if "dq_d" in ref.signals else None
    out["peak_abs_motor_torque_joint_side_nm"] = _peak_abs(tau_m)
    out["rms_motor_torque_joint_side_nm"] = time_rms(t, tau_m)
    ms = _motor_side(md, joint)
    if ms is not None:
        z, eta = ms
        out["total_ratio"] = z
        out["gear_efficiency"] = eta
        out["peak_abs_motor_torque_nm"] = _peak_abs(tau_m) / (eta * z)
        out["rms_motor_torque_nm"] = time_rms(t, tau_m) / (eta * z)
    out["peak_abs_current_a"] = _peak_abs(cur)
    out["rms_current_a"] = time_rms(t, cur)

    q_el = el.column("q", joint)
    q_d = _on_grid(ref, "q_d", joint, t)
    err_q = np.degrees(q_el - q_d)
    out["rms_tracking_error_q_deg"] = time_rms(t, err_q)
    out["max_abs_tracking_error_q_deg"] = _peak_abs(err_q)
    if "theta_c_used" in el.signals:
        th_c = el.column("theta_c_used", joint)
    else:
        th_c = _on_grid(result.computed, "theta_c", joint, t)
    err_th = np.degrees(el.column("theta", joint) - th_c)
    out["rms_tracking_error_theta_deg"] = time_rms(t, err_th)

    tc = _common_time(st, el)
    tau_st = _on_grid(st, "tau_st", joint, tc)
    tau_el = _on_grid(el, "tau_el", joint, tc)
    out["peak_abs_tau_st_nm"] = _peak_abs(st.column("tau_st", joint))
    out["peak_abs_tau_el_nm"] = _peak_abs(el.column("tau_el", joint))
    out["rms_tau_st_minus_tau_el_nm"] = time_rms(tc, tau_st - tau_el)
    out["rms_tau_st_nm"] = time_rms(tc, tau_st)
    return out


def foot_metrics(result: PipelineResult, foot: str, contact_threshold_bw: float = 0.01,
                 hump_fraction: float = 0.1) -> dict[str, Any]:
    """GRF peaks, humps and contact timing of one foot, for the stiff and elastic robot and the human.

    Parameters
    ----------
    result : PipelineResult
    foot : str
        Foot name (``"left"`` / ``"right"``).
    contact_threshold_bw : float
        Vertical GRF above which the foot is in contact [body weights].
    hump_fraction : float
        See :func:`count_humps`.

    Returns
    -------
    dict
        ``peak_grf_z_{stiff,elastic,human}_bw``, ``humps_per_stance_{...}`` (list per contact phase),
        ``mean_contact_time_{...}_s``, ``mean_swing_time_{...}_s`` and the per-phase lists under
        ``phases_{...}``. Human entries are ``None`` when the reference has no human GRF.
    """
    weight = float(result.metadata["mass_kg"]) * GRAVITY
    out: dict[str, Any] = {}
    sources: list[tuple[str, np.ndarray, np.ndarray]] = []
    for name, traj in (("stiff", result.stiff), ("elastic", result.elastic)):
        sources.append((name, traj.time, traj.column("grf_z", foot) / weight))
    ref = result.reference
    if "human_grf_z_bw" in ref.signals and foot in ref.columns.get("human_grf_z_bw", ()):
        sources.append(("human", ref.time, ref.column("human_grf_z_bw", foot)))
    for name in ("stiff", "elastic", "human"):
        out[f"peak_grf_z_{name}_bw"] = None
        out[f"humps_per_stance_{name}"] = None
    for name, t, f in sources:
        ph = gait_phases(t, f, contact_threshold_bw, hump_fraction)
        out[f"peak_grf_z_{name}_bw"] = _peak_abs(f) if f.size else None
        out[f"humps_per_stance_{name}"] = ph["humps_per_stance"]
        out[f"max_humps_per_stance_{name}"] = ph["max_humps_per_stance"]
        out[f"n_stances_{name}"] = ph["n_stances"]
        out[f"mean_contact_time_{name}_s"] = ph["mean_contact_time_s"]
        out[f"mean_swing_time_{name}_s"] = ph["mean_swing_time_s"]
        out[f"phases_{name}"] = {k: ph[k] for k in ("stance_start_times_s", "contact_times_s", "swing_times_s")}
    return out


def pipeline_metrics(result: PipelineResult, verification: dict | None = None, contact_threshold_bw: float = 0.01,
                     hump_fraction: float = 0.1) -> dict[str, Any]:
    """Key figures of a pipeline result, JSON-ready, SI units with unit-suffixed keys.

    Parameters
    ----------
    result : PipelineResult
        A result of :func:`biped_ocp.pipeline.run.run_pipeline`; a failed one is measured over the
        part that was integrated (``duration_s`` says how much).
    verification : dict, optional
        Residuals from :mod:`biped_ocp.verify`; included verbatim under ``"verification"``.
    contact_threshold_bw : float
        Vertical GRF above which a foot is in contact [body weights].
    hump_fraction : float
        Minimum height and prominence of a GRF hump relative to its contact phase's peak.

    Returns
    -------
    dict
        ``problem``, ``status``, ``duration_s`` (elastic record), ``duration_requested_s``,
        ``supply_voltage_v``, ``mass_kg``, ``body_weight_n``, ``definitions``, ``joints``
        (name -> :func:`joint_metrics`), ``feet`` (name -> :func:`foot_metrics`), ``flight``
        (intervals with no foot on the ground, stiff and elastic), ``motor_side_torque_available``,
        ``verification``. Non-finite numbers are replaced by ``None``.
    """
    md = result.metadata
    el = result.elastic
    weight = float(md["mass_kg"]) * GRAVITY
    thr = contact_threshold_bw * weight
    joints = {j: joint_metrics(result, j) for j in md["actuated"]}
    feet = {f: foot_metrics(result, f, contact_threshold_bw, hump_fraction) for f in md["feet"]}
    flight: dict[str, Any] = {}
    for name, traj in (("stiff", result.stiff), ("elastic", el)):
        ft = _flight_times(traj.time, traj["grf_z"], thr)
        flight[f"flight_times_{name}_s"] = ft
        flight[f"mean_flight_time_{name}_s"] = float(np.mean(ft)) if ft else None
    out = {
        "problem": result.problem_name,
        "status": result.status,
        "duration_s": float(el.time[-1] - el.time[0]) if el.time.size else 0.0,
        "duration_requested_s": md.get("duration_s"),
        "supply_voltage_v": float(md["supply_voltage_v"]),
        "mass_kg": float(md["mass_kg"]),
        "body_weight_n": weight,
        "definitions": {
            "contact_threshold_bw": contact_threshold_bw,
            "hump_fraction_of_phase_peak": hump_fraction,
            "time_average": "trapezoidal time integral / record duration",
            "time_at_voltage_limit": "share of the record with |U_cmd| >= supply (saturated flag)",
            "body_weight": f"mass_kg * {GRAVITY} m/s^2",
        },
        "joints": joints,
        "feet": feet,
        "flight": flight,
        "motor_side_torque_available": all("peak_abs_motor_torque_nm" in m for m in joints.values()),
        "verification": verification,
    }
    return json_ready(out)


def json_ready(obj: Any) -> Any:
    """Plain-Python copy of ``obj`` for strict JSON.

    Parameters
    ----------
    obj : any
        Nested dicts, lists, tuples, numpy arrays and scalars.

    Returns
    -------
    any
        Dicts with str keys, lists, bool, int, float, str, None; non-finite floats become None.
    """
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _finite_or_none(obj)
    return obj


# ------------------------------------------------------------------------------------------ tables


def _fmt(value: Any, fmt: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, list):  # humps per stance
        if not value:
            return "-"
        single = sum(1 for v in value if v == 1)
        return f"{single} of {len(value)} single-humped, max {max(value)}"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def summary_table(metrics: dict[str, Any]) -> list[SummaryTable]:
    """Tables of the key figures for the HTML report.

    Parameters
    ----------
    metrics : dict
        Output of :func:`pipeline_metrics`.

    Returns
    -------
    list of SummaryTable
        ``Joints`` (one row per quantity, one column per actuated joint), ``Feet`` (one row per
        quantity, one column per foot) and ``Flight`` (no foot on the ground). Rows whose values are
        missing for every column are left out.
    """
    tables = []
    for title, block, keys in (("Joints", metrics["joints"], _JOINT_KEYS), ("Feet", metrics["feet"], _FOOT_KEYS)):
        names = list(block)
        rows = []
        for key, label, fmt in keys:
            cells = [_fmt(block[n].get(key), fmt) for n in names]
            if all(c == "-" for c in cells):
                continue
            rows.append((label, *cells))
        tables.append(SummaryTable(title, ("quantity", *names), tuple(rows)))
    fl = metrics.get("flight", {})
    rows = []
    for name in ("stiff", "elastic"):
        times = fl.get(f"flight_times_{name}_s") or []
        rows.append((f"{name} robot", str(len(times)), _fmt(fl.get(f"mean_flight_time_{name}_s"), "{:.3f}"),
                     _fmt(max(times) if times else None, "{:.3f}")))
    tables.append(SummaryTable("Flight (no foot on the ground)", ("robot", "flight phases", "mean [s]", "longest [s]"),
                               tuple(rows)))
    return tables
