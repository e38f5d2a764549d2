"""Fault injection into real ``biped-ocp`` processes: signals, a full disk, the file-size limit, damaged
batch stores, two drivers of one store, output folders of another command, bad batch arguments.

The faults are deterministic: ``BIPED_OCP_FAULT=<stage>:<kind>`` (:mod:`biped_ocp.faults`) makes the
command raise the signal or the error at a named point of its own code (``<report kind>.begin``,
``.written``, ``.install`` of :mod:`biped_ocp.report.staging`; ``store.open``, ``store.locked``,
``store.record`` of :mod:`biped_ocp.batch.store`), so no case depends on timing; a driver stopped
at ``store.locked`` (SIGSTOP) is waited for with ``waitpid(WUNTRACED)``. Each case checks the exit
code, the message (one paragraph, no traceback), that the previous output is byte for byte as it
was and that nothing half-written (no staging folder) is left beside it.

The default run covers every stage and every fault kind with the cheapest verbs (``run`` on 0.32 s
of hopping, ``optimize`` stopped after two IPOPT iterations, a one-job batch); the whole matrix of
every verb x stage x kind is marked slow.
"""

from __future__ import annotations

import hashlib
import os
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp.report.staging import MARKER, is_staging_name, read_owner

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
HOPPING = PROBLEMS / "biobiped1_hopping.yaml"
CATALOG_PROBLEM = PROBLEMS / "biobiped1_hopping_catalog.yaml"

#: The cheapest run of each verb (and its exit code without a fault).
VERBS = {
    "run": (["run", str(HOPPING), "pipeline.duration_s=0.32", "--no-animation"], "pipeline", 0),
    "optimize": (["optimize", str(ROOT / "tests" / "data" / "ocp_band_hopping.yaml"), "ocp.mesh.intervals=8",
                  "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7", "ocp.elastic.enabled=false",
                  "ocp.solver.max_iter=2", "--no-resimulate"], "ocp", 1),
    "size": (["size", str(HOPPING), "pipeline.duration_s=0.32", "sizing.motor_families=[RE]",
              "sizing.lever_ratios=[3.0]", "sizing.confirm=0", "sizing.shortlist=1"], "sizing", 0),
    "compare": (["compare", str(HOPPING), "310007+166940@hip=3,knee=3,ankle=3", "--set", "pipeline.duration_s=0.32"],
                "compare", 0),
    "sensitivity": (["sensitivity", str(HOPPING), "pipeline.duration_s=0.32", "--cutoffs", "10", "--turnarounds",
                     "10", "--no-convergence"], "sensitivity", 0),
}
TINY_SWEEP = f"""\
name: tiny
base: {CATALOG_PROBLEM}
job: {{kind: screen, screen_scope: unit, timeout_s: 120}}
overrides: [report.animation=false]
axes:
  - {{kind: values, name: duration, field: pipeline.duration_s, values: [0.32]}}
report: {{full_reports: 0}}
"""
SIGNALS = {"sigint": (130, "interrupted (Ctrl-C); nothing half-written was left"),
           "sigterm": (143, "terminated (SIGTERM); nothing half-written was left")}
WRITE_ERRORS = {"enospc": "no space left on device while writing", "efbig": "file too large (the file-size limit)"}


def _cli(args: list[str], cwd: Path, fault: str | None = None, limit_bytes: int | None = None,
         timeout: float = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "BIPED_OCP_FAULT")}
    if fault:
        env["BIPED_OCP_FAULT"] = fault
    pre = None
    if limit_bytes is not None:
        def pre() -> None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return subprocess.run([sys.executable, "-m", "biped_ocp", *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=timeout, stdin=subprocess.DEVNULL, preexec_fn=pre)


def _tree(folder: Path, skip: tuple[str, ...] = ()) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name not in skip}


def _staging_left(parent: Path) -> list[str]:
    return sorted(str(p.relative_to(parent)) for p in parent.rglob(".*") if is_staging_name(p.name))


def _one_paragraph(proc: subprocess.CompletedProcess, says: str) -> str:
    err = proc.stderr
    assert "Traceback" not in err, err[-3000:]
    last = [ln for ln in err.splitlines() if ln.strip()][-1]
    assert says in last, f"expected {says!r} in the last line:\n{err[-3000:]}"
    return last


# ------------------------------------------------------------------------------------------ previous reports


