"""Each named check of :func:`biped_ocp.verify.plausibility.assess`, tripped one at a time.

The shipped hopping result (1.5 s) passes every check with the default thresholds; each test
changes one thing in a copy of the result (or one threshold) and expects exactly that check to fail,
with the verdict that follows from it. The checks read result types only: no simulation here
beyond the one that makes the fixture.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from biped_ocp.metrics import pipeline_metrics
from biped_ocp.results import ConvergenceCheck, Trajectory, Verification
from biped_ocp.spec.checks_schema import Checks, DesignChecks, PlausibilityChecks
from biped_ocp.verify.plausibility import assess


@pytest.fixture(scope="module")
def hop(hopping_loaded):
    from biped_ocp import api

    return api.simulate(hopping_loaded)


def _conv(**changes) -> ConvergenceCheck:
    base = dict(rtol=(1e-5, 1e-7), atol=(1e-7, 1e-9), status_tight="ok", peak_voltage_change_v={"knee_r": 0.001},
                max_peak_voltage_change_v=0.001, peak_grf_elastic_change_bw=0.0001, peak_grf_stiff_change_bw=0.0001,
                rms_voltage_change_v=0.001, saturation_share_change_pct=0.01)
    base.update(changes)
    return ConvergenceCheck(**base)


def _verdicts(result, conv=None, checks=None):
    verification = Verification(convergence=conv if conv is not None else _conv())
    return assess(result, verification, pipeline_metrics(result, verification), checks)


def _failed(v) -> set[str]:
    return {c.name for c in v.plausibility + v.design_checks if c.passed is False}


def _with_signal(traj: Trajectory, name: str, array: np.ndarray) -> Trajectory:
    return Trajectory(traj.time, {**traj.signals, name: array}, dict(traj.columns))


def test_shipped_hopping_passes(hop):
    v = _verdicts(hop)
    assert v.status == "ok" and v.design == "feasible", _failed(v)
    assert not _failed(v)
    knee = next(j for j in v.joints if j.joint == "knee_r")
    assert knee.at_voltage_limit and 10 < knee.time_at_voltage_limit_pct < 20 and knee.binding == "voltage"
    hip = next(j for j in v.joints if j.joint == "hip_r")
    assert not hip.at_voltage_limit and hip.voltage_margin_v > 0


def test_body_point_below_ground(hop):
    z = hop.elastic["skeleton_z"].copy()
    z[700:, :] -= 0.05  # 50 mm: 40 reference penetrations of 1.27 mm
    v = _verdicts(dataclasses.replace(hop, elastic=_with_signal(hop.elastic, "skeleton_z", z)))
    assert v.status == "implausible" and v.design == "not assessed"
    assert _failed(v) & {"ground_penetration"} and "ground_penetration" in v.status_reason
    c = next(c for c in v.plausibility if c.name == "ground_penetration")
    assert c.value > 0.05 and math.isclose(c.threshold, 5 * hop.metadata.reference_penetration_m)


def test_joint_beyond_its_limit(hop):
    q = hop.elastic["q"].copy()
    k = hop.elastic.columns["q"].index("knee_l")
    lo, _ = hop.metadata.joint_limits_rad["knee_l"]
    q[900, k] = lo - math.radians(25.0)
    v = _verdicts(dataclasses.replace(hop, elastic=_with_signal(hop.elastic, "q", q)))
    assert v.status == "implausible" and "joint_limits" in _failed(v)
    c = next(c for c in v.plausibility if c.name == "joint_limits")
    assert abs(c.value - 25.0) < 1e-6 and "knee_l" in c.where
    relaxed = Checks(plausibility=PlausibilityChecks(joint_limit_margin_deg=30.0))
    assert "joint_limits" not in _failed(_verdicts(dataclasses.replace(hop, elastic=_with_signal(hop.elastic, "q", q)),
                                                   checks=relaxed))


@pytest.mark.parametrize("changes, name", [
    ({"peak_grf_elastic_change_bw": 116.0}, "tolerance_grf"),
    ({"max_peak_voltage_change_v": 3.0}, "tolerance_voltage"),
    ({"saturation_share_change_pct": 4.2}, "tolerance_saturation"),
    ({"status_tight": "failed"}, "tolerance_rerun"),
])
def test_tolerance_rerun_disagrees(hop, changes, name):
    v = _verdicts(hop, conv=_conv(**changes))
    assert v.status == "implausible" and _failed(v) == {name}, _failed(v)


def test_no_rerun_is_not_checked(hop):
    v = assess(hop, Verification(), pipeline_metrics(hop))
    rerun = next(c for c in v.plausibility if c.name == "tolerance_rerun")
    assert rerun.passed is None and v.status == "ok"


def test_non_finite_signal(hop):
    u = hop.elastic["voltage"].copy()
    u[10, 0] = np.nan
    v = _verdicts(dataclasses.replace(hop, elastic=_with_signal(hop.elastic, "voltage", u)))
    assert v.status == "implausible" and "finite_signals" in _failed(v)


def test_failed_integration_wins(hop):
    failed = dataclasses.replace(hop, status="failed",
                                 metadata=dataclasses.replace(hop.metadata, messages=("step 3 stopped at t = 0.7 s",)))
    v = _verdicts(failed)
    assert v.status == "failed" and v.design == "not assessed" and "step 3 stopped" in v.status_reason


@pytest.mark.parametrize("design, name", [
    (DesignChecks(max_time_at_voltage_limit_pct=5.0), "voltage_saturation"),
    (DesignChecks(max_rms_tracking_error_deg=2.0), "tracking_error"),
    (DesignChecks(current_limit_a=5.0), "current_limit"),
    (DesignChecks(max_peak_grf_bw=1.0), "peak_grf"),
    (DesignChecks(min_stances_per_foot=50), "stance"),
])
def test_design_thresholds(hop, design, name):
    v = _verdicts(hop, checks=Checks(design=design))
    assert v.status == "ok" and v.design == "infeasible" and _failed(v) == {name}, _failed(v)
    assert name in v.design_reason


def test_current_limit_can_bind(hop):
    """A current limit 0.2 % above the hip's peak current binds before its 0.9 % voltage margin."""
    peak = float(np.abs(hop.elastic.column("current", "hip_r")).max())
    v = _verdicts(hop, checks=Checks(design=DesignChecks(current_limit_a=1.002 * peak)))
    hip = next(j for j in v.joints if j.joint == "hip_r")
    assert hip.voltage_margin_v / 24.0 > 0.002, hip
    assert hip.binding == "current" and math.isclose(hip.current_margin_a, 0.002 * peak, rel_tol=1e-9), hip


