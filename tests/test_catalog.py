"""Catalog: loading, lookups, the paper's reference drive (Table I), consistency checks, errors.

Golden file: ``tests/golden/catalog_check.txt`` holds the exact output of ``check_catalog`` on the
shipped catalog (reviewed in diffs). Regenerate after a deliberate change with::

    BIPED_OCP_UPDATE_GOLDEN=1 /work/venv/bin/pytest -q tests/test_catalog.py -k golden
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp.catalog import (
    CATALOG_FILES,
    Catalog,
    check_catalog,
    format_findings,
    load_catalog,
    load_catalog_files,
    load_catalog_path,
)
from biped_ocp.cli.main import main
from biped_ocp.errors import CatalogError
from biped_ocp.paths import catalog_dir

GOLDEN = Path(__file__).parent / "golden" / "catalog_check.txt"
GOLDEN_HEADER = (
    "# Findings of biped_ocp.catalog.check_catalog on the shipped catalog (catalogs/).\n"
    "# Regenerate: BIPED_OCP_UPDATE_GOLDEN=1 pytest -q tests/test_catalog.py -k golden\n"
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
def catalog() -> Catalog:
    return load_catalog()


def _run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    return int(exc.value.code), out, err


# --- loading --------------------------------------------------------------------------------------------


def test_every_mgdb_motor_and_gearhead_loads(catalog: Catalog) -> None:
    mgdb_motors = [m for m in catalog.motors if "mgdb" in m.locations]
    mgdb_gears = [g for g in catalog.gearheads if "mgdb" in g.locations]
    assert len(mgdb_motors) == 640, f"MGDB motors loaded: {len(mgdb_motors)} (README: 640)"
    assert len(mgdb_gears) == 1897, f"MGDB gearheads loaded: {len(mgdb_gears)} (README: 1897)"
    # the raw MGDB tables alone, through the user-file loader
    raw = load_catalog_files([catalog_dir() / "mgdb_maxon_motors.csv", catalog_dir() / "mgdb_maxon_gearboxes.csv",
                              catalog_dir() / "mgdb_maxon_compat.csv"])
    assert (len(raw.motors), len(raw.gearheads), raw.n_pairs) == (640, 1897, 60143), repr(raw)


def test_curated_records_merge_with_mgdb_rows(catalog: Catalog) -> None:
    curated = [m for m in catalog.motors if "curated" in m.locations]
    assert len(curated) == 34, f"curated motors: {len(curated)} (maxon_catalog.md: 34)"
    assert len([g for g in catalog.gearheads if "curated" in g.locations]) == 303
    re40 = catalog.motor("MM_148867")
    assert re40.key == "RE40_150W_24V_148867" and set(re40.locations) == {"curated", "mgdb"}
    assert catalog.motor("148867") is re40
    assert re40.provenance["viscous_damping"] == "unknown"
    assert math.isnan(re40.viscous_damping)


def test_lookups_by_key_alias_and_order_number(catalog: Catalog) -> None:
    assert catalog.motor("310007") is catalog.motor("RE30_60W_24V_310007")
    assert catalog.motor("268214") is catalog.motor("310007")  # same winding (maxon_catalog.md)
    assert catalog.motor("re30_60w_24v_310007").key == "RE30_60W_24V_310007"
    gear = catalog.gearhead("166940")
    assert gear is catalog.gearhead("MM_166940") is catalog.gearhead("GP32C_166940")
    assert gear.family == "GP 32 C" and gear.stages == 3 and gear.ratio_fraction == "16224/245"
    assert gear.ratio == pytest.approx(16224 / 245, rel=1e-15)


def test_unknown_key_suggests_close_matches(catalog: Catalog) -> None:
    with pytest.raises(CatalogError) as exc:
        catalog.motor("RE30_60W_24V_31007")
    assert "RE30_60W_24V_310007" in str(exc.value), str(exc.value)
    with pytest.raises(CatalogError, match="unknown gearhead '1669400'"):
        catalog.gearhead("1669400")


def test_compatibility(catalog: Catalog) -> None:
    motor = catalog.motor("310007")
    families = {g.family for g in catalog.compatible_gearheads(motor)}
    assert families == {"GP 32 A", "GP 32 C"}, families
    assert catalog.fits("310007", "166940")
    gp42 = next(g for g in catalog.gearheads if g.family == "GP 42 C")
    assert not catalog.fits(motor, gp42)
    with pytest.raises(CatalogError, match="does not fit motor RE30_60W_24V_310007"):
        catalog.require_fit(motor, gp42)
    # MGDB motors keep their MGDB compatibility (MM_606793: first row of the compatibility table, 30 gearheads)
    assert len(catalog.compatible_gearheads("MM_606793")) == 30
    assert catalog.n_pairs >= 60143


def test_filters(catalog: Catalog) -> None:
    re24 = catalog.filter_motors(family="re", voltage=24.0)
    assert {m.order_number for m in re24} == {"118752", "310007", "148867", "578296"}
    light = catalog.filter_motors(max_mass=0.3, min_power=50.0)
    assert light and all(m.mass <= 0.3 and m.nominal_power >= 50.0 for m in light)
    assert catalog.motor("310007") in light


# --- the paper's reference drive (Table I) ------------------------------------------------------------


def _within_rounding(value: float, paper: float, digits: int = 2) -> bool:
    """True if ``value`` rounds to ``paper`` at ``digits`` significant digits (half-unit tolerance)."""
    unit = 10 ** (math.floor(math.log10(abs(paper))) - digits + 1)
    return abs(value - paper) <= 0.5 * unit * (1 + 1e-9)


@pytest.mark.parametrize(
    ("field", "paper"),
    [
        ("torque_constant", 2.6e-2),  # k_t [N m/A]
        ("rotor_inertia", 3.3e-6),  # I_m [kg m^2]; datasheet 33.5 g cm^2
        ("back_emf_constant", 2.6e-2),  # k_v [V s/rad]
        ("resistance", 0.611),  # R_a [ohm], 3 digits in the paper
    ],
)
def test_reference_motor_matches_table_1(catalog: Catalog, field: str, paper: float) -> None:
    motor, _ = catalog.reference_drive
    value = getattr(motor, field)
    digits = 3 if field == "resistance" else 2
    assert _within_rounding(value, paper, digits), f"{field}: catalog {value}, Table I {paper}"


def test_reference_gearhead_matches_table_1(catalog: Catalog) -> None:
    motor, gear = catalog.reference_drive
    assert motor.key == "RE30_60W_24V_310007" and gear.order_number == "166940"
    assert gear.ratio_nominal == 66 and _within_rounding(gear.ratio, 66.0), gear.ratio  # n_g
    assert _within_rounding(gear.inertia, 7e-8, 1), gear.inertia  # I_g [kg m^2]
    # k_e from the speed constant 369 rpm/V: 1 / (369 * 2 pi / 60) = 0.02588 V s/rad (README)
    assert 1.0 / motor.speed_constant == pytest.approx(0.02588, abs=5e-6)


# --- consistency checks ---------------------------------------------------------------------------------


def test_check_finds_eci40_stall_torque(catalog: Catalog) -> None:
    findings = check_catalog(catalog)
    eci = [f for f in findings if f.key == "ECi40_48V_488607"]
    assert [(f.field, f.rule) for f in eci] == [("stall_torque", "stall_torque_vs_kt_U_over_R")], eci
    assert eci[0].expected == pytest.approx(0.091 * 48 / 0.994, rel=1e-12)
    assert eci[0].found == 2.08
    # iron-core nominal torques (+9..+17 %, maxon_catalog.md) are not findings
    assert not any(f.rule.startswith("nominal_torque") for f in findings)


def test_check_matches_golden(catalog: Catalog) -> None:
    text = GOLDEN_HEADER + format_findings(check_catalog(catalog)) + "\n"
    if os.environ.get("BIPED_OCP_UPDATE_GOLDEN"):
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(text, encoding="utf-8")
    expected = GOLDEN.read_text(encoding="utf-8")
    assert text == expected, "catalog check output differs from tests/golden/catalog_check.txt:\n" + text


def test_check_skips_rules_without_data(tmp_path: Path) -> None:
    path = tmp_path / "m.csv"
    path.write_text("key,V,k_t,R,mass,inertia,omega_nl,I_nl,I_nom\nMM_1,24,0.02,1.0,0.1,1e-6,1150,0.05,1.0\n")
    cat = load_catalog_files([path])
    assert check_catalog(cat) == []  # no stall data, no speed constant: those rules are skipped
    motor = cat.motor("MM_1")
    assert motor.provenance["stall_torque"].startswith("derived")


# --- errors ---------------------------------------------------------------------------------------------


def _mgdb_rows(name: str, n: int) -> list[str]:
    return (catalog_dir() / name).read_text().splitlines()[: n + 1]


def test_malformed_number_names_file_line_and_column(tmp_path: Path) -> None:
    lines = _mgdb_rows("mgdb_maxon_motors.csv", 5)
    cells = lines[3].split(",")
    cells[5] = "0.0x68"  # k_t
    lines[3] = ",".join(cells)
    path = tmp_path / "motors.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path])
    msg = str(exc.value)
    assert str(path) in msg and "line 4" in msg and "column 'k_t'" in msg and "'0.0x68'" in msg, msg


def test_negative_value_is_rejected(tmp_path: Path) -> None:
    lines = _mgdb_rows("mgdb_maxon_gearboxes.csv", 3)
    cells = lines[2].split(",")
    cells[5] = "-16"  # ratio
    lines[2] = ",".join(cells)
    path = tmp_path / "gears.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CatalogError, match=r"line 3, row MM_110309, column 'ratio': value '-16' cannot be used; allowed: a number > 0"):
        load_catalog_files([path])


def test_missing_column_names_it(tmp_path: Path) -> None:
    lines = _mgdb_rows("mgdb_maxon_motors.csv", 3)
    rows = [line.split(",") for line in lines]
    drop = rows[0].index("R")
    path = tmp_path / "motors.csv"
    path.write_text("\n".join(",".join(r[:drop] + r[drop + 1 :]) for r in rows) + "\n")
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path])
    msg = str(exc.value)
    assert str(path) in msg and "line 1 (header)" in msg and "column 'R' is missing" in msg, msg


def test_duplicate_key(tmp_path: Path) -> None:
    lines = _mgdb_rows("mgdb_maxon_motors.csv", 2)
    path = tmp_path / "motors.csv"
    path.write_text("\n".join([*lines, lines[1]]) + "\n")
    with pytest.raises(CatalogError, match=r"line 4.*duplicate key 'MM_597974' \(first defined on line 2\)"):
        load_catalog_files([path])


def test_missing_user_catalog_file(tmp_path: Path) -> None:
    with pytest.raises(CatalogError, match="does not exist"):
        load_catalog_files([tmp_path / "nope.yaml"])
    with pytest.raises(CatalogError, match="does not exist"):
        load_catalog_path(tmp_path / "nope.csv")


def test_catalog_directory_missing_file(tmp_path: Path) -> None:
    for name in CATALOG_FILES[:-1]:
        shutil.copy(catalog_dir() / name, tmp_path / name)
    with pytest.raises(CatalogError, match=f"{CATALOG_FILES[-1]} does not exist"):
        load_catalog(tmp_path)


USER_YAML = """\
motors:
- id: MY_MOTOR
  family: RE
  name: my motor
  order_number: '999001'
  nominal_voltage_v: 24.0
  torque_constant_nm_per_a: 0.05
  terminal_resistance_ohm: 1.0
  rotor_inertia_kg_m2: 5.0e-6
  stall_torque_nm: {stall}
  mass_kg: 0.3
