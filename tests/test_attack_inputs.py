"""Inputs a new user tried that the other tests did not have, each with what it gets now.

Every case used to be accepted silently, answered misleadingly or raise; each is now refused with
exit 2 (or a :class:`biped_ocp.errors.UserError` from the Python API) and a message that names the
value and what is allowed, before anything is simulated.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from biped_ocp import api
from biped_ocp.catalog import load_catalog_files
from biped_ocp.cli.main import main
from biped_ocp.errors import CatalogError, UserError

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"

MOTOR_HEADER = ("key,manufacturer,ID,type,V,k_t,R,L,mass,inertia,omega_nl,I_nl,I_nom,max_int_torque,max_int_speed,"
                "max_cont_speed,max_cont_power,coulomb_friction,viscous_friction,Rth1,Rth2")
MOTOR_ROW = dict(V="30", k_t="0.136", R="0.28", L="0.000369", mass="0.98", inertia="0.00051", omega_nl="217.8",
                 I_nl="0.493", I_nom="10.5", Rth1="0.848", Rth2="0.867")
GEAR_HEADER = "key,manufacturer,ID,type,stages,ratio,mass,inertia,efficiency,direction,max_int_torque,max_cont_torque"
GEAR_ROW = dict(ratio="66", mass="0.194", inertia="7e-8", efficiency="0.7", max_int_torque="6.0", max_cont_torque="4.5")


def _main(argv: list[str], capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return exc.value.code, err


# overrides the schema accepted (with its ranges open on one side) -> the field path and the allowed range
ACCEPTED_BEFORE: dict[str, tuple[str, str]] = {
    "sizing.lever_ratios=[1e9]": ("sizing.lever_ratios[0]", "range 0.01 <= x <= 100"),
    "motion.initial_speed_m_per_s=1e9": ("motion.initial_speed_m_per_s", "range -15 <= x <= 15 m/s"),
    "actuators.joints.hip.motor.inductance_h=5": ("actuators.joints.hip.motor.inductance_h", "range 0 <= x <= 0.1 H"),
    "contact.friction_velocity_m_per_s=1e-12": ("contact.friction_velocity_m_per_s", "range 1e-05 <= x <= 1 m/s"),
    "pipeline.voltage_clip_smoothing_v=1e6": ("pipeline.voltage_clip_smoothing_v", "range 0 <= x <= 10 V"),
    "actuators.biarticular=[{name: x, joints: [hip, knee], lever_arms_m: [50, 0.02], stiffness_n_per_m: 1e3}]": (
        "actuators.biarticular[0].lever_arms_m[0]", "range -0.5 <= x <= 0.5 m"),
    "actuators.joints.hip.motor.max_speed_rpm=1e12": ("actuators.joints.hip.motor.max_speed_rpm",
                                                      "range 0 < x <= 200000 rpm"),
    "actuators.joints.hip.motor.nominal_current_a=1e9": ("actuators.joints.hip.motor.nominal_current_a",
                                                         "range 0.01 <= x <= 1000 A"),
    "sizing.current_limit_a=1e9": ("sizing.current_limit_a", "range 0.01 <= x <= 1000 A"),
    "actuators.driver.supply_voltage_v=1e9": ("actuators.driver.supply_voltage_v", "range 1 <= x <= 400 V"),
    "actuators.driver.peak_current_a=1e-9": ("actuators.driver.peak_current_a", "range 0.01 <= x <= 1000 A"),
    "solver.max_iter=1000000000": ("solver.max_iter", "range 1 <= x <= 100000"),
    "checks.design.max_peak_grf_bw=1e9": ("checks.design.max_peak_grf_bw", "range 0 < x <= 1000"),
    "checks.design.min_stances_per_foot=1000000": ("checks.design.min_stances_per_foot", "range 0 <= x <= 1000"),
    "robot.links.1.shape.radius_m=30": ("robot.links[1].shape.radius_m", "range 0 < x <= 5 m"),
    "robot.joints.0.origin_m=[0, 0, 1e6]": ("robot.joints[0].origin_m[2]", "range -5 <= x <= 5 m"),
    "robot.contacts.0.position_m=[0, 0, -330]": ("robot.contacts[0].position_m[2]", "range -5 <= x <= 5 m"),
}


@pytest.mark.parametrize("override", sorted(ACCEPTED_BEFORE))
def test_nonsense_override_is_refused(override, tmp_path, capsys):
    field, allowed = ACCEPTED_BEFORE[override]
    code, err = _main(["run", str(HOPPING), override, "--out", str(tmp_path / "r")], capsys)
    lines = [m for m in err.splitlines() if m.startswith("error:") or "command-line override" in m]
    assert code == 2 and len(lines) == 1, err  # one message, no "allowed: a string" for the motor mapping
    assert f": {field}:" in lines[0] and allowed in lines[0], err


def test_union_field_gives_only_the_real_error(capsys):
    """A motor given by its parameters with one bad value: the message is that value's, not
    'allowed: a string' for the whole mapping (which the str | parameters union used to add first)."""
    code, err = _main(["run", str(HOPPING), "actuators.joints.hip.motor.rotor_inertia_kg_m2=0"], capsys)
    assert code == 2 and "allowed: a string" not in err, err
    assert "actuators.joints.hip.motor.rotor_inertia_kg_m2: value 0: allowed: a finite number >= 1e-10" in err, err


def _csv(path: Path, header: str, values: dict, key: str, kind: str, **changes: str) -> Path:
    row = {**values, **changes}
    cells = {"key": key, "manufacturer": "Maxon", "ID": "999001", "type": kind, "stages": "3", "direction": "1",
             "max_int_torque": "Inf", "max_int_speed": "523.6", "max_cont_speed": "Inf", "max_cont_power": "Inf",
             "coulomb_friction": "NaN", "viscous_friction": "NaN", **row}
    path.write_text(header + "\n" + ",".join(cells[c] for c in header.split(",")) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("kind, changes, says", [
    ("motor", {"k_t": "1e300"}, "torque_constant: value 1e+300, allowed 1e-05 .. 100"),
    ("motor", {"R": "1e-300"}, "resistance: value 1e-300, allowed 0.0001 .. 10000"),
    ("motor", {"mass": "1e9"}, "mass: value 1e+09, allowed 0.0001 .. 100"),
    ("motor", {"V": "1e6"}, "nominal_voltage: value 1e+06, allowed 0.5 .. 1000"),
    ("motor", {"I_nom": "1e9"}, "nominal_current: value 1e+09, allowed 1e-05 .. 1000"),
    ("motor", {"Rth1": "1e-300"}, "thermal_resistance_winding_housing: value 1e-300"),
    ("gearhead", {"ratio": "1e12"}, "ratio: value 1e+12, allowed 0.1 .. 100000"),
    ("gearhead", {"max_cont_torque": "1e-300"}, "max_continuous_torque: value 1e-300"),
    ("gearhead", {"efficiency": "75"}, "column 'efficiency': value '75' cannot be used; allowed: a number in (0, 1]"),
])
def test_catalog_row_outside_its_physical_range(tmp_path, kind, changes, says):
    header, values = (MOTOR_HEADER, MOTOR_ROW) if kind == "motor" else (GEAR_HEADER, GEAR_ROW)
    path = _csv(tmp_path / "mine.csv", header, values, "MY_UNIT", "BLDC" if kind == "motor" else "planetary", **changes)
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path])
    assert says in str(exc.value) and "mine.csv" in str(exc.value), str(exc.value)


@pytest.mark.parametrize("line, says", [
    ("  max_efficiency: 1.5\n", "column 'max_efficiency': value 1.5 cannot be used; allowed: a number in (0, 1]"),
    ("  max_efficiency: 0.7\n  backdrive_efficiency: 2.0\n", "column 'backdrive_efficiency': value 2.0"),
])
def test_catalog_yaml_efficiency_above_one(tmp_path, line, says):
    path = tmp_path / "mine.yaml"
    path.write_text("gearheads:\n- id: MY_GP\n  family: GP 32 C\n  order_number: '999167'\n  reduction_absolute: 66.0\n"
                    + line + "  mass_inertia_kg_m2: 7.0e-08\n  mass_kg: 0.194\n  max_continuous_torque_nm: 4.5\n"
                    "  max_intermittent_torque_nm: 6.0\n", encoding="utf-8")
    with pytest.raises(CatalogError, match="allowed: a number in") as exc:
        load_catalog_files([path])
    assert says in str(exc.value), str(exc.value)


def test_catalog_csv_with_a_byte_order_mark(tmp_path):
    """A CSV saved by a spreadsheet program (UTF-8 with BOM) used to be read as a compatibility
    table of the unknown motor '\\ufeffkey'."""
    path = _csv(tmp_path / "mine.csv", GEAR_HEADER, GEAR_ROW, "MY_GP", "planetary")
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    cat = load_catalog_files([path])
    assert cat.gearhead("MY_GP").ratio == 66.0


def test_validate_with_an_override(capsys):
    code, err = _main(["validate", str(HOPPING), "pipeline.duration_s=1"], capsys)
    assert code == 2 and "'pipeline.duration_s=1' is an override" in err and "file not found" not in err, err


@pytest.mark.parametrize("option, value", [("--voltage", "-5"), ("--voltage", "nan"), ("--max-mass", "0")])
def test_catalog_list_with_a_filter_that_matches_nothing(option, value, capsys):
    code, err = _main(["catalog", "list", option, value], capsys)
    assert code == 2 and f"{option}: value" in err and "allowed: a finite number" in err, err


def test_compare_with_missing_groups_is_refused_before_simulating(tmp_path, capsys):
    start = time.perf_counter()
    code, err = _main(["compare", str(HOPPING), "310007+166940@hip=3", "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and "none for knee, ankle" in err and "pipeline:" not in err, err
    assert time.perf_counter() - start < 60


def test_api_load_overrides_as_one_string():
    with pytest.raises(UserError, match="a single string; allowed: a list of key=value strings"):
        api.load(HOPPING, "pipeline.duration_s=0.64")
    assert api.load(HOPPING, None).overrides == ()


@pytest.mark.parametrize("units", [[], "310007+166940"])
def test_api_compare_without_a_unit_list(hopping_loaded, units):
    with pytest.raises(UserError, match="compare needs a list of one or more units"):
        api.compare(hopping_loaded, units, write=False)


@pytest.mark.parametrize("override, field, allowed", [
    ("ocp.running.speed_m_per_s=20", "ocp.running.speed_m_per_s", "range 0 < x <= 15 m/s"),
    ("ocp.cycle.max_s=1000", "ocp.cycle.max_s", "range 0.05 <= x <= 10 s"),
    ("ocp.solver.max_iter=1000000000", "ocp.solver.max_iter", "range 1 <= x <= 100000"),
])
def test_ocp_setting_outside_its_range(override, field, allowed, capsys):
    """20 m/s used to be accepted, and IPOPT then iterated for over 10 minutes."""
    code, err = _main(["optimize", str(ROOT / "problems" / "ocp_running.yaml"), override], capsys)
    assert code == 2 and f": {field}:" in err and allowed in err, err


def test_codesign_bounds_within_the_parameter_ranges(capsys):
    """A co-design lever ratio up to 1000 (the schema's lever ratio is at most 100) used to be accepted."""
    code, err = _main(["optimize", str(ROOT / "problems" / "ocp_codesign_hopping.yaml"),
                       "ocp.design.lever_ratio.hip={min: 1.0, max: 1000}"], capsys)
    assert code == 2 and "ocp.design.lever_ratio.hip.max: value 1000: allowed: 0.01 <= x <= 100" in err, err