@pytest.fixture(scope="module")
def previous(tmp_path_factory):
    """One complete report per verb (written on first use), in its own folder."""
    made: dict[str, Path] = {}

    def get(verb: str) -> Path:
        if verb not in made:
            base = tmp_path_factory.mktemp(f"previous_{verb}")
            args, _, code = VERBS[verb]
            proc = _cli([*args, "--out", str(base / "rep")], base)
            assert proc.returncode == code, proc.stderr[-3000:]
            made[verb] = base / "rep"
        return made[verb]

    return get


def _fault_case(tmp_path: Path, previous_report: Path, verb: str, stage: str, kind: str):
    args, report_kind, _ = VERBS[verb]
    out = tmp_path / "rep"
    shutil.copytree(previous_report, out)
    (out / "notes.txt").write_text("the user's notes beside the report", encoding="utf-8")
    before = _tree(out)
    proc = _cli([*args, "--out", str(out)], tmp_path, fault=f"{report_kind}.{stage}:{kind}")
    return proc, out, before


def _check_fault(proc, out: Path, before: dict[str, str], tmp_path: Path, stage: str, kind: str) -> None:
    if kind in SIGNALS:
        code, says = SIGNALS[kind]
    else:
        code, says = 2, WRITE_ERRORS[kind]
    assert proc.returncode == code, f"exit {proc.returncode}, expected {code}\n{proc.stderr[-3000:]}"
    last = _one_paragraph(proc, says)
    assert not _staging_left(tmp_path), _staging_left(tmp_path)
    assert (out / "notes.txt").read_text(encoding="utf-8") == "the user's notes beside the report"
    if stage == "install" and kind in SIGNALS:
        # held back while the files are moved: the new report is complete, the signal's exit code follows
        owner = read_owner(out)
        assert owner is not None and all((out / f).exists() for f in owner.files), owner
        assert (out / "index.html").is_file()
    else:
        assert _tree(out) == before, "the previous report was changed"
        if kind not in SIGNALS:
            assert f"the previous report at {out} is unchanged" in last, last


# the default run: every stage and every fault kind, on the cheapest verbs
QUICK = [("run", "begin", "sigint"), ("run", "written", "sigterm"), ("run", "install", "sigterm"),
         ("run", "install", "enospc"), ("optimize", "written", "sigterm"), ("optimize", "install", "efbig"),
         ("size", "install", "enospc")]


@pytest.mark.parametrize("verb, stage, kind", QUICK, ids=["-".join(c) for c in QUICK])
def test_fault_while_writing_a_report_leaves_the_previous_one(tmp_path, previous, verb, stage, kind):
    proc, out, before = _fault_case(tmp_path, previous(verb), verb, stage, kind)
    _check_fault(proc, out, before, tmp_path, stage, kind)


FULL = [(v, s, k) for v in VERBS for s in ("begin", "written", "install") for k in (*SIGNALS, *WRITE_ERRORS)
        if (v, s, k) not in QUICK]


@pytest.mark.slow
@pytest.mark.parametrize("verb, stage, kind", FULL, ids=["-".join(c) for c in FULL])
def test_fault_matrix_every_verb_stage_and_kind(tmp_path, previous, verb, stage, kind):
    proc, out, before = _fault_case(tmp_path, previous(verb), verb, stage, kind)
    _check_fault(proc, out, before, tmp_path, stage, kind)


def test_a_real_file_size_limit_while_drawing(tmp_path, previous):
    """RLIMIT_FSIZE (no injection): the figures are drawn in worker processes and one exceeds the limit."""
    out = tmp_path / "rep"
    shutil.copytree(previous("run"), out)
    before = _tree(out)
    args, _, _ = VERBS["run"]
    proc = _cli([*args, "--out", str(out)], tmp_path, limit_bytes=300_000)
    assert proc.returncode == 2, proc.stderr[-3000:]
    _one_paragraph(proc, f"file too large (the file-size limit) while writing a pipeline report into {out}")
    assert _tree(out) == before and not _staging_left(tmp_path)


def test_a_fault_before_any_report_existed_leaves_nothing(tmp_path):
    args, _, _ = VERBS["run"]
    proc = _cli([*args, "--out", str(tmp_path / "new")], tmp_path, fault="pipeline.written:enospc")
    assert proc.returncode == 2
    _one_paragraph(proc, f"nothing was written ({tmp_path / 'new'} did not exist before)")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------------ ownership