# ------------------------------------------------------------------ absolute floors and physical bounds


def test_absolute_penetration_floor_whatever_the_factor(hop):
    """30 mm deep is implausible even when the relative allowance (1000 x 1.27 mm) would take it."""
    z = hop.elastic["skeleton_z"].copy()
    z[700:, :] -= 0.03
    deep = dataclasses.replace(hop, elastic=_with_signal(hop.elastic, "skeleton_z", z))
    lax = Checks(plausibility=PlausibilityChecks(ground_penetration_factor=1000.0))
    v = _verdicts(deep, checks=lax)
    assert v.status == "implausible" and _failed(v) == {"ground_penetration"}, _failed(v)
    c = next(c for c in v.plausibility if c.name == "ground_penetration")
    assert math.isclose(c.threshold, 0.02) and "absolute floor" in c.detail and "2 cm" in v.status_reason


def test_penetration_floor_scales_with_a_short_leg():
    from biped_ocp.verify.plausibility import penetration_floor_m

    assert math.isclose(penetration_floor_m(0.1), 0.01)  # a 10 cm leg: 1 cm
    assert penetration_floor_m(0.727) == 0.02 and penetration_floor_m(None) == 0.02


def test_base_far_above_the_robot(hop):
    z = hop.elastic["skeleton_z"].copy()
    base = hop.elastic.columns["skeleton_z"].index("base")
    z[500, base] += 20.0  # 20 m up: 27 leg lengths
    v = _verdicts(dataclasses.replace(hop, elastic=_with_signal(hop.elastic, "skeleton_z", z)))
    assert v.status == "implausible" and _failed(v) == {"base_height"}, _failed(v)
    assert "leg lengths" in v.status_reason


@pytest.mark.parametrize("signal, factor, name", [("motor_speed", 10.0, "motor_speed"),
                                                   ("current", 50.0, "motor_current")])
def test_motor_beyond_its_physical_bounds(hop, signal, factor, name):
    a = hop.elastic[signal].copy()
    a[:, 0] *= factor
    v = _verdicts(dataclasses.replace(hop, elastic=_with_signal(hop.elastic, signal, a)))
    assert v.status == "implausible" and name in _failed(v), _failed(v)
    assert hop.metadata.actuated[0] in v.status_reason


def test_motor_giving_more_than_it_draws(hop):
    """No voltage, yet mechanical power out at every instant: energy from nowhere."""
    u = hop.elastic["voltage"].copy()
    w = hop.elastic["motor_speed"].copy()
    i = hop.elastic["current"]
    u[:, 1] = 0.0
    w[:, 1] = np.sign(i[:, 1]) * np.abs(w[:, 1])
    el = _with_signal(_with_signal(hop.elastic, "voltage", u), "motor_speed", w)
    v = _verdicts(dataclasses.replace(hop, elastic=el))
    assert v.status == "implausible" and _failed(v) == {"motor_energy"}, _failed(v)


def test_shipped_hopping_is_well_inside_the_physical_bounds(hop):
    v = _verdicts(hop)
    by = {c.name: c for c in v.plausibility}
    assert by["motor_speed"].value < 1.1 and by["motor_current"].value < 0.5, (by["motor_speed"], by["motor_current"])
    assert by["base_height"].value < 0.8 and by["motor_energy"].value < 0
