"""Step-3 confirmation of every screen limit (biped_ocp.sizing.confirm).

The utilizations are plain functions of the step-3 signals (peaks and RMS values over the record
divided by catalog limits), so they are checked against the same formulas written out on the
trajectory (exact up to round-off, 1e-12), and the verdict rule on hand-made utilizations.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from biped_ocp.catalog import load_catalog
from biped_ocp.model.biped import build_biped
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.sizing.confirm import step3_utilization, step3_verdict, trajectory_supply
from biped_ocp.sizing.job import sizing_options
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]


def test_verdict_rule() -> None:
    util = {"hip": {"supply_voltage": 1.04, "time_at_voltage_limit": 0.001, "peak_current": 0.5},
            "knee": {"supply_voltage": 0.9, "time_at_voltage_limit": 0.0, "gearhead_peak_torque": 0.95,
                     "rms_torque": math.nan}}
    kept, margin, binding = step3_verdict(util)
    assert kept and binding == "hip: supply_voltage" and margin == pytest.approx(-0.04, abs=1e-15)
    util["hip"]["time_at_voltage_limit"] = 0.2  # at the limit 20 % of the time: fails
    assert not step3_verdict(util)[0]
    util["hip"]["time_at_voltage_limit"] = 0.0
    util["knee"]["gearhead_peak_torque"] = 1.2  # any other limit above 1 fails
    kept, margin, binding = step3_verdict(util)
    assert not kept and binding == "knee: gearhead_peak_torque" and margin == pytest.approx(-0.2, abs=1e-15)


@pytest.fixture(scope="module")
def hopping_run():
    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", ["pipeline.duration_s=0.64"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    return loaded, biped, run_pipeline(loaded, biped)


def test_step3_utilization_is_the_formulas_on_the_trajectory(hopping_run) -> None:
    loaded, biped, result = hopping_run
    motor, gear = load_catalog().reference_drive
    n_p = {g: a.lever_ratio for g, a in loaded.problem.actuators.joints.items()}
    options = sizing_options(loaded, paper_model=True)
    util = step3_utilization(result, biped, motor, gear, n_p, options)
    e = result.elastic
    assert set(util) == set(biped.groups)
    for group in util:
        cols = [j for j, g in enumerate(biped.groups) if g == group]
        i = np.abs(e["current"][:, cols]).max()
        tau = np.abs(e["tau_el"][:, cols]).max()
        w = np.abs(e["motor_speed"][:, cols]).max()
        u = np.abs(e["voltage_cmd"][:, cols]).max()
        expected = {"peak_current": i / min(motor.stall_current, options.current_limit or math.inf),
                    "gearhead_peak_torque": tau / n_p[group] / gear.max_intermittent_torque,
                    "motor_speed": w / motor.max_speed, "supply_voltage": u / options.supply_voltage,
                    "time_at_voltage_limit": e["saturated"][:, cols].mean(axis=0).max()}
        for check, value in expected.items():
            got = util[group][check]
            assert got == pytest.approx(value, rel=1e-12), f"{group} {check}: {got} vs {value}"
        assert math.isnan(util[group]["driver_continuous_current"])  # no driver rating in Table I


def test_trajectory_supply_sums_all_motors(hopping_run) -> None:
    _, biped, result = hopping_run
    s = trajectory_supply(result, biped)
    e = result.elastic
    net = (np.asarray(e["voltage"]) * np.asarray(e["current"])).sum(axis=1) / biped.supply_voltage
    assert s.peak_supply_current == pytest.approx(net.max(), rel=1e-12)
    assert s.peak_regenerated_current == pytest.approx(max(-net.min(), 0.0), rel=1e-12)
    assert len(s.joints) == biped.na and s.positive_energy >= s.net_energy
