"""The half-cycle running OCP (issue 9): the leg swap, the cycle integrals, the full-cycle unroll, the
spec's running fields, and (slow) a coarse solve at the target speed with a flight phase."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biped_ocp import api
from biped_ocp.errors import SpecError
from biped_ocp.ocp.guess import running_template_guess
from biped_ocp.ocp.periodic import SMOOTHED_WORK, PeriodicOcp
from biped_ocp.ocp.running import RunningOcp, swap_label, swap_matrix
from biped_ocp.spec.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "ocp_running.yaml"
BAD = ROOT / "tests" / "data" / "bad_ocp"
N = 12  # intervals per half cycle: enough for the structure, cheap to build


@pytest.fixture(scope="module")
def small():
    loaded = api.load(PROBLEM, [f"ocp.mesh.intervals={N}"])
    biped = api.model(loaded)
    ocp = RunningOcp(biped, loaded.problem.ocp)
    guess = running_template_guess(ocp)
    ocp.set_guess(guess)
    return ocp, guess


def test_swap_is_an_involution_that_exchanges_legs():
    labels = ("q[base_x]", "q[hip_r]", "q[hip_l]", "theta[knee_r]", "theta[knee_l]", "voltage[ankle_r]",
              "voltage[ankle_l]")
    assert swap_label("q[hip_r]") == "q[hip_l]" and swap_label("q[base_z]") == "q[base_z]"
    assert swap_label("heel_l") == "heel_r"
    s = swap_matrix(labels)
    np.testing.assert_array_equal(s @ s, np.eye(len(labels)))
    y = np.arange(len(labels), dtype=float)
    assert list(s @ y) == [0, 2, 1, 4, 3, 6, 5]


def test_hopping_nlp_unchanged_by_the_hooks():
    """The hooks of PeriodicOcp keep ocp_hopping's NLP: 6899 variables / 7062 constraints (160 intervals,
    mirror, Radau IIA degree 2, the catalog motors' currents as states, the units' ratings and the
    positive-work epigraph); the hooks add nothing to it."""
    loaded = api.load(ROOT / "problems" / "ocp_hopping.yaml")
    ocp = PeriodicOcp(api.model(loaded), loaded.problem.ocp)
    assert (int(ocp.nlp._w().numel()), int(ocp.nlp._g().numel())) == (6899, 7062)
    assert "average_speed" not in ocp.nlp.group_names


def test_running_groups_and_sizes(small):
    ocp, _ = small
    names = ocp.nlp.group_names
    for g in ("periodicity", "average_speed", "base_x_anchor", "swing_clearance", "flight_contact", "flight_time",
              "peak_grf", "stance_time"):
        assert g in names
    assert ocp.view.nx == ocp.plant.x.size  # both legs are decision variables
    per = next(g for g in ocp.nlp._groups if g.name == "periodicity")
    assert per.expr.shape[0] == ocp.plant.x.size - 1  # every state but the base's x (average_speed fixes it)


def _at_guess(ocp, exprs):
    fun = ocp.nlp.function("probe", exprs)
    return [np.asarray(v.full()) for v in fun(_w0(ocp), ocp.nlp.parameter_values)]


def _w0(ocp):
    """The stored (scaled) initial guess."""
    return ocp.nlp._stack("guess") / ocp.nlp._stack("scale")


def test_cycle_integrals_count_both_halves(small):
    """Per joint, the integral over the cycle is the horizon's integral of the joint plus its mirror's:
    a constant 1 integrates to the cycle time T; the joint index j integrates to (j + S(j)) T / 2."""
    ocp, _ = small
    m = ocp.disc.points.count
    nj = len(ocp.view.joint_names)
    ones, idx = ca.DM.ones(nj, m), ca.repmat(ca.DM(np.arange(nj)), 1, m)
    i1, i2, period = _at_guess(ocp, [ocp._cycle_integral(ones), ocp._cycle_integral(idx), ocp.period])
    t = float(period.item())
    np.testing.assert_allclose(i1.ravel(), t, rtol=1e-12)
    mirror = ocp.swap_joints @ np.arange(nj)
    np.testing.assert_allclose(i2.ravel(), (np.arange(nj) + mirror) * t / 2, rtol=1e-12)


def test_smoothed_positive_work_bounds_the_exact_one(small):
    """ocp.objective.work_smoothing_w: the objective's positive work is int softplus(U i, width) dt (no
    epigraph variables), between the exact integral and the exact one plus width ln 2 x joints x T, at
    the template guess; without it the epigraph is back."""
    ocp, _ = small
    width = ocp.spec.objective.work_smoothing_w
    assert width == 1.0 and "positive_power" not in [b.name for b in ocp.nlp._blocks]
    smoothed, exact, period = _at_guess(ocp, [ocp.cost_exprs[SMOOTHED_WORK], ocp.cost_exprs["positive_work"],
                                              ocp.period])
    bound = width * np.log(2.0) * len(ocp.biped.actuated) * float(period.item())
    assert 0.0 < float(smoothed.item()) - float(exact.item()) <= bound
    cost = next(expr for name, expr, _ in ocp.nlp._costs if name == "positive_work")
    np.testing.assert_allclose(_at_guess(ocp, [cost, ocp.period])[0], smoothed, rtol=1e-12)
    exact_loaded = api.load(PROBLEM, [f"ocp.mesh.intervals={N}", "ocp.objective.work_smoothing_w=null"])
    exact_ocp = RunningOcp(ocp.biped, exact_loaded.problem.ocp)
    assert "positive_power" in [b.name for b in exact_ocp.nlp._blocks]
    assert SMOOTHED_WORK not in exact_ocp.cost_exprs


def test_template_guess_is_half_cycle_symmetric(small):
    """The template's joint and motor angles satisfy x(T/2) = S x(0) exactly; the base advances at the target speed."""
    ocp, _ = small
    per, speed, anchor = _at_guess(ocp, [next(g.expr for g in ocp.nlp._groups if g.name == n)
                                         for n in ("periodicity", "average_speed", "base_x_anchor")])
    labels = [lab for lab in ocp.view.x_labels if lab != "q[base_x]"]
    angle_rows = [i for i, lab in enumerate(labels) if lab.startswith(("q[", "theta[")) and "base" not in lab]
    np.testing.assert_allclose(per.ravel()[angle_rows], 0.0, atol=1e-12)
    assert speed.item() == pytest.approx(2.0, rel=1e-12)
    assert anchor.item() == 0.0


