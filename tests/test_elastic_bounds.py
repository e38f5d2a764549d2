"""The elastic diagnosis softens bound groups too: a voltage limit no motion can keep is named.

Before, only constraint groups got a slack: an OCP whose voltage limit (a bound of the control
block) was too low was reported infeasible with six other groups named, and the elastic solve was
itself infeasible.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from biped_ocp.ocp.nlp import Nlp, elastic_copy

ROOT = Path(__file__).resolve().parents[1]


def _bounded_nlp() -> Nlp:
    """x within [0, 1] by a bound group, and x >= 2 by a constraint: no point holds both."""
    nlp = Nlp()
    x = nlp.variable("x", (3, 1), scale=2.0)
    nlp.bound("box", "x", lb=0.0, ub=1.0, description="0 <= x <= 1")
    nlp.constrain("low", x[0], lb=2.0, relax="lower")
    nlp.cost("x2", ca.sumsqr(x))
    return nlp


def test_the_elastic_form_softens_a_bound_group_and_keeps_the_original():
    nlp = _bounded_nlp()
    res = nlp.solve({"ipopt.max_iter": 100})
    assert not res.success
    e, slacks = elastic_copy(nlp, penalty=10.0, start=res)
    assert set(slacks) == {"low", "box"}
    out = e.solve({"ipopt.tol": 1e-9, "ipopt.max_iter": 200})
    assert out.success, out.status
    slack = {g: float(out.values[s].ravel()[0]) for g, s in slacks.items()}
    # the gap of 1 between the bound and the constraint, in scaled units (scale 2): 0.5 in all
    assert abs(slack["low"] + slack["box"] - 0.5) < 1e-6, slack
    assert slack["box"] > 1e-3, slack
    # the original NLP's blocks keep their bounds (the elastic copy has its own)
    b = next(b for b in nlp._blocks if b.name == "x")
    np.testing.assert_array_equal(b.lb, 0.0)
    np.testing.assert_array_equal(b.ub, 1.0)
    assert nlp.solve({"ipopt.max_iter": 100}).status == res.status


def test_a_variable_bound_tighter_than_its_group_stays_hard():
    nlp = Nlp()
    nlp.variable("y", (2, 1), lb=[0.5, -5.0])
    nlp.bound("box", "y", lb=-1.0, ub=1.0)
    e, _ = elastic_copy(nlp, penalty=1.0)
    y = next(b for b in e._blocks if b.name == "y")
    assert y.lb.ravel().tolist() == [0.5, -np.inf] and y.ub.ravel().tolist() == [np.inf, np.inf]


def test_optimize_with_a_voltage_limit_too_low_names_it(tmp_path):
    """1 V for hopping (the lowest limit the schema allows): exit 1, the paragraph names the voltage limit."""
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "BIPED_OCP_FAULT")}
    proc = subprocess.run(
        [sys.executable, "-m", "biped_ocp", "optimize", str(ROOT / "tests" / "data" / "ocp_band_hopping.yaml"),
         "ocp.mesh.intervals=8", "ocp.continuation=[{max_iter: 300}]", "ocp.settle_cycles=1",
         "pipeline.duration_s=0.7", "ocp.constraints.voltage.enabled=true", "ocp.constraints.voltage.limit_v=1",
         "--no-resimulate", "--out", str(tmp_path / "ocp")],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600, stdin=subprocess.DEVNULL)
    assert proc.returncode == 1, proc.stderr[-3000:]
    last = [ln for ln in proc.stderr.splitlines() if ln.strip()][-1]
    assert "Traceback" not in proc.stderr
    assert "keeps nonzero slack on: " in last, last
    assert "voltage (|U| <= 1 V (ocp.constraints.voltage.limit_v) (variable bounds); slack" in last, last
    assert "(elastic solve: Solve_Succeeded)" in last, last


def test_the_diagnosis_gives_each_slack_in_the_groups_physical_unit():
    """A slack relaxes its group's rows by slack * scale: printed scaled (0.5 here), the gap of 1 m between
    the bound and the constraint read as half of it."""
    from biped_ocp.ocp.elastic import physical_slacks
    from biped_ocp.ocp.outcome import ElasticDiagnosis

    nlp = Nlp()
    x = nlp.variable("x", (3, 1), scale=2.0)
    nlp.bound("box", "x", lb=0.0, ub=1.0, description="0 <= x <= 1 [m]")
    nlp.constrain("low", x[0], lb=2.0, relax="lower", description="x_0 >= 2")
    nlp.cost("x2", ca.sumsqr(x))
    res = nlp.solve({"ipopt.max_iter": 100})
    e, slacks = elastic_copy(nlp, penalty=10.0, start=res)
    out = e.solve({"ipopt.tol": 1e-9, "ipopt.max_iter": 200})
    assert out.success, out.status
    slack = {g: float(out.values[s].ravel()[0]) for g, s in slacks.items()}
    physical, units = physical_slacks(e, slack)
    assert units == {"box": "m", "low": ""}, units
    # the relaxations in metres close the gap of 1 m between the bound and the constraint
    assert abs(physical["box"] + physical["low"] - 1.0) < 1e-6, physical
    assert abs(physical["box"] - 2.0 * slack["box"]) < 1e-12
    d = ElasticDiagnosis("Solve_Succeeded", out.iterations, 10.0, slack, physical, units)
    assert d.slack_text("box") == f"slack {physical['box']:.3g} m ({slack['box']:.3g} scaled)", d.slack_text("box")
    assert d.slack_text("low").endswith(" in the group unit (" + f"{slack['low']:.3g}" + " scaled)")
