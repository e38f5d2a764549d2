"""Closed-form actuator checks and contact behaviour (rigid block drop and push)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from biped_ocp.model.actuator import ActuationUnit, BiarticularSpring, DCMotor, ElasticTransmission, Gearhead
from biped_ocp.model.contact import HuntCrossleyContact
from biped_ocp.model.rigid_body import CasadiDynamics
from biped_ocp.model.robot import build_robot_model
from biped_ocp.pipeline.integrate import integrate
from biped_ocp.spec.problem import Integrator
from biped_ocp.spec.robot_schema import RobotDescription

# Table I of the paper
MOTOR = DCMotor(torque_constant=0.026, back_emf_constant=0.026, resistance=0.611, rotor_inertia=3.3e-6)
GEAR = Gearhead(ratio=66.0, inertia=7e-8, viscous_damping=1e-5)


def unit(n_p=3.0, k=260.0, kind="bidirectional", eta=1.0):
    gear = Gearhead(ratio=66.0, inertia=7e-8, viscous_damping=1e-5, efficiency=eta)
    return ActuationUnit(MOTOR, gear, ElasticTransmission(lever_ratio=n_p, stiffness=k, damping=0.05, kind=kind))


def test_motor_closed_form():
    u = 24.0
    assert math.isclose(MOTOR.stall_torque(u), 0.026 * 24 / 0.611, rel_tol=1e-15)
    assert math.isclose(MOTOR.no_load_speed(u), 24 / 0.026, rel_tol=1e-15)
    # eq. (1): u = R/k_t tau + k_v w, and its inverse
    tau, w = 0.2, 500.0
    v = MOTOR.voltage(tau, w)
    assert math.isclose(v, 0.611 / 0.026 * tau + 0.026 * w, rel_tol=1e-15)
    assert math.isclose(MOTOR.torque_from_voltage(v, w), tau, rel_tol=1e-13)
    assert math.isclose(MOTOR.current(tau), tau / 0.026, rel_tol=1e-15)


def test_reflected_quantities():
    a = unit(n_p=3.0)
    z = 66.0 * 3.0
    assert a.total_ratio == z
    assert math.isclose(a.reflected_inertia, z**2 * (3.3e-6 + 7e-8), rel_tol=1e-15)
    assert math.isclose(a.reflected_damping, z**2 * (0.0 + 1e-5), rel_tol=1e-15)
    assert math.isclose(a.motor_speed(2.0), 2.0 * z, rel_tol=1e-15)
    assert math.isclose(a.reflected_torque(0.1), 0.1 * z, rel_tol=1e-15)
    eta = unit(eta=0.7)
    assert math.isclose(eta.motor_torque(10.0), 10.0 / (0.7 * z), rel_tol=1e-15)
    # mechanical time constant R I / (k_t k_v) ~ 3 ms (SPEC section 4)
    assert 2.9e-3 < a.mechanical_time_constant < 3.2e-3


def test_sea_deflection_and_u_sea_slack():
    b = ElasticTransmission(lever_ratio=3, stiffness=260.0)
    assert math.isclose(b.deflection(13.0), 13.0 / 260.0, rel_tol=1e-15)
    assert math.isclose(b.torque(0.05, 0.0), 13.0, rel_tol=1e-15)
    assert math.isclose(b.torque(-0.05, 0.0), -13.0, rel_tol=1e-15)
    u = ElasticTransmission(lever_ratio=3, stiffness=260.0, kind="unidirectional", pull_direction=1)
    assert u.torque(0.05, 0.0) == pytest.approx(13.0, rel=1e-15)
    assert u.torque(-0.05, 0.0) == 0.0  # slack cable: no torque
    neg = ElasticTransmission(lever_ratio=3, stiffness=260.0, kind="unidirectional", pull_direction=-1)
    assert neg.torque(0.05, 0.0) == 0.0 and neg.torque(-0.05, 0.0) == pytest.approx(-13.0)
    smooth = ElasticTransmission(lever_ratio=3, stiffness=260.0, kind="unidirectional", slack_smoothing=0.01)
    assert abs(smooth.torque(-0.05, 0.0)) < 1e-12 and smooth.torque(0.05, 0.0) == pytest.approx(13.0, abs=1e-9)


def test_models_accept_numpy_and_casadi():
    a = unit(kind="unidirectional")
    th = np.linspace(-0.1, 0.1, 5)
    num = a.transmission.torque(th, 0.0)
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [a.transmission.torque(x, 0.0)])
    assert np.allclose(np.array(f.map(5)(th)).ravel(), num, atol=1e-14)
    v_np = a.voltage(np.array([1.0, 2.0]), np.array([0.1, 0.2]))
    v_ca = np.array(ca.Function("g", [x], [a.voltage(x, 0.1 * x)])(np.array([1.0, 2.0]).reshape(1, 2))).ravel()
    assert np.allclose(v_np, v_ca, rtol=1e-15)


def test_biarticular_spring_pulls_only():
    s = BiarticularSpring(name="GAS", joints=(0, 1), lever_arms=(0.04, -0.03), rest_angles=(0.0, 0.0),
                          stiffness=5000.0)
    ta, tb = s.torques(0.1, 0.0)
    assert ta == pytest.approx(-0.04 * 5000 * 0.004) and tb == pytest.approx(0.03 * 5000 * 0.004)
    assert s.torques(-0.1, 0.0) == (0.0, 0.0) or all(abs(t) == 0 for t in s.torques(-0.1, 0.0))


# ------------------------------------------------------------------------------ contact
CONTACT = HuntCrossleyContact(stiffness=2e6, exponent=1.5, damping=1.0, friction_coefficient=0.8,
                              friction_velocity=1e-3, smoothing=1e-5)
MASS = 2.0


def block_model():
    corners = [{"name": f"c{i}", "link": "block", "position_m": [sx * 0.05, sy * 0.05, -0.05], "foot": "block"}
               for i, (sx, sy) in enumerate([(-1, -1), (1, -1), (-1, 1), (1, 1)])]
    desc = RobotDescription.model_validate({"name": "block", "base_link": "block", "links": [
        {"name": "block", "mass_kg": MASS, "shape": {"kind": "box", "size_m": [0.1, 0.1, 0.1]}}],
        "contacts": corners})
    robot = build_robot_model(desc, ("x", "z"))
    return robot, CasadiDynamics(robot.model)


def simulate_block(push: float, duration: float, z0: float):
    robot, dyn = block_model()
    x = ca.SX.sym("x", 4)
    t = ca.SX.sym("t")
    q, v = x[:2], x[2:]
    pts = dyn.points_function(robot.contact_frames)
    p, dp, jac = pts(q, v)
    forces = []
    for k in range(4):
        fx, fy, fz = CONTACT.force(p[2, k], dp[0, k], dp[1, k], dp[2, k])
        forces.append(ca.vertcat(fx, fy, fz))
    gen = jac.T @ ca.vertcat(*forces) + ca.vertcat(push, 0)
    ode = ca.vertcat(v, dyn.forward_dynamics_expr(q, v, gen))
    tgrid = np.linspace(0, duration, 201)
    res = integrate(x, t, ode, np.array([0.0, z0, 0.0, 0.0]), tgrid, Integrator(rtol=1e-8, atol=1e-10),
                    name="block")
    assert res.stats.success, res.stats.message
    return res


def test_block_comes_to_rest_at_static_penetration():
    res = simulate_block(0.0, 4.0, z0=0.05 + 0.02)  # bottom 2 cm above the ground
    z_rest = res.states[-1, 1] - 0.05
    expected = -CONTACT.static_penetration(MASS * 9.81 / 4)
    assert abs(res.states[-1, 3]) < 1e-5, f"still moving: {res.states[-1, 3]}"
    assert abs(z_rest - expected) < 1e-3 * abs(expected) + 2e-7, f"rest {z_rest:.4e} m vs predicted {expected:.4e} m"


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_block_sticks_below_mu_m_g(ratio):
    pen = CONTACT.static_penetration(MASS * 9.81 / 4)
    push = ratio * CONTACT.friction_coefficient * MASS * 9.81
    res = simulate_block(push, 0.5, z0=0.05 - pen)
    speed = res.states[-1, 2]
    creep = CONTACT.friction_velocity * math.atanh(ratio)  # regularized Coulomb: steady creep speed
    assert abs(speed - creep) < 0.05 * creep + 1e-5, f"speed {speed:.3e} m/s vs creep {creep:.3e} m/s"
    assert speed < 3e-3  # sticks: below 3 mm/s, i.e. a few v_eps


def test_block_slides_above_mu_m_g():
    pen = CONTACT.static_penetration(MASS * 9.81 / 4)
    push = 1.25 * CONTACT.friction_coefficient * MASS * 9.81
    res = simulate_block(push, 0.5, z0=0.05 - pen)
    # after a short transient the acceleration is (F - mu m g) / m
    expected = (push - CONTACT.friction_coefficient * MASS * 9.81) / MASS
    t = np.linspace(0, 0.5, 201)
    slope = np.polyfit(t[100:], res.states[100:, 2], 1)[0]
    assert abs(slope - expected) < 0.01 * expected, f"acceleration {slope:.4f} vs {expected:.4f} m/s^2"


def test_contact_hessian_finite_far_above_ground():
    """The softplus penetration underflows to 0 above ~745 smoothing lengths (7.4 cm at 1e-4 m); without the
    penetration floor the exact second derivative of k d^1.5 there is inf * 0 = NaN (what stopped IPOPT)."""
    from biped_ocp.model.contact import PENETRATION_FLOOR_M

    c = HuntCrossleyContact(stiffness=2e6, damping=3.0)
    z, vz = ca.SX.sym("z"), ca.SX.sym("vz")
    fn = c.normal_force(z, vz)
    hess = ca.Function("h", [z, vz], [ca.hessian(fn, ca.vertcat(z, vz))[0]])
    for height in (0.05, 0.08, 0.3, 1.0):
        h = np.array(hess(height, -0.5))
        assert np.all(np.isfinite(h)), f"Hessian at z = {height} m: {h}"
    # the floor's force is below anything the model produces (k * floor^1.5)
    assert float(ca.Function("f", [z, vz], [fn])(0.3, 0.0)) <= 2e6 * PENETRATION_FLOOR_M**1.5 * 1.01
    # at a loaded point the floor changes nothing (1e-200 m against 1e-3 m is below one ulp)
    from biped_ocp.numeric import softplus

    for depth in (1e-6, 1e-4, 1e-3, 2e-2):
        assert float(c.penetration(-depth)) == float(softplus(depth, c.smoothing))


def test_damping_width_is_a_plant_parameter():
    """The Hunt-Crossley factor's softplus width is p['contact_damping_width'] (default 0.01), so the OCP's
    continuation can widen it without rebuilding; at the default the plant equals the contact model."""
    from biped_ocp.model.plant import CONTACT_PARAMETERS

    assert ("contact_damping_width", "damping_width", "1") in CONTACT_PARAMETERS
    narrow = HuntCrossleyContact(stiffness=2e6, damping=3.0)
    wide = HuntCrossleyContact(stiffness=2e6, damping=3.0, damping_width=0.1)
    assert narrow.damping_width == 0.01
    # at the switch-off speed vz = 1 / (1.5 c) the factor is w ln 2: 10x larger at the 10x width
    vz = 1.0 / (1.5 * 3.0)
    ratio = wide.normal_force(-1e-3, vz) / narrow.normal_force(-1e-3, vz)
    assert ratio == pytest.approx(10.0, rel=1e-12), ratio
    # far from the switch the width does not matter (error w exp(-1/w)-like, below 1e-12 relative)
    assert wide.normal_force(-1e-3, -1.0) == pytest.approx(narrow.normal_force(-1e-3, -1.0), rel=1e-12)


def test_smooth_cable_equals_max_within_its_bound():
    """The OCP's smooth u-SEA cable (softplus of width w, ocp.periodic.smooth_cables) is above the exact max by
    at most w ln 2 (at the kink) and by less than 1e-6 N m once |tau| > 12 w."""
    w = 0.1
    exact = ElasticTransmission(lever_ratio=3, stiffness=100.0, kind="unidirectional", pull_direction=-1)
    smooth = ElasticTransmission(lever_ratio=3, stiffness=100.0, kind="unidirectional", pull_direction=-1,
                                 slack_smoothing=w)
    th = np.linspace(-0.2, 0.2, 40001)
    err = smooth.torque(th, 0.0) - exact.torque(th, 0.0)  # pull_direction -1: torques <= 0
    assert np.all(-err >= 0) and float(np.max(-err)) == pytest.approx(w * math.log(2.0), rel=1e-6)
    far = np.abs(100.0 * th) > 12 * w
    assert float(np.max(np.abs(err[far]))) < 1e-6