def test_unroll_gives_the_full_cycle(small):
    ocp, guess = small
    vals = ocp.evaluator()(_w0(ocp), ocp.nlp.parameter_values)
    node_t, node_x, u_t, u, pt_t, pt_x = (np.asarray(v.full()) for v in vals[:6])
    node_t, u_t, pt_t = node_t.ravel(), u_t.ravel(), pt_t.ravel()
    xn, xp, uf = node_x.T, pt_x.T, u.T
    up = uf[ocp.disc.points.interval]
    nt, xn2, uu, pt2, xp2, up2 = ocp.unroll(node_t, xn, uf, pt_t, xp, up, u_t)
    assert len(nt) == 2 * N + 1 and xn2.shape[0] == 2 * N + 1 and uu.shape[0] == 2 * N
    assert len(pt2) == 2 * len(pt_t) and np.all(np.diff(pt2) > 0) and np.all(np.diff(nt) > 0)
    assert nt[-1] == pytest.approx(2 * node_t[-1])
    lab = ocp.plant.x.labels
    bx = lab.index("q[base_x]")
    s = swap_matrix(lab)
    # the second half starts from the legs swapped; the base has moved one step, and two after the cycle
    step = xn[-1, bx] - xn[0, bx]
    np.testing.assert_allclose(xn2[N, lab.index("q[hip_r]")], xn[0, lab.index("q[hip_l]")])
    np.testing.assert_allclose(xn2[2 * N, bx] - xn2[0, bx], 2 * step)
    np.testing.assert_allclose(xn2[N + 1:, :], (xn[1:] @ s.T) + np.where(np.arange(len(lab)) == bx, step, 0.0))
    np.testing.assert_allclose(uu[N:], uf @ swap_matrix(ocp.plant.u.labels).T)


BAD_RUNNING = {
    "running_mirror_symmetry.yaml": ("ocp.symmetry", "allowed: 'half_cycle'"),
    "running_inverted_speed.yaml": ("ocp.running.min_speed_m_per_s", "min_speed_m_per_s <= max_speed_m_per_s"),
    "running_without_flight.yaml": ("ocp.constraints.flight_time.enabled", "running has a flight phase"),
    "running_no_speed.yaml": ("ocp.running.speed_m_per_s", "min_speed_m_per_s and max_speed_m_per_s"),
    "running_mirrored_stage.yaml": ("ocp.continuation[0].symmetry", "every stage on the half cycle"),
}


@pytest.mark.parametrize("name", sorted(BAD_RUNNING))
def test_malformed_running_file_line(name, located_problem):
    path = BAD / name
    with pytest.raises(SpecError) as exc:
        load_problem(path)
    located_problem(exc.value, path, *BAD_RUNNING[name])


def test_cli_exit_2_on_malformed_running():
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "optimize", str(BAD / "running_mirror_symmetry.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "ocp.symmetry" in proc.stderr


@pytest.mark.slow
def test_coarse_running_solves_at_target_speed_with_flight():
    """20 intervals per half cycle, one soft-contact stage then the problem's contact: IPOPT success, the
    average speed at 2.0 m/s, a flight phase of at least the minimum, peak GRF within its bound, the
    unrolled cycle twice the horizon (minutes on 2 cores)."""
    from biped_ocp.ocp.run import solve_ocp

    loaded = api.load(PROBLEM, ["ocp.mesh.intervals=20", "ocp.resimulation.closed_loop_cycles=0",
                                "ocp.continuation=[{contact_smoothing_m: 1.0e-3, friction_velocity_m_per_s: 0.5}]"])
    out = solve_ocp(loaded, resim=False)
    assert out.success, out.failure_paragraph()
    m = out.metrics.to_dict()
    assert m["average_speed_m_per_s"] == pytest.approx(2.0, rel=1e-6)
    assert m["flight_phase_s"] >= loaded.problem.ocp.constraints.flight_time.min_s - 1e-9
    assert m["peak_vertical_grf_bw"] <= loaded.problem.ocp.constraints.peak_grf.max_bw * (1 + 1e-4)
    assert len(out.nodes.time) == 2 * 20 + 1
