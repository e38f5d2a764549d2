"""The units' masses in the robot's dynamics: mounts, included masses, point masses, keys."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from biped_ocp.api import load
from biped_ocp.errors import SpecError
from biped_ocp.model.biped import build_biped
from biped_ocp.model.mounts import with_point_masses
from biped_ocp.model.robot import build_robot_model, to_urdf
from biped_ocp.ocp.continuation import structure_key
from biped_ocp.spec.robot_schema import RobotDescription

ROOT = Path(__file__).resolve().parents[1]
CATALOG_PROBLEM = ROOT / "problems" / "ocp_hopping.yaml"  # the paper's units by catalog key
PAPER_PROBLEM = ROOT / "problems" / "biobiped1_hopping.yaml"  # the paper's units as explicit blocks, no masses
#: A heavier catalog unit: RE 40 150 W 48 V (148877, 0.48 kg) + GP 42 C 66:1 (203122, 0.46 kg).
HEAVY = [f"actuators.joints.{g}.{part}={key}" for g in ("hip", "knee", "ankle")
         for part, key in (("motor", "148877"), ("gearhead", "203122"))]
HEAVY_KG, INCLUDED_KG = 0.48 + 0.46, 0.26 + 0.19
TOL = 1e-12


#: The shipped robot with its units' mounts (the other shipped robot files have none).
MOUNTED = ["robot=robots/biobiped1_unit_masses.yaml"]


def _biped(path: Path, overrides=()):
    loaded = load(path, [*MOUNTED, *overrides])
    return loaded, build_biped(loaded.problem, loaded.base_dir)


def _without_mounts(description: RobotDescription) -> RobotDescription:
    joints = [j.model_copy(update={"actuator_mount": None}) for j in description.joints]
    return description.model_copy(update={"joints": joints, "included_actuator_mass_kg": {}})


def _mass_matrix(model: pin.Model, q: np.ndarray) -> np.ndarray:
    return pin.crba(model, model.createData(), q)


def _random_q(model: pin.Model) -> np.ndarray:
    return np.random.default_rng(7).uniform(-0.5, 0.5, model.nq)


def test_paper_units_leave_the_model_unchanged():
    _, biped = _biped(CATALOG_PROBLEM)
    plain = build_robot_model(_without_mounts(biped.robot.description), biped.robot.base_axes)
    assert all(m.net == 0.0 and m.unit == pytest.approx(INCLUDED_KG, abs=TOL) for m in biped.robot.unit_masses)
    assert abs(biped.mass - plain.total_mass) <= TOL and abs(biped.mass - 9.2) <= TOL
    q = _random_q(plain.model)
    assert np.max(np.abs(_mass_matrix(biped.robot.model, q) - _mass_matrix(plain.model, q))) <= TOL
    for a, b in zip(biped.robot.model.inertias, plain.model.inertias):  # bit for bit: no point mass added
        assert a.mass == b.mass and np.array_equal(a.lever, b.lever) and np.array_equal(a.inertia, b.inertia)


def test_unknown_unit_mass_keeps_the_link_masses():
    _, biped = _biped(PAPER_PROBLEM)
    assert all(m.unit is None and m.net == 0.0 for m in biped.robot.unit_masses)
    assert abs(biped.mass - 9.2) <= TOL
    assert "mass not known: the link masses' own" in biped.summary()


def _thigh_by_hand(unit_kg: float) -> tuple[float, np.ndarray, np.ndarray]:
    """BioBiped1's thigh (0.9 kg cylinder r 30 mm, l 330 mm, centre 165 mm below the hip) with a point
    mass unit_kg - 0.45 kg 60 mm below the hip: sums written out, not the model's code."""
    m, r, h, c = 0.9, 0.030, 0.33, -0.165
    d, z = unit_kg - INCLUDED_KG, -0.06
    mass = m + d
    cz = (m * c + d * z) / mass
    transverse = m * (3 * r**2 + h**2) / 12 + m * (c - cz) ** 2 + d * (z - cz) ** 2
    axial = m * r**2 / 2
    return mass, np.array([0.0, 0.0, cz]), np.diag([transverse, transverse, axial])


