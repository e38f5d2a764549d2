"""SIGINT and SIGTERM in a real ``biped-ocp run`` process, during the simulation and during report writing.

Each case starts from an earlier, complete report in the output folder and checks: the exit code
(130 for SIGINT, 143 for SIGTERM), one line on stderr saying so, no traceback, the earlier report
byte for byte as it was, and no temporary folder left beside it. The moment is taken from the
command's own progress lines on stderr (plain lines, as on any pipe): "pipeline: ..." starts the
simulation; "report: ..." starts the wait for the figures, which the worker processes are still
drawing (the GIFs take the longest, so the runs with the animation are interrupted there).
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"


def _tree(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def previous_report(tmp_path_factory) -> Path:
    """A complete report written by a first, uninterrupted run."""
    base = tmp_path_factory.mktemp("previous")
    out = base / "rep"
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "run", str(HOPPING), "--out", str(out),
                           "--no-animation"], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (out / "sizing").mkdir()
    (out / "sizing" / "index.html").write_text("another command's output", encoding="utf-8")
    return out


def _interrupt(tmp_path: Path, previous: Path, signum: int, when: str, animation: bool):
    import shutil

    out = tmp_path / "rep"
    shutil.copytree(previous, out)
    before = _tree(out)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    cmd = [sys.executable, "-m", "biped_ocp", "run", str(HOPPING), "--out", str(out),
           "--animation" if animation else "--no-animation"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    seen = []
    deadline = time.monotonic() + 600
    sent = False
    assert proc.stderr is not None
    for line in proc.stderr:
        seen.append(line)
        if when in line and line.rstrip().endswith("..."):
            proc.send_signal(signum)
            sent = True
            break
        assert time.monotonic() < deadline, "".join(seen)
    assert sent, f"never saw {when!r}:\n{''.join(seen)}"
    stdout, rest = proc.communicate(timeout=120)
    stderr = "".join(seen) + rest
    return proc.returncode, stdout, stderr, out, before


CASES = [
    (signal.SIGINT, "pipeline: ", False, 130, "interrupted (Ctrl-C)"),
    (signal.SIGTERM, "pipeline: ", False, 143, "terminated (SIGTERM)"),
    (signal.SIGINT, "report: ", True, 130, "interrupted (Ctrl-C)"),
    (signal.SIGTERM, "report: ", True, 143, "terminated (SIGTERM)"),
]


@pytest.mark.parametrize("signum, when, animation, code, message", CASES,
                         ids=["sigint-simulation", "sigterm-simulation", "sigint-report", "sigterm-report"])
def test_signal_leaves_previous_report(tmp_path, previous_report, signum, when, animation, code, message):
    rc, stdout, stderr, out, before = _interrupt(tmp_path, previous_report, signum, when, animation)
    assert rc == code, f"exit {rc}, expected {code}\n{stderr[-3000:]}"
    last = [line for line in stderr.splitlines() if line.strip()][-1]
    assert message in last, last
    assert "Traceback" not in stderr, stderr[-3000:]
    assert _tree(out) == before, "the earlier report was changed"
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.name != "rep")
    assert not leftovers, f"left beside the report: {leftovers}"


RUNNING_OCP = ROOT / "problems" / "ocp_running.yaml"


@pytest.mark.parametrize(("signum", "code", "says"), [(signal.SIGINT, 130, "interrupted (Ctrl-C)"),
                                                      (signal.SIGTERM, 143, "terminated (SIGTERM)")])
def test_signal_during_an_ipopt_solve_stops_the_optimization(tmp_path, signum, code, says):
    """A signal while IPOPT runs (CasADi catches it in compiled code and returns a status) stops
    `biped-ocp optimize` with the signal's exit code and one line, instead of going on with the next
    continuation stage; no report is written."""
    out = tmp_path / "ocp"
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    cmd = [sys.executable, "-m", "biped_ocp", "optimize", str(RUNNING_OCP), "ocp.mesh.intervals=30",
           "ocp.resimulation.closed_loop_cycles=0", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if "OCP continuation 1" in line and line.rstrip().endswith("..."):
            break
    time.sleep(8.0)  # past the derivative generation (about 5 s here), inside IPOPT's iterations
    proc.send_signal(signum)
    _, rest = proc.communicate(timeout=120)
    stderr = "".join(seen) + rest
    assert proc.returncode == code, stderr
    assert says in stderr and "Traceback" not in stderr, stderr
    assert "OCP final" not in stderr, stderr
    assert not (out / "summary.json").exists()
