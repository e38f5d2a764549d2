"""One verdict per design from every verb: run, compare, size (step-3 confirmation) and batch (a
one-design sweep) on the catalog unit of biobiped1_hopping_catalog (RE 30 310007 + GP 32 C 166940,
n_p 3 on every joint) give the same design status, binding limit and margin for the same
trajectory, to 1e-9 (every verb simulates the same model with the same integrator; the verdict is
:func:`biped_ocp.limits.judge_pipeline` in each). The screen's prediction of the same unit is set
beside it, limit by limit, with its difference (printed; the screen is a model, not the truth).
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import pytest

from biped_ocp import api, progress
from biped_ocp.limits import LIMIT_NAMES
from biped_ocp.sizing.options import CHECKS

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "biobiped1_hopping_catalog.yaml"
SHORT = ["pipeline.duration_s=0.64", "report.animation=false"]
NARROW = ["sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0]", "sizing.confirm=0", "sizing.shortlist=1"]
TOL = 1e-9


@pytest.fixture(scope="module")
def verbs(tmp_path_factory):
    out = tmp_path_factory.mktemp("verbs")
    progress.disable()
    loaded = api.load(PROBLEM, SHORT)
    biped = api.model(loaded)
    ran = api.run(loaded, biped, out_dir=out / "run", animation=False, convergence=False)
    compared = api.compare(loaded, ["310007+166940@hip=3,knee=3,ankle=3"], biped, out_dir=out / "compare")
    sized = api.size(api.load(PROBLEM, [*SHORT, *NARROW]), biped, out_dir=out / "size")
    sweep = out / "one.yaml"
    sweep.write_text(f"""\
