"""The two verdicts, checked in real ``biped-ocp run`` processes (issue 12).

* a start 0.5 m inside the ground, and integrator tolerances of 0.5: the simulation is
  IMPLAUSIBLE (exit 1, one paragraph naming the failed checks; the reproduction table says "not
  comparable");
* a knee motor of 20 ohm (instead of 0.611: at 24 V it can give 1.2 A, about 6 N m at the joint,
  against the ~50 N m the crouching knee needs): the design is INFEASIBLE (tracking lost, knee at
  the voltage limit three quarters of the time) while the simulation is plausible: exit 0, exit 3
  with ``--require-feasible``; the report's top says why.

The thresholds are the defaults of :mod:`biped_ocp.spec.checks_schema`; the figures each case
produces (measured when the checks were written) are far from them: penetration 500 mm vs 6.3 mm
allowed, GRF change of the tolerance re-run 116 BW vs 0.25 BW, knee RMS tracking error 12.6 deg vs
10 deg and 75 % of the time at the voltage limit vs 20 %.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ruamel.yaml import YAML

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"


def _run(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    return subprocess.run([sys.executable, "-m", "biped_ocp", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=timeout)


def _summary(folder: Path) -> dict:
    def bad(c):
        raise ValueError(f"non-finite JSON constant {c}")

    return json.loads((folder / "summary.json").read_text(encoding="utf-8"), parse_constant=bad)


def _top(folder: Path) -> str:
    """The page from its start to the key figures: what the reader sees first."""
    text = (folder / "index.html").read_text(encoding="utf-8")
    return text[:text.index('id="summary"')]


def weak_knee_problem(folder: Path, resistance_ohm: float = 20.0) -> Path:
    """The hopping problem with its own knee motor of ``resistance_ohm`` (the other joints unchanged)."""
    yaml = YAML(typ="rt")
    data = yaml.load(HOPPING.read_text(encoding="utf-8"))
    motor = dict(data["actuators"]["joints"]["knee"]["motor"])  # a copy: the file shares one motor by anchor
    motor["name"] = f"weak knee motor ({resistance_ohm:g} ohm)"
    motor["resistance_ohm"] = float(resistance_ohm)
    data["actuators"]["joints"]["knee"]["motor"] = motor
    data["robot"] = str((HOPPING.parent / data["robot"]).resolve())
    buf = io.StringIO()
    YAML().dump(data, buf)
    path = folder / "weak_knee.yaml"
    path.write_text(buf.getvalue(), encoding="utf-8")
    return path


@pytest.mark.parametrize("override, failed_check", [
    ("motion.initial_clearance_m=-0.5", "ground_penetration"),
    ("pipeline.integrator.rtol=0.5", "tolerance_grf"),
])
def test_implausible_simulation_exits_1(tmp_path, override, failed_check):
    out = tmp_path / "rep"
    proc = _run(["run", str(HOPPING), override, "--out", str(out), "--no-animation"], tmp_path)
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "implausible" in errors[0] and failed_check in errors[0], proc.stderr[-2000:]
    assert "NOT A RESULT: simulation IMPLAUSIBLE" in proc.stdout
    s = _summary(out)
    assert s["status"] == "implausible" and s["design"] == "not assessed" and s["solver_status"] == "ok"
    failed = {c["name"] for c in s["verdicts"]["plausibility"] if c["passed"] is False}
    assert failed_check in failed, failed
    top = _top(out)
    assert "NOT A RESULT" in top and failed_check in top and "IMPLAUSIBLE" in top
    page = (out / "index.html").read_text(encoding="utf-8")
    repro = page[page.index('id="reproduction-body"'):page.index('id="figures"')]
    assert "not comparable" in repro and "agrees" not in repro.replace("not comparable", "")


@pytest.fixture(scope="module")
def weak_knee(tmp_path_factory):
    folder = tmp_path_factory.mktemp("weak")
    return weak_knee_problem(folder), folder


def test_weak_knee_is_infeasible_exit_0(weak_knee):
    problem, folder = weak_knee
    out = folder / "rep0"
    proc = _run(["run", str(problem), "--out", str(out), "--no-animation"], folder)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "design verdict: INFEASIBLE" in proc.stdout
    assert "simulation status: OK" in proc.stdout
    s = _summary(out)
    assert s["status"] == "ok" and s["design"] == "infeasible"
    failed = {c["name"]: c for c in s["verdicts"]["design_checks"] if c["passed"] is False}
    assert {"tracking_error", "supply_voltage"} <= set(failed), failed
    assert failed["tracking_error"]["where"].startswith("knee"), failed["tracking_error"]
    assert failed["tracking_error"]["value"] > failed["tracking_error"]["threshold"]
    knee = next(j for j in s["verdicts"]["joints"] if j["joint"] == "knee_r")
    assert knee["at_voltage_limit"] and knee["time_at_voltage_limit_pct"] > 50, knee
    top = _top(out)
    assert "design INFEASIBLE" in top and "tracking_error" in top and "knee_r" in top
    assert top.index("design INFEASIBLE") < top.index("Simulation status"), "the design verdict comes first"


def test_weak_knee_require_feasible_exits_3(weak_knee):
    problem, folder = weak_knee
    out = folder / "rep3"
    proc = _run(["run", str(problem), "--out", str(out), "--no-animation", "--require-feasible"], folder)
    assert proc.returncode == 3, proc.stdout[-2000:] + proc.stderr[-2000:]
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "--require-feasible" in errors[0] and "tracking_error" in errors[0], errors
    assert (out / "index.html").is_file(), "an infeasible design is a result: its report is written"


def test_a_tiny_margin_is_printed_with_its_digits_and_a_held_one_with_its_allowance():
    """An optimum held within the allowance between its collocation points has a margin of about -1.7e-5:
    printed to three decimals it read "-0.000" beside FEASIBLE."""
    import math

    from biped_ocp.ocp.judge import BETWEEN_POINTS_ALLOWANCE, verdict_margin
    from biped_ocp.results import DesignVerdict, margin_text

    assert margin_text(0.105) == "+0.105" and margin_text(-0.079) == "-0.079" and margin_text(0.0) == "+0.000"
    assert margin_text(-1.7e-5) == "-1.7e-05" and margin_text(3e-4) == "+0.0003"
    assert margin_text(math.nan) == "+nan"
    held = DesignVerdict("feasible", -1.7e-5, "knee: supply_voltage", ())
    text = verdict_margin(held)
    assert text == (f"-1.7e-05 (held within the {100 * BETWEEN_POINTS_ALLOWANCE:g} % allowance between the "
                    "collocation points)"), text
    assert verdict_margin(DesignVerdict("infeasible", -0.05, "knee: supply_voltage", ())) == "-0.050"
    assert verdict_margin(DesignVerdict("feasible", 0.2, "knee: supply_voltage", ())) == "+0.200"
