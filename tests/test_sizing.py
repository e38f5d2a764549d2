"""Analytic sizing screen: closed forms of eqs. 1-5, peaks, thermal model, ranking, files, report.

References and tolerances:
* closed forms of the paper's eqs. (1) u = R/k_t tau_m + k_v omega and (5) tau_m = I z ddtheta + tau / z
  for a sinusoidal demand with K = inf: RMS values and cycle energies are exact quadratic forms
  (rel. 3e-9, products of two filtered factors 5e-9: the periodic Butterworth filter scales the 3.125 Hz derivatives by
  1 / (1 + (3.125/40)^8) = 1 - 1.4e-9); peaks additionally carry the single-precision peak search
  (rel. 1e-6, bound from :func:`biped_ocp.sizing.peak_abs_error_bound`);
* a static torque demand gives i = tau / (z eta k_t) exactly (rel. 1e-12);
* the spring with transmission damping: d_e dd/dt + K d = tau solved in closed form (1e-12).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from biped_ocp.catalog import Catalog, load_catalog
from biped_ocp.report.sizing_report import write_sizing_report
from biped_ocp.report.staging import MARKER
from biped_ocp.sizing import (
    CHECKS,
    COPPER_ALPHA,
    DemandError,
    JointDemand,
    SizingOptions,
    candidate_signals,
    load_sizing_result,
    peak_abs,
    peak_abs_dense,
    peak_abs_error_bound,
    prepare_demand,
    save_sizing_result,
    screen,
    summarize_units,
    unit_signals,
)
from biped_ocp.sizing.screening import _Basis

F = 3.125  # Hz, the paper's hopping frequency
T = 1.0 / F
W = 2.0 * math.pi * F
N = 1000
TIME = np.arange(N) * T / N


@pytest.fixture(scope="module")
def catalog() -> Catalog:
    return load_catalog().subset(["310007", "148877"])


@pytest.fixture(scope="module")
def drive(catalog: Catalog):
    return catalog.motor("310007"), catalog.gearhead("166940")


def sinusoid(name: str = "knee", a: float = 0.22, t0: float = 5.0, t1: float = 30.0, phase: float = 0.5,
             stiffness: float = math.inf, damping: float = 0.0) -> JointDemand:
    return JointDemand(name, TIME, -0.5 + a * np.sin(W * TIME), t0 + t1 * np.sin(W * TIME + phase), stiffness, damping,
                       period_s=T)


def hot_resistance(motor, mean_square_current: float, cycle_s: float, ambient_c: float = 25.0) -> float:
    """R at the periodic steady-state peak winding temperature (closed form of the two-node model,
    copper alpha; checked on its own in test_winding_temperature_closed_form): the screen's voltage."""
    p25 = motor.resistance * mean_square_current
    rth = motor.thermal_resistance
    rise = rth * p25 * (1 + COPPER_ALPHA * (ambient_c - 25.0)) / (1 - COPPER_ALPHA * rth * p25)
    hot = p25 * (1 + COPPER_ALPHA * (ambient_c + rise - 25.0))
    ripple = motor.thermal_resistance_winding_housing * hot * cycle_s / motor.thermal_time_constant_winding
    return motor.resistance * (1 + COPPER_ALPHA * (ambient_c + rise + ripple - 25.0))


