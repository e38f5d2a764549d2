"""Transcriptions on smooth problems with known solutions (STYLE 8: collocation order, toy OCP).

References
----------
- Radau IIA with s stages has classical order 2 s - 1 at the interval ends (Hairer & Wanner,
  *Solving ODEs II*, Sec. IV.5); Hermite-Simpson has order 4 (Betts, *Practical Methods for
  Optimal Control*, 2nd ed., Sec. 4.6).
- Minimum-energy double integrator x'' = u, x(0) = v(0) = 0, x(1) = 1, v(1) = 0: u*(t) = 6 - 12 t,
  J* = int u^2 dt = 12 (Bryson & Ho, *Applied Optimal Control*, Sec. 2.x; by direct integration).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from biped_ocp.ocp.nlp import Nlp
from biped_ocp.ocp.transcription import HermiteSimpson, RadauCollocation


def _oscillator_residual() -> ca.Function:
    """Implicit form of x'' = -x (harmonic oscillator, omega = 1): r = [x0' - x1, x1' + x0]."""
    x, xd, u, p = ca.SX.sym("x", 2), ca.SX.sym("xd", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    return ca.Function("osc", [x, xd, u, p], [ca.vertcat(xd[0] - x[1], xd[1] + x[0])])


def _simulate_end_error(scheme, n: int, t_end: float = 2.0) -> float:
    """Solve the collocation equations on n intervals; |x(T) - exact| at the end."""
    res = _oscillator_residual()
    nlp = Nlp()
    x = nlp.variable("x", (2, scheme.state_columns(n)), guess=0.0)
    extra = {k: nlp.variable(k, s) for k, s in scheme.extra_variables(2, n).items()}
    u = ca.MX.zeros(1, scheme.control_columns(n))
    h = ca.MX(ca.DM.ones(1, n) * (t_end / n))
    disc = scheme.discretize(res, x, u, h, ca.MX(0, 1), extra)
    for name, d in disc.defects.items():
        nlp.constrain(name, d, lb=0, ub=0)
    nlp.constrain("initial", disc.node_x[:, 0], lb=[1.0, 0.0], ub=[1.0, 0.0])
    nlp.cost("zero", ca.MX(0))
    out = nlp.solve({"ipopt.tol": 1e-12})
    assert out.success, out.status
    xf = out.values["x"][:, -1]
    exact = np.array([np.cos(t_end), -np.sin(t_end)])
    return float(np.max(np.abs(xf - exact)))


@pytest.mark.parametrize("scheme, order", [(RadauCollocation(1), 1), (RadauCollocation(2), 3),
                                           (RadauCollocation(3), 5), (HermiteSimpson(), 4)],
                         ids=["radau1", "radau2", "radau3", "hermite_simpson"])
def test_convergence_order(scheme, order):
    ns = (8, 16, 32)
    errs = [_simulate_end_error(scheme, n) for n in ns]
    rates = [np.log2(errs[i] / errs[i + 1]) for i in range(len(ns) - 1)]
    # observed order within 0.3 of the theoretical one (asymptotic regime reached at N = 16..32)
    assert abs(rates[-1] - order) < 0.3, f"{scheme}: errors {errs}, observed rates {rates}, expected {order}"


def _min_energy_double_integrator(scheme, n: int) -> tuple[float, np.ndarray, np.ndarray]:
    x, xd, u, p = ca.SX.sym("x", 2), ca.SX.sym("xd", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    res = ca.Function("di", [x, xd, u, p], [ca.vertcat(xd[0] - x[1], xd[1] - u)])
    nlp = Nlp()
    X = nlp.variable("x", (2, scheme.state_columns(n)))
    extra = {k: nlp.variable(k, s) for k, s in scheme.extra_variables(2, n).items()}
    U = nlp.variable("u", (1, scheme.control_columns(n)), lb=-100, ub=100, scale=10.0)
    h = ca.MX(ca.DM.ones(1, n) / n)
    disc = scheme.discretize(res, X, U, h, ca.MX(0, 1), extra)
    for name, d in disc.defects.items():
        nlp.constrain(name, d, lb=0, ub=0)
    nlp.constrain("start", disc.node_x[:, 0], lb=0, ub=0)
    nlp.constrain("end", disc.node_x[:, -1], lb=[1.0, 0.0], ub=[1.0, 0.0])
    pts = disc.points
    nlp.cost("energy", ca.sum2(pts.w * pts.u**2))
    out = nlp.solve({"ipopt.tol": 1e-10})
    assert out.success, out.status
    tf = nlp.function("t", [pts.t])(out.w, nlp.parameter_values).full().ravel()
    uf = nlp.function("u", [pts.u])(out.w, nlp.parameter_values).full().ravel()
    return out.objective, tf, uf


@pytest.mark.parametrize("scheme", [RadauCollocation(3), HermiteSimpson()], ids=["radau3", "hermite_simpson"])
def test_toy_ocp_known_optimum(scheme):
    j, t, u = _min_energy_double_integrator(scheme, 40)
    # J* = 12; piecewise-constant (Radau) controls on 40 intervals approximate u* = 6 - 12 t to O(h),
    # which changes J by O(h^2) = 12 * (12 / 12) / 40^2 ~ 1e-2 (the L2 error of the interval means)
    assert abs(j - 12.0) < 2e-2, f"J = {j}, expected 12"
    # the control at the evaluation points follows 6 - 12 t to within the interval's variation 12 / 40
    assert np.max(np.abs(u - (6 - 12 * t))) < 12 / 40 + 1e-6, np.max(np.abs(u - (6 - 12 * t)))
