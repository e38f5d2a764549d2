"""Physically absurd input: refused at validation (exit 2) when a value is outside its physical
range, or judged IMPLAUSIBLE (exit 1, one paragraph) when the values are in range but the result is
not physical; never "ok" and exit 0, never a traceback.

* a ground 1000x softer than the hopping problem's (k = 1e-3 N/m^1.5): the robot used to sink
  1.27 km with status ok (the allowance was 5 static penetrations, which grow without bound),
  ``run`` then raised in the filmstrip and ``size`` and ``compare`` screened and ranked units on
  it with exit 0. Now k is refused below 1e3 N/m^n; at k = 1e3 (in range) the robot starts 127 mm
  deep, beyond the absolute 2 cm floor: ``run``, ``size`` and ``compare`` exit 1 (slow: a new
  contact law recompiles step 1); so does a start 5 cm deep with an allowance of 1000 static
  penetrations (default run).
* n_p = 1e9 on the hip gave 5.9e9 A and 1.3e12 rpm with status ok; ``compare ...@hip=1e9`` the
  same. Now both are refused (exit 2) with the lever ratio's range.
* a user catalog gearhead of efficiency 7.5 loaded and gave negative energies: refused (exit 2).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from biped_ocp import api
from biped_ocp.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"
CATALOG_PROBLEM = ROOT / "problems" / "biobiped1_hopping_catalog.yaml"
SHORT = "pipeline.duration_s=0.32"
UNIT = "310007+166940@hip=3,knee=3,ankle=3"


def _main(argv: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    return exc.value.code, cap.out, cap.err


# override -> (field path, what the message must say is allowed)
OUT_OF_RANGE: dict[str, tuple[str, str]] = {
    "contact.stiffness_n_per_m_pow=1e-3": ("contact.stiffness_n_per_m_pow", "range 1000 <= x <= 1e+12 N/m^n"),
    "actuators.joints.hip.lever_ratio=1e9": ("actuators.joints.hip.lever_ratio", "range 0.01 <= x <= 100"),
    "actuators.joints.hip.gearhead.efficiency=7.5": ("actuators.joints.hip.gearhead.efficiency",
                                                     "range 0.05 <= x <= 1"),
    "actuators.joints.hip.gearhead.ratio=0.5": ("actuators.joints.hip.gearhead.ratio", "range 1 <= x <= 10000"),
    "actuators.joints.hip.motor.resistance_ohm=1e-9": ("actuators.joints.hip.motor.resistance_ohm",
                                                       "range 0.001 <= x <= 1000 ohm"),
    "actuators.joints.hip.motor.back_emf_constant_v_s_per_rad=0.26": (
        "actuators.joints.hip.motor.back_emf_constant_v_s_per_rad", "within 5 % of it"),
    "actuators.supply_voltage_v=1e6": ("actuators.supply_voltage_v", "range 1 <= x <= 400 V"),
    "contact.damping_s_per_m=1e6": ("contact.damping_s_per_m", "range 0 <= x <= 100 s/m"),
    "contact.smoothing_m=10": ("contact.smoothing_m", "range 1e-07 <= x <= 0.01 m"),
    "motion.initial_clearance_m=1000": ("motion.initial_clearance_m", "range -1 <= x <= 10 m"),
    "pipeline.derivative_filter.cutoff_hz=1e-6": ("pipeline.derivative_filter.cutoff_hz", ">= 0.1 Hz"),
    "pipeline.integrator.rtol=1e-300": ("pipeline.integrator.rtol", ">= 1e-14"),
    "checks.plausibility.ground_penetration_factor=1e9": ("checks.plausibility.ground_penetration_factor",
                                                          "range 0 < x <= 1000"),
    "robot.links.1.shape.length_m=330": ("robot.links[1].shape.length_m", "range 0 < x <= 5 m"),
    "reference.cycle_s=1000": ("reference.cycle_s", "range 0.05 <= x <= 10 s"),
}


@pytest.mark.parametrize("override", sorted(OUT_OF_RANGE))
def test_out_of_range_is_refused_with_its_range(override, tmp_path, capsys):
    field, allowed = OUT_OF_RANGE[override]
    code, _, err = _main(["run", str(HOPPING), override, "--out", str(tmp_path / "r")], capsys)
    assert code == 2, err
    line = next((m for m in err.splitlines() if f": {field}:" in m), "")
    assert f"command-line override {override!r}" in line and allowed in line, err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("unit, says", [
    ("310007+166940@hip=1e9,knee=3,ankle=3", "allowed: 0.01 <= n_p <= 100"),
    ("310007+166940@hip=3,hip=4,knee=3,ankle=3", "gives hip a second n_p"),
])
def test_compare_refuses_a_bad_n_p_before_simulating(unit, says, tmp_path, capsys):
    code, out, err = _main(["compare", str(HOPPING), unit, "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and says in err, err
    assert "pipeline:" not in err and not (tmp_path / "c").exists(), err  # refused before the simulation


def test_user_gearhead_with_efficiency_above_one(tmp_path, capsys):
    (tmp_path / "gears.csv").write_text(
        "key,manufacturer,ID,type,stages,ratio,mass,inertia,efficiency,direction,max_int_torque,max_cont_torque\n"
        "MY_GP32,Maxon,999166,planetary,3,66,0.194,7e-8,7.5,1,6.0,4.5\n", encoding="utf-8")
    text = CATALOG_PROBLEM.read_text(encoding="utf-8").replace("robot: robots/", f"robot: {ROOT}/problems/robots/")
    problem = tmp_path / "p.yaml"
    problem.write_text(text.replace("  supply_voltage_v: 24.0\n", "  supply_voltage_v: 24.0\n  catalog: gears.csv\n"),
                       encoding="utf-8")
    code, _, err = _main(["validate", str(problem)], capsys)
    assert code == 2 and "gears.csv, line 2, row MY_GP32, column 'efficiency'" in err, err
    assert "value '7.5'" in err and "a number in (0, 1]" in err, err


def _implausible(verb: str, overrides: list[str], tmp_path: Path, capsys) -> None:
    out = tmp_path / "r"
    sets = [a for o in overrides for a in ("--set", o)]
    argv = {"run": ["run", str(HOPPING), *overrides, SHORT, "--no-animation", "--out", str(out)],
            "size": ["size", str(HOPPING), *overrides, SHORT, "--out", str(out)],
            "compare": ["compare", str(HOPPING), UNIT, *sets, "--set", SHORT, "--out", str(out)]}[verb]
    code, stdout, err = _main(argv, capsys)
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert code == 1 and len(errors) == 1, err
    assert "IMPLAUSIBLE" in errors[0] and "ground_penetration" in errors[0] and "absolute floor" in errors[0], err
    if verb == "run":
        assert "NOT A RESULT: simulation IMPLAUSIBLE" in stdout
    else:
        assert not out.exists(), "a screen or comparison was written on an implausible demand simulation"


@pytest.mark.parametrize("verb", ["run", "size", "compare"])
def test_absolute_floor_whatever_the_factor(verb, tmp_path, capsys):
    """A start 5 cm inside the ground with a relative allowance of 1000 static penetrations (1.27 m):
    the 2 cm floor makes it implausible (no recompilation: only the initial state and a threshold change)."""
    _implausible(verb, ["motion.initial_clearance_m=-0.05", "checks.plausibility.ground_penetration_factor=1000"],
                 tmp_path, capsys)


@pytest.mark.slow
@pytest.mark.parametrize("verb", ["run", "size", "compare"])
def test_soft_ground_in_range_is_implausible(verb, tmp_path, capsys):
    """k = 1e3 N/m^1.5 (the softest allowed): 127 mm deep at the start, beyond the 2 cm floor,
    although 5 static penetrations (1 m) would allow it. Slow: a new contact law recompiles step 1
    (about a minute)."""
    _implausible(verb, ["contact.stiffness_n_per_m_pow=1e3"], tmp_path, capsys)


def test_compare_marks_an_implausible_step3_run(tmp_path, capsys):
    """n_p = 0.01 on every joint (in range): the knees fold through themselves (378 deg beyond the
    limit) and the hip sinks 72 cm into the ground in step 3; the unit is not confirmed, and its
    line says why (it used to read like any other unit that misses a limit)."""
    code, stdout, err = _main(["compare", str(HOPPING), "310007+166940@hip=0.01,knee=0.01,ankle=0.01",
                               "--out", str(tmp_path / "c")], capsys)
    assert code == 0, err
    line = next(m for m in stdout.splitlines() if "310007" in m)
    assert line.startswith("  NO ") and "step-3 simulation IMPLAUSIBLE, not a result" in line, stdout


def test_a_motor_starts_no_faster_than_its_no_load_speed(hopping_loaded):
    """n_p = 100 on the hip asked step 3 to start the motor at 15 x its no-load speed (step 2's
    speed times z = 6600), and the run was implausible from t = 0; the start is now limited to the
    no-load speed at the supply, and the design gets its verdict (infeasible: the hip cannot keep up)."""
    outcome = api.pipeline(api.load(HOPPING, [SHORT, "actuators.joints.hip.lever_ratio=100"]), convergence=False)
    v = outcome.verdicts
    assert v.status == "ok" and v.design == "infeasible" and "hip" in v.design_reason, (v.status_reason, v.design)
    speed = next(c for c in v.plausibility if c.name == "motor_speed")
    assert speed.value <= 3.0
