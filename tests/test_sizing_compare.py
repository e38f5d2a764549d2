"""``biped-ocp compare``: unit syntax, and a real comparison of two units on 0.64 s of hopping (the
screen and step-3 utilizations are the functions tested in test_sizing.py / test_sizing_confirm.py;
here: the command's plumbing, n_p given vs chosen, the files written)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from biped_ocp.cli.main import main
from biped_ocp.report.staging import MARKER
from biped_ocp.sizing import SizingError
from biped_ocp.sizing.compare import UnitSpec, parse_unit

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _progress_off():
    """main() turns progress output on, bound to this test's captured stderr; turn it off again so
    that later tests do not write to a closed stream."""
    yield
    from biped_ocp import progress

    progress.disable()


@pytest.mark.parametrize("text, spec", [
    ("310007+166940", UnitSpec("310007", "166940", None)),
    (" RE30_60W_24V_310007 + GP32C_166940 @hip=3, knee=3.5,ankle=2 ",
     UnitSpec("RE30_60W_24V_310007", "GP32C_166940", {"hip": 3.0, "knee": 3.5, "ankle": 2.0})),
])
def test_parse_unit(text: str, spec: UnitSpec) -> None:
    assert parse_unit(text) == spec


@pytest.mark.parametrize("text", ["310007", "310007+", "310007+166940@hip", "310007+166940@hip=-1", "a+b+c"])
def test_parse_unit_errors(text: str) -> None:
    with pytest.raises(SizingError, match="MOTOR\\+GEARHEAD"):
        parse_unit(text)


def test_compare_command_writes_side_by_side_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    code = None
    try:
        main(["compare", str(ROOT / "problems" / "biobiped1_hopping.yaml"), "310007+166940@hip=3,knee=3,ankle=3",
              "EC4pole30_100W_24V_309756+GP32HP_326664", "--out", str(out), "--set", "pipeline.duration_s=0.64"])
    except SystemExit as exc:
        code = exc.code
    assert code in (None, 0), capsys.readouterr().err
    names = sorted(p.name for p in out.iterdir())
    assert names == [MARKER, "comparison.csv", "index.html", "summary.json", "torque_speed_ankle.png", "torque_speed_hip.png",
                     "torque_speed_knee.png", "traces_ankle.png", "traces_hip.png", "traces_knee.png"], names
    rows = list(csv.DictReader((out / "comparison.csv").open(encoding="utf-8")))
    assert [r["unit"] for r in rows] == ["RE30_60W_24V_310007 + GP32C_166940",
                                         "EC4pole30_100W_24V_309756 + GP32HP_326664"]
    assert rows[0]["n_p"] == "hip=3 knee=3 ankle=3"  # given n_p kept
    units = json.loads((out / "summary.json").read_text())["units"]
    for u in units:
        assert set(u["step3_utilization"]) == {"hip", "knee", "ankle", "robot"} and u["supply"]["peak_supply_current"] > 0
    # the paper's unit fails the screen on the gearhead's peak torque (the stiff robot's impact spikes)
    assert units[0]["screen_binding"] == "hip: gearhead_peak_torque" and units[0]["screen_margin"] < 0
    page = (out / "index.html").read_text()
    assert "utilization per limit (screen / step 3)" in page and page.count("data:image/png;base64,") == 6


def test_compare_unknown_group_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["compare", str(ROOT / "problems" / "biobiped1_hopping.yaml"), "310007+166940@hip=3,elbow=2",
              "--set", "pipeline.duration_s=0.64"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "elbow" in err and "allowed: one n_p for each of hip, knee, ankle" in err, err
