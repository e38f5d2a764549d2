"""Tests of biped_ocp.reference: hopping and running reference motions and the gait CSV loader.

References: Radkhah & von Stryk, IROS 2011, Sec. V (hopping postures, cycle 0.32 s, maximum joint
speeds 21 / 42 / 37 rpm; running cycle 0.8621 s); the shipped human mean cycle
biped_ocp/data/gait/running_mean_cycle.csv and its 8-harmonic fit running_mean_cycle_fourier.csv.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from biped_ocp.errors import ReferenceDataError
from biped_ocp.paths import DATA_DIR
from biped_ocp.reference import (
    BIOBIPED1_JOINT_RANGES_DEG,
    DEFAULT_RUNNING_CSV,
    GAIT_ANGLE_COLUMNS,
    JOINT_NAMES,
    ReferenceMotion,
    fit_fourier_series,
    hopping_reference,
    load_gait_csv,
    running_reference,
)

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
PAPER_MAX_SPEED_RPM = np.array([21.0, 42.0, 37.0])  # hip, knee, ankle; paper Sec. V-A
Q1_DEG = np.array([0.0, -10.0, -35.0])
Q2_DEG = np.array([20.0, -50.0, 0.0])
SIGN = np.array([1.0, -1.0, 1.0])  # human (flexion, flexion, dorsiflexion) -> robot (hip, knee, ankle)


@pytest.fixture(scope="module")
def hop() -> ReferenceMotion:
    return hopping_reference(Q1_DEG, Q2_DEG, 0.32)


@pytest.fixture(scope="module")
def run() -> ReferenceMotion:
    return running_reference()


@pytest.fixture(scope="module")
def run_clipped() -> ReferenceMotion:
    return running_reference(clip_to_range=True)


@pytest.fixture(scope="module")
def gait_table() -> dict[str, np.ndarray]:
    with DEFAULT_RUNNING_CSV.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _grid(ref: ReferenceMotion, n: int = 20000) -> np.ndarray:
    return np.arange(n) * (ref.period_s / n)


# ------------------------------------------------------------------------------------ hopping


def test_hopping_cycle_time_and_max_speeds_match_paper(hop: ReferenceMotion) -> None:
    assert hop.period_s == pytest.approx(0.32, abs=1e-15)
    assert hop.joint_names == JOINT_NAMES
    _, dq, _ = hop.evaluate(_grid(hop))
    peak_rpm = np.max(np.abs(dq), axis=0) / RPM
    err = np.abs(peak_rpm - np.tile(PAPER_MAX_SPEED_RPM, 2))
    assert np.all(err < 1.0), f"max speeds {peak_rpm} rpm vs paper 21/42/37 rpm (errors {err})"
    np.testing.assert_allclose(hop.peak_rates()[0], np.max(np.abs(dq), axis=0), rtol=1e-12)


@pytest.mark.parametrize("start_at", ["q1", "q2"])
def test_hopping_reaches_q1_and_q2_exactly(start_at: str) -> None:
    ref = hopping_reference(Q1_DEG, Q2_DEG, 0.32, start_at=start_at)
    first, second = (Q1_DEG, Q2_DEG) if start_at == "q1" else (Q2_DEG, Q1_DEG)
    q, _, _ = ref.evaluate([0.0, 0.16, 0.32])
    tol_deg = 1e-9
    np.testing.assert_allclose(np.rad2deg(q[0]), np.tile(first, 2), atol=tol_deg)
    np.testing.assert_allclose(np.rad2deg(q[1]), np.tile(second, 2), atol=tol_deg)
    np.testing.assert_allclose(np.rad2deg(q[2]), np.tile(first, 2), atol=tol_deg)
    # the postures are the extremes: no overshoot beyond q1 / q2
    qs, _, _ = ref.evaluate(_grid(ref))
    lo, hi = np.minimum(Q1_DEG, Q2_DEG), np.maximum(Q1_DEG, Q2_DEG)
    assert np.all(np.rad2deg(qs) >= np.tile(lo, 2) - tol_deg)
    assert np.all(np.rad2deg(qs) <= np.tile(hi, 2) + tol_deg)


def test_hopping_turnarounds_are_monotone_without_ringing(hop: ReferenceMotion) -> None:
    """Velocity keeps its sign between postures and passes monotonically through each turnaround."""
    T = hop.period_s
    t = np.linspace(-T / 4, T / 4, 8001)
    _, dq, ddq = hop.evaluate(t)
    direction = np.sign(np.tile(Q2_DEG - Q1_DEG, 2))  # sign of the velocity on (0, T/2)
    after = t > 0
    assert np.all(dq[after] * direction >= -1e-9 * np.max(np.abs(dq)))
    assert np.all(dq[~after & (t < 0)] * direction <= 1e-9 * np.max(np.abs(dq)))
    # around t = 0 (at q1) the velocity rises monotonically from -v to +v: ddq never changes sign
    assert np.all(ddq * direction >= -1e-9 * np.max(np.abs(ddq))), "velocity rings in the turnaround"


def test_hopping_peak_acceleration_matches_gaussian_turnaround_formula(hop: ReferenceMotion) -> None:
    """Peak |ddq| = 2 v_max / (sigma sqrt(2 pi)), sigma = turnaround / 4 (erf-shaped reversal)."""
    dq_max, ddq_max = hop.peak_rates(n_samples=64000)
    sigma = 0.006 / 4.0
    expected = 2.0 * dq_max / (sigma * math.sqrt(2.0 * math.pi))
    np.testing.assert_allclose(ddq_max, expected, rtol=1e-3)
    assert "peak acceleration" in hop.description and "rpm" in hop.description


def test_hopping_turnaround_and_harmonics_parameters() -> None:
    slow = hopping_reference(Q1_DEG, Q2_DEG, 0.32, turnaround_s=0.012)
    fast = hopping_reference(Q1_DEG, Q2_DEG, 0.32, turnaround_s=0.003)
    assert slow.peak_rates()[1][1] < 0.6 * fast.peak_rates()[1][1]
    assert slow.harmonics.size < fast.harmonics.size
    coarse = hopping_reference(Q1_DEG, Q2_DEG, 0.32, n_harmonics=5)
    assert coarse.harmonics.tolist() == [1, 3, 5, 7, 9]
    q, _, _ = coarse.evaluate([0.0, 0.16])
    np.testing.assert_allclose(np.rad2deg(q), [np.tile(Q1_DEG, 2), np.tile(Q2_DEG, 2)], atol=1e-9)
    assert hopping_reference(Q1_DEG, Q2_DEG, 0.32).human_vgrf_bw([0.0]) is None
    assert hopping_reference(Q1_DEG, Q2_DEG, 0.32).range_excursions == ()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"cycle_s": 0.0},
        {"cycle_s": float("nan")},
        {"turnaround_s": 0.2},
        {"turnaround_s": 0.0},
        {"turnaround_s": 1e-6},
        {"n_harmonics": 0},
        {"start_at": "middle"},
        {"q1_deg": (0.0, -10.0)},
        {"joint_ranges_deg": ((10.0, -10.0), (-90.0, 0.0), (-60.0, 20.0))},
    ],
)
def test_hopping_rejects_bad_arguments(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        hopping_reference(**kwargs)


# ------------------------------------------------------------------- numeric/symbolic agreement


@pytest.mark.parametrize("which", ["hop", "run", "run_clipped"])
def test_analytic_derivatives_match_finite_differences(which: str, request: pytest.FixtureRequest) -> None:
    """Central differences of evaluate(), step h = 1e-6 s; truncation error h^2/6 |d3q| plus
    rounding eps |q| / h, both below 1e-6 of the signal's peak for these motions."""
    ref: ReferenceMotion = request.getfixturevalue(which)
    rng = np.random.default_rng(20110925)
    t = rng.uniform(0.0, 2.0 * ref.period_s, 400)
    t = np.concatenate([t, [0.0, 0.25 * ref.period_s, 0.5 * ref.period_s]])
    h = 1e-6
    q_p, dq_p, _ = ref.evaluate(t + h)
    q_m, dq_m, _ = ref.evaluate(t - h)
    _, dq, ddq = ref.evaluate(t)
    _, dq_all, ddq_all = ref.evaluate(_grid(ref))
    err_dq = np.max(np.abs((q_p - q_m) / (2 * h) - dq)) / np.max(np.abs(dq_all))
    err_ddq = np.max(np.abs((dq_p - dq_m) / (2 * h) - ddq)) / np.max(np.abs(ddq_all))
    assert err_dq < 1e-6, f"dq vs finite differences: relative error {err_dq:.3g}"
    assert err_ddq < 1e-6, f"ddq vs finite differences: relative error {err_ddq:.3g}"