def test_sinusoid_closed_form(catalog: Catalog, drive) -> None:
    motor, gear = drive
    options = SizingOptions(efficiency_model="none", include_no_load_current=False)
    demand = sinusoid()
    result = screen([demand], catalog, [3.0], options)
    row = result.candidate(result.find("knee", motor.key, gear.key, 3.0))
    z = gear.ratio * 3.0
    inertia = motor.rotor_inertia + gear.inertia
    dq, ddq = 0.22 * W * np.cos(W * TIME), -0.22 * W**2 * np.sin(W * TIME)
    tau = demand.tau
    tau_m = inertia * z * ddq + tau / z  # eq. (5), motor side, d_m = d_g = 0 (unknown in the catalog)
    current = tau_m / motor.torque_constant
    r_hot = hot_resistance(motor, float(np.mean(current**2)), T)
    voltage = r_hot * current + motor.back_emf_constant * z * dq  # eq. (1), winding at its temperature
    for name, value, ref, rtol in [
        ("rms_current", row["rms_current"], math.sqrt(np.mean(current**2)), 3e-9),
        ("rms_torque", row["rms_torque"], math.sqrt(np.mean(tau_m**2)), 3e-9),
        ("energy", row["energy"], np.mean(voltage * current) * T, 5e-9),  # two filtered factors: 2 x 1.4e-9
        ("joule_loss", row["joule_loss"], motor.resistance * np.mean(current**2) * T, 5e-9),
        ("peak_voltage", row["peak_voltage"], np.max(np.abs(voltage)), 1e-6),
        ("peak_current", row["peak_current"], np.max(np.abs(current)), 1e-6),
        ("peak_motor_speed", row["peak_motor_speed"], z * np.max(np.abs(dq)), 3e-9),
        ("gear_peak_torque", row["gear_peak_torque"], np.max(np.abs(tau)) / 3.0, 1e-12),
        ("gear_rms_torque", row["gear_rms_torque"], math.sqrt(np.mean(tau**2)) / 3.0, 1e-12),
    ]:
        assert value == pytest.approx(ref, rel=rtol), f"{name}: screen {value}, closed form {ref}, rel err {value / ref - 1:.2e}"
    util = row["util_supply_voltage"]
    assert util == pytest.approx(row["peak_voltage"] / 24.0, rel=1e-15)
    assert row["feasible"] == all(row[f"util_{c}"] <= 1 for c in CHECKS if row[f"util_{c}"] is not None)


def test_static_torque_gives_tau_over_z_eta_kt(catalog: Catalog, drive) -> None:
    motor, gear = drive
    tau0 = 4.0
    demand = JointDemand("hip", TIME, np.full(N, 0.2), np.full(N, tau0), 260.0, 0.05, period_s=T)
    for model, eta in (("plant", gear.efficiency), ("none", 1.0)):
        result = screen([demand], catalog, [2.0, 5.0], SizingOptions(efficiency_model=model))
        for n_p in (2.0, 5.0):
            row = result.candidate(result.find("hip", motor.key, gear.key, n_p))
            expected = tau0 / (gear.ratio * n_p * eta * motor.torque_constant)
            for name in ("peak_current", "rms_current"):
                assert row[name] == pytest.approx(expected, rel=1e-12), f"{model} n_p={n_p} {name}: {row[name]} vs {expected}"
            r_hot = hot_resistance(motor, expected**2, T)
            assert row["peak_voltage"] == pytest.approx(r_hot * expected, rel=1e-12)
            assert row["energy"] == pytest.approx(r_hot * expected**2 * T, rel=1e-12)


def test_winding_temperature_closed_form(catalog: Catalog, drive) -> None:
    motor, gear = drive
    demand = JointDemand("hip", TIME, np.zeros(N), np.full(N, 3.0), 260.0, 0.0, period_s=T)
    options = SizingOptions(ambient_temperature=40.0)
    result = screen([demand], catalog, [1.0], options)
    row = result.candidate(result.find("hip", motor.key, gear.key, 1.0))
    i = 3.0 / (gear.ratio * gear.efficiency * motor.torque_constant)
    p25 = motor.resistance * i**2
    rth = motor.thermal_resistance
    rise = rth * p25 * (1 + COPPER_ALPHA * 15.0) / (1 - COPPER_ALPHA * rth * p25)
    hot = p25 * (1 + COPPER_ALPHA * (40.0 + rise - 25.0))
    ripple = motor.thermal_resistance_winding_housing * hot * T / motor.thermal_time_constant_winding
    assert row["winding_temperature"] == pytest.approx(40.0 + rise + ripple, rel=1e-12)
    assert row["util_winding_temperature"] == pytest.approx((rise + ripple) / (125.0 - 40.0), rel=1e-12)


