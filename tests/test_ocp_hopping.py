"""The shipped OCP problems solved end to end (slow: minutes each on the 2-core machine).

Tolerances: IPOPT success at tol 1e-6; the flight phase is a decision variable bounded below by
the problem's 0.2 s and the clearance a bound at mid-flight, so both hold to IPOPT's constraint
tolerance (1e-6 in scaled units: 1e-7 s, 1e-8 m); |U| <= 24 V likewise (1e-6 * 24 V). The
re-simulation tolerance is the problem file's (ocp.resimulation).
"""

from __future__ import annotations

import numpy as np
import pytest

from biped_ocp import api

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def hopping_outcome(tmp_path_factory):
    loaded = api.load("problems/ocp_hopping.yaml")
    return api.optimize(loaded, out_dir=tmp_path_factory.mktemp("ocp_hopping"))


def test_hopping_solves_with_flight_clearance_and_voltage(hopping_outcome):
    out = hopping_outcome
    assert out.success, out.failure_paragraph()
    m = out.metrics.to_dict()
    assert m["flight_phase_s"] >= 0.2 - 1e-6, m
    assert m.flight_time_s >= 0.2 - 2 * out.metrics.cycle_time_s / 160, m  # resolution: the point spacing
    assert m["clearance_mid_flight_m"] >= 0.05 - 1e-6, m
    assert max(m["peak_voltage_v"].values()) <= 24.0 * (1 + 1e-6), m["peak_voltage_v"]
    assert m["peak_grf_bw"] <= 6.0 * (1 + 1e-6), m["peak_grf_bw"]
    # both legs are reported and equal (mirrored synchronous hopping)
    pv = m["peak_voltage_v"]
    assert abs(pv["knee_r"] - pv["knee_l"]) < 1e-9


def test_hopping_resimulation_within_tolerance(hopping_outcome):
    rs = hopping_outcome.resimulation
    assert rs is not None and rs.success, rs
    assert rs.within_tolerance, rs.summary()


def test_min_voltage_below_pipeline(tmp_path):
    loaded = api.load("problems/ocp_min_voltage_hopping.yaml")
    out = api.optimize(loaded, out_dir=tmp_path)
    assert out.success, out.failure_paragraph()
    ocp_peaks = out.metrics.peak_voltage_v
    pipe = out.metadata.pipeline_peak_voltage_v
    tol = loaded.problem.ocp.constraints.tracking_tolerance.tolerance_deg
    assert tol >= max(out.metadata.pipeline_tracking_error_deg.values())
    for j, v in ocp_peaks.items():
        assert v <= pipe[j] + 1e-6, (j, v, pipe[j])
    assert np.isfinite(list(ocp_peaks.values())).all()


def test_flight_time_multiplier_predicts_the_objective_change():
    """40 intervals, soft contact (one solve, ~1 min): relaxing the minimum flight time by 0.1 ms changes
    the objective by -0.1 ms * multiplier within 10 % (measured: ratio 0.998)."""
    from biped_ocp.ocp.continuation import TRANSCRIBED
    from biped_ocp.ocp.run import multiplier_check, solve_ocp

    ov = ["ocp.mesh.intervals=40", "ocp.continuation=[]", "contact.smoothing_m=0.001",
          "contact.friction_velocity_m_per_s=0.1"]
    loaded = api.load("problems/ocp_hopping.yaml", ov)
    out = solve_ocp(loaded, resim=False)
    assert out.success, out.failure_paragraph()
    assert out.solve.group("flight_time").multiplier_sum > 1.0  # active: J per s of flight
    ocp = next(iter(TRANSCRIBED.values()))
    check = multiplier_check(ocp, out.solve, "flight_time", 1e-4)
    assert check["status"] == "Solve_Succeeded", check
    assert abs(check["ratio"] - 1.0) < 0.1, check


