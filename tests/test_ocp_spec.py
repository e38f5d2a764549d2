"""The ``ocp:`` section of a problem file: shipped OCP problems validate, malformed ones get file:line errors, exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp.errors import SpecError
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "bad_ocp"
SHIPPED = sorted((ROOT / "problems").glob("ocp_*.yaml"))

# file -> (field path the message must name, fragment of what is allowed / why)
CASES = {
    "unknown_group.yaml": ("ocp.constraints.volatge", "did you mean 'voltage'"),
    "negative_bound.yaml": ("ocp.constraints.clearance.min_m", "> 0"),
    "zero_weights.yaml": ("ocp.objective", "all objective weights are zero"),
    "flight_longer_than_cycle.yaml": ("ocp.constraints.flight_time.min_s", "not shorter than the longest cycle"),
    "one_interval.yaml": ("ocp.mesh.intervals", ">= 2"),
    "unknown_transcription.yaml": ("ocp.transcription.kind", "'radau' or 'hermite_simpson'"),
    "inverted_cycle_bounds.yaml": ("ocp.cycle.min_s", "min_s <= max_s"),
    "mesh_start_mu.yaml": ("ocp.solver.mesh_start_mu_init", "< 1"),
    "starts_zero.yaml": ("ocp.starts.count", ">= 1"),
    "step_control_zero_rise.yaml": ("ocp.step_control.objective_rise", "> 0"),
    "step_control_zero_iter.yaml": ("ocp.step_control.max_iter", ">= 1"),
    "stage_transcription_degree_zero.yaml": ("ocp.continuation[0].transcription.degree", ">= 1"),
}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_ocp_problems_validate(path):
    loaded = load_problem(path)
    assert loaded.problem.ocp is not None


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_ocp_message(name, located_problem):
    path = BAD / name
    with pytest.raises(SpecError) as exc:
        load_problem(path)
    msg = located_problem(exc.value, path, *CASES[name])
    assert "\n" not in msg


def test_cli_exit_2_on_malformed_ocp():
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "optimize", str(BAD / "one_interval.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "ocp.mesh.intervals" in proc.stderr
