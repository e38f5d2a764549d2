"""The pipeline report folder: the verdicts, figures, summary.json, time series as CSV and an index.html.

:func:`write_pipeline_report` reads a :class:`~biped_ocp.results.PipelineResult` (with its
:class:`~biped_ocp.results.Verification` and :class:`~biped_ocp.results.Verdicts`, and optionally an
HTML fragment from the caller) and writes these files into ``out_dir``::

    index.html                 self-contained page (inline CSS, images by relative path); it opens
                               with the design verdict per joint, then the simulation status
    summary.json               verdicts (every check with value and threshold), metrics, status,
                               integrator stats, metadata, overrides (+ verification)
    timeseries_stiff.csv       step 1, one column per signal component, unit-suffixed headers
    timeseries_computed.csv    step 2
    timeseries_elastic.csv     step 3
    timeseries_reference.csv   q_d, dq_d, ddq_d (and the human GRF for running)
    timeseries_*.npz           the same trajectories, lossless (``Trajectory.load_npz``)
    fig5.png                   combined Fig.-5-style figure
    grf.png, angles_<group>.png, torque_voltage_<group>.png, filmstrip.png
    animation.gif, animation_0.25x.gif   (when ``animation`` is true)

Only these files are the report's own: anything else in ``out_dir`` (``sizing/`` written by
``biped-ocp size``, a user's notes) is left alone. Everything is first written into a unique hidden
temporary sibling directory; only when complete are the files moved into ``out_dir`` (with SIGINT and
SIGTERM held back for those few renames), and own files of an earlier report that this one does not
have (an animation from an earlier run) are removed. On an exception or a signal the temporary
directory is removed and the previous report is left as it was.

Figures and time series are drawn by :class:`ReportWriter` in worker processes (forked, at most
one per CPU) while the caller goes on (verification, the tolerance re-run); :meth:`ReportWriter.finish`
collects them and writes the page.

A failed or implausible result still gets a complete report, marked as not a result, with the
reason; its figures and metrics cover what was integrated, and a figure that cannot be drawn from a
truncated record is listed with the reason instead.
"""

from __future__ import annotations

import html
import json
import multiprocessing
import os
import re
import shutil
import signal
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

from biped_ocp import progress
from biped_ocp.metrics import PipelineMetrics, pipeline_metrics, summary_table
from biped_ocp.results import (
    CheckResult,
    PipelineResult,
    Trajectory,
    Verdicts,
    Verification,
    write_json,
)

#: Format tag written into summary.json.
SUMMARY_FORMAT = "biped_ocp.pipeline_report/2"

#: Files a pipeline report owns (plus ``angles_<group>.png`` and ``torque_voltage_<group>.png``).
OWN_FILES = frozenset({"index.html", "summary.json", "fig5.png", "grf.png", "filmstrip.png", "animation.gif",
                       "animation_0.25x.gif"}
                      | {f"timeseries_{s}.{ext}" for s in ("stiff", "computed", "elastic", "reference")
                         for ext in ("csv", "npz")})
_OWN_PATTERN = re.compile(r"^(angles|torque_voltage)_[A-Za-z0-9_]+\.png$")


def is_own_file(name: str) -> bool:
    """True for a file name a pipeline report writes (and may replace or remove)."""
    return name in OWN_FILES or bool(_OWN_PATTERN.match(name))