def test_spring_with_transmission_damping() -> None:
    k, d_e = 100.0, 0.05
    demand = sinusoid(stiffness=k, damping=d_e)
    prepared = prepare_demand(demand)
    # steady state of d_e dd/dt + K d = t0 + t1 sin(w t + phase)
    expected = 5.0 / k + np.imag(30.0 * np.exp(1j * (W * TIME + 0.5)) / (k + 1j * W * d_e))
    err = np.max(np.abs(prepared.theta_c - demand.q - expected))
    assert err < 1e-12, f"spring deflection error {err}"


def test_inductance_adds_l_di_dt(catalog: Catalog, drive) -> None:
    motor, gear = drive
    demand = sinusoid()
    base = SizingOptions(efficiency_model="none", include_no_load_current=False)
    with_l = SizingOptions(efficiency_model="none", include_no_load_current=False, include_inductance=True)
    z = gear.ratio * 2.0
    inertia = motor.rotor_inertia + gear.inertia
    q_a, tau = 0.22, demand.tau
    current = (inertia * z * -q_a * W**2 * np.sin(W * TIME) + tau / z) / motor.torque_constant
    di = (inertia * z * -q_a * W**3 * np.cos(W * TIME) + 30.0 * W * np.cos(W * TIME + 0.5) / z) / motor.torque_constant
    r_hot = hot_resistance(motor, float(np.mean(current**2)), T)
    voltage = r_hot * current + motor.back_emf_constant * z * q_a * W * np.cos(W * TIME) + motor.inductance * di
    r = screen([demand], catalog, [2.0], with_l)
    row = r.candidate(r.find("knee", motor.key, gear.key, 2.0))
    assert row["peak_voltage"] == pytest.approx(np.max(np.abs(voltage)), rel=1e-6)
    # L i di/dt integrates to zero over a period: the cycle energy is unchanged
    r0 = screen([demand], catalog, [2.0], base)
    e0 = r0.candidate(r0.find("knee", motor.key, gear.key, 2.0))["energy"]
    assert row["energy"] == pytest.approx(e0, rel=1e-9, abs=1e-12)


def test_peak_search_matches_dense_within_bound() -> None:
    rng = np.random.default_rng(20110925)
    phi = np.cumsum(rng.standard_normal((5, 700)), axis=1)
    coef = rng.standard_normal((3000, 5)) * rng.uniform(0.01, 100.0, (3000, 1))
    basis = _Basis.of(phi)
    fast, dense = peak_abs(coef, basis), peak_abs_dense(coef, phi)
    bound = peak_abs_error_bound(coef, basis)
    err = dense - fast
    assert np.all(err >= -1e-12 * dense) and np.all(err <= bound), f"max err {err.max()}, min slack {np.min(bound - err)}"
    exact = np.mean(np.abs(err) <= 1e-13 * dense)
    assert exact > 0.99, f"only {exact:.3f} of the peaks are exact in double precision"


def test_periodic_end_point_is_dropped() -> None:
    t = np.linspace(0.0, T, N + 1)
    closed = JointDemand("knee", t, np.sin(W * t), 10 * np.cos(W * t), 200.0, 0.05, period_s=T)
    open_ = JointDemand("knee", t[:-1], np.sin(W * t[:-1]), 10 * np.cos(W * t[:-1]), 200.0, 0.05, period_s=T)
    a, b = prepare_demand(closed), prepare_demand(open_)
    assert a.time.size == N and np.max(np.abs(a.dtheta_c - b.dtheta_c)) < 1e-12
    with pytest.raises(DemandError, match="period_s"):
        prepare_demand(JointDemand("knee", t, np.sin(W * t), np.cos(W * t), 200.0, 0.0, period_s=0.5 * T))


@pytest.mark.parametrize("method", ["butterworth", "savgol"])
def test_non_periodic_demand(method: str) -> None:
    from biped_ocp.sizing import DerivativeFilter

    t = np.linspace(0.0, 1.0, 2001)
    demand = JointDemand("ankle", t, 0.3 * np.sin(2 * np.pi * 2 * t), np.zeros_like(t), math.inf, 0.0)
    prepared = prepare_demand(demand, SizingOptions(derivative_filter=DerivativeFilter(method=method)))
    inner = slice(200, -200)
    ref = 0.3 * 4 * np.pi * np.cos(2 * np.pi * 2 * t)
    err = np.max(np.abs(prepared.dtheta_c[inner] - ref[inner])) / np.max(np.abs(ref))
    assert err < 1e-3, f"{method}: derivative error {err:.2e} (2 Hz signal, 40 Hz filter / 15 ms window)"


