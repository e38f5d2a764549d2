"""BioBiped1 model, URDF round trip, and CasADi dynamics against Pinocchio (STYLE 8, 10)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from biped_ocp.model.rigid_body import CasadiDynamics, ldl_solve
from biped_ocp.model.robot import build_robot_model, write_urdf
from biped_ocp.spec.robot_schema import RobotDescription

N_STATES = 100
REL_TOL = 1e-9


def test_biobiped1_mass_and_ranges(running_biped):
    robot = running_biped.robot
    assert abs(robot.total_mass - 9.2) < 1e-12, robot.total_mass
    expected = {"hip": (-10, 50), "knee": (-90, 0), "ankle": (-60, 20)}
    for name in robot.joint_names:
        k = robot.q_index(name)
        lo, hi = expected[name.split("_")[0]]
        assert math.isclose(math.degrees(robot.lower_limits[k]), lo, abs_tol=1e-12), name
        assert math.isclose(math.degrees(robot.upper_limits[k]), hi, abs_tol=1e-12), name
    # links are cylinders of radius 20-40 mm (paper Fig. 3), the trunk a box
    for link in robot.description.links:
        if link.shape.kind == "cylinder":
            assert 0.020 <= link.shape.radius_m <= 0.040, link.name


def test_base_constraint_per_motion(hopping_biped, running_biped):
    assert hopping_biped.robot.base_axes == ("z",)
    assert running_biped.robot.base_axes == ("x", "z")
    assert hopping_biped.nq == 7 and running_biped.nq == 8


@pytest.mark.parametrize("fixture", ["hopping_biped", "running_biped"])
def test_urdf_round_trip_mass_matrix(fixture, request, tmp_path):
    biped = request.getfixturevalue(fixture)
    robot = biped.robot
    path = write_urdf(robot, tmp_path / "robot.urdf")
    loaded = pin.buildModelFromUrdf(str(path))
    assert loaded.nq == robot.nq
    names = [loaded.names[i] for i in range(1, loaded.njoints)]
    perm = [names.index(n) for n in robot.coordinate_names]  # URDF order -> ours
    rng = np.random.default_rng(7)
    d1, d2 = robot.model.createData(), loaded.createData()
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, robot.nq)
        q2 = np.zeros(robot.nq)
        q2[perm] = q
        m1 = pin.crba(robot.model, d1, q)
        m1 = np.triu(m1) + np.triu(m1, 1).T
        m2 = pin.crba(loaded, d2, q2)
        m2 = np.triu(m2) + np.triu(m2, 1).T
        err = np.abs(m1 - m2[np.ix_(perm, perm)]).max()
        assert err < 1e-12, f"mass matrix differs by {err:.3e}"


def random_chain(seed: int, n: int = 7) -> RobotDescription:
    """A 3-D tree of n links with random revolute/prismatic joints about random axes."""
    rng = np.random.default_rng(seed)
    links = [{"name": "l0", "mass_kg": 1.0, "shape": {"kind": "box", "size_m": [0.2, 0.1, 0.3]}}]
    joints = []
    for i in range(1, n):
        axis = rng.normal(size=3)
        if i % 3 == 0:  # also aligned axes (RX/RY/RZ, PX/PY/PZ)
            axis = np.eye(3)[i % 3]
        kind = "prismatic" if i % 4 == 2 else "revolute"
        shape = ({"kind": "cylinder", "radius_m": float(rng.uniform(0.02, 0.05)), "length_m": float(rng.uniform(0.1, 0.4)),
                  "axis": rng.normal(size=3).tolist(), "center_m": rng.uniform(-0.2, 0.2, 3).tolist()}
                 if i % 2 else {"kind": "box", "size_m": rng.uniform(0.05, 0.3, 3).tolist(),
                                "center_m": rng.uniform(-0.2, 0.2, 3).tolist()})
        links.append({"name": f"l{i}", "mass_kg": float(rng.uniform(0.2, 2.0)), "shape": shape})
        parent = f"l{int(rng.integers(0, i))}"
        joints.append({"name": f"j{i}", "type": kind, "parent": parent, "child": f"l{i}",
                       "origin_m": rng.uniform(-0.3, 0.3, 3).tolist(), "axis": axis.tolist()})
    return RobotDescription.model_validate({"name": f"chain{seed}", "base_link": "l0", "links": links,
                                            "joints": joints})


def _models():
    from pathlib import Path

    from biped_ocp.spec.loader import load_robot

    bio = load_robot(Path(__file__).resolve().parents[1] / "problems" / "robots" / "biobiped1.yaml")
    yield "biobiped1_running", build_robot_model(bio, ("x", "z")).model
    yield "biobiped1_hopping", build_robot_model(bio, ("z",)).model
    yield "random_chain_fixed", build_robot_model(random_chain(1)).model
    yield "random_chain_floating_xyz", build_robot_model(random_chain(2), ("x", "y", "z")).model


@pytest.mark.parametrize("name,model", list(_models()), ids=lambda x: x if isinstance(x, str) else "")
def test_casadi_dynamics_match_pinocchio(name, model):
    dyn = CasadiDynamics(model)
    data = model.createData()
    rng = np.random.default_rng(42)
    worst = {"rnea": 0.0, "crba": 0.0, "aba": 0.0}
    kinds = {model.joints[i].shortname() for i in range(1, model.njoints)}
    for _ in range(N_STATES):
        q, v, a = rng.uniform(-1.5, 1.5, (3, model.nq))
        tau_pin = pin.rnea(model, data, q, v, a)
        tau_ca = np.array(dyn.inverse_dynamics(q, v, a)).ravel()
        worst["rnea"] = max(worst["rnea"], np.abs(tau_pin - tau_ca).max() / max(1.0, np.abs(tau_pin).max()))
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        m_ca = np.array(dyn.mass_matrix(q))
        worst["crba"] = max(worst["crba"], np.abs(m_pin - m_ca).max() / max(1.0, np.abs(m_pin).max()))
        acc_pin = pin.aba(model, data, q, v, tau_pin * 0.3 + a)
        acc_ca = np.array(dyn.forward_dynamics(q, v, tau_pin * 0.3 + a)).ravel()
        worst["aba"] = max(worst["aba"], np.abs(acc_pin - acc_ca).max() / max(1.0, np.abs(acc_pin).max()))
    assert all(w < REL_TOL for w in worst.values()), f"{name} ({sorted(kinds)}): worst relative errors {worst}"


def test_random_chain_covers_joint_kinds():
    model = build_robot_model(random_chain(1)).model
    kinds = {model.joints[i].shortname() for i in range(1, model.njoints)}
    assert {"JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= kinds, kinds
    assert kinds & {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelPX", "JointModelPY", "JointModelPZ"}


def test_gravity_and_com(running_biped):
    dyn = running_biped.dynamics
    model = running_biped.robot.model
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-1, 1, model.nq)
        g_pin = pin.computeGeneralizedGravity(model, data, q)
        assert np.allclose(np.array(dyn.gravity_forces(q)).ravel(), g_pin, rtol=1e-12, atol=1e-10)
        c_pin = pin.centerOfMass(model, data, q)
        assert np.allclose(np.array(dyn.center_of_mass(q)).ravel(), c_pin, atol=1e-12)


@pytest.mark.parametrize("fixture", ["running_biped", "hopping_biped"])
def test_contact_jacobians_against_finite_differences_and_pinocchio(fixture, request):
    biped = request.getfixturevalue(fixture)
    model = biped.robot.model
    data = model.createData()
    fun = biped.contact_points
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(10):
        q, v = rng.uniform(-1, 1, (2, model.nq))
        p, dp, jac = (np.array(x) for x in fun(q, v))
        fd = np.zeros_like(jac)
        for k in range(model.nq):
            e = np.zeros(model.nq)
            e[k] = h
            fd[:, k] = (np.array(fun(q + e, v)[0]).ravel(order="F") - np.array(fun(q - e, v)[0]).ravel(order="F")) / (2 * h)
        assert np.abs(fd - jac).max() < 1e-8, f"Jacobian vs central differences: {np.abs(fd - jac).max():.2e}"
        pin.framesForwardKinematics(model, data, q)
        for i, frame in enumerate(biped.robot.contact_frames):
            fid = model.getFrameId(frame)
            assert np.allclose(p[:, i], data.oMf[fid].translation, atol=1e-12)
            j_pin = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
            assert np.allclose(jac[3 * i:3 * i + 3], j_pin, atol=1e-12)
            assert np.allclose(dp[:, i], j_pin @ v, atol=1e-12)


def test_ldl_solve_closed_form():
    rng = np.random.default_rng(5)
    a = rng.normal(size=(6, 6))
    m = a @ a.T + 6 * np.eye(6)
    b = rng.normal(size=6)
    x = np.array(ldl_solve(ca.DM(m), ca.DM(b))).ravel()
    assert np.abs(m @ x - b).max() < 1e-12


def test_summary_lists_reflected_inertia(hopping_biped):
    text = hopping_biped.summary()
    assert "7 DoF" in text and "9.200 kg" in text
    # I* = z^2 (I_m + I_g) = 198^2 * (3.3e-6 + 7e-8) = 0.1321 kg m^2 (hopping n_p = 3)
    assert "I*=0.1321" in text
