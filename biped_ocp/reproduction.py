"""The paper's Sec. V statements next to what the tool measures (issue: reproduction table).

Each row names a statement of Radkhah & von Stryk (IROS 2011, Sec. V), the figure the tool
measures for it, and whether they agree, with the reason where they do not. Rows are computed
from a pipeline result only (via :func:`biped_ocp.metrics.pipeline_metrics`).
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from biped_ocp.metrics import JointMetrics, PipelineMetrics, pipeline_metrics
from biped_ocp.results import PipelineResult, Verdicts


@dataclass(frozen=True)
class Row:
    """One statement of the paper and the tool's measurement.

    Attributes
    ----------
    statement : str
        What the paper says.
    measured : str
        What the tool measures (figures with units).
    agrees : bool or None
        True / False, or None when the statement is qualitative and not decidable by a figure.
    note : str
        Why they differ, or how the figure was obtained.
    comparable : bool
        False when the simulation is failed or implausible: the row then says "not comparable".
    basis : {"construction", "tuned", "outcome"}
        How the problem reproduces the statement: by construction (the reference is built to give
        it, e.g. the peak reference speeds), with a tuned choice the paper does not give (named in
        ``tuned``), or as an outcome of the simulation. Which choices a verdict hangs on was
        measured with ``biped-ocp sensitivity`` (derivative-filter cut-off, hopping turnaround).
    tuned : str
        The construction or the tuned choice(s), e.g. "derivative filter 10 Hz".
    """

    statement: str
    measured: str
    agrees: bool | None
    note: str = ""
    comparable: bool = True
    basis: Literal["construction", "tuned", "outcome"] = "outcome"
    tuned: str = ""


def _side(metrics: PipelineMetrics, group: str, side: str = "r") -> JointMetrics:
    return metrics.joints[f"{group}_{side}"]


def _corr(result: PipelineResult, joint: str, a: str, b: str) -> float:
    e = result.elastic
    x, y = e.column(a, joint), e.column(b, joint)
    if np.std(x) == 0 or np.std(y) == 0:
        return 0.0
    return float(np.corrcoef(x, y)[0, 1])


def _choice(result: PipelineResult, what: str) -> str:
    """A choice the paper does not give, with the run's value: ``filter`` or ``turnaround``."""
    md = result.metadata
    if what == "filter":
        cutoff = (md.derivative_filter or {}).get("cutoff_hz")
        return f"derivative filter {cutoff:g} Hz" if cutoff is not None else "derivative filter"
    found = re.search(r"turnaround ([0-9.eE+-]+) ms", md.reference or "")
    return f"turnaround {found.group(1)} ms" if found else "turnaround of the profile"


