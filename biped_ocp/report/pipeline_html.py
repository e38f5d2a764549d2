"""The pipeline report's HTML page: the verdict block first, then figures, metrics, verification."""

from __future__ import annotations

import html
import json
from typing import Any

from biped_ocp.metrics import PipelineMetrics, summary_table
from biped_ocp.report import page
from biped_ocp.results import (
    CheckResult,
    PipelineResult,
    Verdicts,
    Verification,
    margin_text,
)

#: Joint groups with their own figures, in this order (as :data:`biped_ocp.report.figures.GROUPS`;
#: matplotlib is imported only when a report is drawn, just before the workers are forked).
_FIGURE_GROUPS = ("hip", "knee", "ankle")


def _groups(result: PipelineResult) -> tuple[str, ...]:
    present = set(result.metadata.groups)
    return tuple(g for g in _FIGURE_GROUPS if g in present)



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
                *((f"of which {part} [s]", _num(result.timing()[key], "{:.3f}")) for key, part in
                  (("compiling", "compiling C code (simulators not in the compile cache)"),
                   ("integrating", "integrating (every step above)"),
                   ("rest", "other work (models, filters, kinematics)"))),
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
_DESIGN_WORD = {"feasible": "FEASIBLE", "infeasible": "INFEASIBLE", "not rated": "NOT RATED",
                "not assessed": "NOT ASSESSED"}


