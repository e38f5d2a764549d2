"""The benchmark's baseline (benchmarks/baseline_scipy.py) models the same system as the project.

- fast: the baseline's Python + Pinocchio right-hand sides of steps 1 and 3 (``pin.aba``, Pinocchio
  frame kinematics, the project's numeric contact and actuator methods) equal the right-hand sides the
  project actually integrates (the CasADi expressions and parameter values handed to the
  ``Simulator`` by ``steps.stiff_robot`` / ``steps.elastic_robot``) at random seeded states with feet in the ground and
  saturated and unsaturated voltages, to 1e-9 relative;
- slow: the two full pipelines on 0.32 s of hopping (one cycle) give the same voltages, GRF and base
  height within tolerances justified below.

No timings are asserted (SPEC section 4: benchmarks print figures, tests do not time).
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

ROOT = Path(__file__).resolve().parents[1]

import biped_ocp.pipeline.steps as steps  # noqa: E402
from benchmarks.baseline_scipy import PinocchioBiped, run_baseline, smooth_clip_np  # noqa: E402
from biped_ocp.model.biped import build_biped  # noqa: E402
from biped_ocp.pipeline.run import build_reference, initial_state, output_grid  # noqa: E402
from biped_ocp.results import Trajectory  # noqa: E402

RTOL = 1e-9


class _Captured(Exception):
    """Raised by the stand-in simulator once it has the right-hand side and its parameter values."""


def _capture_ode(monkeypatch, call):
    """The (x, t, ode, p, p_value) a pipeline step hands to its ``Simulator``, without integrating.

    Call it with a freshly built model: the step caches the (stand-in) simulator in ``biped.cache``.
    """
    seen = {}

    class CapturingSimulator:
        def __init__(self, x, t, ode, settings, dt, n_out, p=None, **kw):
            seen.update(x=x, t=t, ode=ode, p=ca.SX(0, 1) if p is None else p)

        def run(self, x0, tgrid, p_value=None):
            seen["p_value"] = np.zeros(0) if p_value is None else np.asarray(p_value, dtype=float).ravel()
            raise _Captured

    monkeypatch.setattr(steps, "Simulator", CapturingSimulator)
    with pytest.raises(_Captured):
        call()
    return seen


def _ground_state(biped, reference, rng, depth):
    """Random joint angles near the reference, base low enough that the lowest point is ``depth`` deep."""
    q = np.zeros(biped.nq)
    q_d, _, _ = reference.evaluate(np.array([rng.uniform(0.0, reference.period_s)]))
    q[biped.actuated_index] = q_d[0] + rng.normal(scale=0.05, size=biped.na)
    axes = biped.robot.base_axes
    q[axes.index("z")] = biped.standing_height(q[biped.n_base:], -depth)
    if "x" in axes:
        q[axes.index("x")] = rng.uniform(-0.5, 0.5)
    v = rng.normal(scale=0.3, size=biped.nq)
    return q, v


def _assert_close(name, base, proj):
    base, proj = np.asarray(base, dtype=float).ravel(), np.asarray(proj, dtype=float).ravel()
    scale = max(np.abs(proj).max(), 1e-300)
    err = np.abs(base - proj).max() / scale
    assert err <= RTOL, f"{name}: baseline vs project differ by {err:.3g} relative to max |project| = {scale:.3g}"


@pytest.mark.parametrize("motion", ["hopping", "running"])
def test_baseline_rhs_equals_project_rhs(motion, request, monkeypatch):
    loaded = request.getfixturevalue(f"{motion}_loaded")
    biped = build_biped(loaded.problem, loaded.base_dir)  # own instance: the stand-in simulator lands in its cache
    monkeypatch.setenv("BIPED_OCP_NO_COMPILE", "1")  # the SX function itself; nothing to compile
    settings = loaded.problem.pipeline
    reference = build_reference(loaded, biped)
    rhs = PinocchioBiped(biped, reference, settings)
    rng = np.random.default_rng(20110925)
    tgrid = output_grid(0.01, settings.integrator.output_step_s)
    x0 = initial_state(loaded, biped, reference)

    # step 1: stiff robot, (q, v) -> (v, a)
    got = _capture_ode(monkeypatch, lambda: steps.stiff_robot(biped, reference, settings, x0, tgrid))
    f1 = ca.Function("f1", [got["t"], got["x"], got["p"]], [got["ode"]])
    n_contact_checked = 0
    for depth in (1e-3, 3e-3, -0.02):  # in the ground, deeper, in the air
        q, v = _ground_state(biped, reference, rng, depth)
        t = float(rng.uniform(0.0, 0.3))
        x = np.concatenate([q, v])
        _assert_close(f"step-1 rhs, depth {depth}", rhs.stiff_rhs(t, x), f1(t, x, got["p_value"]))
        # the contact forces themselves, against the project's CasADi contact function
        forces, tau_ext = rhs.contact(q, v)
        f_ca, tau_ca = biped.contact_forces(q, v)
        _assert_close("contact forces", forces, f_ca)
        _assert_close("contact generalized forces", tau_ext, tau_ca)
        n_contact_checked += int(np.abs(forces[2]).max() > 1.0)
        # and the rigid-body dynamics alone: pin.aba vs the CasADi forward dynamics
        tau = rng.normal(scale=10.0, size=biped.nq)
        _assert_close("forward dynamics", pin.aba(rhs.model, rhs.data, q, v, tau),
                      biped.dynamics.forward_dynamics(q, v, tau))
    assert n_contact_checked >= 2, "the states must load the contact for the comparison to mean anything"

    # step 3: elastic robot with sampled theta_c, dtheta_c, tau_mc (interpolated between samples)
    na = biped.na
    times = tgrid
    theta_c = x0[biped.actuated_index] + rng.normal(scale=0.05, size=(len(times), na))
    computed = Trajectory(times, {"theta_c": theta_c, "dtheta_c": rng.normal(scale=2.0, size=(len(times), na)),
                                  "tau_mc": rng.normal(scale=20.0, size=(len(times), na))},
                          {k: biped.actuated for k in ("theta_c", "dtheta_c", "tau_mc")})
    lay = steps.elastic_layout(biped)
    us = biped.supply_voltage
    got = _capture_ode(monkeypatch, lambda: steps.elastic_robot(biped, computed, settings, np.zeros(lay.size), times))
    f3 = ca.Function("f3", [got["t"], got["x"], got["p"]], [got["ode"]])
    rhs.set_computed(computed)
    saturated = unsaturated = 0
    for depth in (1e-3, 2e-3, -0.02):
        q, v = _ground_state(biped, reference, rng, depth)
        x = np.zeros(lay.size)
        x[lay["q"]], x[lay["v"]] = q, v
        x[lay["theta"]] = q[biped.actuated_index] + rng.normal(scale=0.1, size=na)
        # motor speeds whose back-EMF spans +-1.5 x the supply: both sides of the clip
        emf_per_rad_s = np.array([u.motor.back_emf_constant * u.total_ratio for u in biped.units])
        x[lay["dtheta"]] = v[biped.actuated_index] + rng.uniform(-1.5, 1.5, size=na) * us / emf_per_rad_s
        t = float(rng.uniform(times[1], times[-2]))  # between samples
        _assert_close(f"step-3 rhs, depth {depth}", rhs.elastic_rhs(t, x), f3(t, x, got["p_value"]))
        u_cmd = rhs.elastic_terms(t, x)["voltage_cmd"]
        saturated += int(np.sum(np.abs(u_cmd) > us))
        unsaturated += int(np.sum(np.abs(u_cmd) < us))
    assert saturated and unsaturated, "the states must exercise both sides of the supply clip"


def test_smooth_clip_numpy_matches_casadi():
    x = np.linspace(-40.0, 40.0, 801)
    sym = ca.SX.sym("x")
    f = ca.Function("clip", [sym], [steps.smooth_clip(sym, 24.0, 0.05)])
    _assert_close("smooth clip", smooth_clip_np(x, 24.0, 0.05), np.array(f.map(len(x))(x)).ravel())
    np.testing.assert_array_equal(smooth_clip_np(x, 24.0, 0.0), np.clip(x, -24.0, 24.0))


# Tolerances of the full-pipeline comparison (0.32 s of hopping, both at the problem's rtol 1e-4 /
# atol 1e-6). Neither result is exact, so the bounds are set by integration error: in development
# the project at rtol 1e-4 differed from the project at rtol 1e-7 by up to 0.27 V in the step-3
# voltage (RMS 0.06 V) and 0.7 mm in the final base height, the baseline from that tight run by only
# 0.02 V; project and baseline agreed to 0.27 V max / 0.07 V RMS, peak |U| to 0.11 V, peak GRF to
# 0.1 %, base height to 0.7 mm. The bounds are about 3x those figures. What they catch (measured by
# perturbing the baseline only): feedforward left out (max |dU| 23 V), theta_c read 1 ms late (3.7 V),
# derivative filter at 20 Hz instead of 10 Hz (31 V), supply 23 V instead of 24 V (peak |U| off by
# 1 V). What they do not catch: a 10 % change of a motor PD gain or of the contact stiffness moves
# these figures by less than their integration error (<= 0.5 V, 1 % GRF); such model differences are
# excluded by test_baseline_rhs_equals_project_rhs at 1e-9 instead.
MAX_DU_V = 1.0          # any joint, any sample: ~4 % of the 24 V supply
RMS_DU_V = 0.2
PEAK_U_V = 0.5
PEAK_GRF_REL = 0.02
BASE_Z_M = 2e-3


@pytest.mark.slow
def test_baseline_pipeline_agrees_with_project(hopping_loaded, hopping_biped):
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.spec.loader import load_problem

    loaded = load_problem(hopping_loaded.path, ["pipeline.duration_s=0.32"])
    proj = run_pipeline(loaded, hopping_biped)
    base = run_baseline(loaded, hopping_biped)
    assert proj.status == "ok", proj.metadata.messages
    assert base.success, base.stats
    np.testing.assert_allclose(base.elastic.time, proj.elastic.time)
    du = np.abs(base.elastic["voltage"] - proj.elastic["voltage"])
    assert du.max() <= MAX_DU_V, f"max |dU| = {du.max():.3f} V"
    assert np.sqrt(np.mean(du**2)) <= RMS_DU_V
    np.testing.assert_allclose(np.abs(base.elastic["voltage"]).max(0), np.abs(proj.elastic["voltage"]).max(0),
                               atol=PEAK_U_V)
    for step in ("stiff", "elastic"):
        pb = getattr(base, step)["grf_z"].max(0)
        pp = getattr(proj, step)["grf_z"].max(0)
        np.testing.assert_allclose(pb, pp, rtol=PEAK_GRF_REL, err_msg=f"peak GRF, {step}")
        z = hopping_biped.robot.coordinate_names.index("base_z")
        assert abs(getattr(base, step)["q"][-1, z] - getattr(proj, step)["q"][-1, z]) <= BASE_Z_M