def _voltage_rows(result: PipelineResult, m: PipelineMetrics, motion: str) -> list[Row]:
    us = m.supply_voltage_v
    rows = []
    j = {g: _side(m, g) for g in ("hip", "knee", "ankle")}
    if motion == "hopping":
        k = j["knee"]
        q_d = np.degrees(result.reference.column("q_d", "knee_r"))
        span = float(q_d.max() - q_d.min())
        rows.append(Row("Knee: voltage saturates, but the reference is still tracked sufficiently well",
                        f"knee at the {us:g} V limit {k.time_at_voltage_limit_pct:.1f} % of the time; joint "
                        f"tracking RMS error {k.rms_tracking_error_q_deg:.1f} deg (max "
                        f"{k.max_abs_tracking_error_q_deg:.1f} deg) over a {span:.0f} deg motion",
                        k.time_at_voltage_limit_pct > 0 and k.rms_tracking_error_q_deg < 0.15 * span,
                        "'sufficiently well' taken as an RMS error below 15 % of the joint's range of motion",
                        basis="tuned", tuned=f"{_choice(result, 'turnaround')}, {_choice(result, 'filter')}"))
        a = j["ankle"]
        rows.append(Row("Ankle: the voltage almost reaches, but does not touch the limit",
                        f"ankle peak |U_cmd| {a.peak_abs_voltage_cmd_v:.1f} V "
                        f"({100 * a.peak_abs_voltage_cmd_v / us:.0f} % "
                        f"of supply), at the limit {a.time_at_voltage_limit_pct:.1f} % of the time",
                        0.85 * us <= a.peak_abs_voltage_cmd_v and a.time_at_voltage_limit_pct < 1.0,
                        "'almost' taken as peak command within 85-100 % of the supply, under 1 % of the time at the "
                        "limit", basis="tuned", tuned=f"{_choice(result, 'filter')}, {_choice(result, 'turnaround')}"))
        h = j["hip"]
        corr_hip = _corr(result, "hip_r", "voltage", "tau_m")
        corr_knee = _corr(result, "knee_r", "voltage", "tau_m")
        rows.append(Row("Hip: no saturation; U and tau_m follow similar patterns (high torque at low speed)",
                        f"hip at the limit {h.time_at_voltage_limit_pct:.1f} % of the time, peak |U| "
                        f"{h.peak_abs_voltage_v:.1f} V; correlation of U with tau_m: hip {corr_hip:.2f}, knee "
                        f"{corr_knee:.2f}",
                        h.time_at_voltage_limit_pct == 0.0 and corr_hip > corr_knee,
                        "a voltage that follows torque rather than speed means the hip works at high torque and low "
                        "speed", basis="tuned", tuned=_choice(result, "filter")))
    else:
        worst = max(m.joints.values(), key=lambda x: x.peak_abs_voltage_cmd_v)
        name = max(m.joints, key=lambda n: m.joints[n].peak_abs_voltage_cmd_v)
        peak = worst.peak_abs_voltage_cmd_v
        rows.append(Row("Running: no joint violates, nor even reaches, the voltage limit",
                        f"highest peak |U_cmd| {peak:.2f} V ({name}, {100 * peak / us:.1f} % of supply); longest time "
                        f"at the limit {max(x.time_at_voltage_limit_pct for x in m.joints.values()):.1f} %",
                        peak < 0.98 * us,
                        "'reaches' taken as a command above 98 % of the supply" if peak < us else
                        "the command exceeds the supply and is clipped",
                        basis="tuned", tuned=_choice(result, "filter")))
        corr_hip = _corr(result, "hip_r", "voltage", "tau_m")
        rows.append(Row("Running: hip voltage and torque follow similar patterns (hip needs high torque)",
                        f"correlation of U with tau_m at the hip {corr_hip:.2f}; hip peak |tau_m| "
                        f"{j['hip'].peak_abs_motor_torque_joint_side_nm:.1f} N m (joint side)",
                        corr_hip > 0.5, "correlation above 0.5 taken as 'similar patterns'"))
    return rows


def _main_stance_peaks(result: PipelineResult, min_duration_s: float = 0.15) -> list[float]:
    """Peak vertical GRF [BW] of each elastic-robot contact phase longer than ``min_duration_s``."""
    from biped_ocp.metrics import contact_phases

    e = result.elastic
    weight = float(result.metadata.mass_kg) * 9.81
    dt = float(e.time[1] - e.time[0]) if len(e.time) > 1 else 1.0
    out = []
    for k in range(e["grf_z"].shape[1]):
        f = e["grf_z"][:, k]
        for a, b in contact_phases(f, 0.01 * weight):
            if (b - a) * dt >= min_duration_s:
                out.append(float(f[a:b].max() / weight))
    return out


