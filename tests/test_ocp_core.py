"""OCP building blocks on the BioBiped1 plant: the mirrored half-robot, named groups, results."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from biped_ocp import api
from biped_ocp.ocp.nlp import Nlp, elastic_copy
from biped_ocp.ocp.ratings import problem_unit_ratings
from biped_ocp.ocp.reduced import ReducedPlant


@pytest.fixture(scope="module")
def hopping_biped():
    loaded = api.load("problems/ocp_hopping.yaml")
    return api.model(loaded)


def test_mirrored_residual_equals_full_rows(hopping_biped):
    """Synchronous hopping: the half-robot residual equals the full residual's kept rows, and the
    dropped (left-leg) rows equal their right-leg twins (symmetry of the sagittal model), to 1e-12."""
    plant = hopping_biped.plant("voltage")
    view = ReducedPlant(plant, mirror=True)
    # base height, 3 joints: q, v, theta*, dtheta* and the catalog motors' 3 armature currents
    assert view.nx == 17 and view.nu == 3 and view.joint_names == ("hip_r", "knee_r", "ankle_r")
    rng = np.random.default_rng(8)
    p = plant.p_value()
    for _ in range(5):
        x, xd, u = rng.normal(size=view.nx), rng.normal(size=view.nx), rng.normal(size=view.nu) * 10
        x[0] = 0.7 + 0.05 * rng.normal()  # base height near the ground (contact active or not)
        full = np.asarray(plant.residual(view.expand_x @ x, view.expand_x @ xd, view.expand_u @ u, p).full()).ravel()
        half = np.asarray(view.residual(x, xd, u, p).full()).ravel()
        scale = 1.0 + np.abs(full)
        np.testing.assert_allclose(half, full[view.x_kept], rtol=0, atol=1e-12 * scale.max())
        twin = view.expand_x @ half  # every full row from its representative
        np.testing.assert_allclose(twin, full, rtol=0, atol=1e-9 * scale.max(),
                                   err_msg="left-leg rows differ from the right-leg rows")
    assert np.all(view.multiplicity == 2.0)


def test_named_groups_report_violation_and_multipliers():
    """min x^2 + y^2 s.t. x + y >= 2 (active, lambda = 2 at x = y = 1) and x <= 5 (inactive)."""
    nlp = Nlp()
    v = nlp.variable("v", (2, 1), scale=[1.0, 2.0])
    nlp.constrain("sum", v[0] + v[1], lb=2.0, scale=2.0, relax="lower")
    nlp.constrain("cap", v[0], ub=5.0)
    nlp.cost("norm", ca.sumsqr(v))
    res = nlp.solve({"ipopt.tol": 1e-10})
    assert res.success and res.status == "Solve_Succeeded"
    np.testing.assert_allclose(res.values["v"].ravel(), [1.0, 1.0], atol=1e-7)
    # d f*/d lb = lambda = 2 (f* = lb^2 / 2), in physical units despite the scaling
    assert abs(res.group("sum").multiplier_sum - 2.0) < 1e-6, res.group("sum")
    assert res.group("cap").multiplier_sum < 1e-6


def test_solvers_of_other_options_share_the_derivatives():
    """A second solver of the same NLP (another option set, as a warm start's) is handed the first
    one's gradient, Jacobian and Hessian Functions instead of generating them again, finds the same
    optimum, and both stay built; a structural change (a new group) drops them all."""
    nlp = Nlp()
    v = nlp.variable("v", (2, 1), guess=3.0)
    nlp.constrain("sum", v[0] + v[1], lb=2.0, relax="lower")
    nlp.cost("quartic", ca.sumsqr(v) + v[0] ** 4)
    first = nlp.solve({"ipopt.tol": 1e-10})
    shared = {opt: f for opt, (f, _) in nlp._derivatives.items()}
    assert set(shared) == {"grad_f", "jac_g", "hess_lag"}
    second = nlp.solve({"ipopt.tol": 1e-10, "ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-3})
    assert first.success and second.success
    np.testing.assert_allclose(second.values["v"], first.values["v"], atol=1e-8)
    assert len(nlp._solvers) == 2
    # the second solver runs the first one's Functions (CasADi hashes a Function by its internal object)
    for opt, name in (("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l")):
        assert hash(nlp._solver.get_function(name)) == hash(shared[opt]), name
    nlp.constrain("cap", v[0], ub=0.5, relax="upper")
    assert nlp._solvers == {} and nlp._derivatives == {}
    third = nlp.solve({"ipopt.tol": 1e-10})
    assert third.values["v"][0, 0] <= 0.5 + 1e-8 and third.objective > first.objective


def test_a_long_solve_reports_its_iterations(monkeypatch):
    """With progress output on, a running IPOPT solve prints a line with its newest iteration every
    HEARTBEAT_S seconds (read from IPOPT's own output file of that solver), and the same optimum as
    without; the file goes with the solver."""
    import io

    from biped_ocp import progress
    from biped_ocp.ocp import nlp as nlp_module

    def chain() -> Nlp:
        nlp = Nlp()
        v = nlp.variable("v", (2000, 1), guess=0.5)
        nlp.constrain("link", v[:-2] ** 2 + v[1:-1] - v[2:], lb=-0.5, ub=0.5)
        nlp.cost("rosenbrock", ca.sum1(100 * (v[1:] - v[:-1] ** 2) ** 2 + (1 - v[:-1]) ** 2))
        return nlp

    quiet = chain().solve({"ipopt.max_iter": 400})
    monkeypatch.setattr(nlp_module, "HEARTBEAT_S", 0.05)
    out = io.StringIO()
    progress.enable("plain", out)
    try:
        nlp = chain()
        res = nlp.solve({"ipopt.max_iter": 400})
    finally:
        progress.disable()
    lines = [ln for ln in out.getvalue().splitlines() if "IPOPT: iteration" in ln]
    assert lines, out.getvalue()
    assert "objective" in lines[-1] and "constraint violation" in lines[-1]
    assert res.iterations == quiet.iterations and res.objective == pytest.approx(quiet.objective, rel=1e-9)
    log = nlp._solver_log
    assert log is not None and log.exists()
    nlp.release()
    assert not log.exists()


def test_infeasible_is_a_result_and_elastic_names_the_group():
    """x >= 3 and x <= 1 cannot both hold: IPOPT fails, the result names them, the elastic form keeps slack."""
    nlp = Nlp()
    x = nlp.variable("x", (1, 1))
    nlp.constrain("low", x, lb=3.0, relax="lower")
    nlp.constrain("high", x, ub=1.0, relax="upper")
    nlp.cost("x2", x**2)
    res = nlp.solve({"ipopt.max_iter": 200})
    assert not res.success and res.status != "Solve_Succeeded"
    assert {g.name for g in res.violated(1e-6)} & {"low", "high"}
    e, slacks = elastic_copy(nlp, penalty=10.0, start=res)
    out = e.solve({"ipopt.tol": 1e-9})
    assert out.success
    total = sum(float(out.values[s].ravel()[0]) for s in slacks.values())
    assert abs(total - 2.0) < 1e-5, total  # the gap between the bounds


def test_relax_matches_multiplier_prediction():
    """min |v - 3|^2, v <= 1.5, x + y >= 2 (inactive): relaxing the box by 1e-3 changes f* by -6e-3
    (+ O(1e-6)), as its multipliers predict within 1 %; relaxing the inactive group changes nothing."""
    nlp = Nlp()
    v = nlp.variable("v", (2, 1))
    nlp.constrain("sum", v[0] + v[1], lb=2.0, relax="lower")
    nlp.bound("box", "v", lb=-10.0, ub=1.5)  # active at x = y = 1.5 (lambda = 2 (3 - 1.5) each, from lam_x)
    nlp.cost("norm", ca.sumsqr(v - 3.0))
    res = nlp.solve({"ipopt.tol": 1e-12})
    assert res.success
    for name in ("sum", "box"):
        lam = res.group(name).multiplier_sum
        nlp.relax(name, 1e-3)
        moved = nlp.solve({"ipopt.tol": 1e-12}, warm=res)
        nlp.relax(name, -1e-3)
        predicted, measured = -1e-3 * lam, moved.objective - res.objective
        if lam < 1e-9:
            assert abs(measured) < 1e-8, (name, measured)
        else:
            assert abs(measured / predicted - 1) < 1e-2, (name, predicted, measured)


def test_batch_ocp_sweep_solves_and_records(tmp_path):
    """An OCP sweep runs (job kind ``ocp`` -> ocp.run.solve_ocp): the minimum-voltage OCP on 16 intervals,
    no continuation, tracking tolerance 11 and 14 deg (a wider tolerance cannot need more voltage), plus one
    job stopped at 3 iterations, recorded as a clean failure (status ok = the job ran; verdict failed). A
    16-interval mesh resolves the angles, not the velocities (64 % of a joint's peak in open loop: measured),
    so this sweep of the batch's records lifts the velocity tolerance."""
    from pathlib import Path

    from biped_ocp.batch import BatchOptions, Store, run_sweep
    from biped_ocp.spec.sweep import load_sweep

    base = Path(__file__).resolve().parents[1] / "tests" / "data" / "ocp_band_hopping.yaml"
    path = tmp_path / "ocp_sweep.yaml"
    path.write_text(f"""\
name: ocp_tiny
base: {base}
job: {{kind: ocp, timeout_s: 600}}
overrides: [ocp.mesh.intervals=16, "ocp.continuation=[]", ocp.settle_cycles=1, pipeline.duration_s=0.7,
            ocp.resimulation.closed_loop_cycles=0, ocp.elastic.enabled=false, report.animation=false,
            ocp.resimulation.velocity_tolerance=1.0]
axes:
  - {{kind: values, name: tol, field: ocp.constraints.tracking_tolerance.tolerance_deg, values: [11.0, 14.0]}}
  - {{kind: values, name: iters, field: ocp.solver.max_iter, values: [3, 1000]}}
report: {{full_reports: 0}}
""", encoding="utf-8")
    summary = run_sweep(load_sweep(path), BatchOptions(workers=1, out_dir=tmp_path / "out"))
    with Store(summary.database) as store:
        rows = {(r["params"]["tol"], r["params"]["iters"]): r for r in store.rows()}
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows.values()), rows
    stopped = rows[(11.0, 3)]
    assert stopped["figures"]["verdict"] == "failed" and stopped["feasible"] is False, stopped
    assert stopped["figures"]["ocp_status"] == "Maximum_Iterations_Exceeded", stopped
    assert stopped["binding"].startswith("no feasible motion found (ocp: Maximum_Iterations_Exceeded"), stopped
    assert stopped["margin"] is None and stopped["figures"]["design"] == "no feasible motion found"
    solved = {tol: rows[(tol, 1000)] for tol in (11.0, 14.0)}
    for tol, r in solved.items():
        assert r["figures"]["ocp_status"] == "Solve_Succeeded" and r["figures"]["verdict"] == "ok", (tol, r)
        # Table I units: the design verdict says what is not rated (never feasible by default)
        assert r["figures"]["design"] == "not rated" and r["feasible"] is False, (tol, r)
        assert r["figures"]["iterations"] > 3 and r["binding"] and r["margin"] is not None, r
    # the objective is the sum of peak voltages (+1e-3 Joule): a looser tolerance cannot cost more
    # (local optima: allow 1 % of the tighter one's objective)
    assert solved[14.0]["figures"]["objective"] <= solved[11.0]["figures"]["objective"] * 1.01, solved


def test_cable_tension_group_on_the_cables_only():
    """ocp.constraints.cable_tension bounds the pull of every u-SEA cable (built robot: knee and
    ankle, both legs mirrored: one of each) from below at every collocation point; on a robot
    without cables it is a clear error, not a silent no-op."""
    from biped_ocp.errors import UserError
    from biped_ocp.ocp.periodic import PeriodicOcp

    on = ["ocp.mesh.intervals=8", "ocp.constraints.cable_tension.enabled=true",
          "ocp.constraints.cable_tension.min_nm=2.0"]
    loaded = api.load("problems/ocp_hopping_built.yaml", on)
    ocp = PeriodicOcp(api.model(loaded), loaded.problem.ocp)
    group = next(g for g in ocp.nlp._groups if g.name == "cable_tension")
    assert set(group.labels) == {"knee_r", "ankle_r"}, group.labels
    assert np.all(np.asarray(group.lb) == 2.0) and np.all(np.isinf(np.asarray(group.ub)))
    bsea = api.load("problems/ocp_hopping.yaml", on)
    with pytest.raises(UserError, match="no u-SEA"):
        PeriodicOcp(api.model(bsea), bsea.problem.ocp)


def test_implausible_paragraph_names_the_cause():
    """An implausible optimum's paragraph blames the transcription only when the open loop departs;
    an open loop within tolerance with a drifting closed loop is the controller's (measured: the built
    robot at 1.5 N m cable tension, open loop 0.040 deg, closed loop 19.3 deg over 5 cycles)."""
    from types import SimpleNamespace

    from biped_ocp.ocp.outcome import OcpOutcome
    from biped_ocp.ocp.resim import Resimulation

    tol = {"joint_deg": 2.0, "base_m": 0.01, "velocity": 0.1, "current": 0.1}
    good_open = SimpleNamespace(within_tolerance=True, max_joint_error_deg=0.04, max_base_error_m=1e-5, tolerances=tol,
                                velocity_error={"knee": 0.01}, current_error={"knee": 0.02}, current_error_a={"knee": 0.05})
    bad_open = SimpleNamespace(within_tolerance=False, max_joint_error_deg=16.4, max_base_error_m=4e-3, tolerances=tol,
                               velocity_error={"knee": 0.31}, current_error={"knee": 0.02}, current_error_a={"knee": 0.05})
    bad_open.line = lambda: Resimulation.line(bad_open)
    bad_closed = SimpleNamespace(within_tolerance=False, cycles=5, max_joint_error_deg=19.3, max_base_error_m=0.069,
                                 tolerances={"joint_deg": 5.0, "base_m": 0.02})
    base = dict(problem_name="p", solve=SimpleNamespace(status="Solve_Succeeded"), mesh_check=None,
                metadata=SimpleNamespace(codesign=None), unresolved_ratings=list)
    controller = OcpOutcome.implausible_paragraph(SimpleNamespace(resimulation=good_open, closed_loop=bad_closed,
                                                                  **base))
    assert "19.30 deg" in controller and "beyond 5 deg / 20 mm" in controller
    assert "open loop reproduces the optimum" in controller and "transcription does not resolve" not in controller
    transcription = OcpOutcome.implausible_paragraph(SimpleNamespace(resimulation=bad_open, closed_loop=bad_closed,
                                                                     **base))
    assert "16.400 deg" in transcription and "transcription does not resolve" in transcription
    assert "velocity 31.0 % and current 2.0 % of their peaks -> OUTSIDE" in transcription, transcription


def test_an_optimum_not_re_simulated_is_unchecked_not_ok(tmp_path):
    """``--no-resimulate``: the solve succeeds, but nothing checked that a simulation reproduces the
    optimum (a 2-interval hopping mesh solves to an optimum that departs 103 mm in open loop: measured),
    so the status is ``unchecked``, not ``ok``: first in the summary, in summary.json and the report's
    title, with the paragraph of what is not checked; exit 0 (the user asked for it)."""
    import json
    import subprocess
    import sys
    from types import SimpleNamespace

    from biped_ocp.ocp.outcome import OcpOutcome

    good = SimpleNamespace(within_tolerance=True)
    none = dict(closed_loop=None, mesh_check=None, metadata=SimpleNamespace(codesign=None), unresolved_ratings=list)
    assert OcpOutcome.verdict.fget(SimpleNamespace(success=True, resimulation=None, **none)) == "unchecked"
    assert OcpOutcome.verdict.fget(SimpleNamespace(success=True, resimulation=good, **none)) == "ok"
    assert OcpOutcome.verdict.fget(SimpleNamespace(success=False, resimulation=None, **none)) == "failed"
    out = tmp_path / "ocp"
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "optimize", "tests/data/ocp_band_hopping.yaml",
                           "ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1",
                           "pipeline.duration_s=0.7", "ocp.elastic.enabled=false", "--no-resimulate", "--out", str(out)],
                          capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = [ln for ln in proc.stdout.splitlines() if not ln.startswith("[") and not ln.startswith("OCP ")]
    assert summary[0] == "status unchecked: solved, not re-simulated (--no-resimulate; below)", summary
    assert "its optimum was not re-simulated (--no-resimulate)" in proc.stderr, proc.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "unchecked"
    page = (out / "index.html").read_text()
    assert "optimal control (solved, not re-simulated)" in page and "was not re-simulated" in page


def _lagrangian_parts(nlp, w, lam_g, lam_x):
    """Scaled objective gradient + J^T lam_g + lam_x, and the scaled constraint values, at ``w``."""
    ws, ps = nlp._w(), nlp._p()
    g = nlp._g()
    f = nlp.objective_expr() / nlp.objective_scale
    lag = f + ca.dot(ca.DM(lam_g), g) + ca.dot(ca.DM(lam_x), ws)
    fun = ca.Function("kkt", [ws, ps], [ca.gradient(lag, ws), g])
    grad, gv = fun(w, nlp.parameter_values)
    return np.asarray(grad.full()).ravel(), np.asarray(gv.full()).ravel()


def test_mirrored_solution_starts_both_legs_at_a_kkt_point(hopping_biped):
    """A mirrored stage hands the both-legs problem its point with the left leg copied and its
    multipliers halved on every leg row (Nlp.represented_warm_start). At any mirrored point and
    multipliers, the both-legs constraint values are the mirrored ones copied, and the both-legs
    Lagrangian gradient is the mirrored one spread the same way (base rows equal, each leg row
    half), so a KKT point of the mirrored problem is one of the both-legs problem. Random point
    and multipliers, 6 intervals, to 1e-9 of the largest entry."""
    from biped_ocp.ocp.guess import solution_guess
    from biped_ocp.ocp.nlp import SolveResult
    from biped_ocp.ocp.periodic import PeriodicOcp
    from biped_ocp.ocp.reduced import representative_label

    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6"])
    half = PeriodicOcp(hopping_biped, loaded.problem.ocp)
    both = PeriodicOcp(hopping_biped, loaded.problem.ocp.model_copy(update={"symmetry": "none"}))
    rng = np.random.default_rng(3)
    nh = half.nlp
    w = nh._stack("guess") / nh._stack("scale") + 0.05 * rng.normal(size=nh._stack("guess").size)
    lam_g = rng.normal(size=nh._gbounds()[0].size)
    lam_x = rng.normal(size=w.size)
    res = SolveResult(status="test", success=True, iterations=0, objective=0.0, costs={}, groups=(),
                      values=nh.evaluate(w), w=w, lam_g=lam_g, lam_x=lam_x, history={}, timing={})
    p = half.set_stage(None)
    both.set_stage(None)
    both.set_guess(solution_guess(half, res, p, both))
    start = both.nlp.represented_warm_start(nh, res, representative_label)
    assert start is not None and start.w.size > w.size
    # the same mesh: the columns copied exactly (a control re-picked by its rounded time once took
    # the previous interval's voltage: 4.4 scaled defect violation at a solved point)
    np.testing.assert_array_equal(start.values["x"], half.view.expand_x @ res.values["x"])
    np.testing.assert_array_equal(start.values["u"], half.view.expand_u @ res.values["u"])
    grad_h, g_h = _lagrangian_parts(nh, w, lam_g, lam_x)
    grad_b, g_b = _lagrangian_parts(both.nlp, start.w, start.lam_g, start.lam_x)

    def spread(lam_g, lam_x):  # the transfer itself as a linear map of mirrored rows onto both legs
        out = both.nlp.represented_warm_start(nh, replace(res, lam_g=lam_g, lam_x=lam_x), representative_label)
        return out.lam_g, out.lam_x

    share_g, share_x = spread(np.ones_like(lam_g), np.ones_like(lam_x))  # 1 on base rows, 1/2 on leg rows
    assert set(np.round(share_g, 12)) == {0.5, 1.0} and set(np.round(share_x, 12)) == {0.5, 1.0}
    copied_g = spread(g_h, lam_x)[0] / share_g
    tol = 1e-9 * max(1.0, np.abs(g_h).max())
    np.testing.assert_allclose(g_b, copied_g, rtol=0, atol=tol, err_msg="constraint values not the mirrored copies")
    halved = spread(lam_g, grad_h)[1]
    tol = 1e-9 * max(1.0, np.abs(grad_h).max())
    np.testing.assert_allclose(grad_b, halved, rtol=0, atol=tol, err_msg="Lagrangian gradient not the mirrored one spread")


def test_mesh_interpolation_keeps_each_interval_voltage(hopping_biped):
    """40 -> 160 intervals at non-round phase durations: every fine interval takes the voltage of the
    coarse interval that contains it, also where the two meshes' interval starts coincide (the
    rebuilt node times round either way there)."""
    from biped_ocp.ocp.guess import solution_guess
    from biped_ocp.ocp.nlp import SolveResult
    from biped_ocp.ocp.periodic import PeriodicOcp

    spec = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=10"]).problem.ocp
    coarse = PeriodicOcp(hopping_biped, spec)
    fine = PeriodicOcp(hopping_biped, spec.model_copy(update={"mesh": spec.mesh.model_copy(update={"intervals": 40})}))
    nlp = coarse.nlp
    rng = np.random.default_rng(5)
    for t_f in (0.2137, 0.2 + 1e-15, 0.3 / 7.0):
        nlp.set_guess("flight_duration", t_f)
        nlp.set_guess("stance_duration", 0.1 + t_f / 3.0)
        nlp.set_guess("u", rng.normal(size=(3, 10)))
        w = nlp._stack("guess") / nlp._stack("scale")
        res = SolveResult(status="test", success=True, iterations=0, objective=0.0, costs={}, groups=(),
                          values=nlp.evaluate(w), w=w, lam_g=np.zeros(0), lam_x=np.zeros(w.size), history={},
                          timing={})
        p = coarse.set_stage(None)
        u_fine = solution_guess(coarse, res, p, fine).blocks["u"]
        np.testing.assert_array_equal(u_fine, np.repeat(res.values["u"], 4, axis=1))


def test_perturbed_guess_is_seeded_scaled_and_within_bounds():
    """Nlp.perturb_guess: the same seed gives the same guess, another seed another; the noise has the
    requested spread in units of each variable's scale; no entry leaves its bounds."""
    def guesses(seed):
        nlp = Nlp()
        nlp.variable("a", (2, 400), lb=-1.0, ub=1.0, scale=2.0, guess=0.99)
        nlp.variable("b", (1, 400), scale=50.0, guess=3.0)
        before = nlp.guesses()
        nlp.perturb_guess(0.01, seed)
        after = nlp.guesses()
        for name, value in before.items():  # taken back exactly (a multi-start's next start)
            nlp.set_guess(name, value)
        assert all(np.array_equal(nlp.guesses()[k], before[k]) for k in before)
        return after

    one, again, other = guesses(1), guesses(1), guesses(2)
    assert all(np.array_equal(one[k], again[k]) for k in one)
    assert not np.array_equal(one["b"], other["b"])
    assert np.all(one["a"] <= 1.0) and np.all(one["a"] >= -1.0) and np.any(one["a"] == 1.0)
    # unbounded block: (guess - 3) / 50 is N(0, 0.01^2) over 400 draws (std within 15 %)
    assert abs(np.std((one["b"] - 3.0) / 50.0) / 0.01 - 1) < 0.15


def test_multi_start_reports_the_best_continuation(monkeypatch):
    """``ocp.starts``: the continuation runs from the guess and from count - 1 perturbed copies; every
    stage of every start is reported, those of exactly one start kept: the best successful final; the
    outcome's metadata lists the starts, and one line says which is reported. The starts run in two
    forked workers, and every stage of every start is the same as when they run one after another
    here."""
    from biped_ocp import workers
    from biped_ocp.ocp.continuation import START_WORKERS_ENV
    from biped_ocp.ocp.run import solve_ocp

    loaded = api.load("tests/data/ocp_band_hopping.yaml", [
        "ocp.mesh.intervals=8", "ocp.continuation=[{max_iter: 300}]", "ocp.settle_cycles=1",
        "pipeline.duration_s=0.7", "ocp.starts.count=3", "ocp.starts.spread=0.05", "ocp.elastic.enabled=false",
        "ocp.starts.from_store=false"])  # the second solve below would also start from the first's optimum
    monkeypatch.setenv(START_WORKERS_ENV, "2")
    assert workers.worker_count(3, START_WORKERS_ENV) == 2, "the test needs fork and a non-daemonic process"
    out = solve_ocp(loaded, resim=False)
    monkeypatch.setenv(START_WORKERS_ENV, "1")
    alone = solve_ocp(loaded, resim=False)
    assert [(st.status, st.iterations, st.objective, st.start, st.kept) for st in out.stages] == \
        [(st.status, st.iterations, st.objective, st.start, st.kept) for st in alone.stages]
    np.testing.assert_array_equal(out.solve.w, alone.solve.w)
    firsts = [k for k, st in enumerate(out.stages) if st.start.startswith("initial guess")]
    runs = [out.stages[a:b] for a, b in zip(firsts, [*firsts[1:], len(out.stages)])]  # a start may halve a step
    assert len(runs) == 3 and all(len(r) >= 2 for r in runs), out.stages
    assert [r[0].start.endswith(f"seed {k})") for k, r in enumerate(runs)] == [False, True, True]
    assert all(r[-1].start.startswith("warm") for r in runs)
    kept = [r for r in runs if r[0].kept]
    assert len(kept) == 1 and all(st.kept == (r is kept[0]) for r in runs for st in r), out.stages
    finals = [r[-1] for r in runs if r[-1].status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")]
    assert finals and kept[0][-1].objective == min(st.objective for st in finals) == out.solve.objective
    assert len({(r[0].iterations, round(r[0].objective, 9)) for r in runs}) > 1, out.stages
    assert out.success
    starts = out.metadata.starts
    assert [st.reported for st in starts] == [r[0].kept for r in runs]
    assert [st.iterations for st in starts] == [sum(st.iterations for st in r) for r in runs]
    line = out.metadata.starts_line()
    assert line.startswith("best found over 3 starts: ") and "not a certified global one" in line, line
    assert line.count(",") >= 2 and f"{out.solve.objective:.6g}" in line, line
    assert out.metadata.signature["packages"]["casadi"] and out.metadata.signature["cpu"]


def test_step_control_halves_a_contact_step_whose_objective_jumps():
    """``ocp.step_control``: a warm stage whose objective rises by more than ``objective_rise`` over the
    previous stage's is solved again after a stage halfway (geometric mean of the contact values) from
    the previous point; the best successful attempt is the result, and the NLP is left at the stage's
    own parameters. The tolerance is set from the problem's own jump (measured with the step control off):
    at 0.7 of it the full step is halved, once or twice (the rise is not linear in the log of the smoothing)."""
    from biped_ocp.ocp.continuation import TRANSCRIBED
    from biped_ocp.ocp.run import solve_ocp

    base = ["ocp.mesh.intervals=8", "ocp.continuation=[{max_iter: 300, contact_smoothing_m: 3.0e-4}]",
            "ocp.settle_cycles=1", "pipeline.duration_s=0.7", "ocp.elastic.enabled=false", "ocp.starts.from_store=false"]
    off = solve_ocp(api.load("tests/data/ocp_band_hopping.yaml", [*base, "ocp.step_control.max_halvings=0"]),
                    resim=False)
    assert len(off.stages) == 2  # off
    rise = off.stages[1].objective / off.stages[0].objective - 1
    assert rise > 1e-3, off.stages  # the 0.3 -> 1 mm step costs something
    loaded = api.load("tests/data/ocp_band_hopping.yaml", [*base, f"ocp.step_control.objective_rise={0.7 * rise}"])
    out = solve_ocp(loaded, resim=False)
    smoothing = [st.setting.smoothing_m for st in out.stages]
    assert len(smoothing) in (4, 6) and smoothing[:2] == [3e-4, 1e-3], out.stages  # one or two halvings
    accepted = 3e-4
    for k in range(2, len(smoothing), 2):  # each halfway from the last accepted point, then the final again
        assert smoothing[k] == pytest.approx((accepted * 1e-3) ** 0.5, rel=1e-12) and smoothing[k + 1] == 1e-3
        accepted = smoothing[k]
    assert out.stages[2].start.startswith("warm; the step to final objective") and "halfway" in out.stages[2].start
    assert out.stages[3].start == "warm, from the halfway stage (1)"
    assert out.stages[2].setting.text().startswith(
        "8 intervals (Radau IIA degree 3), one leg mirrored; smoothing 0.548 mm, ")
    finals = [st.objective for st in out.stages if st.setting.smoothing_m == 1e-3 and st.status == "Solve_Succeeded"]
    assert out.success and out.solve.objective == min(finals)
    (ocp_final,) = TRANSCRIBED.values()  # one mesh and symmetry: one transcribed problem
    plant_p = next(value for name, _, value in ocp_final.nlp._params if name == "p")
    assert float(plant_p[ocp_final.plant.p["contact_smoothing"]][0]) == 1e-3


def test_step_control_logic_with_scripted_attempts():
    """halve_contact_step on scripted outcomes (start 4 of the 4-start ocp_hopping run): the step fails, a
    halfway stage is accepted, the step jumps from it, a second halfway is accepted, the step fails. The
    stage keeps its best successful attempt at its own contact (an intermediate stage and the final
    alike). The halfway stages are the geometric means, from the last accepted point."""
    from types import SimpleNamespace

    from biped_ocp.ocp.continuation import halve_contact_step
    from biped_ocp.spec.ocp import ContinuationStage, StepControl

    plant = SimpleNamespace(p={"contact_smoothing": [0], "friction_velocity": [1], "contact_stiffness": [2],
                               "contact_damping_width": [3]})
    ocp = SimpleNamespace(plant=plant, nlp_plant=plant, biped=SimpleNamespace(units=()))  # lossless: no switch
    p_warm, p_target = np.array([1e-3, 0.1, 2e6, 0.01]), np.array([3e-4, 0.03, 2e6, 0.01])

    def outcome(success, objective):
        return SimpleNamespace(success=success, objective=objective)

    for st in (ContinuationStage(contact_smoothing_m=3e-4, friction_velocity_m_per_s=0.03), None):
        script = [outcome(True, 7.92), outcome(True, 10.35), outcome(True, 7.82), outcome(False, 5.8)]
        seen = []

        def attempt(stage, base, h, why, cap, script=script, seen=seen, st=st):
            seen.append((stage is st, h, base.objective, getattr(stage, "contact_smoothing_m", None)))
            res = script.pop(0)
            p = p_target if stage is st else np.array([stage.contact_smoothing_m, stage.friction_velocity_m_per_s,
                                                       stage.contact_stiffness_n_per_m_pow,
                                                       stage.contact_damping_width])
            return res, p

        warm = outcome(True, 8.197)
        res, p = halve_contact_step(ocp, st, warm, p_warm, outcome(False, 2.6), p_target, StepControl(), attempt)
        half1 = (1e-3 * 3e-4) ** 0.5
        half2 = (half1 * 3e-4) ** 0.5
        assert [s[:3] for s in seen] == [(False, 1, 8.197), (True, 1, 7.92), (False, 2, 7.92), (True, 2, 7.82)]
        assert seen[0][3] == pytest.approx(half1) and seen[2][3] == pytest.approx(half2)
        assert res.objective == 10.35 and p is p_target
    quiet = halve_contact_step(ocp, None, outcome(True, 8.0), p_warm, outcome(True, 9.9), p_target, StepControl(),
                               lambda *a: pytest.fail("a rise of 24 % is accepted"))
    assert quiet[0].objective == 9.9


def test_step_control_iteration_cap_halves_early_and_rescues_with_the_full_limit():
    """``ocp.step_control.max_iter``: an attempt at a contact step stopped by the cap counts as failed
    and the step is halved (every attempt capped); where no attempt at the stage succeeded and one was
    cut, the stage is solved once more, uncut, from the last accepted point. Without a cap (off, or the
    stage's own limit lower) nothing changes."""
    from types import SimpleNamespace

    from biped_ocp.ocp.continuation import halve_contact_step, step_iteration_cap
    from biped_ocp.spec.ocp import ContinuationStage, StepControl

    assert step_iteration_cap(StepControl(), None, 1000) == 150
    assert step_iteration_cap(StepControl(), 100, 1000) is None  # the stage's own limit is lower
    assert step_iteration_cap(StepControl(), None, 120) is None  # so is the solver's
    assert step_iteration_cap(StepControl(max_halvings=0), None, 1000) is None  # nothing to halve
    assert step_iteration_cap(StepControl(max_iter=None), None, 1000) is None

    plant = SimpleNamespace(p={"contact_smoothing": [0], "friction_velocity": [1], "contact_stiffness": [2],
                               "contact_damping_width": [3]})
    ocp = SimpleNamespace(plant=plant, nlp_plant=plant, biped=SimpleNamespace(units=()))  # lossless: no switch
    p_warm, p_target = np.array([1e-3, 0.1, 2e6, 0.01]), np.array([3e-4, 0.03, 2e6, 0.01])
    st = ContinuationStage(contact_smoothing_m=3e-4, friction_velocity_m_per_s=0.03)

    def outcome(success, objective, status="Solve_Succeeded"):
        return SimpleNamespace(success=success, objective=objective, status=status)

    cut = "Maximum_Iterations_Exceeded"

    def run(script, control, cap):
        seen = []

        def attempt(stage, base, h, why, limit):
            seen.append((stage is st, base.objective, limit, why))
            res = script.pop(0)
            return res, (p_target if stage is st else p_warm)

        out = halve_contact_step(ocp, st, warm, p_warm, outcome(False, 9.0, cut), p_target, control, attempt, cap)
        assert not script
        return out, seen

    warm = outcome(True, 8.2)
    # cut, halfway accepted, cut again from it: the rescue from the halfway point has the full limit
    (res, p), seen = run([outcome(True, 7.9), outcome(False, 8.0, cut), outcome(True, 8.1)],
                         StepControl(max_halvings=1), 150)
    assert [s[:3] for s in seen] == [(False, 8.2, 150), (True, 7.9, 150), (True, 7.9, None)]
    assert seen[0][3] == "stopped at 150 iterations" and "within 150 iterations" in seen[2][3]
    assert res.objective == 8.1 and p is p_target
    # the halfway stage is cut too: the rescue from the previous stage's point
    (res, _), seen = run([outcome(False, 7.0, cut), outcome(True, 8.4)], StepControl(), 150)
    assert [s[:3] for s in seen] == [(False, 8.2, 150), (True, 8.2, None)] and res.objective == 8.4
    # a halved step that succeeds within the cap: no rescue
    (res, _), seen = run([outcome(True, 7.9), outcome(True, 8.0)], StepControl(), 150)
    assert [s[2] for s in seen] == [150, 150] and res.objective == 8.0
    # no cap (the failure was IPOPT's own limit): the step control as before, no rescue
    (res, _), seen = run([outcome(True, 7.9), outcome(False, 8.0, cut)], StepControl(max_halvings=1), None)
    assert [s[2] for s in seen] == [None, None] and not res.success


def _hessians(loaded, biped, seed: int):
    """The expanded and the per-point Hessian of the Lagrangian of a problem's OCP at its (perturbed)
    initial point with random multipliers, as dense arrays, and the per-point assembly's verdict."""
    from biped_ocp.ocp.running import ocp_class
    from biped_ocp.pipeline.run import build_reference

    spec = loaded.problem.ocp
    ocp = ocp_class(spec)(biped, spec, build_reference(loaded, biped), problem_unit_ratings(loaded, biped))
    nlp = ocp.nlp
    rng = np.random.default_rng(seed)
    w = nlp._stack("guess") / nlp._stack("scale") + 0.2 * rng.standard_normal(nlp._stack("scale").size)
    lam = rng.standard_normal(int(nlp._g().shape[0]))
    solver = nlp.build(ocp._solver_options(None, False))
    expanded, jac_expanded = solver.get_function("nlp_hess_l"), solver.get_function("nlp_jac_g")
    per_point, why = nlp._point_hessian()
    jac_per_point = nlp._point_jacobian()
    if jac_per_point is not None:  # the constraint Jacobian (and values) too
        (ga, ja), (gb, jb) = jac_expanded(w, nlp.parameter_values), jac_per_point(w, nlp.parameter_values)
        assert ja.sparsity() == jb.sparsity()
        ja, jb = np.asarray(ca.DM(ja).full()), np.asarray(ca.DM(jb).full())
        np.testing.assert_allclose(jb, ja, rtol=0, atol=1e-12 * np.abs(ja).max())
        np.testing.assert_allclose(np.asarray(gb).ravel(), np.asarray(ga).ravel(), rtol=1e-12, atol=1e-9)
    dense = [None if f is None else np.asarray(ca.DM(f(w, nlp.parameter_values, 0.7, lam)).full())
             for f in (expanded, per_point)]
    patterns = [None if f is None else f.sparsity_out(0) for f in (expanded, per_point)]
    return dense, patterns, why, jac_per_point is not None


@pytest.mark.parametrize("overrides", [
    ["ocp.symmetry=mirror"],  # the shipped hopping problem, 12 intervals
    ["ocp.symmetry=none"],  # both legs
    ["ocp.transcription.kind=hermite_simpson", "ocp.constraints.friction_cone.enabled=true"],
    ["@tests/data/ocp_band_hopping.yaml", "ocp.objective.tracking=1.0", "ocp.objective.smoothness=0.1",
     "actuators.ratings.max_spring_deflection_deg=30"],
], ids=["mirrored", "both_legs", "hermite_simpson_cone", "band_more_terms"])
def test_per_point_hessian_equals_the_expanded_one(overrides):
    """ocp.solver.hessian=per_point: the Hessian of the Lagrangian assembled from the compiled
    per-point Hessian (Nlp._point_hessian) has the expanded NLP's sparsity pattern and its values to
    rounding (relative 1e-12 of the largest entry) at a perturbed point with random multipliers; so
    has the constraint Jacobian from the compiled per-point Jacobian (Nlp._point_jacobian), where the
    groups weight the point values by constants (all cases here)."""
    path = overrides[0][1:] if overrides[0].startswith("@") else "problems/ocp_hopping.yaml"
    overrides = [o for o in overrides if not o.startswith("@")]
    loaded = api.load(path, ["ocp.mesh.intervals=12", *overrides])
    (a, b), (pa, pb), why, jac = _hessians(loaded, api.model(loaded), seed=3)
    assert why == "yes" and jac
    assert pa == pb, "per-point pattern differs from the expanded one"
    scale = np.abs(a).max()
    assert scale > 0
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * scale)


def test_per_point_hessian_of_the_running_problem_equals_the_expanded_one():
    """Half-cycle running (the cycle integrals add the leg-swapped half, RunningOcp._cycle_sum)."""
    loaded = api.load("problems/ocp_running.yaml", ["ocp.mesh.intervals=10"])
    (a, b), (pa, pb), why, jac = _hessians(loaded, api.model(loaded), seed=4)
    assert why == "yes" and jac and pa == pb
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())