@pytest.mark.parametrize("which", ["hop", "run", "run_clipped"])
def test_casadi_and_numpy_agree(which: str, request: pytest.FixtureRequest) -> None:
    """|casadi - numpy| <= 1e-12 x max(1, peak |signal|) for q, dq, ddq, with SX and MX time."""
    ref: ReferenceMotion = request.getfixturevalue(which)
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(-1.0, 3.0, 300))
    numeric = ref.evaluate(t)
    f = ref.casadi_function
    assert f.name_in() == ["t"] and f.name_out() == ["q", "dq", "ddq"]
    symbolic = [np.asarray(x).T for x in f.map(t.size)(t[None, :])]
    for sym_cls in (ca.SX, ca.MX):
        ts = sym_cls.sym("t")
        exprs = ref.casadi(ts)
        assert all(isinstance(e, sym_cls) and e.shape == (6, 1) for e in exprs)
        g = ca.Function("g", [ts], list(exprs))
        for i in (0, 150, 299):
            for e, out in zip(g(t[i]), numeric):
                atol = 1e-12 * max(1.0, np.max(np.abs(out)))
                np.testing.assert_allclose(np.asarray(e).ravel(), out[i], rtol=0, atol=atol)
    for name, num, sym in zip(("q", "dq", "ddq"), numeric, symbolic):
        err = np.max(np.abs(num - sym))
        scale = max(1.0, float(np.max(np.abs(num))))
        assert err <= 1e-12 * scale, f"{name}: casadi vs numpy differ by {err:.3g} (scale {scale:.3g})"


