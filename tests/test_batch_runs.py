"""Batch sweeps end to end with real processes and signals: kill -9 and --resume, a local Dask cluster
(scheduler and two workers as separate processes), a Dask worker killed mid-sweep.

Every run's results table must equal the uninterrupted local run's (timing columns aside), with
each job recorded exactly once.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from biped_ocp.batch import TIMING_COLUMNS, BatchOptions, plan_jobs, run_sweep
from biped_ocp.spec.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[1]
CATALOG_PROBLEM = ROOT / "problems" / "biobiped1_hopping_catalog.yaml"
BIN = Path(sys.executable).parent
#: Relative tolerance of "equal tables": the same compiled code on the same machine is deterministic;
#: 1e-9 leaves room for a different summation order only.
RTOL = 1e-9
#: An OCP job's own timing figures (they measure the run, not the design).
SOLVE_TIMES = ("fig.solve_s", "fig.setup_s")


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    """Ten pipeline jobs of 0.64 s of hopping: two catalog units (RE 30 + GP 32 A / GP 32 C, 66:1) x five n_p."""
    folder = tmp_path_factory.mktemp("sweep")
    path = folder / "ten.yaml"
    path.write_text(f"""\
name: ten
base: {CATALOG_PROBLEM}
overrides: [pipeline.duration_s=0.64, report.animation=false]
job: {{kind: pipeline, timeout_s: 120}}
axes:
  - {{kind: units, motors: ["310007"], ratio_min: 60, ratio_max: 70}}
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [2.0, 2.5, 3.0, 3.5, 4.0]}}
report: {{full_reports: 1}}
""", encoding="utf-8")
    return path


def _table(folder: Path) -> list[dict[str, str]]:
    with (folder / "results.csv").open(newline="", encoding="utf-8") as fh:
        rows = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS and k not in SOLVE_TIMES}
                for r in csv.DictReader(fh)]
    return sorted(rows, key=lambda r: r["id"])


def _assert_same_table(a: list[dict[str, str]], b: list[dict[str, str]]) -> None:
    assert [r["id"] for r in a] == [r["id"] for r in b]
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        for k in ra:
            x, y = ra[k], rb[k]
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                assert x == y, (ra["id"], k, x, y)
                continue
            assert math.isclose(fx, fy, rel_tol=RTOL, abs_tol=1e-12), (ra["id"], k, x, y)


def _db_ids(folder: Path) -> list[str]:
    with sqlite3.connect(folder / "batch.sqlite") as con:
        return [r[0] for r in con.execute("SELECT id FROM jobs")]


@pytest.fixture(scope="module")
def reference(sweep_file, tmp_path_factory) -> Path:
    """The uninterrupted local run (2 worker processes)."""
    out = tmp_path_factory.mktemp("reference")
    summary = run_sweep(load_sweep(sweep_file), BatchOptions(workers=2, out_dir=out))
    assert summary.counts == {"ok": 10}, summary.counts
    return out


def test_reference_run_writes_database_table_and_report(reference, sweep_file):
    ids = _db_ids(reference)
    assert len(ids) == len(set(ids)) == len(plan_jobs(load_sweep(sweep_file)))
    html = (reference / "index.html").read_text()
    assert "feasibility_1.png" in html and "Pareto front" in html
    assert (reference / "figures" / "feasibility_1.png").stat().st_size > 1000
    assert len(_table(reference)) == 10


def _kill_9_once_recorded(cmd: list[str], out: Path, jobs: int, timeout_s: float) -> subprocess.Popen:
    """Start the batch driver ``cmd`` and SIGKILL it as soon as ``jobs`` jobs are in its store (asserting it
    was still running then); the ended process."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "batch.sqlite").exists():
            try:
                recorded = len(_db_ids(out))
            except sqlite3.OperationalError:  # the table is being created
                recorded = 0
            if recorded >= jobs:
                break
        time.sleep(0.05)
    assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.communicate()}"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    return proc


