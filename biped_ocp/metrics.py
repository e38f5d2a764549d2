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
  (:func:`find_peaks`, the same definition as ``scipy.signal.find_peaks(height=, prominence=)``,
  checked against it in the tests; written here because importing ``scipy.signal`` costs about a
  second of every ``biped-ocp run``). The phase is zero-padded so a maximum at its edge counts.

The figures are typed (:class:`~biped_ocp.results.PipelineMetrics`, ``JointMetrics``, ``FootMetrics``,
``GaitFigures``, ``FlightMetrics``, defined in :mod:`biped_ocp.results` with the other result types and
re-exported here); :func:`biped_ocp.results.to_jsonable` turns them into JSON (non-finite numbers:
``null`` plus a note).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_ocp.limits.ops import trapezoid_weights
from biped_ocp.results import (  # the figure types live with the other result types
    FlightMetrics,
    FootMetrics,
    GaitFigures,
    JointMetrics,
    PipelineMetrics,
    PipelineResult,
    RunMetadata,
    Trajectory,
    Verification,
)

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


_FOOT_KEYS: tuple[tuple[str, str, str, str], ...] = (
    # source, attribute of GaitFigures, label, format
    ("stiff", "peak_grf_z_bw", "peak GRF, stiff robot [BW]", "{:.2f}"),
    ("elastic", "peak_grf_z_bw", "peak GRF, elastic robot [BW]", "{:.2f}"),
    ("human", "peak_grf_z_bw", "peak GRF, human [BW]", "{:.2f}"),
    ("stiff", "humps_per_stance", "GRF humps per stance, stiff", "{}"),
    ("elastic", "humps_per_stance", "GRF humps per stance, elastic", "{}"),
    ("human", "humps_per_stance", "GRF humps per stance, human", "{}"),
    ("stiff", "mean_contact_time_s", "mean contact time, stiff [s]", "{:.3f}"),
    ("elastic", "mean_contact_time_s", "mean contact time, elastic [s]", "{:.3f}"),
    ("stiff", "mean_swing_time_s", "mean time off the ground, stiff [s]", "{:.3f}"),
    ("elastic", "mean_swing_time_s", "mean time off the ground, elastic [s]", "{:.3f}"),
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


def time_weights(time: np.ndarray) -> np.ndarray:
    """Trapezoidal quadrature weights [s] of sample times ``time`` [s]
    (:func:`biped_ocp.limits.ops.trapezoid_weights`): ``sum(w * f) = trapz(f, time)``; ones for one sample."""
    return trapezoid_weights(time)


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


def _local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of local maxima; a flat peak counts once, at its middle (rounded down), as in scipy."""
    n = x.size
    out = []
    i = 1
    while i < n - 1:
        if x[i - 1] < x[i]:
            ahead = i + 1
            while ahead < n - 1 and x[ahead] == x[i]:
                ahead += 1
            if x[ahead] < x[i]:
                out.append((i + ahead - 1) // 2)
                i = ahead
        i += 1
    return np.asarray(out, dtype=int)


def _prominences(x: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Topographic prominence of each peak (the definition of ``scipy.signal.peak_prominences``)."""
    out = np.empty(peaks.size)
    for k, p in enumerate(peaks):
        higher_left = np.flatnonzero(x[:p] > x[p])
        lo = higher_left[-1] + 1 if higher_left.size else 0
        higher_right = np.flatnonzero(x[p + 1:] > x[p])
        hi = p + 1 + higher_right[0] if higher_right.size else x.size
        out[k] = x[p] - max(float(np.min(x[lo:p + 1])), float(np.min(x[p:hi])))
    return out


def find_peaks(x: np.ndarray, height: float, prominence: float) -> np.ndarray:
    """Local maxima of ``x`` with ``x >= height`` and prominence ``>= prominence``.

    Same result as ``scipy.signal.find_peaks(x, height=height, prominence=prominence)[0]``
    (tested against it); local maxima at the first and last sample do not count.

    Parameters
    ----------
    x : ndarray (n,)
        Samples [any unit].
    height, prominence : float
        Minimum height and prominence [unit of ``x``].

    Returns
    -------
    ndarray of int
        Peak indices, increasing.
    """
    x = np.asarray(x, dtype=float)
    peaks = _local_maxima(x)
    peaks = peaks[x[peaks] >= height] if peaks.size else peaks
    if peaks.size:
        peaks = peaks[_prominences(x, peaks) >= prominence]
    return peaks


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
    return int(find_peaks(padded, height=fraction * peak, prominence=fraction * peak).size)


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


def _motor_side(metadata: RunMetadata, joint: str) -> tuple[float, float] | None:
    """(total ratio z, gear efficiency eta) of a joint's unit, if the metadata names it."""
    rec = metadata.actuators.get(joint)
    if rec is None:
        return None
    z, eta = float(rec.total_ratio), float(rec.efficiency)
    return (z, eta) if math.isfinite(z) and math.isfinite(eta) and z > 0 and eta > 0 else None


# ------------------------------------------------------------------------------------------ metrics


def joint_metrics(result: PipelineResult, joint: str) -> JointMetrics:
    """Key figures of one actuated joint.

    Parameters
    ----------
    result : PipelineResult
    joint : str
        Actuated joint name (e.g. ``"knee_r"``).

    Returns
    -------
    JointMetrics
        Motor-side torques only when ``result.metadata.actuators[joint]`` gives the total ratio
        and efficiency.
    """
    md = result.metadata
    el, st, ref = result.elastic, result.stiff, result.reference
    t = el.time
    supply = float(md.supply_voltage_v)
    u = el.column("voltage", joint)
    u_cmd = el.column("voltage_cmd", joint) if "voltage_cmd" in el.signals else u
    sat = el.column("saturated", joint) if "saturated" in el.signals else (np.abs(u_cmd) >= supply)
    tau_m = el.column("tau_m", joint)
    q_d = _on_grid(ref, "q_d", joint, t)
    err_q = np.degrees(el.column("q", joint) - q_d)
    th_c = el.column("theta_c_used", joint) if "theta_c_used" in el.signals \
        else _on_grid(result.computed, "theta_c", joint, t)
    err_th = np.degrees(el.column("theta", joint) - th_c)
    tc = _common_time(st, el)
    tau_st = _on_grid(st, "tau_st", joint, tc)
    tau_el = _on_grid(el, "tau_el", joint, tc)
    share = time_fraction(t, sat)
    extra: dict[str, float] = {}
    ms = _motor_side(md, joint)
    if ms is not None:
        z, eta = ms
        extra = {"total_ratio": z, "gear_efficiency": eta, "peak_abs_motor_torque_nm": _peak_abs(tau_m) / (eta * z),
                 "rms_motor_torque_nm": time_rms(t, tau_m) / (eta * z)}
    return JointMetrics(
        group=md.groups[list(md.actuated).index(joint)],
        peak_abs_voltage_v=_peak_abs(u),
        peak_abs_voltage_cmd_v=_peak_abs(u_cmd),
        peak_abs_voltage_over_supply=_peak_abs(u) / supply,
        time_at_voltage_limit_pct=100.0 * share,
        time_at_voltage_limit_s=share * float(t[-1] - t[0]) if t.size > 1 else 0.0,
        peak_motor_speed_rpm=_peak_abs(el.column("motor_speed", joint)) * RAD_PER_S_TO_RPM,
        peak_motor_speed_joint_side_rpm=_peak_abs(el.column("dtheta", joint)) * RAD_PER_S_TO_RPM,
        peak_joint_speed_rpm=_peak_abs(el.column("v", joint)) * RAD_PER_S_TO_RPM,
        peak_reference_speed_rpm=_peak_abs(ref.column("dq_d", joint)) * RAD_PER_S_TO_RPM
        if "dq_d" in ref.signals else None,
        peak_abs_motor_torque_joint_side_nm=_peak_abs(tau_m),
        rms_motor_torque_joint_side_nm=time_rms(t, tau_m),
        peak_abs_current_a=_peak_abs(el.column("current", joint)),
        rms_current_a=time_rms(t, el.column("current", joint)),
        rms_tracking_error_q_deg=time_rms(t, err_q),
        max_abs_tracking_error_q_deg=_peak_abs(err_q),
        rms_tracking_error_theta_deg=time_rms(t, err_th),
        peak_abs_tau_st_nm=_peak_abs(st.column("tau_st", joint)),
        peak_abs_tau_el_nm=_peak_abs(el.column("tau_el", joint)),
        rms_tau_st_minus_tau_el_nm=time_rms(tc, tau_st - tau_el),
        rms_tau_st_nm=time_rms(tc, tau_st),
        **extra,
    )


def _gait(time: np.ndarray, force_bw: np.ndarray, threshold: float, hump_fraction: float) -> GaitFigures:
    ph = gait_phases(time, force_bw, threshold, hump_fraction)
    return GaitFigures(peak_grf_z_bw=_peak_abs(force_bw) if force_bw.size else None, n_stances=ph["n_stances"],
                       humps_per_stance=ph["humps_per_stance"], max_humps_per_stance=ph["max_humps_per_stance"],
                       mean_contact_time_s=ph["mean_contact_time_s"], mean_swing_time_s=ph["mean_swing_time_s"],
                       stance_start_times_s=ph["stance_start_times_s"], contact_times_s=ph["contact_times_s"],
                       swing_times_s=ph["swing_times_s"])


def foot_metrics(result: PipelineResult, foot: str, contact_threshold_bw: float = 0.01,
                 hump_fraction: float = 0.1) -> FootMetrics:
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
    FootMetrics
        ``human`` is None when the reference has no human GRF for this foot.
    """
    weight = float(result.metadata.mass_kg) * GRAVITY
    figs = {name: _gait(traj.time, traj.column("grf_z", foot) / weight, contact_threshold_bw, hump_fraction)
            for name, traj in (("stiff", result.stiff), ("elastic", result.elastic))}
    ref = result.reference
    human = None
    if "human_grf_z_bw" in ref.signals and foot in ref.columns.get("human_grf_z_bw", ()):
        human = _gait(ref.time, ref.column("human_grf_z_bw", foot), contact_threshold_bw, hump_fraction)
    return FootMetrics(stiff=figs["stiff"], elastic=figs["elastic"], human=human)


def pipeline_metrics(result: PipelineResult, verification: Verification | None = None,
                     contact_threshold_bw: float = 0.01, hump_fraction: float = 0.1) -> PipelineMetrics:
    """Key figures of a pipeline result, SI units with unit-suffixed names.

    Parameters
    ----------
    result : PipelineResult
        A result of :func:`biped_ocp.pipeline.run.run_pipeline`; a failed one is measured over the
        part that was integrated (``duration_s`` says how much).
    verification : Verification, optional
        Residuals and the tolerance re-run, carried along for the summary.
    contact_threshold_bw : float
        Vertical GRF above which a foot is in contact [body weights].
    hump_fraction : float
        Minimum height and prominence of a GRF hump relative to its contact phase's peak.

    Returns
    -------
    PipelineMetrics
    """
    md = result.metadata
    el = result.elastic
    weight = float(md.mass_kg) * GRAVITY
    thr = contact_threshold_bw * weight
    joints = {j: joint_metrics(result, j) for j in md.actuated}
    feet = {f: foot_metrics(result, f, contact_threshold_bw, hump_fraction) for f in md.feet}
    ft = {name: _flight_times(traj.time, traj["grf_z"], thr) for name, traj in (("stiff", result.stiff),
                                                                                 ("elastic", el))}
    flight = FlightMetrics(flight_times_stiff_s=ft["stiff"], flight_times_elastic_s=ft["elastic"],
                           mean_flight_time_stiff_s=float(np.mean(ft["stiff"])) if ft["stiff"] else None,
                           mean_flight_time_elastic_s=float(np.mean(ft["elastic"])) if ft["elastic"] else None)
    return PipelineMetrics(
        problem=result.problem_name,
        solver_status=result.status,
        duration_s=float(el.time[-1] - el.time[0]) if el.time.size else 0.0,
        duration_requested_s=md.duration_s,
        supply_voltage_v=float(md.supply_voltage_v),
        mass_kg=float(md.mass_kg),
        body_weight_n=weight,
        definitions={
            "contact_threshold_bw": contact_threshold_bw,
            "hump_fraction_of_phase_peak": hump_fraction,
            "time_average": "trapezoidal time integral / record duration",
            "time_at_voltage_limit": "share of the record with |U_cmd| >= supply (saturated flag)",
            "body_weight": f"mass_kg * {GRAVITY} m/s^2",
        },
        joints=joints,
        feet=feet,
        flight=flight,
        motor_side_torque_available=all(m.peak_abs_motor_torque_nm is not None for m in joints.values()),
        verification=verification,
    )


# ------------------------------------------------------------------------------------------ tables


def _fmt(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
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


def summary_table(metrics: PipelineMetrics) -> list[SummaryTable]:
    """Tables of the key figures for the HTML report.

    Parameters
    ----------
    metrics : PipelineMetrics
        Output of :func:`pipeline_metrics`.

    Returns
    -------
    list of SummaryTable
        ``Joints`` (one row per quantity, one column per actuated joint), ``Feet`` (one row per
        quantity, one column per foot) and ``Flight`` (no foot on the ground). Rows whose values are
        missing for every column are left out.
    """
    tables = []
    names = list(metrics.joints)
    rows = []
    for key, label, fmt in _JOINT_KEYS:
        cells = [_fmt(getattr(metrics.joints[n], key), fmt) for n in names]
        if not all(c == "-" for c in cells):
            rows.append((label, *cells))
    tables.append(SummaryTable("Joints", ("quantity", *names), tuple(rows)))
    feet = list(metrics.feet)
    rows = []
    for source, key, label, fmt in _FOOT_KEYS:
        cells = []
        for f in feet:
            g = metrics.feet[f].source(source)
            cells.append(_fmt(getattr(g, key) if g is not None else None, fmt))
        if not all(c == "-" for c in cells):
            rows.append((label, *cells))
    tables.append(SummaryTable("Feet", ("quantity", *feet), tuple(rows)))
    fl = metrics.flight
    rows = []
    for name in ("stiff", "elastic"):
        times = getattr(fl, f"flight_times_{name}_s") or []
        rows.append((f"{name} robot", str(len(times)), _fmt(getattr(fl, f"mean_flight_time_{name}_s"), "{:.3f}"),
                     _fmt(max(times) if times else None, "{:.3f}")))
    tables.append(SummaryTable("Flight (no foot on the ground)", ("robot", "flight phases", "mean [s]", "longest [s]"),
                               tuple(rows)))
    return tables