def test_resampling_of_non_uniform_time() -> None:
    rng = np.random.default_rng(7)
    t = np.sort(np.r_[0.0, rng.uniform(0.0, 1.0, 1500), 1.0])
    demand = JointDemand("hip", t, np.sin(3 * t), np.cos(3 * t), 300.0, 0.0)
    prepared = prepare_demand(demand)
    assert np.allclose(np.diff(prepared.time), prepared.dt) and prepared.time[-1] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"q": np.zeros(5)}, "same length"),
        ({"tau": np.full(N, np.nan)}, "not finite"),
        ({"stiffness": 0.0}, "stiffness"),
        ({"damping": -1.0}, "damping"),
        ({"time_s": TIME[::-1]}, "increasing"),
    ],
)
def test_bad_demands(kwargs: dict, message: str) -> None:
    base = dict(name="knee", time_s=TIME, q=np.zeros(N), tau=np.zeros(N), stiffness=100.0, damping=0.05)
    base.update(kwargs)
    with pytest.raises(DemandError, match=message):
        JointDemand(**base)


def _hopping_like() -> list[JointDemand]:
    # peak joint speeds 21 / 42 / 37 rpm (paper, Sec. V-A), torques of BioBiped1 magnitude
    out = []
    for name, speed_rpm, t1, k in (("hip", 21, 20.0, 260.0), ("knee", 42, 30.0, 100.0), ("ankle", 37, 25.0, 290.0)):
        a = speed_rpm * 2 * math.pi / 60 / W
        q = a * np.sin(W * TIME)
        tau = t1 * np.sin(W * TIME + 0.4) + 0.25 * t1 * np.sin(2 * W * TIME)
        out.append(JointDemand(name, TIME, q, tau, k, 0.05, period_s=T))
    return out


@pytest.fixture(scope="module")
def hopping_result(catalog: Catalog):
    demands = _hopping_like()
    return demands, screen(demands, catalog, np.arange(1, 8, dtype=float))


def test_signals_agree_with_table(catalog: Catalog, drive, hopping_result) -> None:
    demands, result = hopping_result
    motor, gear = drive
    row = result.candidate(result.find("knee", motor.key, gear.key, 3.0))
    sig = candidate_signals(demands[1], motor, gear, 3.0)
    assert np.max(np.abs(sig.voltage)) == pytest.approx(row["peak_voltage"], rel=1e-6)
    rms = math.sqrt(np.mean(sig.current**2))
    assert rms == pytest.approx(row["rms_current"], rel=1e-9)
    assert np.max(np.abs(sig.motor_speed)) == pytest.approx(row["peak_motor_speed"], rel=1e-12)


def test_paper_drive_verdict(drive, hopping_result) -> None:
    # the paper's unit with n_p = 3 saturates the knee voltage (Sec. V-A: knee voltage saturates)
    demands, result = hopping_result
    motor, gear = drive
    knee = result.candidate(result.find("knee", motor.key, gear.key, 3.0))
    assert not knee["feasible"] and knee["binding"] == "supply_voltage", knee


def test_ranking_and_units(hopping_result) -> None:
    _, result = hopping_result
    for objective in ("mass", "energy", "margin"):
        order = result.ranked(objective, "knee")
        feasible = result.table["feasible"][order]
        assert not np.any(np.diff(feasible.astype(int)) > 0), f"{objective}: an infeasible row ranks above a feasible one"
        first = result.table[order[: int(feasible.sum())]]
        key = {"mass": first["mass"], "energy": first["energy"], "margin": -first["margin"]}[objective]
        assert np.all(np.diff(key) >= 0), objective
    units = summarize_units(result, "mass")
    assert units, "no unit"
    for u in units:
        rows = result.table[list(u.rows.values())]
        assert u.feasible == bool(rows["feasible"].all())
        assert u.margin == pytest.approx(rows["margin"].min(), rel=0, abs=0)
    flags = [u.feasible for u in units]
    assert flags == sorted(flags, reverse=True)


