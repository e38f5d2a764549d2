"""Problem files: the shipped ones validate; malformed ones get one clear paragraph each, exit 2."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp.api import load as load_problem  # spec checks + the build-time checks (catalog, gait)
from biped_ocp.cli.main import main
from biped_ocp.errors import SpecError
from biped_ocp.spec.loader import load_robot

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "bad"
SHIPPED = sorted((ROOT / "problems").glob("*.yaml"))

# file -> (field path or fragment the message must name, fragment of what is allowed/why)
CASES = {
    "misspelt_key.yaml": ("descripton", "did you mean 'description'"),
    "unknown_key.yaml": ("motion.wobble", "allowed keys here: kind"),
    "string_for_number.yaml": ("actuators.joints.hip.lever_ratio", "allowed: a number"),
    "quoted_number.yaml": ("reference.cycle_s", "allowed: a number"),
    "list_for_number.yaml": ("actuators.supply_voltage_v", "allowed: a number"),
    "zero_stiffness.yaml": ("actuators.joints.knee.stiffness_nm_per_rad", ">= 0.1 N m/rad"),
    "negative_ratio.yaml": ("actuators.joints.hip.lever_ratio", ">= 0.01 (range 0.01 <= x <= 100)"),
    "nan_duration.yaml": ("pipeline.duration_s", "not NaN"),
    "missing_pipeline.yaml": ("pipeline", "required field is missing"),
    "missing_gain.yaml": ("pipeline.stiff_pd.kp", "exactly the groups"),
    "bad_literal.yaml": ("actuators.joints.hip.sea", "'bidirectional' or 'unidirectional'"),
    "reference_out_of_range.yaml": ("reference.q2_deg.knee", "-90.0 .. 0.0 deg"),
    "missing_robot_file.yaml": ("robot", "robot file not found"),
    "kind_mismatch.yaml": ("reference.q1_deg", "allowed keys here"),
    "implausible_friction.yaml": ("contact.friction_coefficient", "allowed: a finite number <= 3.0"),
    "unknown_motor_key.yaml": ("actuators.joints.knee.motor", "Close matches: 310009, 310007"),
    "gearhead_does_not_fit.yaml": ("actuators.joints.ankle.gearhead", "does not fit motor"),
    "user_catalog_missing_column.yaml": ("actuators.catalog", "user_motors_missing_R.csv"),
    "empty.yaml": ("", "the file is empty"),
    "not_yaml.yaml": ("", "not valid YAML"),
    "binary.yaml": ("", "not a text file"),
    "top_level_list.yaml": ("", "must be a mapping"),
}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_problems_validate(path):
    loaded = load_problem(path)
    assert loaded.problem.name == path.stem


def test_validate_cli_all_shipped(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["validate", *map(str, SHIPPED)])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert all(f"ok: {p}" in out for p in map(str, SHIPPED))


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_problem_message(name):
    path = BAD / name
    with pytest.raises(SpecError) as exc:
        load_problem(path)
    field, allowed = CASES[name]
    text = str(exc.value)
    first = [m for m in exc.value.problems if field in m and allowed in m]
    assert first, f"no message names {field!r} and {allowed!r}:\n{text}"
    msg = first[0]
    assert msg.startswith(str(path)), msg  # names the file
    if field:  # names the line and the value
        assert re.match(rf"{re.escape(str(path))}:\d+: ", msg), f"no line number: {msg}"
        assert field in msg and ("value" in msg or "missing" in msg), msg
    assert "\n" not in msg and "Traceback" not in text


def test_every_problem_reported_at_once():
    with pytest.raises(SpecError) as exc:
        load_problem(BAD / "negative_ratio.yaml")
    assert len(exc.value.problems) == 3  # hip, knee and ankle lever ratios


def test_robot_file_errors():
    with pytest.raises(SpecError) as exc:
        load_robot(BAD / "robot_inverted_range.yaml")
    text = str(exc.value)
    assert "links[1].mass_kg" in text and ">= 0.001" in text
    assert "joints[0]" in text and "inverted" in text, text


def test_overrides_apply_and_are_validated():
    base = ROOT / "problems" / "biobiped1_hopping.yaml"
    loaded = load_problem(base, ["pipeline.duration_s=0.64", "actuators.joints.knee.lever_ratio=2.5",
                                 "contact.friction_coefficient=0.6"])
    p = loaded.problem
    assert p.pipeline.duration_s == 0.64 and p.actuators.joints["knee"].lever_ratio == 2.5
    assert p.contact.friction_coefficient == 0.6
    with pytest.raises(SpecError) as exc:
        load_problem(base, ["pipeline.duration_s=-1"])
    assert "command-line override 'pipeline.duration_s=-1'" in str(exc.value)
    with pytest.raises(SpecError) as exc:
        load_problem(base, ["pipeline.durashun_s=1"])
    assert "did you mean 'duration_s'" in str(exc.value)
    with pytest.raises(SpecError):
        load_problem(base, ["no_equals_sign"])


def test_frozen_problem(hopping_loaded):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="frozen"):
        hopping_loaded.problem.pipeline.duration_s = 3.0  # type: ignore[misc]


def test_cli_exit_code_2_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "validate", str(BAD / "zero_stiffness.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "stiffness_nm_per_rad" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "run", str(BAD / "nope.yaml")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "file not found" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("argv", [["pipeline"], ["run", "--bogus", "x"], ["nosuch"]])
def test_cli_usage_errors_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_cli_unwritable_output_is_a_user_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["model", str(ROOT / "problems" / "biobiped1_hopping.yaml"), "--urdf", "/nonexistent/dir/x.urdf"])
    assert exc.value.code == 2
    assert "No such file or directory: /nonexistent/dir/x.urdf" in capsys.readouterr().err


def test_problem_with_user_catalog(tmp_path):
    """A problem's ``actuators.catalog`` adds a user MGDB-format CSV to the shipped catalog."""
    from biped_ocp.model.biped import build_biped

    src = (ROOT / "catalogs" / "mgdb_maxon_motors.csv").read_text().splitlines()
    (tmp_path / "mine.csv").write_text(src[0] + "\n" + src[1].replace("MM_597974,Maxon,597974", "MY_EC1,Maxon,999001")
                                       + "\n")
    text = (ROOT / "problems" / "biobiped1_hopping_catalog.yaml").read_text()
    text = text.replace("robot: robots/", f"robot: {ROOT / 'problems' / 'robots'}/")
    text = text.replace("  supply_voltage_v: 24.0\n", "  supply_voltage_v: 24.0\n  catalog: mine.csv\n", 1)
    old = 'hip: {motor: "310007", gearhead: "166940"'
    assert old in text
    (tmp_path / "p.yaml").write_text(text.replace(old, "hip: {motor: MY_EC1, gearhead: {ratio: 66.0}"))
    loaded = load_problem(tmp_path / "p.yaml")
    biped = build_biped(loaded.problem, loaded.base_dir)
    assert "999001" in biped.units[0].motor.name, biped.units[0].motor.name
    assert biped.units[0].motor.torque_constant == pytest.approx(0.136)  # the user row's k_t
    assert "310007" in biped.units[1].motor.name  # knee keeps the shipped catalog's RE 30


