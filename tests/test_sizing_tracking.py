"""The screen's controller-aware rows (biped_ocp.sizing.tracking), the plant's efficiency law in the
screen, the worst of several legs, and the removed ``sizing.efficiency_model`` option.

References and tolerances:
- the closed-form zero-order-hold discretization against ``scipy.signal.cont2discrete`` (a matrix
  exponential by Pade approximation): 1e-9 relative to the largest coefficient (both are exact;
  round-off of the stiff loops, poles near -5e6 1/s, is ~1e-11);
- the periodic loop response against the transfer function at the excitation frequency (exact up
  to FFT round-off, 1e-12);
- a sampled response against ``scipy.signal.dlsim`` of the same discrete system: 1e-12;
- static and constant-speed demands against closed forms (eq. 1, the efficiency law): 1e-12;
- the screen against step 3 of the paper's unit with the limits lifted: the issue's bound, the
  screen's voltage never optimistic by more than 5 % of the supply.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from biped_ocp.catalog import load_catalog
from biped_ocp.sizing import JointDemand, SizingOptions, candidate_signals, screen
from biped_ocp.sizing.demand import MotorTracking, prepare_demand
from biped_ocp.sizing.options import SPEED_FLOOR, DemandError
from biped_ocp.sizing.tracking import _zoh_filters, loop_response, loop_rows

ROOT = Path(__file__).resolve().parents[1]
T, N = 0.32, 320
TIME = np.arange(N) * (T / N)


@pytest.fixture(scope="module")
def catalog():
    return load_catalog()


@pytest.fixture(scope="module")
def drive(catalog):
    return catalog.reference_drive


@pytest.mark.parametrize("inertia,damping,k", [(0.135, 5.05, 292.0), (1e-6, 5.05, 292.0), (0.69, 2.05, 296.0),
                                               (1.0, 20.0, 100.0), (2e-4, 0.05, 300.0)])
def test_zoh_closed_form_equals_cont2discrete(inertia: float, damping: float, k: float) -> None:
    dt = 1e-3
    a = np.array([[0.0, 1.0], [-k / inertia, -damping / inertia]])
    b = np.array([[0.0], [k / inertia]])
    ad, bd, *_ = signal.cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    ref_e, ref_den = signal.ss2tf(ad, bd, np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    ref_de, _ = signal.ss2tf(ad, bd, np.array([[0.0, 1.0]]), np.zeros((1, 1)))
    num_e, num_de, den = _zoh_filters(dt, inertia, damping, k)
    for name, got, ref in (("num_e", num_e, ref_e[0]), ("num_de", num_de, ref_de[0]), ("den", den, ref_den)):
        err = np.max(np.abs(got - ref)) / np.max(np.abs(ref))
        assert err < 1e-9, f"{name}: closed form {got} vs cont2discrete {ref} (rel. err {err:.1e})"


def test_sampled_response_equals_dlsim() -> None:
    dt, inertia, damping, k = 1e-3, 0.135, 5.05, 292.0
    rng = np.random.default_rng(11)
    r = np.cumsum(rng.normal(size=400)) * 1e-3
    e, de = loop_response(r, dt, False, inertia, damping, k)
    a = np.array([[0.0, 1.0], [-k / inertia, -damping / inertia]])
    b = np.array([[0.0], [k / inertia]])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    u = r - r[0]
    u = np.append(0.5 * (u[:-1] + u[1:]), u[-1])
    _, y, _ = signal.dlsim((ad, bd, cd, dd, dt), u)
    assert np.max(np.abs(e - r[0] - y[:, 0])) < 1e-12 * max(1.0, np.max(np.abs(y)))
    assert np.max(np.abs(de - y[:, 1])) < 1e-12 * max(1.0, np.max(np.abs(y[:, 1])))


def test_periodic_response_is_the_transfer_function() -> None:
    n, period, inertia, damping, k = 512, 0.32, 0.135, 5.05, 292.0
    t = np.arange(n) * period / n
    w = 2 * np.pi * 3 / period
    e, de = loop_response(np.sin(w * t), period / n, True, inertia, damping, k)
    g = k / (k - inertia * w * w + 1j * w * damping)
    assert np.max(np.abs(e - np.abs(g) * np.sin(w * t + np.angle(g)))) < 1e-12
    assert np.max(np.abs(de - w * np.abs(g) * np.cos(w * t + np.angle(g)))) < 1e-10


def test_constant_residual_keeps_the_motor_on_it() -> None:
    e, de = loop_response(np.full(50, 0.3), 1e-3, False, 0.1, 5.0, 300.0)
    assert np.max(np.abs(e - 0.3)) < 1e-15 and np.max(np.abs(de)) < 1e-15


def test_a_constant_joint_deviation_loads_the_spring() -> None:
    """A joint held dq away from its path (no residual): the spring torque K dq pulls the motor to
    e = K dq / (kp + K), the PD then commands tau_pd = -kp e (closed forms, 1e-12)."""
    kp, kd, k, dq = 32.0, 5.0, 260.0, 0.05
    n = 400
    zero = np.zeros(n)
    rows = loop_rows(zero, zero, zero, zero, 1, 1e-3, False, 0.1, 5.0 + kd, kp, kd, k, deviation_all=np.full(n, dq))
    e = k * dq / (kp + k)
    assert np.max(np.abs(rows[0, -50:] + kp * e)) < 1e-12 * kp * e  # settled: tau_pd = -kp e (a still motor drives)
    assert np.max(np.abs(rows[1])) == 0.0 and np.max(np.abs(rows[2, -50:])) < 1e-12


def test_load_rows_switch_on_the_motors_power() -> None:
    """The load tau + tau_pd is "driving" where the motor's predicted torque command times its
    predicted speed (dtheta_c + e') is >= 0, as step 3 switches its efficiency law; a smooth demand
    (no residual) switches exactly where tau dtheta_c changes sign."""
    n = 400
    t = np.arange(n) * 1e-3
    tau, dth = 10.0 * np.sin(2 * np.pi * 5 * t), 3.0 * np.cos(2 * np.pi * 5 * t)
    zero = np.zeros(n)
    rows = loop_rows(zero, tau, dth, zero, 1, 1e-3, False, 0.1, 5.0, 32.0, 5.0, 260.0)  # d* = 5 - kd = 0
    driving = (tau * dth >= 0) | (np.abs(dth) < SPEED_FLOOR)
    assert np.array_equal(rows[0], np.where(driving, tau, 0.0)) and np.array_equal(rows[1], np.where(driving, 0, tau))


def test_deviations_one_per_leg() -> None:
    q = 0.3 * np.sin(2 * np.pi * TIME / T)
    with pytest.raises(DemandError, match="2 deviations for 1 legs"):
        JointDemand("hip", TIME, q, q, 260.0, 0.05, deviations=(q, q))
    with pytest.raises(DemandError, match="every deviation needs 320 samples"):
        JointDemand("hip", TIME, q, q, 260.0, 0.05, deviations=(q[:-1],))
    two = JointDemand("hip", TIME, q, q, 260.0, 0.05, deviations=(0.5 * q, -0.5 * q), more_legs=((q, -q),))
    assert np.array_equal(prepare_demand(two.leg(1)).deviation_all, -0.5 * q)
    assert np.array_equal(prepare_demand(two).deviation_all, np.concatenate([0.5 * q, -0.5 * q]))


def _smooth_demand(controller: MotorTracking | None) -> JointDemand:
    q = 0.3 * np.sin(2 * np.pi * TIME / T)
    tau = 10.0 * np.sin(2 * np.pi * TIME / T + 0.4)
    return JointDemand("hip", TIME, q, tau, 260.0, 0.05, period_s=T, controller=controller)


def test_controller_rows_vanish_on_a_smooth_demand(catalog, drive) -> None:
    """A demand the derivative filter leaves untouched (3.125 Hz against the 40 Hz default): the
    motor tracks it, the PD adds almost nothing: the residual r is what the filter's gain
    1 / (1 + (f / f_c)^8) removes, 0.34 rad x (3.125 / 40)^8 = 4.8e-10 rad."""
    motor, gear = drive
    # one gearhead efficiency both ways: the load rows' switch (on the motor's predicted power with
    # the controller, on the demand's power without) does not matter
    rigid = SizingOptions(efficiency_model="none")
    plain = candidate_signals(_smooth_demand(None), motor, gear, 3.0, rigid)
    aware = candidate_signals(_smooth_demand(MotorTracking(32.0, 5.0)), motor, gear, 3.0, rigid)
    assert np.max(np.abs(prepare_demand(_smooth_demand(None)).residual_all)) < 5e-10
    assert np.max(np.abs(aware.voltage - plain.voltage)) < 1e-7  # V: kp r R / (k_t z) + k_v z r' ~ 1e-8
    assert np.max(np.abs(aware.current - plain.current)) < 1e-7


def test_screen_and_candidate_signals_agree_with_the_controller(catalog, drive) -> None:
    """The screen's peak voltage and current of a unit are the peaks of its time series (same bin)."""
    motor, gear = drive
    rng = np.random.default_rng(5)
    tau = 10.0 * np.sin(2 * np.pi * TIME / T) + np.where(rng.random(N) < 0.02, 40.0, 0.0)  # impact-like spikes
    demand = JointDemand("hip", TIME, 0.3 * np.sin(2 * np.pi * TIME / T), tau, 260.0, 0.05,
                         controller=MotorTracking(32.0, 5.0))
    options = SizingOptions(derivative_filter=dataclasses.replace(SizingOptions().derivative_filter, cutoff_hz=10.0))
    result = screen([demand], catalog.subset([motor]), [3.0], options)
    row = result.candidate(result.find("hip", motor.key, gear.key, 3.0))
    sig = candidate_signals(demand, motor, gear, 3.0, options)
    plain = candidate_signals(dataclasses.replace(demand, controller=None), motor, gear, 3.0, options)
    assert row["peak_voltage"] == pytest.approx(np.max(np.abs(sig.voltage)), rel=1e-6)
    assert row["peak_current"] == pytest.approx(np.max(np.abs(sig.current)), rel=1e-6)
    assert np.max(np.abs(sig.voltage)) > np.max(np.abs(plain.voltage))  # the spikes kick the motor


def test_plant_efficiency_law_while_driven_back(drive) -> None:
    """Constant torque against a constant motor-side speed (the load drives the motor): the motor
    needs eta_back tau / z; with the catalog's single figure eta_back = eta."""
    motor, gear = drive
    tau0, speed = 4.0, -0.5
    demand = JointDemand("hip", TIME, speed * TIME, np.full(N, tau0), math.inf, 0.0, period_s=None)
    options = SizingOptions(include_no_load_current=False, added_damping=0.0)
    mid = slice(N // 4, 3 * N // 4)  # away from the filter's end effects
    for eta_back in (None, 0.5):
        g = gear if eta_back is None else dataclasses.replace(gear, backdrive_efficiency=eta_back)
        sig = candidate_signals(demand, motor, g, 2.0, options)
        z = gear.ratio * 2.0
        expected = tau0 * (gear.efficiency if eta_back is None else eta_back) / (z * motor.torque_constant)
        damping = np.nan_to_num(motor.viscous_damping) + np.nan_to_num(gear.viscous_damping)
        expected += damping * z * speed / motor.torque_constant
        # the low-pass's ripple on the ramp's speed (odd padding, 10 Hz... 40 Hz) is 3e-4 of it here; the
        # law's factors differ by 30 % (eta 0.7 vs 0.5)
        assert np.max(np.abs(sig.current[mid] - expected)) < 1e-3 * abs(expected), (eta_back, sig.current[mid][:3])


def test_worst_leg_counts(catalog, drive) -> None:
    """Two legs: every peak and RMS value is the larger of the two legs screened alone."""
    motor, gear = drive
    q = 0.3 * np.sin(2 * np.pi * TIME / T)
    tau = 10.0 * np.sin(2 * np.pi * TIME / T)
    one = JointDemand("hip", TIME, q, tau, 260.0, 0.05, period_s=T)
    both = screen([dataclasses.replace(one, more_legs=((q, 1.5 * tau),))], catalog.subset([motor]), [3.0])
    rows = [both.candidate(both.find("hip", motor.key, gear.key, 3.0))]
    for leg in (one, dataclasses.replace(one, tau=1.5 * tau)):
        alone = screen([leg], catalog.subset([motor]), [3.0])
        rows.append(alone.candidate(alone.find("hip", motor.key, gear.key, 3.0)))
    for name in ("peak_current", "rms_current", "rms_torque", "gear_peak_torque", "gear_rms_torque",
                 "winding_temperature"):
        assert rows[0][name] == pytest.approx(max(rows[1][name], rows[2][name]), rel=1e-9), (name, rows[1][name],
                                                                                           rows[2][name])
    # the voltage takes the hotter leg's winding resistance on every leg: an upper estimate of the legs alone,
    # above them by at most the resistance difference times the peak current (R 0.611 ohm, alpha 0.00393 / K)
    alone = max(rows[1]["peak_voltage"], rows[2]["peak_voltage"])
    bound = 0.611 * 0.00393 * abs(rows[1]["winding_temperature"] - rows[2]["winding_temperature"]) * rows[0]["peak_current"]
    assert alone - 1e-9 <= rows[0]["peak_voltage"] <= alone + bound + 1e-9, (rows[0]["peak_voltage"], alone, bound)


def test_removed_efficiency_model_is_a_located_error(tmp_path: Path) -> None:
    from biped_ocp.errors import SpecError
    from biped_ocp.spec.loader import load_problem

    text = (ROOT / "problems" / "biobiped1_hopping.yaml").read_text()
    robot = (ROOT / "problems" / "robots").resolve()
    text = text.replace("robots/", f"{robot}/")
    path = tmp_path / "old.yaml"
    path.write_text(text + "\nsizing:\n  efficiency_model: driving\n")
    with pytest.raises(SpecError) as exc:
        load_problem(path)
    message = str(exc.value)
    assert f"{path}:" in message and "efficiency_model" in message and "was removed" in message, message
    assert load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", ["sizing.efficiency_model=plant"])


def test_paper_unit_voltage_never_optimistic_beyond_bound() -> None:
    """Issue 11: on the shipped hopping problem the screen's voltage (controller-aware with the
    joints' step-3 deviation, default reserve) of the paper's unit is at most 5 % of the supply below step 3 with the limits
    lifted, on every joint (it was 0.24 below at the hip with perfect tracking)."""
    from biped_ocp.model.biped import build_biped
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.pipeline.steps import ControllerLimits
    from biped_ocp.sizing.confirm import step3_verdict
    from biped_ocp.sizing.job import sizing_options, with_unit
    from biped_ocp.sizing.sources import problem_demands
    from biped_ocp.spec.loader import load_problem

    loaded = load_problem(ROOT / "problems" / "biobiped1_hopping.yaml")
    biped = build_biped(loaded.problem, loaded.base_dir)
    result = run_pipeline(loaded, biped)
    catalog = load_catalog()
    motor, gear = catalog.reference_drive
    n_p = {g: a.lever_ratio for g, a in loaded.problem.actuators.joints.items()}
    options = sizing_options(loaded)
    unit = with_unit(biped, catalog, motor.key, gear.key, n_p)
    lifted = run_pipeline(loaded, unit, limits=ControllerLimits(supply_voltage=math.inf))
    truth = step3_verdict(loaded, lifted, unit, catalog, (motor, gear), n_p).utilization()
    assert loaded.problem.sizing.joint_deviation  # the default: the joints' deviation in step 3
    res = screen(problem_demands(result, biped, loaded.problem), catalog.subset([motor]),
                 {g: [v] for g, v in n_p.items()}, options)
    for group, value in n_p.items():
        pred = res.candidate(res.find(group, motor.key, gear.key, value))["util_supply_voltage"]
        assert pred - truth[group]["supply_voltage"] >= -0.05, (group, pred, truth[group]["supply_voltage"])


def test_size_writes_the_full_table_only_when_asked(tmp_path: Path) -> None:
    """``biped-ocp size --all-candidates`` adds every screened candidate (Parquet with pyarrow, else
    csv.gz); without the flag only the feasible candidates are written."""
    from biped_ocp import progress
    from biped_ocp.cli.main import main

    narrow = ["sizing.motor_families=[RE]", "sizing.confirm=0", "sizing.shortlist=1", "sizing.lever_ratios=[3.0]",
              "pipeline.duration_s=0.32"]
    problem = str(ROOT / "problems" / "biobiped1_hopping.yaml")
    try:
        for flag, out in (([], tmp_path / "default"), (["--all-candidates"], tmp_path / "all")):
            with pytest.raises(SystemExit) as exc:
                main(["size", problem, *narrow, "--out", str(out), *flag])
            assert exc.value.code == 0
            full = sorted(p.name for p in out.glob("candidates_all.*"))
            if flag:
                assert full and full[0] in ("candidates_all.parquet", "candidates_all.csv.gz"), full
            else:
                assert not full, full
    finally:
        progress.disable()
    table = next((tmp_path / "all").glob("candidates_all.*"))
    if table.suffix == ".parquet":
        import pyarrow.parquet as pq

        rows = pq.read_table(table).num_rows
    else:
        import gzip

        with gzip.open(table, "rt") as fh:
            rows = sum(1 for _ in fh) - 1
    catalog = load_catalog()
    re_pairs = len(catalog.subset(catalog.filter_motors(family="RE")).pairs())  # as run_sizing selects them
    assert rows == 3 * re_pairs, (rows, re_pairs)  # 3 joints x 1 n_p x every RE motor-gearhead pair


def test_voltage_reserve_from_the_problem() -> None:
    from biped_ocp.sizing.job import sizing_options
    from biped_ocp.sizing.options import VOLTAGE_RESERVE, VOLTAGE_RESERVE_GROWTH
    from biped_ocp.spec.loader import load_problem

    problem = ROOT / "problems" / "biobiped1_hopping.yaml"
    assert sizing_options(load_problem(problem)).voltage_reserve == VOLTAGE_RESERVE
    assert sizing_options(load_problem(problem)).voltage_reserve_growth == VOLTAGE_RESERVE_GROWTH
    assert sizing_options(load_problem(problem, ["sizing.voltage_reserve_growth=0"])).voltage_reserve_growth == 0.0
    assert sizing_options(load_problem(problem, ["sizing.voltage_reserve=0.1"])).voltage_reserve == 0.1
    assert sizing_options(load_problem(problem)).efficiency_model == "plant"


def test_user_catalog_backdrive_efficiency_reaches_screen_and_plant(tmp_path: Path) -> None:
    """A user gearhead row may give ``backdrive_efficiency``; without it eta_back = eta (maxon gives one figure)."""
    from biped_ocp.model.units import gearhead_from_catalog

    path = tmp_path / "mine.yaml"
    path.write_text(
        "gearheads:\n- id: MY_GP32\n  family: GP 32 C\n  order_number: '999777'\n  reduction_absolute: 66.0\n"
        "  max_continuous_torque_nm: 4.5\n  max_intermittent_torque_nm: 6.0\n  max_efficiency: 0.7\n"
        "  backdrive_efficiency: 0.5\n  mass_inertia_kg_m2: 7.0e-08\n  mass_kg: 0.2\n", encoding="utf-8")
    mine = load_catalog(path).gearhead("MY_GP32")
    assert (mine.efficiency, mine.back_efficiency) == (0.7, 0.5)
    assert gearhead_from_catalog(mine).back_efficiency == 0.5
    shipped = load_catalog().gearhead("166940")
    assert math.isnan(shipped.backdrive_efficiency) and shipped.back_efficiency == shipped.efficiency
    assert gearhead_from_catalog(shipped).back_efficiency == shipped.efficiency
