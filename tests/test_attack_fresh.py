"""A second attack of a new user's inputs, and the cases an earlier attack left open.

Each case is what a user typed or had on disk; each used to be accepted silently, answered
misleadingly, traceback or hang, and now gets exit 2 (or a drawing) and a message that names the
value and what is allowed, before any work. The commands run in this process (``main``), except
where the fault or the file system needs a process of its own.
"""

from __future__ import annotations

import dataclasses
import os
import sqlite3
import time
from pathlib import Path

import pytest

from biped_ocp import api
from biped_ocp.cli.main import blank_argument, main

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
HOPPING = str(PROBLEMS / "biobiped1_hopping.yaml")
CATALOG_HOPPING = str(PROBLEMS / "biobiped1_hopping_catalog.yaml")
OCP = str(PROBLEMS / "ocp_hopping.yaml")
SWEEP = str(PROBLEMS / "sweeps" / "hopping_units_pipeline.yaml")
UNIT = "310007+166940@hip=3,knee=3,ankle=3"

#: Every verb that writes a report, with the arguments before ``--out``.
VERBS = {
    "run": ["run", HOPPING],
    "pipeline": ["pipeline", HOPPING],
    "size": ["size", HOPPING],
    "compare": ["compare", HOPPING, UNIT],
    "sensitivity": ["sensitivity", HOPPING],
    "optimize": ["optimize", OCP],
    "batch": ["batch", SWEEP],
}
#: What a verb prints once it has started its work (none of it may appear before a refusal).
WORK = ("building the model", "pipeline step", "demands:", "screened", "OCP continuation", "jobs, ")


