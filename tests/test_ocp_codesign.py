"""Co-design: the design section, the NLP's design-substituted plant parameters, the discrete
neighbours, the gains rule, the multiplier sensitivities and their check, and (slow) the co-design
end to end."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from biped_ocp import api
from biped_ocp.cli.main import main
from biped_ocp.ocp.codesign import parameter_gradient, with_design
from biped_ocp.ocp.design import BLOCK, round_lever_ratio
from biped_ocp.ocp.nlp import Nlp
from biped_ocp.ocp.periodic import PeriodicOcp
from biped_ocp.ocp.ratings import problem_unit_ratings
from biped_ocp.pipeline.run import build_reference
from biped_ocp.spec.loader import SpecError, load_problem

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "bad_ocp"
HOPPING = ROOT / "problems" / "ocp_hopping.yaml"
CODESIGN = ROOT / "problems" / "ocp_codesign_hopping.yaml"

# file -> (field path the message must name, fragment of what is allowed / why)
CASES = {
    "design_unknown_group.yaml": ("ocp.design.stiffness_nm_per_rad.kne", "did you mean 'knee'"),
    "design_inverted_bounds.yaml": ("ocp.design.lever_ratio.hip.min", "min <= max"),
    "design_no_choices.yaml": ("ocp.design.lever_ratio_choices", "list of available n_p"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_design_message(name, located_problem):
    path = BAD / name
    with pytest.raises(SpecError) as exc:
        api.load(path, [])
    located_problem(exc.value, path, *CASES[name])


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_design_exit_2(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["optimize", str(BAD / name)])
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert CASES[name][0] in err, err


def _ocp(path: Path, intervals: int, *overrides: str) -> PeriodicOcp:
    loaded = load_problem(path, [f"ocp.mesh.intervals={intervals}", *overrides])
    biped = api.model(loaded)
    return PeriodicOcp(biped, loaded.problem.ocp, build_reference(loaded, biped), problem_unit_ratings(loaded, biped))


@pytest.mark.parametrize("codesign, plain", [("ocp_codesign_hopping.yaml", "ocp_hopping.yaml"),
                                              ("ocp_codesign_running.yaml", "ocp_running.yaml")])
def test_the_baseline_is_the_plain_problem_solved_the_same_way(codesign, plain):
    """Each co-design file without its design section is its plain OCP file (the same problem,
    continuation, mesh, starts and solver settings): the baseline is the paper's design solved the way
    the co-design is."""
    from biped_ocp.ocp.codesign import without_design

    base = without_design(load_problem(ROOT / "problems" / codesign)).problem
    ref = load_problem(ROOT / "problems" / plain).problem
    assert base.ocp == ref.ocp
    for field in ("robot", "motion", "reference", "actuators", "contact", "pipeline", "checks"):
        assert getattr(base, field) == getattr(ref, field), field


def test_hopping_nlp_unchanged_without_design():
    """ocp_hopping's NLP at 160 intervals (mirror); the co-design problem adds exactly the 6 log design
    variables and no constraint (the gearhead ratings take tau_s / n_p from the point function)."""
    plain = _ocp(HOPPING, 160)
    assert plain.design == ()
    cd = _ocp(CODESIGN, 160)
    assert int(cd.nlp._w().numel()) == int(plain.nlp._w().numel()) + 6
    assert int(cd.nlp._g().numel()) == int(plain.nlp._g().numel())


def test_design_substitution_sets_both_legs():
    """p_plant = p with every actuated joint of a group set to exp(y) of its entry; nothing else moves."""
    ocp = _ocp(CODESIGN, 4)
    entries = ocp.design
    assert [e.label for e in entries] == ["K[hip]", "K[knee]", "K[ankle]", "n_p[hip]", "n_p[knee]", "n_p[ankle]"]
    assert [e.start for e in entries] == [260.0, 100.0, 290.0, 3.0, 3.0, 3.0]  # the paper's values
    blk = next(b for b in ocp.nlp._blocks if b.name == BLOCK)
    fun = ca.Function("f", [blk.sym, ocp.nlp._p()], [ocp.p_expr])
    values = np.array([400.0, 150.0, 200.0, 5.0, 2.0, 7.0])
    p0 = ocp.plant.p_value()
    got = np.asarray(fun(np.log(values), ocp.nlp.parameter_vector(p=p0)).full()).ravel()
    lay = ocp.plant.p
    biped = ocp.biped
    for e, v in zip(entries, values):
        rows = [lay[e.kind].start + i for i, g in enumerate(biped.groups) if g == e.group]
        assert len(rows) == 2  # left and right share the variable
        np.testing.assert_allclose(got[rows], v, rtol=1e-12)
    changed = {r for e in entries for r in e.rows}
    untouched = [r for r in range(lay.size) if r not in changed]
    np.testing.assert_array_equal(got[untouched], p0[untouched])


def test_round_lever_ratio_nearest_in_log():
    choices = [1.0, 2.0, 3.0, 4.0]
    assert round_lever_ratio(2.4, choices) == 2.0  # log(2.4/2) = 0.18 < log(3/2.4) = 0.22
    assert round_lever_ratio(2.5, choices) == 3.0  # log(2.5/2) = 0.22 > log(3/2.5) = 0.18
    assert round_lever_ratio(9.0, choices) == 4.0
    assert round_lever_ratio(0.5, choices) == 1.0


def test_with_design_changes_only_named_groups():
    loaded = load_problem(HOPPING)
    biped = api.model(loaded)
    new = with_design(biped, {("stiffness", "knee"): 150.0, ("lever_ratio", "hip"): 5.0})
    for g, old, u in zip(biped.groups, biped.units, new.units):
        assert u.transmission.stiffness == (150.0 if g == "knee" else old.transmission.stiffness)
        assert u.transmission.lever_ratio == (5.0 if g == "hip" else old.transmission.lever_ratio)
        assert u.motor == old.motor and u.gearhead == old.gearhead


def test_parameter_gradient_envelope_on_toy():
    """min x^2 s.t. x >= p (active for p > 0): J*(p) = p^2, dJ*/dp = 2 p, with a scaled group and a
    scaled objective (the conventions the OCP uses); exact to IPOPT's tolerance."""
    nlp = Nlp()
    x = nlp.variable("x", (1, 1), scale=3.0, guess=1.0)
    p = nlp.parameter("p", 1, [0.7])
    nlp.constrain("lower", x - p, lb=0.0, scale=0.5)
    nlp.cost("square", x**2, 1.0)
    nlp.objective_scale = 2.0
    res = nlp.solve({"ipopt.tol": 1e-12})
    assert res.success, res.status
    assert abs(res.objective - 0.49) < 1e-8
    grad = parameter_gradient(SimpleNamespace(nlp=nlp), res)
    assert abs(grad[0] - 1.4) < 1e-6, grad


