"""URDF import: the tool's own export read back, a hand-written robot, and a third-party robot (Bolt).

Each import is checked against Pinocchio's own parser and reduction (``buildModelFromUrdf`` then
``buildReducedModel``) and against the model it came from, at seeded random states.
"""

from __future__ import annotations

import importlib.metadata
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from biped_ocp.model.rigid_body import CasadiDynamics
from biped_ocp.model.robot import build_robot_model, contact_frame_names, to_urdf
from biped_ocp.model.urdf_import import compare_with_reference, pinocchio_agreement, pinocchio_reduced_model
from biped_ocp.spec.loader import load_problem, load_robot
from biped_ocp.spec.robot_schema import RobotDescription
from biped_ocp.spec.urdf_reduce import reduce_urdf, resolve_urdf_path
from biped_ocp.spec.urdf_schema import UrdfRobot
from biped_ocp.spec.urdf_xml import read_urdf

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "urdf"
KANGAROO = DATA / "kangaroo_hopping.yaml"
BOLT = ROOT / "problems" / "bolt_hopping.yaml"
BOLT_PACKAGE_PATH = "package://example-robot-data/robots/bolt_description/robots/bolt.urdf"
BOLT_JOINTS = {"FL_HFE": {"group": "hip"}, "FL_KFE": {"group": "knee"}, "FR_HFE": {"group": "hip"},
               "FR_KFE": {"group": "knee"}}
BOLT_CONTACTS = [{"name": "foot_l", "frame": "FL_FOOT", "foot": "left"},
                 {"name": "foot_r", "frame": "FR_FOOT", "foot": "right"}]


