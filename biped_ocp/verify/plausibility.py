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
                               ``ground_penetration_factor`` reference penetrations;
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


def _penetration_check(result: PipelineResult, checks: Checks) -> CheckResult:
    ref = result.metadata.reference_penetration_m
    setting = _P + "ground_penetration_factor"
    deepest, where = math.inf, ""
    for step, traj in (("stiff", result.stiff), ("elastic", result.elastic)):
        if "skeleton_z" not in traj.signals or not traj.time.size:
            continue
        z = np.asarray(traj["skeleton_z"], dtype=float)
        k = np.unravel_index(int(np.nanargmin(z)), z.shape)
        if z[k] < deepest:
            deepest = float(z[k])
            where = f"{traj.columns['skeleton_z'][k[1]]} of the {step} robot at t = {traj.time[k[0]]:.3f} s"
    if not math.isfinite(deepest) or ref is None or not math.isfinite(ref) or ref <= 0:
        return CheckResult("ground_penetration", None, None, None, "m", "", "no stick-figure points or no contact "
                           "scale in the result; not checked", setting)
    depth = max(0.0, -deepest)
    bound = checks.plausibility.ground_penetration_factor * ref
    ok = depth <= bound
    detail = (f"deepest point {1e3 * depth:.1f} mm below the ground ({where}); allowed "
              f"{1e3 * bound:.1f} mm = {checks.plausibility.ground_penetration_factor:g} x the static penetration "
              f"of the body weight on one contact point ({1e3 * ref:.2f} mm)")
    return CheckResult("ground_penetration", ok, depth, bound, "m", where, detail, setting)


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
    integ = CheckResult("integration", result.success, None, None, "", "",
                        "every step integrated to the final time" if result.success else
                        "; ".join(result.metadata.messages) or "an integration stopped early", "")
    plaus = [integ, _finite_check(result), _penetration_check(result, checks), _joint_limit_check(result, checks)]
    plaus += _tolerance_checks(verification, checks)
    failed = [c for c in plaus if c.passed is False]
    if not result.success:
        end = float(result.elastic.time[-1]) if result.elastic.time.size else 0.0
        status = "failed"
        reason = _paragraph(f"The simulation FAILED: the elastic robot was integrated to t = {end:.3f} s of "
                            f"{result.metadata.duration_s:g} s.", failed,
                            "The figures cover the integrated part only and are not a result; nothing in this run "
                            "is comparable with the paper or with another design.")
    elif failed:
        status = "implausible"
        reason = _paragraph("The simulation finished but is IMPLAUSIBLE (physically impossible or numerically "
                            "untrustworthy):", failed,
                            "Its figures are not a result and are not comparable with the paper or with another "
                            "design; check the initial state, the contact and integrator settings, or the "
                            "thresholds in the problem's checks: section.")
    else:
        status, reason = "ok", ""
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