@pytest.mark.parametrize("which", ["hop", "run"])
def test_series_evaluation_matches_direct_sum(which: str, request: pytest.FixtureRequest) -> None:
    """The angle-addition recurrence equals the direct sum of a_k cos + b_k sin to 1e-12."""
    ref: ReferenceMotion = request.getfixturevalue(which)
    t = np.linspace(0.0, 5.0 * ref.period_s, 2001)
    kw = ref.harmonics * ref.omega
    c, s = np.cos(np.outer(t, kw)), np.sin(np.outer(t, kw))
    q_direct = ref.mean + c @ ref.cos_coeffs.T + s @ ref.sin_coeffs.T
    ddq_direct = -(c * kw**2) @ ref.cos_coeffs.T - (s * kw**2) @ ref.sin_coeffs.T
    q, _, ddq = ref.evaluate(t)
    assert np.max(np.abs(q - q_direct)) <= 1e-12 * np.max(np.abs(q_direct))
    assert np.max(np.abs(ddq - ddq_direct)) <= 1e-12 * np.max(np.abs(ddq_direct))


def test_casadi_reference_inside_an_integrator(hop: ReferenceMotion) -> None:
    """Integrating the symbolic dq_d with CVODES over half a cycle gives q_d(T/2) - q_d(0)."""
    t = ca.MX.sym("t")
    x = ca.MX.sym("x", 6)
    _, dq, _ = hop.casadi(t)
    T = hop.period_s
    opts = {"abstol": 1e-10, "reltol": 1e-10}
    integ = ca.integrator("F", "cvodes", {"x": x, "t": t, "ode": dq}, 0.0, T / 2, opts)
    x_end = np.asarray(integ(x0=np.zeros(6))["xf"]).ravel()
    q, _, _ = hop.evaluate([0.0, T / 2])
    np.testing.assert_allclose(x_end, q[1] - q[0], atol=1e-7)


