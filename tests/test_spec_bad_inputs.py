"""Every user mistake in tests/data/bad, and every bad override, exits 2 from the real CLI.

Each case names where the mistake is (file:line, or the override), the field path, the value
and what is allowed; no traceback; nothing is written (``--out`` points into tmp_path and stays
absent; the default report folder of the case's name is not created either).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp.api import load as load_problem  # spec checks + the build-time checks (catalog, gait)
from biped_ocp.cli.main import main
from biped_ocp.errors import SpecError

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "data" / "bad"
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"

# problem file -> (file the message must name, field path, fragment of the value, fragment of what is allowed).
# A field path of "" means a YAML-level problem (no field); a value of None means "value" or "missing".
FILE_CASES: dict[str, tuple[str, str, str | None, str]] = {
    # schema, one field
    "misspelt_key.yaml": ("misspelt_key.yaml", "descripton", None, "did you mean 'description'"),
    "unknown_key.yaml": ("unknown_key.yaml", "motion.wobble", "value 3", "allowed keys here: kind"),
    "string_for_number.yaml": ("string_for_number.yaml", "actuators.joints.hip.lever_ratio", "'three'",
                               "allowed: a number"),
    "quoted_number.yaml": ("quoted_number.yaml", "reference.cycle_s", "'0.32'", "allowed: a number"),
    "list_for_number.yaml": ("list_for_number.yaml", "actuators.supply_voltage_v", "a list", "allowed: a number"),
    "zero_stiffness.yaml": ("zero_stiffness.yaml", "actuators.joints.knee.stiffness_nm_per_rad", "0.0",
                           ">= 0.1 N m/rad (range 0.1 <= x <= 300000 N m/rad)"),
    "negative_ratio.yaml": ("negative_ratio.yaml", "actuators.joints.hip.lever_ratio", "-3.0",
                           ">= 0.01 (range 0.01 <= x <= 100)"),
    "nan_duration.yaml": ("nan_duration.yaml", "pipeline.duration_s", "nan", "not NaN"),
    "missing_pipeline.yaml": ("missing_pipeline.yaml", "pipeline", None, "required field is missing"),
    "missing_gain.yaml": ("missing_gain.yaml", "pipeline.stiff_pd.kp", "['hip', 'knee']", "exactly the groups"),
    "bad_literal.yaml": ("bad_literal.yaml", "actuators.joints.hip.sea", "'both_ways'",
                         "'bidirectional' or 'unidirectional'"),
    "reference_out_of_range.yaml": ("reference_out_of_range.yaml", "reference.q2_deg.knee", "-120.0",
                                    "-90.0 .. 0.0 deg"),
    "missing_robot_file.yaml": ("missing_robot_file.yaml", "robot", "'robots/nonexistent.yaml'",
                                "robot file not found"),
    "kind_mismatch.yaml": ("kind_mismatch.yaml", "reference.q1_deg", None, "allowed keys here"),
    "implausible_friction.yaml": ("implausible_friction.yaml", "contact.friction_coefficient", "12.0", "<= 3.0"),
    "unknown_motor_key.yaml": ("unknown_motor_key.yaml", "actuators.joints.knee.motor", "'310070'",
                               "Close matches: 310009, 310007"),
    "gearhead_does_not_fit.yaml": ("gearhead_does_not_fit.yaml", "actuators.joints.ankle.gearhead", "'110308'",
                                   "does not fit motor"),
    "user_catalog_missing_column.yaml": ("user_catalog_missing_column.yaml", "actuators.catalog",
                                         "'user_motors_missing_R.csv'", "column 'R' is missing"),
    # YAML itself
    "empty.yaml": ("empty.yaml", "", "", "the file is empty"),
    "not_yaml.yaml": ("not_yaml.yaml", "", "", "not valid YAML"),
    "binary.yaml": ("binary.yaml", "", "", "not a text file"),
    "top_level_list.yaml": ("top_level_list.yaml", "", "a list of 2 items", "must be a mapping"),
    "alias_bomb.yaml": ("alias_bomb.yaml", "", "alias *l4", "at most 100000 values"),
    "deep_nesting.yaml": ("deep_nesting.yaml", "", "more than 32 levels", "at most 32 levels"),
    "recursive_alias.yaml": ("recursive_alias.yaml", "", "alias *c", "aliases of complete values"),
    "huge_integer.yaml": ("huge_integer.yaml", "", "5000 digits", "at most 4000 digits"),
    "bad_date.yaml": ("bad_date.yaml", "", "month must be in 1..12", "not valid YAML"),
    # what run used to crash or hang on
    "duplicate_contact_names.yaml": ("robot_duplicate_contacts.yaml", "contacts[1].name", "'heel_r'",
                                     "a name no other contact point has"),
    "joint_loop.yaml": ("robot_joint_loop.yaml", "joints[0].parent", "'loop_b'", "a tree rooted at the base link"),
    "no_contacts.yaml": ("robot_no_contacts.yaml", "robot.contacts", "no contact points", "at least one point"),
    "heavy_trunk.yaml": ("robot_heavy_trunk.yaml", "links[0].mass_kg", "1000000.0", "<= 500.0 kg"),
    "output_step_longer_than_duration.yaml": ("output_step_longer_than_duration.yaml",
                                              "pipeline.integrator.output_step_s", "value 2 s",
                                              "at most duration_s / 32"),
    "output_step_too_fine.yaml": ("output_step_too_fine.yaml", "pipeline.integrator.output_step_s", "1e-09",
                                  ">= 1e-05 s"),
    "too_many_samples.yaml": ("too_many_samples.yaml", "pipeline.integrator.output_step_s", "1.5e+05 samples",
                              "at least duration_s / 60000 = 2.5e-05 s"),
    "filter_above_nyquist.yaml": ("filter_above_nyquist.yaml", "pipeline.derivative_filter.cutoff_hz", "600 Hz",
                                  "at most 495 Hz"),
    "turnaround_too_short.yaml": ("turnaround_too_short.yaml", "reference.turnaround_s", "1e-06 s",
                                  "at least 0.00263 s"),
    "cycle_too_short.yaml": ("cycle_too_short.yaml", "reference.cycle_s", "0.001", ">= 0.05 s"),
    "turnaround_below_output_step.yaml": ("turnaround_below_output_step.yaml", "reference.turnaround_s",
                                          "0.003 s", "at least 0.004 s"),
    "huge_gain.yaml": ("huge_gain.yaml", "pipeline.stiff_pd.kp.knee", "value 1e+12", "<= 200000.0"),
    "short_gait_file.yaml": ("short_gait_file.yaml", "reference.file", "'gait_21_rows.csv'",
                             "at least 25 samples"),
    "too_many_harmonics.yaml": ("too_many_harmonics.yaml", "reference.n_harmonics", "60", "an integer <= 49"),
    "name_with_slash.yaml": ("name_with_slash.yaml", "name", "'hop/v2'", "usable as a report folder"),
}

# overrides on the shipped hopping problem -> (field path, fragment of the value, fragment of what is allowed)
OVERRIDE_CASES: dict[str, tuple[str, str, str]] = {
    "foo.bar=1": ("foo", "unknown field", "allowed fields here: name, description, robot"),
    "pipeline.durashun_s=1": ("pipeline.durashun_s", "unknown field", "did you mean 'duration_s'"),
    "sizing.lever_ratios.1=-5": ("sizing.lever_ratios[1]", "value -5", ">= 0.01 (range 0.01 <= x <= 100)"),
    "sizing.lever_ratios.12=1": ("sizing.lever_ratios", "index 12 is out of range", "an index 0..9"),
    "sizing.lever_ratios.first=1": ("sizing.lever_ratios", "'first' is not a field", "an index 0..9"),
    "actuators.joints.kne.lever_ratio=3": ("actuators.joints.kne", "no such key", "did you mean 'knee'"),
    "pipeline.duration_s.x=1": ("pipeline.duration_s", "holds 1.5", "replace the whole value"),
    "actuators.joints.knee.stiffness_nm_per_rad=-1": ("actuators.joints.knee.stiffness_nm_per_rad", "value -1",
                                                      ">= 0.1 N m/rad"),
    "robot.links.0.mass_kg=-1": ("robot.links[0].mass_kg", "value -1", ">= 0.001 kg"),
    "robot.links.9.mass_kg=1": ("robot.links", "index 9 is out of range", "an index 0..6"),
    "robot.lnks.0.mass_kg=1": ("robot.lnks", "unknown field", "did you mean 'links'"),
    "robot.contacts.1.name=heel_r": ("robot.contacts[1].name", "'heel_r'", "a name no other contact point has"),
    "pipeline.integrator.output_step_s=2": ("pipeline.integrator.output_step_s", "value 2 s",
                                            "at most duration_s / 32"),
    "reference.turnaround_s=1e-6": ("reference.turnaround_s", "1e-06 s", "at least 0.00263 s"),
    "pipeline.stiff_pd.kp.hip=1e12": ("pipeline.stiff_pd.kp.hip", "value 1e+12", "<= 200000.0"),
    "description=&a [*a]": ("", "alias *a", "aliases of complete values"),
    "no_equals_sign": ("", "no_equals_sign", "expected key=value"),
}


def _check_message(text: str, where: str, field: str, value: str | None, allowed: str) -> None:
    """One line of ``text`` names ``where`` (then a line number if a file), the field, the value and what is allowed."""
    assert "Traceback" not in text, text
    lines = [m for m in text.splitlines() if where in m and field in m and allowed in m
             and (value in m if value is not None else ("value" in m or "missing" in m))]
    assert lines, f"no message names {where!r}, {field!r}, {value!r} and {allowed!r}:\n{text}"
    msg = lines[0]
    if where.endswith((".yaml", ".csv")) and "the file is empty" not in msg and "not a text file" not in msg:
        assert re.search(rf"{re.escape(where)}:\d+", msg), f"no line number: {msg}"
    if field:
        assert f": {field}:" in msg, f"field path not shown as such: {msg}"


@pytest.mark.parametrize("name", sorted(FILE_CASES))
def test_bad_file_load_problem(name):
    where, field, value, allowed = FILE_CASES[name]
    with pytest.raises(SpecError) as exc:
        load_problem(BAD / name)
    _check_message(str(exc.value), str(BAD / where), field, value, allowed)


@pytest.mark.parametrize("verb", ["validate", "run"])
@pytest.mark.parametrize("name", sorted(FILE_CASES))
def test_bad_file_cli_exit_2(name, verb, tmp_path, capsys):
    where, field, value, allowed = FILE_CASES[name]
    out = tmp_path / "out"
    argv = [verb, str(BAD / name)] + (["--out", str(out)] if verb == "run" else [])
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    _check_message(err, str(BAD / where), field, value, allowed)
    assert not out.exists()
    assert not (ROOT / "reports" / Path(name).stem).exists()


@pytest.mark.parametrize("override", sorted(OVERRIDE_CASES))
def test_bad_override_cli_exit_2(override, tmp_path, capsys):
    field, value, allowed = OVERRIDE_CASES[override]
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["run", str(HOPPING), override, "--out", str(out)])
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    _check_message(err, f"command-line override {override!r}", field, value, allowed)
    assert "biobiped1_hopping.yaml:" not in err.split(f"command-line override {override!r}")[0]
    assert not out.exists()


def test_bad_input_real_process(tmp_path):
    """The same through a real process: exit 2, one message, no traceback, nothing written."""
    out = tmp_path / "out"
    for argv in (["validate", str(BAD / "alias_bomb.yaml")],
                 ["run", str(BAD / "joint_loop.yaml"), "--out", str(out)],
                 ["run", str(HOPPING), "robot.links.0.mass_kg=0", "--out", str(out)]):
        proc = subprocess.run([sys.executable, "-m", "biped_ocp", *argv], capture_output=True, text=True,
                              timeout=300, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr and proc.stderr.startswith("error: "), proc.stderr
        assert not out.exists()