def _main(argv: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err, err
    return exc.value.code, out, err


def _last(err: str) -> str:
    return [ln for ln in err.splitlines() if ln.strip()][-1]


# ------------------------------------------------------------------------------------ output paths


@pytest.mark.parametrize("verb", sorted(VERBS))
@pytest.mark.parametrize("blank", ["", "  "])
def test_a_blank_out_is_refused_before_any_work(verb, blank, tmp_path, monkeypatch, capsys):
    """``--out ""`` meant the current folder: ``run`` wrote its report there."""
    monkeypatch.chdir(tmp_path)
    code, out, err = _main([*VERBS[verb], "--out", blank], capsys)
    assert code == 2, err
    assert _last(err) == (f"error: --out {blank!r}: an empty value; allowed: a value that is not blank (an empty "
                          "path would mean the current folder); or leave --out out")
    assert not any(w in out + err for w in WORK), out + err
    assert not list(tmp_path.iterdir()), "something was written into the current folder"


@pytest.mark.parametrize("argv, says", [
    (["run", ""], "argument 2 (''): an empty value"),
    (["run", HOPPING, "--out="], "--out '': an empty value"),
    (["model", HOPPING, "--urdf", ""], "--urdf '': an empty value"),
    (["schema", "problem", "--out", " "], "--out ' ': an empty value"),
    (["batch", SWEEP, "--scheduler", ""], "--scheduler '': an empty value"),
])
def test_any_blank_argument_is_refused(argv, says, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, _, err = _main(argv, capsys)
    assert code == 2 and says in _last(err), err


def test_blank_argument_leaves_flags_and_values_alone():
    assert blank_argument(["run", "p.yaml", "--no-animation", "--out", "x", "a.b=c"]) is None
    assert blank_argument(["run", "p.yaml", "--out=x"]) is None


@pytest.mark.parametrize("verb", sorted(VERBS))
@pytest.mark.parametrize("under", [False, True])
def test_an_out_that_is_a_file_or_under_one_is_refused_before_any_work(verb, under, tmp_path, capsys):
    """``size --out <file>`` screened for 89 s before failing; ``--out <file>/sub`` ran the whole
    command and then failed with "file exists"."""
    afile = tmp_path / "notes.txt"
    afile.write_text("the user's notes", encoding="utf-8")
    target = afile / "sub" / "report" if under else afile
    t0 = time.perf_counter()
    code, out, err = _main([*VERBS[verb], "--out", str(target)], capsys)
    assert code == 2, err
    says = f"cannot be made: {afile} is a file, not a folder" if under else f"{afile} is a file, not a folder"
    assert says in _last(err) and "choose another output folder (--out)" in _last(err), err
    assert not any(w in out + err for w in WORK), out + err
    assert afile.read_text(encoding="utf-8") == "the user's notes"
    assert time.perf_counter() - t0 < 30.0


# ------------------------------------------------------------------------------------ paths of unknown users


def test_a_sweep_base_of_an_unknown_user_is_a_message(tmp_path, capsys):
    """``base: ~unknownuser/x.yaml`` raised RuntimeError (Could not determine home directory)."""
    sweep = tmp_path / "s.yaml"
    sweep.write_text("name: s\nbase: ~unknownuser_of_biped_ocp/x.yaml\njob: {kind: screen}\naxes:\n"
                     "  - {kind: values, name: d, field: pipeline.duration_s, values: [0.32]}\n", encoding="utf-8")
    code, _, err = _main(["batch", str(sweep), "--out", str(tmp_path / "out")], capsys)
    assert code == 2, err
    assert "s.yaml:2: base: value '~unknownuser_of_biped_ocp/x.yaml': problem file not found at" in _last(err), err


def test_a_catalog_of_an_unknown_user_is_a_message(capsys):
    """``actuators.catalog=~nouser/c`` raised RuntimeError in the model's checks."""
    code, _, err = _main(["model", CATALOG_HOPPING, "actuators.catalog=~unknownuser_of_biped_ocp/c"], capsys)
    assert code == 2, err
    assert "catalog directory" in err and "~unknownuser_of_biped_ocp/c does not exist" in err, err


# ------------------------------------------------------------------------------------ the filmstrip


@pytest.fixture(scope="module")
def short_run():
    loaded = api.load(HOPPING, ["pipeline.duration_s=0.32"])
    return api.simulate(loaded, api.model(loaded))


def _shifted(result, dz: float):
    e = result.elastic
    elastic = dataclasses.replace(e, signals={**e.signals, "skeleton_z": e.signals["skeleton_z"] + dz})
    return dataclasses.replace(result, elastic=elastic)


@pytest.mark.parametrize("dz", [-2.0, -1270.0, float("nan")])
def test_the_filmstrip_of_a_robot_in_the_ground_is_drawn(short_run, tmp_path, dz):
    """A robot wholly below -0.19 m (an implausible run's soft ground) raised in the filmstrip;
    non-finite positions get a figure that says why it shows no robot."""
    from PIL import Image

    from biped_ocp.report.stick import filmstrip_figure

    path = filmstrip_figure(_shifted(short_run, dz), tmp_path / "filmstrip.png")
    with Image.open(path) as img:
        assert img.size[0] > 100 and img.size[1] > 50


# ------------------------------------------------------------------------------------ overrides and YAML


def test_the_same_field_twice_is_refused(capsys):
    """``hip.lever_ratio=3 hip.lever_ratio=4`` silently took the last."""
    code, _, err = _main(["model", HOPPING, "actuators.joints.hip.lever_ratio=3",
                          "actuators.joints.hip.lever_ratio=4"], capsys)
    assert code == 2, err
    assert ("command-line override 'actuators.joints.hip.lever_ratio=4': actuators.joints.hip.lever_ratio is set "
            "twice (also by 'actuators.joints.hip.lever_ratio=3'); allowed: each field once") in err, err


@pytest.mark.parametrize("value", ["1_0", "1_000.5", "-2_5e-1"])
def test_a_number_with_underscores_is_refused_in_an_override(value, capsys):
    """YAML reads ``1_0`` as 10: ``pipeline.duration_s=1_0`` ran for 10 s."""
    code, _, err = _main(["model", HOPPING, f"pipeline.duration_s={value}"], capsys)
    assert code == 2, err
    assert f"value '{value}': a number with '_' in it (YAML reads 1_0 as 10)" in _last(err), err


def test_a_number_with_underscores_is_refused_in_a_file(tmp_path, capsys):
    text = Path(HOPPING).read_text(encoding="utf-8").replace("robot: robots/", f"robot: {PROBLEMS}/robots/")
    lines = text.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.strip().startswith("duration_s:"))
    lines[k] = lines[k].split(":")[0] + ": 1_0"
    path = tmp_path / "p.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    code, _, err = _main(["validate", str(path)], capsys)
    assert code == 2, err
    assert f"{path}:{k + 1}: value '1_0': a number with '_' in it" in err, err


def test_a_quoted_underscore_string_is_still_a_string():
    loaded = api.load(HOPPING, ["description='run_1_0'"])
    assert loaded.problem.description == "run_1_0"


# ------------------------------------------------------------------------------------ compare


def test_compare_names_only_the_groups_that_are_wrong(capsys):
    """An extra group said "none for -"."""
    code, _, err = _main(["compare", HOPPING, "310007+166940@hip=3,knee=3,ankle=3,elbow=2"], capsys)
    assert code == 2, err
    assert _last(err) == ("error: unit 310007+166940: n_p for elbow that the robot lacks; allowed: one n_p for each of "
                          "hip, knee, ankle"), err
    code, _, err = _main(["compare", HOPPING, "310007+166940@hip=3"], capsys)
    assert code == 2 and _last(err).endswith("n_p for each of hip, knee, ankle") and "none for knee, ankle" in err


# ------------------------------------------------------------------------------------ batch


def _sweep(tmp_path: Path, body: str, job: str = "{kind: screen, screen_scope: unit}") -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(f"name: s\nbase: {CATALOG_HOPPING}\njob: {job}\n{body}", encoding="utf-8")
    return path


ONE_AXIS = "axes:\n  - {kind: values, name: d, field: pipeline.duration_s, values: [0.32]}\n"


@pytest.mark.parametrize("timeout", ["inf", "1e300", "604801"])
def test_a_batch_timeout_beyond_a_week_is_refused(timeout, tmp_path, capsys):
    """``--timeout inf`` failed every one of 516 jobs with "OverflowError: timestamp out of range"."""
    code, _, err = _main(["batch", str(_sweep(tmp_path, ONE_AXIS)), "--timeout", timeout, "--out",
                          str(tmp_path / "out")], capsys)
    assert code == 2, err
    assert "allowed: a number of seconds > 0 and <= 604800 (a week)" in _last(err), err
    assert not (tmp_path / "out").exists()


def test_a_sweep_job_timeout_beyond_a_week_is_refused(tmp_path, capsys):
    path = _sweep(tmp_path, ONE_AXIS, "{kind: screen, screen_scope: unit, timeout_s: 1.0e300}")
    code, _, err = _main(["batch", str(path), "--out", str(tmp_path / "out")], capsys)
    assert code == 2, err
    assert "job.timeout_s: value 1e+300: allowed: a finite number <= 604800.0 s" in _last(err), err


def test_two_axes_on_one_field_are_refused(tmp_path, capsys):
    """Two axes on pipeline.duration_s: the later silently won in every design."""
    path = _sweep(tmp_path, "axes:\n  - {kind: values, name: a, field: pipeline.duration_s, values: [0.32]}\n"
                            "  - {kind: values, name: b, field: pipeline.duration_s, values: [0.64]}\n")
    code, _, err = _main(["batch", str(path), "--out", str(tmp_path / "out")], capsys)
    assert code == 2, err
    assert (f"{path}:6: axes[1] (b) sets pipeline.duration_s, which axes[0] (a) sets too; allowed: each field on "
            "one axis") in _last(err), err
    assert not (tmp_path / "out" / "batch.sqlite").exists()


def _store_folder(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / ".biped-ocp-report.json").write_text(
        '{"format": "biped_ocp.report_owner/1", "kind": "batch", "command": "batch", "files": ["batch.sqlite"]}',
        encoding="utf-8")
    return out


@pytest.mark.parametrize("kind, says", [("fifo", "a named pipe (FIFO)"), ("folder", "a folder"),
                                        ("device", "a device")])
def test_a_store_that_is_no_regular_file_is_refused(kind, says, tmp_path, capsys):
    """A named pipe as batch.sqlite hung the driver for ever (opening it waits for a writer)."""
    out = _store_folder(tmp_path)
    db = out / "batch.sqlite"
    if kind == "fifo":
        os.mkfifo(db)
    elif kind == "folder":
        db.mkdir()
    else:
        db.symlink_to(os.devnull)
    for resume in ([], ["--resume"]):
        code, _, err = _main(["batch", str(_sweep(tmp_path, ONE_AXIS)), "--out", str(out), *resume], capsys)
        assert code == 2, err
        assert f"{db}: {says}, not a batch store file: the file was not modified" in _last(err), err


def test_an_empty_store_beside_its_log_is_not_opened(tmp_path, capsys):
    out = _store_folder(tmp_path)
    (out / "batch.sqlite").write_bytes(b"")
    (out / "batch.sqlite-wal").write_bytes(b"\x37\x7f\x06\x82" + bytes(60))
    code, _, err = _main(["batch", str(_sweep(tmp_path, ONE_AXIS)), "--out", str(out), "--resume"], capsys)
    assert code == 2, err
    assert "the file is empty but its write-ahead log batch.sqlite-wal is not" in _last(err), err
    assert (out / "batch.sqlite").stat().st_size == 0


def test_an_empty_store_opens_as_a_new_one_through_the_api(tmp_path):
    from biped_ocp.batch.store import Store

    db = tmp_path / "batch.sqlite"
    db.write_bytes(b"")
    with Store(db) as store:
        assert store.statuses() == {}
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] >= 1
    assert db.stat().st_size > 0


