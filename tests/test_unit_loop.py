"""The OCP in the loop of sizing (``size --ocp``): candidates one per motor frame x gearhead family, each
unit's motion re-optimized with its own ratings, judged by the one verdict, beside the fixed motion's.

References: the catalog's records (ratings of each row), the limits' own definitions on the optimum's
re-simulation (biped_ocp.limits), the candidate rule written out on a hand-made list."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from biped_ocp import api, progress
from biped_ocp.ocp.unit_loop import FOUND, NOT_FOUND, candidate_units, motor_frame
from biped_ocp.sizing.result import UnitSummary

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "biobiped1_hopping_sizing.yaml"
# A coarse loop: 12 intervals on a 30x softer contact (3 mm smoothing, friction velocity 0.3 m/s), no
# continuation; the re-simulation's velocity and current tolerances lifted to 100 % (this mesh does not
# resolve them: the test checks the loop, not the mesh), its angle and base tolerances the problem's
SMALL = ["pipeline.duration_s=0.7", "report.animation=false", "ocp.mesh.intervals=12", "ocp.settle_cycles=1",
         "ocp.continuation=[]", "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
         "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
         "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0, 4.0]", "sizing.confirm=1",
         "sizing.shortlist=1", "sizing.ocp.units=2", "sizing.ocp.screen_margin=1.0"]


def _unit(motor: str, gearhead: str, margin: float) -> UnitSummary:
    return UnitSummary(motor=motor, gearhead=gearhead, feasible=margin >= 0, mass=1.0, energy=1.0, margin=margin,
                       binding="hip: supply_voltage", n_p={"hip": 3.0, "knee": 3.0, "ankle": 3.0}, rows={})


def test_candidates_are_the_best_of_each_frame_and_family_within_the_margin():
    catalog = api.catalog_load()
    units = [_unit("RE30_60W_24V_310007", "GP32C_166940", 0.2),   # kept: RE30 x GP 32 C
             _unit("RE30_60W_24V_310007", "GP32C_166939", 0.1),   # same frame and family: dropped
             _unit("RE40_150W_24V_148867", "GP42C_203115", -0.3),  # beyond the margin: dropped
             _unit("RE40_150W_24V_148867", "GP42C_203116", -0.05),  # kept: RE40 x GP 42 C
             _unit("RE25_20W_24V_118752", "GP32C_166940", 0.0)]     # kept, but beyond the count
    chosen = candidate_units(units, catalog, count=2, margin=0.1)
    assert [(rank, u.gearhead) for rank, u in chosen] == [(1, "GP32C_166940"), (4, "GP42C_203116")]
    assert motor_frame("RE30_60W_24V_310007") == "RE30"


@pytest.fixture(scope="module")
def sized(tmp_path_factory):
    progress.disable()
    loaded = api.load(PROBLEM, [*SMALL, "sizing.ocp.enabled=true"])
    out = tmp_path_factory.mktemp("size_ocp") / "sizing"
    return api.size(loaded, out_dir=out), out


def test_each_unit_is_optimized_with_its_own_ratings_and_judged(sized):
    """Every row: the optimum found (or "no feasible motion found" with the reason), its verdict's gearhead
    peak torque rated by the row's own catalog gearhead, the fixed motion's step-3 verdict beside it."""
    outcome, _ = sized
    loop = outcome.optimized
    catalog = outcome.sizing.catalog
    assert loop is not None and 1 <= len(loop.units) <= 2
    assert len({(u.frame, u.family) for u in loop.units}) == len(loop.units)
    for u in loop.units:
        assert u.outcome in (FOUND, NOT_FOUND)
        assert u.fixed_verdict is not None and u.fixed_verdict.status in ("feasible", "infeasible", "not rated")
        if u.outcome == NOT_FOUND:
            assert u.why and u.verdict is None
            continue
        row = u.verdict.row("knee", "gearhead_peak_torque")
        assert row.rating == pytest.approx(catalog.gearhead(u.gearhead).max_intermittent_torque, rel=1e-12)
        assert u.verdict.margin == pytest.approx(1 - max(r.utilization for r in u.verdict.limits
                                                         if math.isfinite(r.utilization)), abs=1e-12)
    assert loop.units[0].start.startswith("cold") and loop.units[0].outcome == FOUND
    assert all(u.start == "warm" for u in loop.units[1:])
    assert any(u.verdict is not None for u in loop.units)


def test_the_units_are_ranked_by_the_optimized_motion(sized):
    """Feasible with the optimized motion first, then lightest (sizing.objective mass), ties in screen order."""
    loop = sized[0].optimized
    ranked = loop.ranked("mass")
    assert sorted(ranked, key=lambda u: (not u.optimized_feasible, u.mass_per_leg_kg, u.screen_rank)) == ranked
    by_margin = [u for u in loop.ranked("margin") if u.optimized_feasible]
    assert [u.verdict.margin for u in by_margin] == sorted((u.verdict.margin for u in by_margin), reverse=True)


def test_the_report_and_summary_carry_the_loop(sized):
    outcome, folder = sized
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    rows = summary["ocp_in_the_loop"]["units"]
    assert [r["motor"] for r in rows] == [u.motor for u in outcome.optimized.units]
    assert summary["ocp_in_the_loop"]["fixed_task"]["flight_s"] > 0.03
    page = (folder / "index.html").read_text(encoding="utf-8")
    assert "The motion re-optimized for each unit" in page and "Feasible only with the optimized motion" in page
    assert "Ranked by the optimized motion (mass" in page
    assert summary["ocp_in_the_loop"]["ranked"] == [u.label for u in outcome.optimized.ranked("mass")]


def test_without_an_ocp_section_the_loop_is_refused_at_load():
    with pytest.raises(Exception, match="no 'ocp' section"):
        api.load(ROOT / "problems" / "biobiped1_hopping.yaml", ["sizing.ocp.enabled=true"])
