"""Step 3 under the driver's limits: current limiting in the controller, and the limits lifted.

Tolerances: the controller keeps the commanded voltage within k_v w +/- R I_max with the rounded
(softplus) clip of width s = pipeline.voltage_clip_smoothing_v, which exceeds the exact clip by at
most s ln 2 [V], i.e. the current by at most s ln 2 / R [A] (0.057 A for Table I's 0.611 ohm).
"""

from __future__ import annotations

import math

import numpy as np

from biped_ocp.model.biped import build_biped
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.pipeline.steps import ControllerLimits
from biped_ocp.spec.loader import load_problem

from conftest import PROBLEMS


def test_driver_peak_current_is_enforced_by_the_controller():
    loaded = load_problem(PROBLEMS / "biobiped1_hopping.yaml",
                          ["actuators.driver.model=ESCON 50/5", "pipeline.duration_s=0.64"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    assert biped.driver is not None and biped.driver.peak_current == 15.0
    result = run_pipeline(loaded, biped)
    assert result.success
    e = result.elastic
    r = min(u.motor.resistance for u in biped.units)
    slack = loaded.problem.pipeline.voltage_clip_smoothing_v * math.log(2.0) / r
    peak = np.abs(e["current"]).max()
    assert peak <= 15.0 + slack, f"peak current {peak:.3f} A above the 15 A driver limit (+{slack:.3f} A)"
    hip = list(biped.groups).index("hip")
    assert e["current_limited"][:, hip].mean() > 0.0, "the hip (15.7 A unlimited) must reach the limit"


def test_lifted_limits_let_the_voltage_exceed_the_supply(hopping_loaded, hopping_biped):
    lifted = run_pipeline(hopping_loaded, hopping_biped, limits=ControllerLimits(supply_voltage=math.inf))
    clipped = run_pipeline(hopping_loaded, hopping_biped)
    assert lifted.success and clipped.success
    knee = list(hopping_biped.groups).index("knee")
    assert np.abs(clipped.elastic["voltage"][:, knee]).max() <= hopping_biped.supply_voltage + 1e-9
    assert np.abs(lifted.elastic["voltage"][:, knee]).max() > hopping_biped.supply_voltage + 1.0
    assert not lifted.elastic["saturated"].any()


def test_built_robot_u_sea_cables_only_pull():
    """BioBiped1 as built: the knee and ankle cables pull one way only, the passive flexors do the rest."""
    loaded = load_problem(PROBLEMS / "biobiped1_hopping_built.yaml", ["pipeline.duration_s=0.64"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    assert len(biped.passive) == 4
    result = run_pipeline(loaded, biped)
    assert result.success
    for i, unit in enumerate(biped.units):
        tau = result.elastic["tau_el"][:, i]
        if unit.transmission.kind == "unidirectional":
            s = unit.transmission.pull_direction
            assert np.all(s * tau >= 0.0), f"{biped.actuated[i]}: the cable pushed ({(s * tau).min():.3g} N m)"
            assert np.all(s * result.computed["tau_unreachable"][:, i] <= 0.0)
        else:
            assert tau.min() < 0.0 < tau.max(), "the hip's b-SEA works both ways"