def _copy_problem(tmp_path: Path, name: str) -> Path:
    text = (ROOT / "problems" / "biobiped1_hopping.yaml").read_text(encoding="utf-8")
    text = text.replace("robot: robots/", f"robot: {ROOT / 'problems' / 'robots'}/")
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", ["my hopping.yaml", "Hüpfen über Stufen.yaml", "跳跃 2.yaml"])
def test_problem_file_names_with_spaces_and_non_ascii(tmp_path, name, capsys):
    from biped_ocp import api

    path = _copy_problem(tmp_path, name)
    loaded = load_problem(path)
    assert loaded.problem.name == path.stem
    assert api.report_dir(loaded).name == path.stem
    with pytest.raises(SystemExit) as exc:
        main(["validate", str(path)])
    assert exc.value.code == 0, capsys.readouterr().err


def test_default_name_of_a_stem_that_cannot_name_a_folder():
    from biped_ocp.spec.loader import default_name

    assert default_name(".hidden") == "hidden"
    assert default_name("a\x01b") == "a_b"
    assert default_name("x" * 300) == "x" * 120
    assert default_name("...") == "problem"


def test_override_sets_a_field_of_the_robot_file():
    robot_file = ROOT / "problems" / "robots" / "biobiped1.yaml"
    before = robot_file.read_text()
    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", ["robot.links.0.mass_kg=5.5",
                                                                         "robot.contacts.0.position_m.2=-0.07"])
    robot = loaded.problem.robot
    assert robot.links[0].mass_kg == 5.5 and robot.links[1].mass_kg == 0.9
    assert robot.contacts[0].position_m == (-0.025, 0.0, -0.07)
    assert robot_file.read_text() == before  # the file itself is untouched
    assert load_problem(ROOT / "problems" / "biobiped1_hopping.yaml").problem.robot.links[0].mass_kg == 4.7