def _grf_rows(result: PipelineResult, m: PipelineMetrics, motion: str) -> list[Row]:
    feet = m.feet
    rows = []
    stiff = [h for f in feet.values() for h in f.stiff.humps_per_stance]
    elastic = [h for f in feet.values() for h in f.elastic.humps_per_stance]
    peak_st = max(f.stiff.peak_grf_z_bw or 0 for f in feet.values())
    peak_el = max(f.elastic.peak_grf_z_bw or 0 for f in feet.values())

    def share_single(h):
        return 100.0 * sum(1 for x in h if x == 1) / len(h) if h else 0.0

    if motion == "hopping":
        rows.append(Row("Hopping GRF: single-humped for the stiff and the elastic robot; both feet touch and leave "
                        "the ground together",
                        f"stances with one hump: stiff {share_single(stiff):.0f} % of {len(stiff)}, elastic "
                        f"{share_single(elastic):.0f} % of {len(elastic)}; peak GRF stiff {peak_st:.1f} BW, "
                        f"elastic {peak_el:.1f} BW",
                        share_single(stiff) >= 80 and share_single(elastic) >= 80,
                        "Humps counted per contact phase (prominence 10 % of the phase peak). The near-triangular "
                        "profile needed for the reported joint speeds reverses the crouch within ~10 ms; the stiff "
                        "robot, whose joints follow it rigidly, turns that into a short GRF spike at the lowest point, "
                        "and light bounces at touch-down split some stances. The paper's contact model, which would "
                        "smooth this, is not given."))
    else:
        human = max(((f.human.peak_grf_z_bw if f.human is not None else None) or 0) for f in feet.values())
        main = _main_stance_peaks(result)
        rows.append(Row("Running: peak GRF approximately the human's, scaled to the robot's weight",
                        f"peak GRF elastic {peak_el:.2f} BW, stiff {peak_st:.2f} BW, human {human:.2f} BW; "
                        "peaks of the "
                        f"elastic stances longer than 0.15 s: {', '.join(f'{x:.1f}' for x in main)} BW",
                        abs(peak_el - human) <= 0.3 * human if human else None,
                        "'approximately' taken as within 30 %. The overall peak is a short impact when the swing heel "
                        "strikes before the human's touch-down time (human angles on the robot's shorter legs lower "
                        "the hip late in stance) with the stance leg servoed nearly straight; the main stance humps "
                        "are close to the human's.", basis="tuned", tuned="contact model of the problem file"))
        rows.append(Row("Running: GRF not exactly single-humped, especially in the first steps",
                        f"humps per stance (elastic): {elastic}", any(h > 1 for h in elastic[:2]) if elastic else None,
                        ""))
    return rows


def _torque_row(m: PipelineMetrics) -> Row:
    ratios = []
    for name, j in m.joints.items():
        if j.rms_tau_st_nm:
            ratios.append((name, j.rms_tau_st_minus_tau_el_nm / j.rms_tau_st_nm))
    text = ", ".join(f"{n} {100 * r:.0f} %" for n, r in ratios)
    worst = max(r for _, r in ratios) if ratios else 0.0
    return Row("tau_st and tau_el should match well for almost all joints",
               f"RMS(tau_st - tau_el) / RMS(tau_st): {text}", worst < 0.5,
               "'match well' taken as a relative RMS difference below 50 %")


