"""User catalogs against the shipped one: a user record with a shipped key or order number is an
error unless it says ``overrides: true`` (then it replaces the shipped record and its name says so,
which the model summary prints); a key or order number twice in the user files is an error naming
both rows. (issue 12: "a user catalog row with the order number of a shipped motor silently replaces
it on every joint while the model summary still names the shipped motor; duplicate order numbers in
one file: the first silently wins".)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from biped_ocp.catalog import load_catalog, load_catalog_files
from biped_ocp.errors import CatalogError
from biped_ocp.model.units import motor_from_catalog

MOTOR = """\
- id: {key}
  family: RE
  name: {name}
  order_number: '{order}'
  nominal_voltage_v: 24.0
  torque_constant_nm_per_a: 0.05
  terminal_resistance_ohm: 1.0
  rotor_inertia_kg_m2: 5.0e-6
  stall_torque_nm: 1.2
  mass_kg: 0.3
{extra}"""


def user_yaml(path: Path, *motors: dict) -> Path:
    body = "".join(MOTOR.format(**{"name": "my motor", "extra": "", **m}) for m in motors)
    path.write_text("motors:\n" + body, encoding="utf-8")
    return path


def test_shipped_order_number_is_an_error(tmp_path: Path) -> None:
    path = user_yaml(tmp_path / "mine.yaml", {"key": "MY_RE30", "order": "310007"})
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path], include_default=True)
    text = str(exc.value)
    assert "mine.yaml:2" in text and "'310007'" in text and "RE30_60W_24V_310007" in text, text
    assert "maxon_catalog.yaml:" in text and "overrides: true" in text, text


def test_shipped_key_is_an_error(tmp_path: Path) -> None:
    path = user_yaml(tmp_path / "mine.yaml", {"key": "RE30_60W_24V_310007", "order": "999001"})
    with pytest.raises(CatalogError, match=r"mine.yaml:2: motor 'RE30_60W_24V_310007' has the key"):
        load_catalog_files([path], include_default=True)


def test_override_replaces_the_shipped_record_and_says_so(tmp_path: Path) -> None:
    path = user_yaml(tmp_path / "mine.yaml", {"key": "MY_RE30", "order": "310007", "extra": "  overrides: true\n"})
    cat = load_catalog_files([path], include_default=True)
    mine = cat.motor("310007")
    assert mine is cat.motor("MY_RE30") is cat.motor("RE30_60W_24V_310007")
    assert mine.torque_constant == 0.05 and "user" in mine.locations
    assert "[user record mine.yaml:2, replaces RE30_60W_24V_310007]" in mine.name, mine.name
    model_name = motor_from_catalog(mine).name  # what the model summary prints for the joint
    assert "user record mine.yaml:2" in model_name, model_name
    assert load_catalog().motor("310007").torque_constant != 0.05  # the shipped catalog is untouched


def test_override_flag_must_be_boolean(tmp_path: Path) -> None:
    bad_flag = {"key": "MY_RE30", "order": "310007", "extra": "  overrides: yes please\n"}
    path = user_yaml(tmp_path / "mine.yaml", bad_flag)
    with pytest.raises(CatalogError, match="overrides"):
        load_catalog_files([path], include_default=True)


def test_duplicate_order_number_in_one_file_names_both_rows(tmp_path: Path) -> None:
    path = user_yaml(tmp_path / "mine.yaml", {"key": "MINE_A", "order": "999001"}, {"key": "MINE_B", "order": "999001"})
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path], include_default=True)
    text = str(exc.value)
    assert "mine.yaml:12" in text and "mine.yaml:2" in text and "order number '999001'" in text, text


def test_duplicate_key_in_one_file_names_both_rows(tmp_path: Path) -> None:
    path = user_yaml(tmp_path / "mine.yaml", {"key": "MINE_A", "order": "999001"}, {"key": "MINE_A", "order": "999002"})
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path], include_default=True)
    text = str(exc.value)
    assert "mine.yaml:12" in text and "mine.yaml:2" in text and "MINE_A" in text, text


def test_csv_override_column(tmp_path: Path) -> None:
    header = "key,ID,V,k_t,R,mass,inertia,omega_nl,I_nl,I_nom"
    row = "MM_310007,310007,24,0.02,1.0,0.1,1e-6,1150,0.05,1.0"
    bad = tmp_path / "bad.csv"
    bad.write_text(f"{header}\n{row}\n", encoding="utf-8")
    with pytest.raises(CatalogError, match=r"bad.csv:2: motor 'MM_310007'"):
        load_catalog_files([bad], include_default=True)
    good = tmp_path / "good.csv"
    good.write_text(f"{header},overrides\n{row},1\n", encoding="utf-8")
    assert load_catalog_files([good], include_default=True).motor("310007").torque_constant == 0.02
    typo = tmp_path / "typo.csv"
    typo.write_text(f"{header},overrides\n{row},maybe\n", encoding="utf-8")
    with pytest.raises(CatalogError, match="overrides"):
        load_catalog_files([typo], include_default=True)