def test_heavier_unit_adds_its_mass_difference():
    _, heavy = _biped(CATALOG_PROBLEM, HEAVY)
    robot = heavy.robot
    net = HEAVY_KG - INCLUDED_KG
    assert abs(heavy.mass - (9.2 + 6 * net)) <= TOL
    assert robot.added_mass == pytest.approx({"trunk": 2 * net, "thigh_r": net, "shank_r": net,
                                              "thigh_l": net, "shank_l": net}, abs=TOL)
    mass, com, inertia = _thigh_by_hand(HEAVY_KG)
    body = robot.model.inertias[robot.model.getJointId("hip_r")]
    assert abs(body.mass - mass) <= TOL
    assert np.max(np.abs(body.lever - com)) <= TOL
    assert np.max(np.abs(body.inertia - inertia)) <= TOL  # kg m^2, the thigh's inertia is ~1e-2
    _, paper = _biped(CATALOG_PROBLEM)
    q = _random_q(robot.model)
    assert np.max(np.abs(_mass_matrix(robot.model, q) - _mass_matrix(paper.robot.model, q))) > 1e-3


def test_trunk_with_two_hip_units_by_hand():
    _, heavy = _biped(CATALOG_PROBLEM, HEAVY)
    net = HEAVY_KG - INCLUDED_KG
    m = 4.7
    mass = m + 2 * net
    cz = (m * 0.135 + 2 * net * 0.05) / mass  # the two units at y = -+0.05 m, z = 0.05 m
    box = m / 12 * np.diag([0.15**2 + 0.27**2, 0.10**2 + 0.27**2, 0.10**2 + 0.15**2])
    shift = np.diag([m * (0.135 - cz) ** 2 + 2 * net * (0.05**2 + (0.05 - cz) ** 2),
                     m * (0.135 - cz) ** 2 + 2 * net * (0.05 - cz) ** 2, 2 * net * 0.05**2])
    body = heavy.robot.model.inertias[heavy.robot.model.getJointId("base_z")]
    assert abs(body.mass - mass) <= TOL and abs(body.lever[2] - cz) <= TOL
    assert np.max(np.abs(body.inertia - (box + shift))) <= TOL


def test_explicit_blocks_with_masses():
    masses = [f"actuators.joints.hip.{part}.mass_kg={kg}" for part, kg in (("motor", 0.5), ("gearhead", 0.3))]
    _, biped = _biped(PAPER_PROBLEM, masses)
    hips = [m for m in biped.robot.unit_masses if m.joint.startswith("hip")]
    others = [m for m in biped.robot.unit_masses if not m.joint.startswith("hip")]
    assert all(m.unit == pytest.approx(0.8, abs=TOL) for m in hips) and all(m.unit is None for m in others)
    assert abs(biped.mass - (9.2 + 2 * (0.8 - INCLUDED_KG))) <= TOL


def test_urdf_carries_the_unit_masses():
    _, heavy = _biped(CATALOG_PROBLEM, HEAVY)
    model = pin.buildModelFromXML(to_urdf(heavy.robot))
    q = np.zeros(model.nq)
    mine = _mass_matrix(heavy.robot.model, np.zeros(heavy.nq))
    assert np.max(np.abs(_mass_matrix(model, q) - mine)) <= 1e-9


def test_keys_follow_the_unit_masses():
    """A cached NLP or simulator must not serve a robot of other link masses: two units of different mass
    give different keys, the same unit the same key."""
    loaded_a, a = _biped(CATALOG_PROBLEM)
    loaded_b, b = _biped(CATALOG_PROBLEM)
    loaded_h, h = _biped(CATALOG_PROBLEM, HEAVY)
    assert structure_key(loaded_a, a, None) == structure_key(loaded_b, b, None)
    assert structure_key(loaded_a, a, None) != structure_key(loaded_h, h, None)
    assert a.fingerprint == b.fingerprint != h.fingerprint