# ------------------------------------------------------------------------------------ round two


def test_one_unit_twice_is_refused_before_simulating(capsys):
    code, out, err = _main(["compare", HOPPING, UNIT, UNIT], capsys)
    assert code == 2, err
    assert _last(err) == f"error: unit {UNIT!r} is given twice; allowed: each unit (motor, gearhead and n_p) once"
    assert "pipeline step" not in out + err


@pytest.mark.parametrize("verb", ["model", "schema"])
def test_a_file_that_is_not_ours_is_not_replaced(verb, tmp_path, capsys):
    """``model --urdf my_problem.yaml`` and ``schema problem --out my_problem.yaml`` replaced the user's file."""
    mine = tmp_path / "my_problem.yaml"
    mine.write_text(Path(HOPPING).read_text(encoding="utf-8"), encoding="utf-8")
    before = mine.read_bytes()
    argv = ["model", HOPPING, "--urdf", str(mine)] if verb == "model" else ["schema", "problem", "--out", str(mine)]
    code, _, err = _main(argv, capsys)
    assert code == 2, err
    what = "a URDF (no <robot> element at its start)" if verb == "model" else "a JSON Schema"
    assert f"{mine} exists and is not {what}; biped-ocp never replaces a file it did not write" in _last(err), err
    assert mine.read_bytes() == before