@pytest.mark.parametrize("which", ["hop", "run", "run_clipped"])
def test_periodic(which: str, request: pytest.FixtureRequest) -> None:
    ref: ReferenceMotion = request.getfixturevalue(which)
    t = np.random.default_rng(3).uniform(0.0, ref.period_s, 200)
    for a, b in zip(ref.evaluate(t), ref.evaluate(t + 3.0 * ref.period_s)):
        assert np.max(np.abs(a - b)) <= 1e-11 * max(1.0, np.max(np.abs(a)))


def test_reference_motion_is_immutable(hop: ReferenceMotion) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        hop.period_s = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        hop.cos_coeffs[0, 0] = 1.0


# ------------------------------------------------------------------------------------ running


def test_running_cycle_time_and_time_scaling(run: ReferenceMotion) -> None:
    assert run.period_s == pytest.approx(0.8621, abs=1e-15)
    other = running_reference(cycle_s=0.765)
    p = np.linspace(0.0, 1.0, 57)
    q_a, dq_a, ddq_a = run.evaluate(p * 0.8621)
    q_b, dq_b, ddq_b = other.evaluate(p * 0.765)
    r = 0.8621 / 0.765
    np.testing.assert_allclose(q_b, q_a, atol=1e-12)
    np.testing.assert_allclose(dq_b, dq_a * r, atol=1e-10)
    np.testing.assert_allclose(ddq_b, ddq_a * r**2, atol=1e-8)
    assert "0.8621 s" in run.description


def test_running_left_leg_is_right_leg_half_a_cycle_later(run: ReferenceMotion) -> None:
    t = np.linspace(0.0, run.period_s, 301)
    right = run.evaluate(t + 0.5 * run.period_s)
    left = run.evaluate(t)
    for r, lf in zip(right, left):
        np.testing.assert_allclose(lf[:, 3:], r[:, :3], atol=1e-12 * max(1.0, np.max(np.abs(r))))


def test_running_fit_reproduces_the_csv(run: ReferenceMotion, gait_table: dict[str, np.ndarray]) -> None:
    """Within 0.2 deg at every sample 0..98 %; at 99 and 100 % the cycle's own non-closure
    (100 % row - 0 % row, up to 0.9 deg on the knee) bounds what a periodic curve can follow."""
    pct = gait_table["gait_cycle_pct"]
    human = np.column_stack([gait_table[c] for c in GAIT_ANGLE_COLUMNS])
    q, _, _ = run.evaluate(pct / 100.0 * run.period_s)
    err = np.abs(np.rad2deg(q[:, :3]) - SIGN * human)
    inner = pct <= 98.0
    assert np.max(err[inner]) < 0.2, f"max fit error {np.max(err[inner], axis=0)} deg over 0..98 %"
    closure = np.abs(human[-1] - human[0])
    assert np.all(err[~inner] <= closure + 0.2), f"errors at 99/100 %: {err[~inner]} vs closure {closure}"


def test_own_fit_matches_the_shipped_8_harmonic_fit(gait_table: dict[str, np.ndarray]) -> None:
    with (DATA_DIR / "gait" / "running_mean_cycle_fourier.csv").open(newline="") as fh:
        shipped = {r["joint"]: r for r in csv.DictReader(fh)}
    pct = gait_table["gait_cycle_pct"]
    keep = pct < 100.0
    for col in GAIT_ANGLE_COLUMNS:
        a0, a, b = fit_fourier_series(pct[keep], gait_table[col][keep], 8)
        row = shipped[col]
        expected = [float(row["a0"])] + [float(row[f"{ab}{k}"]) for k in range(1, 9) for ab in "ab"]
        got = [a0[0]] + [x for k in range(8) for x in (a[0, k], b[0, k])]
        np.testing.assert_allclose(got, expected, atol=2e-5, err_msg=col)


