"""Motor-driver table (catalogs/maxon_drivers.yaml), a problem's actuators.driver, and the screen's
use of the driver's limits.

Reference figures: maxon ESCON 50/5 (409510) hardware reference rel5536: 10-50 VDC, 5 A continuous,
15 A for < 20 s, 98 % max. PWM duty cycle; EPOS4 50/5 (546047) rel11726: output voltage max.
0.9 x V_CC. Closed forms of the screen: a static joint torque tau0 gives i = tau0 / (z eta k_t)
exactly (rel. 1e-12, as in tests/test_sizing.py), so the utilizations i / I_limit are exact too.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from biped_ocp.catalog import load_catalog
from biped_ocp.catalog.drivers import find_driver, load_drivers, resolve_driver
from biped_ocp.errors import CatalogError
from biped_ocp.sizing import JointDemand, SizingOptions, screen
from biped_ocp.spec.driver import Driver

ROOT = Path(__file__).resolve().parents[1]


def test_table_has_escon_and_epos4_with_datasheet_figures() -> None:
    drivers = load_drivers()
    keys = {d.key for d in drivers}
    assert {"ESCON 50/5", "EPOS4 50/5"} <= keys, keys
    escon = find_driver("ESCON 50/5", drivers)
    assert (escon.order_number, escon.supply_voltage_range, escon.continuous_current, escon.peak_current,
            escon.peak_current_duration, escon.max_output_voltage_fraction) == ("409510", (10.0, 50.0), 5.0, 15.0,
                                                                               20.0, 0.98)
    assert find_driver("409510", drivers) is escon and find_driver("escon50/5", drivers) is escon
    assert find_driver("EPOS4 50/5", drivers).max_output_voltage_fraction == 0.9
    for d in drivers:  # every figure names where it came from
        assert set(d.provenance) >= {"supply_voltage_v", "continuous_current_a", "peak_current_a"}, d.key
        assert all(v == "recalled" or v.startswith("source:") for v in d.provenance.values()), d.provenance


def test_resolve_precedence_and_headroom() -> None:
    none = resolve_driver(None, 24.0)
    assert (none.max_output_voltage, none.peak_current, none.continuous_current) == (24.0, math.inf, math.inf)
    table = resolve_driver(Driver(model="ESCON 50/5"), 24.0)
    assert (table.max_output_voltage, table.peak_current, table.continuous_current) == (24.0, 15.0, 5.0)
    sheet = resolve_driver(Driver(model="EPOS4 50/5", pwm_headroom="datasheet", peak_current_a=10.0), 24.0)
    assert sheet.max_output_voltage == pytest.approx(0.9 * 24.0, rel=1e-15)
    assert (sheet.peak_current, sheet.continuous_current) == (10.0, 5.0)  # explicit figure wins
    explicit = resolve_driver(Driver(supply_voltage_v=36.0, pwm_headroom=0.05, continuous_current_a=3.0), 24.0)
    assert explicit.max_output_voltage == pytest.approx(0.95 * 36.0, rel=1e-15)
    assert (explicit.peak_current, explicit.continuous_current, explicit.model) == (math.inf, 3.0, "")


@pytest.mark.parametrize("driver, message", [
    (Driver(model="ESCON 50/8"), "unknown driver 'ESCON 50/8'"),
    (Driver(model="ESCON 36/2 DC", supply_voltage_v=48.0), "outside the rated range"),
    (Driver(pwm_headroom="datasheet"), "'datasheet' needs a driver model"),
])
def test_resolve_errors(driver: Driver, message: str) -> None:
    with pytest.raises(CatalogError, match=message):
        resolve_driver(driver, 24.0)


def test_duplicate_driver_names_both_lines(tmp_path: Path) -> None:
    text = (ROOT / "catalogs" / "maxon_drivers.yaml").read_text(encoding="utf-8")
    entries = text[text.index("  - key: \"ESCON 50/5\""):]
    first = entries[: entries.index("  - key:", 5)]
    bad = tmp_path / "drivers.yaml"
    bad.write_text("drivers:\n" + first + first.replace('key: "ESCON 50/5"', 'key: "Other"'), encoding="utf-8")
    second = 2 + first.count("\n")  # line of the second entry (the first starts on line 2)
    with pytest.raises(CatalogError, match=rf"line {second}: '409510' duplicates the entry at drivers.yaml:2;"):
        load_drivers(bad)


def test_screen_uses_driver_current_limits() -> None:
    catalog = load_catalog().subset(["310007"])
    motor, gear = catalog.motor("310007"), catalog.gearhead("166940")
    n = 1000
    t = np.arange(n) * 0.32 / n
    tau0 = 4.0
    demand = JointDemand("hip", t, np.full(n, 0.2), np.full(n, tau0), 260.0, 0.05, period_s=0.32)
    limits = resolve_driver(Driver(model="ESCON 50/5", peak_current_a=1.5, continuous_current_a=1.0), 24.0)
    options = SizingOptions(current_limit=limits.peak_current, continuous_current_limit=limits.continuous_current,
                            supply_voltage=limits.max_output_voltage)
    result = screen([demand], catalog, [2.0], options)
    row = result.candidate(result.find("hip", motor.key, gear.key, 2.0))
    i = tau0 / (gear.ratio * 2.0 * gear.efficiency * motor.torque_constant)  # static: exact closed form
    assert row["util_peak_current"] == pytest.approx(i / motor.stall_current, rel=1e-12), row  # the motor's own
    assert row["util_driver_peak_current"] == pytest.approx(i / 1.5, rel=1e-12), row  # the driver's
    assert row["util_driver_continuous_current"] == pytest.approx(i / 1.0, rel=1e-12), row
    no_driver = screen([demand], catalog, [2.0], SizingOptions())
    plain = no_driver.candidate(no_driver.find("hip", motor.key, gear.key, 2.0))
    assert plain["util_driver_continuous_current"] is None  # no driver rating: the check is skipped (NaN)
    assert plain["util_driver_peak_current"] is None
    assert plain["util_peak_current"] == pytest.approx(i / motor.stall_current, rel=1e-12)


def test_cli_lists_drivers(capsys: pytest.CaptureFixture[str]) -> None:
    from biped_ocp import progress
    from biped_ocp.cli.main import main

    try:
        main(["catalog", "drivers"])
    except SystemExit as exc:
        assert exc.code in (None, 0)
    finally:
        progress.disable()  # main() bound progress output to this test's captured stderr
    out = capsys.readouterr().out
    line = next(row for row in out.splitlines() if row.startswith("ESCON 50/5 "))
    assert "409510" in line and "10-50" in line and " 15 " in line, line