def test_per_point_hessian_of_the_codesign_equals_the_expanded_one():
    """Co-design: the log design is one more input of every point (design.with_design_inputs) and the
    gearhead groups take their signal tau_s / n_p from the point function, so the per-point Hessian
    and Jacobian are assembled as without a design, and equal the expanded NLP's (the design's rows
    and columns included)."""
    loaded = api.load("problems/ocp_codesign_hopping.yaml", ["ocp.mesh.intervals=6"])
    (a, b), (pa, pb), why, jac = _hessians(loaded, api.model(loaded), seed=5)
    assert why == "yes" and jac and pa == pb, why
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())


def test_rating_groups_keep_the_per_point_derivatives():
    """Every rating of a catalog unit imposed (RMS torque and currents, winding temperature, speeds, gearhead
    torques, the hot-winding supply rule): each group is affine in the point values, so the per-point Hessian
    and Jacobian equal the expanded ones as without them."""
    units = [f"actuators.joints.{j}={{motor: '310007', gearhead: '166940', lever_ratio: 3.0, "
             f"stiffness_nm_per_rad: {k}, damping_nm_s_per_rad: 0.05}}" for j, k in (("hip", 260.0), ("knee", 100.0),
                                                                                   ("ankle", 290.0))]
    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=12", *units])
    (a, b), (pa, pb), why, jac = _hessians(loaded, api.model(loaded), seed=6)
    assert why == "yes" and jac and pa == pb
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())


