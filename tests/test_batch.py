"""Batch sweeps: sweep-file validation, planning and identities, the SQLite store, failing and timed-out jobs."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest

from biped_ocp.batch import BatchOptions, Store, plan_jobs, run_sweep
from biped_ocp.batch.jobs import run_job
from biped_ocp.errors import SpecError
from biped_ocp.report.batch_report import pareto_front
from biped_ocp.spec.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
CATALOG_PROBLEM = PROBLEMS / "biobiped1_hopping_catalog.yaml"
TABLE_I_PROBLEM = PROBLEMS / "biobiped1_hopping.yaml"


def _write(tmp_path: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _errors(path: Path) -> list[str]:
    with pytest.raises(SpecError) as exc:
        load_sweep(path)
    return exc.value.problems


# --------------------------------------------------------------------------------------------
# Sweep files


@pytest.mark.parametrize("name", ["hopping_units_pipeline.yaml", "problem_files_screen.yaml"])
def test_shipped_sweeps_validate_and_plan(name):
    sweep = load_sweep(PROBLEMS / "sweeps" / name)
    jobs = plan_jobs(sweep)
    assert len({j.id for j in jobs}) == len(jobs)
    if name.startswith("hopping"):
        # 43 catalog units (RE 25/30/40, reduction 30..160) x 3 n_p x 4 knee stiffnesses
        assert len(jobs) >= 500, len(jobs)
        assert {j.kind for j in jobs} == {"pipeline"}
        assert len({j.params["unit"] for j in jobs}) == 43
    else:
        assert len(jobs) == 9 and {j.kind for j in jobs} == {"screen"}


def test_sweep_errors_name_file_line_field_and_allowed(tmp_path):
    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
job: {{kind: pipline, timeout_s: -1}}
axes:
  - kind: values
    field: actuators.joints.kne.stiffness_nm_per_rad
    values: [100.0]
  - kind: range
    field: pipeline.duration_s
    start: 1.0
    stop: 0.5
    num: 3
  - kind: units
    motorz: ["310007"]
  - kind: sample
recrd: [energy]
""")
    errors = _errors(path)
    text = "\n".join(errors)
    assert f"{path}:2: job.kind: value 'pipline': allowed: 'screen', 'pipeline' or 'ocp'" in errors, text
    assert f"{path}:2: job.timeout_s: value -1: allowed: a finite number > 0" in text, text
    assert f"{path}:7: axes[1]:" in text and "stop 0.5 is below start 1" in text, text
    assert f"{path}:13: axes[2].motorz:" in text and "did you mean 'motors'?" in text, text
    assert f"{path}:14: axes[3]:" in text and "kind one of values, range, units, problems" in text, text
    assert f"{path}:15: recrd:" in text and "did you mean 'record'?" in text, text


def test_sweep_field_paths_checked_against_the_problem(tmp_path):
    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes:
  - kind: values
    field: actuators.joints.kne.stiffness_nm_per_rad
    values: [100.0]
  - kind: values
    field: pipeline.duraton_s
    values: [0.3]
""")
    text = "\n".join(_errors(path))
    assert f"{path}:4: axes[0].field: value 'actuators.joints.kne.stiffness_nm_per_rad': 'kne' is not a key of " \
           "actuators.joints (did you mean 'knee'?)" in text, text
    assert f"{path}:7: axes[1].field:" in text and "did you mean 'duration_s'?" in text, text


def test_missing_base_problem_and_invalid_design_values(tmp_path):
    path = _write(tmp_path, "base: nowhere.yaml\n")
    text = "\n".join(_errors(path))
    assert f"{path}:1: base: value 'nowhere.yaml': problem file not found" in text, text

    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes:
  - kind: values
    field: "actuators.joints.*.lever_ratio"
    values: [2.0, -1.0]
""")
    with pytest.raises(SpecError) as exc:
        plan_jobs(load_sweep(path))
    text = str(exc.value)
    # every joint gets the bad value; the message names the sweep line, the design and the field
    assert f"{path}:3: design {{'lever_ratio': -1.0}}: actuators.joints.hip.lever_ratio: value -1.0: allowed: a " \
           "finite number >= 0.01 (range 0.01 <= x <= 100)" in text, text


