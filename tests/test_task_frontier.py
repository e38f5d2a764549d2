"""The highest hop a unit can do within its ratings: the OCP maximizing the clearance at mid-flight
(objective ``clearance``, an exact epigraph variable), and the batch report's task frontier.

References: the OCP's own mid-flight contact heights (the metric computed from the solution, not from
the epigraph variable); the rule written out (a lower supply cannot hop higher: local optima allowed 1 %)."""

from __future__ import annotations

import pytest

from biped_ocp import api, progress
from biped_ocp.errors import SpecError
from biped_ocp.ocp.run import solve_ocp

# 12 intervals of Radau IIA degree 3 on a 30x softer contact, no continuation: a coarse toy (the
# re-simulation is not asked to hold; the test is of the objective)
TOY = ["pipeline.duration_s=0.7", "ocp.mesh.intervals=12", "ocp.settle_cycles=1", "ocp.continuation=[]",
       "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3", "actuators.inductance=neglected",
       "ocp.resimulation.closed_loop_cycles=0", "ocp.starts.from_store=false",
       "ocp.transcription={kind: radau, degree: 3}", "ocp.objective={clearance: 1.0, joule_losses: 0.001}",
       "ocp.constraints.clearance.min_m=0.01", "ocp.constraints.flight_time.min_s=0.1"]


@pytest.fixture(scope="module")
def highest():
    progress.disable()
    return solve_ocp(api.load("problems/ocp_hopping.yaml", TOY))


def test_the_clearance_objective_is_the_exact_mid_flight_clearance(highest):
    out = highest
    assert out.success, out.failure_paragraph()
    h = float(out.solve.values["clearance_height"].ravel()[0])
    assert out.metrics.clearance_mid_flight_m == pytest.approx(h, rel=1e-7, abs=1e-9)
    assert h > 0.05  # far above the 1 cm the problem asks: maximized
    assert out.solve.objective == pytest.approx(-h + 0.001 * out.metrics.energy_j["joule_losses"], rel=1e-6)


@pytest.mark.slow
def test_a_lower_supply_cannot_hop_higher(highest):
    low = solve_ocp(api.load("problems/ocp_hopping.yaml", [*TOY, "actuators.supply_voltage_v=12.0"]))
    assert low.success
    assert low.metrics.clearance_mid_flight_m <= highest.metrics.clearance_mid_flight_m * 1.01


def test_the_clearance_objective_needs_a_flight_phase():
    with pytest.raises(SpecError, match="no flight phase"):
        api.load("tests/data/ocp_band_hopping.yaml", ["ocp.objective={clearance: 1.0}"])