def reproduction_rows(result: PipelineResult, metrics: PipelineMetrics | None = None,
                      verdicts: Verdicts | None = None) -> list[Row]:
    """The reproduction table of a hopping or running pipeline result.

    Parameters
    ----------
    result : PipelineResult
    metrics : PipelineMetrics, optional
    verdicts : Verdicts, optional
        When the simulation status is not ``ok`` every row is "not comparable": a failed or
        implausible simulation agrees or disagrees with nothing.

    Returns
    -------
    list of Row
    """
    m = metrics or pipeline_metrics(result)
    motion = result.metadata.motion or "hopping"
    rows = []
    if motion == "hopping":
        ref = result.reference
        rpm = np.abs(ref["dq_d"][:, :3]).max(axis=0) * 30 / np.pi
        rows.append(Row("Hopping reference: cycle 0.32 s; maximum joint speeds 21 / 42 / 37 rpm (hip / knee / ankle)",
                        f"reference maximum speeds {rpm[0]:.1f} / {rpm[1]:.1f} / {rpm[2]:.1f} rpm",
                        bool(np.all(np.abs(rpm - np.array([21, 42, 37])) <= 1.0)), "", basis="construction",
                        tuned=f"the profile's constant-speed ramps and {_choice(result, 'turnaround')} are chosen to "
                              "give these speeds"))
    rows.extend(_voltage_rows(result, m, motion))
    rows.extend(_grf_rows(result, m, motion))
    rows.append(_torque_row(m))
    status = verdicts.status if verdicts is not None else result.status
    if status != "ok":
        why = (f"the simulation is {status}" + (f": {verdicts.status_reason}" if verdicts is not None else
                                                f": {'; '.join(result.metadata.messages)}"))
        rows = [replace(r, agrees=None, note=f"not comparable: {why}", comparable=False) for r in rows]
    return rows


def _verdict(r: Row) -> str:
    if not r.comparable:
        return "not comparable"
    return "agrees" if r.agrees else ("n/a" if r.agrees is None else "differs")


def row_verdict(r: Row) -> str:
    """The verdict word of a row: ``agrees``, ``differs``, ``n/a`` or ``not comparable``."""
    return _verdict(r)


def row_label(r: Row) -> str:
    """How the row is reproduced: "reproduced by construction (...)", "reproduced with a tuned choice (...)"
    or "reproduced (an outcome)"; a row that does not agree says "not reproduced" (with the tuned choice it
    was meant to hang on) or "not comparable"."""
    what = f" ({r.tuned})" if r.tuned else ""
    if not r.comparable:
        return "not comparable"
    if r.agrees is not True:
        return ("not decided" if r.agrees is None else "not reproduced") + (
            f" (tuned choice: {r.tuned})" if r.basis == "tuned" and r.tuned else "")
    if r.basis == "construction":
        return f"reproduced by construction{what}"
    if r.basis == "tuned":
        return f"reproduced with a tuned choice{what}"
    return "reproduced (an outcome)"


def reproduction_markdown(rows: list[Row]) -> str:
    """Markdown table of the rows."""
    lines = ["| paper (Sec. V) | measured by biped_ocp | verdict | reproduced how | note |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.statement} | {r.measured} | {_verdict(r)} | {row_label(r)} | {r.note} |")
    return "\n".join(lines)


def reproduction_html(result: PipelineResult, biped=None, metrics: PipelineMetrics | None = None,
                      verdicts: Verdicts | None = None) -> str:
    """HTML section with the reproduction table (for the report's ``extra_html``)."""
    groups = tuple(result.metadata.groups)
    if sorted(groups) != sorted(("hip", "knee", "ankle") * 2):
        return ("<p>The reproduction table sets the paper's Sec. V statements about BioBiped1 (hip, knee and ankle "
                f"of two legs) against this run; it does not apply to this robot (actuated groups "
                f"{', '.join(groups)}).</p>")
    rows = reproduction_rows(result, metrics, verdicts)
    intro = "<p>Each statement of the paper's Sec. V next to the figure measured here.</p>"
    if rows and not rows[0].comparable:
        intro = ('<p class="missing">Not comparable: the simulation is not a result (see the verdict at the top); '
                 "the figures are shown for diagnosis only.</p>")
    body = "".join(
        f"<tr class='{_verdict(r).replace(' ', '')}'><td>{html.escape(r.statement)}</td>"
        f"<td>{html.escape(r.measured)}</td><td>{_verdict(r)}</td><td>{html.escape(row_label(r))}</td>"
        f"<td>{html.escape(r.note)}</td></tr>" for r in rows)
    return (intro + "<table><tr><th>paper</th><th>measured</th><th>verdict</th><th>reproduced how</th><th>note</th>"
            "</tr>" + body + "</table>")