def test_another_degree_on_the_same_mesh_is_interpolated_not_copied(hopping_biped):
    """Radau IIA degree 3 -> 2 on the same 8 intervals: the state columns differ in number and times,
    so the guess interpolates in time (a state linear in time comes out exactly at the new columns)
    instead of copying the columns as for another symmetry of the same scheme; the voltages, one per
    interval on both, carry over unchanged."""
    from biped_ocp.ocp.guess import solution_guess
    from biped_ocp.ocp.nlp import SolveResult
    from biped_ocp.ocp.periodic import PeriodicOcp
    from biped_ocp.spec.ocp import Transcription

    spec = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=8"]).problem.ocp
    three, two = (PeriodicOcp(hopping_biped, spec.model_copy(update={"transcription": Transcription(degree=d)}))
                  for d in (3, 2))
    nlp = three.nlp
    nlp.set_guess("flight_duration", 0.2137)
    nlp.set_guess("stance_duration", 0.09)
    w = nlp._stack("guess") / nlp._stack("scale")
    vals = three.evaluator()(w, three.set_stage(None))
    ts = three.scheme.state_times(np.asarray(vals[0].full()).ravel())
    x = np.array(nlp.evaluate(w)["x"], dtype=float)
    x[0] = 0.3 + 2.0 * ts  # one state row linear in time
    nlp.set_guess("x", x)
    nlp.set_guess("u", np.random.default_rng(7).normal(size=nlp.evaluate(w)["u"].shape))
    w = nlp._stack("guess") / nlp._stack("scale")
    res = SolveResult(status="test", success=True, iterations=0, objective=0.0, costs={}, groups=(),
                      values=nlp.evaluate(w), w=w, lam_g=np.zeros(0), lam_x=np.zeros(w.size), history={}, timing={})
    blocks = solution_guess(three, res, three.set_stage(None), two).blocks
    assert blocks["x"].shape == (x.shape[0], 2 * 8 + 1) and x.shape[1] == 3 * 8 + 1
    ts_two = two.scheme.state_times(np.concatenate([[ts[0]], ts[3::3]]))  # the same node times
    np.testing.assert_allclose(blocks["x"][0], 0.3 + 2.0 * ts_two, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(blocks["u"], res.values["u"])


def test_a_stage_of_its_own_transcription_before_the_problems():
    """``ocp.continuation[k].transcription``: a stage solved with another collocation scheme than the
    problem's (Radau IIA degree 3 before the problem's degree 2, on 8 intervals before the problem's 16,
    and on the problem's own 8) is its own transcribed problem; the final starts from its solution interpolated
    and solves; each stage is reported with its scheme."""
    from biped_ocp.ocp.run import solve_ocp

    radau3 = "transcription: {kind: radau, degree: 3}"
    base = ["ocp.transcription.degree=2", "ocp.settle_cycles=1", "pipeline.duration_s=0.7", "ocp.elastic.enabled=false"]
    for n, stage, start in (
            (16, f"{{max_iter: 1000, intervals: 8, {radau3}}}", "interpolated from 8 intervals of Radau IIA degree 3"),
            (8, f"{{max_iter: 1000, {radau3}}}", "interpolated from Radau IIA degree 3")):
        loaded = api.load("tests/data/ocp_band_hopping.yaml",
                          [*base, f"ocp.mesh.intervals={n}", f"ocp.continuation=[{stage}]"])
        out = solve_ocp(loaded, resim=False)
        first, final = out.stages
        assert first.status == "Solve_Succeeded" and out.success, out.failure_paragraph()
        assert first.setting.transcription == "Radau IIA degree 3", first.setting
        assert final.setting.transcription == "Radau IIA degree 2", final.setting
        assert "intervals (Radau IIA degree 3)" in first.setting.text()
        assert final.start == start, final.start
        assert final.iterations > 0


def test_a_hermite_simpson_optimum_gets_its_report(tmp_path):
    """A problem transcribed with Hermite-Simpson (voltages at the nodes and the interval midpoints,
    2 N + 1 of them against N + 1 node times) writes its whole report; the voltage figure puts each
    value at its own time (the report once plotted them against the node times and raised)."""
    loaded = api.load("tests/data/ocp_band_hopping.yaml", [
        "ocp.transcription.kind=hermite_simpson", "ocp.mesh.intervals=8", "ocp.continuation=[{max_iter: 300}]",
        "ocp.settle_cycles=1", "pipeline.duration_s=0.7", "ocp.elastic.enabled=false"])
    out = api.optimize(loaded, resimulate=False, out_dir=tmp_path)
    assert out.success, out.failure_paragraph()
    assert out.nodes["u"].shape[0] == 2 * (len(out.nodes.time) - 1) + 1
    assert (tmp_path / "voltage.png").stat().st_size > 0 and (tmp_path / "index.html").exists()


def test_check_mesh_re_solves_the_optimum_on_twice_the_intervals(tmp_path, capsys):
    """``biped-ocp optimize --check-mesh``: the optimum is re-solved on 2N intervals from itself and the
    objective and per-joint peak voltages and currents of both meshes are printed, kept in summary.json and
    stated in the report next to the peak-voltage table. Within ocp.mesh.check (here loosened) the check
    holds and the verdict is the solve's own; beyond it (the default tolerances, on 8 intervals) the verdict
    is implausible, exit 1. Without the flag the report says the peak voltages were not checked on a finer
    mesh."""
    import json

    from biped_ocp.cli.main import main

    def run(argv: list[str]) -> int:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        return exc.value.code

    args = ["optimize", "tests/data/ocp_band_hopping.yaml", "ocp.mesh.intervals=8", "ocp.settle_cycles=1",
            "pipeline.duration_s=0.7", "ocp.continuation=[{max_iter: 300}]", "--no-resimulate"]
    assert run([*args, "--check-mesh", "--out", str(tmp_path / "strict")]) == 1
    out = capsys.readouterr()
    assert "the check FAILS (ocp.mesh.check): not mesh-converged" in out.out, out.out
    assert "beyond ocp.mesh.check" in out.err, out.err
    assert json.loads((tmp_path / "strict" / "summary.json").read_text())["status"] == "implausible"
    loose = ["ocp.mesh.check={objective: 1.0, peak: 1.0, voltage_v: 24.0, current_a: 100.0}"]
    assert run([*args, *loose, "--check-mesh", "--out", str(tmp_path / "checked")]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("mesh check"))
    assert line.endswith("; the check holds"), line
    assert line.startswith("mesh check (8 -> 16 intervals, from this optimum): Solve_Succeeded, objective "), line
    summary = json.loads((tmp_path / "checked" / "summary.json").read_text())
    check = summary["mesh_check"]
    assert check["intervals"] == [8, 16] and check["success"] and summary["status"] == "unchecked"
    for j, v in summary["metrics"]["peak_voltage_v"].items():
        assert abs(abs(check["peak_voltage_v"][j] - v) - check["peak_voltage_change_v"][j]) < 1e-12
        assert f"{j} {v:.2f} -> {check['peak_voltage_v'][j]:.2f} V" in line
    assert abs(check["objective_change"] - abs(check["objective"] - summary["objective"]) / summary["objective"]) < 1e-12
    assert "Mesh check (8 -&gt; 16 intervals" in (tmp_path / "checked" / "index.html").read_text()
    assert run([*args, "--out", str(tmp_path / "plain")]) == 0
    assert "mesh check" not in capsys.readouterr().out
    assert json.loads((tmp_path / "plain" / "summary.json").read_text())["mesh_check"] is None
    assert "not checked on a finer mesh" in (tmp_path / "plain" / "index.html").read_text()



def test_a_codesign_checks_its_chosen_design_on_twice_the_mesh(tmp_path, capsys):
    """--check-mesh on a co-design problem: the chosen design's optimum re-solved on twice the intervals,
    its mesh check in the summary (8 -> 16 intervals here)."""
    import json

    from biped_ocp.cli.main import main

    cheap = ["ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
             "ocp.resimulation.closed_loop_cycles=0", "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
             "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
             "ocp.mesh.check={objective: 1.0, peak: 1.0}"]
    with pytest.raises(SystemExit) as exc:
        main(["optimize", "problems/ocp_codesign_hopping.yaml", *cheap, "--check-mesh", "--out", str(tmp_path / "cd")])
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "cd" / "summary.json").read_text())
    assert summary["mesh_check"]["intervals"] == [8, 16], summary["mesh_check"]
    assert "co-design: baseline" in out and "mesh check" in out, out
    assert exc.value.code == (0 if summary["status"] == "ok" else 1)


