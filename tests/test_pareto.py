"""``biped-ocp pareto``: catalog units spread over the actuator mass, the task re-optimized for each with the
unit's mass in the dynamics, the front of mass against energy among the feasible ones.

References: the dominance rule written out on a hand-made set (ties included); the robot file's link
masses (9.2 kg, of which 6 x 0.45 kg are the paper's units) and the catalog's unit masses for the model's
mass; each outcome's own energy for the energy axis."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from biped_ocp import api, progress
from biped_ocp.cli.main import main
from biped_ocp.ocp.pareto import anchor_index, front_flags, select_points, solve_order, warm_sources
from biped_ocp.sizing.result import UnitSummary

from conftest import PARETO_TOY

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "pareto_hopping.yaml"
#: The robot file's link masses [kg] and the unit mass they include (6 joints x 0.45 kg).
ROBOT_KG, INCLUDED_KG = 9.2, 6 * 0.45


def test_the_front_is_the_non_dominated_set_ties_included():
    pairs = [(1.0, 5.0),   # lightest: front
             (2.0, 3.0),   # front
             (2.0, 3.0),   # the same pair again: equal pairs do not dominate each other, both on the front
             (3.0, 3.0),   # as cheap as (2, 3), heavier: dominated
             (1.5, 6.0),   # heavier and dearer than (1, 5): dominated
             (1.0, 5.5),   # as light as (1, 5), dearer: dominated
             (4.0, 1.0),   # cheapest: front
             (math.nan, 0.5)]  # no figure: never on the front
    assert front_flags(pairs) == [True, True, True, False, False, False, True, False]
    assert front_flags([]) == []


def _unit(motor: str, gearhead: str, margin: float) -> UnitSummary:
    return UnitSummary(motor=motor, gearhead=gearhead, feasible=margin >= 0, mass=1.0, energy=1.0, margin=margin,
                       binding="hip: supply_voltage", n_p={"hip": 3.0, "knee": 3.0, "ankle": 3.0}, rows={})


def test_points_are_spread_over_the_mass_one_per_frame_and_family():
    """Of four kinds (a second RE40 x GP 42 C dropped, one beyond the margin), three points at places 0, 1.5
    -> 2 (halves up) and 3 of the mass order: the lightest, the heaviest and one between."""
    catalog = api.catalog_load()
    units = [_unit("RE40_150W_24V_148867", "GP42C_203117", 0.3),
             _unit("EC4pole30_100W_24V_309756", "GP32HP_326664", 0.2),
             _unit("RE40_150W_24V_148867", "GP42C_203115", 0.1),    # RE40 x GP 42 C again: dropped
             _unit("RE65_250W_48V_353297", "GP81A_701932", 0.0),
             _unit("RE50_200W_24V_578296", "GP62A_701923", -0.05),
             _unit("RE40_150W_24V_148867", "GP52C_223087", -0.5)]   # beyond the margin: dropped
    chosen, kinds = select_points(units, catalog, count=3, margin=0.1, joints=6)
    masses = [6 * (catalog.motor(u.motor).mass + catalog.gearhead(u.gearhead).mass) for _, u in chosen]
    assert kinds == 4 and masses == sorted(masses)
    assert [u.motor for _, u in chosen] == ["EC4pole30_100W_24V_309756", "RE50_200W_24V_578296", "RE65_250W_48V_353297"]


def test_warm_sources_are_fixed_before_any_solve():
    """Cold at the anchor, each other point from its neighbour towards it (the farther ones as fallbacks);
    every point is solved after the points it may start from."""
    assert anchor_index([1.0, 2.0, 3.0, 4.0], 2.6) == 2
    assert anchor_index([1.0, 2.0, 3.0], None) == 1
    sources = warm_sources(5, 2)
    assert sources == [[1, 2], [2], [], [2], [3, 2]]
    order = solve_order(5, 2)
    assert order[0] == 2 and sorted(order) == list(range(5))
    assert all(order.index(j) < order.index(i) for i, src in enumerate(sources) for j in src)


@pytest.fixture(scope="module")
def front_run(tmp_path_factory):
    progress.disable()
    out = tmp_path_factory.mktemp("pareto") / "front"
    loaded = api.load(PROBLEM, PARETO_TOY)
    return api.pareto(loaded, out_dir=out), out


def test_each_point_is_its_own_unit_and_mass_in_the_dynamics(front_run):
    done, out = front_run
    points = done.front.points
    assert 2 <= len(points) <= 3
    assert len({p.mass_kg for p in points}) == len(points)
    assert len({p.model_mass_kg for p in points}) == len(points)
    for p in points:
        assert p.model_mass_kg == pytest.approx(ROBOT_KG - INCLUDED_KG + p.mass_kg, abs=1e-9)
        assert p.outcome.metadata.mass_kg == pytest.approx(p.model_mass_kg, abs=1e-12)
        if p.outcome.success:
            assert p.energy_j == p.outcome.metrics.energy_j["positive_work"]
            assert p.objective == p.outcome.solve.objective
    assert [p.mass_kg for p in points] == sorted(p.mass_kg for p in points)
    assert sum(p.source == "cold" for p in points) >= 1


def test_cli_exit_code_summary_and_report(front_run, tmp_path, capsys):
    """The CLI on the same problem: exit 0 with a valid point (1 without), summary.json's fields, the
    energies as each outcome's, the report's page and figure."""
    done, api_out = front_run
    out = tmp_path / "cli"
    with pytest.raises(SystemExit) as ex:
        main(["pareto", str(PROBLEM), *PARETO_TOY, "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert ex.value.code == (0 if summary["valid"] else 1)
    assert {"energy_axis", "mass_axis", "points", "front", "valid", "intervals", "task"} <= summary.keys()
    assert summary["intervals"] == 16 and "both legs" in summary["mass_axis"]
    for p, q in zip(summary["points"], done.front.points):
        assert p["label"] == q.label and p["mass_kg"] == q.mass_kg
        if p["energies_j"]:
            assert p["energy_j"] == p["energies_j"]["positive_work"]
        assert p["place"] in ("front", "dominated", "infeasible", "no feasible motion found")
        assert (p["place"] == "front") == (p["label"] in summary["front"])
        assert p["valid"] or p["reason"]
    html = (out / "index.html").read_text(encoding="utf-8")
    assert 'id="verdict-banner"' in html.split("<h2>")[0] and (out / "front.png").stat().st_size > 1000
    assert "report:" in capsys.readouterr().out


def test_unknown_key_is_refused_with_file_and_line(tmp_path, capsys):
    text = PROBLEM.read_text(encoding="utf-8").replace("robot: robots/", f"robot: {ROOT / 'problems' / 'robots'}/")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("  points: 8\n", "  pointz: 8\n"), encoding="utf-8")
    line = next(k for k, row in enumerate(bad.read_text(encoding="utf-8").splitlines(), 1) if "pointz" in row)
    with pytest.raises(SystemExit) as ex:
        main(["pareto", str(bad), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert ex.value.code == 2
    assert f"bad.yaml:{line}" in err and "points" in err
    assert not (tmp_path / "out").exists()


def test_a_folder_of_other_files_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    """The report is never written into a folder it does not own (another command's report, a user's files)."""
    def fail(*args, **kwargs):
        raise AssertionError("work began before the output folder was checked")

    monkeypatch.setattr(api, "simulate", fail)
    folder = tmp_path / "notes"
    folder.mkdir()
    (folder / "mine.txt").write_text("a user's file", encoding="utf-8")
    with pytest.raises(SystemExit) as ex:
        main(["pareto", str(PROBLEM), "--out", str(folder)])
    assert ex.value.code == 2 and "mine.txt" in capsys.readouterr().err
    assert (folder / "mine.txt").read_text(encoding="utf-8") == "a user's file"