name: one
base: {PROBLEM}
overrides: [{", ".join(SHORT)}]
job: {{kind: pipeline, timeout_s: 300}}
axes:
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [3.0]}}
report: {{full_reports: 0}}
""", encoding="utf-8")
    summary = api.batch(sweep, workers=1, out_dir=out / "batch")
    with sqlite3.connect(summary.database) as con:
        row = con.execute("SELECT feasible, margin, binding, figures FROM jobs").fetchone()
    return ran, compared.units[0], sized.sizing.problem_unit, row, out


def test_every_verb_gives_the_same_verdict(verbs) -> None:
    ran, compared, size_unit, batch_row, out = verbs
    run_v = ran.outcome.verdicts.limits
    per_verb = {
        "run": (run_v.status, run_v.binding, run_v.margin),
        "compare": (compared.step3.status, compared.step3_binding, compared.step3_margin),
        "size": (size_unit.step3.status, size_unit.step3_binding, size_unit.step3_margin),
        "batch": (json.loads(batch_row[3])["design"], batch_row[2], batch_row[1]),
    }
    print("\nverb     design      binding                          margin")
    for verb, (status, binding, margin) in per_verb.items():
        print(f"{verb:8s} {status:11s} {binding:32s} {margin:+.12f}")
    for verb, (status, binding, margin) in per_verb.items():
        assert status == run_v.status and binding == run_v.binding, (verb, per_verb)
        assert math.isclose(margin, run_v.margin, rel_tol=TOL, abs_tol=TOL), (verb, margin, run_v.margin)
    assert bool(batch_row[0]) == run_v.feasible
    assert run_v.status != "feasible" or run_v.margin >= 0
    # every row, not only the binding one: compare's and size's tables equal run's
    for other in (compared.step3, size_unit.step3):
        assert [(r.where, r.name) for r in other.limits] == [(r.where, r.name) for r in run_v.limits]
        for a, b in zip(other.limits, run_v.limits):
            assert (math.isnan(a.utilization) and math.isnan(b.utilization)) or \
                math.isclose(a.utilization, b.utilization, rel_tol=TOL, abs_tol=TOL), (a, b)
    joints = json.loads(batch_row[3])["joints"]
    for group, util in joints.items():
        for name in LIMIT_NAMES:
            key = f"util_{name}"
            if key in util and util[key] is not None:
                assert math.isclose(util[key], run_v.row(group, name).utilization, rel_tol=TOL), (group, name)
    # the same numbers in run's summary.json and on its page
    s = json.loads((out / "run" / "summary.json").read_text())
    assert s["design"] == run_v.status and s["design_binding"] == run_v.binding
    assert math.isclose(s["design_margin"], run_v.margin, rel_tol=TOL)
    assert f"binding {run_v.binding}" in (out / "run" / "index.html").read_text()


def test_screen_row_beside_step3(verbs) -> None:
    _, _, size_unit, _, _ = verbs
    assert set(CHECKS) <= set(LIMIT_NAMES), "the screen predicts limits by their names"
    print("\ngroup  limit                      screen    step 3    difference")
    for j in size_unit.joints:
        for name in CHECKS:
            a, b = j.screen_utilization.get(name, math.nan), j.step3_utilization.get(name, math.nan)
            print(f"{j.group:6s} {name:26s} {a:8.3f}  {b:8.3f}  {a - b:+8.3f}")
        rated = [n for n in CHECKS if not math.isnan(j.step3_utilization.get(n, math.nan))]
        assert all(not math.isnan(j.screen_utilization[n]) for n in rated if n != "driver_continuous_current"), j


OCP_PROBLEM = ROOT / "tests" / "data" / "ocp_band_hopping.yaml"
OCP_TOY = ["ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
           "ocp.resimulation.closed_loop_cycles=0", "ocp.elastic.enabled=false", "report.animation=false",
           "actuators.inductance=neglected", "ocp.starts.from_store=false",
           # 8 intervals resolve the angles, not the velocities and currents: lifted (the test is of the verdict)
           "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
           # and the ratings' (imposed at 8 points, exceeded between them: utilization up to 3.6, measured)
           "ocp.resimulation.rating_tolerance=100",
           *[f"actuators.joints.{j}={{motor: '310007', gearhead: '166940', lever_ratio: 3.0, "
             f"stiffness_nm_per_rad: {k}, damping_nm_s_per_rad: 0.05}}"
             for j, k in (("hip", 260.0), ("knee", 100.0), ("ankle", 290.0))]]


def test_optimize_and_a_batch_ocp_job_give_the_same_verdict(tmp_path) -> None:
    """The same optimum (an 8-interval OCP on the catalog unit, its ratings imposed) judged by ``optimize``
    (its re-simulation, the report's summary.json) and by a one-design ``batch`` OCP sweep: one design
    status, binding limit and margin, to 1e-9; the rows are the limits of :mod:`biped_ocp.limits`."""
    progress.disable()
    loaded = api.load(OCP_PROBLEM, OCP_TOY)
    out = api.optimize(loaded, out_dir=tmp_path / "ocp")
    assert out.success and out.verdict == "ok" and out.design is not None, out.failure_paragraph()
    v = out.design
    assert {r.name for r in v.limits if r.where != "robot"} <= set(LIMIT_NAMES)
    sweep = tmp_path / "one_ocp.yaml"
    sweep.write_text(f"""\
name: one_ocp
base: {OCP_PROBLEM}
overrides: [{", ".join(json.dumps(o) for o in OCP_TOY)}]
job: {{kind: ocp, timeout_s: 600}}
axes:
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [3.0]}}
report: {{full_reports: 0}}
""", encoding="utf-8")
    summary = api.batch(sweep, workers=1, out_dir=tmp_path / "batch")
    with sqlite3.connect(summary.database) as con:
        feasible, margin, binding, figures = con.execute("SELECT feasible, margin, binding, figures FROM jobs").fetchone()
    figures = json.loads(figures)
    print(f"\noptimize: {v.status} {v.binding} {v.margin:+.12f}\nbatch:    {figures['design']} {binding} {margin:+.12f}")
    assert figures["design"] == v.status and binding == v.binding and bool(feasible) == v.feasible
    assert math.isclose(margin, v.margin, rel_tol=TOL, abs_tol=TOL), (margin, v.margin)
    assert math.isclose(figures["objective"], out.solve.objective, rel_tol=TOL)
    s = json.loads((tmp_path / "ocp" / "summary.json").read_text(encoding="utf-8"))
    text = json.dumps(s)
    assert v.binding in text and v.status in text
