"""The three-step pipeline: residuals of eqs. (1)-(5), rigid-body consistency, tolerance convergence,
the reproduced Sec. V-A voltage pattern, and the main job through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from biped_ocp import api
from biped_ocp.cli.main import main
from biped_ocp.pipeline.steps import filtered_derivatives, smooth_clip
from biped_ocp.reproduction import reproduction_rows
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"


@pytest.fixture(scope="module")
def hopping_outcome():
    loaded = load_problem(HOPPING)
    return api.pipeline(loaded)


def test_pipeline_completes(hopping_outcome):
    res = hopping_outcome.result
    assert res.status == "ok", res.metadata.messages
    assert res.elastic.time[-1] == pytest.approx(1.5)
    assert np.all(np.isfinite(res.elastic["voltage"]))


def test_actuator_residuals_at_numerical_precision(hopping_outcome):
    v = hopping_outcome.verification
    for eq in ("eq1", "eq2", "eq3", "eq4", "eq5"):
        assert v[eq]["max_rel"] < 1e-12, f"{eq}: {v[eq]}"


def test_rigid_body_residuals(hopping_outcome):
    v = hopping_outcome.verification
    for label in ("stiff", "elastic"):
        exact = v[f"rigid_body_{label}"]
        assert exact["max_rel"] < 1e-10, f"{label} with right-hand-side accelerations: {exact}"
        # finite-differenced accelerations on the 1 ms grid: small except across impacts
        fd = v[f"rigid_body_{label}_fd"]
        assert fd["median_rel"] < 1e-3, f"{label} with differentiated velocities: {fd}"


def test_tolerance_convergence(hopping_outcome):
    conv = hopping_outcome.verification["tolerance_convergence"]
    assert conv["status_tight"] == "ok"
    # stated accuracy: 100x tighter tolerances change peak GRF by < 0.15 BW and peak |U| by < 0.5 V
    assert conv["peak_grf_elastic_change_bw"] < 0.15, conv
    assert conv["max_peak_voltage_change_v"] < 0.5, conv


def test_sec_v_a_voltage_pattern(hopping_outcome):
    """Paper Sec. V-A: knee saturates, ankle nearly reaches the limit, hip does not saturate."""
    e = hopping_outcome.result.elastic
    share = e["saturated"].mean(axis=0)
    hip, knee, ankle = share[:3]
    assert knee > 0.05, f"knee at the limit {100 * knee:.1f} % of the time"
    assert hip < 0.01 and ankle < 0.01, f"hip {100 * hip:.1f} %, ankle {100 * ankle:.1f} %"
    peak_ankle = np.abs(e["voltage_cmd"][:, 2]).max()
    assert 0.85 * 24 < peak_ankle, peak_ankle
    rows = reproduction_rows(hopping_outcome.result)
    assert rows[0].agrees, rows[0]  # reference speeds within 1 rpm of 21 / 42 / 37


def test_filtered_derivatives_of_a_sine():
    dt = 1e-3
    t = np.arange(0, 2, dt)
    w = 2 * np.pi * 3.125
    x = np.sin(w * t)[:, None]
    d1, d2 = filtered_derivatives(x, dt, cutoff_hz=40.0)
    inner = slice(100, -100)  # away from the filter's end effects
    assert np.abs(d1[inner, 0] - w * np.cos(w * t[inner])).max() < 1e-3 * w
    assert np.abs(d2[inner, 0] + w**2 * np.sin(w * t[inner])).max() < 2e-3 * w**2


def test_smooth_clip_bounds():
    import casadi as ca

    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [smooth_clip(x, 24.0, 0.05)])
    vals = np.array(f.map(5)(np.array([[-100.0, -24.0, 0.0, 10.0, 100.0]]))).ravel()
    assert np.all(np.abs(vals) <= 24.0 + 1e-12)
    assert vals[2] == pytest.approx(0.0, abs=1e-12) and vals[3] == pytest.approx(10.0, abs=1e-9)
    assert abs(vals[1] + 24.0) < 0.05 * np.log(2) + 1e-12


def test_main_job_cli(tmp_path):
    out = tmp_path / "report"
    with pytest.raises(SystemExit) as exc:
        main(["run", str(HOPPING), "pipeline.duration_s=0.64", "--out", str(out), "--no-animation"])
    assert exc.value.code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert (out / "index.html").exists() and (out / "fig5.png").exists()
    assert "Reproduction" in (out / "index.html").read_text()


def test_report_trajectories_reload_losslessly(tmp_path, hopping_outcome):
    from biped_ocp.results import Trajectory

    loaded = load_problem(HOPPING)
    out = api.write_pipeline_report(loaded, hopping_outcome, tmp_path / "r", animation=False)
    back = Trajectory.load_npz(out / "timeseries_elastic.npz")
    e = hopping_outcome.result.elastic
    assert np.array_equal(back.time, e.time)
    assert np.array_equal(back["voltage"], e["voltage"]) and back.columns["voltage"] == e.columns["voltage"]
