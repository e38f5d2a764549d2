"""Co-design (issue 9, SPEC C5): the design section, the NLP's design-substituted plant parameters,
the multiplier sensitivities, rounding, and (slow) the co-design and shortlist solves end to end."""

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


def test_hopping_nlp_unchanged_without_design():
    """ocp_hopping's NLP at 160 intervals (mirror) with the co-design file's scheme (Radau IIA degree 3)
    keeps its size (10099 variables, 16354 constraints: the dynamics with the catalog motors' currents as
    states, the groups with the units' ratings, the costs and the positive-work epigraph); the co-design
    problem adds exactly the 6 log design variables and no constraint."""
    plain = _ocp(HOPPING, 160, "ocp.transcription.degree=3")
    assert (int(plain.nlp._w().numel()), int(plain.nlp._g().numel())) == (10099, 16354)
    assert plain.design == ()
    cd = _ocp(CODESIGN, 160)
    assert int(cd.nlp._w().numel()) == 10099 + 6
    assert int(cd.nlp._g().numel()) == 16354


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
    """The co-design at 40 intervals: K and n_p move from the paper's values and the objective falls;
    the rounded re-solve succeeds, re-simulates within tolerance, and the multiplier sensitivity of
    the largest entry agrees with a central finite difference within 10 %."""
    loaded = api.load(CODESIGN, ["ocp.mesh.intervals=40", "ocp.resimulation.closed_loop_cycles=0"])
    out = api.optimize(loaded, write_report=False)
    cd = out.metadata.codesign
    assert out.success, out.status
    assert cd["objective"]["optimum"] < cd["objective"]["start"]
    assert cd["objective"]["rounded"] < cd["objective"]["start"]
    moved = [e for e in cd["entries"] if abs(math.log(e["optimum"] / e["start"])) > 0.05]
    assert moved, cd["entries"]
    fd = cd["finite_difference"]
    assert fd["success"] and abs(fd["ratio"] - 1) < 0.1, fd
    assert out.resimulation.within_tolerance