compatibility:
  MY_MOTOR:
    families: [GP 32 C]
"""


def test_user_yaml_on_top_of_shipped_catalog(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(USER_YAML.format(stall=1.2))
    cat = load_catalog_files([path], include_default=True)
    mine = cat.motor("999001")
    assert mine.key == "MY_MOTOR" and mine.provenance["stall_torque"] == "user"
    assert cat.fits(mine, "166940") and len(cat.motors) == len(load_catalog().motors) + 1


def test_user_yaml_bad_value_names_line(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(USER_YAML.format(stall="lots"))
    with pytest.raises(CatalogError) as exc:
        load_catalog_files([path])
    msg = str(exc.value)
    assert "line 10" in msg and "column 'stall_torque_nm'" in msg and "'lots'" in msg, msg


def test_user_yaml_unknown_key_suggests(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(USER_YAML.format(stall=1.2).replace("mass_kg", "mas_kg"))
    with pytest.raises(CatalogError, match=r"line 11: unknown key 'mas_kg'.*Did you mean 'mass_kg'"):
        load_catalog_files([path])


def test_strict_user_catalog_rejects_inconsistent_row(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(USER_YAML.format(stall=0.3))  # k_t U / R = 1.2 N m
    with pytest.raises(CatalogError, match="stall_torque_vs_kt_U_over_R"):
        load_catalog_files([path], include_default=True, strict=True)


# --- CLI ------------------------------------------------------------------------------------------------


def test_cli_list_and_show(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run_cli(["catalog", "list", "--family", "RE", "--voltage", "24"], capsys)
    assert code == 0 and "RE30_60W_24V_310007" in out and "4 of" in out, out
    code, out, _ = _run_cli(["catalog", "show", "310007"], capsys)
    assert code == 0 and "torque_constant" in out and "source:CN268214" in out, out
    code, _, err = _run_cli(["catalog", "show", "RE30_60W_24V_31007"], capsys)
    assert code == 2 and "RE30_60W_24V_310007" in err, err


def test_cli_check_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run_cli(["catalog", "check"], capsys)
    assert code == 0 and "ECi40_48V_488607" in out, out
    code, _, err = _run_cli(["catalog", "check", "--strict"], capsys)
    assert code == 2 and "--strict" in err, err


def test_cli_bad_user_catalog_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run_cli(["catalog", "list", "--catalog", str(tmp_path / "missing.yaml")], capsys)
    assert code == 2 and "does not exist" in err and "Traceback" not in err, err


def test_cli_subprocess_check() -> None:
    proc = subprocess.run([sys.executable, "-m", "biped_ocp", "catalog", "check"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    golden = [line for line in GOLDEN.read_text().splitlines() if not line.startswith("#")]
    assert lines[:-1] == golden, proc.stdout
    assert lines[-1].startswith(f"{len(golden)} finding(s) in "), lines[-1]


def test_load_catalog_with_a_user_file_adds_to_the_shipped_one(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(USER_YAML.format(stall=1.2))
    cat = load_catalog(path)
    assert cat.motor("MY_MOTOR").order_number == "999001" and cat.motor("310007").key == "RE30_60W_24V_310007"
    assert load_catalog(path) is cat  # cached per file version