def test_unit_axis_expands_compatible_gearheads_and_rejects_a_misfit(tmp_path):
    from biped_ocp.catalog import load_catalog

    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes:
  - {{kind: units, motors: ["310007"], ratio_min: 60, ratio_max: 70}}
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [2.0, 3.0]}}
""")
    jobs = plan_jobs(load_sweep(path))
    catalog = load_catalog()
    expected = sorted(g.key for g in catalog.compatible_gearheads("310007") if 60 <= g.ratio <= 70)
    units = sorted({j.params["unit"] for j in jobs})
    assert units == sorted(f"RE30_60W_24V_310007+{g}" for g in expected)
    assert len(jobs) == 2 * len(expected)
    problem = json.loads(jobs[0].problem_json)
    assert {a["motor"] for a in problem["actuators"]["joints"].values()} == {"RE30_60W_24V_310007"}
    assert {a["lever_ratio"] for a in problem["actuators"]["joints"].values()} == {jobs[0].params["n_p"]}

    misfit = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes:
  - {{kind: units, motors: ["310007"], gearheads: ["GP52C_223098"]}}
""", "misfit.yaml")
    with pytest.raises(SpecError) as exc:
        plan_jobs(load_sweep(misfit))
    assert f"{misfit}:3: gearheads:" in str(exc.value) and "does not fit motor" in str(exc.value), str(exc.value)


def test_identity_is_the_resolved_problem_not_how_it_was_written(tmp_path):
    a = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes: [{{kind: values, field: actuators.joints.knee.stiffness_nm_per_rad, values: [100.0, 120.0]}}]
""", "a.yaml")
    # the same designs written as a range, with a different axis name, plus an override that changes nothing
    b = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
overrides: [actuators.supply_voltage_v=24.0]
axes: [{{kind: range, name: k, field: actuators.joints.knee.stiffness_nm_per_rad, start: 100.0, stop: 120.0,
        step: 20.0}}]
""", "b.yaml")
    c = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
job: {{kind: screen}}
axes: [{{kind: values, field: actuators.joints.knee.stiffness_nm_per_rad, values: [100.0, 120.0]}}]
""", "c.yaml")
    ja, jb, jc = (plan_jobs(load_sweep(p)) for p in (a, b, c))
    assert [j.id for j in ja] == [j.id for j in jb]
    assert not {j.id for j in ja} & {j.id for j in jc}, "the job kind is part of the identity"
    assert ja[0].id != ja[1].id


# --------------------------------------------------------------------------------------------
# Store and report helpers


def test_store_records_each_identity_once_and_replaces_only_failures(tmp_path):
    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes: [{{kind: values, field: actuators.joints.knee.stiffness_nm_per_rad, values: [100.0, 120.0]}}]
""")
    spec = plan_jobs(load_sweep(path))[0]
    db = tmp_path / "jobs.sqlite"
    with Store(db) as store:
        assert store.record(spec, "s", {"status": "failed", "error": "boom", "figures": {}})
        assert store.record(spec, "s", {"status": "ok", "feasible": True, "margin": 0.1, "figures": {"a": 1}})
        assert not store.record(spec, "s", {"status": "ok", "feasible": False, "margin": -1.0, "figures": {}})
        rows = store.rows()
    assert len(rows) == 1
    assert rows[0]["status"] == "ok" and rows[0]["margin"] == 0.1 and rows[0]["attempts"] == 2, rows[0]
    with sqlite3.connect(db) as con, pytest.raises(sqlite3.IntegrityError):
        con.execute("INSERT INTO jobs(id, sweep, idx, kind, params, problem, status, figures, finished_at) "
                    "VALUES(?, 's', 0, 'pipeline', '{}', '{}', 'ok', '{}', 0)", (spec.id,))


