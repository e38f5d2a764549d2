"""The limits of biped_ocp.limits: one definition, numeric and symbolic alike, and the winding's steady state.

* every limit's utilization evaluated on numpy arrays equals the same definition evaluated on CasADi
  SX symbols (a casadi.Function of the signals) at the same numbers, to 1e-12 relative (round-off of
  the same arithmetic in another order); its gradient matches central finite differences (1e-6);
* the constraint forms the OCP takes (:func:`biped_ocp.limits.constraint`) bound the same quantities;
* the winding temperature of the catalog unit (RE 30 310007) over the hopping duty cycle against a
  hand calculation from the catalog's data (R_th1 1.7 K/W, R_th2 6.0 K/W, R_25 0.611 ohm, tau_w
  16.3 s, T_max 125 C; copper alpha 0.00393 / K), to 1e-12, and against an independent simulation of
  the two-node thermal network driven by the same current repeated until periodic, to 1e-3 (the
  closed form takes the winding's resistance at its mean temperature; the ripple's correlation with
  i^2 is what it leaves out);
* the verdict's rules: never feasible with a negative margin, not rated is not a pass.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biped_ocp.catalog import load_catalog
from biped_ocp.catalog.drivers import DriverLimits
from biped_ocp.limits import (
    JOINT_LIMITS,
    LIMITS,
    TRACKING,
    constraint,
    design_verdict,
    joint_ratings,
    robot_ratings,
    robot_uses,
)
from biped_ocp.limits.ops import trapezoid_weights

ROOT = Path(__file__).resolve().parents[1]
N = 60
TIME = np.linspace(0.0, 0.32, N)
WEIGHTS = trapezoid_weights(TIME)


@pytest.fixture(scope="module")
def ratings():
    cat = load_catalog()
    motor, gear = cat.motor("310007"), cat.gearhead("166940")
    driver = DriverLimits(supply_voltage=24.0, peak_current=15.0, continuous_current=5.0)
    joint = joint_ratings("hip", 3.0, motor, gear, output_voltage=24.0, driver=driver, ambient_c=25.0, cycle_s=0.32,
                          max_spring_deflection_deg=20.0)
    robot = robot_ratings(supply_voltage=24.0, bus_capacitance_f=1e-3, max_bus_voltage_v=30.0,
                          max_rms_tracking_error_deg=10.0, max_peak_grf_bw=15.0, min_stances_per_foot=1)
    return joint, robot


def _signals(rng: np.random.Generator) -> dict[str, np.ndarray]:
    base = np.sin(2 * np.pi * TIME / 0.32)
    return {"voltage": 20 * base + rng.normal(0, 1, N), "current": 5 * base + rng.normal(0, 0.5, N),
            "motor_speed": 600 * np.cos(2 * np.pi * TIME / 0.32) + rng.normal(0, 5, N),
            "spring_torque": 15 * base + rng.normal(0, 1, N), "deflection": 0.1 * base + rng.normal(0, 0.01, N),
            "tracking": 0.02 * base + rng.normal(0, 0.002, N)}


def _symbolic_utilization(lim, names, numeric, ratings):
    syms = {n: ca.SX.sym(n, N) for n in names}
    expr = lim.utilization(syms, WEIGHTS, ratings)
    f = ca.Function("u", [syms[n] for n in names], [expr])
    return f, float(f(*[numeric[n] for n in names]))


@pytest.mark.parametrize("name", [lim.name for lim in (*JOINT_LIMITS, TRACKING)])
def test_joint_limit_numeric_equals_symbolic(name, ratings) -> None:
    joint, robot = ratings
    r = robot if name == "tracking_error" else joint
    lim = LIMITS[name]
    s = _signals(np.random.default_rng(20111025))
    numeric = float(lim.utilization(s, WEIGHTS, r))
    f, symbolic = _symbolic_utilization(lim, lim.inputs, s, r)
    assert math.isfinite(numeric) and numeric > 0, (name, numeric)
    assert symbolic == pytest.approx(numeric, rel=1e-12), f"{name}: numeric {numeric}, symbolic {symbolic}"
    if lim.kind in ("rms", "steady_state"):  # smooth: the gradient against central differences
        x = s[lim.inputs[0]]
        sym = ca.SX.sym("x", N)
        expr = lim.utilization({**{k: s[k] for k in lim.inputs}, lim.inputs[0]: sym}, WEIGHTS, r)
        grad = np.asarray(ca.Function("g", [sym], [ca.gradient(expr, sym)])(x)).ravel()
        h = 1e-6
        for k in (3, N // 2):
            up, down = x.copy(), x.copy()
            up[k] += h
            down[k] -= h
            fd = (lim.utilization({**s, lim.inputs[0]: up}, WEIGHTS, r)
                  - lim.utilization({**s, lim.inputs[0]: down}, WEIGHTS, r)) / (2 * h)
            assert grad[k] == pytest.approx(float(fd), rel=1e-6, abs=1e-10), (name, k, grad[k], fd)


@pytest.mark.parametrize("name", ["bus_voltage", "peak_grf"])
def test_robot_limit_numeric_equals_symbolic(name, ratings) -> None:
    _, robot = ratings
    lim = LIMITS[name]
    rng = np.random.default_rng(7)
    numeric_signals = {"time": TIME, "net_power": 40 * np.sin(2 * np.pi * TIME / 0.16) + rng.normal(0, 5, N),
                       "grf_bw": np.abs(rng.normal(1.0, 0.5, N))}
    numeric = float(lim.utilization(numeric_signals, WEIGHTS, robot))
    names = [n for n in lim.inputs if n != "time"]
    syms = {n: ca.SX.sym(n, N) for n in names}
    f = ca.Function("u", [syms[n] for n in names], [lim.utilization({**syms, "time": TIME}, WEIGHTS, robot)])
    symbolic = float(f(*[numeric_signals[n] for n in names]))
    assert symbolic == pytest.approx(numeric, rel=1e-12), f"{name}: numeric {numeric}, symbolic {symbolic}"


def test_constraint_forms_bound_the_same_quantities(ratings) -> None:
    joint, _ = ratings
    s = _signals(np.random.default_rng(3))
    tau = ca.SX.sym("tau", N)
    c = constraint("gearhead_peak_torque", {"spring_torque": tau}, WEIGHTS, joint)
    assert c.pointwise and c.upper == -c.lower == 7.5 and "max_intermittent_torque" in c.source
    out = np.asarray(ca.Function("c", [tau], [c.expr])(s["spring_torque"])).ravel()
    np.testing.assert_allclose(out, s["spring_torque"] / 3.0, rtol=1e-15)  # the gearhead carries tau_s / n_p
    i = ca.SX.sym("i", N)
    c = constraint("rms_torque", {"current": i}, WEIGHTS, joint)
    value = float(ca.Function("c", [i], [c.expr])(s["current"]))
    util = float(LIMITS["rms_torque"].utilization(s, WEIGHTS, joint))
    assert not c.pointwise and value / c.upper == pytest.approx(util ** 2, rel=1e-12)
    c = constraint("winding_temperature", {"current": i}, WEIGHTS, joint)
    value = float(ca.Function("c", [i], [c.expr])(s["current"]))
    assert value / c.upper == pytest.approx(float(LIMITS["winding_temperature"].utilization(s, WEIGHTS, joint)),
                                            rel=1e-12)
    assert constraint("gearhead_peak_torque", {"spring_torque": tau}, WEIGHTS,
                      joint_ratings("hip", 3.0, None, None, output_voltage=24.0)) is None  # not rated: nothing imposed


def test_not_rated_is_never_a_pass(ratings) -> None:
    _, robot = ratings
    no_bus = robot_ratings(supply_voltage=24.0, max_rms_tracking_error_deg=10.0, max_peak_grf_bw=15.0,
                           min_stances_per_foot=1)
    rows = robot_uses({"time": TIME, "net_power": np.zeros(N)}, WEIGHTS, no_bus)
    bus = next(r for r in rows if r.name == "bus_voltage")
    assert bus.status == "not rated" and math.isnan(bus.utilization) and "bus_capacitance_f" in bus.source
    motorless = joint_ratings("hip", 3.0, None, None, output_voltage=24.0)
    assert all(not motorless[n].rated for n in ("peak_current", "winding_temperature", "gearhead_peak_torque"))


def test_verdict_never_feasible_with_negative_margin(ratings) -> None:
    from biped_ocp.limits import joint_uses

    joint, robot = ratings
    rng = np.random.default_rng(11)
    for scale in np.linspace(0.2, 3.0, 15):
        s = {k: v * scale for k, v in _signals(rng).items()}
        v = design_verdict(joint_uses(s, WEIGHTS, joint, robot))
        assert (v.status == "feasible") == (v.margin >= 0), (scale, v.status, v.margin, v.binding)


# ------------------------------------------------------------------------------------------ winding temperature

@pytest.fixture(scope="module")
def hopping_current():
    from biped_ocp.model.biped import build_biped
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.spec.loader import load_problem

    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping_catalog.yaml", ["pipeline.duration_s=0.64"])
    biped = build_biped(loaded.problem, loaded.base_dir)
    result = run_pipeline(loaded, biped)
    hip = list(biped.groups).index("hip")
    return loaded, biped, result, np.asarray(result.elastic.time), np.asarray(result.elastic["current"][:, hip])


def test_winding_temperature_hand_calculation(hopping_current) -> None:
    """RE 30 310007 at the hip over the hopping duty cycle, by hand from the catalog's data."""
    from biped_ocp.limits import judge_pipeline, problem_ratings

    loaded, biped, result, t, i = hopping_current
    r25, rth1, rth2, tau_w, t_max, alpha, ambient, cycle = 0.611, 1.7, 6.0, 16.3, 125.0, 0.00393, 25.0, 0.32
    ms = float(np.sum(0.5 * (i[1:] ** 2 + i[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0]))  # mean i^2 [A^2]
    rise = (rth1 + rth2) * r25 * ms / (1 - alpha * (rth1 + rth2) * r25 * ms)  # mean rise [K]
    ripple = rth1 * r25 * (1 + alpha * rise) * ms * cycle / tau_w  # bound of the swing in a cycle [K]
    verdict = judge_pipeline(result, biped, problem_ratings(loaded, biped, load_catalog()))
    row = verdict.row("hip", "winding_temperature")
    # the hip is the worse leg's row: recompute for the other leg and take the larger
    assert row.demand >= rise + ripple - 1e-9
    legs = [j for j, g in enumerate(biped.groups) if g == "hip"]
    rises = []
    for j in legs:
        x = np.asarray(result.elastic["current"][:, j])
        m = float(np.sum(0.5 * (x[1:] ** 2 + x[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0]))
        up = (rth1 + rth2) * r25 * m / (1 - alpha * (rth1 + rth2) * r25 * m)
        rises.append(up + rth1 * r25 * (1 + alpha * up) * m * cycle / tau_w)
    assert row.demand == pytest.approx(max(rises), rel=1e-12), (row.demand, rises)
    assert row.rating == t_max - ambient and row.utilization == pytest.approx(max(rises) / 100.0, rel=1e-12)
    assert "max_winding_temperature" in row.source


def test_winding_mean_against_two_node_network(hopping_current) -> None:
    """The two-node network (C_w = tau_w / R_th1, C_h = tau_m / R_th2, maxon's data sheet relations,
    R(T) of copper) driven by i(t) repeated: its periodic steady state by the monodromy map (exact
    matrix exponentials per sample interval), against the closed-form mean rise."""
    from scipy.linalg import expm

    from biped_ocp.limits.thermal import steady_rise

    _, _, _, t, i = hopping_current
    r25, rth1, rth2, tau_w, tau_m, alpha = 0.611, 1.7, 6.0, 16.3, 593.0, 0.00393
    cw, ch = tau_w / rth1, tau_m / rth2
    phi, c = np.eye(2), np.zeros(2)
    states = []
    for k in range(t.size - 1):
        i2 = 0.5 * (i[k] ** 2 + i[k + 1] ** 2)
        a = np.array([[(-1 / rth1 + alpha * r25 * i2) / cw, 1 / (rth1 * cw), r25 * i2 / cw],
                      [1 / (rth1 * ch), -(1 / rth1 + 1 / rth2) / ch, 0.0], [0.0, 0.0, 0.0]])
        step = expm(a * (t[k + 1] - t[k]))
        phi, c = step[:2, :2] @ phi, step[:2, :2] @ c + step[:2, 2]
        states.append((step[:2, :2], step[:2, 2]))
    theta = np.linalg.solve(np.eye(2) - phi, c)  # rises over ambient at the start of the periodic cycle
    trace = [theta[0]]
    for m, b in states:
        theta = m @ theta + b
        trace.append(theta[0])
    trace = np.asarray(trace)
    mean_sim = float(np.sum(0.5 * (trace[1:] + trace[:-1]) * np.diff(t)) / (t[-1] - t[0]))
    ms = float(np.sum(0.5 * (i[1:] ** 2 + i[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0]))
    closed = float(steady_rise(ms, r25, rth1 + rth2, 25.0))
    assert closed == pytest.approx(mean_sim, rel=1e-3), (closed, mean_sim)
    swing = float(trace.max() - mean_sim)
    bound = rth1 * r25 * (1 + alpha * closed) * ms * (t[-1] - t[0]) / tau_w
    assert 0 <= swing <= bound, (swing, bound)


def test_limits_on_the_plant_outputs_numeric_and_symbolic() -> None:
    """The OCP's use: the plant's named outputs mapped over nodes, as CasADi expressions of the states and
    controls and as numbers at the same states (seeded), give the same utilizations (1e-12)."""
    from biped_ocp.limits import output_signals, problem_ratings
    from biped_ocp.model.biped import build_biped
    from biped_ocp.spec.loader import load_problem

    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping_catalog.yaml")
    biped = build_biped(loaded.problem, loaded.base_dir)
    plant = biped.plant()
    ratings = problem_ratings(loaded, biped, load_catalog())
    rng = np.random.default_rng(26)
    n = 12
    x_num = rng.normal(0.0, 0.1, (plant.x.size, n))
    x_num[plant.x["dtheta"]] *= 30.0
    u_num = rng.normal(0.0, 10.0, (plant.u.size, n))
    p = plant.p_value()
    mapped = plant.outputs.map(n)
    x, u = ca.SX.sym("x", plant.x.size, n), ca.SX.sym("u", plant.u.size, n)
    sym = dict(zip(plant.outputs.name_out(), mapped(x, u, ca.repmat(ca.DM(p), 1, n))))
    num = {k: np.asarray(v) for k, v in zip(plant.outputs.name_out(), mapped(x_num, u_num, np.tile(p[:, None], n)))}
    weights = trapezoid_weights(np.linspace(0.0, 0.32, n))
    theta, q = plant.x["theta"], plant.x["q"]
    idx = [int(k) for k in biped.actuated_index]
    for j, group in enumerate(biped.groups):
        r = ratings.joints[group]
        s_sym = output_signals(sym, j, deflection=(x[theta.start + j, :] - x[q.start + idx[j], :]).T)
        s_num = output_signals(num, j, deflection=x_num[theta.start + j, :] - x_num[q.start + idx[j], :])
        for lim in JOINT_LIMITS:
            value = float(lim.utilization(s_num, weights, r))
            f = ca.Function("f", [x, u], [lim.utilization(s_sym, weights, r)])
            got = float(f(x_num, u_num))
            if math.isnan(value):
                assert math.isnan(got), (group, lim.name)
                continue
            assert got == pytest.approx(value, rel=1e-12), (group, lim.name, got, value)


def test_readme_table_lists_every_limit() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    table = text[text.index("| limit | demand / rating |"):]
    table = table[:table.index("\n\n")]
    named = {line.split("`")[1] for line in table.splitlines() if line.startswith("| `")}
    assert named == set(LIMITS), sorted(set(LIMITS) ^ named)


def test_fixed_resistance_rise_makes_the_voltage_rows_local(ratings) -> None:
    """With ``resistance_rise`` given, each node's voltage row depends on that node only (a diagonal
    Jacobian); computed, it couples every node through the winding's mean i^2."""
    joint, _ = ratings
    u, i = ca.SX.sym("u", N), ca.SX.sym("i", N)
    local = constraint("supply_voltage", {"voltage": u, "current": i, "resistance_rise": 0.05}, WEIGHTS, joint)
    coupled = constraint("supply_voltage", {"voltage": u, "current": i}, WEIGHTS, joint)
    jac_local = ca.jacobian(local.expr, i).sparsity()
    assert jac_local.nnz() == N and jac_local.is_diag()
    assert ca.jacobian(coupled.expr, i).sparsity().nnz() == N * N
    s = _signals(np.random.default_rng(5))
    value = np.asarray(ca.Function("v", [u, i], [local.expr])(s["voltage"], s["current"])).ravel()
    np.testing.assert_allclose(value, s["voltage"] + 0.05 * s["current"], rtol=1e-15)