def test_running_mapping_signs(run: ReferenceMotion, gait_table: dict[str, np.ndarray]) -> None:
    t = _grid(run, 4000)
    q_deg = np.rad2deg(run.evaluate(t)[0])
    hip0 = np.rad2deg(run.evaluate([0.0])[0][0, 0])
    assert hip0 == pytest.approx(gait_table["hip_flexion_r_deg"][0], abs=0.2)  # 22.7 deg flexion
    assert hip0 > 20.0
    assert np.all(q_deg[:, [1, 4]] <= 0.0), "robot knee must be <= 0 (flexion negative)"
    assert np.rad2deg(np.min(run.evaluate(t)[0][:, 1])) < -85.0
    i_ank = int(np.argmax(q_deg[:, 2]))
    assert 18.0 <= 100.0 * t[i_ank] / run.period_s <= 24.0  # peak dorsiflexion in stance, near 21 %
    i_hip = int(np.argmax(q_deg[:, 0]))
    assert 78.0 <= 100.0 * t[i_hip] / run.period_s <= 86.0  # peak hip flexion in late swing, near 82 %
    assert "knee = -knee_flexion" in run.description


def test_running_range_excursions_are_reported_not_clipped(
    run: ReferenceMotion, gait_table: dict[str, np.ndarray]
) -> None:
    found = {(e.joint, e.side): e for e in run.range_excursions}
    sides = (("hip", "lower"), ("knee", "lower"), ("ankle", "upper"))
    expected_keys = {(f"{j}_{leg}", side) for leg in "rl" for j, side in sides}
    assert set(found) == expected_keys, f"excursions {sorted(found)}"
    data_extreme_deg = {
        "hip": np.min(gait_table["hip_flexion_r_deg"]),
        "knee": -np.max(gait_table["knee_flexion_r_deg"]),
        "ankle": np.max(gait_table["ankle_dorsiflexion_r_deg"]),
    }
    limits = dict(zip(("hip", "knee", "ankle"), BIOBIPED1_JOINT_RANGES_DEG))
    for (joint, side), exc in found.items():
        base = joint.split("_")[0]
        assert math.degrees(exc.extreme) == pytest.approx(data_extreme_deg[base], abs=0.2)
        assert math.degrees(exc.limit) == limits[base][0 if side == "lower" else 1]
        assert exc.excess > 0.0 and 0.0 < exc.fraction_outside < 0.5
        assert joint in run.description
    q, _, _ = run.evaluate(_grid(run))
    assert np.rad2deg(np.min(q[:, 1])) < -90.0, "default must keep the data beyond the knee range"
    assert np.rad2deg(np.max(q[:, 2])) > 20.0


def test_running_clip_to_range_limits_smoothly(run: ReferenceMotion, run_clipped: ReferenceMotion) -> None:
    assert run_clipped.range_excursions == ()
    t = _grid(run)
    q_c, _, _ = run_clipped.evaluate(t)
    q_u, _, _ = run.evaluate(t)
    lo, hi = run.joint_ranges[:, 0], run.joint_ranges[:, 1]
    assert np.all((q_c > lo) & (q_c < hi))
    # inside the range the change is |s(x) - x| <= w (exp(-d_lo/w) + exp(-d_hi/w)), i.e. nil far
    # from the limits
    w = run_clipped.soft_limit_width
    inside = (q_u > lo) & (q_u < hi)
    bound = w * (np.exp(-(q_u - lo) / w) + np.exp(-(hi - q_u) / w))
    assert np.all(np.abs(q_c - q_u)[inside] <= bound[inside] + 1e-15)
    far = inside & (q_u - lo > 15 * w) & (hi - q_u > 15 * w)
    assert np.max(np.abs(q_c - q_u)[far]) < 1e-6 * w
    assert "before limiting" in run_clipped.description