def test_pareto_front_of_a_known_point_set():
    # (mass, energy): (1, 5) (2, 3) (3, 4) (4, 1) (2, 6): the front is (1, 5), (2, 3), (4, 1)
    points = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (2.0, 6.0)]
    assert pareto_front(points) == [0, 1, 3]


# --------------------------------------------------------------------------------------------
# Jobs that fail


def test_a_job_that_raises_and_one_that_overruns_are_recorded_and_the_rest_finishes(tmp_path):
    """Screen of the design's own unit: the Table I problem has explicit parameters (the job raises),
    30 s of simulated motion cannot finish within a 10 s limit (0.32 s takes about 1-3 s); the other designs
    complete."""
    path = _write(tmp_path, f"""\
name: failing
job: {{kind: screen, screen_scope: unit, timeout_s: 10}}
overrides: [report.animation=false]
axes:
  - {{kind: problems, files: [{CATALOG_PROBLEM}, {TABLE_I_PROBLEM}]}}
  - {{kind: values, name: duration, field: pipeline.duration_s, values: [0.32, 30.0]}}
report: {{full_reports: 0}}
""")
    sweep = load_sweep(path)
    jobs = plan_jobs(sweep)
    assert len(jobs) == 4
    # compile the catalog problem's simulators first: with an empty compile cache (a fresh CI machine)
    # the 20-50 s of gcc would otherwise count against the ok job's 10 s limit
    from biped_ocp import api

    api.pipeline(api.load(CATALOG_PROBLEM, ["pipeline.duration_s=0.32"]), convergence=False)
    summary = run_sweep(sweep, BatchOptions(workers=2, out_dir=tmp_path / "out"))
    with Store(summary.database) as store:
        rows = {(Path(r["params"]["problem"]).name, r["params"]["duration"]): r for r in store.rows()}
    assert len(rows) == 4
    ok = rows[(CATALOG_PROBLEM.name, 0.32)]
    assert ok["status"] == "ok" and ok["error"] is None and set(ok["figures"]["joints"]) == {"hip", "knee", "ankle"}
    assert ok["figures"]["joints"]["knee"]["motor"] == "310007"
    timed_out = rows[(CATALOG_PROBLEM.name, 30.0)]
    assert timed_out["status"] == "timeout" and "time limit of 10 s exceeded" in timed_out["error"], timed_out
    assert timed_out["wall_s"] < 10 + 5 + 5, "ended by the cooperative limit or by the engine after its grace time"
    for duration in (0.32, 30.0):
        failed = rows[(TABLE_I_PROBLEM.name, duration)]
        assert failed["status"] == "failed" and "screen_scope 'unit' needs catalog keys" in failed["error"], failed
    assert summary.counts == {"ok": 1, "timeout": 1, "failed": 2}
    html = (tmp_path / "out" / "index.html").read_text()
    assert "Failed and timed-out jobs (3)" in html and "needs catalog keys" in html
    csv_text = (tmp_path / "out" / "results.csv").read_text()
    assert csv_text.count("\n") == 5, csv_text

    # --retry-failed re-runs the three failures (they fail again), never the job that ran to its end
    again = run_sweep(sweep, BatchOptions(workers=2, out_dir=tmp_path / "out", retry_failed=True))
    assert (again.skipped, again.ran) == (1, 3)
    with Store(again.database) as store:
        attempts = {r["status"]: r["attempts"] for r in store.rows()}
    assert attempts == {"ok": 1, "failed": 2, "timeout": 2}, attempts


def test_ocp_kind_fails_cleanly_without_an_ocp_section(tmp_path):
    """A problem without an ``ocp`` section cannot be an OCP job: recorded as failed with the reason (an OCP
    sweep that solves is tests/test_ocp_core.py::test_batch_ocp_sweep_solves_and_records)."""
    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