@pytest.mark.slow
def test_codesign_hopping_coarse():
    """The co-design at 40 intervals: the relaxation and a discrete design improve on the baseline, the
    chosen design re-solves as an ordinary problem and re-simulates within tolerance, and every entry's
    multiplier sensitivity agrees with its central finite difference (10 %, or both near zero)."""
    loaded = api.load(CODESIGN, ["ocp.mesh.intervals=40", "ocp.resimulation.closed_loop_cycles=0"])
    out = api.optimize(loaded, write_report=False)
    cd = out.metadata.codesign
    assert out.success, out.status
    assert cd.relaxed_objective < cd.baseline_objective
    assert cd.chosen is not None and cd.final_objective < cd.baseline_objective
    moved = [e for e in cd.entries if abs(math.log(e.chosen / e.start)) > 0.05]
    assert moved, cd.entries
    assert cd.finite_differences and cd.sensitivity_agrees, [fd.line() for fd in cd.finite_differences]
    assert out.resimulation.within_tolerance


def _entries():
    from biped_ocp.ocp.design import DesignEntry

    return (DesignEntry("stiffness", "hip", "K[hip]", "N m/rad", 50.0, 1000.0, 260.0, (0, 3)),
            DesignEntry("lever_ratio", "hip", "n_p[hip]", "1", 1.0, 10.0, 3.0, (1, 4)),
            DesignEntry("lever_ratio", "knee", "n_p[knee]", "1", 1.0, 10.0, 3.0, (2, 5)),
            DesignEntry("lever_ratio", "ankle", "n_p[ankle]", "1", 1.0, 4.5, 3.0, (6, 7)))


def test_discrete_neighbours_bracket_the_relaxed_lever_ratios():
    """Per lever ratio the available values just below and above (one where it is available, the bounds
    respected), every combination, the nearest in log first; springs are not rounded."""
    from biped_ocp.ocp.design import discrete_neighbours

    relaxed = {"K[hip]": 300.0, "n_p[hip]": 10.0, "n_p[knee]": 2.4, "n_p[ankle]": 4.4}
    got = discrete_neighbours(_entries(), relaxed, [1.0, 2.0, 3.0, 4.0, 5.0, 10.0])
    assert got[0] == {"n_p[hip]": 10.0, "n_p[knee]": 2.0, "n_p[ankle]": 4.0}
    assert sorted(tuple(d.values()) for d in got) == [(10.0, 2.0, 4.0), (10.0, 3.0, 4.0)]  # 5 > the ankle's 4.5
    assert all("K[hip]" not in d for d in got)