def _installed_bolt() -> Path:
    """bolt.urdf as installed by the example-robot-data package (the test extra)."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install -e '.[test]')")
    hit = [f for f in files if str(f).endswith("bolt_description/robots/bolt.urdf")]
    assert hit, "example-robot-data ships no bolt.urdf"
    return Path(hit[0].locate())


def _import(decl: dict, base: Path = DATA) -> RobotDescription:
    d = UrdfRobot.model_validate(decl)
    path, why = resolve_urdf_path(d, base)
    assert path is not None, why
    robot, problems = reduce_urdf(read_urdf(path), d)
    assert not problems, problems
    return robot


def _round_trip_errors(original, imported, states: int = 20, seed: int = 3) -> tuple[float, float, float]:
    """max |dM|, |dRNEA|, |dp_contact| between two RobotModels of the same coordinates."""
    assert original.coordinate_names == imported.coordinate_names
    rng = np.random.default_rng(seed)
    d1, d2 = original.model.createData(), imported.model.createData()
    worst = np.zeros(3)
    for _ in range(states):
        q, v, a = (rng.uniform(-1.0, 1.0, original.nq) for _ in range(3))
        m1, m2 = pin.crba(original.model, d1, q), pin.crba(imported.model, d2, q)
        m1, m2 = (np.triu(m) + np.triu(m, 1).T for m in (m1, m2))
        t1, t2 = pin.rnea(original.model, d1, q, v, a), pin.rnea(imported.model, d2, q, v, a)
        pin.framesForwardKinematics(original.model, d1, q)
        pin.framesForwardKinematics(imported.model, d2, q)
        dp = max(np.abs(d1.oMf[original.model.getFrameId(f)].translation
                        - d2.oMf[imported.model.getFrameId(f)].translation).max() for f in original.contact_frames)
        worst = np.maximum(worst, [np.abs(m1 - m2).max(), np.abs(t1 - t2).max(), dp])
    return tuple(float(x) for x in worst)


def _export_declaration(robot, path: Path) -> dict:
    """The import declaration of a URDF written by ``model --urdf``: every joint kept, contacts by frame."""
    frames = contact_frame_names(robot)
    return {"urdf": str(path),
            "joints": {j.name: {"group": j.group} for j in robot.description.joints},
            "contacts": [{"name": c.name, "frame": frames[c.name][0], "foot": c.foot}
                         for c in robot.description.contacts]}


# ------------------------------------------------------------------ the tool's own export


@pytest.mark.parametrize("robot_file, base_axes", [("biobiped1.yaml", ("x", "z")), ("biobiped1.yaml", ("z",)),
                                                   ("one_leg_hopper.yaml", ("z",)),
                                                   ("biobiped1_built.yaml", ("x", "z"))])
def test_export_read_back_is_the_same_robot(robot_file, base_axes, tmp_path):
    original = build_robot_model(load_robot(ROOT / "problems" / "robots" / robot_file), base_axes)
    path = tmp_path / "robot.urdf"
    path.write_text(to_urdf(original))
    imported = _import(_export_declaration(original, path))
    assert imported.base_link == original.description.base_link
    back = build_robot_model(imported, base_axes)
    dm, drnea, dp = _round_trip_errors(original, back)
    assert dm < 1e-12 and drnea < 1e-12 and dp < 1e-12, (dm, drnea, dp)
    assert [j.group for j in imported.joints] == [j.group for j in original.description.joints]
    assert any("base:" in s for s in imported.reduction)


def test_export_writes_contact_points_as_frames(hopping_biped, tmp_path):
    robot = hopping_biped.robot
    path = tmp_path / "robot.urdf"
    path.write_text(to_urdf(robot))
    loaded = pin.buildModelFromUrdf(str(path))
    frames = contact_frame_names(robot)
    q = np.linspace(-0.5, 0.5, robot.nq)
    names = [loaded.names[i] for i in range(1, loaded.njoints)]
    q2 = np.zeros(loaded.nq)
    q2[[names.index(n) for n in robot.coordinate_names]] = q
    d1, d2 = robot.model.createData(), loaded.createData()
    pin.framesForwardKinematics(robot.model, d1, q)
    pin.framesForwardKinematics(loaded, d2, q2)
    for c in robot.contact_frames:
        fid = loaded.getFrameId(frames[c][0])
        assert fid < len(loaded.frames), f"no frame {frames[c][0]!r} in the export"
        err = np.abs(d1.oMf[robot.model.getFrameId(c)].translation - d2.oMf[fid].translation).max()
        assert err < 1e-12


# ------------------------------------------------------------------ a hand-written robot


def test_kangaroo_reduction_states_what_it_did():
    robot = load_problem(KANGAROO).problem.robot
    text = "\n".join(robot.reduction)
    assert "float (floating)" in text and "replaced" in text
    assert "ankle_l at 10 deg" in text and "shoulder at 20 deg" in text and "wrist at 0.5 x shoulder + 0.1 (mimic)" in text
    assert "continuous joint knee_l" in text
    assert [j.name for j in robot.joints] == ["hip_l", "knee_l", "hip_r", "knee_r"]
    assert robot.joints[1].range_deg == (-120.0, 0.0) and robot.joints[0].origin_rotation is not None
    assert math.isclose(robot.total_mass_kg, 3.0 + 2 * (0.8 + 0.5 + 0.2) + 0.3 + 0.1)


def _decl_of(problem_file: Path) -> UrdfRobot:
    from biped_ocp.spec.yaml_io import _plain, _read_yaml

    return UrdfRobot.model_validate(_plain(_read_yaml(problem_file)["robot"]))


def test_kangaroo_matches_pinocchio_reduced_model():
    decl = _decl_of(KANGAROO)
    robot = build_robot_model(load_problem(KANGAROO).problem.robot, ())
    reference = pinocchio_reduced_model(DATA / "kangaroo.urdf", decl)
    agreement = compare_with_reference(robot, reference, {"toe_r": ("foot_r", np.array([0.09, 0.0, -0.05]))})
    assert agreement.worst() < 1e-12, agreement


def test_loaded_problem_carries_the_import_for_the_pinocchio_check():
    loaded = load_problem(KANGAROO)
    decl, path = loaded.robot_import
    assert path == DATA / "kangaroo.urdf" and "hip_l" in decl.joints
    agreement = pinocchio_agreement(build_robot_model(loaded.problem.robot, ("z",)), decl, path)
    assert agreement.worst() < 1e-12 and agreement.states == 20
    assert load_problem(ROOT / "problems" / "one_leg_hopping.yaml").robot_import is None


def test_kangaroo_sphere_contacts_are_the_lowest_points_at_zero():
    decl = _decl_of(KANGAROO)
    robot = build_robot_model(load_problem(KANGAROO).problem.robot, ())
    reference = pinocchio_reduced_model(DATA / "kangaroo.urdf", decl)
    d, dr = robot.model.createData(), reference.createData()
    pin.framesForwardKinematics(robot.model, d, np.zeros(robot.nq))
    pin.framesForwardKinematics(reference, dr, pin.neutral(reference))
    for name, foot, center in (("heel_l", "foot_l", (-0.03, 0, -0.03)), ("toe_l", "foot_l", (0.09, 0, -0.03)),
                               ("heel_r", "foot_r", (-0.03, 0, -0.03))):
        expected = dr.oMf[reference.getFrameId(foot)].act(np.array(center, dtype=float)) - [0.0, 0.0, 0.02]
        assert np.abs(d.oMf[robot.model.getFrameId(name)].translation - expected).max() < 1e-12


def test_casadi_dynamics_on_rotated_joint_frames():
    robot = build_robot_model(load_problem(KANGAROO).problem.robot, ("x", "z"))
    dyn = CasadiDynamics(robot.model)
    data = robot.model.createData()
    rng = np.random.default_rng(11)
    points = dyn.points_function(robot.contact_frames)
    for _ in range(5):
        q, v, a = (rng.uniform(-1, 1, robot.nq) for _ in range(3))
        m = pin.crba(robot.model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        assert np.abs(np.array(dyn.mass_matrix(q)) - m).max() < 1e-10
        assert np.abs(np.array(dyn.inverse_dynamics(q, v, a)).ravel() - pin.rnea(robot.model, data, q, v, a)).max() < 1e-10
        pin.framesForwardKinematics(robot.model, data, q)
        p = np.array(points(q, v)[0])
        for k, f in enumerate(robot.contact_frames):
            assert np.abs(p[:, k] - data.oMf[robot.model.getFrameId(f)].translation).max() < 1e-12


# ------------------------------------------------------------------ a third-party robot: Bolt


def test_shipped_bolt_is_the_package_file():
    assert (ROOT / "problems" / "robots" / "bolt" / "bolt.urdf").read_bytes() == _installed_bolt().read_bytes()


def test_bolt_from_the_package_matches_pinocchio_reduced_model():
    path = _installed_bolt()
    decl = {"urdf": BOLT_PACKAGE_PATH, "joints": BOLT_JOINTS, "locked": {"FL_HAA": 0.0, "FR_HAA": 0.0},
            "contacts": BOLT_CONTACTS}
    robot = _import(decl)
    assert robot.source == f"URDF {path}"
    assert "locked: FL_HAA at 0 deg, FR_HAA at 0 deg" in robot.reduction
    model = build_robot_model(robot, ())
    reference = pinocchio_reduced_model(path, UrdfRobot.model_validate(decl))
    agreement = compare_with_reference(model, reference, {c["name"]: (c["frame"], np.zeros(3)) for c in BOLT_CONTACTS})
    assert agreement.worst() < 1e-12, agreement
    assert math.isclose(model.total_mass, sum(i.mass for i in pin.buildModelFromUrdf(str(path)).inertias), rel_tol=1e-12)


def test_bolt_problem_reference_and_model(tmp_path):
    from biped_ocp.model.biped import build_biped
    from biped_ocp.pipeline.run import build_reference

    loaded = load_problem(BOLT)
    biped = build_biped(loaded.problem, loaded.base_dir)
    assert biped.actuated == ("FL_HFE", "FL_KFE", "FR_HFE", "FR_KFE")
    assert [j.leg for j in biped.joints] == ["left", "left", "right", "right"]
    ref = build_reference(loaded, biped)  # a hopping series of the problem's joints
    assert ref.joint_names == biped.actuated
    q, _, _ = ref.evaluate(np.linspace(0.0, 0.32, 33))
    assert q.shape == (33, 4) and np.allclose(q[0], np.radians([0.0, 10.0, 0.0, 10.0]), atol=1e-6)
    assert np.isclose(q[:, 0].min(), math.radians(-20.0), atol=1e-3)
    assert "imported: locked: FL_HAA at 0 deg, FR_HAA at 0 deg" in biped.summary()
    # the export of the imported robot reads back as the same robot
    path = tmp_path / "bolt_export.urdf"
    path.write_text(to_urdf(biped.robot))
    back = build_robot_model(_import(_export_declaration(biped.robot, path)), biped.robot.base_axes)
    assert max(_round_trip_errors(biped.robot, back)) < 1e-12


def test_imported_robot_written_as_yaml_is_the_same_description(tmp_path):
    from ruamel.yaml import YAML

    robot = load_problem(BOLT).problem.robot
    path = tmp_path / "bolt.yaml"
    with path.open("w") as fh:
        YAML().dump(robot.model_dump(mode="json"), fh)
    assert load_robot(path) == robot


@pytest.mark.slow
def test_bolt_runs_from_the_command_line(tmp_path):
    """The pipeline on the imported robot (compiles its simulators on a cold cache: ~1 min)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "run", str(BOLT), "pipeline.duration_s=0.64",
                           "report.animation=false", "--out", str(tmp_path / "rep")], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert "simulation status: OK" in proc.stdout


def test_export_of_rotated_joint_frames_reads_back(tmp_path):
    """The hand-written robot's turned hip and knee frames survive export (rpy) and import to 1e-12."""
    robot = build_robot_model(load_problem(KANGAROO).problem.robot, ("x", "z"))
    path = tmp_path / "kangaroo_export.urdf"
    path.write_text(to_urdf(robot))
    back = build_robot_model(_import(_export_declaration(robot, path)), ("x", "z"))
    assert max(_round_trip_errors(robot, back)) < 1e-12
