"""Sec. IV-B pre-selection (Radkhah and von Stryk, IROS 2011) reproduced from the catalog.

Reference figures (paper, Sec. IV-B): RE 30 310007 no-load speed 8810 rpm, derated by 20 %:
7048 rpm; with n_g = 66 and 16 rpm (hip), 33 rpm (knee, ankle): n_p ~ 7 and ~ 3
(7048 / 66 / 16 = 6.67, 7048 / 66 / 33 = 3.24).
"""

from __future__ import annotations

import pytest

from biped_ocp.catalog import load_catalog
from biped_ocp.cli.main import main
from biped_ocp.errors import UserError
from biped_ocp.sizing.preselect import (
    GRAVITY,
    PAPER_SPEED_TARGETS_RPM,
    RPM,
    derated_speed,
    mechanical_power,
    preselect,
    required_lever_ratio,
    static_joint_torque,
)


@pytest.fixture(autouse=True)
def _progress_off():
    """Commands run through main() turn progress output on, bound to that test's captured stderr, which
    pytest closes afterwards: switch it off around every test of this file."""
    from biped_ocp import progress

    progress.disable()
    yield
    progress.disable()


@pytest.fixture(scope="module")
def drive():
    return load_catalog().reference_drive


TARGETS = {name: rpm * RPM for name, rpm in PAPER_SPEED_TARGETS_RPM.items()}


def test_derated_speed_is_7048_rpm(drive) -> None:
    motor, _ = drive
    rpm = derated_speed(motor.no_load_speed) / RPM
    # catalog 922.581 rad/s (8810 rpm rounded to 6 digits) -> 7048 rpm; tolerance: that rounding
    assert rpm == pytest.approx(7048.0, abs=0.01), f"derated speed {rpm} rpm, paper 7048 rpm"


@pytest.mark.parametrize("ratio, n_g", [("nominal", 66.0), ("absolute", 16224 / 245)])
def test_lever_ratios_match_paper(drive, ratio: str, n_g: float) -> None:
    motor, gear = drive
    result = preselect(motor, gear, TARGETS, ratio=ratio)
    assert result.gear_ratio == pytest.approx(n_g, rel=1e-12)
    for joint, rpm, paper_np in (("hip", 16.0, 7), ("knee", 33.0, 3), ("ankle", 33.0, 3)):
        j = result.joints[joint]
        expected = 7048.0 / n_g / rpm  # closed form, speeds in rpm
        assert j.lever_ratio == pytest.approx(expected, rel=1e-5), f"{joint}: {j.lever_ratio} vs {expected}"
        assert j.lever_ratio_rounded == paper_np, f"{joint}: n_p {j.lever_ratio:.3f} rounds to {j.lever_ratio_rounded}, paper ~{paper_np}"
    assert result.joints["hip"].lever_ratio_max_integer == 6


def test_joint_torques_of_reference_drive(drive) -> None:
    motor, gear = drive
    j = preselect(motor, gear, TARGETS).joints["knee"]
    # continuous: min(tau_N eta n_g, gear continuous 6 N m) * n_p = min(0.0856*0.7*66.22, 6) * 3
    assert j.continuous_torque == pytest.approx(min(0.0856 * 0.7 * (16224 / 245), 6.0) * 3, rel=1e-12)
    assert j.peak_torque == pytest.approx(7.5 * 3, rel=1e-12)  # gear intermittent 7.5 N m binds
    assert j.continuous_power == pytest.approx(j.continuous_torque * 33 * RPM, rel=1e-12)


def test_static_and_dynamic_requirements(drive) -> None:
    motor, gear = drive
    tau = static_joint_torque(9.2, 0.05, n_legs=2)
    assert tau == pytest.approx(9.2 * GRAVITY * 0.05 / 2, rel=1e-15)
    assert mechanical_power(2.0, 3.0) == 6.0
    result = preselect(motor, gear, TARGETS)
    assert result.check_static({"hip": tau, "knee": tau}) == {"hip": True, "knee": True}
    assert result.check_dynamic({"knee": 100.0}) == {"knee": False}


@pytest.mark.parametrize(
    "call",
    [
        lambda: derated_speed(-1.0),
        lambda: derated_speed(900.0, derating=1.0),
        lambda: required_lever_ratio(700.0, 66.0, 0.0),
        lambda: static_joint_torque(0.0, 0.1),
        lambda: static_joint_torque(9.2, 0.1, n_legs=0),
    ],
)
def test_bad_inputs_raise_user_error(call) -> None:
    with pytest.raises(UserError):
        call()


def test_cli_preselect_prints_paper_figures(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["catalog", "preselect", "--nominal-ratio"])
    out = capsys.readouterr().out
    assert exc.value.code == 0, out
    assert "8810 rpm" in out and "7048 rpm" in out and "n_g = 66" in out, out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.split() and line.split()[0] in TARGETS}
    assert rows["hip"][2:4] == ["6.67", "7"] and rows["knee"][2:4] == ["3.24", "3"], out


def test_cli_preselect_bad_speed_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["catalog", "preselect", "--speed", "hip=fast"])
    assert exc.value.code == 2
    assert "JOINT=RPM" in capsys.readouterr().err


def test_cli_preselect_gearhead_must_fit(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["catalog", "preselect", "--motor", "310007", "--gearhead", "203115"])
    assert exc.value.code == 2
    assert "does not fit" in capsys.readouterr().err


def test_problem_notes_table_i_and_hopping_speeds(drive) -> None:
    from biped_ocp.sizing.preselect import problem_notes

    motor, gear = drive
    pre = preselect(motor, gear, TARGETS)
    # Table I n_p (hip 3, knee 3, ankle 3) and the paper's hopping peak joint speeds (Sec. V-A: 21 / 42 / 37 rpm)
    peaks = {"hip": 21.0 * RPM, "knee": 42.0 * RPM, "ankle": 37.0 * RPM}
    notes = problem_notes(pre, {"hip": 3.0, "knee": 3.0, "ankle": 3.0}, peaks)
    assert len(notes) == 4, notes  # hip n_p differs from ~7; every target is below the motion's peak speed
    assert notes[0].startswith("hip: the problem's n_p 3 differs from the rule's 6.6") and "(~7)" in notes[0], notes
    assert all("below the reference's peak joint speed" in n for n in notes[1:]), notes
    assert problem_notes(pre, {"hip": 7.0, "knee": 3.0, "ankle": 3.0}, {"hip": 1.0, "knee": 1.0, "ankle": 1.0}) == []