def test_design_gains_keep_the_loop_frequency_and_damping():
    """kp and kd scale with the reflected inertia I* = z^2 (I_m + I_g): sqrt(kp / I*) and
    kd / (2 sqrt(kp I*)) are the problem's for every joint group."""
    from biped_ocp.ocp.design import design_gains

    loaded = load_problem(HOPPING)
    biped = api.model(loaded)
    new = with_design(biped, {("lever_ratio", "knee"): 7.0, ("lever_ratio", "hip"): 1.0})
    pd, got = loaded.problem.pipeline.motor_pd, design_gains(loaded.problem.pipeline, biped, new).motor_pd
    for g, old_u, new_u in zip(biped.groups, biped.units, new.units):
        i0, i1 = old_u.reflected_inertia, new_u.reflected_inertia
        assert math.isclose(math.sqrt(got.kp[g] / i1), math.sqrt(pd.kp[g] / i0), rel_tol=1e-12)
        assert math.isclose(got.kd[g] / (2 * math.sqrt(got.kp[g] * i1)), pd.kd[g] / (2 * math.sqrt(pd.kp[g] * i0)),
                            rel_tol=1e-12)
    assert got.kp["knee"] > pd.kp["knee"] and got.kp["hip"] < pd.kp["hip"]


def test_finite_difference_agreement_rule():
    """Agreement within the relative tolerance, or both within the absolute floor (a stationary spring);
    a failed re-solve never agrees."""
    from biped_ocp.ocp.codesign_outcome import FiniteDifference

    ok = ("Solve_Succeeded", "Solve_Succeeded")
    assert FiniteDifference("n_p[knee]", 0.02, 1.05, 1.0, ok, (5, 5), 0.1, 1e-3).agrees
    assert not FiniteDifference("n_p[knee]", 0.02, 1.2, 1.0, ok, (5, 5), 0.1, 1e-3).agrees
    assert FiniteDifference("K[hip]", 0.02, 4e-4, -3e-4, ok, (5, 5), 0.1, 1e-3).agrees
    assert not FiniteDifference("K[hip]", 0.02, 1.0, 1.0, ("Solve_Succeeded", "Maximum_Iterations_Exceeded"),
                                (5, 1000), 0.1, 1e-3).agrees


def test_codesigned_problem_file_round_trips(tmp_path):
    """The chosen design as a problem file: it validates, has the design's K and n_p and gains, no
    ocp.design section, and otherwise the co-design file's problem."""
    from biped_ocp.ocp.codesign import design_problem, design_problem_yaml

    loaded = load_problem(CODESIGN)
    biped = api.model(loaded)
    values = {("lever_ratio", "knee"): 7.0, ("stiffness", "hip"): 412.5}
    design = design_problem(loaded, values, biped, with_design(biped, values))
    path = tmp_path / "codesigned.yaml"
    path.write_text(design_problem_yaml(design, loaded), encoding="utf-8")
    back = load_problem(path).problem
    assert back.ocp.design is None
    assert back.name == "ocp_codesign_hopping_codesigned"  # its own report folder
    assert back.actuators.joints["knee"].lever_ratio == 7.0
    assert back.actuators.joints["hip"].stiffness_nm_per_rad == 412.5
    assert back.pipeline == design.problem.pipeline and back.pipeline.motor_pd.kp["knee"] > 32.0
    assert back.ocp == design.problem.ocp and back.contact == loaded.problem.contact


CHEAP_CODESIGN = ["ocp.mesh.intervals=8", "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
                  "ocp.resimulation.closed_loop_cycles=0", "contact.smoothing_m=3.0e-3",
                  "contact.friction_velocity_m_per_s=0.3", "ocp.resimulation.velocity_tolerance=1.0",
                  "ocp.resimulation.current_tolerance=1.0", "ocp.design.rounding_steps=2"]


def test_a_disagreeing_sensitivity_check_is_not_ok(tmp_path, capsys):
    """A finite-difference check held to 1e-9 relative cannot agree for the lever ratios: the verdict
    is implausible, exit 1, with the paragraph naming the entries; the report holds the design's file."""
    args = ["optimize", str(CODESIGN), *CHEAP_CODESIGN, "ocp.design.finite_difference_tolerance=1.0e-9",
            "--out", str(tmp_path / "cd")]
    with pytest.raises(SystemExit) as exc:
        main(args)
    out, err = capsys.readouterr()
    assert exc.value.code == 1, out + err
    assert "co-design is not confirmed" in err and "DISAGREES" in err, err
    assert "sensitivity check" in out and "discrete design" in out
    assert (tmp_path / "cd" / "codesigned.yaml").is_file()
