"""Gait files read strictly: units, knee sign convention and number syntax (issue 12: a file in
radians and a knee column in the robot's sign both ran to OK without a warning; ``1_0.5`` was read
as 10.5). Each case is the shipped running cycle with one change; the error names file, line, column.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from biped_ocp.errors import ReferenceDataError
from biped_ocp.reference import DEFAULT_RUNNING_CSV, load_gait_csv

ANGLES = ("hip_flexion_r_deg", "knee_flexion_r_deg", "ankle_dorsiflexion_r_deg")


def rows() -> list[list[str]]:
    with DEFAULT_RUNNING_CSV.open(newline="", encoding="utf-8") as handle:
        return [r for r in csv.reader(handle)]


def write(tmp_path: Path, table: list[list[str]], name: str = "gait.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(",".join(r) for r in table) + "\n", encoding="utf-8")
    return path


def transformed(columns: tuple[str, ...], fn) -> list[list[str]]:
    table = rows()
    idx = [table[0].index(c) for c in columns]
    for r in table[1:]:
        for i in idx:
            r[i] = repr(fn(float(r[i])))
    return table


def test_shipped_cycle_passes() -> None:
    gait = load_gait_csv(DEFAULT_RUNNING_CSV)
    assert gait.knee_flexion_deg.max() > 60  # the checks below do not trip on real data


def test_radians_are_refused(tmp_path: Path) -> None:
    path = write(tmp_path, transformed(ANGLES, math.radians))
    with pytest.raises(ReferenceDataError) as exc:
        load_gait_csv(path)
    text = str(exc.value)
    assert "gait.csv" in text and "knee_flexion_r_deg" in text and "look like radians" in text, text
    assert "lines " in text and "180/pi" in text, text


def test_knee_in_robot_sign_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, transformed(ANGLES[1:2], lambda x: -x))
    with pytest.raises(ReferenceDataError) as exc:
        load_gait_csv(path)
    text = str(exc.value)
    assert "column 'knee_flexion_r_deg'" in text and "robot's convention" in text and "negate the column" in text, text
    table = rows()
    knee = [float(r[table[0].index("knee_flexion_r_deg")]) for r in table[1:]]
    line = 2 + knee.index(max(knee))  # the most flexed sample is the most negative after the flip
    assert f"line {line}," in text, text


def test_slight_hyperextension_is_fine(tmp_path: Path) -> None:
    path = write(tmp_path, transformed(ANGLES[1:2], lambda x: x - 15.0))  # min about -6 deg, most samples > -5
    assert load_gait_csv(path).knee_flexion_deg.min() < -5


@pytest.mark.parametrize("cell", ["1_0.5", "١٠", "1.5e", "0x10", "10,5"])
def test_numbers_are_parsed_strictly(tmp_path: Path, cell: str) -> None:
    table = rows()
    col = table[0].index("hip_flexion_r_deg")
    if cell == "10,5":  # a decimal comma shifts the fields: caught as a field-count error
        table[5][col] = "10,5"
    else:
        table[5][col] = cell
    path = write(tmp_path, table)
    with pytest.raises(ReferenceDataError) as exc:
        load_gait_csv(path)
    text = str(exc.value)
    assert "line 6" in text, text
    if cell != "10,5":
        assert "hip_flexion_r_deg" in text and "not" in text, text