job: {{kind: ocp, timeout_s: 30}}
""")
    [spec] = plan_jobs(load_sweep(path))
    out = run_job(spec)
    assert out["status"] == "failed" and "job kind 'ocp' needs a problem with an 'ocp' section" in out["error"], out
    assert out["worker"] and out["wall_s"] >= 0


# --------------------------------------------------------------------------------------------
# Command line


def test_cli_bad_sweep_file_and_bad_timeout_exit_2_without_traceback(tmp_path):
    import subprocess
    import sys

    exe = str(Path(sys.executable).parent / "biped-ocp")
    path = _write(tmp_path, f"base: {CATALOG_PROBLEM}\njob: {{kind: optimise}}\n")
    bad = subprocess.run([exe, "batch", str(path), "--out", str(tmp_path / "o")], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2, bad.stderr
    assert f"error: {path}:2: job.kind: value 'optimise': allowed: 'screen', 'pipeline' or 'ocp'" in bad.stderr
    assert "Traceback" not in bad.stderr and not (tmp_path / "o").exists()
    zero = subprocess.run([exe, "batch", str(path), "--timeout", "0"], capture_output=True, text=True, timeout=120)
    assert zero.returncode == 2 and "--timeout 0: allowed: a number of seconds > 0" in zero.stderr, zero.stderr


@pytest.mark.slow
def test_shipped_problem_files_screen_sweep_runs(tmp_path):
    """The shipped screen sweep end to end (9 catalog screens of 1.8 million candidates each, about a minute)."""
    sweep = load_sweep(PROBLEMS / "sweeps" / "problem_files_screen.yaml")
    summary = run_sweep(sweep, BatchOptions(workers=2, out_dir=tmp_path / "screen"))
    assert summary.counts == {"ok": 9}, summary.counts
    with Store(summary.database) as store:
        rows = store.rows()
    # a higher supply voltage never removes a feasible unit: the voltage check is the only one it changes
    by_problem: dict[str, dict[float, int]] = {}
    for r in rows:
        by_problem.setdefault(r["params"]["problem"], {})[r["params"]["supply_v"]] = r["figures"]["feasible_units"]
    for problem, counts in by_problem.items():
        assert counts[24.0] <= counts[36.0] <= counts[48.0], (problem, counts)


def test_each_compiled_code_is_warmed_once_before_the_fan_out(tmp_path):
    """A motion axis changes the compiled code, a unit or n_p axis only its parameters: one warm-up job per
    motion (the first here, the others as the engine's first phase), then everything else."""
    from biped_ocp.batch.run import _phases, code_key

    path = _write(tmp_path, f"""\
base: {CATALOG_PROBLEM}
axes:
  - {{kind: values, name: cycle, field: reference.cycle_s, values: [0.32, 0.30]}}
  - {{kind: units, motors: ["310007"], ratio_min: 60, ratio_max: 70}}
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [2.0, 3.0]}}
""")
    jobs = plan_jobs(load_sweep(path))
    assert len({code_key(j) for j in jobs}) == 2
    here, firsts, rest = _phases(jobs)
    assert [j.params["cycle"] for j in here + firsts] == [0.32, 0.30]
    assert len(rest) == len(jobs) - 2 and not {j.id for j in rest} & {j.id for j in here + firsts}


def test_an_implausible_design_is_recorded_as_failed_not_as_a_result():
    """A pipeline job's simulation is judged like `run`'s: a start 0.5 m inside the ground raises JobError."""
    from biped_ocp import api
    from biped_ocp.batch.jobs import JobError, _require_plausible
    from biped_ocp.pipeline.run import run_pipeline

    loaded = api.load(TABLE_I_PROBLEM, ["motion.initial_clearance_m=-0.5", "pipeline.duration_s=0.32"])
    biped = api.model(loaded)
    with pytest.raises(JobError, match="implausible.*ground_penetration"):
        _require_plausible(loaded, biped, run_pipeline(loaded, biped))