def test_a_fixed_cycle_with_a_flight_phase_is_imposed():
    """ocp.cycle.duration_s with a flight phase (free flight and stance durations): their sum is the fixed
    cycle (the group ``cycle_duration``, a task), not only bounded by it."""
    from biped_ocp.ocp.continuation import TRANSCRIBED
    from biped_ocp.pipeline.run import build_reference

    loaded = api.load("problems/ocp_hopping.yaml", ["ocp.mesh.intervals=6", "ocp.continuation=[]",
                                                   "ocp.cycle={duration_s: 0.32}"])
    biped = api.model(loaded)
    ocp, _ = TRANSCRIBED.get(loaded, biped, build_reference(loaded, biped), 6, "mirror")
    group = next(g for g in ocp.nlp._groups if g.name == "cycle_duration")
    assert float(group.lb.ravel()[0]) == float(group.ub.ravel()[0]) == 0.32
    assert "cycle_time" not in ocp.nlp.group_names


def test_a_current_difference_is_held_within_its_share_of_the_peak_or_the_absolute_floor():
    """0.18 A off a 0.75 A peak (24 %) is within a 0.2 A floor though beyond 15 %; 0.3 A off a 1.2 A peak is
    neither; a floor of 0 leaves the relative rule alone."""
    from biped_ocp.ocp.resim import currents_held

    assert currents_held({"hip": 0.24}, {"hip": 0.18}, 0.15, 0.2)
    assert not currents_held({"hip": 0.25}, {"hip": 0.30}, 0.15, 0.2)
    assert not currents_held({"hip": 0.24}, {"hip": 0.18}, 0.15, 0.0)
    assert currents_held({"hip": 0.10, "knee": 0.5}, {"hip": 2.0, "knee": 0.1}, 0.15, 0.2)