def test_an_earlier_export_is_replaced(tmp_path, capsys):
    target = tmp_path / "robot.urdf"
    for _ in range(2):
        code, out, err = _main(["model", str(PROBLEMS / "one_leg_hopping.yaml"), "--urdf", str(target)], capsys)
        assert code == 0, err
    assert target.read_text(encoding="utf-8").lstrip().startswith("<?xml")


def test_a_negative_worker_count_is_refused(monkeypatch):
    from biped_ocp import workers
    from biped_ocp.errors import UserError

    monkeypatch.setenv("BIPED_OCP_START_WORKERS", "-4")
    with pytest.raises(UserError, match="BIPED_OCP_START_WORKERS='-4': allowed: a whole number of worker processes "
                                        ">= 0"):
        workers.worker_count(3, "BIPED_OCP_START_WORKERS")


def test_a_cache_that_is_a_file_falls_back_with_a_warning(tmp_path, monkeypatch):
    """``BIPED_OCP_CACHE=<a file>``: ``run`` exited 2 ("File exists"); the README says it falls back, with one
    warning per process (it was one per function: tens for a model)."""
    import casadi as ca

    from biped_ocp.model.cache import BuildCache
    from biped_ocp.pipeline import compiled

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    cache_file = tmp_path / "cache"
    cache_file.write_text("not a folder", encoding="utf-8")
    monkeypatch.setenv("BIPED_OCP_CACHE", str(cache_file))
    monkeypatch.setattr(compiled, "_FAILURE_WARNED", [], raising=False)  # warned once per process: maybe already
    x = ca.SX.sym("x")
    fun = ca.Function("attack_square", [x], [x * x])
    with pytest.warns(RuntimeWarning, match="the cache folder cannot be used: File exists"):
        out = compiled.compiled_function(fun, BuildCache())
    assert out is fun and float(out(3.0)) == 9.0
    # the next functions (of another model, with a cache of its own) fall back without another warning
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        others = [compiled.compiled_function(ca.Function(f"attack_cube_{k}", [x], [x ** 3]), BuildCache())
                  for k in range(3)]
    assert [float(f(2.0)) for f in others] == [8.0] * 3
    assert not [w for w in caught if "failed" in str(w.message)], [str(w.message) for w in caught]