def test_link_lighter_than_a_gram_is_refused():
    with pytest.raises(SpecError, match="allowed: at least 0.001 kg"):
        with_point_masses("thigh", 0.9, np.zeros(3), np.eye(3) * 1e-3, [(-0.8995, np.zeros(3))])


def test_unphysical_inertia_is_refused():
    rod = np.diag([1e-2, 1e-2, 1e-6])  # a 1 kg thin rod along z
    with pytest.raises(SpecError, match="not a body's"):
        with_point_masses("thigh", 1.0, np.zeros(3), rod, [(-0.5, np.array([0.0, 0.0, 0.2]))])


@pytest.mark.parametrize(("override", "where", "fragment"), [
    ("robot.joints.1.actuator_mount.link=thigh", "override", "did you mean 'thigh_r'"),
    ("robot.links.0.mass_kg=0.8", "override", "hold 0.9 kg of it"),
    ("robot.joints.0.group=null", "biobiped1_unit_masses.yaml:41", "has no group"),
    ("robot.included_actuator_mass_kg.knee=0.899", "biobiped1_unit_masses.yaml:23", "not a body's"),  # at model build
])
def test_bad_mounts_are_located(override, where, fragment):
    with pytest.raises(SpecError, match=fragment) as exc:
        load(CATALOG_PROBLEM, [*MOUNTED, override])
    assert (override if where == "override" else where) in str(exc.value)


def _robot_data(**changes) -> dict:
    data = load(CATALOG_PROBLEM, MOUNTED).problem.robot.model_dump()
    data.update(changes)
    return data


def test_included_mass_key_names_a_mounted_joint_or_group():
    data = _robot_data(included_actuator_mass_kg={"hip": 0.45, "knee": 0.45, "ankle": 0.45, "kne": 0.1})
    with pytest.raises(ValueError, match="did you mean 'knee'"):
        RobotDescription.model_validate(data)


def test_mount_needs_an_included_mass():
    data = _robot_data(included_actuator_mass_kg={"hip": 0.45, "knee": 0.45, "ankle_r": 0.45})
    with pytest.raises(ValueError, match="'ankle_l' has a mount but no included_actuator_mass_kg entry"):
        RobotDescription.model_validate(data)


def test_joint_entry_before_group_entry():
    data = _robot_data(included_actuator_mass_kg={"hip": 0.45, "knee": 0.45, "ankle": 0.45, "ankle_r": 0.3})
    robot = RobotDescription.model_validate(data)
    loaded = load(CATALOG_PROBLEM, MOUNTED)
    problem = loaded.problem.model_copy(update={"robot": robot})
    masses = {m.joint: m for m in build_biped(problem, loaded.base_dir).robot.unit_masses}
    assert masses["ankle_r"].net == pytest.approx(INCLUDED_KG - 0.3, abs=TOL) and masses["ankle_l"].net == 0.0


def test_verbs_that_swap_units_refuse_a_mounted_robot():
    """size, compare and unit sweeps judge candidates on the problem's link masses (with_unit keeps the robot
    model): on a robot whose masses follow its units they would disagree with run and optimize, so they refuse
    it with a message naming the mounted joints; the shipped BioBiped1 file has no mounts and is accepted."""
    from biped_ocp.catalog import load_catalog
    from biped_ocp.errors import UserError
    from biped_ocp.sizing.job import with_unit

    catalog = load_catalog()
    _, mounted = _biped(CATALOG_PROBLEM)
    with pytest.raises(UserError, match="declare actuator_mount"):
        with_unit(mounted, catalog, "148877", "203122", {"hip": 3.0, "knee": 3.0, "ankle": 3.0})
    plain = build_biped(load(CATALOG_PROBLEM).problem, ROOT / "problems")
    assert with_unit(plain, catalog, "148877", "203122", {"hip": 3.0, "knee": 3.0, "ankle": 3.0}).units[0].motor.mass == 0.48
