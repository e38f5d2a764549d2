"""``biped-ocp size`` end to end: the paper's unit, screened analytically, gets the same per-joint
voltage verdict as the step-3 simulation (issue 4, item 3); the best units are confirmed by step 3."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from biped_ocp.cli.main import main
from biped_ocp.model.biped import build_biped
from biped_ocp.pipeline.run import run_pipeline
from biped_ocp.sizing.job import run_sizing
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _progress_off():
    """Commands run through main() turn progress output on, bound to that test's captured stderr, which
    pytest closes afterwards: switch it off around every test of this file."""
    from biped_ocp import progress

    progress.disable()
    yield
    progress.disable()
FAST = ["sizing.motor_families=[RE]", "sizing.confirm=1", "sizing.lever_ratios=[1, 2, 3, 4, 6, 8]"]


@pytest.mark.parametrize("name,allowed", [("biobiped1_hopping", {"agree", "borderline"}),
                                          ("biobiped1_running", {"agree", "borderline"})])
def test_paper_unit_screen_agrees_with_step3(name, allowed):
    loaded = load_problem(ROOT / "problems" / f"{name}.yaml", FAST)
    biped = build_biped(loaded.problem, loaded.base_dir)
    result = run_pipeline(loaded, biped)
    assert result.status == "ok"
    outcome = run_sizing(loaded, biped, result)
    rows = outcome.problem_unit["joints"]
    assert [r["group"] for r in rows] == ["hip", "knee", "ankle"]
    for r in rows:
        assert r["verdict"] in allowed, r
        assert r["screen_binding"], r  # the binding limit is named
    if name == "biobiped1_hopping":  # Sec. V-A: the knee exceeds the supply, the ankle and hip nearly reach it
        # (step 3 of the paper's unit: hip 0.99 of the supply with its clip; 1.08 with the limits lifted, study
        # of sizing.joint_deviation), so the hip is "borderline" here: measured 1.003, within the 5 % band
        util = [r["screen_voltage_utilization"] for r in rows]
        assert util[0] < 1.05 and util[1] > 1 and abs(util[2] - 1) < 0.05, rows  # ankle: within the 5 % "borderline"
    assert outcome.confirmations, "no feasible RE unit was confirmed"
    best = outcome.confirmations[0]
    assert best["status"] == "ok"
    assert best["confirmed"] == (not best["saturating_joints"])


def test_size_cli_writes_report(tmp_path):
    out = tmp_path / "sizing"
    with pytest.raises(SystemExit) as exc:
        main(["size", str(ROOT / "problems" / "biobiped1_hopping.yaml"), *FAST, "pipeline.duration_s=0.64",
              "--out", str(out)])
    assert exc.value.code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["problem_unit"]["joints"] and "confirmations" in summary
    page = (out / "index.html").read_text()
    assert "analytic screen vs. step-3 simulation" in page and (out / "margins.png").exists()


def test_unknown_family_is_a_user_error():
    with pytest.raises(SystemExit) as exc:
        main(["size", str(ROOT / "problems" / "biobiped1_hopping.yaml"), "sizing.motor_families=[XYZ]",
              "pipeline.duration_s=0.32"])
    assert exc.value.code == 2


def test_confirmations_in_workers_equal_in_process(monkeypatch: pytest.MonkeyPatch) -> None:
    from biped_ocp.sizing.job import confirm_units, summarize_units

    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml",
                          [*(o for o in FAST if not o.startswith("sizing.confirm=")), "sizing.confirm=2"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    result = run_pipeline(loaded, biped)
    outcome = run_sizing(loaded, biped, result)
    units = summarize_units(outcome.screen, loaded.problem.sizing.objective)
    runs = {}
    for workers in ("1", "2"):  # 1: in this process; 2: forked workers
        monkeypatch.setenv("BIPED_OCP_SIZING_WORKERS", workers)
        runs[workers] = [c.as_dict() for c in confirm_units(loaded, biped, outcome.catalog, units, 2, outcome.screen)]
    assert len(runs["1"]) == 2
    assert json.dumps(runs["1"], default=str) == json.dumps(runs["2"], default=str)  # NaN-safe, bit-equal text
