"""The sensitivity study (``biped-ocp sensitivity``) and the labels of the reproduction table.

Kept short: 0.64 s (two hopping cycles) and two values per axis, so the study makes three runs
(the problem as written, one other cut-off, one other turnaround). The full table (5-40 Hz,
5-100 ms, 1.5 s) is made by the command itself.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from biped_ocp import api, progress
from biped_ocp.report.staging import MARKER, Owner, is_staging_name, read_owner, write_owner
from biped_ocp.reproduction import reproduction_html, reproduction_markdown, reproduction_rows, row_label, row_verdict

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"
RUNNING = ROOT / "problems" / "biobiped1_running.yaml"
SHORT = ["pipeline.duration_s=0.64"]


@pytest.fixture(scope="module")
def study(tmp_path_factory, hopping_biped):
    out = tmp_path_factory.mktemp("report") / "sensitivity"
    out.mkdir()
    (out / "notes.txt").write_text("a user's file", encoding="utf-8")  # beside an earlier study of this kind
    write_owner(out, Owner("sensitivity", "sensitivity", ()))
    loaded = api.load(HOPPING, SHORT)
    done = api.sensitivity(loaded, cutoffs_hz=(10.0, 40.0), turnarounds_ms=(10.0, 20.0), biped=hopping_biped,
                           out_dir=out, convergence=False)
    return loaded, done, out


def test_plan_one_axis_at_a_time(study):
    _, done, _ = study
    s = done.study
    assert [(r.axis, r.value) for r in s.runs] == [("problem", 10.0), ("cutoff", 40.0), ("turnaround", 20.0)]
    assert s.base == {"cutoff": 10.0, "turnaround": 10.0}
    assert s.runs[1].overrides == ("pipeline.derivative_filter.cutoff_hz=40",)
    assert s.runs[2].overrides == ("reference.turnaround_s=0.02",)
    # the problem's own run stands in for the problem's value on each axis
    assert [r.value for r in s.axis_runs("cutoff")] == [10.0, 40.0]
    assert [r.value for r in s.axis_runs("turnaround")] == [10.0, 20.0]
    assert all(r.status == "ok" for r in s.runs), [(r.status, r.status_reason) for r in s.runs]


def test_figures_and_verdicts_are_the_pipeline_s(study, hopping_biped):
    """A run's figures and verdicts equal those of api.pipeline with the same override (same code, exact)."""
    loaded, done, _ = study
    run = done.study.runs[1]
    variant = api.load(loaded.path, [*loaded.overrides, *run.overrides])
    outcome = api.pipeline(variant, hopping_biped, convergence=False)
    knee = [j for j in outcome.metrics.joints.values() if j.group == "knee"]
    assert run.joints["knee"].time_at_voltage_limit_pct == max(j.time_at_voltage_limit_pct for j in knee)
    assert run.joints["knee"].peak_abs_voltage_cmd_v == max(j.peak_abs_voltage_cmd_v for j in knee)
    rows = reproduction_rows(outcome.result, outcome.metrics, outcome.verdicts)
    assert [s.verdict for s in run.statements] == [row_verdict(r) for r in rows]
    assert [s.label for s in run.statements] == [row_label(r) for r in rows]
    # the cut-off changes the outcome: 40 Hz drives the hip into the limit, 10 Hz does not (measured)
    own = done.study.runs[0]
    assert own.joints["hip"].time_at_voltage_limit_pct == 0.0
    assert run.joints["hip"].time_at_voltage_limit_pct > 1.0, run.joints["hip"]


