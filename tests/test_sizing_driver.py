"""A problem with an ESCON 50/5 driver (15 A peak, 5 A continuous, catalogs/maxon_drivers.yaml): the
screen and step 3 both show the driver's current limit where it binds (issue 11, item 3).

On the shipped hopping motion with the Table I unit the hip draws about 15 A in step 3 without a
driver limit (issue 11: 15.7 A); with the driver the screen's hip current utilization is near 1 and
step 3's controller holds the current at the limit (utilization 1 to the limiter's rounding)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biped_ocp.model.biped import build_biped
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.sizing.job import run_sizing, sizing_options
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
FAST = ["sizing.motor_families=[RE]", "sizing.confirm=1", "sizing.lever_ratios=[1, 2, 3, 4, 6, 8]",
        "actuators.driver={model: ESCON 50/5}"]


@pytest.fixture(scope="module")
def sized():
    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", FAST)
    biped = build_biped(loaded.problem, loaded.base_dir)
    result = run_pipeline(loaded, biped)
    return loaded, biped, result, run_sizing(loaded, biped, result)


def test_driver_limits_reach_the_screen(sized) -> None:
    loaded, *_ = sized
    options = sizing_options(loaded)
    assert (options.current_limit, options.continuous_current_limit, options.supply_voltage) == (15.0, 5.0, 24.0)


def test_current_limit_binds_in_screen_and_step3(sized) -> None:
    _, biped, result, outcome = sized
    hip = next(r for r in outcome.problem_unit.joints if r.group == "hip")
    assert hip.screen_utilization["driver_peak_current"] > 0.95, hip.screen_utilization
    assert hip.step3_utilization["driver_peak_current"] == pytest.approx(1.0, abs=0.01), hip.step3_utilization
    e = result.elastic
    hips = [j for j, g in enumerate(biped.groups) if g == "hip"]
    assert np.abs(e["current"][:, hips]).max() <= 15.0 * 1.01  # the controller's window, rounded like the clip
    assert e["current_limited"][:, hips].mean() > 0  # the limiter acted
    for r in outcome.problem_unit.joints:  # the continuous rating is checked on both sides, and kept here
        assert 0 < r.screen_utilization["driver_continuous_current"] < 1, r
        assert 0 < r.step3_utilization["driver_continuous_current"] < 1, r