def test_mesh_refinement_n_and_2n_agree(hopping_outcome):
    """Mesh refinement of the shipped optimum (Radau IIA degree 2), 160 -> 320 -> 640 intervals, each
    mesh started from the previous optimum interpolated with a monotone barrier from 1e-5
    (ocp.run.refine_mesh): N = 320 and 2N = 640 agree, objective within 2 %, peak |U| per joint within
    0.5 V (2 % of the 24 V supply; tolerances stated before the run: the integrands are smooth between
    contact events, but touch-down and lift-off sit between collocation points, so the error is set by
    the contact transients, first order in the spacing, rather than the scheme's order 3). The shipped
    160 intervals agree with 320 in the objective but not in the hip's peak voltage.

    Measured (machine of 2026-12-24, `python -m benchmarks.bench_ocp --symmetry mirror --calls 1 --refine
    --refine-levels 2 --refine-mu-init 1e-5 --refine-tolerances 0.02 0.5`, 81 s, 1.66 GB): 160 -> 320
    Solve_Succeeded in 44 iterations, objective 4.5678 -> 4.5254 (0.93 %), peak |U| hip / knee / ankle
    6.36 -> 7.24, 10.11 -> 10.58, 4.91 -> 4.72 V (0.88 V: outside); 320 -> 640 Solve_Succeeded in 110
    iterations, 4.5254 -> 4.5078 (0.39 %), 7.24 -> 7.70, 10.58 -> 10.77, 4.72 -> 4.57 V (0.46 V: within).
    The hip's peak halves its change per doubling (0.88, 0.46 V): first order, limit near 8.2 V."""
    from biped_ocp.ocp.run import refine_mesh

    loaded = api.load("problems/ocp_hopping.yaml")
    first, second = refine_mesh(loaded, api.model(loaded), hopping_outcome, mu_init=1e-5, levels=2)
    assert (first.intervals, second.intervals) == ((160, 320), (320, 640))
    assert first.solve.success and second.solve.success, (first.solve.status, second.solve.status)
    assert first.objective_change < 0.02, first.solve.objective
    assert second.objective_change < 0.02, (first.solve.objective, second.solve.objective)
    assert max(second.peak_voltage_change_v.values()) < 0.5, second.peak_voltage_change_v
    assert second.within(0.02, 0.5)


def test_built_robot_hops_with_taut_cables(tmp_path):
    """Issue 8, the built robot (u-SEA knee and ankle, cables kept taut at 0.5 N m): the real robot's
    200 ms flight / 5 cm clearance hop solves with the paper's units within 24 V, and both
    re-simulations (exact cables) agree within the file's tolerances (measured: open loop 0.042 deg,
    closed loop 0.95 deg over five cycles; 85 s)."""
    loaded = api.load("problems/ocp_hopping_built.yaml")
    out = api.optimize(loaded, out_dir=tmp_path)
    assert out.success, out.failure_paragraph()
    assert out.verdict == "ok", out.implausible_paragraph()
    m = out.metrics.to_dict()
    assert m["flight_phase_s"] >= 0.2 - 1e-6 and m["clearance_mid_flight_m"] >= 0.05 - 1e-6, m
    assert max(m["peak_voltage_v"].values()) <= 24.0 * (1 + 1e-6), m["peak_voltage_v"]
    tension = out.solve.group("cable_tension")
    assert tension.max_violation <= 1e-5, tension  # N m (IPOPT tol 1e-6 on the 0.5 N m scale)


def test_both_legs_confirm_the_mirrored_optimum():
    """Both legs as decision variables after a mirrored stage on the same mesh (40 intervals, soft
    contact): the both-legs solve starts from the mirrored optimum with its multipliers
    (Nlp.represented_warm_start) and needs at most a few iterations; the objective is the mirrored
    one and both legs move alike (measured at 160 intervals: 0 iterations, 6.5469 both)."""
    from biped_ocp.ocp.run import solve_ocp

    ov = ["ocp.mesh.intervals=40", "ocp.symmetry=none", "ocp.continuation=[{symmetry: mirror}]",
          "contact.smoothing_m=0.001", "contact.friction_velocity_m_per_s=0.1"]
    out = solve_ocp(api.load("problems/ocp_hopping.yaml", ov), resim=False)
    mirrored, both = out.stages
    assert mirrored.status == "Solve_Succeeded" and out.success, out.failure_paragraph()
    assert both.setting.symmetry == "none" and "with its multipliers" in both.start, both.start
    assert both.iterations <= 5, both
    assert abs(both.objective - mirrored.objective) <= 1e-6 * abs(mirrored.objective)
    u = out.metrics.peak_voltage_v
    for j in ("hip", "knee", "ankle"):
        assert abs(u[f"{j}_r"] - u[f"{j}_l"]) < 1e-6, u


