"""Pipeline report: metrics in closed form on synthetic trajectories, and the report folder of a
short hopping run (files, strict JSON, unit-suffixed CSV headers, HTML image references, FAILED
marking, nothing half-written on an exception).

Closed-form references: RMS of ``a sin(w t) + b`` over whole periods is ``sqrt(b^2 + a^2 / 2)``
and the trapezoid rule is exact for it (trigonometric polynomial of degree < number of samples),
so 1e-12; the share of time with ``|A sin(w t)| >= U`` is ``1 - (2 / pi) asin(U / A)``, and the
sampled indicator is off by at most half a step per crossing, so the tolerance is
``n_crossings * dt / 2 / T``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from biped_ocp.metrics import (
    GRAVITY,
    RAD_PER_S_TO_RPM,
    count_humps,
    pipeline_metrics,
    summary_table,
    time_fraction,
    time_rms,
)
from biped_ocp.report import pipeline_report
from biped_ocp.report.pipeline_report import write_pipeline_report
from biped_ocp.results import (
    ActuatorInfo,
    PipelineResult,
    RunMetadata,
    StepStats,
    Trajectory,
    Verification,
    json_document,
    write_json,
)

ROOT = Path(__file__).resolve().parents[1]

JOINT_KEYS = ("peak_abs_voltage_v", "time_at_voltage_limit_pct", "peak_motor_speed_rpm",
              "peak_motor_speed_joint_side_rpm", "peak_abs_motor_torque_joint_side_nm",
              "rms_motor_torque_joint_side_nm", "peak_abs_motor_torque_nm", "rms_motor_torque_nm",
              "peak_abs_current_a", "rms_current_a", "rms_tracking_error_q_deg", "rms_tracking_error_theta_deg",
              "rms_tau_st_minus_tau_el_nm")


# ------------------------------------------------------------------------------------------ synthetic


MASS = 10.0
SUPPLY = 24.0
Z, ETA = 198.0, 0.8


def _stance(t: np.ndarray, t0: float, tc: float, peak_bw: float, two_humps: bool) -> np.ndarray:
    """A stance of length tc [s] from t0 [s]: half-sine (one hump) or two bumps with a 50 % dip [BW]."""
    s = np.clip((t - t0) / tc, 0.0, 1.0)
    base = np.sin(np.pi * s)
    if two_humps:
        base = base * (1.0 - 0.75 * np.sin(np.pi * s) ** 8 * np.cos(np.pi * (s - 0.5)) ** 2)
        base = base * (1.0 + 0.6 * np.sin(2 * np.pi * s) ** 2)
    f = np.where((t > t0) & (t < t0 + tc), base, 0.0)
    return peak_bw * f / f.max()


def synthetic_result(dt: float = 1e-4) -> PipelineResult:
    """One actuated joint (knee_r) and two feet on a 1 s record with known signals."""
    t = np.arange(0.0, 1.0 + 0.5 * dt, dt)
    w = 2 * np.pi * 5.0  # 5 whole periods in 1 s
    u_amp = 30.0
    u_cmd = u_amp * np.sin(w * t)
    u = np.clip(u_cmd, -SUPPLY, SUPPLY)
    col = lambda x: np.asarray(x)[:, None]  # noqa: E731
    q_d = 0.3 * np.sin(w * t)
    q_err = np.radians(2.0) * np.sin(2 * w * t)  # 2 deg amplitude
    th_c = 0.5 * np.cos(w * t)
    th_err = np.radians(1.0) * np.cos(3 * w * t)
    tau_el = 10.0 * np.sin(w * t)
    weight = MASS * GRAVITY
    right = _stance(t, 0.1, 0.3, 2.5, True) + _stance(t, 0.6, 0.3, 2.0, False)
    left = np.zeros_like(t)
    el_sig = {
        "q": col(q_d + q_err), "v": col(0.3 * w * np.cos(w * t)), "theta": col(th_c + th_err),
        "dtheta": col(5.0 * np.sin(w * t)), "tau_el": col(tau_el), "tau_m": col(20.0 * np.cos(w * t) + 3.0),
        "voltage": col(u), "voltage_cmd": col(u_cmd), "current": col(8.0 * np.sin(w * t)),
        "motor_speed": col(1000.0 * np.sin(w * t)), "saturated": col((np.abs(u_cmd) >= SUPPLY).astype(float)),
        "theta_c_used": col(th_c), "grf_z": np.column_stack([left, right]) * weight,
    }
    cols = {k: ("knee_r",) for k in el_sig}
    cols["grf_z"] = ("left", "right")
    elastic = Trajectory(t, el_sig, cols)
    stiff = Trajectory(t, {"tau_st": col(tau_el + 1.5), "grf_z": np.column_stack([left, right]) * weight},
                       {"tau_st": ("knee_r",), "grf_z": ("left", "right")})
    computed = Trajectory(t, {"theta_c": col(th_c)}, {"theta_c": ("knee_r",)})
    reference = Trajectory(t, {"q_d": col(q_d), "dq_d": col(0.3 * w * np.cos(w * t))},
                           {"q_d": ("knee_r",), "dq_d": ("knee_r",)})
    meta = RunMetadata(problem="synthetic", actuated=("knee_r",), groups=("knee",), feet=("left", "right"),
                       mass_kg=MASS, supply_voltage_v=SUPPLY, duration_s=1.0,
                       actuators={"knee_r": ActuatorInfo(group="knee", motor="m", gearhead="g", gear_ratio=Z,
                                                         lever_ratio=1.0, total_ratio=Z, efficiency=ETA)})
    return PipelineResult("synthetic", "ok", stiff, computed, elastic, reference, {"stiff": StepStats(0.0)}, meta)


@pytest.fixture(scope="module")
def synthetic_metrics():
    return pipeline_metrics(synthetic_result())


def test_voltage_peak_and_time_at_limit(synthetic_metrics):
    k = synthetic_metrics.joints["knee_r"]
    assert abs(k.peak_abs_voltage_v - SUPPLY) < 1e-12, k.peak_abs_voltage_v
    assert abs(k.peak_abs_voltage_cmd_v - 30.0) < 1e-12, k.peak_abs_voltage_cmd_v
    exact = 100.0 * (1.0 - 2.0 / math.pi * math.asin(SUPPLY / 30.0))
    tol = 100.0 * 20 * 1e-4 / 2  # 20 crossings in 5 periods, half a step each
    err = k.time_at_voltage_limit_pct - exact
    assert abs(err) <= tol, f"time at limit {k.time_at_voltage_limit_pct} % vs {exact} % (err {err})"


def test_rms_peaks_and_motor_side(synthetic_metrics):
    k = synthetic_metrics.joints["knee_r"]
    checks = {
        "rms_current_a": 8.0 / math.sqrt(2),
        "peak_abs_current_a": 8.0,
        "rms_motor_torque_joint_side_nm": math.sqrt(3.0**2 + 20.0**2 / 2),
        "peak_abs_motor_torque_joint_side_nm": 23.0,
        "rms_motor_torque_nm": math.sqrt(3.0**2 + 20.0**2 / 2) / (ETA * Z),
        "peak_abs_motor_torque_nm": 23.0 / (ETA * Z),
        "peak_motor_speed_rpm": 1000.0 * RAD_PER_S_TO_RPM,
        "peak_motor_speed_joint_side_rpm": 5.0 * RAD_PER_S_TO_RPM,
        "rms_tracking_error_q_deg": 2.0 / math.sqrt(2),
        "rms_tracking_error_theta_deg": 1.0 / math.sqrt(2),
        "rms_tau_st_minus_tau_el_nm": 1.5,
    }
    for key, exact in checks.items():
        got = getattr(k, key)
        assert abs(got - exact) <= 1e-12 * max(1.0, abs(exact)), f"{key}: {got!r} vs {exact!r}"
    assert synthetic_metrics.motor_side_torque_available is True


def test_grf_humps_peaks_and_timing(synthetic_metrics):
    right = synthetic_metrics.feet["right"]
    assert right.elastic.humps_per_stance == [2, 1], right.elastic.humps_per_stance
    assert right.stiff.humps_per_stance == [2, 1]
    assert abs(right.elastic.peak_grf_z_bw - 2.5) < 1e-12
    assert right.human is None
    # contact = force above 1 % BW: the half-sine of 2 BW drops below it asin(0.005) / pi * 0.3 s
    # from each end; both stances are complete, so the mean is checked against their average
    cut_second = 2 * math.asin(0.01 / 2.0) / math.pi * 0.3
    contact = right.elastic.contact_times_s
    assert abs(contact[1] - (0.3 - cut_second)) < 2e-4, contact
    assert synthetic_metrics.feet["left"].elastic.humps_per_stance == []
    flights = synthetic_metrics.flight.flight_times_elastic_s
    assert len(flights) == 1 and abs(flights[0] - 0.2) < 0.01, flights


def test_count_humps_cases():
    s = np.linspace(0.0, 1.0, 2001)
    one = np.sin(np.pi * s)
    assert count_humps(one) == 1
    assert count_humps(one * (1 + 0.04 * np.sin(40 * np.pi * s))) == 1, "a 4 % ripple is not a hump"
    two = np.exp(-((s - 0.3) / 0.08) ** 2) + 0.8 * np.exp(-((s - 0.7) / 0.08) ** 2)
    assert count_humps(two) == 2
    assert count_humps(s) == 1, "a phase cut by the record's end still has its maximum counted"
    assert count_humps(np.zeros(10)) == 0 and count_humps(np.array([])) == 0


def test_time_averages_closed_form():
    t = np.linspace(0.0, 2.0, 801)
    x = 1.5 * np.sin(2 * np.pi * t) + 0.5
    assert abs(time_rms(t, x) - math.sqrt(0.25 + 1.5**2 / 2)) < 1e-12
    assert abs(time_fraction(t, t >= 1.0) - 0.5) <= 0.5 * (t[1] - t[0]) / 2.0


def test_summary_table_shape(synthetic_metrics):
    tables = {tab.title: tab for tab in summary_table(synthetic_metrics)}
    joints = tables["Joints"]
    assert joints.header == ("quantity", "knee_r")
    assert all(len(r) == 2 for r in joints.rows)
    labels = [r[0] for r in joints.rows]
    assert "peak |U| [V]" in labels and "time at voltage limit [%]" in labels
    feet = dict((r[0], r[1:]) for r in tables["Feet"].rows)
    assert feet["GRF humps per stance, elastic"][1] == "1 of 2 single-humped, max 2"


# ------------------------------------------------------------------------------------------ report


@pytest.fixture(scope="module")
def hop_result():
    from biped_ocp.pipeline.run import run_pipeline
    from biped_ocp.spec.loader import load_problem

    return run_pipeline(load_problem(ROOT / "problems" / "biobiped1_hopping.yaml", ["pipeline.duration_s=0.32"]))


@pytest.fixture(scope="module")
def hop_report(hop_result, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports") / "biobiped1_hopping"
    verification = {"eq1": {"max_abs": 1e-14, "rms": 1e-15, "scale": 24.0, "max_rel": 4e-16, "unit": "V"},
                    "note": "test"}
    return write_pipeline_report(hop_result, out, verification=verification,
                                 extra_html='<table id="repro"><tr><td>paper</td></tr></table>')


def _strict_json(path: Path):
    def bad(c):
        raise ValueError(f"non-finite JSON constant {c} in {path}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=bad)


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.src: list[str] = []
        self.href: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.src.append(a["src"])
        if tag == "a" and "href" in a:
            self.href.append(a["href"])


def test_report_files(hop_report, hop_result):
    assert hop_result.status == "ok", hop_result.metadata.messages
    expected = ["index.html", "summary.json", "timeseries_stiff.csv", "timeseries_elastic.csv",
                "timeseries_computed.csv", "timeseries_reference.csv", "fig5.png", "grf.png", "filmstrip.png",
                "animation.gif", "animation_0.25x.gif"]
    expected += [f"{kind}_{g}.png" for kind in ("angles", "torque_voltage") for g in ("hip", "knee", "ankle")]
    for name in expected:
        p = hop_report / name
        assert p.is_file() and p.stat().st_size > 0, f"missing or empty: {p}"
    assert (hop_report / "animation.gif").stat().st_size < 2_000_000
    leftovers = [p.name for p in hop_report.parent.iterdir() if p.name.startswith(".")]
    assert not leftovers, f"temporary directories left behind: {leftovers}"


def test_summary_json(hop_report, hop_result):
    s = _strict_json(hop_report / "summary.json")
    assert s["status"] == "ok" and s["problem"] == hop_result.problem_name
    joints = s["metrics"]["joints"]
    assert set(joints) == set(hop_result.metadata.actuated)
    for name, j in joints.items():
        for key in JOINT_KEYS:
            assert key in j, f"{name}: {key} missing"
            assert isinstance(j[key], (int, float)) and math.isfinite(j[key]), f"{name}.{key} = {j[key]!r}"
    for foot in hop_result.metadata.feet:
        f = s["metrics"]["feet"][foot]
        assert math.isfinite(f["stiff"]["peak_grf_z_bw"]) and math.isfinite(f["elastic"]["peak_grf_z_bw"])
        assert isinstance(f["elastic"]["humps_per_stance"], list)
    assert s["metrics"]["verification"]["residuals"]["eq1"]["max_abs"] == 1e-14
    assert set(s["stats"]) == set(hop_result.stats)
    assert s["metadata"]["supply_voltage_v"] == 24.0
    # peak |U| in the summary is the recorded one
    u = np.abs(hop_result.elastic["voltage"]).max(axis=0)
    for k, name in enumerate(hop_result.elastic.columns["voltage"]):
        assert abs(joints[name]["peak_abs_voltage_v"] - u[k]) < 1e-12


def test_csv_headers(hop_report, hop_result):
    header = (hop_report / "timeseries_elastic.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header[0] == "time_s"
    for col in ("q_base_z_m", "q_knee_r_rad", "v_base_z_m_per_s", "voltage_knee_r_v", "current_knee_r_a",
                "tau_m_knee_r_nm", "motor_speed_knee_r_rad_per_s", "grf_z_right_n", "saturated_knee_r_flag"):
        assert col in header, f"{col} not in {header[:12]}..."
    rows = (hop_report / "timeseries_elastic.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 1 + hop_result.elastic.time.size
    data = np.loadtxt(hop_report / "timeseries_elastic.csv", delimiter=",", skiprows=1)
    k = header.index("voltage_knee_r_v")
    assert np.allclose(data[:, k], hop_result.elastic.column("voltage", "knee_r"), rtol=1e-8, atol=1e-8)


def test_html_references(hop_report):
    text = (hop_report / "index.html").read_text(encoding="utf-8")
    parser = _Images()
    parser.feed(text)
    for src in parser.src:
        assert (hop_report / src).is_file(), f"index.html shows {src}, which is not in the report"
    shown = set(parser.src)
    for png in hop_report.glob("*.png"):
        assert png.name in shown, f"{png.name} is not shown in index.html"
    for href in parser.href:
        if not href.startswith("#"):
            assert (hop_report / href).is_file(), href
    assert '<table id="repro">' in text, "extra_html not inserted"
    assert "simulation OK<" in text and "FAILED" not in text


def test_failed_result_report(hop_result, tmp_path):
    n = hop_result.elastic.time.size // 2
    cut = lambda tr: Trajectory(tr.time[:n], {k: v[:n] for k, v in tr.signals.items()}, dict(tr.columns))  # noqa: E731
    msg = "integrator failed after t = 0.16 s: synthetic failure"
    failed = dataclasses.replace(hop_result, status="failed", elastic=cut(hop_result.elastic),
                                 reference=cut(hop_result.reference),
                                 metadata=dataclasses.replace(hop_result.metadata, messages=(msg,)))
    out = write_pipeline_report(failed, tmp_path / "failed", animation=False)
    text = (out / "index.html").read_text(encoding="utf-8")
    assert "FAILED" in text and "synthetic failure" in text
    s = _strict_json(out / "summary.json")
    assert s["status"] == "failed" and s["messages"] == [msg]
    assert abs(s["metrics"]["duration_s"] - float(failed.elastic.time[-1])) < 1e-12
    assert not (out / "animation.gif").exists()


def test_nothing_half_written_on_error(hop_result, tmp_path, monkeypatch):
    from biped_ocp.report.staging import MARKER, Owner, write_owner

    out = tmp_path / "rep"
    out.mkdir()
    (out / "marker.txt").write_text("previous report")
    write_owner(out, Owner("pipeline", "run", ("marker.txt",)))  # an earlier pipeline report

    def boom(*args, **kwargs):
        raise RuntimeError("late failure")

    # fails after every CSV and figure was written, just before the page
    monkeypatch.setattr(pipeline_report, "_index_html", boom)
    with pytest.raises(RuntimeError, match="late failure"):
        write_pipeline_report(hop_result, out, animation=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"], list(tmp_path.iterdir())
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "marker.txt"], "the previous report must be left untouched"
    from biped_ocp.report import figures

    monkeypatch.setattr(figures, "fig5_figure", boom)  # in the forked workers too
    with pytest.raises(RuntimeError):
        write_pipeline_report(hop_result, tmp_path / "new", animation=False)
    assert not (tmp_path / "new").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


# ------------------------------------------------------------------------------------------ helpers


def test_find_peaks_matches_scipy():
    """The hand-written peak finder (no scipy.signal import at run time) equals scipy's, seeded signals."""
    from scipy.signal import find_peaks as scipy_find_peaks

    from biped_ocp.metrics import find_peaks

    rng = np.random.default_rng(20261216)
    for case in range(300):
        n = int(rng.integers(3, 400))
        x = np.cumsum(rng.normal(size=n))
        if case % 3 == 0:
            x = np.round(x, 0)  # plateaus
        if case % 5 == 0:
            x = np.concatenate([[0.0], np.abs(x), [0.0]])
        h, p = float(rng.uniform(x.min(), x.max())), float(rng.uniform(0, np.ptp(x) + 1e-9))
        ref, _ = scipy_find_peaks(x, height=h, prominence=p)
        got = find_peaks(x, height=h, prominence=p)
        assert np.array_equal(ref, got), f"case {case}: scipy {ref.tolist()} vs {got.tolist()}"


