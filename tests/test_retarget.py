"""Retargeting a human running cycle onto the robot (``ocp.retarget``, ``biped-ocp retarget``): the spec, the
event-aligned phase map, a coarse retargeting with its gait file and provenance, the CLI's argument checks,
and (slow) the shipped problem at full size with the pipeline on its gait file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from biped_ocp import api
from biped_ocp.cli.main import main
from biped_ocp.errors import SpecError
from biped_ocp.ocp.retarget import RetargetOcp, resolve_retarget
from biped_ocp.ocp.retarget_gait import human_phase
from biped_ocp.pipeline.run import build_reference
from biped_ocp.reference.gait import load_gait_csv

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "retarget_running.yaml"
GAIT = ROOT / "biped_ocp" / "data" / "gait"
N = 30  # intervals per half cycle: a coarse, cheap retargeting (not mesh-resolved: re-simulations depart;
#        12 intervals end infeasible, stance_contact)
COARSE = [f"ocp.mesh.intervals={N}", "ocp.continuation=[]", "ocp.resimulation.closed_loop_cycles=0"]


def test_the_retargeting_derives_speed_and_cycle():
    loaded = api.load(PROBLEM)
    biped = api.model(loaded)
    resolved, task = resolve_retarget(loaded, biped, build_reference(loaded, biped))
    spec = resolved.problem.ocp
    assert spec.running.speed_bounds == (2.1, 2.1) and spec.cycle.duration_s == pytest.approx(0.8621)
    assert task.toe_off_source == "the gait file's vertical GRF column" and 38.0 < task.toe_off_pct < 42.0
    froude = api.load(PROBLEM, ["ocp.retarget.scaling=froude", "ocp.retarget.human_leg_length_m=0.9"])
    _, ft = resolve_retarget(froude, biped, build_reference(froude, biped))
    assert ft.factor == pytest.approx(math.sqrt(0.727 / 0.9), rel=1e-3)
    assert ft.speed_m_per_s == pytest.approx(2.1 * ft.factor) and ft.cycle_s == pytest.approx(0.8621 * ft.factor)


@pytest.mark.parametrize("override, where, message", [
    ("ocp.running.speed_m_per_s=2.0", "ocp.running.speed_m_per_s", "derives the speed"),
    ("ocp.cycle.duration_s=0.8", "ocp.cycle.duration_s", "derives the cycle"),
    ("ocp.retarget.scaling=froude", "ocp.retarget.human_leg_length_m", "needs the human's leg length"),
    ("ocp.retarget.weights.knees=2", "ocp.retarget.weights.knees", "did you mean 'knee'"),
    ("ocp.objective.tracking=0", "ocp.objective.tracking", "distance to the human angles"),
])
def test_retarget_section_errors_name_the_field(override, where, message):
    with pytest.raises(SpecError) as exc:
        api.load(PROBLEM, [override])
    text = str(exc.value)
    assert where in text and message in text, text


def test_a_running_problem_without_a_speed_still_needs_one():
    with pytest.raises(SpecError, match="speed_m_per_s"):
        api.load(ROOT / "problems" / "ocp_running.yaml", ["ocp.running.speed_m_per_s=null"])


def test_human_phase_aligns_the_events():
    t_f, t_s, toe = 0.1, 0.33, 0.4
    ph = human_phase(np.array([0.0, t_f, t_f + t_s, t_f + t_s + t_f, 2 * (t_f + t_s) - 1e-12]), t_f, t_s, toe)
    # left toe-off (right leg at 90 %), right strike (0), right toe-off (40 %), left strike (right at 50 %)
    np.testing.assert_allclose(ph, [0.9, 0.0, 0.4, 0.5, 0.9], atol=1e-9)
    t = np.linspace(0.0, 2 * (t_f + t_s), 400, endpoint=False)
    step = np.diff(np.unwrap(human_phase(t, t_f, t_s, toe) * 2 * np.pi))
    assert np.all(step > 0)  # monotone: the human cycle once per robot cycle


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    folder = tmp_path_factory.mktemp("retarget")
    return api.retarget(api.load(PROBLEM, COARSE), out_dir=folder / "r", with_pipeline=False)


def test_a_coarse_retargeting_solves_the_task(coarse):
    ocp = coarse.ocp
    assert ocp.success, ocp.failure_paragraph()
    gait = ocp.metrics.gait
    assert gait.average_speed_m_per_s == pytest.approx(2.1, abs=1e-6)
    assert ocp.metrics.cycle_time_s == pytest.approx(0.8621, abs=1e-6)
    assert gait.peak_vertical_grf_bw <= 4.0 + 1e-3 and gait.flight_time_per_step_s > 0.03
    assert "touchdown_speed" in {g.name for g in ocp.solve.groups}
    assert set(coarse.cycle.changes_deg) == {"hip", "knee", "ankle"}
    assert all(c["rms"] < 10.0 for c in coarse.cycle.changes_deg.values())


def test_the_retargeted_gait_file_is_a_gait_file_with_provenance(coarse):
    cycle = load_gait_csv(coarse.gait)  # the shipped form, read as any gait file
    assert len(cycle.pct) == 101
    np.testing.assert_allclose(-cycle.knee_flexion_deg, coarse.cycle.robot_deg["knee"], atol=1e-3)
    meta = json.loads(coarse.gait.with_name(coarse.gait.stem + ".meta.json").read_text())
    assert meta["source_file"].endswith("running_mean_cycle.csv") and len(meta["source_sha256"]) == 64
    assert meta["weights_per_deg2"] == {"hip": 1.0, "knee": 1.0, "ankle": 1.0}
    assert set(meta["changes_deg"]["hip"]) == {"rms", "max", "mean"}
    assert meta["task"]["speed_m_per_s"] == pytest.approx(2.1)
    summary = json.loads((coarse.report / "summary.json").read_text())
    assert summary["status"] == coarse.status and (coarse.report / "index.html").exists()


def test_the_ocp_class_of_a_retargeting():
    loaded = api.load(PROBLEM, COARSE)
    biped = api.model(loaded)
    ref = build_reference(loaded, biped)
    resolved, _ = resolve_retarget(loaded, biped, ref)
    ocp = RetargetOcp(biped, resolved.problem.ocp, ref)
    assert ocp.target.shape == (6, 3 * N)  # the human at every collocation point: numbers
    assert np.all(np.isfinite(ocp.target))


def test_cli_refuses_a_malformed_gait_file_before_any_work(tmp_path, monkeypatch, capsys):
    def fail(*args, **kwargs):
        raise AssertionError("work began before the gait file was checked")

    monkeypatch.setattr(api, "retarget", fail)
    bad = tmp_path / "bad.csv"
    bad.write_text((GAIT / "running_bmc_subject01.csv").read_text().replace("26.794", "26,794", 1))
    with pytest.raises(SystemExit) as exc:
        main(["retarget", str(bad), "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "line 3" in err


@pytest.mark.slow
def test_the_shipped_retargeting_at_full_size(tmp_path):
    """The shipped problem as shipped: solved at the human's speed, peak GRF within the bound, the pipeline on
    the retargeted reference a simulation that is ok. (The optimum's closed loop departs, so its OCP verdict is
    implausible: README "Known limitations"; not asserted.)"""
    rt = api.retarget(api.load(PROBLEM), out_dir=tmp_path / "r")
    assert rt.ocp.success, rt.reason
    assert rt.ocp.metrics.peak_grf_bw <= 4.0 + 1e-3
    assert rt.ocp.metrics.gait.average_speed_m_per_s == pytest.approx(2.1, abs=1e-6)
    assert rt.pipeline is not None and rt.pipeline.verdicts.status == "ok"


def test_no_motion_found_says_what_was_imposed(tmp_path):
    """A retargeting that finds no motion (IPOPT stopped at 3 iterations) says within what: the shipped
    file's Table I units carry no rating but the supply's, so not "within the ratings"."""
    rt = api.retarget(api.load(PROBLEM, [*COARSE, "ocp.solver.max_iter=3", "ocp.elastic.enabled=false"]),
                      out_dir=tmp_path / "r", with_pipeline=False)
    assert rt.status == "no motion found", rt.reason
    assert rt.reason.startswith("no running motion within the supply voltage (no other rating imposed) was found"), \
        rt.reason
