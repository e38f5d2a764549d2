"""The hard wall-time bound of a solve (:mod:`biped_ocp.ocp.backstop`): a call that never returns is ended.

IPOPT checks ``max_wall_time`` between iterations only; an iteration that does not end is made
deterministic with the fault ``ocp.solve:hang`` (:mod:`biped_ocp.faults`): the solver's child
process never goes on, and the parent ends it after the limit plus the grace. No case depends on
timing beyond "longer than the limit".
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biped_ocp.ocp import backstop
from biped_ocp.ocp.backstop import ChildEnded, WallTimeStop, bounded_call
from biped_ocp.ocp.nlp import BACKSTOP_TIMING, PROCESS_ENDED_STATUS, WALL_TIME_STATUS, Nlp

ROOT = Path(__file__).resolve().parents[1]
#: The cheapest OCP of the CLI (one stage of 8 intervals); the fault makes its first solve hang.
OPTIMIZE = ["optimize", str(ROOT / "tests" / "data" / "ocp_band_hopping.yaml"), "ocp.mesh.intervals=8",
            "ocp.continuation=[{max_iter: 300}]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7"]


@pytest.fixture
def quick_grace(monkeypatch):
    monkeypatch.setattr(backstop, "GRACE_MIN_S", 0.2)


def _small_nlp() -> Nlp:
    nlp = Nlp()
    v = nlp.variable("v", (50, 1), guess=0.5)
    nlp.constrain("link", v[:-2] ** 2 + v[1:-1] - v[2:], lb=-0.5, ub=0.5)
    nlp.cost("rosenbrock", ca.sum1(100 * (v[1:] - v[:-1] ** 2) ** 2 + (1 - v[:-1]) ** 2))
    return nlp


def test_a_bounded_call_gives_the_value_and_the_errors_of_the_call():
    assert bounded_call(lambda: np.arange(3.0), 60.0).tolist() == [0.0, 1.0, 2.0]

    def bad():
        raise ValueError("a solver error")

    with pytest.raises(ValueError, match="a solver error"):
        bounded_call(bad, 60.0)
    assert bounded_call(lambda: os.getpid(), None) == os.getpid()  # no limit: in this process
    assert bounded_call(lambda: os.getpid(), 60.0) != os.getpid()  # a limit: in a child


def test_a_call_that_never_returns_is_ended_after_the_limit_and_the_grace(monkeypatch, quick_grace):
    monkeypatch.setenv("BIPED_OCP_FAULT", "ocp.solve:hang")
    t0 = time.monotonic()
    with pytest.raises(WallTimeStop) as stop:
        bounded_call(lambda: 1, 0.3)
    waited = time.monotonic() - t0
    assert 0.5 <= waited < 30.0, waited
    assert stop.value.limit_s == 0.3 and "stopped by the wall-time limit of 0.3 s" in str(stop.value)


def test_a_child_killed_is_an_error_not_a_hang(monkeypatch):
    monkeypatch.setenv("BIPED_OCP_FAULT", "ocp.solve:kill")
    with pytest.raises(ChildEnded, match="ended without an answer"):
        bounded_call(lambda: 1, 60.0)


def test_the_bounded_solve_is_the_solve_here_bit_for_bit(monkeypatch):
    opts = {"ipopt.max_iter": 200, "ipopt.max_wall_time": 60.0}
    forked = _small_nlp().solve(opts)
    monkeypatch.setattr(backstop, "ENABLED", False)
    here = _small_nlp().solve(opts)
    assert forked.success and (forked.status, forked.iterations) == (here.status, here.iterations)
    np.testing.assert_array_equal(forked.w, here.w)
    np.testing.assert_array_equal(forked.lam_g, here.lam_g)
    assert forked.objective == here.objective and BACKSTOP_TIMING not in forked.timing


@pytest.mark.parametrize("fault, status", [("hang", WALL_TIME_STATUS), ("kill", PROCESS_ENDED_STATUS)])
def test_an_ended_solve_is_a_failed_result_at_its_start_point(monkeypatch, quick_grace, fault, status):
    monkeypatch.setenv("BIPED_OCP_FAULT", f"ocp.solve:{fault}")
    nlp = _small_nlp()
    res = nlp.solve({"ipopt.max_iter": 200, "ipopt.max_wall_time": 0.3})
    assert res.status == status and not res.success and np.isnan(res.objective)
    np.testing.assert_array_equal(res.w, np.full(50, 0.5))
    assert (BACKSTOP_TIMING in res.timing) == (fault == "hang")


def _cli(args: list[str], cwd: Path, fault: str, out=subprocess.PIPE, err=subprocess.PIPE) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["BIPED_OCP_FAULT"] = fault
    return subprocess.Popen([sys.executable, "-m", "biped_ocp", *args], stdout=out,
                            stderr=err, text=True, env=env, cwd=cwd, stdin=subprocess.DEVNULL)


def test_optimize_with_a_hanging_iteration_stops_at_the_wall_time_limit(tmp_path):
    """exit 1; the paragraph says the limit stopped it inside an iteration and that it is not reproducible;
    the start's plan stops there (no further stage, no elastic diagnosis)."""
    proc = _cli([*OPTIMIZE, "ocp.solver.max_wall_time_s=1", "--out", str(tmp_path / "ocp")], tmp_path,
                "ocp.solve:hang")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    last = [ln for ln in err.splitlines() if ln.strip()][-1]
    assert "its IPOPT process was ended" in last and "inside an iteration" in last, last
    assert "stopped by the wall-time limit (ocp.solver.max_wall_time_s)" in last and "not reproducible" in last, last
    assert "status failed" in out and out.count("Maximum_WallTime_Exceeded") == 1, out
    assert "OCP final" not in err and "elastic" not in last, err[-3000:]


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_a_signal_during_a_bounded_solve_ends_its_process_too(tmp_path):
    """SIGTERM to optimize while its solver's child hangs: exit 143, and the child is gone. The command's
    output goes to files (a pipe nobody reads while the test waits for the fork could fill and block it)."""
    log = (tmp_path / "stdout.txt").open("w+"), (tmp_path / "stderr.txt").open("w+")
    proc = _cli([*OPTIMIZE, "--out", str(tmp_path / "ocp")], tmp_path, "ocp.solve:hang", *log)
    cmdline = Path(f"/proc/{proc.pid}/cmdline").read_bytes()
    deadline = time.monotonic() + 600
    child = None
    while child is None and time.monotonic() < deadline and proc.poll() is None:
        # the solver's child is a fork of the command (same command line; a compiler is not)
        forks = [c for c in _children(proc.pid) if Path(f"/proc/{c}/cmdline").exists()
                 and Path(f"/proc/{c}/cmdline").read_bytes() == cmdline]
        child = forks[0] if forks else None
        time.sleep(0.05)
    assert child is not None, (f"the solve's child process never started (command exit {proc.poll()}, "
                               f"{time.monotonic() - deadline + 600:.0f} s): " + (tmp_path / "stderr.txt").read_text()[-3000:])
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=120)
    err = (tmp_path / "stderr.txt").read_text()
    assert proc.returncode == 143, err[-3000:]
    assert "terminated (SIGTERM)" in err and "Traceback" not in err, err[-3000:]
    assert not Path(f"/proc/{child}").exists(), "the solver's child outlived the command"


def _gone(pid: int) -> bool:
    """``pid`` ended (gone, or a zombie not yet reaped by its new parent)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except OSError:
        return True


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_the_solvers_process_ends_with_its_parent():
    """A process killed while its bounded call runs (a multi-start worker ended by its pool) takes the call's
    child with it: nobody waits for that solve."""
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["BIPED_OCP_FAULT"] = "ocp.solve:hang"
    code = "from biped_ocp.ocp.backstop import bounded_call; bounded_call(lambda: 1, 600.0)"
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not _children(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.02)
        (child,) = _children(proc.pid)
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 30
    while not _gone(child) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert _gone(child), "the child outlived its parent"