def limits_sentence(verdicts: Verdicts, supply_voltage_v: float) -> str:
    """One sentence: which joints sit at the voltage (or current) limit and for how long, and the
    design's margin with its binding limit (:mod:`biped_ocp.limits`; without it the smallest voltage
    or current margin)."""
    at = [j for j in verdicts.joints if j.at_voltage_limit]
    parts = []
    if at:
        parts.append(f"At the {supply_voltage_v:g} V limit: " + ", ".join(
            f"{j.joint} {j.time_at_voltage_limit_pct:.1f} %" for j in at) + " of the time.")
    else:
        parts.append(f"No joint reaches the {supply_voltage_v:g} V limit.")
    lim = verdicts.limits
    if lim is not None and lim.status != "not assessed":
        parts.append(f"Margin {margin_text(lim.margin)} (1 - the largest utilization), binding {lim.binding}; "
                     f"{len(lim.not_rated)} limit(s) not rated.")
    elif verdicts.joints:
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
    if verdicts.design in ("infeasible", "not rated"):
        lines.append(f"  {verdicts.design_reason}")
    lines.append(f"  {limits_sentence(verdicts, supply_voltage_v)}")
    for j in verdicts.joints:
        limit = (f"AT the {supply_voltage_v:g} V limit {j.time_at_voltage_limit_pct:5.1f} % of the time"
                 if j.at_voltage_limit else f"below the {supply_voltage_v:g} V limit")
        cur = (f"peak |I| {j.peak_current_a:5.1f} A of {j.current_limit_a:g} A" if j.current_limit_a is not None
               else f"peak |I| {j.peak_current_a:5.1f} A")
        if j.binding == "current" and j.current_margin_a is not None:
            margin = f"current margin {j.current_margin_a:+.2f} A"
        else:
            margin = f"voltage margin {j.voltage_margin_v:+.2f} V"
        lines.append(f"  {j.joint:8s} {limit:38s} | binding {j.binding}, {margin} (peak |U_cmd| "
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
    why = _e(verdicts.design_reason) if verdicts.design != "feasible" else "Every limit holds."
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
    parts.append("<h3>Limits and design checks</h3>" + _table(("limit", "result", "demand", "rating", "detail",
                                                                "rating source"),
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
    level = "good" if status == "ok" and design == "feasible" else (
        "neutral" if status == "ok" and design in ("not rated", "not assessed") else "bad")
    parts = [page.head(f"{title} (design {_DESIGN_WORD[design]}, simulation {word})"),
             page.banner(title, level, _banner_headline(verdicts, status, design, word),
                         limits_sentence(verdicts, md.supply_voltage_v) if verdicts is not None else "",
                         ((dcls, f"design {_DESIGN_WORD[design]}"), (status, f"simulation {word}"))),
             f"<p>{_e(md.description)}</p>",
             ('<nav><a href="#verdict">verdict</a><a href="#summary">key figures</a>'
              '<a href="#reproduction">reproduction</a><a href="#figures">figures</a>'
              '<a href="#verification">verification</a><a href="#integrator">integrator</a>'
              '<a href="#files">files</a></nav>'),
             '<h2 id="verdict">Verdict</h2>', _verdict_html(verdicts, metrics)]
    if result.status != "ok":
        parts.append(_failure_html(result, el_end))
    parts += _problem_html(result, el_end)
    parts += _key_figures_html(metrics, status, word)

    parts.append('<h2 id="reproduction">Reproduction of the paper</h2>')
    parts.append('<div id="reproduction-body">' + (extra_html if extra_html.strip() else
                 '<p class="note">No reproduction table was supplied with this report.</p>') + "</div>")
    parts += _figures_section_html(result, drawn)
    parts.append('<h2 id="verification">Verification</h2>')
    parts.append(_verification_html(verification))
    parts.append('<h2 id="integrator">Integrator</h2>')
    parts.append(_stats_html(result))
    parts.append('<h2 id="files">Files</h2><ul>'
                 + "".join(f'<li><a href="{_e(f)}">{_e(f)}</a></li>' for f in files) + "</ul>")
    parts.append(page.FOOT)
    return page.finish("\n".join(parts))


def _failure_html(result: PipelineResult, el_end: float) -> str:
    """The banner of a pipeline that did not integrate to the end (``el_end``: where it stopped, s)."""
    md = result.metadata
    msgs = "".join(f"<li>{_e(m)}</li>" for m in md.messages) or "<li>(no message)</li>"
    return (f'<div class="banner"><b>FAILED</b>: the pipeline did not integrate to the end. '
            f"The elastic robot reached t = {el_end:.4f} s of {_e(md.duration_s)} s; "
            f"figures and key figures cover the integrated part only and are not a result."
            f"<ul>{msgs}</ul></div>")


def _problem_html(result: PipelineResult, el_end: float) -> list[str]:
    """The problem section: what was run, and the reference motion's provenance."""
    md = result.metadata
    return ["<h2>Problem</h2>", _table(("item", "value"), [
        ("problem", result.problem_name), ("motion", md.motion),
        ("actuated joints", ", ".join(md.actuated)), ("mass [kg]", _num(md.mass_kg, "{:.3f}")),
        ("supply voltage [V]", _num(md.supply_voltage_v, "{:g}")),
        ("duration requested / integrated [s]", f"{_num(md.duration_s, '{:g}')} / {el_end:.4f}"),
        ("overrides", " ".join(md.overrides) or "none"),
    ]), f"<h3>Reference motion (provenance)</h3><pre>{_e(md.reference)}</pre>"]


def _key_figures_html(metrics: PipelineMetrics, status: str, word: str) -> list[str]:
    """The key-figures section: its notes and the summary tables."""
    parts = ['<h2 id="summary">Key figures</h2>']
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
    return parts


def _figures_section_html(result: PipelineResult, drawn: dict[str, str | None]) -> list[str]:
    """The figures section: Fig. 5, the GRF, per joint group its angles and torques, the stick figures."""
    parts = ['<h2 id="figures">Figures</h2>']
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
    return parts


def _banner_headline(verdicts: Verdicts | None, status: str, design: str, word: str) -> str:
    """The banner's sentence: the design verdict and why, or why the simulation is not a result."""
    if verdicts is None:
        return "No verdicts were supplied with this result."
    if status != "ok":
        return f"Not a result: the simulation is {word}. {verdicts.status_reason}"
    return verdicts.design_reason if design != "feasible" else "Every limit holds."