def test_json_non_finite_rule(tmp_path):
    """One rule for NaN and inf: null in the value's place plus a note naming its path."""
    doc = {"a": 1.0, "b": {"c": math.nan, "d": [0.0, math.inf, -math.inf]}, "e": np.float64(2.5)}
    out = write_json(tmp_path / "x.json", doc)
    data = _strict_json(out)
    assert data["b"]["c"] is None and data["b"]["d"] == [0.0, None, None] and data["e"] == 2.5
    assert data["non_finite"] == {"b.c": "nan", "b.d.1": "inf", "b.d.2": "-inf"}, data["non_finite"]
    assert "non_finite" not in json_document({"a": 1.0})
    assert not list(tmp_path.glob(".*.tmp")), "temporary file left behind"


def test_report_replaces_only_its_own_files(hop_result, tmp_path):
    """Another command's output (sizing/), the user's files and unknown names survive a new report;
    an own file the new report does not write (an earlier run's animation) is removed. The earlier
    report here is one written before folders recorded their owner (known by its summary.json)."""
    from biped_ocp.report.staging import read_owner

    out = tmp_path / "biobiped1_hopping"
    (out / "sizing").mkdir(parents=True)
    (out / "sizing" / "index.html").write_text("sizing report")
    (out / "notes.txt").write_text("mine")
    (out / "animation.gif").write_bytes(b"GIF89a stale")
    (out / "fig5.png").write_bytes(b"stale")
    (out / "summary.json").write_text('{"format": "biped_ocp.pipeline_report/2"}')
    write_pipeline_report(hop_result, out, animation=False)
    owner = read_owner(out)
    assert owner is not None and owner.kind == "pipeline" and "fig5.png" in owner.files
    assert "notes.txt" not in owner.files and "sizing" not in owner.files
    assert (out / "sizing" / "index.html").read_text() == "sizing report"
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / "animation.gif").exists(), "stale animation of an earlier run left in the report"
    assert (out / "fig5.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["biobiped1_hopping"], "temporary folder left behind"


def test_verdict_opens_the_page(hop_result, tmp_path):
    from biped_ocp.metrics import pipeline_metrics
    from biped_ocp.verify.plausibility import assess

    m = pipeline_metrics(hop_result)
    verdicts = assess(hop_result, Verification(), m)
    out = write_pipeline_report(hop_result, tmp_path / "v", animation=False, verdicts=verdicts)
    text = (out / "index.html").read_text(encoding="utf-8")
    body = text[text.index("<body>"):]
    assert body.index('id="verdict"') < body.index('id="summary"') < body.index('id="reproduction"')
    assert "design FEASIBLE" in body and "simulation OK" in body
    for j in hop_result.metadata.actuated:
        head = body[:body.index('id="summary"')]
        assert f"<td>{j}</td>" in head or f'<td class="t">{j}</td>' in head, f"{j} missing from the verdict table"
    s = _strict_json(out / "summary.json")
    assert s["design"] == "feasible" and s["status"] == "ok" and s["solver_status"] == "ok"
    names = {c["name"] for c in s["verdicts"]["plausibility"]} | {c["name"] for c in s["verdicts"]["design_checks"]}
    assert {"ground_penetration", "joint_limits", "tolerance_rerun", "tracking_error", "voltage_saturation",
            "stance", "peak_grf"} <= names, names