def test_report_files(study):
    _, done, out = study
    assert done.report == out / "index.html"
    assert (out / "notes.txt").read_text(encoding="utf-8") == "a user's file"  # not this report's file
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "index.html", "notes.txt", "sensitivity.csv",
                                                     "summary.json"]
    assert read_owner(out).files == ("index.html", "sensitivity.csv", "summary.json")
    assert not [p for p in out.parent.iterdir() if is_staging_name(p.name)]  # no staging folder left
    with open(out / "sensitivity.csv", newline="", encoding="utf-8") as fh:
        lines = list(csv.DictReader(fh))
    assert [(x["axis"], float(x["value"])) for x in lines] == [("problem", 10.0), ("cutoff", 40.0),
                                                               ("turnaround", 20.0)]
    first = done.study.runs[0]
    assert float(lines[0]["knee_time_at_voltage_limit_pct"]) == pytest.approx(
        first.joints["knee"].time_at_voltage_limit_pct, rel=1e-12)
    assert lines[0][f"verdict: {first.statements[0].statement}"] == first.statements[0].verdict
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["format"] == "biped_ocp.sensitivity_report/1"
    assert len(summary["study"]["runs"]) == 3
    assert set(summary["dependence"]) == {"cutoff", "turnaround"}
    page = (out / "index.html").read_text(encoding="utf-8")
    for s in first.statements:
        assert s.statement.split(";")[0].replace("'", "&#x27;") in page
    assert "Verdicts against the derivative-filter cut-off" in page and "turnaround of the hopping profile" in page
    assert "reproduced how" in page


def test_dependence_names_where_a_verdict_holds(study):
    _, done, _ = study
    s = done.study
    for axis in ("cutoff", "turnaround"):
        dep = s.dependence(axis)
        runs = s.axis_runs(axis)
        for k, st in enumerate(runs[0].statements):
            verdicts = {r.statements[k].verdict for r in runs}
            if len(verdicts) == 1:
                assert dep[st.statement] == f"same ({verdicts.pop()})"
            elif "agrees" in verdicts:
                agree = [f"{r.value:g}" for r in runs if r.statements[k].verdict == "agrees"]
                assert dep[st.statement].startswith(f"agrees at {', '.join(agree)} ")


def test_pipeline_report_links_the_study(tmp_path, hopping_biped):
    loaded = api.load(HOPPING, SHORT)
    (tmp_path / "sensitivity").mkdir()
    write_owner(tmp_path / "sensitivity", Owner("sensitivity", "sensitivity", ("index.html",)))
    outcome = api.pipeline(loaded, hopping_biped, convergence=False)
    api.write_pipeline_report(loaded, outcome, tmp_path / "without", animation=False)
    assert "sensitivity/index.html" not in (tmp_path / "without" / "index.html").read_text(encoding="utf-8")
    (tmp_path / "sensitivity" / "index.html").write_text("<html></html>", encoding="utf-8")
    api.write_pipeline_report(loaded, outcome, tmp_path, animation=False)
    assert 'href="sensitivity/index.html"' in (tmp_path / "index.html").read_text(encoding="utf-8")
    assert (tmp_path / "sensitivity" / "index.html").read_text(encoding="utf-8") == "<html></html>"


def test_cli(tmp_path, capsys):
    from biped_ocp.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["sensitivity", str(HOPPING), *SHORT, "--cutoffs", "10", "--turnarounds", "10", "--out", str(tmp_path)])
    progress.disable()
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "S1: Hopping reference" in out and f"report: {tmp_path / 'index.html'}" in out
    with pytest.raises(SystemExit) as exc:
        main(["sensitivity", str(HOPPING), "--cutoffs", "ten", "--out", str(tmp_path / "bad")])
    progress.disable()
    assert exc.value.code == 2
    assert "--cutoffs 'ten'" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
    # every variant is validated before the first run: a turnaround the schema refuses fails at once
    with pytest.raises(SystemExit) as exc:
        main(["sensitivity", str(HOPPING), "--turnarounds", "10,150", "--out", str(tmp_path / "bad")])
    progress.disable()
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "reference.turnaround_s=0.15" in err and "sensitivity run" not in err, err
    assert not (tmp_path / "bad").exists()


# ------------------------------------------------------------------------------------------ labels


def _expected_label(r) -> str:
    if r.agrees is not True:
        return "not reproduced" + (f" (tuned choice: {r.tuned})" if r.basis == "tuned" else "")
    return {"construction": f"reproduced by construction ({r.tuned})",
            "tuned": f"reproduced with a tuned choice ({r.tuned})", "outcome": "reproduced (an outcome)"}[r.basis]


