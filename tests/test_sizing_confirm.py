"""Step-3 confirmation by every limit of the unit (biped_ocp.sizing.confirm -> biped_ocp.limits).

The utilizations are plain functions of the step-3 signals (peaks and RMS values over the record
divided by catalog ratings), so they are checked against the same formulas written out here on the
trajectory with numpy (exact up to round-off, 1e-12), and the verdict rule on hand-made rows.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from biped_ocp.catalog import load_catalog
from biped_ocp.limits import design_verdict
from biped_ocp.model.biped import build_biped
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.results import LimitUse
from biped_ocp.sizing.confirm import step3_verdict, trajectory_supply
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
ALPHA = 0.00393  # copper [1/K]


def _row(name: str, where: str, util: float, mandatory: bool = False) -> LimitUse:
    status = "not rated" if math.isnan(util) else ("ok" if util <= 1 else "exceeded")
    return LimitUse(name, where, util, 1.0 if not math.isnan(util) else math.nan, "1", util, status, "test", mandatory)


def test_verdict_rule() -> None:
    rated = [("supply_voltage", 0.99), ("peak_current", 0.5), ("rms_torque", 0.7), ("gearhead_peak_torque", 0.95),
             ("gearhead_rms_torque", 0.3)]
    rows = [_row(n, g, u, True) for g in ("hip", "knee") for n, u in rated]
    v = design_verdict(rows)
    assert v.status == "feasible" and v.binding == "hip: supply_voltage" and v.margin == pytest.approx(0.01, abs=1e-15)
    v = design_verdict([*rows, _row("supply_voltage", "ankle", 1.04, True)])  # any limit above 1 fails
    assert v.status == "infeasible" and v.binding == "ankle: supply_voltage"
    assert v.margin == pytest.approx(-0.04, abs=1e-15)
    v = design_verdict([r for r in rows if not (r.where == "knee" and r.name == "gearhead_rms_torque")]
                       + [_row("gearhead_rms_torque", "knee", math.nan, True)])
    assert v.status == "not rated" and "knee: gearhead_rms_torque" in v.not_rated and v.margin > 0


@pytest.fixture(scope="module")
def catalog_run():
    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping_catalog.yaml", ["pipeline.duration_s=0.64"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    return loaded, biped, run_pipeline(loaded, biped)


def _trapezoid_rms(x: np.ndarray, t: np.ndarray) -> float:
    return math.sqrt(float(np.sum(0.5 * (x[1:] ** 2 + x[:-1] ** 2) * np.diff(t))) / (t[-1] - t[0]))


def test_step3_utilization_is_the_formulas_on_the_trajectory(catalog_run) -> None:
    loaded, biped, result = catalog_run
    catalog = load_catalog()
    motor, gear = catalog.motor("310007"), catalog.gearhead("166940")
    v = step3_verdict(loaded, result, biped, catalog)
    util = v.utilization()
    e = result.elastic
    t = np.asarray(e.time)
    cycle = loaded.problem.reference.cycle_s
    assert set(biped.groups) <= set(util)
    for group in dict.fromkeys(biped.groups):
        n_p = loaded.problem.actuators.joints[group].lever_ratio
        expected: dict[str, float] = {}
        for j in (j for j, g in enumerate(biped.groups) if g == group):
            i = np.asarray(e["current"][:, j])
            ms = _trapezoid_rms(i, t) ** 2
            rth = motor.thermal_resistance_winding_housing + motor.thermal_resistance_housing_ambient
            x = ALPHA * rth * motor.resistance * ms
            rise = rth * motor.resistance * ms / (1 - x)  # ambient 25 C
            ripple = (motor.thermal_resistance_winding_housing * motor.resistance * (1 + ALPHA * rise) * ms * cycle
                      / motor.thermal_time_constant_winding)
            hot = motor.resistance * ALPHA * (rise + ripple)  # R(T_w) - R_25
            leg = {"supply_voltage": np.abs(e["voltage_cmd"][:, j] + hot * i).max() / biped.supply_voltage,
                   "peak_current": np.abs(i).max() / motor.stall_current,
                   "rms_torque": motor.torque_constant * math.sqrt(ms) / motor.nominal_torque,
                   "winding_temperature": (rise + ripple) / (motor.max_winding_temperature - 25.0),
                   "motor_speed": np.abs(e["motor_speed"][:, j]).max() / motor.max_speed,
                   "gearhead_input_speed": _trapezoid_rms(np.asarray(e["motor_speed"][:, j]), t) / gear.max_input_speed,
                   "gearhead_peak_torque": np.abs(e["tau_el"][:, j]).max() / n_p / gear.max_intermittent_torque,
                   "gearhead_rms_torque": _trapezoid_rms(np.asarray(e["tau_el"][:, j]), t) / n_p
                   / gear.max_continuous_torque}
            for k, value in leg.items():
                expected[k] = max(expected.get(k, -math.inf), float(value))
        for check, value in expected.items():
            got = util[group][check]
            assert got == pytest.approx(value, rel=1e-12), f"{group} {check}: {got} vs {value}"
        assert math.isnan(util[group]["driver_continuous_current"])  # no driver in this problem: not rated
    assert v.margin == pytest.approx(1 - max(x for g in util.values() for x in g.values() if not math.isnan(x)),
                                     abs=1e-15)


def test_trajectory_supply_sums_all_motors(catalog_run) -> None:
    _, biped, result = catalog_run
    s = trajectory_supply(result, biped)
    e = result.elastic
    net = (np.asarray(e["voltage"]) * np.asarray(e["current"])).sum(axis=1) / biped.supply_voltage
    assert s.peak_supply_current == pytest.approx(net.max(), rel=1e-12)
    assert s.peak_regenerated_current == pytest.approx(max(-net.min(), 0.0), rel=1e-12)
    assert len(s.joints) == biped.na and s.positive_energy >= s.net_energy