def test_a_bounded_call_outside_the_main_thread_runs_here():
    """A Dask worker's job runs in a thread: no fork there (the project's rule), the call runs in-process."""
    import threading

    from biped_ocp.ocp.backstop import bounded_call

    seen = []
    t = threading.Thread(target=lambda: seen.append(bounded_call(os.getpid, 60.0)))
    t.start()
    t.join(60)
    assert seen == [os.getpid()]


def test_a_store_of_another_sweep_is_not_resumed(tmp_path, capsys):
    """``--resume`` into another sweep's folder ran its job into that store, renamed the store's sweep and
    replaced the other sweep's results table and report."""
    from biped_ocp.batch.store import Store

    out = _store_folder(tmp_path)
    db = out / "batch.sqlite"
    with Store(db) as store:
        store.set_meta(sweep="hopping_units_pipeline", file=SWEEP, description="", jobs=516)
    before = db.read_bytes()
    code, _, err = _main(["batch", str(_sweep(tmp_path, ONE_AXIS)), "--out", str(out), "--resume"], capsys)
    assert code == 2, err
    assert _last(err) == (f"error: {db} holds the sweep 'hopping_units_pipeline' (from {SWEEP}), not 's': the file "
                          "was not modified; resume that sweep with its own file, or run this one into another folder "
                          "(--out)"), err
    assert db.read_bytes() == before and "jobs, " not in err


def test_a_dangling_link_as_the_store_is_refused_and_nothing_is_created(tmp_path, capsys):
    """batch.sqlite a symbolic link to a file that does not exist: the store was created at the link's
    target, silently (a moved store would then be resumed as an empty new one elsewhere)."""
    out = _store_folder(tmp_path)
    target = tmp_path / "moved" / "batch.sqlite"
    target.parent.mkdir()
    db = out / "batch.sqlite"
    db.symlink_to(target)
    for resume in ([], ["--resume"]):
        code, _, err = _main(["batch", str(_sweep(tmp_path, ONE_AXIS)), "--out", str(out), *resume], capsys)
        assert code == 2, err
        assert f"{db}: a symbolic link to {target}, which does not exist" in _last(err), err
    assert not target.exists() and db.is_symlink()


def test_a_full_disk_under_the_store_of_optima_is_said_in_one_paragraph(tmp_path, monkeypatch):
    """Storing an optimum on a full disk returned None without a word and left the temporary .npz cut
    short in the store; the warning now names the folder, the reason and BIPED_OCP_OPTIMA."""
    import errno
    import types

    import numpy as np

    from biped_ocp import api
    from biped_ocp.ocp import store as store_module

    loaded = api.load(ROOT / "problems" / "ocp_hopping.yaml")
    res = types.SimpleNamespace(values={"x": np.ones((3, 2))}, objective=1.0, status="Solve_Succeeded")
    root = tmp_path / "optima"

    def full(file, **arrays):
        file.write(b"PK\x03\x04 half an archive")
        raise OSError(errno.ENOSPC, "No space left on device", str(file.name))

    with monkeypatch.context() as m, pytest.warns(RuntimeWarning) as caught:
        m.setattr(store_module.np, "savez", full)
        assert store_module.OptimumStore(root).put(loaded, res) is None
    text = str(caught[0].message)
    assert text.startswith(f"the store of optima {root} cannot be written: no space left on device ("), text
    assert "BIPED_OCP_OPTIMA" in text and "the result of this solve is not affected" in text and "\n" not in text
    assert list(root.iterdir()) == [], "a partial file was left in the store"
    assert store_module.OptimumStore(root).put(loaded, res) is not None  # with space, it is stored