#: A bound whose multiplier predicts an objective change below this share of the objective is inactive [1].
INACTIVE_SHARE = 1e-4
#: How far an inactive bound moved by 1 % may move the objective, relative (IPOPT's tolerance 1e-6 on the
#: scaled NLP, and another start of the same problem, move it by up to about 1e-4, measured) [1].
INACTIVE_TOLERANCE = 1e-3

#: The scalar bounds of ocp_hopping a designer moves, by group, and the problem field that sets each.
_BOUND_FIELDS = {"flight_time": "ocp.constraints.flight_time.min_s", "stance_time": "ocp.constraints.stance_time.min_s",
                 "clearance": "ocp.constraints.clearance.min_m", "peak_grf": "ocp.constraints.peak_grf.max_bw"}


@pytest.mark.xfail(strict=True, reason="measured (base 4.339412813444346; multipliers flight_time 86.57, clearance 22.77, "
                   "stance_time 4e-6): flight_time +1 % 1.079x and -1 % 0.909x the prediction, clearance +1 % 1.020x "
                   "and -1 % 0.957x, stance_time +1 % 0 (inactive, as predicted); stance_time -1 % found 4.32009 on its "
                   "cold start (the stored neighbour's start gave the base's 4.33941): the base is a local optimum "
                   "that another continuation path beats, so the objective is not a function of the bounds")
def test_the_largest_multipliers_predict_one_percent_changes_from_the_cli(tmp_path, monkeypatch):
    """The three bounds of the shipped hopping problem with the largest multipliers, each moved by +1 % and
    -1 % through a CLI override and solved again from scratch (the problem's own starts and, as every solve,
    the nearest stored optimum: here the unperturbed one): the objective changes by the multiplier times the
    bound's change within 10 %. A lower bound b raised by db costs +lambda db; the peak-GRF bound is an upper
    bound in body weights, its multiplier per newton (lambda W db). A bound whose multiplier predicts a change
    below :data:`INACTIVE_SHARE` of the objective is inactive: moved by 1 %, the objective stays within
    :data:`INACTIVE_TOLERANCE` of itself (relative), the ratio being meaningless for a change of about zero."""
    import json
    import subprocess
    import sys

    monkeypatch.setenv("BIPED_OCP_OPTIMA", str(tmp_path / "optima"))

    def solve(*overrides: str) -> dict:
        out = tmp_path / f"r{len(list(tmp_path.glob('r*')))}"
        proc = subprocess.run([sys.executable, "-m", "biped_ocp", "optimize", "problems/ocp_hopping.yaml", *overrides,
                               "--no-resimulate", "--out", str(out)], capture_output=True, text=True, timeout=1800,
                              stdin=subprocess.DEVNULL)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        return json.loads((out / "summary.json").read_text())

    base = solve()
    c = api.load("problems/ocp_hopping.yaml").problem.ocp.constraints
    bounds = {"flight_time": c.flight_time.min_s, "stance_time": c.stance_time.min_s, "clearance": c.clearance.min_m,
              "peak_grf": c.peak_grf.max_bw}
    groups = sorted((g for g in base["groups"] if g["name"] in _BOUND_FIELDS), key=lambda g: -g["multiplier_sum"])[:3]
    assert len(groups) == 3 and all(g["multiplier_sum"] > 0 for g in groups), groups
    weight = base["metadata"]["mass_kg"] * 9.81
    for g in groups:
        b = bounds[g["name"]]
        upper = g["name"] == "peak_grf"
        for sign in (1, -1):
            db = sign * 0.01 * b
            moved = solve(f"{_BOUND_FIELDS[g['name']]}={b + db!r}")
            measured = moved["objective"] - base["objective"]
            predicted = (-1 if upper else 1) * g["multiplier_sum"] * (weight if upper else 1.0) * db
            print(f"\n{g['name']} {sign * 1:+d} %: measured {measured:+.6g}, predicted {predicted:+.6g}")
            why = (g["name"], sign, measured, predicted, moved["metadata"]["starts"])
            if abs(predicted) < INACTIVE_SHARE * abs(base["objective"]):
                assert abs(measured) <= INACTIVE_TOLERANCE * abs(base["objective"]), why
            else:
                assert abs(measured / predicted - 1) < 0.1, why
