"""The two verdicts on a pipeline simulation: its status and the design's feasibility.

A run that integrated to the end is not yet a result. :func:`assess` reads the
:class:`~biped_ocp.results.PipelineResult`, its :class:`~biped_ocp.results.Verification` and the
problem's ``checks:`` thresholds (:class:`~biped_ocp.spec.checks_schema.Checks`) and returns
:class:`~biped_ocp.results.Verdicts` with every check named:

Simulation status (``ok`` / ``failed`` / ``implausible``)
    ``integration``            every step integrated to the final time (else ``failed``);
    ``finite_signals``         no NaN or inf in the recorded signals;
    ``ground_penetration``     no skeleton point (base, trunk top, joint origins, contact points) of
                               the stiff or elastic robot deeper below the ground than
                               ``ground_penetration_factor`` reference penetrations, and never deeper
                               than the absolute floor :func:`penetration_floor_m` (2 cm, or 10 % of
                               the leg length for a smaller robot) whatever the factor allows;
    ``base_height``            the base never higher above the ground than its straight-leg height
                               plus :data:`MAX_RISE_LEG_LENGTHS` leg lengths;
    ``motor_speed``            no motor faster than :data:`MAX_SPEED_OVER_NO_LOAD` times its no-load
                               speed at the supply, U / k_e;
    ``motor_current``          no motor current above ``1 + MAX_SPEED_OVER_NO_LOAD`` times the stall
                               current at the supply, U / R (the most |U| + k_e |omega| can drive);
    ``motor_energy``           no motor gives more mechanical energy (k_t I omega integrated) than it
                               draws electrically (U I integrated), beyond a numerical tolerance;
                               the last four are physical bounds with no threshold in ``checks:``;
    ``joint_limits``           no joint beyond its hard limit by more than ``joint_limit_margin_deg``;
    ``tolerance_rerun``        the re-run at tolerances / 100 finished, and changed peak |U|, peak
                               GRF and the share of time at the voltage limit by at most the
                               ``tolerance_*`` bounds (checked only when the re-run was made:
                               ``biped-ocp run``).
    Any failed check makes the run ``implausible`` (``failed`` wins over it).

Design verdict (``feasible`` / ``infeasible``; ``not assessed`` unless the status is ``ok``)
    ``tracking_error``         RMS(q_el - q_d) of every joint within ``max_rms_tracking_error_deg``;
    ``voltage_saturation``     share of time at the voltage limit within ``max_time_at_voltage_limit_pct``;
    ``current_limit``          peak |I| within ``current_limit_a`` (when set);
    ``stance``                 every foot of the elastic robot in at least ``min_stances_per_foot``
                               contact phases;
    ``peak_grf``               peak vertical GRF of the elastic robot within ``max_peak_grf_bw``.

Everything is computed from the result types; nothing is simulated again.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from biped_ocp.results import (
    CheckResult,
    JointLimitUse,
    PipelineMetrics,
    PipelineResult,
    Verdicts,
    Verification,
)
from biped_ocp.spec.checks_schema import Checks

_P = "checks.plausibility."
_D = "checks.design."


def _finite_check(result: PipelineResult) -> CheckResult:
    bad = []
    for step, traj in (("stiff", result.stiff), ("computed", result.computed), ("elastic", result.elastic)):
        for name, arr in traj.signals.items():
            a = np.asarray(arr, dtype=float)
            if a.size and not np.all(np.isfinite(a)):
                bad.append(f"{step} {name}")
    return CheckResult("finite_signals", not bad, float(len(bad)), 0.0, "non-finite signals", ", ".join(bad[:5]),
                       "no NaN or inf in the recorded signals" if not bad else
                       f"non-finite values in {', '.join(bad[:5])}{' ...' if len(bad) > 5 else ''}", "")


#: Deepest any body point may be below the ground whatever ``ground_penetration_factor`` allows [m]:
#: the static penetration grows without bound as the ground softens (1000x softer than the
#: hopping problem's let the robot sink 1.27 km within 5 static penetrations), while no legged
#: robot stands on ground it sinks into by more than a few centimetres. The shipped problems'
#: deepest points are 3.4 mm (hopping) and 14.1 mm (running, at heel strikes).
ABSOLUTE_PENETRATION_M = 0.02
#: ... or this fraction of the leg length, for robots whose legs are shorter than 20 cm.
PENETRATION_LEG_FRACTION = 0.10
#: Highest rise of the base above its straight-leg standing height, in leg lengths: the best
#: jumping robots clear about 8 leg lengths (a 0.1 m leg jumping 1 m); the shipped hopping problem
#: rises 0.04 leg lengths.
MAX_RISE_LEG_LENGTHS = 10.0
#: Fastest a motor may turn, as a multiple of its no-load speed at the supply U / k_e: a motor
#: driven back by its spring or by an impact can exceed its no-load speed briefly, by much less
#: than this (the shipped problems: at most 1.0); n_p = 1e9 gave 1.5e8 times it.
MAX_SPEED_OVER_NO_LOAD = 3.0
#: Tolerance of the energy balance of a motor, as a fraction of the electrical energy it turned
#: over (integral of |U I|), plus :data:`MOTOR_ENERGY_TOLERANCE_J`: covers the trapezoidal
#: quadrature of the sampled signals and the magnetic energy of an inductance.
MOTOR_ENERGY_TOLERANCE = 0.05
MOTOR_ENERGY_TOLERANCE_J = 0.1


def penetration_floor_m(leg_length_m: float | None) -> float:
    """Absolute bound on the depth of a body point below the ground [m].

    :data:`ABSOLUTE_PENETRATION_M`, or :data:`PENETRATION_LEG_FRACTION` of the leg length when that
    is smaller (a leg shorter than 20 cm).
    """
    if leg_length_m is None or not math.isfinite(leg_length_m) or leg_length_m <= 0:
        return ABSOLUTE_PENETRATION_M
    return min(ABSOLUTE_PENETRATION_M, PENETRATION_LEG_FRACTION * leg_length_m)


def _extreme_point(result: PipelineResult, names: tuple[str, ...] | None,
                   highest: bool) -> tuple[float, str]:
    """Lowest (or highest) skeleton z of the stiff and elastic robots [m] and where it is."""
    best, where = (-math.inf if highest else math.inf), ""
    for step, traj in (("stiff", result.stiff), ("elastic", result.elastic)):
        if "skeleton_z" not in traj.signals or not traj.time.size:
            continue
        z = np.asarray(traj["skeleton_z"], dtype=float)
        cols = list(traj.columns.get("skeleton_z", ()))
        if names is not None:
            keep = [i for i, n in enumerate(cols) if n in names]
            if not keep:
                continue
            z, cols = z[:, keep], [cols[i] for i in keep]
        if not np.any(np.isfinite(z)):
            continue
        flat = int(np.nanargmax(z)) if highest else int(np.nanargmin(z))
        k = np.unravel_index(flat, z.shape)
        if (z[k] > best) if highest else (z[k] < best):
            best = float(z[k])
            label = cols[k[1]] if k[1] < len(cols) else f"point {k[1]}"
            where = f"{label} of the {step} robot at t = {traj.time[k[0]]:.3f} s"
    return best, where


def _penetration_check(result: PipelineResult, checks: Checks) -> CheckResult:
    ref = result.metadata.reference_penetration_m
    setting = _P + "ground_penetration_factor"
    deepest, where = _extreme_point(result, None, highest=False)
    if not math.isfinite(deepest) or ref is None or not math.isfinite(ref) or ref <= 0:
        return CheckResult("ground_penetration", None, None, None, "m", "", "no stick-figure points or no contact "
                           "scale in the result; not checked", setting)
    depth = max(0.0, -deepest)
    factor = checks.plausibility.ground_penetration_factor
    relative = factor * ref
    floor = penetration_floor_m(result.metadata.leg_length_m)
    bound = min(relative, floor)
    ok = depth <= bound
    why = (f"{factor:g} x the static penetration of the body weight on one contact point ({1e3 * ref:.2f} mm)"
           if relative <= floor else
           f"the absolute floor (2 cm, or 10 % of the leg length if less), which {factor:g} x the static "
           f"penetration of the body weight on one contact point ({1e3 * relative:.3g} mm) may not exceed")
    detail = f"deepest point {_mm(depth)} below the ground ({where}); allowed {_mm(bound)} = {why}"
    return CheckResult("ground_penetration", ok, depth, bound, "m", where, detail, setting)


def _mm(metres: float) -> str:
    """A length for the reader: mm below 1 m, else m or km."""
    if metres >= 1e3:
        return f"{metres / 1e3:.3g} km"
    if metres >= 1.0:
        return f"{metres:.3g} m"
    return f"{1e3 * metres:.1f} mm"


def _base_height_check(result: PipelineResult) -> CheckResult:
    leg = result.metadata.leg_length_m
    top, where = _extreme_point(result, ("base",), highest=True)
    if leg is None or not (math.isfinite(leg) and leg > 0) or not math.isfinite(top):
        return CheckResult("base_height", None, None, None, "m", "", "no base height or leg length in the result; "
                           "not checked", "")
    bound = (1.0 + MAX_RISE_LEG_LENGTHS) * leg
    detail = (f"highest base position {top:.3g} m above the ground ({where}); allowed {bound:.3g} m = the "
              f"straight-leg height {leg:.3g} m plus {MAX_RISE_LEG_LENGTHS:g} leg lengths")
    return CheckResult("base_height", top <= bound, top, bound, "m", where, detail, "")


class _Unit(NamedTuple):
    """One actuated joint's motor constants (k_t [N m/A], k_e [V s/rad], R [ohm]) and its U [V], I [A],
    omega [rad/s] in the elastic robot."""

    joint: str
    kt: float
    ke: float
    r: float
    u: np.ndarray
    i: np.ndarray
    w: np.ndarray


def _unit_figures(result: PipelineResult) -> list[_Unit]:
    """Every actuated joint whose motor constants the result names."""
    el, md = result.elastic, result.metadata
    needed = ("voltage", "current", "motor_speed")
    if not el.time.size or any(n not in el.signals for n in needed):
        return []
    out = []
    for joint, info in md.actuators.items():
        kt, ke, r = info.torque_constant_nm_per_a, info.back_emf_constant_v_s_per_rad, info.resistance_ohm
        if not all(math.isfinite(x) and x > 0 for x in (kt, ke, r)):
            continue
        if any(joint not in el.columns.get(n, ()) for n in needed):
            continue
        u, i, w = (np.asarray(el.column(n, joint), dtype=float) for n in needed)
        out.append(_Unit(joint, kt, ke, r, u, i, w))
    return out


def _peak(a: np.ndarray) -> float:
    finite = a[np.isfinite(a)]
    return float(np.max(np.abs(finite))) if finite.size else 0.0


def _peak_time(t: np.ndarray, a: np.ndarray) -> float:
    """Time of the largest finite |a| [s]."""
    mag = np.where(np.isfinite(a), np.abs(a), -1.0)
    return float(t[int(np.argmax(mag))]) if t.size == a.size and a.size else math.nan


def _when(t: float) -> str:
    """`` at t = 0.123 s`` ("" when unknown)."""
    return f" at t = {t:.3f} s" if math.isfinite(t) else ""


def _trapezoid(t: np.ndarray, y: np.ndarray) -> float:
    if t.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _unit_checks(result: PipelineResult) -> list[CheckResult]:
    supply = result.metadata.supply_voltage_v
    units = _unit_figures(result)
    if not units or not (math.isfinite(supply) and supply > 0):
        return [CheckResult(n, None, None, None, "", "", "no motor signals or constants in the result; not checked", "")
                for n in ("motor_speed", "motor_current", "motor_energy")]
    t = np.asarray(result.elastic.time, dtype=float)
    speed = max(((m.joint, _peak(m.w) / (supply / m.ke), _peak_time(t, m.w)) for m in units), key=lambda x: x[1])
    current = max(((m.joint, _peak(m.i) / (supply / m.r), _peak_time(t, m.i)) for m in units), key=lambda x: x[1])
    i_bound = 1.0 + MAX_SPEED_OVER_NO_LOAD
    speed_text = (f"fastest motor {speed[0]} at {speed[1]:.3g} x its no-load speed at the {supply:g} V supply "
                  f"(U / k_e){_when(speed[2])}; allowed {MAX_SPEED_OVER_NO_LOAD:g} x, the most a spring or an "
                  "impact can drive a motor back")
    current_text = (f"largest motor current {current[0]} at {current[1]:.3g} x its stall current at the {supply:g} V "
                    f"supply (U / R){_when(current[2])}; allowed {i_bound:g} x, the most the supply and a back-driven "
                    "motor's EMF can drive")
    out = [CheckResult("motor_speed", speed[1] <= MAX_SPEED_OVER_NO_LOAD, speed[1], MAX_SPEED_OVER_NO_LOAD,
                       "x no-load speed", speed[0], speed_text, ""),
           CheckResult("motor_current", current[1] <= i_bound, current[1], i_bound, "x stall current", current[0],
                       current_text, "")]
    worst, excess, bound = "", -math.inf, 0.0
    for m in units:
        electrical = _trapezoid(t, m.u * m.i)
        mechanical = _trapezoid(t, m.kt * m.i * m.w)
        tol = MOTOR_ENERGY_TOLERANCE * _trapezoid(t, np.abs(m.u * m.i)) + MOTOR_ENERGY_TOLERANCE_J
        if math.isfinite(mechanical - electrical) and mechanical - electrical - tol > excess - bound:
            worst, excess, bound = m.joint, mechanical - electrical, tol
    if not worst:
        out.append(CheckResult("motor_energy", None, None, None, "J", "", "non-finite motor energies; not checked", ""))
    else:
        out.append(CheckResult("motor_energy", excess <= bound, excess, bound, "J", worst,
                               f"largest surplus of a motor's mechanical output (k_t I omega integrated) over its "
                               f"electrical input (U I integrated) {excess:.3g} J ({worst}; negative: its losses); "
                               f"allowed {bound:.3g} J (numerical tolerance)", ""))
    return out


def _joint_limit_check(result: PipelineResult, checks: Checks) -> CheckResult:
    setting = _P + "joint_limit_margin_deg"
    limits = result.metadata.joint_limits_rad
    if not limits:
        return CheckResult("joint_limits", None, None, None, "deg", "", "no joint limits in the result; not checked",
                           setting)
    worst, where = 0.0, ""
    for step, traj in (("stiff", result.stiff), ("elastic", result.elastic)):
        if "q" not in traj.signals or not traj.time.size:
            continue
        cols = traj.columns.get("q", ())
        for name, (lo, hi) in limits.items():
            if name not in cols or not (math.isfinite(lo) and math.isfinite(hi)):
                continue
            q = traj.column("q", name)
            excess = np.maximum(q - hi, lo - q)
            k = int(np.nanargmax(excess))
            e = math.degrees(float(excess[k]))
            if e > worst:
                side = "above its upper" if q[k] > hi else "below its lower"
                worst = e
                where = (f"{name} of the {step} robot at t = {traj.time[k]:.3f} s: {math.degrees(q[k]):.1f} deg, "
                         f"{side} limit {math.degrees(hi if q[k] > hi else lo):.0f} deg")
    margin = checks.plausibility.joint_limit_margin_deg
    detail = (f"largest excursion beyond a hard limit {worst:.1f} deg ({where}); allowed {margin:g} deg" if where
              else "every joint within its hard limits")
    return CheckResult("joint_limits", worst <= margin, worst, margin, "deg", where, detail, setting)


def _tolerance_checks(verification: Verification | None, checks: Checks) -> list[CheckResult]:
    conv = verification.convergence if verification is not None else None
    pc = checks.plausibility
    if conv is None:
        return [CheckResult("tolerance_rerun", None, None, None, "", "", "no tolerance re-run was made (only "
                            "`biped-ocp run` makes it)", "")]
    tight = f"rtol {conv.rtol[1]:.3g} / atol {conv.atol[1]:.3g}"
    out = [CheckResult("tolerance_rerun", conv.status_tight == "ok", None, None, "", tight,
                       f"the re-run at {tight} " + ("finished" if conv.status_tight == "ok"
                                                    else f"did not finish (status {conv.status_tight})"), "")]
    worst_joint = max(conv.peak_voltage_change_v, key=lambda j: abs(conv.peak_voltage_change_v[j]), default="")
    grf = max(conv.peak_grf_elastic_change_bw, conv.peak_grf_stiff_change_bw)
    for name, value, bound, unit, what, setting in (
            ("tolerance_voltage", conv.max_peak_voltage_change_v, pc.tolerance_voltage_change_v, "V",
             f"peak |U| changed by up to {conv.max_peak_voltage_change_v:.3g} V ({worst_joint})",
             "tolerance_voltage_change_v"),
            ("tolerance_grf", grf, pc.tolerance_grf_change_bw, "BW",
             f"peak GRF changed by up to {grf:.3g} BW", "tolerance_grf_change_bw"),
            ("tolerance_saturation", conv.saturation_share_change_pct, pc.tolerance_saturation_change_pct, "%",
             f"time at the voltage limit changed by up to {conv.saturation_share_change_pct:.3g} percentage points",
             "tolerance_saturation_change_pct")):
        ok = math.isfinite(value) and value <= bound
        out.append(CheckResult(name, ok, float(value), float(bound), unit, tight,
                               f"tolerance re-run at {tight}: {what}; allowed {bound:g} {unit}", _P + setting))
    return out


def _joint_use(metrics: PipelineMetrics, checks: Checks) -> tuple[JointLimitUse, ...]:
    supply = metrics.supply_voltage_v
    limit = checks.design.current_limit_a
    out = []
    for name, j in metrics.joints.items():
        v_margin = supply - j.peak_abs_voltage_cmd_v
        i_margin = (limit - j.peak_abs_current_a) if limit is not None else None
        binding = "voltage"
        if i_margin is not None and i_margin / limit < v_margin / supply:
            binding = "current"
        out.append(JointLimitUse(joint=name, at_voltage_limit=j.time_at_voltage_limit_pct > 0,
                                 time_at_voltage_limit_pct=j.time_at_voltage_limit_pct,
                                 peak_voltage_cmd_v=j.peak_abs_voltage_cmd_v, voltage_margin_v=v_margin,
                                 peak_current_a=j.peak_abs_current_a, current_limit_a=limit,
                                 current_margin_a=i_margin, binding=binding,
                                 rms_tracking_error_deg=j.rms_tracking_error_q_deg))
    return tuple(out)


def _worst(values: dict[str, float]) -> tuple[str, float]:
    finite = {k: v for k, v in values.items() if v is not None and math.isfinite(v)}
    if len(finite) < len(values):  # a NaN figure is the worst figure
        bad = next(k for k in values if k not in finite)
        return bad, math.inf
    if not finite:
        return "", 0.0
    k = max(finite, key=finite.get)
    return k, finite[k]


def _design_checks(metrics: PipelineMetrics, checks: Checks) -> list[CheckResult]:
    dc = checks.design
    out = []
    j, v = _worst({n: m.rms_tracking_error_q_deg for n, m in metrics.joints.items()})
    out.append(CheckResult("tracking_error", v <= dc.max_rms_tracking_error_deg, v, dc.max_rms_tracking_error_deg,
                           "deg", j, f"largest RMS tracking error {v:.1f} deg ({j}); allowed "
                           f"{dc.max_rms_tracking_error_deg:g} deg", _D + "max_rms_tracking_error_deg"))
    j, v = _worst({n: m.time_at_voltage_limit_pct for n, m in metrics.joints.items()})
    out.append(CheckResult("voltage_saturation", v <= dc.max_time_at_voltage_limit_pct, v,
                           dc.max_time_at_voltage_limit_pct, "%", j,
                           f"{j or 'no joint'} at the {metrics.supply_voltage_v:g} V limit {v:.1f} % of the time; "
                           f"allowed {dc.max_time_at_voltage_limit_pct:g} %", _D + "max_time_at_voltage_limit_pct"))
    j, v = _worst({n: m.peak_abs_current_a for n, m in metrics.joints.items()})
    if dc.current_limit_a is None:
        out.append(CheckResult("current_limit", None, v, None, "A", j, f"peak |I| {v:.1f} A ({j}); no current limit "
                               "set (checks.design.current_limit_a)", _D + "current_limit_a"))
    else:
        out.append(CheckResult("current_limit", v <= dc.current_limit_a, v, dc.current_limit_a, "A", j,
                               f"peak |I| {v:.1f} A ({j}); allowed {dc.current_limit_a:g} A", _D + "current_limit_a"))
    stances = {f: m.elastic.n_stances for f, m in metrics.feet.items()}
    f_min = min(stances, key=stances.get) if stances else ""
    n_min = stances.get(f_min, 0)
    detail = (f"the {f_min} foot of the elastic robot is on the ground in {n_min} contact phase(s); at least "
              f"{dc.min_stances_per_foot} needed") if f_min else "no feet"
    out.append(CheckResult("stance", n_min >= dc.min_stances_per_foot, float(n_min), float(dc.min_stances_per_foot),
                           "contact phases", f_min, detail, _D + "min_stances_per_foot"))
    peaks = {f"{f} foot": m.elastic.peak_grf_z_bw if m.elastic.peak_grf_z_bw is not None else 0.0
             for f, m in metrics.feet.items()}
    j, v = _worst(peaks)
    out.append(CheckResult("peak_grf", v <= dc.max_peak_grf_bw, v, dc.max_peak_grf_bw, "BW", j,
                           f"peak vertical GRF {v:.1f} BW ({j}); allowed {dc.max_peak_grf_bw:g} BW",
                           _D + "max_peak_grf_bw"))
    return out


def _paragraph(intro: str, failed: list[CheckResult], outro: str) -> str:
    return intro + " " + "; ".join(f"{c.name}: {c.detail}" for c in failed) + ". " + outro


def simulation_checks(result: PipelineResult, checks: Checks | None = None) -> list[CheckResult]:
    """The plausibility checks that need the result only (every one but the tolerance re-run).

    Parameters
    ----------
    result : PipelineResult
    checks : Checks, optional
        The problem's ``checks:`` section (default thresholds when absent).

    Returns
    -------
    list of CheckResult
    """
    checks = checks or Checks()
    integ = CheckResult("integration", result.success, None, None, "", "",
                        "every step integrated to the final time" if result.success else
                        "; ".join(result.metadata.messages) or "an integration stopped early", "")
    return [integ, _finite_check(result), _penetration_check(result, checks), _base_height_check(result),
            _joint_limit_check(result, checks), *_unit_checks(result)]


def _status(result: PipelineResult, plaus: list[CheckResult]) -> tuple[str, str]:
    failed = [c for c in plaus if c.passed is False]
    if not result.success:
        end = float(result.elastic.time[-1]) if result.elastic.time.size else 0.0
        return "failed", _paragraph(f"The simulation FAILED: the elastic robot was integrated to t = {end:.3f} s of "
                                    f"{result.metadata.duration_s:g} s.", failed,
                                    "The figures cover the integrated part only and are not a result; nothing in "
                                    "this run is comparable with the paper or with another design.")
    if failed:
        return "implausible", _paragraph(
            "The simulation finished but is IMPLAUSIBLE (physically impossible or numerically untrustworthy):", failed,
            "Its figures are not a result and are not comparable with the paper or with another design; check the "
            "initial state, the contact and integrator settings, or the thresholds in the problem's checks: section.")
    return "ok", ""


def simulation_status(result: PipelineResult, checks: Checks | None = None) -> tuple[str, str]:
    """Status (``ok`` / ``failed`` / ``implausible``) and reason of a result from :func:`simulation_checks`.

    For runs that get no full verdict (the step-3 runs of ``size`` and ``compare``): the same
    paragraph as :func:`assess` gives, without the tolerance re-run.
    """
    return _status(result, simulation_checks(result, checks))


def assess(result: PipelineResult, verification: Verification | None, metrics: PipelineMetrics,
           checks: Checks | None = None) -> Verdicts:
    """Both verdicts of a pipeline simulation, every check named with its value and threshold.

    Parameters
    ----------
    result : PipelineResult
        A pipeline result (ok or failed).
    verification : Verification, optional
        Its residuals and, from ``biped-ocp run``, the tolerance re-run.
    checks : Checks, optional
        The problem's ``checks:`` section (default thresholds when absent).
    metrics : PipelineMetrics
        The result's key figures (:func:`biped_ocp.metrics.pipeline_metrics`; this module reads
        result types only).

    Returns
    -------
    Verdicts
    """
    checks = checks or Checks()
    plaus = simulation_checks(result, checks) + _tolerance_checks(verification, checks)
    status, reason = _status(result, plaus)
    design_checks = _design_checks(metrics, checks)
    if status != "ok":
        design, design_reason = "not assessed", f"no design verdict: the simulation status is {status}."
    else:
        bad = [c for c in design_checks if c.passed is False]
        design = "infeasible" if bad else "feasible"
        design_reason = _paragraph("The design is INFEASIBLE for this motion:", bad,
                                   "The simulation itself is plausible; this is a valid result about the design.") \
            if bad else ""
    return Verdicts(status=status, status_reason=reason, plausibility=tuple(plaus), design=design,
                    design_reason=design_reason, design_checks=tuple(design_checks),
                    joints=_joint_use(metrics, checks))