# unit suffix of each signal (column headers of the CSVs); base translations use the first entry
_UNITS: dict[str, str | tuple[str, str]] = {
    "q": ("m", "rad"), "v": ("m_per_s", "rad_per_s"), "a": ("m_per_s2", "rad_per_s2"),
    "tau_st": "nm", "tau_el": "nm", "tau_m": "nm", "tau_mc": "nm", "tau_mc_used": "nm",
    "theta": "rad", "theta_c": "rad", "theta_c_used": "rad",
    "dtheta": "rad_per_s", "dtheta_c": "rad_per_s", "dtheta_c_used": "rad_per_s",
    "ddtheta": "rad_per_s2", "ddtheta_c": "rad_per_s2",
    "voltage": "v", "voltage_cmd": "v", "current": "a", "motor_speed": "rad_per_s", "saturated": "flag",
    "grf_x": "n", "grf_z": "n", "skeleton_x": "m", "skeleton_z": "m",
    "q_d": "rad", "dq_d": "rad_per_s", "ddq_d": "rad_per_s2", "human_grf_z_bw": "",
}

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0 auto;max-width:1180px;
padding:0 18px 40px;color:#222;line-height:1.4}
h1{font-size:1.5em;margin:18px 0 4px}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}
h3{font-size:1.0em;margin:16px 0 6px}
.badge{display:inline-block;padding:2px 10px;border-radius:4px;font-weight:bold;color:#fff;font-size:.9em;
vertical-align:middle}
.ok,.feasible{background:#2e7d32}.failed,.implausible,.infeasible{background:#c62828}.not-assessed{background:#757575}
.verdict{border:2px solid #999;padding:8px 12px;margin:10px 0;border-radius:4px}
.verdict.feasible{border-color:#2e7d32;background:#eef7ee}.verdict.infeasible{border-color:#c62828;background:#fdecea}
.verdict.not-assessed{border-color:#757575;background:#f2f2f2}.verdict .badge{margin-right:8px}
table.checks td{text-align:left}tr.notcomparable td{background:#f2f2f2;color:#555}
.banner{border:2px solid #c62828;background:#fdecea;padding:10px 14px;margin:12px 0;border-radius:4px}
.banner b{color:#c62828}
table{border-collapse:collapse;margin:6px 0 14px;font-size:.88em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right;vertical-align:top}
th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}
tr:nth-child(even) td{background:#fafafa}
pre{white-space:pre-wrap;background:#f7f7f7;border:1px solid #e2e2e2;padding:8px;font-size:.85em}
figure{margin:10px 0 18px}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.85em;color:#555}
.note{color:#666;font-size:.88em}.missing{color:#c62828}
nav a{margin-right:12px}
#reproduction-body td{text-align:left}
tr.agrees td{background:#eef7ee}tr.differs td{background:#fff3e0}tr.fails td,tr.disagrees td{background:#fdecea}
"""


# ------------------------------------------------------------------------------------------ CSV


def _flat_for_csv(traj: Trajectory) -> tuple[Trajectory, dict[str, str]]:
    """One 1-D signal per component, named ``<signal>_<label>``, with its unit suffix."""
    signals: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for name, arr in traj.signals.items():
        unit = _UNITS.get(name, "")
        arr = np.asarray(arr)
        if arr.ndim == 1:
            signals[name] = arr
            units[name] = unit if isinstance(unit, str) else unit[1]
            continue
        labels = traj.columns.get(name) or tuple(str(k) for k in range(arr.shape[1]))
        for k, label in enumerate(labels):
            key = f"{name}_{label}"
            signals[key] = arr[:, k]
            if isinstance(unit, tuple):
                units[key] = unit[0] if label.startswith("base_") and label[5:] in ("x", "y", "z") else unit[1]
            else:
                units[key] = unit
    return Trajectory(traj.time, signals, {}), units


def write_timeseries_csv(traj: Trajectory, path: Path) -> Path:
    """Write a trajectory as CSV with unit-suffixed column headers (``time_s``, ``q_knee_r_rad``, ...).

    Parameters
    ----------
    traj : Trajectory
    path : Path

    Returns
    -------
    Path
    """
    flat, units = _flat_for_csv(traj)
    return flat.to_csv(path, units)


# ------------------------------------------------------------------------------------------ HTML pieces


def _e(x: Any) -> str:
    return html.escape(str(x))


def _table(header: tuple[str, ...] | list[str], rows: list | tuple, cls: str = "") -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _num(x: Any, fmt: str = "{:.3g}") -> str:
    if isinstance(x, bool) or x is None:
        return str(x)
    if isinstance(x, (int, float)):
        return fmt.format(x)
    return str(x)


def _flatten(d: Any, prefix: str = "") -> list[tuple[str, Any]]:
    if isinstance(d, dict):
        out = []
        for k, v in d.items():
            out += _flatten(v, f"{prefix}.{k}" if prefix else str(k))
        return out
    return [(prefix, d)]


def _stats_html(result: PipelineResult) -> str:
    rows = [(step, f"{s.wall_time_s:.3f}", s.steps, s.rhs_evaluations, "yes" if s.success else "NO", s.message or "")
            for step, s in result.stats.items()]
    md = result.metadata
    settings = [("integrator", json.dumps(md.integrator)), ("derivative filter", json.dumps(md.derivative_filter)),
                ("pipeline wall time [s]", _num(md.wall_time_s, "{:.3f}")),
                ("requested duration [s]", _num(md.duration_s, "{:g}"))]
    return (_table(("step", "wall time [s]", "steps", "RHS evaluations", "reached the end", "message"), rows)
            + _table(("setting", "value"), settings))


def _figure_html(name: str, caption: str, drawn: dict[str, str | None]) -> str:
    if name not in drawn:
        return ""
    err = drawn[name]
    if err is not None:
        return f'<p class="missing">{_e(name)} not drawn: {_e(err)}</p>'
    return f'<figure><img src="{_e(name)}" alt="{_e(caption)}"><figcaption>{_e(caption)}</figcaption></figure>'


def _check_rows(checks: tuple[CheckResult, ...]) -> list[tuple[str, ...]]:
    def mark(c: CheckResult) -> str:
        return "pass" if c.passed else ("not checked" if c.passed is None else "FAIL")

    def val(x: float | None, unit: str) -> str:
        if x is None:
            return "-"
        if unit == "m":
            return f"{1e3 * x:.3g} mm"
        return f"{x:.3g} {unit}".strip()

    return [(c.name, mark(c), val(c.value, c.unit), val(c.threshold, c.unit), c.detail, c.setting) for c in checks]


_STATUS_WORD = {"ok": "OK", "failed": "FAILED", "implausible": "IMPLAUSIBLE"}
_DESIGN_WORD = {"feasible": "FEASIBLE", "infeasible": "INFEASIBLE", "not assessed": "NOT ASSESSED"}


def limits_sentence(verdicts: Verdicts, supply_voltage_v: float) -> str:
    """One sentence: which joints sit at the voltage (or current) limit and for how long, and the
    smallest margin with its binding limit."""
    at = [j for j in verdicts.joints if j.at_voltage_limit]
    parts = []
    if at:
        parts.append(f"At the {supply_voltage_v:g} V limit: " + ", ".join(
            f"{j.joint} {j.time_at_voltage_limit_pct:.1f} %" for j in at) + " of the time.")
    else:
        parts.append(f"No joint reaches the {supply_voltage_v:g} V limit.")
    if verdicts.joints:
        def rel(j):
            v = j.voltage_margin_v / supply_voltage_v
            if j.current_margin_a is not None and j.current_limit_a:
                v = min(v, j.current_margin_a / j.current_limit_a)
            return v

        worst = min(verdicts.joints, key=rel)
        margin = (f"{worst.voltage_margin_v:+.2f} V" if worst.binding == "voltage"
                  else f"{worst.current_margin_a:+.2f} A")
        parts.append(f"Smallest margin: {worst.joint}, {worst.binding} limit, {margin}"
                     + (" (the command is clipped)" if worst.binding == "voltage" and worst.voltage_margin_v < 0
                        else "") + ".")
    return " ".join(parts)


def verdict_lines(verdicts: Verdicts, supply_voltage_v: float) -> list[str]:
    """The verdict block as plain text lines (the console prints the same as the report's top).

    Parameters
    ----------
    verdicts : Verdicts
    supply_voltage_v : float
        Supply voltage [V].

    Returns
    -------
    list of str
    """
    lines = []
    if verdicts.status != "ok":
        lines.append(f"NOT A RESULT: simulation {_STATUS_WORD[verdicts.status]}")
        lines.append(f"  {verdicts.status_reason}")
    lines.append(f"design verdict: {_DESIGN_WORD[verdicts.design]}" +
                 ("" if verdicts.design != "not assessed" else f" ({verdicts.design_reason})"))
    if verdicts.design == "infeasible":
        lines.append(f"  {verdicts.design_reason}")
    lines.append(f"  {limits_sentence(verdicts, supply_voltage_v)}")
    for j in verdicts.joints:
        limit = (f"AT the {supply_voltage_v:g} V limit {j.time_at_voltage_limit_pct:5.1f} % of the time"
                 if j.at_voltage_limit else f"below the {supply_voltage_v:g} V limit")
        cur = (f"peak |I| {j.peak_current_a:5.1f} A of {j.current_limit_a:g} A" if j.current_limit_a is not None
               else f"peak |I| {j.peak_current_a:5.1f} A")
        margin = (f"{j.voltage_margin_v:+.2f} V" if j.binding == "voltage" else f"{j.current_margin_a:+.2f} A")
        lines.append(f"  {j.joint:8s} {limit:38s} | binding {j.binding}, margin {margin:>8s} (peak |U_cmd| "
                     f"{j.peak_voltage_cmd_v:5.1f} V) | {cur} | tracking RMS {j.rms_tracking_error_deg:4.1f} deg")
    solver = "every step integrated to the end" if verdicts.plausibility and verdicts.plausibility[0].passed \
        else "an integration stopped early"
    failed = [c.name for c in verdicts.plausibility if c.passed is False]
    lines.append(f"simulation status: {_STATUS_WORD[verdicts.status]} (solver: {solver}; plausibility checks "
                 + (f"failed: {', '.join(failed)})" if failed else "passed)"))
    return lines


def _verdict_html(verdicts: Verdicts | None, metrics: PipelineMetrics) -> str:
    if verdicts is None:
        return '<p class="note">No verdicts were supplied with this result.</p>'
    supply = metrics.supply_voltage_v
    parts = []
    if verdicts.status != "ok":
        parts.append(f'<div class="banner"><b>NOT A RESULT: simulation {_STATUS_WORD[verdicts.status]}</b>. '
                     f"{_e(verdicts.status_reason)}</div>")
    cls = verdicts.design.replace(" ", "-")
    why = _e(verdicts.design_reason) if verdicts.design != "feasible" else "Every design check passed."
    why += " " + _e(limits_sentence(verdicts, supply))
    parts.append(f'<div class="verdict {cls}"><span class="badge {cls}">design {_DESIGN_WORD[verdicts.design]}'
                 f"</span> {why}</div>")
    rows = []
    for j in verdicts.joints:
        cur = "-" if j.current_limit_a is None else f"{j.current_margin_a:+.2f} A"
        rows.append((j.joint, f"yes, {j.time_at_voltage_limit_pct:.1f} % of the time" if j.at_voltage_limit else "no",
                     f"{j.peak_voltage_cmd_v:.2f}", f"{j.voltage_margin_v:+.2f} V", f"{j.peak_current_a:.1f}", cur,
                     j.binding, f"{j.rms_tracking_error_deg:.2f}"))
    parts.append(_table(("joint", f"at the {supply:g} V limit", "peak |U_cmd| [V]",
                         "voltage margin (supply - peak |U_cmd|; negative: clipped)",
                         "peak |I| [A]", "current margin", "binding limit", "RMS tracking error [deg]"), rows,
                        "verdict-joints"))
    parts.append("<h3>Design checks</h3>" + _table(("check", "result", "value", "threshold", "detail", "setting"),
                                                    _check_rows(verdicts.design_checks), "checks"))
    st = verdicts.status
    parts.append(f'<h3>Simulation status <span class="badge {st}">{_STATUS_WORD[st]}</span></h3>')
    parts.append('<p class="note">Separate from the design verdict: did every integration reach the end (solver), '
                 "and is what it produced physically possible and numerically trustworthy?</p>")
    parts.append(_table(("check", "result", "value", "threshold", "detail", "setting"),
                        _check_rows(verdicts.plausibility), "checks"))
    return "\n".join(parts)


def _verification_html(verification: Verification | None) -> str:
    if verification is None or not (verification.residuals or verification.convergence):
        return '<p class="note">No verification residuals were supplied with this result.</p>'
    parts = []
    if verification.residuals:
        rows = [(k, _num(r.max_abs), _num(r.rms), _num(r.scale), _num(r.max_rel), r.unit)
                for k, r in verification.residuals.items()]
        parts.append(_table(("residual", "max |r|", "RMS r", "scale", "max |r| / scale", "unit"), rows))
        if verification.note:
            parts.append(f'<p class="note">{_e(verification.note)}</p>')
    c = verification.convergence
    if c is not None:
        rows = [("tolerances rtol / atol", f"{c.rtol[0]:.3g} / {c.atol[0]:.3g} -> {c.rtol[1]:.3g} / {c.atol[1]:.3g}"),
                ("status of the re-run", c.status_tight),
                ("max change of peak |U| [V]", _num(c.max_peak_voltage_change_v, "{:.4g}")),
                ("max change of peak GRF, elastic [BW]", _num(c.peak_grf_elastic_change_bw, "{:.4g}")),
                ("max change of peak GRF, stiff [BW]", _num(c.peak_grf_stiff_change_bw, "{:.4g}")),
                ("max change of RMS U [V]", _num(c.rms_voltage_change_v, "{:.4g}")),
                ("max change of time at the voltage limit [pct. points]",
                 _num(c.saturation_share_change_pct, "{:.4g}"))]
        rows += [(f"change of peak |U|, {k} [V]", _num(v, "{:.4g}")) for k, v in c.peak_voltage_change_v.items()]
        parts.append("<h3>Tolerance re-run</h3>" + _table(("item", "value"), rows))
    return "\n".join(parts)


def _index_html(result: PipelineResult, metrics: PipelineMetrics, verdicts: Verdicts | None,
                verification: Verification | None, drawn: dict[str, str | None], extra_html: str,
                files: list[str]) -> str:
    md = result.metadata
    status = verdicts.status if verdicts is not None else result.status
    design = verdicts.design if verdicts is not None else "not assessed"
    word = _STATUS_WORD.get(status, status.upper())
    title = f"{result.problem_name}: three-step pipeline report"
    el_end = float(result.elastic.time[-1]) if result.elastic.time.size else 0.0
    dcls = design.replace(" ", "-")
    parts = [(f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{_e(title)} '
              f"(design {_DESIGN_WORD[design]}, simulation {word})</title>"),
             f"<style>{_CSS}</style></head><body>",
             (f'<h1>{_e(result.problem_name)} <span class="badge {dcls}">design {_DESIGN_WORD[design]}</span> '
              f'<span class="badge {status}">simulation {word}</span></h1>'),
             f"<p>{_e(md.description)}</p>",
             ('<nav><a href="#verdict">verdict</a><a href="#summary">key figures</a>'
              '<a href="#reproduction">reproduction</a><a href="#figures">figures</a>'
              '<a href="#verification">verification</a><a href="#integrator">integrator</a>'
              '<a href="#files">files</a></nav>'),
             '<h2 id="verdict">Verdict</h2>', _verdict_html(verdicts, metrics)]
    if result.status != "ok":
        msgs = "".join(f"<li>{_e(m)}</li>" for m in md.messages) or "<li>(no message)</li>"
        parts.append(f'<div class="banner"><b>FAILED</b>: the pipeline did not integrate to the end. '
                     f"The elastic robot reached t = {el_end:.4f} s of {_e(md.duration_s)} s; "
                     f"figures and key figures cover the integrated part only and are not a result."
                     f"<ul>{msgs}</ul></div>")
    parts.append("<h2>Problem</h2>")
    parts.append(_table(("item", "value"), [
        ("problem", result.problem_name), ("motion", md.motion),
        ("actuated joints", ", ".join(md.actuated)), ("mass [kg]", _num(md.mass_kg, "{:.3f}")),
        ("supply voltage [V]", _num(md.supply_voltage_v, "{:g}")),
        ("duration requested / integrated [s]", f"{_num(md.duration_s, '{:g}')} / {el_end:.4f}"),
        ("overrides", " ".join(md.overrides) or "none"),
    ]))
    parts.append(f"<h3>Reference motion (provenance)</h3><pre>{_e(md.reference)}</pre>")

    parts.append('<h2 id="summary">Key figures</h2>')
    if status != "ok":
        parts.append('<p class="missing">Not a result: the simulation is '
                     f"{_e(word)}; the figures below only show what was simulated.</p>")
    parts.append('<p class="note">Elastic robot (step 3) unless stated; joint-side quantities are reflected '
                 "through the total ratio z = n_g n_p. BW = body weight "
                 f"({metrics.body_weight_n:.1f} N). Time at the voltage limit: share of the record with "
                 "|U_cmd| &ge; supply. GRF humps: local maxima with height and prominence &ge; "
                 f"{100 * metrics.definitions['hump_fraction_of_phase_peak']:.0f} % of their contact phase's "
                 "peak, one figure per contact phase in time order.</p>")
    if not metrics.motor_side_torque_available:
        parts.append('<p class="note">Motor-side torques need the total ratio and gear efficiency per joint '
                     "(<code>metadata.actuators</code>); this result does not carry them, so torques are "
                     "joint side.</p>")
    for tab in summary_table(metrics):
        parts.append(f"<h3>{_e(tab.title)}</h3>" + _table(tab.header, tab.rows))

    parts.append('<h2 id="reproduction">Reproduction of the paper</h2>')
    parts.append('<div id="reproduction-body">' + (extra_html if extra_html.strip() else
                 '<p class="note">No reproduction table was supplied with this report.</p>') + "</div>")

    parts.append('<h2 id="figures">Figures</h2>')
    parts.append(_figure_html("fig5.png", "Fig. 5 style: GRF; per joint group the angles (q_d, q_el, θ, θ_c) and "
                                          "torques / voltage (τ_st, τ_el, τ_m, U with the supply limit).", drawn))
    parts.append(_figure_html("grf.png", "Vertical ground reaction force per foot [body weights].", drawn))
    for g in _groups(result):
        parts.append(f"<h3>{_e(g.capitalize())}</h3>")
        parts.append(_figure_html(f"angles_{g}.png", f"{g}: desired, joint, motor and computed motor angles [deg].",
                                  drawn))
        parts.append(_figure_html(f"torque_voltage_{g}.png", f"{g}: torques [N m] and voltage [V]; shaded: "
                                                               "commanded voltage at the supply limit.", drawn))
    parts.append("<h3>Stick figure</h3>")
    parts.append(_figure_html("filmstrip.png", "Snapshots over one cycle.", drawn))
    parts.append(_figure_html("animation.gif", "Animation, real time (stiff and elastic robot).", drawn))
    parts.append(_figure_html("animation_0.25x.gif", "Animation, 0.25x real time.", drawn))

    parts.append('<h2 id="verification">Verification</h2>')
    parts.append(_verification_html(verification))
    parts.append('<h2 id="integrator">Integrator</h2>')
    parts.append(_stats_html(result))
    parts.append('<h2 id="files">Files</h2><ul>'
                 + "".join(f'<li><a href="{_e(f)}">{_e(f)}</a></li>' for f in files) + "</ul>")
    parts.append("</body></html>")
    return "\n".join(parts)


# ------------------------------------------------------------------------------------------ writer


#: Joint groups with their own figures, in this order (as :data:`biped_ocp.report.figures.GROUPS`;
#: matplotlib is imported only when a report is drawn, just before the workers are forked).
_FIGURE_GROUPS = ("hip", "knee", "ankle")


def _groups(result: PipelineResult) -> tuple[str, ...]:
    present = set(result.metadata.groups)
    return tuple(g for g in _FIGURE_GROUPS if g in present)


def _tasks(result: PipelineResult, animation: bool) -> list[tuple[str, tuple[str, ...]]]:
    """(task, files it writes), the costliest first (they are handed to the workers in this order)."""
    tasks: list[tuple[str, tuple[str, ...]]] = []
    if animation:
        tasks.append(("animation", ("animation_0.25x.gif", "animation.gif")))
    tasks.append(("fig5", ("fig5.png",)))
    for g in _groups(result):
        tasks.append((f"torque_voltage:{g}", (f"torque_voltage_{g}.png",)))
    tasks.append(("timeseries", tuple(f"timeseries_{s}.{e}" for s in ("stiff", "computed", "elastic", "reference")
                                      for e in ("csv", "npz"))))
    tasks.append(("grf", ("grf.png",)))
    for g in _groups(result):
        tasks.append((f"angles:{g}", (f"angles_{g}.png",)))
    tasks.append(("filmstrip", ("filmstrip.png",)))
    return tasks


def _run_task(result: PipelineResult, folder: Path, task: str) -> None:
    from biped_ocp.report import figures, stick  # matplotlib: in the worker that draws

    kind, _, group = task.partition(":")
    if kind == "animation":
        stick.stick_animations(result, {folder / "animation.gif": 1.0, folder / "animation_0.25x.gif": 0.25})
    elif kind == "fig5":
        figures.fig5_figure(result, folder / "fig5.png")
    elif kind == "grf":
        figures.grf_figure(result, folder / "grf.png")
    elif kind == "angles":
        figures.angle_figure(result, group, folder / f"angles_{group}.png")
    elif kind == "torque_voltage":
        figures.torque_voltage_figure(result, group, folder / f"torque_voltage_{group}.png")
    elif kind == "filmstrip":
        stick.filmstrip_figure(result, folder / "filmstrip.png")
    elif kind == "timeseries":
        for step, traj in (("stiff", result.stiff), ("computed", result.computed), ("elastic", result.elastic),
                           ("reference", result.reference)):
            write_timeseries_csv(traj, folder / f"timeseries_{step}.csv")
            traj.save_npz(folder / f"timeseries_{step}.npz")  # lossless, for reloading with Trajectory.load_npz
    else:  # pragma: no cover - the task list is built above
        raise ValueError(task)


#: The result and folder of the report being written, inherited by the forked workers.
_JOB: dict[str, Any] = {}


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the parent handles it and ends the workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _background(name: str) -> tuple[bool, Any]:
    """Run one of the caller's background jobs in a worker: (True, value) or (False, error text)."""
    try:
        return True, _JOB["background"][name]()
    except Exception as exc:  # noqa: BLE001 - returned to the parent, which raises it
        return False, f"{type(exc).__name__}: {exc}"


def _worker(task: str) -> str | None:
    """Run one task in a worker; returns None or the error (``Type: message``)."""
    try:
        _run_task(_JOB["result"], _JOB["folder"], task)
        return None
    except Exception as exc:  # noqa: BLE001 - returned to the parent, which decides
        return f"{type(exc).__name__}: {exc}"


def _n_workers(requested: int | None) -> int:
    if requested is not None:
        return max(0, requested)
    if os.environ.get("BIPED_OCP_REPORT_WORKERS"):
        return max(0, int(os.environ["BIPED_OCP_REPORT_WORKERS"]))
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return cpus if cpus > 1 and "fork" in multiprocessing.get_all_start_methods() else 0


class ReportWriter:
    """Writes a pipeline report: figures and time series start at once (worker processes), the page
    when :meth:`finish` is given the verdicts.

    Use as a context manager, or call :meth:`abort` on every path that does not reach :meth:`finish`::

        with ReportWriter(result, out_dir, animation=True) as writer:
            verification = ...                      # runs while the figures are drawn
            writer.finish(verification, verdicts)

    Parameters
    ----------
    result : PipelineResult
    out_dir : Path
        Report folder; only the report's own files in it are replaced (see :func:`is_own_file`).
    animation : bool
        Also write the stick-figure GIFs.
    workers : int, optional
        Worker processes (default: one per CPU available to this process, 0 on a single CPU or
        where ``fork`` is not available; the environment variable ``BIPED_OCP_REPORT_WORKERS``
        overrides). 0 draws everything in this process inside :meth:`finish`.
    background : dict of str -> callable, optional
        The caller's own jobs (e.g. the tolerance re-run) to run in the same workers before the
        figures; fetch each value with :meth:`background_result`. The callables are not pickled
        (the workers are forked), their return values are.
    """

    def __init__(self, result: PipelineResult, out_dir: str | Path, animation: bool = True,
                 workers: int | None = None, background: dict[str, Callable[[], Any]] | None = None):
        self.result = result
        self.out_dir = Path(out_dir)
        self.animation = animation
        self.out_dir.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.", suffix=".partial", dir=self.out_dir.parent))
        os.chmod(self.tmp, 0o755)
        self._tasks = _tasks(result, animation)
        self._pool = None
        self._pending: dict[str, Any] = {}
        self._background = dict(background or {})
        self._bg_pending: dict[str, Any] = {}
        self._done = False
        n = min(_n_workers(workers), len(self._tasks) + len(self._background))
        if n > 0:
            from biped_ocp.report import figures, stick  # noqa: F401 - imported once here, not in every worker

            _JOB.update(result=result, folder=self.tmp, background=self._background)
            try:
                self._pool = multiprocessing.get_context("fork").Pool(n, initializer=_worker_init)
                self._bg_pending = {name: self._pool.apply_async(_background, (name,)) for name in self._background}
                self._pending = {task: self._pool.apply_async(_worker, (task,)) for task, _ in self._tasks}
            except BaseException:
                self.abort()
                raise

    def __enter__(self) -> ReportWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self._done:
            self.abort()

    def abort(self) -> None:
        """Stop the workers and remove the temporary folder (the previous report stays as it was)."""
        self._done = True
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
        _JOB.clear()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def background_result(self, name: str) -> Any:
        """The value of the background job ``name`` (waits for it; runs it here without workers).

        Raises
        ------
        RuntimeError
            If the job raised (its type and message are in the text).
        """
        if name in self._bg_pending:
            ok, value = self._bg_pending.pop(name).get()
            if not ok:
                raise RuntimeError(f"background job {name} failed: {value}")
            return value
        return self._background[name]()

    def _collect(self) -> dict[str, str | None]:
        """Wait for every task; returns file -> None (drawn) or the reason it is missing."""
        outcome: dict[str, str | None] = {}
        for task, names in progress.track(self._tasks, "figures and time series"):
            if task in self._pending:
                err = self._pending[task].get()
            else:
                err = None
                try:
                    _run_task(self.result, self.tmp, task)
                except Exception as exc:  # noqa: BLE001 - decided below
                    err = f"{type(exc).__name__}: {exc}"
            if err is not None and self.result.success:
                raise RuntimeError(f"drawing {task} failed: {err}")
            for name in names:
                outcome[name] = err
                if err is not None:
                    (self.tmp / name).unlink(missing_ok=True)
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None
        _JOB.clear()
        return outcome

    def finish(self, verification: Verification | None = None, verdicts: Verdicts | None = None,
               metrics: PipelineMetrics | None = None, extra_html: str = "") -> Path:
        """Wait for the figures, write summary.json and index.html, and install the report.

        Parameters
        ----------
        verification : Verification, optional
        verdicts : Verdicts, optional
            The two verdicts (:func:`biped_ocp.verify.plausibility.assess`).
        metrics : PipelineMetrics, optional
            Default: computed from the result.
        extra_html : str
            HTML fragment for the "Reproduction of the paper" section (trusted, not escaped).

        Returns
        -------
        Path
            ``out_dir``.
        """
        try:
            result = self.result
            metrics = metrics or pipeline_metrics(result, verification)
            if (self.out_dir / "sensitivity" / "index.html").is_file():  # written by `biped-ocp sensitivity`
                extra_html += ('<p>How these verdicts depend on the derivative filter and the hopping turnaround: '
                               '<a href="sensitivity/index.html">sensitivity study</a>.</p>')
            drawn = self._collect()
            with progress.stage("writing summary.json and index.html"):
                files = sorted(n for n, err in drawn.items() if err is None and n.startswith("timeseries_"))
                files += [n for n, err in drawn.items() if err is None and not n.startswith("timeseries_")]
                summary = {
                    "format": SUMMARY_FORMAT,
                    "problem": result.problem_name,
                    "status": verdicts.status if verdicts is not None else result.status,
                    "design": verdicts.design if verdicts is not None else "not assessed",
                    "solver_status": result.status,
                    "verdicts": verdicts,
                    "messages": list(result.metadata.messages),
                    "overrides": list(result.metadata.overrides),
                    "metrics": metrics,
                    "stats": {k: asdict(v) for k, v in result.stats.items()},
                    "metadata": result.metadata,
                    "figures_not_drawn": {k: v for k, v in drawn.items() if v is not None},
                }
                files.insert(0, "summary.json")
                write_json(self.tmp / "summary.json", summary)
                (self.tmp / "index.html").write_text(
                    _index_html(result, metrics, verdicts, verification, drawn, extra_html, files), encoding="utf-8")
                _install(self.tmp, self.out_dir)
            self._done = True
        except BaseException:
            self.abort()
            raise
        return self.out_dir


def _install(tmp: Path, out_dir: Path) -> None:
    """Move the finished files of ``tmp`` into ``out_dir``, replacing only the report's own files.

    SIGINT and SIGTERM are held back during the renames (delivered right after), so an interrupt
    leaves either the previous report or the new one, never a mix.
    """
    blocked = {signal.SIGINT, signal.SIGTERM}
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
    try:
        if not out_dir.exists():
            tmp.rename(out_dir)
            return
        new = {p.name for p in tmp.iterdir()}
        for name in sorted(new, key=lambda n: n == "index.html"):  # the page last
            os.replace(tmp / name, out_dir / name)
        for p in out_dir.iterdir():
            if p.is_file() and is_own_file(p.name) and p.name not in new:
                p.unlink()  # e.g. the animation of an earlier run with animation
        shutil.rmtree(tmp, ignore_errors=True)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)


def write_pipeline_report(result: PipelineResult, out_dir: Path, verification: Verification | None = None,
                          animation: bool = True, extra_html: str = "", verdicts: Verdicts | None = None,
                          workers: int | None = None) -> Path:
    """Write the report folder of a pipeline result (see the module docstring).

    Parameters
    ----------
    result : PipelineResult
        Output of :func:`biped_ocp.pipeline.run.run_pipeline` (ok or failed).
    out_dir : Path
        Report folder, e.g. ``reports/<problem file stem>``; only the report's own files are replaced.
    verification : Verification or dict, optional
        Residuals and the tolerance re-run (a dict of :func:`biped_ocp.verify.verify_pipeline` is converted).
    animation : bool
        Also write the stick-figure GIFs (real time and 0.25x).
    extra_html : str
        HTML fragment inserted in the page's "Reproduction of the paper" section (trusted, not escaped).
    verdicts : Verdicts, optional
        The two verdicts; without them the page says so and summary.json's design is "not assessed".
    workers : int, optional
        See :class:`ReportWriter`.

    Returns
    -------
    Path
        ``out_dir``.
    """
    if verification is not None and not isinstance(verification, Verification):
        verification = Verification.from_dict(verification)
    with ReportWriter(result, out_dir, animation=animation, workers=workers) as writer:
        return writer.finish(verification, verdicts, extra_html=extra_html)