def test_running_human_vgrf(run: ReferenceMotion, gait_table: dict[str, np.ndarray]) -> None:
    pct = gait_table["gait_cycle_pct"][:100]
    f = run.human_vgrf_bw(pct / 100.0 * run.period_s)
    assert f.shape == (100, 2)
    np.testing.assert_allclose(f[:, 0], gait_table["vgrf_r_bw_subject1"][:100], atol=1e-12)
    np.testing.assert_allclose(f[:, 1], np.roll(gait_table["vgrf_r_bw_subject1"][:100], -50), atol=1e-12)


def test_running_from_another_csv_of_the_same_form(tmp_path: Path) -> None:
    """Any CSV of the form works: other sampling, column order, extra columns, no GRF column."""
    pct = np.linspace(0.0, 100.0, 51)
    x = 2 * np.pi * pct / 100.0
    hip = 10 + 20 * np.cos(x) - 5 * np.sin(3 * x)
    knee = 40 - 30 * np.sin(x) + 4 * np.cos(5 * x)
    ankle = -3 + 12 * np.cos(2 * x)
    path = tmp_path / "synthetic.csv"
    lines = ["subject,ankle_dorsiflexion_r_deg,gait_cycle_pct,knee_flexion_r_deg,hip_flexion_r_deg,note"]
    lines += [f"s1,{a:.17g},{p:.17g},{k:.17g},{h:.17g},x" for p, h, k, a in zip(pct, hip, knee, ankle)]
    path.write_text("\n".join(lines) + "\n")
    ref = running_reference(path, cycle_s=1.0, n_harmonics=6)
    q, _, _ = ref.evaluate(pct / 100.0)
    np.testing.assert_allclose(np.rad2deg(q[:, :3]), np.column_stack([hip, -knee, ankle]), atol=1e-9)
    assert ref.human_vgrf_bw([0.1]) is None
    assert "synthetic.csv" in ref.description


# ----------------------------------------------------------------------------- malformed CSVs

_HEADER = "gait_cycle_pct,hip_flexion_r_deg,knee_flexion_r_deg,ankle_dorsiflexion_r_deg,vgrf_r_bw_subject1"


def _good_rows(n: int = 26) -> list[str]:
    pct = np.linspace(0.0, 100.0, n)
    return [f"{p:g},{20 * math.cos(p / 15.9):.4f},{40 + 30 * math.sin(p / 15.9):.4f},5.0,0.5" for p in pct]


def _with(rows: list[str], index: int, column: int, value: str) -> list[str]:
    rows = list(rows)
    fields = rows[index].split(",")
    fields[column] = value
    rows[index] = ",".join(fields)
    return rows