def test_labels_hopping(study, hopping_biped):
    loaded, _, _ = study
    outcome = api.pipeline(loaded, hopping_biped, convergence=False)
    rows = reproduction_rows(outcome.result, outcome.metrics, outcome.verdicts)
    by = {r.statement.split(":")[0]: r for r in rows}
    assert by["Hopping reference"].basis == "construction"
    assert "turnaround 10 ms" in by["Hopping reference"].tuned
    # the choices the sensitivity study shows these verdicts hang on (full table in the report)
    assert by["Knee"].basis == by["Ankle"].basis == "tuned"
    assert by["Knee"].tuned == "turnaround 10 ms, derivative filter 10 Hz"
    assert by["Ankle"].tuned == "derivative filter 10 Hz, turnaround 10 ms"
    assert (by["Hip"].basis, by["Hip"].tuned) == ("tuned", "derivative filter 10 Hz")
    assert by["Hopping GRF"].basis == by["tau_st and tau_el should match well for almost all joints"].basis == "outcome"
    for r in rows:
        assert row_label(r) == _expected_label(r), (r.statement, row_label(r))
    assert row_label(by["Hip"]) == "reproduced with a tuned choice (derivative filter 10 Hz)"  # agrees at 0.64 s
    md = reproduction_markdown(rows)
    assert "| reproduced how |" in md.splitlines()[0]
    for r in rows:
        assert f"| {row_label(r)} |" in md
    page = reproduction_html(outcome.result, hopping_biped, outcome.metrics, outcome.verdicts)
    assert "<th>reproduced how</th>" in page
    assert "reproduced with a tuned choice (derivative filter 10 Hz)" in page


def test_labels_running(running_loaded, running_biped):
    loaded = api.load(RUNNING, ["pipeline.duration_s=0.5"])
    outcome = api.pipeline(loaded, running_biped, convergence=False)
    rows = reproduction_rows(outcome.result, outcome.metrics, outcome.verdicts)
    by = {r.statement: r for r in rows}
    voltage = by["Running: no joint violates, nor even reaches, the voltage limit"]
    assert (voltage.basis, voltage.tuned) == ("tuned", "derivative filter 20 Hz")
    grf = by["Running: peak GRF approximately the human's, scaled to the robot's weight"]
    assert (grf.basis, grf.tuned) == ("tuned", "contact model of the problem file")
    assert by["tau_st and tau_el should match well for almost all joints"].basis == "outcome"
    for r in rows:
        assert row_label(r) == _expected_label(r), (r.statement, row_label(r))


def test_dependence_with_runs_that_are_not_results():
    """Synthetic study: a not-comparable run is named, not counted as a verdict."""
    from biped_ocp.report.sensitivity_report import JointFigures, SensitivityRun, SensitivityStudy, StatementVerdict

    def run(axis, value, verdicts):
        return SensitivityRun(axis=axis, value=value, overrides=(), status="ok", status_reason="", design="feasible",
                              joints={"hip": JointFigures(0.0, 20.0, 1.0)}, peak_grf_stiff_bw=2.0,
                              peak_grf_elastic_bw=2.0, wall_time_s=1.0,
                              statements=tuple(StatementVerdict(f"S{k}", v, "reproduced (an outcome)", "")
                                               for k, v in enumerate(verdicts)))

    s = SensitivityStudy(problem="p", motion="running", supply_voltage_v=24.0, base={"cutoff": 20.0}, overrides=(),
                         runs=(run("problem", 20.0, ["agrees", "differs", "agrees"]),
                               run("cutoff", 5.0, ["not comparable"] * 3),
                               run("cutoff", 40.0, ["agrees", "agrees", "differs"])))
    assert [r.value for r in s.axis_runs("cutoff")] == [5.0, 20.0, 40.0]
    assert s.dependence("cutoff") == {"S0": "same (agrees); not comparable at 5 Hz",
                                      "S1": "agrees at 40 Hz; not comparable at 5 Hz",
                                      "S2": "agrees at 20 Hz; not comparable at 5 Hz"}
    assert s.axis_runs("turnaround") == []
