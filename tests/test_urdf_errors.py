"""Malformed and mismatched URDF/problem pairs: every one is a SpecError (exit 2) naming file:line.

Each case edits the hand-written robot (tests/data/urdf/kangaroo.urdf) or its problem and checks
the message: the problem file's line (and the URDF's line where the fault is in the URDF) and the
key words of the explanation.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp.errors import SpecError
from biped_ocp.spec.loader import load_problem

DATA = Path(__file__).parent / "data" / "urdf"
ROOT = Path(__file__).resolve().parents[1]

#: name -> (URDF edit (old, new) or None, problem edit or None, file:line expected, words expected)
CASES = {
    "unknown kept joint": (None, ("    hip_r: {group: hip}", "    hip_rr: {group: hip}"),
                           "problem.yaml:9", "robot.joints.hip_rr: value 'hip_rr' is not a joint of"
                           " {urdf} (did you mean 'hip_r'?)"),
    "unknown locked joint": (None, ("ankle_r: 10.0,", "ankle_rt: 10.0,"), "problem.yaml:11", "(did you mean 'ankle_r'?)"),
    "unknown contact frame": (None, ("frame: foot_r,", "frame: fot_r,"), "problem.yaml:16",
                              "robot.contacts[3].frame: value 'fot_r' is not a link or joint of {urdf} "
                              "(did you mean 'foot_r'?)"),
    "sphere on a link without one": (None, ("sphere: foot_r, foot", "sphere: shank_r, foot"), "kangaroo.urdf:91",
                                     "link 'shank_r' has 0 collision sphere(s)"),
    "sphere index out of range": (None, ("index: 1, foot: left", "index: 2, foot: left"), "problem.yaml:14",
                                  "has 2 collision sphere(s)"),
    "movable joints left undeclared": (None, ("ankle_r: 10.0, shoulder: 20.0}", "ankle_r: 10.0}"), "problem.yaml:6",
                                       "movable joints neither kept nor locked: 'shoulder' (revolute, line 122)"),
    "mimic joint locked by value": (None, ("ankle_r: 10.0, shoulder: 20.0}", "ankle_r: 10.0, shoulder: 20.0, "
                                           "wrist: 5.0}"), "problem.yaml:11", "joint 'wrist' mimics 'shoulder'"),
    "lock outside the URDF limits": (None, ("ankle_l: 10.0,", "ankle_l: 60.0,"), "kangaroo.urdf:47",
                                     "value 60 deg is outside the URDF limits of 'ankle_l'"),
    "joint both kept and locked": (None, ("ankle_l: 10.0,", "knee_l: 10.0, ankle_l: 10.0,"), "problem.yaml:11",
                                   "is also in robot.joints"),
    "fixed joint locked": (('<joint name="ankle_r" type="revolute">', '<joint name="ankle_r" type="fixed">'), None,
                           "kangaroo.urdf:98", "joint 'ankle_r' is a fixed joint"),
    "mimic joint kept": (None, ("    hip_r: {group: hip}", "    hip_r: {group: hip}\n    wrist: {}"),
                         "problem.yaml:10", "the tool does not model coupled joints"),
    "mimic of a kept joint": (('<mimic joint="shoulder"', '<mimic joint="hip_r"'), None, "kangaroo.urdf:142",
                              "mimics 'hip_r', which is kept as a degree of freedom"),
    "leg that is not the foot below": (None, ("hip_l: {group: hip, leg: left}", "hip_l: {group: hip, leg: right}"),
                                       "problem.yaml:7", "belong to ['left']"),
    "group with no actuator": (None, ("    hip_r: {group: hip}", "    hip_r: {group: hop}"), "problem.yaml:27",
                               "no actuator for the robot's joint group 'hop'"),
    "planar joint inside the tree": (('<joint name="shoulder" type="revolute">', '<joint name="shoulder" type="planar">'),
                                     None, "kangaroo.urdf:122", "joint 'shoulder' is planar"),
    "malformed XML": (('<link name="arm">', '<link name="arm"'), None, "kangaroo.urdf:130", "not well-formed XML"),
    "DOCTYPE": (('<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "b">]>'), None,
                "kangaroo.urdf:2", "document type declaration"),
    "joint naming an unknown link": (('<child link="shank_r"/>', '<child link="shnak_r"/>'), None, "kangaroo.urdf:85",
                                     "child link 'shnak_r' is not a link of the URDF (did you mean 'shank_r'?)"),
    "bad number": (('<origin xyz="0 -0.08 0"/>', '<origin xyz="0 -0.08"/>'), None, "kangaroo.urdf:74",
                   "allowed: 3 finite number(s)"),
    "unknown joint type": (('<joint name="knee_r" type="continuous">', '<joint name="knee_r" type="ball">'), None,
                           "kangaroo.urdf:85", "type 'ball' is not a URDF joint type"),
    "link with two parents": (('<child link="hand"/>', '<child link="arm"/>'), None, "kangaroo.urdf:136",
                              "is already the child of joint 'shoulder'"),
    "base link below a revolute joint": (None, ("  urdf: kangaroo.urdf", "  urdf: kangaroo.urdf\n  base_link: thigh_l"),
                                         "kangaroo.urdf:20", "joint 'hip_l' above it is revolute"),
    "URDF file missing": (None, ("  urdf: kangaroo.urdf", "  urdf: kangaroo2.urdf"), "problem.yaml:5",
                          "URDF file not found"),
    "package not found": (None, ("  urdf: kangaroo.urdf", "  urdf: package://nowhere/kangaroo.urdf"), "problem.yaml:5",
                          "package 'nowhere' with 'kangaroo.urdf' was not found"),
    "a URDF without its declaration": (None, ("robot:\n  urdf: kangaroo.urdf\n", "robot: kangaroo.urdf\nunused:\n"
                                              "  urdf: kangaroo.urdf\n"), "problem.yaml:4",
                                       "a URDF file alone does not say which joints are actuated"),
    "massless moving body": (('<mass value="0.8"/>', '<mass value="0.0"/>'), None, "kangaroo.urdf:27",
                             "body 'thigh_l' (links ['thigh_l']) has mass 0 kg"),
    "contact named as a body": (None, ("{name: toe_r, frame: foot_r,", "{name: shank_r, frame: foot_r,"),
                                "problem.yaml:16", "value 'shank_r' is also the name of a body or joint"),
    "schema: contact with frame and sphere": (None, ("frame: foot_r,", "frame: foot_r, sphere: foot_r,"),
                                              "problem.yaml:16", "give exactly one of frame"),
}


def _write(tmp_path: Path, urdf_edit, problem_edit) -> Path:
    urdf = (DATA / "kangaroo.urdf").read_text()
    problem = (DATA / "kangaroo_hopping.yaml").read_text()
    for text, edit in ((urdf, urdf_edit), (problem, problem_edit)):
        if edit is not None:
            assert edit[0] in text, edit[0]
    if urdf_edit is not None:
        urdf = urdf.replace(*urdf_edit, 1)
    if problem_edit is not None:
        problem = problem.replace(*problem_edit, 1)
    (tmp_path / "kangaroo.urdf").write_text(urdf)
    (tmp_path / "problem.yaml").write_text(problem)
    return tmp_path / "problem.yaml"


@pytest.mark.parametrize("name", list(CASES))
def test_bad_pair_names_file_line(name, tmp_path):
    urdf_edit, problem_edit, where, words = CASES[name]
    path = _write(tmp_path, urdf_edit, problem_edit)
    with pytest.raises(SpecError) as err:
        load_problem(path)
    text = str(err.value).replace(f"{tmp_path}/", "")
    assert re.search(rf"(^|\W){re.escape(where)}(\D|$)", text), text
    assert words.format(urdf="kangaroo.urdf") in text, text
    assert "Traceback" not in text


def test_bolt_kept_abduction_is_refused_as_ill_posed(tmp_path):
    problem = (ROOT / "problems" / "bolt_hopping.yaml").read_text()
    problem = problem.replace("robots/bolt/bolt.urdf", str(ROOT / "problems" / "robots" / "bolt" / "bolt.urdf"))
    bad = problem.replace("  locked: {FL_HAA: 0.0, FR_HAA: 0.0}", "  locked: {FR_HAA: 0.0}").replace(
        "    FL_HFE:", "    FL_HAA: {}\n    FL_HFE:")
    (tmp_path / "p.yaml").write_text(bad)
    with pytest.raises(SpecError) as err:
        load_problem(tmp_path / "p.yaml")
    assert "joint 'FL_HAA' turns about (1, 0, 0) in the world frame at the locked pose" in str(err.value)
    assert "the xz (sagittal) reduction is ill-posed" in str(err.value) and "bolt.urdf:46)" in str(err.value)
    tilted = problem.replace("FL_HAA: 0.0,", "FL_HAA: 5.0,")
    (tmp_path / "t.yaml").write_text(tilted)
    with pytest.raises(SpecError) as err:
        load_problem(tmp_path / "t.yaml")
    text = str(err.value)
    assert "joint 'FL_HFE' turns about (0, 0.9962, 0.08716)" in text and "joint 'FL_KFE' turns about" in text


def test_cli_validate_exits_2_without_traceback(tmp_path):
    path = _write(tmp_path, None, ("frame: foot_r,", "frame: fot_r,"))
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "validate", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "did you mean 'foot_r'?" in proc.stderr and "Traceback" not in proc.stderr


def test_overrides_of_an_inline_declaration_name_the_override():
    bolt = ROOT / "problems" / "bolt_hopping.yaml"
    with pytest.raises(SpecError) as err:
        load_problem(bolt, ["robot.contacts.0.frame=FL_FOT"])
    text = str(err.value)
    assert text.startswith("command-line override 'robot.contacts.0.frame=FL_FOT': robot.contacts[0].frame: value "
                           "'FL_FOT' is not a link or joint of"), text
    assert "(did you mean 'FL_FOOT'?)" in text and "belong to no foot" not in text
    with pytest.raises(SpecError) as err:
        load_problem(bolt, ["robot.locked.FL_HAB=5.0"])
    assert "(did you mean 'FL_HAA'?)" in str(err.value)
    robot = load_problem(bolt, ["robot.locked.FL_HAA=0.0", "robot.lock_others=true"]).problem.robot
    assert robot.joints[0].name == "FL_HFE"


_URDF_TEXT = (DATA / "kangaroo.urdf").read_text()
_PROBLEM_TEXT = (DATA / "kangaroo_hopping.yaml").read_text()


def test_mutated_urdf_is_a_user_error_or_a_robot(tmp_path):
    """Random edits of the URDF (lines dropped or doubled, attribute values replaced): a SpecError or a robot."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from biped_ocp.errors import UserError

    lines = _URDF_TEXT.splitlines()
    values = st.sampled_from(["", "0", "-1", "1e400", "nan", "1 2", "a b c", "world", "pelvis", "foot_r", "fixed",
                              "floating", "planar", "continuous", "prismatic", "shoulder", "0 0 0", "0 1 0"])
    counter = iter(range(10**9))

    @settings(max_examples=int(os.environ.get("URDF_FUZZ_EXAMPLES", "100")), deadline=None, database=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(st.lists(st.tuples(st.integers(0, len(lines) - 1), st.sampled_from(["drop", "double", "value"]), values),
                    min_size=1, max_size=4))
    def check(edits):
        out = list(lines)
        for index, op, value in edits:
            index %= len(out)
            if op == "drop":
                del out[index]
            elif op == "double":
                out.insert(index, out[index])
            else:
                out[index] = re.sub(r'="[^"]*"', f'="{value}"', out[index], count=1)
            if not out:
                out = ["<robot/>"]
        folder = tmp_path / str(next(counter))
        folder.mkdir()
        (folder / "kangaroo.urdf").write_text("\n".join(out))
        (folder / "problem.yaml").write_text(_PROBLEM_TEXT)
        try:
            load_problem(folder / "problem.yaml")
        except UserError as exc:
            assert str(exc).strip()

    check()


def test_unknown_users_home_in_a_robot_path_is_a_user_error(tmp_path):
    problem = (ROOT / "problems" / "one_leg_hopping.yaml").read_text()
    (tmp_path / "p.yaml").write_text(problem.replace("robot: robots/one_leg_hopper.yaml",
                                                     "robot: ~no_such_user_here/one_leg_hopper.yaml"))
    with pytest.raises(SpecError, match="robot file not found"):
        load_problem(tmp_path / "p.yaml")