# (file name, file content or None for "do not create", expected substrings besides the path)
MALFORMED: list[tuple[str, bytes | None, tuple[str, ...]]] = [
    ("missing.csv", None, ("does not exist",)),
    ("empty.csv", b"", ("line 1", "empty")),
    ("blank.csv", b"\n  \n\n", ("line 1", "empty")),
    ("binary.csv", b"\x89PNG\r\n\x1a\n\xff\xfe\x00\x01" * 8, ("line", "not UTF-8")),
    ("semicolon.csv", ("gait_cycle_pct;hip;knee\n0;1;2\n").encode(), ("line 1", "not a comma-separated")),
    ("nocol.csv", "\n".join([_HEADER.replace("knee_flexion_r_deg", "knee_deg")] + _good_rows()).encode(),
     ("line 1", "knee_flexion_r_deg")),
    ("text.csv", "\n".join([_HEADER] + _with(_good_rows(), 6, 2, "abc")).encode(),
     ("line 8", "knee_flexion_r_deg", "'abc'", "not a number")),
    ("emptyfield.csv", "\n".join([_HEADER] + _with(_good_rows(), 3, 1, "")).encode(),
     ("line 5", "hip_flexion_r_deg", "empty field")),
    ("nan.csv", "\n".join([_HEADER] + _with(_good_rows(), 10, 3, "nan")).encode(),
     ("line 12", "ankle_dorsiflexion_r_deg", "NaN")),
    ("inf.csv", "\n".join([_HEADER] + _with(_good_rows(), 2, 0, "inf")).encode(),
     ("line 4", "gait_cycle_pct", "infinite")),
    ("ragged.csv", "\n".join([_HEADER] + _good_rows()[:5] + ["20,1,2"] + _good_rows()[5:]).encode(),
     ("line 7", "3 fields", "header has 5")),
    ("nonmono.csv", "\n".join([_HEADER] + _with(_good_rows(), 9, 0, "30")).encode(),
     ("line 11", "gait_cycle_pct", "value 30 does not increase on 32 at line 10")),
    ("short_cycle.csv", "\n".join([_HEADER] + _with(_good_rows(), 25, 0, "98")).encode(),
     ("line 27", "gait_cycle_pct", "ends at 98")),
    ("late_start.csv", "\n".join([_HEADER] + _with(_good_rows(), 0, 0, "2")).encode(),
     ("line 2", "gait_cycle_pct", "starts at 2")),
    ("few.csv", "\n".join([_HEADER] + _good_rows(10)).encode(), ("lines 2-11", "too few samples", "10 data rows")),
    ("angle.csv", "\n".join([_HEADER] + _with(_good_rows(), 4, 2, "250")).encode(),
     ("line 6", "knee_flexion_r_deg", "250", "180")),
    ("grf.csv", "\n".join([_HEADER] + _with(_good_rows(), 7, 4, "-3")).encode(),
     ("line 9", "vgrf_r_bw_subject1", "-3")),
    ("dupcol.csv", "\n".join([_HEADER + ",hip_flexion_r_deg"] + [r + ",1" for r in _good_rows()]).encode(),
     ("line 1", "hip_flexion_r_deg", "twice")),
]


@pytest.mark.parametrize("name,content,expected", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_csv_is_refused_with_file_line_and_column(
    tmp_path: Path, name: str, content: bytes | None, expected: tuple[str, ...]
) -> None:
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ReferenceDataError) as info:
        load_gait_csv(path)
    msg = str(info.value)
    assert str(path) in msg, msg
    assert "\n" not in msg, "the message must be one paragraph"
    assert "Allowed:" in msg, msg
    for part in expected:
        assert part in msg, f"{part!r} not in: {msg}"
    with pytest.raises(ReferenceDataError):
        running_reference(path)


def test_good_synthetic_csv_loads(tmp_path: Path) -> None:
    path = tmp_path / "good.csv"
    path.write_text("\n".join([_HEADER] + _good_rows()) + "\n\n")
    gait = load_gait_csv(path)
    assert gait.pct.size == 26 and gait.vgrf_bw is not None
    assert gait.lines[0] == 2 and gait.lines[-1] == 27


def test_directory_and_too_sparse_for_fit_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ReferenceDataError, match="directory"):
        load_gait_csv(tmp_path)
    path = tmp_path / "sparse.csv"
    path.write_text("\n".join([_HEADER] + _good_rows(21)) + "\n")
    load_gait_csv(path)  # loads, but 20 samples below 100 % cannot carry 12 harmonics
    with pytest.raises(ReferenceDataError) as info:
        running_reference(path, n_harmonics=12)
    assert str(path) in str(info.value) and "gait_cycle_pct" in str(info.value)


# ----------------------------------------------------------------------------- shipped data


def test_shipped_data_and_attribution_are_inside_the_package() -> None:
    gait_dir = DATA_DIR / "gait"
    assert DEFAULT_RUNNING_CSV.parent == gait_dir
    for name in ("running_mean_cycle.csv", "running_mean_cycle.meta.json", "running_mean_cycle_fourier.csv",
                 "LICENSE_CC-BY-4.0.txt", "README.md"):
        assert (gait_dir / name).is_file(), name
    readme = (gait_dir / "README.md").read_text()
    for needle in ("Fukuchi RK, Duarte M, Ferber R", "PeerJ 5:e3298", "CC BY 4.0", "knee = -`knee_flexion_r_deg`"):
        assert needle in readme