def test_override_of_an_aliased_value_changes_one_place_only():
    """hip's motor is ``&re30``, knee and ankle use ``*re30``: an override changes the knee only."""
    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml",
                          ["actuators.joints.knee.motor.resistance_ohm=1.25"])
    got = {g: a.motor.resistance_ohm for g, a in loaded.problem.actuators.joints.items()}
    assert got == {"hip": 0.611, "knee": 1.25, "ankle": 0.611}


def test_override_into_a_section_the_file_leaves_at_its_defaults():
    from biped_ocp.spec.problem import Solver

    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", ["solver.tol=1e-7"])
    assert loaded.problem.solver.tol == 1e-7
    assert loaded.problem.solver.max_iter == Solver().max_iter


def test_override_error_names_the_override_and_the_section_line():
    """A cross-field error of a section an override changed names the file line and the override."""
    with pytest.raises(SpecError) as exc:
        load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", ["pipeline.integrator.output_step_s=0.1"])
    msgs = exc.value.problems
    assert msgs[0].startswith("command-line override 'pipeline.integrator.output_step_s=0.1': "
                              "pipeline.integrator.output_step_s: value 0.1 s gives 15 samples"), msgs
    assert re.match(r".*biobiped1_hopping\.yaml:\d+ \(with command-line override "
                    r"'pipeline\.integrator\.output_step_s=0\.1'\): "
                    r"pipeline\.derivative_filter\.cutoff_hz: value 10 Hz",
                    msgs[1]), msgs


def test_new_fields_and_their_defaults():
    from biped_ocp.reference import RUNNING_N_HARMONICS
    from biped_ocp.spec.problem import RUNNING_HARMONICS, HoppingReference, Integrator, RunningReference

    assert RunningReference().n_harmonics == RUNNING_HARMONICS == RUNNING_N_HARMONICS
    assert HoppingReference().n_harmonics is None  # as many as the truncation rule needs
    integ = Integrator()
    assert integ.max_steps == 100_000 and integ.max_wall_time_s == 120.0


def test_hopping_harmonic_count_matches_the_reference():
    """The schema's harmonic count is the one hopping_reference builds (same truncation rule)."""
    from biped_ocp.reference import hopping_reference
    from biped_ocp.spec.problem import hopping_harmonics_needed, shortest_hopping_turnaround_s

    for cycle, turnaround in ((0.32, 0.010), (0.32, 0.006), (0.5, 0.004), (0.2, shortest_hopping_turnaround_s(0.2))):
        ref = hopping_reference(cycle_s=cycle, turnaround_s=turnaround)
        assert ref.harmonics.size == hopping_harmonics_needed(cycle, turnaround), (cycle, turnaround)
    assert hopping_harmonics_needed(0.2, shortest_hopping_turnaround_s(0.2)) == 300


def test_robot_tree_checks_accept_the_shipped_robot_and_name_each_problem():
    from biped_ocp.spec.robot_schema import tree_problems

    robot = load_robot(ROOT / "problems" / "robots" / "biobiped1.yaml")
    assert tree_problems(robot) == []
    broken = robot.model_copy(update={"joints": [*robot.joints[:1], robot.joints[1].model_copy(update={
        "child": "thigh_l"})] + list(robot.joints[2:])})  # knee_r's child is also hip_l's child
    found = tree_problems(broken)
    assert any(loc == ("joints", 3, "child") and "already the child of joint 'knee_r'" in msg
               for loc, msg in found), found
    assert any(loc == ("links", 2, "name") and "'shank_r'" in msg and "not connected" in msg
               for loc, msg in found), found


def test_error_inside_a_section_an_override_created_names_the_override(tmp_path):
    """``motion.initial_speed_m_per_s=1`` on a file without ``motion:`` creates the section: its missing kind is the
    override's doing, not a line of the file."""
    text = _copy_problem(tmp_path, "p.yaml").read_text().replace("motion:\n  kind: hopping\n", "")
    (tmp_path / "p.yaml").write_text(text)
    with pytest.raises(SpecError) as exc:
        load_problem(tmp_path / "p.yaml", ["motion.initial_speed_m_per_s=1.0"])
    assert exc.value.problems == ["command-line override 'motion.initial_speed_m_per_s=1.0': motion.kind: this "
                                  "required field is missing"], exc.value.problems
