"""The plant f(x, u, p): explicit vs implicit form, SX vs MX, against the independent NumPy + pin.aba baseline.

Tolerances: the implicit residual of the explicit solution vanishes up to the round-off of an
LDL^T solve and RNEA on generalized forces of O(100 N) (1e-10 absolute, scaled per block); the
baseline's right-hand side (pin.aba, NumPy contact and motor law) equals the project's to 1e-9
relative, the tolerance of the CasADi-vs-Pinocchio checks in test_model.py.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from benchmarks.baseline_scipy import PinocchioBiped
from biped_ocp.model.actuator import efficiency_factor
from biped_ocp.model.biped import build_biped
from biped_ocp.model.cache import BuildCache
from biped_ocp.pipeline.run import build_reference
from biped_ocp.spec.loader import load_problem

from conftest import PROBLEMS

N_STATES = 100


def _random_states(biped, plant, rng, n):
    """States around the ground (half of them loading the contact), voltages within +-1.5 x the supply."""
    lay = plant.x
    lo, hi = biped.robot.lower_limits, biped.robot.upper_limits
    xs, us = np.zeros((n, lay.size)), np.zeros((n, plant.u.size))
    axes = biped.robot.base_axes
    for k in range(n):
        q = np.zeros(biped.nq)
        idx = biped.actuated_index
        q[idx] = rng.uniform(lo[idx], hi[idx])
        depth = rng.uniform(-0.02, 0.004)
        if "z" in axes:
            q[axes.index("z")] = biped.standing_height(q[biped.n_base:], -depth)
        v = rng.normal(scale=0.5, size=biped.nq)
        xs[k, lay["q"]], xs[k, lay["v"]] = q, v
        xs[k, lay["theta"]] = q[idx] + rng.normal(scale=0.1, size=biped.na)
        xs[k, lay["dtheta"]] = rng.normal(scale=3.0, size=biped.na)
        xs[k, lay["current"]] = rng.normal(scale=2.0, size=lay.block_size("current"))
        us[k] = rng.uniform(-1.5, 1.5, size=plant.u.size) * biped.supply_voltage
    return xs, us


@pytest.fixture(scope="module")
def catalog_biped():
    """The catalog-unit problem: gearhead efficiency 0.7 (the efficiency law matters)."""
    loaded = load_problem(PROBLEMS / "biobiped1_hopping_catalog.yaml")
    return build_biped(loaded.problem, loaded.base_dir)


@pytest.fixture(scope="module")
def built_biped():
    """BioBiped1 as built: u-SEA knee and ankle, passive monoarticular flexor springs."""
    loaded = load_problem(PROBLEMS / "biobiped1_hopping_built.yaml")
    return build_biped(loaded.problem, loaded.base_dir)


@pytest.mark.parametrize("name", ["hopping_biped", "running_biped", "catalog_biped", "built_biped"])
@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
def test_implicit_residual_vanishes_on_explicit_dynamics(name, sym, request):
    biped = request.getfixturevalue(name)
    plant = biped.plant("voltage")
    rng = np.random.default_rng(7)
    xs, us = _random_states(biped, plant, rng, N_STATES)
    p = plant.p_value()
    x, u, pp = sym.sym("x", plant.x.size), sym.sym("u", plant.u.size), sym.sym("p", plant.p.size)
    r = plant.residual(x, plant.f(x, u, pp), u, pp)  # symbolic composition in SX or MX
    check = ca.Function("check", [x, u, pp], [r])
    res = np.array(check.map(N_STATES)(xs.T, us.T, np.tile(p, (N_STATES, 1)).T)).T
    lay = plant.x
    scale = {"q": 1.0, "v": max(biped.weight, 1.0), "theta": 1.0, "dtheta": 100.0, "current": 30.0}
    for block in lay.names:
        err = np.abs(res[:, lay[block]]).max(initial=0.0) / scale[block]
        assert err < 1e-10, f"{name} {sym.__name__}: residual block {block} = {err:.3g} (scaled)"


@pytest.mark.parametrize("name", ["hopping_biped", "running_biped", "catalog_biped", "built_biped"])
def test_plant_equals_baseline_numpy_pinocchio(name, request, hopping_loaded):
    biped = request.getfixturevalue(name)
    plant = biped.plant("voltage")
    rhs = PinocchioBiped(biped, None, hopping_loaded.problem.pipeline)  # reference only needed by step 1
    rng = np.random.default_rng(11)
    xs, us = _random_states(biped, plant, rng, N_STATES)
    p = plant.p_value()
    got = np.array(plant.f.map(N_STATES)(xs.T, us.T, np.tile(p, (N_STATES, 1)).T)).T
    motoring = backdriven = 0
    for k in range(N_STATES):
        base = rhs.plant_rhs(xs[k], us[k])
        scale = np.abs(got[k]).max()
        err = np.abs(base - got[k]).max() / scale
        assert err < 1e-9, f"{name} state {k}: baseline vs plant differ by {err:.3g} relative to {scale:.3g}"
        terms = rhs.plant_terms(xs[k], us[k])
        power = terms["current"] * terms["motor_speed"]
        motoring += int(np.sum(power > 1.0))
        backdriven += int(np.sum(power < -1.0))
    assert motoring > 50 and backdriven > 50, "the states must exercise both branches of the efficiency law"


def test_outputs_and_inverse_motor(catalog_biped):
    """Eq. (1) on the outputs and the controller's inverse model, on the catalog units (eta 0.7) without inductance."""
    from dataclasses import replace

    biped = replace(catalog_biped, units=tuple(replace(u, motor=replace(u.motor, inductance=0.0))
                                               for u in catalog_biped.units))
    plant = biped.plant("voltage")
    rng = np.random.default_rng(3)
    xs, us = _random_states(biped, plant, rng, 20)
    p = plant.p_value()
    for x, u in zip(xs, us):
        out = dict(zip(plant.outputs.name_out(), (np.array(o).ravel() for o in plant.outputs(x, u, p))))
        np.testing.assert_allclose(out["voltage"], u, rtol=0, atol=1e-12)
        # eq. (1) with the recorded current and speed
        for i, unit in enumerate(biped.units):
            m = unit.motor
            assert out["voltage"][i] == pytest.approx(m.resistance * out["current"][i]
                                                      + m.back_emf_constant * out["motor_speed"][i], rel=1e-12)
        # the controller's inverse model gives back the applied voltage for the produced torque,
        # where commanded and produced power have the same sign (away from the law's switch)
        dth = x[plant.x["dtheta"]]
        back = np.array(plant.inverse_motor(out["joint_motor_torque"], dth, p)).ravel()
        same_side = np.abs(out["motor_torque"] * out["motor_speed"]) > 5.0
        np.testing.assert_allclose(back[same_side], u[same_side], rtol=1e-6, atol=1e-6)
        assert out["grf"].shape == (3 * len(biped.feet),)


