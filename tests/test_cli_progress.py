"""Progress output: plain lines off a terminal (CI, pipes), silent unless enabled, callbacks see every stage."""

from __future__ import annotations

import io
import re

import pytest

from biped_ocp import progress


@pytest.fixture(autouse=True)
def _off():
    yield
    progress.disable()
    progress.set_callback(None)


def test_silent_by_default(capsys):
    progress.disable()
    with progress.stage("compiling step 3"):
        pass
    progress.note("Solve_Succeeded")
    assert list(progress.track(range(3), "items")) == [0, 1, 2]
    assert capsys.readouterr() == ("", "")


def test_plain_lines_and_callback(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    stream = io.StringIO()  # not a terminal: plain mode
    progress.enable("auto", stream)
    assert progress.mode() == "plain"
    events = []
    progress.set_callback(lambda event, name, dt: events.append((event, name)))
    with progress.stage("compiling step 3"):
        for _ in progress.track(list(range(20)), "figures"):
            pass
    with pytest.raises(ValueError), progress.stage("report"):
        raise ValueError("boom")
    lines = stream.getvalue().splitlines()
    assert all(re.match(r"^\[\s*\d+\.\d s\] ", line) for line in lines), lines
    assert lines[0].endswith("compiling step 3 ...") and "figures: 20 of 20" in lines[-4]
    assert re.search(r"compiling step 3: done in \d+\.\d\d s$", lines[-3]), lines
    assert lines[-1].endswith("report: stopped after 0.0 s (ValueError)"), lines
    assert "\r" not in stream.getvalue()
    assert events[0] == ("start", "compiling step 3") and ("end", "compiling step 3") in events
    assert events[-1] == ("fail", "report")


def test_ci_forces_plain(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setenv("CI", "1")
    progress.enable("auto", Tty())
    assert progress.mode() == "plain"
    monkeypatch.delenv("CI")
    progress.enable("auto", Tty())
    assert progress.mode() == "bar"


def test_a_note_is_one_line_at_the_current_depth():
    stream = io.StringIO()
    progress.enable("plain", stream)
    with progress.stage("OCP final"):
        progress.note("IPOPT running")
    progress.note("  Solve_Succeeded, 12 iterations")
    lines = stream.getvalue().splitlines()
    assert re.match(r"^\[\s*\d+\.\d s\]   IPOPT running$", lines[1]), lines
    assert re.match(r"^\[\s*\d+\.\d s\]   Solve_Succeeded, 12 iterations$", lines[3]), lines


def test_tagged_lines_and_lines_only():
    """A worker's lines carry its job's tag while it runs it; bars become plain lines in a worker."""
    stream = io.StringIO()
    progress.enable("bar", stream)
    progress.lines_only()
    assert progress.mode() == "plain"
    with progress.tagged("start 2 of 4"):
        with progress.stage("OCP final"):
            progress.note("IPOPT running")
    progress.note("untagged")
    lines = stream.getvalue().splitlines()
    assert re.match(r"^\[\s*\d+\.\d s\] start 2 of 4 \| OCP final \.\.\.$", lines[0]), lines
    assert re.match(r"^\[\s*\d+\.\d s\] start 2 of 4 \|   IPOPT running$", lines[1]), lines
    assert re.match(r"^\[\s*\d+\.\d s\] untagged$", lines[3]), lines
    progress.disable()
    progress.lines_only()
    assert progress.mode() == "off"


def test_compilation_says_what_and_how_long(tmp_path, monkeypatch):
    """A library not in the compile cache: one line naming the function, its size and an estimate; its
    time is counted apart (BuildCache.compile_s) and kept for the next estimate; a cached one is silent."""
    import casadi as ca

    from biped_ocp.model.cache import BuildCache
    from biped_ocp.pipeline import compiled

    if compiled.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("BIPED_OCP_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 3)
    fun = ca.Function("elastic_robot", [x], [ca.sin(x) * ca.sumsqr(x)])
    stream = io.StringIO()
    progress.enable("plain", stream)
    cache = BuildCache()
    compiled.compiled_function(fun, cache)
    text = stream.getvalue()
    assert re.search(r"compiling the step-3 simulator \(elastic robot\) to C \(0\.\d MB, not in the compile cache: "
                     r"a model or motion not run before; about \d+ s\) \.\.\.", text), text
    assert "done in" in text and cache.compile_s > 0
    times = compiled._timings()
    assert times["elastic_robot"]["seconds"] > 0
    rate = times["elastic_robot"]["seconds"] / times["elastic_robot"]["megabytes"]
    assert compiled.estimate_s("elastic_robot", 2_000_000) == pytest.approx(2 * rate)
    stream.truncate(0)
    again = BuildCache()
    compiled.compiled_function(fun, again)
    assert "compiling" not in stream.getvalue() and again.compile_s == 0.0


def test_long_integration_reports_its_progress(monkeypatch):
    import casadi as ca
    import numpy as np

    from biped_ocp.pipeline import integrate
    from biped_ocp.spec.problem import Integrator

    monkeypatch.setenv("BIPED_OCP_NO_COMPILE", "1")
    monkeypatch.setattr(integrate, "HEARTBEAT_S", 0.01)
    stream = io.StringIO()
    progress.enable("plain", stream)
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    fast = ca.vertcat(1000 * x[1], -1000 * x[0])  # about 480 periods at tight tolerances: some 0.3 s of work
    sim = integrate.Simulator(x, t, fast, Integrator(rtol=1e-10, atol=1e-12), 1e-3, 3000, name="elastic_robot")
    res = sim.run(np.array([1.0, 0.0]), np.arange(3001) * 1e-3)
    assert res.stats.success
    assert re.search(r"integrating with the step-3 simulator \(elastic robot\): t = \d\.\d{3} of 3\.000 s",
                     stream.getvalue()), stream.getvalue()


def test_pipeline_timing_separates_compilation_from_integration():
    from biped_ocp.results import RunMetadata, StepStats
    from biped_ocp.results.trajectory import PipelineResult

    meta = RunMetadata(problem="p", actuated=(), groups=(), feet=(), mass_kg=1.0, supply_voltage_v=24.0,
                       duration_s=1.0, wall_time_s=52.99, compile_time_s=50.0)
    result = PipelineResult("p", "ok", None, None, None, None, {"stiff": StepStats(0.1), "elastic": StepStats(0.18)}, meta)
    assert result.timing() == pytest.approx({"total": 52.99, "compiling": 50.0, "integrating": 0.28, "rest": 2.71})
    assert result.timing_text() == "pipeline 52.99 s: compiling 50.00 s, integrating 0.28 s, other 2.71 s"


def test_waiting_for_another_compilation_is_said(tmp_path):
    import fcntl

    from biped_ocp.pipeline import compiled

    lock = tmp_path / "x.lock"
    stream = io.StringIO()
    progress.enable("plain", stream)
    with open(lock, "a+b") as other:
        fcntl.flock(other.fileno(), fcntl.LOCK_EX)  # another process compiling (an open file description of its own)
        import threading

        release = threading.Timer(0.2, lambda: fcntl.flock(other.fileno(), fcntl.LOCK_UN))
        release.start()
        with compiled._compile_lock(lock, "the step-3 simulator (elastic robot)"):
            pass
        release.join()
    assert "waiting for another process compiling the step-3 simulator (elastic robot) ..." in stream.getvalue()
    stream.truncate(0)
    stream.seek(0)
    with compiled._compile_lock(lock, "x"):  # free: no line
        pass
    assert "waiting" not in stream.getvalue()