def test_save_and_load_round_trip(tmp_path: Path, hopping_result) -> None:
    _, result = hopping_result
    save_sizing_result(result, tmp_path)
    loaded = load_sizing_result(tmp_path)
    assert loaded.joints == result.joints and loaded.motors == result.motors and loaded.options == result.options
    for name in result.table.names:
        a, b = result.table[name], loaded.table[name]
        same = (a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == "f" else a == b
        assert np.all(same), f"column {name} differs after CSV round trip"


def test_paper_options() -> None:
    paper = SizingOptions.paper()
    assert (paper.efficiency_model, paper.include_no_load_current, paper.include_inductance, paper.added_damping) == (
        "none", False, False, 1e-5)


def test_report_is_written_completely(tmp_path: Path, catalog: Catalog, hopping_result) -> None:
    demands, result = hopping_result
    units = summarize_units(result)
    shortlist = [unit_signals(u, demands, catalog) for u in units[:2]]
    report = write_sizing_report(result, tmp_path / "sizing", units, shortlist, title="test")
    names = sorted(p.name for p in report.out_dir.iterdir())
    assert names == [MARKER, "candidates.csv", "index.html", "margins.png", "summary.json", "torque_speed_1.png",
                     "torque_speed_2.png", "units.csv", "voltage_current_1.png", "voltage_current_2.png"], names
    page = report.html.read_text()
    assert "href='candidates.csv'" in page and "data:image/png;base64," in page and units[0].motor in page
    header = report.candidates_csv.read_text().splitlines()[0]
    assert header.startswith("joint,motor,gearhead,binding,n_p [1]"), header
    # a failing report leaves nothing behind
    with pytest.raises(IndexError):
        write_sizing_report(result, tmp_path / "broken", [], shortlist)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sizing"], "a staging folder was left"


def test_a_report_begun_and_abandoned_leaves_the_earlier_one(tmp_path: Path, catalog: Catalog, hopping_result) -> None:
    """size begins its report while the confirmations run (SizingReportWriter); an error or Ctrl-C
    before finish() stops the figure workers, removes the partial folder and keeps the earlier report."""
    from biped_ocp.report.sizing_report import SizingReportWriter

    demands, result = hopping_result
    units = summarize_units(result)
    shortlist = [unit_signals(u, demands, catalog) for u in units[:2]]
    earlier = write_sizing_report(result, tmp_path / "sizing", units, shortlist[:1], title="earlier")
    before = {p.name: p.read_bytes() for p in earlier.out_dir.iterdir()}
    with pytest.raises(KeyboardInterrupt):
        with SizingReportWriter(result, tmp_path / "sizing", units, shortlist) as writer:
            assert (writer._partial / "units.csv").exists()  # the tables are written at once
            assert writer._partial.parent == tmp_path  # the staging folder is next to the report
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sizing"], "a staging folder was left"
    assert {p.name: p.read_bytes() for p in earlier.out_dir.iterdir()} == before
    # finished, it is the same report as in one go
    with SizingReportWriter(result, tmp_path / "again", units, shortlist) as writer:
        again = writer.finish("test")
    once = write_sizing_report(result, tmp_path / "once", units, shortlist, title="test")
    for name in ("candidates.csv", "units.csv", "summary.json"):
        assert (again.out_dir / name).read_bytes() == (once.out_dir / name).read_bytes(), name
    assert sorted(p.name for p in again.out_dir.iterdir()) == sorted(p.name for p in once.out_dir.iterdir())


def test_missing_thermal_data_is_not_feasible(tmp_path: Path) -> None:
    from biped_ocp.catalog import load_catalog_files

    path = tmp_path / "mine.yaml"
    path.write_text(
        "motors:\n- id: NO_THERMAL\n  family: RE\n  nominal_voltage_v: 24.0\n  torque_constant_nm_per_a: 0.05\n"
        "  terminal_resistance_ohm: 0.5\n  rotor_inertia_kg_m2: 5.0e-6\n"
        "compatibility:\n  NO_THERMAL:\n    gearheads: ['166940']\n"
    )
    cat = load_catalog_files([path], include_default=True).subset(["NO_THERMAL"])
    demand = JointDemand("hip", TIME, np.zeros(N), np.full(N, 0.5), 260.0, 0.0, period_s=T)
    result = screen([demand], cat, [3.0])
    row = result.candidate(0)
    assert row["util_supply_voltage"] < 1 and row["util_peak_current"] < 1, row
    assert not row["feasible"] and row["binding"] == "missing data: rms_torque+winding_temperature", row


def test_motor_without_gearheads_gives_empty_result() -> None:
    cat = load_catalog().subset(["RE35_90W_30V"])  # curated, no order number, no known gearhead
    result = screen(_hopping_like(), cat)
    assert len(result) == 0 and summarize_units(result) == [] and result.ranked("mass").size == 0


def test_bad_grid_and_options_are_user_errors(catalog: Catalog) -> None:
    from biped_ocp.errors import UserError

    with pytest.raises(UserError, match="no entry for joint 'knee'"):
        screen([sinusoid()], catalog, {"hip": [1.0]})
    with pytest.raises(UserError, match="must be non-empty, finite and > 0"):
        screen([sinusoid()], catalog, [0.0, 2.0])
    with pytest.raises(UserError, match="supply_voltage"):
        SizingOptions(supply_voltage=0.0)


def test_voltage_reserve_growth_changes_only_utilizations_beyond_the_supply(catalog: Catalog, hopping_result) -> None:
    """u (1 + g max(0, u - 1)) with u = (1 + reserve) peak |U| / U_supply: the same u up to the supply,
    so the same feasible candidates, and exactly that factor beyond it."""
    from biped_ocp.errors import UserError

    demands, bare = hopping_result
    grid = np.arange(1, 8, dtype=float)
    reserve = screen(demands, catalog, grid, SizingOptions(voltage_reserve=0.01))
    grown = screen(demands, catalog, grid, SizingOptions(voltage_reserve=0.01, voltage_reserve_growth=0.04))
    u = reserve.table["util_supply_voltage"]
    np.testing.assert_allclose(u, 1.01 * bare.table["util_supply_voltage"], rtol=1e-12)
    beyond = u > 1.0
    assert 0 < beyond.sum() < len(u), "the demand must put some candidates beyond the supply and some within"
    np.testing.assert_array_equal(grown.table["util_supply_voltage"][~beyond], u[~beyond])
    np.testing.assert_allclose(grown.table["util_supply_voltage"][beyond], u[beyond] * (1.0 + 0.04 * (u[beyond] - 1.0)),
                               rtol=1e-12)
    np.testing.assert_array_equal(grown.table["feasible"], reserve.table["feasible"])
    with pytest.raises(UserError, match="voltage_reserve_growth"):
        SizingOptions(voltage_reserve_growth=-0.1)


def test_report_figures_while_another_thread_runs(tmp_path: Path, catalog: Catalog, hopping_result, monkeypatch) -> None:
    """size begins its report while the confirmation pool's handler threads run: the figures are then
    drawn in this process (a fork of a multi-threaded process can deadlock the child) and the report
    is complete all the same."""
    import threading

    from biped_ocp.report.sizing_report import SizingReportWriter

    monkeypatch.setenv("BIPED_OCP_REPORT_WORKERS", "2")
    demands, result = hopping_result
    units = summarize_units(result)
    shortlist = [unit_signals(u, demands, catalog) for u in units[:1]]
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        with SizingReportWriter(result, tmp_path / "sizing", units, shortlist) as writer:
            assert writer._pool is None, "figure workers forked from a multi-threaded process"
            report = writer.finish("test")
    finally:
        stop.set()
        other.join()
    assert sorted(p.name for p in report.figures) == ["margins.png", "torque_speed_1.png", "voltage_current_1.png"]
    assert all(p.stat().st_size > 0 for p in report.figures)