def test_an_unsolved_mesh_check_says_so():
    """The fine mesh did not solve from the optimum: the paragraph says its convergence is not shown (not that
    its figures moved)."""
    from types import SimpleNamespace

    from biped_ocp.ocp.outcome import OcpOutcome

    good = SimpleNamespace(within_tolerance=True)
    failed = SimpleNamespace(holds=False, solve=SimpleNamespace(success=False),
                             line=lambda: "mesh check (160 -> 320 intervals): Maximum_Iterations_Exceeded")
    text = OcpOutcome.implausible_paragraph(SimpleNamespace(
        resimulation=good, closed_loop=None, mesh_check=failed, problem_name="p",
        solve=SimpleNamespace(status="Solve_Succeeded"), metadata=SimpleNamespace(codesign=None), unresolved_ratings=list))
    assert "did not solve from it" in text and "figures move" not in text, text


def test_a_stored_optimum_starts_the_same_problem_with_its_multipliers():
    """The store of optima keeps each optimum's multipliers (physical, by group and block): the same
    problem solved again gets the stored start primal-dual, a KKT point IPOPT confirms in at most two
    iterations at the stored objective (1e-9 relative), where the primal-only start needs its own barrier
    path; the multipliers round-trip exactly (the stored file against the solve's)."""
    from biped_ocp.ocp.run import solve_ocp
    from biped_ocp.ocp.store import OptimumStore

    loaded = api.load("tests/data/ocp_band_hopping.yaml", [
        "ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
        "ocp.elastic.enabled=false"])
    first = solve_ocp(loaded, resim=False)
    assert first.success and len(first.stages) == 1, first.stages
    stored = OptimumStore().nearest(loaded)
    assert stored is not None and stored.distance == 0.0 and stored.multipliers
    assert any(k.startswith("g:") for k in stored.multipliers) and any(k.startswith("x:") for k in stored.multipliers)
    again = solve_ocp(loaded, resim=False)
    from_store = again.stages[-1]
    assert from_store.start.startswith("the stored optimum") and from_store.start.endswith(", with its multipliers")
    assert from_store.iterations <= 2 and from_store.status == "Solve_Succeeded", again.stages
    assert from_store.objective == pytest.approx(first.solve.objective, rel=1e-9)
    np.testing.assert_allclose(again.solve.objective, first.solve.objective, rtol=1e-9)
    from biped_ocp.ocp.continuation import TRANSCRIBED

    ocp = next(o for o in TRANSCRIBED.values() if o.spec.mesh.intervals == 8)
    lam = ocp.nlp.physical_multipliers(first.solve)
    assert set(lam) == set(stored.multipliers)
    for k, v in lam.items():
        np.testing.assert_array_equal(stored.multipliers[k], v, err_msg=k)