def test_current_control_equals_voltage_control(hopping_biped):
    """Current as the control: same dynamics when the current is the one the voltage would give."""
    biped = hopping_biped
    pv, pc = biped.plant("voltage"), biped.plant("current")
    assert pc.u.names == ("current",) and pc.x.size == pv.x.size
    rng = np.random.default_rng(5)
    xs, us = _random_states(biped, pv, rng, 20)
    p = pv.p_value()
    for x, u in zip(xs, us):
        out = dict(zip(pv.outputs.name_out(), pv.outputs(x, u, p)))
        i = np.array(out["current"]).ravel()
        np.testing.assert_allclose(np.array(pc.f(x, i, p)).ravel(), np.array(pv.f(x, u, p)).ravel(),
                                   rtol=1e-12, atol=1e-9)
        v_out = np.array(dict(zip(pc.outputs.name_out(), pc.outputs(x, i, p)))["voltage"]).ravel()
        np.testing.assert_allclose(v_out, u, rtol=1e-12, atol=1e-10)


def test_inductance_adds_current_states(tmp_path):
    loaded = load_problem(PROBLEMS / "biobiped1_hopping.yaml", ["actuators.joints.knee.motor.inductance_h=1.2e-4"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    plant = biped.plant("voltage")
    assert plant.x.block_size("current") == sum(1 for u in biped.units if u.motor.inductance > 0) > 0
    with pytest.raises(ValueError, match="inductance"):
        biped.plant("current")
    rng = np.random.default_rng(9)
    xs, us = _random_states(biped, plant, rng, 10)
    p = plant.p_value()
    for x, u in zip(xs, us):
        r = np.array(plant.residual(x, plant.f(x, u, p), u, p)).ravel()
        assert np.abs(r).max() < 1e-9


def test_efficiency_law_limits():
    eta, eta_b = 0.7, 0.6
    assert efficiency_factor(1e3, eta, eta_b) == pytest.approx(eta, rel=1e-12)
    assert efficiency_factor(-1e3, eta, eta_b) == pytest.approx(1.0 / eta_b, rel=1e-12)
    assert efficiency_factor(0.0, eta, eta_b) == pytest.approx(0.5 * (eta + 1 / eta_b))
    assert efficiency_factor(np.linspace(-5, 5, 11), 1.0, 1.0) == pytest.approx(np.ones(11), abs=1e-15)


def test_parameters_are_named_and_round_trip(catalog_biped):
    plant = catalog_biped.plant("voltage")
    p = plant.p_value()
    assert np.all(p[plant.p["efficiency"]] == pytest.approx(0.7))
    assert plant.p.labels[plant.p["stiffness"].start] == f"stiffness[{catalog_biped.actuated[0]}]"
    units, contact = plant.symbolic_units(p)
    assert units[1].transmission.stiffness == catalog_biped.units[1].transmission.stiffness
    assert contact.stiffness == catalog_biped.contact.stiffness


def test_no_state_leaks_between_models(hopping_loaded):
    """Stand-in simulators planted in one model's cache are used by that model only.

    Model A (two legs) runs step 1 once, then every step-1 entry of its cache is replaced by a
    stand-in that fails when used: a model A2 of the same problem built with that cache hits the
    stand-in (the keys are what it looks up), while a model B of the same problem built without
    it, and a one-leg model C of another structure sharing the cache, integrate normally.
    """
    from biped_ocp.pipeline import steps

    class StandIn:
        def run(self, *args, **kwargs):
            raise RuntimeError("stand-in simulator used")

    settings = hopping_loaded.problem.pipeline
    tgrid = np.arange(0, 11) * settings.integrator.output_step_s

    def start(biped):
        x0 = np.zeros(2 * biped.nq)
        x0[biped.robot.base_axes.index("z")] = 0.8
        return x0

    shared = BuildCache()
    a = build_biped(hopping_loaded.problem, hopping_loaded.base_dir, cache=shared)
    ref_a = build_reference(hopping_loaded, a)
    steps.stiff_robot(a, ref_a, settings, start(a), tgrid)
    def stiff_entries():
        return [k for k in shared._store if k[0] == "model" and k[2] == "stiff"]

    assert len(stiff_entries()) == 1
    for key in stiff_entries():
        shared.put(key, (StandIn(), shared._store[key][1]))
    a2 = build_biped(hopping_loaded.problem, hopping_loaded.base_dir, cache=shared)  # same cache, same code
    with pytest.raises(RuntimeError, match="stand-in"):
        steps.stiff_robot(a2, ref_a, settings, start(a2), tgrid)

    b = build_biped(hopping_loaded.problem, hopping_loaded.base_dir)  # its own cache
    traj, res = steps.stiff_robot(b, build_reference(hopping_loaded, b), settings, start(b), tgrid)
    assert res.stats.success and len(traj.time) == len(tgrid)

    one_leg = load_problem(PROBLEMS / "one_leg_hopping.yaml")
    c = build_biped(one_leg.problem, one_leg.base_dir, cache=shared)
    assert c.plant().x.size != a.plant().x.size
    n_before = len(stiff_entries())
    traj, res = steps.stiff_robot(c, build_reference(one_leg, c), settings, start(c), tgrid)
    assert res.stats.success and traj["q"].shape == (len(tgrid), c.nq)
    assert len(stiff_entries()) == n_before + 1, "another structure: its own entry"
    assert c.fingerprint != a.fingerprint and a2.fingerprint == a.fingerprint


def test_cable_smoothing_scale_sharpens_smooth_cables_only(built_biped):
    """p's cable_smoothing_scale multiplies the width of a smooth u-SEA cable (an OCP's continuation
    stages sharpen the cables without a new NLP): the smooth plant at scale s equals the plant built
    with width w s at scale 1 (1e-12: the same expression), and the exact plant ignores it."""
    from biped_ocp.model.plant import CABLE_SMOOTHING_SCALE, Plant
    from biped_ocp.ocp.periodic import smooth_cables

    w, s = 0.1, 0.2
    exact = built_biped.plant("voltage")
    wide, sharp = Plant(smooth_cables(built_biped, w)), Plant(smooth_cables(built_biped, w * s))
    xs, us = _random_states(built_biped, exact, np.random.default_rng(7), 20)
    p = exact.p_value()
    assert p[exact.p[CABLE_SMOOTHING_SCALE]][0] == 1.0
    p_scaled = p.copy()
    p_scaled[exact.p[CABLE_SMOOTHING_SCALE]] = s
    for x, u in zip(xs, us):
        scaled = np.asarray(wide.f(x, u, p_scaled)).ravel()
        assert np.allclose(scaled, np.asarray(sharp.f(x, u, p)).ravel(), rtol=1e-12, atol=1e-12)
        assert np.array_equal(np.asarray(exact.f(x, u, p_scaled)), np.asarray(exact.f(x, u, p)))
    # at the kink (theta* = q, no speeds) a smooth cable carries w ln 2 times the scale
    x = xs[0].copy()
    x[exact.x["theta"]] = x[exact.x["q"]][list(built_biped.actuated_index)]
    x[exact.x["dtheta"]], x[exact.x["v"]] = 0.0, 0.0
    cables = [i for i, u in enumerate(built_biped.units) if u.transmission.kind == "unidirectional"]
    assert cables
    names = wide.outputs.name_out()
    for q, scale in ((p, 1.0), (p_scaled, s)):
        tau = np.asarray(wide.outputs(x, us[0], q)[names.index("spring_torque")]).ravel()
        assert np.allclose(np.abs(tau[cables]), w * scale * np.log(2.0), rtol=1e-12)


def test_efficiency_switch_width_is_a_parameter_of_both_directions(catalog_biped):
    """p's efficiency_switch_power is the width [W] of the gearheads' motoring/back-driven switch in the
    plant and in the controller's inverse model (an OCP's continuation stages widen it without a new
    NLP) where the model lets it vary (else the constant 0.5 W whatever p says): default the model's
    0.5 W; at width w the joint-side motor torque is z tau_m times the
    actuator module's efficiency_factor at w (1e-12), and a wider switch changes the torque only where
    |P| is within a few widths of zero."""
    from dataclasses import replace

    from biped_ocp.model.actuator import EFFICIENCY_SWITCH_POWER_W
    from biped_ocp.model.plant import EFFICIENCY_SWITCH

    biped = replace(catalog_biped, units=tuple(replace(u, motor=replace(u.motor, inductance=0.0))
                                               for u in catalog_biped.units),  # U = R i + k_v w
                    efficiency_switch_varies=True)  # as for a problem whose continuation widens the switch
    fixed = replace(biped, efficiency_switch_varies=False).plant("voltage")
    plant = biped.plant("voltage")
    xs, us = _random_states(biped, plant, np.random.default_rng(5), 40)
    p = plant.p_value()
    assert p[plant.p[EFFICIENCY_SWITCH]][0] == EFFICIENCY_SWITCH_POWER_W == 0.5
    names = plant.outputs.name_out()
    for width in (EFFICIENCY_SWITCH_POWER_W, 20.0):
        pw = p.copy()
        pw[plant.p[EFFICIENCY_SWITCH]] = width
        for x, u in zip(xs, us):
            out = dict(zip(names, (np.array(o).ravel() for o in plant.outputs(x, u, pw))))
            power = out["motor_torque"] * out["motor_speed"]
            for i, unit in enumerate(biped.units):
                g = unit.gearhead
                expect = unit.total_ratio * out["motor_torque"][i] * efficiency_factor(
                    power[i], g.efficiency, g.back_efficiency, width)
                assert out["joint_motor_torque"][i] == pytest.approx(expect, rel=1e-12, abs=1e-12)
            fixed_out = np.array(fixed.outputs(x, u, pw)[names.index("joint_motor_torque")]).ravel()
            np.testing.assert_allclose(fixed_out, np.array(plant.outputs(x, u, p)[names.index(
                "joint_motor_torque")]).ravel(), rtol=1e-12, atol=1e-12)  # without it: the constant 0.5 W
            dth = x[plant.x["dtheta"]]
            wide = np.array(plant.inverse_motor(out["joint_motor_torque"], dth, pw)).ravel()
            far = np.abs(power) > 10.0 * width
            np.testing.assert_allclose(wide[far], u[far], rtol=1e-6, atol=1e-6)


def test_the_problem_sets_the_efficiency_switch_width():
    """``actuators.efficiency_switch_w``: the model's switch width [W] (default 0.5 W), the constant in the
    plant's expressions (p's entry only where a continuation varies it) and p's default: the plant built
    with a 5 W switch gives the joint-side motor torque of efficiency_factor at 5 W (1e-12) at random
    states, and differs from the 0.5 W plant where |P| is within a few widths of zero."""
    from biped_ocp.model.plant import EFFICIENCY_SWITCH

    plants = {}
    for width in (None, 5.0):
        loaded = load_problem(PROBLEMS / "biobiped1_hopping_catalog.yaml",
                              [] if width is None else [f"actuators.efficiency_switch_w={width}"])
        biped = build_biped(loaded.problem, loaded.base_dir)
        assert biped.efficiency_switch_w == (0.5 if width is None else width) and not biped.efficiency_switch_varies
        plants[width] = biped.plant("voltage")
    wide = plants[5.0]
    p = wide.p_value()
    assert p[wide.p[EFFICIENCY_SWITCH]][0] == 5.0
    names = wide.outputs.name_out()
    xs, us = _random_states(wide.biped, wide, np.random.default_rng(11), 30)
    near = 0
    for x, u in zip(xs, us):
        out = dict(zip(names, (np.array(o).ravel() for o in wide.outputs(x, u, p))))
        sharp = np.array(plants[None].outputs(x, u, plants[None].p_value())[names.index("joint_motor_torque")]).ravel()
        power = out["motor_torque"] * out["motor_speed"]
        for i, unit in enumerate(wide.biped.units):
            g = unit.gearhead
            expect = unit.total_ratio * out["motor_torque"][i] * efficiency_factor(
                power[i], g.efficiency, g.back_efficiency, 5.0)
            assert out["joint_motor_torque"][i] == pytest.approx(expect, rel=1e-12, abs=1e-12)
        far = np.abs(power) > 50.0
        np.testing.assert_allclose(out["joint_motor_torque"][far], sharp[far], rtol=1e-6, atol=1e-9)
        near += int(np.sum(~far))
    assert near > 0, "no state near zero power: the test shows nothing"