def test_kill_9_then_resume_records_every_job_once_and_equals_an_uninterrupted_run(reference, sweep_file, tmp_path):
    out = tmp_path / "killed"
    cmd = [str(BIN / "biped-ocp"), "batch", str(sweep_file), "--workers", "2", "--out", str(out)]
    proc = _kill_9_once_recorded(cmd, out, 2, 300)
    assert proc.returncode == -signal.SIGKILL
    before = _db_ids(out)
    assert 2 <= len(before) < 10, f"{len(before)} jobs recorded at the kill; the test needs a sweep in progress"
    assert not (out / "results.csv").exists(), "nothing half-written: the table is written only at the end"

    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 2 and "--resume" in again.stderr, again.stderr
    resumed = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(before)} already recorded, {10 - len(before)} to run" in resumed.stderr, resumed.stderr
    after = _db_ids(out)
    assert len(after) == len(set(after)) == 10
    assert set(before) <= set(after)
    _assert_same_table(_table(out), _table(reference))

    nothing = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert nothing.returncode == 0 and "10 already recorded, 0 to run" in nothing.stderr, nothing.stderr


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_or_ctrl_c_stop_with_the_signal_code_and_leave_no_worker_behind(sweep_file, tmp_path, signum, code):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "terminated"
    proc = subprocess.Popen([str(BIN / "biped-ocp"), "batch", str(sweep_file), "--workers", "2", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 300
    children: list = []
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            children = psutil.Process(proc.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            break
        workers = [c for c in children if "multiprocessing" in " ".join(c.cmdline())]
        if len(workers) >= 2 and (out / "batch.sqlite").exists() and len(_db_ids(out)) >= 1:
            break
        time.sleep(0.05)
    assert proc.poll() is None, f"the sweep ended before the signal: {proc.communicate()}"
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "--resume" in err and "Traceback" not in err, err
    assert not (out / "results.csv").exists()
    gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, f"worker processes left running: {alive}"


# --------------------------------------------------------------------------------------------
# Dask


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes (no nanny: a killed worker stays dead) on loopback."""
    distributed = pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=(logs / "scheduler.log").open("w"),
                              stderr=subprocess.STDOUT, env=env, start_new_session=True)]
    for name in ("w1", "w2"):
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-nanny",
                                       "--no-dashboard", "--name", name, "--local-directory", str(tmp_path / name)],
                                      stdout=(logs / f"{name}.log").open("w"), stderr=subprocess.STDOUT, env=env,
                                      start_new_session=True))
    try:
        with distributed.Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield address, {"w1": procs[1].pid, "w2": procs[2].pid}  # without a nanny the CLI process is the worker
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_dask_run_equals_local_run(reference, sweep_file, tmp_path, dask_cluster):
    address, _ = dask_cluster
    out = tmp_path / "dask"
    result = subprocess.run([str(BIN / "biped-ocp"), "batch", str(sweep_file), "--scheduler", address, "--out",
                             str(out)], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    ids = _db_ids(out)
    assert len(ids) == len(set(ids)) == 10
    with sqlite3.connect(out / "batch.sqlite") as con:
        workers = {w for (w,) in con.execute("SELECT worker FROM jobs")}
    assert len(workers) >= 2, f"jobs ran on the Dask workers (and one warm-up here): {workers}"
    _assert_same_table(_table(out), _table(reference))


def test_killing_a_dask_worker_mid_sweep_loses_and_duplicates_nothing(reference, sweep_file, tmp_path, dask_cluster):
    address, pids = dask_cluster
    out = tmp_path / "dask-killed"
    killed = {}

    def on_event(kind, **info):
        if kind == "result" and info["done"] == 3 and not killed:
            os.kill(pids["w1"], signal.SIGKILL)  # w1 is running (or about to run) one of the remaining jobs
            killed["at"] = info["done"]

    summary = run_sweep(load_sweep(sweep_file), BatchOptions(scheduler=address, out_dir=out), on_event=on_event)
    assert killed, "the worker was killed mid-sweep"
    assert summary.counts == {"ok": 10}, summary.counts
    ids = _db_ids(out)
    assert len(ids) == len(set(ids)) == 10
    with sqlite3.connect(out / "batch.sqlite") as con:
        attempts = [a for (a,) in con.execute("SELECT attempts FROM jobs")]
    assert attempts == [1] * 10, attempts
    _assert_same_table(_table(out), _table(reference))


OCP_TOY = ROOT / "tests" / "data" / "ocp_band_hopping.yaml"


def _ocp_sweep(folder: Path, n_p: str = "3.0, 4.0") -> Path:
    """Four OCP jobs (8-interval minimum-voltage toy on RE 30 + GP 32 A / GP 32 C 66:1 x n_p 3, 4, their
    ratings imposed), each warm-started from the base design's cold optimum."""
    path = folder / "ocp_warm.yaml"
    path.write_text(f"""\
name: ocp_warm
base: {OCP_TOY}
overrides: [ocp.mesh.intervals=8, "ocp.continuation=[]", ocp.settle_cycles=1, pipeline.duration_s=0.7,
            ocp.resimulation.closed_loop_cycles=0, ocp.elastic.enabled=false, report.animation=false,
            actuators.inductance=neglected, ocp.resimulation.velocity_tolerance=1.0,
            ocp.resimulation.current_tolerance=1.0,
            "actuators.joints.hip={{motor: '310007', gearhead: '166940', lever_ratio: 3.0, stiffness_nm_per_rad: 260.0}}",
            "actuators.joints.knee={{motor: '310007', gearhead: '166940', lever_ratio: 3.0, stiffness_nm_per_rad: 100.0}}",
            "actuators.joints.ankle={{motor: '310007', gearhead: '166940', lever_ratio: 3.0, stiffness_nm_per_rad: 290.0}}"]
job: {{kind: ocp, timeout_s: 600, warm_start: base}}
axes:
  - {{kind: units, motors: ["310007"], ratio_min: 60, ratio_max: 70}}
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [{n_p}]}}
report: {{full_reports: 0}}
""", encoding="utf-8")
    return path


@pytest.mark.slow
def test_warm_started_ocp_sweep_is_the_same_on_one_two_workers_and_dask(tmp_path, dask_cluster):
    """OCP jobs warm-started from a source fixed at planning (the base design's cold optimum, solved once
    per worker process): the same records with one local worker, two, and the Dask cluster; each job says
    where it started."""
    sweep = _ocp_sweep(tmp_path)
    specs = plan_jobs(load_sweep(sweep))
    assert len(specs) == 4 and all(s.warm_json for s in specs)
    one = run_sweep(load_sweep(sweep), BatchOptions(workers=1, out_dir=tmp_path / "one"))
    two = run_sweep(load_sweep(sweep), BatchOptions(workers=2, out_dir=tmp_path / "two"))
    assert one.counts == two.counts == {"ok": 4}, (one.counts, two.counts)
    _assert_same_table(_table(tmp_path / "two"), _table(tmp_path / "one"))
    address, _ = dask_cluster
    result = subprocess.run([str(BIN / "biped-ocp"), "batch", str(sweep), "--scheduler", address, "--out",
                             str(tmp_path / "dask")], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr
    _assert_same_table(_table(tmp_path / "dask"), _table(tmp_path / "one"))
    with sqlite3.connect(tmp_path / "one" / "batch.sqlite") as con:
        import json

        figures = [json.loads(f) for (f,) in con.execute("SELECT figures FROM jobs")]
    assert all(f["start"].startswith("the sweep's base design") for f in figures)


def test_the_warm_start_source_is_part_of_each_jobs_identity(tmp_path):
    """job.warm_start: base gives every OCP job the base design as its source (in the job and in its id);
    the same designs cold are other jobs."""
    sweep = _ocp_sweep(tmp_path)
    warm = plan_jobs(load_sweep(sweep))
    cold_path = tmp_path / "cold.yaml"
    cold_path.write_text(sweep.read_text(encoding="utf-8").replace(", warm_start: base", ""), encoding="utf-8")
    cold = plan_jobs(load_sweep(cold_path))
    assert [s.params for s in warm] == [s.params for s in cold]
    assert all(s.warm_json for s in warm) and not any(s.warm_json for s in cold)
    assert len({s.warm_json for s in warm}) == 1 and not {s.id for s in warm} & {s.id for s in cold}


@pytest.mark.slow
def test_kill_9_of_a_warm_started_ocp_sweep_then_resume_reruns_only_what_was_not_recorded(tmp_path):
    """Six warm-started OCP jobs on 2 workers, the driver killed with SIGKILL once one is recorded: --resume
    runs only the jobs not recorded (each worker solves the base design again: the source is part of the
    plan, not of the process), and the table equals an uninterrupted run's."""
    sweep = _ocp_sweep(tmp_path, "3.0, 3.5, 4.0")
    whole = run_sweep(load_sweep(sweep), BatchOptions(workers=2, out_dir=tmp_path / "whole"))
    assert whole.counts == {"ok": 6}, whole.counts
    out = tmp_path / "killed"
    cmd = [str(BIN / "biped-ocp"), "batch", str(sweep), "--workers", "2", "--out", str(out)]
    _kill_9_once_recorded(cmd, out, 1, 900)
    before = _db_ids(out)
    assert 1 <= len(before) < 6, before
    resumed = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=900)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(before)} already recorded, {6 - len(before)} to run" in resumed.stderr, resumed.stderr
    after = _db_ids(out)
    assert len(after) == len(set(after)) == 6 and set(before) <= set(after)
    _assert_same_table(_table(out), _table(tmp_path / "whole"))