def test_another_commands_report_is_refused_before_any_work(tmp_path, previous):
    """size, optimize, compare, sensitivity and batch with --out on a run report: exit 2 at once, the run
    report untouched (size used to delete its files)."""
    rep = tmp_path / "rep"
    shutil.copytree(previous("run"), rep)
    before = _tree(rep)
    sweep = tmp_path / "tiny.yaml"
    sweep.write_text(TINY_SWEEP, encoding="utf-8")
    cases = {verb: [*VERBS[verb][0], "--out", str(rep)] for verb in ("size", "optimize", "compare", "sensitivity")}
    cases["batch"] = ["batch", str(sweep), "--out", str(rep)]
    for verb, args in cases.items():
        proc = _cli(args, tmp_path)
        assert proc.returncode == 2, (verb, proc.stderr[-2000:])
        last = _one_paragraph(proc, f"{rep} holds a pipeline report (biped-ocp run / pipeline), written by "
                                    "`biped-ocp run`")
        assert "never replaces another command's output" in last, last
        assert "pipeline:" not in proc.stderr and "OCP final" not in proc.stderr, f"{verb} worked before refusing"
        assert _tree(rep) == before, verb
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep", "tiny.yaml"]


def test_a_folder_of_user_files_is_refused(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("do not delete", encoding="utf-8")
    args, _, _ = VERBS["run"]
    proc = _cli([*args, "--out", str(mine)], tmp_path)
    assert proc.returncode == 2
    _one_paragraph(proc, f"{mine} is not empty and holds no biped-ocp report (1 entry that no biped-ocp command "
                         "wrote: thesis.tex)")
    assert [p.name for p in mine.iterdir()] == ["thesis.tex"]
    (tmp_path / "file.txt").write_text("x", encoding="utf-8")
    proc = _cli([*args, "--out", str(tmp_path / "file.txt")], tmp_path)
    assert proc.returncode == 2
    _one_paragraph(proc, "is a file, not a folder")


def test_run_on_a_batch_folder_is_refused(tmp_path, batch_folder):
    args, _, _ = VERBS["run"]
    before = _tree(batch_folder)
    proc = _cli([*args, "--out", str(batch_folder)], tmp_path)
    assert proc.returncode == 2
    _one_paragraph(proc, "holds a batch sweep folder (biped-ocp batch), written by `biped-ocp batch`")
    assert _tree(batch_folder) == before


# ------------------------------------------------------------------------------------------ the batch store


@pytest.fixture(scope="module")
def batch_folder(tmp_path_factory) -> Path:
    """A finished one-job sweep (its store, results and report)."""
    base = tmp_path_factory.mktemp("batch")
    sweep = base / "tiny.yaml"
    sweep.write_text(TINY_SWEEP, encoding="utf-8")
    proc = _cli(["batch", str(sweep), "--out", str(base / "out")], base)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return base / "out"


def _sweep(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_SWEEP, encoding="utf-8")
    return path


def _damage(db: Path, how: str) -> None:
    data = db.read_bytes()
    if how == "damaged":
        db.write_bytes(data[:4096] + bytes(range(256)) * 16 + data[8192:])
    elif how == "truncated":
        db.write_bytes(data[:len(data) // 2 + 100])
    elif how == "not sqlite":
        db.write_text("id,status\n1,ok\n", encoding="utf-8")
    elif how == "empty with its log":
        db.with_name(db.name + "-wal").write_bytes(data[:4096])
        db.write_bytes(b"")
    else:
        db.unlink()
        con = sqlite3.connect(db)
        if how == "foreign":
            con.execute("CREATE TABLE photos (name TEXT, taken REAL)")
        elif how == "older schema":
            con.execute("CREATE TABLE jobs (id TEXT PRIMARY KEY, sweep TEXT, idx INTEGER, params TEXT)")
            con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)")
        elif how == "newer schema":
            con.execute("CREATE TABLE jobs (id TEXT)")
            con.execute("PRAGMA user_version = 7")
        con.commit()
        con.close()


STORES = {"damaged": "the database is damaged", "truncated": "the database is damaged",
          "not sqlite": "not an SQLite database (a foreign file)",
          "empty with its log": "the file is empty but its write-ahead log batch.sqlite-wal is not",
          "foreign": "an SQLite database of something else (tables ['photos']",
          "older schema": "a store of an older or other schema (its jobs table has no column kind, problem, status",
          "newer schema": "written by a newer biped-ocp (store schema 7"}


@pytest.mark.parametrize("how", list(STORES))
def test_a_bad_store_is_refused_and_left_as_it_was(tmp_path, batch_folder, how):
    out = tmp_path / "out"
    shutil.copytree(batch_folder, out)
    _damage(out / "batch.sqlite", how)
    before = _tree(out)
    proc = _cli(["batch", str(_sweep(tmp_path)), "--out", str(out), "--resume"], tmp_path)
    assert proc.returncode == 2, proc.stderr[-3000:]
    last = _one_paragraph(proc, f"{out / 'batch.sqlite'}: {STORES[how]}")
    assert "the file was not modified" in last and "--out" in last, last
    assert _tree(out) == before, "the store or the folder was changed"
    assert "jobs, " not in proc.stderr, "a job was planned or run"


def test_a_second_driver_of_one_store_is_refused(tmp_path, batch_folder):
    """Driver A stops itself (SIGSTOP) holding the store's lock; driver B is refused; A then finishes."""
    out = tmp_path / "out"
    shutil.copytree(batch_folder, out)
    sweep = _sweep(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["BIPED_OCP_FAULT"] = "store.locked:stop"
    first = subprocess.Popen([sys.executable, "-m", "biped_ocp", "batch", str(sweep), "--out", str(out),
                              "--resume"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             cwd=tmp_path, stdin=subprocess.DEVNULL)
    try:
        _, status = os.waitpid(first.pid, os.WUNTRACED)
        assert os.WIFSTOPPED(status), status
        second = _cli(["batch", str(sweep), "--out", str(out), "--resume"], tmp_path)
        assert second.returncode == 2, second.stderr[-3000:]
        _one_paragraph(second, f"{out / 'batch.sqlite'} is in use by another batch driver")
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err[-3000:]
    assert "1 jobs, 1 already recorded, 0 to run" in err


@pytest.mark.parametrize("resume", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_an_empty_store_is_a_new_one(tmp_path, batch_folder, resume):
    """A 0-byte store (a driver killed as it created the file, before SQLite wrote a page) holds no
    data: the sweep runs into it as into a new store, with or without --resume."""
    out = tmp_path / "out"
    out.mkdir()
    shutil.copy(batch_folder / MARKER, out / MARKER)
    (out / "batch.sqlite").write_bytes(b"")
    proc = _cli(["batch", str(_sweep(tmp_path)), "--out", str(out), *(["--resume"] if resume else [])], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "1 jobs, 0 already recorded, 1 to run" in proc.stderr, proc.stderr[-3000:]
    with sqlite3.connect(out / "batch.sqlite") as con:
        assert con.execute("SELECT status FROM jobs").fetchall() == [("ok",)]


def _stopped_driver(tmp_path: Path, out: Path) -> subprocess.Popen:
    """A driver of ``out``'s store that stopped itself (SIGSTOP) holding the store's lock."""
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["BIPED_OCP_FAULT"] = "store.locked:stop"
    first = subprocess.Popen([sys.executable, "-m", "biped_ocp", "batch", str(_sweep(tmp_path)), "--out", str(out),
                              "--resume"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             cwd=tmp_path, stdin=subprocess.DEVNULL)
    _, status = os.waitpid(first.pid, os.WUNTRACED)
    assert os.WIFSTOPPED(status), status
    return first


def test_a_second_driver_waits_at_most_its_wait(tmp_path, batch_folder):
    """--wait 1 with the store held: the line says for whom it waits, then it is refused (exit 2)."""
    out = tmp_path / "out"
    shutil.copytree(batch_folder, out)
    first = _stopped_driver(tmp_path, out)
    try:
        second = _cli(["batch", str(_sweep(tmp_path)), "--out", str(out), "--resume", "--wait", "1"], tmp_path)
    finally:
        os.kill(first.pid, signal.SIGCONT)
    first.communicate(timeout=300)
    assert second.returncode == 2, second.stderr[-3000:]
    assert f"waiting for the driver holding {out / 'batch.sqlite'} (pid {first.pid}) to finish, at most 1 s" \
        in second.stderr, second.stderr[-3000:]
    _one_paragraph(second, f"{out / 'batch.sqlite'} is in use by another batch driver after waiting 1 s")


def test_a_second_driver_that_waits_runs_what_is_left(tmp_path, batch_folder):
    """--wait 300: the second driver runs once the first has finished, and finds nothing left to run."""
    out = tmp_path / "out"
    shutil.copytree(batch_folder, out)
    first = _stopped_driver(tmp_path, out)
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "BIPED_OCP_FAULT")}
    second = subprocess.Popen([sys.executable, "-m", "biped_ocp", "batch", str(_sweep(tmp_path)), "--out", str(out),
                               "--resume", "--wait", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env, cwd=tmp_path, stdin=subprocess.DEVNULL)
    try:
        line = ""
        while "waiting for the driver" not in line:  # the second driver is blocked on the lock now
            line = second.stderr.readline()
            assert line, "the second driver ended without waiting"
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, err = second.communicate(timeout=300)
    first.communicate(timeout=300)
    assert first.returncode == 0 and second.returncode == 0, err[-3000:]
    assert "1 jobs, 1 already recorded, 0 to run" in err, err[-3000:]


@pytest.mark.parametrize("wait", ["-1", "nan", "1e9"])
def test_a_bad_wait_is_refused(tmp_path, wait):
    proc = _cli(["batch", str(_sweep(tmp_path)), "--out", str(tmp_path / "out"), "--wait", wait], tmp_path)
    assert proc.returncode == 2, proc.stderr[-3000:]
    _one_paragraph(proc, "allowed: 0 to 86400 seconds")
    assert not (tmp_path / "out").exists()


def test_a_failed_write_to_the_store_is_a_message(tmp_path):
    """SQLite's "disk I/O error" while recording a job (a full disk): exit 2, what is kept, no traceback."""
    proc = _cli(["batch", str(_sweep(tmp_path)), "--out", str(tmp_path / "out")], tmp_path,
                fault="store.record:sqlite-io")
    assert proc.returncode == 2, proc.stderr[-3000:]
    last = _one_paragraph(proc, "recording job 0")
    assert "disk I/O error; a full disk?" in last and "--resume" in last, last


@pytest.mark.parametrize("stage, kind", [("begin", "sigint"), ("install", "enospc"),
                                         pytest.param("written", "sigterm", marks=pytest.mark.slow),
                                         pytest.param("install", "efbig", marks=pytest.mark.slow)])
def test_a_fault_while_writing_the_sweep_results(tmp_path, batch_folder, stage, kind):
    """--resume of a finished sweep writes its results again; a fault leaves the previous ones."""
    out = tmp_path / "out"
    shutil.copytree(batch_folder, out)
    db = ("batch.sqlite", "batch.sqlite-wal", "batch.sqlite-shm")
    before = _tree(out, skip=db)
    proc = _cli(["batch", str(_sweep(tmp_path)), "--out", str(out), "--resume"], tmp_path,
                fault=f"batch.{stage}:{kind}")
    code, says = SIGNALS[kind] if kind in SIGNALS else (2, WRITE_ERRORS[kind])
    assert proc.returncode == code, proc.stderr[-3000:]
    _one_paragraph(proc, says)
    assert _tree(out, skip=db) == before
    assert not _staging_left(tmp_path)


# ------------------------------------------------------------------------------------------ batch arguments


@pytest.mark.parametrize("args, says", [
    (["--scheduler", "notaurl"], "--scheduler 'notaurl': not a Dask scheduler address; allowed: tcp://HOST:PORT"),
    (["--workers", "0"], "--workers 0: allowed: 1 or more"),
    (["--workers", "-3"], "--workers -3: allowed: 1 or more"),
])
def test_batch_arguments_are_checked_before_any_job(tmp_path, args, says):
    proc = _cli(["batch", str(_sweep(tmp_path)), "--out", str(tmp_path / "out"), *args], tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr[-3000:]
    _one_paragraph(proc, says)
    assert not (tmp_path / "out" / "batch.sqlite").exists(), "a job ran or the store was made"


def test_a_sweep_too_big_is_refused_before_planning(tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text(f"""\
name: huge
base: {CATALOG_PROBLEM}
job: {{kind: screen, screen_scope: unit}}
axes:
  - {{kind: range, name: duration, field: pipeline.duration_s, start: 0.3, stop: 0.4, num: 100000}}
  - {{kind: range, name: k_knee, field: actuators.joints.knee.stiffness_nm_per_rad, start: 60, stop: 240, num: 100000}}
""", encoding="utf-8")
    proc = _cli(["batch", str(path), "--out", str(tmp_path / "out")], tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "the sweep has 10,000,000,000 designs (duration 100000 x k_knee 100000); allowed: at most 100,000" \
        in proc.stderr, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr


def test_planning_a_big_sweep_shows_progress(tmp_path, monkeypatch):
    from biped_ocp import progress
    from biped_ocp.batch import plan
    from biped_ocp.spec.sweep import load_sweep

    path = tmp_path / "wide.yaml"
    path.write_text(f"""\
name: wide
base: {CATALOG_PROBLEM}
job: {{kind: screen, screen_scope: unit}}
axes:
  - {{kind: range, name: k_knee, field: actuators.joints.knee.stiffness_nm_per_rad, start: 60, stop: 240, num: 20}}
""", encoding="utf-8")
    monkeypatch.setattr(plan, "PLAN_PROGRESS_FROM", 10)
    seen: list[tuple] = []
    progress.set_callback(lambda *event: seen.append(event))
    assert len(plan.plan_jobs(load_sweep(path))) == 20
    assert any("planning biobiped1_hopping_catalog.yaml" in str(e) for e in seen), seen


def test_reports_of_earlier_releases_are_recognized_by_their_own_names():
    """A folder without the marker is an earlier report of a kind when its summary.json says so; its own
    files are the names that kind's writer uses (so another command still refuses it, and the same
    command replaces only those)."""
    from biped_ocp.report.pipeline_report import OWN_FILES as PIPELINE_FILES
    from biped_ocp.report.sensitivity_report import OWN_FILES as SENSITIVITY_FILES
    from biped_ocp.report.staging import LEGACY

    owns = LEGACY["pipeline"][1]
    assert all(owns(n) for n in PIPELINE_FILES) and owns("angles_knee.png") and owns("torque_voltage_hip.png")
    assert not owns("notes.txt") and not owns("sizing")
    assert all(LEGACY["sensitivity"][1](n) for n in SENSITIVITY_FILES)


def test_an_edited_record_never_moves_files_outside_the_folder(tmp_path):
    """A marker whose entries are paths (``../x``) is not taken as a record: the folder is refused."""
    import json

    from biped_ocp.report.staging import MARKER, OutputRefused, StagedReport

    outside = tmp_path / "precious.txt"
    outside.write_text("keep", encoding="utf-8")
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / MARKER).write_text(json.dumps({"format": "biped_ocp.report_owner/1", "kind": "pipeline",
                                          "command": "run", "files": ["../precious.txt"]}), encoding="utf-8")
    with pytest.raises(OutputRefused, match="holds no biped-ocp report"):
        StagedReport(rep, "pipeline")
    assert outside.read_text(encoding="utf-8") == "keep"


def test_the_current_folder_as_output_stages_beside_it(tmp_path, monkeypatch):
    """``--out .``: the staging folder is a sibling of the folder, not inside it."""
    from biped_ocp.report.staging import StagedReport

    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    with StagedReport(".", "ocp") as staged:
        assert staged.folder.parent == tmp_path
        (staged.folder / "index.html").write_text("new", encoding="utf-8")
        staged.commit()
    assert (here / "index.html").read_text(encoding="utf-8") == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["here"]


def test_two_commands_finishing_one_report_take_turns(tmp_path, previous):
    """A stops itself (SIGSTOP) halfway through moving its report in, holding the folder's lock; B
    writes the same report meanwhile (stopped once it is complete, then continued towards the lock) and
    moves it in only after A has finished: one complete report, B's, never a mix; both exit 0."""
    out = tmp_path / "rep"
    shutil.copytree(previous("run"), out)
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    args, _, _ = VERBS["run"]
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    cmd = [sys.executable, "-m", "biped_ocp", *args, "--out", str(out)]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                             env={**env, "BIPED_OCP_FAULT": "pipeline.install:stop"}, stdin=subprocess.DEVNULL)
    try:
        _, status = os.waitpid(first.pid, os.WUNTRACED)
        assert os.WIFSTOPPED(status), status
        second = subprocess.Popen([*cmd, "description=second"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  text=True, cwd=tmp_path, env={**env, "BIPED_OCP_FAULT": "pipeline.written:stop"},
                                  stdin=subprocess.DEVNULL)
        _, status = os.waitpid(second.pid, os.WUNTRACED)  # its report complete in its staging folder
        assert os.WIFSTOPPED(status), status
        os.kill(second.pid, signal.SIGCONT)  # on to the folder's lock, which A holds
    finally:
        os.kill(first.pid, signal.SIGCONT)
    _, err_first = first.communicate(timeout=300)
    _, err_second = second.communicate(timeout=300)
    assert first.returncode == 0, err_first[-3000:]
    assert second.returncode == 0, err_second[-3000:]
    owner = read_owner(out)
    assert owner is not None and all((out / f).is_file() for f in owner.files)
    assert sorted(p.name for p in out.iterdir()) == sorted([*owner.files, MARKER, "notes.txt"])
    assert not _staging_left(tmp_path)
    import json

    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["overrides"][-1] == "description=second", "B moved its report in before A had finished"
