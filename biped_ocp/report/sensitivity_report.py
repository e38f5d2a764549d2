"""Sensitivity of the paper's Sec. V verdicts to the choices the paper does not give.

The study (``biped-ocp sensitivity``, :func:`biped_ocp.api.sensitivity`) runs the pipeline once
with the problem as written and then once per value of each axis, one axis at a time around the
problem's values: the derivative-filter cut-off (step 2) and, for hopping, the turnaround of the
reference profile. This module turns each run into plain figures (:func:`summarize_run`, from
:func:`biped_ocp.metrics.pipeline_metrics` and :func:`biped_ocp.reproduction.reproduction_rows`:
nothing is recomputed here) and writes the folder ``reports/<problem>/sensitivity/``:

    index.html        per axis: the verdict of every Sec. V statement against the axis value,
                      and the figures behind them (per joint group: time at the voltage limit,
                      peak command voltage, RMS tracking error; peak GRF; wall time)
    sensitivity.csv   one line per run, the same figures and verdicts
    summary.json      the study as data (format tag :data:`SUMMARY_FORMAT`)

Only these three files are this report's own; the folder is the study's alone, so the pipeline,
sizing, comparison and OCP reports next to it are never touched. Files are written to a staging
folder next to it first and moved in when complete (:class:`~biped_ocp.report.staging.StagedReport`).

Per joint group the figures are the worse of the two legs (largest time at the limit, peak
voltage and tracking error), so one asymmetric leg in running is not hidden.
"""

from __future__ import annotations

import csv
import html
from dataclasses import dataclass, field, replace
from pathlib import Path

from biped_ocp.metrics import PipelineMetrics
from biped_ocp.report import page
from biped_ocp.report.staging import StagedReport
from biped_ocp.reproduction import Row, reproduction_rows, row_label, row_verdict
from biped_ocp.results import PipelineResult, Verdicts, write_json

#: Format tag written into summary.json.
SUMMARY_FORMAT = "biped_ocp.sensitivity_report/1"
#: Files this report owns inside its folder.
OWN_FILES = ("index.html", "sensitivity.csv", "summary.json")
#: Joint groups of the table, in this order.
GROUPS = ("hip", "knee", "ankle")

#: Axis name -> (problem key, unit shown, factor from the problem's SI value to the unit shown).
AXES: dict[str, tuple[str, str, float]] = {
    "cutoff": ("pipeline.derivative_filter.cutoff_hz", "Hz", 1.0),
    "turnaround": ("reference.turnaround_s", "ms", 1e3),
}
#: Readable axis names.
AXIS_TITLES = {"problem": "problem as written", "cutoff": "derivative-filter cut-off",
               "turnaround": "turnaround of the hopping profile"}


@dataclass(frozen=True)
class JointFigures:
    """Step-3 figures of one joint group (worse leg).

    Attributes
    ----------
    time_at_voltage_limit_pct : float
        Share of the record with |U_cmd| >= supply [%].
    peak_abs_voltage_cmd_v : float
        Peak |U_cmd| before clipping [V].
    rms_tracking_error_q_deg : float
        RMS(q_el - q_d) [deg].
    """

    time_at_voltage_limit_pct: float
    peak_abs_voltage_cmd_v: float
    rms_tracking_error_q_deg: float


@dataclass(frozen=True)
class StatementVerdict:
    """One Sec. V statement of one run.

    Attributes
    ----------
    statement : str
    verdict : str
        ``agrees``, ``differs``, ``n/a`` or ``not comparable`` (as in the reproduction table).
    label : str
        How the problem reproduces it (by construction, with a tuned choice, as an outcome).
    measured : str
        The figure behind the verdict.
    """

    statement: str
    verdict: str
    label: str
    measured: str


@dataclass(frozen=True)
class SensitivityRun:
    """One pipeline run of the study.

    Attributes
    ----------
    axis : str
        ``problem`` (as written), ``cutoff`` or ``turnaround``.
    value : float
        Axis value in the unit of :data:`AXES` (Hz, ms); for ``problem`` the cut-off [Hz].
    overrides : tuple of str
        The overrides of this run on top of the study's (``key=value``).
    status : str
        Simulation status (ok / failed / implausible).
    status_reason : str
    design : str
        Design verdict (feasible / infeasible).
    joints : dict of str -> JointFigures
        Per joint group.
    peak_grf_stiff_bw, peak_grf_elastic_bw : float
        Peak vertical GRF over the feet [body weights].
    statements : tuple of StatementVerdict
    wall_time_s : float
        Wall time of the run [s], model build and compilation included.
    """

    axis: str
    value: float
    overrides: tuple[str, ...]
    status: str
    status_reason: str
    design: str
    joints: dict[str, JointFigures]
    peak_grf_stiff_bw: float
    peak_grf_elastic_bw: float
    statements: tuple[StatementVerdict, ...]
    wall_time_s: float


@dataclass(frozen=True)
class SensitivityStudy:
    """A whole study: the problem's own run and one run per axis value.

    Attributes
    ----------
    problem : str
    motion : str
    supply_voltage_v : float
    base : dict of str -> float
        The problem's value of each axis (unit of :data:`AXES`).
    overrides : tuple of str
        Overrides of the study (applied to every run).
    runs : tuple of SensitivityRun
        The problem's run first.
    notes : tuple of str
        Settings of the study (duration, convergence re-run), what a run costs.
    """

    problem: str
    motion: str
    supply_voltage_v: float
    base: dict[str, float]
    overrides: tuple[str, ...]
    runs: tuple[SensitivityRun, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)

    def axis_runs(self, axis: str) -> list[SensitivityRun]:
        """The runs along ``axis`` sorted by value, the problem's own run included at its value."""
        runs = [r for r in self.runs if r.axis == axis]
        own = self.runs[0] if self.runs and self.runs[0].axis == "problem" else None
        if own is not None and axis in self.base and all(r.value != self.base[axis] for r in runs):
            runs.append(replace(own, axis=axis, value=self.base[axis]))
        return sorted(runs, key=lambda r: r.value)

    def dependence(self, axis: str) -> dict[str, str]:
        """Per statement: ``same`` when every comparable run along ``axis`` gives one verdict, else the
        values where it agrees (e.g. ``agrees at 10, 20 Hz``)."""
        runs = self.axis_runs(axis)
        unit = AXES[axis][1]
        out = {}
        for k, s in enumerate(runs[0].statements if runs else ()):
            verdicts = [(r.value, r.statements[k].verdict) for r in runs if r.statements[k].verdict != "not comparable"]
            missing = [f"{r.value:g}" for r in runs if r.statements[k].verdict == "not comparable"]
            suffix = f"; not comparable at {', '.join(missing)} {unit}" if missing else ""
            kinds = {v for _, v in verdicts}
            if not kinds:
                out[s.statement] = "not comparable"
            elif len(kinds) == 1:
                out[s.statement] = f"same ({next(iter(kinds))})" + suffix
            else:
                agree = [f"{x:g}" for x, v in verdicts if v == "agrees"]
                out[s.statement] = (f"agrees at {', '.join(agree)} {unit}" if agree else
                                    "varies: " + ", ".join(f"{x:g} {unit} {v}" for x, v in verdicts)) + suffix
        return out


def _worse(metrics: PipelineMetrics, group: str) -> JointFigures | None:
    joints = [j for j in metrics.joints.values() if j.group == group]
    if not joints:
        return None
    return JointFigures(time_at_voltage_limit_pct=max(j.time_at_voltage_limit_pct for j in joints),
                        peak_abs_voltage_cmd_v=max(j.peak_abs_voltage_cmd_v for j in joints),
                        rms_tracking_error_q_deg=max(j.rms_tracking_error_q_deg for j in joints))


def summarize_run(axis: str, value: float, overrides: tuple[str, ...], result: PipelineResult,
                  metrics: PipelineMetrics, verdicts: Verdicts, wall_time_s: float,
                  rows: list[Row] | None = None) -> SensitivityRun:
    """The figures and Sec. V verdicts of one run (from the metrics and the reproduction rows).

    Parameters
    ----------
    axis : str
        ``problem``, ``cutoff`` or ``turnaround``.
    value : float
        Axis value (Hz, ms).
    overrides : tuple of str
    result : PipelineResult
    metrics : PipelineMetrics
    verdicts : Verdicts
    wall_time_s : float
        [s]
    rows : list of Row, optional
        Default :func:`biped_ocp.reproduction.reproduction_rows` of the run.
    """
    rows = rows if rows is not None else reproduction_rows(result, metrics, verdicts)
    joints = {g: f for g in GROUPS if (f := _worse(metrics, g)) is not None}
    feet = metrics.feet.values()
    return SensitivityRun(
        axis=axis, value=float(value), overrides=tuple(overrides), status=verdicts.status,
        status_reason=verdicts.status_reason or "", design=verdicts.design, joints=joints,
        peak_grf_stiff_bw=max((f.stiff.peak_grf_z_bw or 0.0) for f in feet) if feet else 0.0,
        peak_grf_elastic_bw=max((f.elastic.peak_grf_z_bw or 0.0) for f in feet) if feet else 0.0,
        statements=tuple(StatementVerdict(r.statement, row_verdict(r), row_label(r), r.measured) for r in rows),
        wall_time_s=float(wall_time_s))


# ------------------------------------------------------------------------------------------ output

def _e(x: object) -> str:
    return html.escape(str(x))


def _value(axis: str, value: float) -> str:
    return f"{value:g} {AXES[axis][1]}" if axis in AXES else f"{value:g}"


def _run_title(study: SensitivityStudy, run: SensitivityRun) -> str:
    if run.axis == "problem":
        return "problem as written (" + ", ".join(f"{_value(a, v)}" for a, v in study.base.items()) + ")"
    return f"{AXIS_TITLES[run.axis]} {_value(run.axis, run.value)}"


def _axis_html(study: SensitivityStudy, axis: str) -> str:
    runs = study.axis_runs(axis)
    if not runs:
        return ""
    base = study.base.get(axis)
    heads = "".join(f"<th>{_e(_value(axis, r.value))}{' (problem)' if r.value == base else ''}</th>" for r in runs)
    dep = study.dependence(axis)
    parts = [f'<h2 id="{axis}">Verdicts against the {_e(AXIS_TITLES[axis])}</h2>',
             f"<table><tr><th>Sec. V statement</th><th>reproduced how (problem as written)</th>{heads}"
             "<th>along this axis</th></tr>"]
    for k, s in enumerate(runs[0].statements):
        cells = "".join(f'<td class="{r.statements[k].verdict.replace(" ", "").replace("/", "")}" '
                        f'title="{_e(r.statements[k].measured)}">{_e(r.statements[k].verdict)}</td>' for r in runs)
        parts.append(f"<tr><td>{_e(s.statement)}</td><td>{_e(study.runs[0].statements[k].label)}</td>{cells}"
                     f"<td>{_e(dep.get(s.statement, ''))}</td></tr>")
    parts.append("</table>")
    parts.append(_figures_table(study, runs, axis))
    return "\n".join(parts)


def _figures_table(study: SensitivityStudy, runs: list[SensitivityRun], axis: str) -> str:
    groups = [g for g in GROUPS if any(g in r.joints for r in runs)]
    head = ["value", "status"]
    for g in groups:
        head += [f"{g}: time at limit [%]", f"{g}: peak |U_cmd| [V]", f"{g}: RMS error [deg]"]
    head += ["peak GRF stiff [BW]", "peak GRF elastic [BW]", "wall time [s]"]
    body = []
    for r in runs:
        cells = [_value(axis, r.value), r.status]
        for g in groups:
            j = r.joints.get(g)
            cells += ([f"{j.time_at_voltage_limit_pct:.1f}", f"{j.peak_abs_voltage_cmd_v:.1f}",
                       f"{j.rms_tracking_error_q_deg:.2f}"] if j else ["-"] * 3)
        cells += [f"{r.peak_grf_stiff_bw:.2f}", f"{r.peak_grf_elastic_bw:.2f}", f"{r.wall_time_s:.1f}"]
        body.append("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in cells) + "</tr>")
    reasons = "".join(f"<li>{_e(_value(axis, r.value))}: {_e(r.status)}: {_e(r.status_reason)}</li>"
                      for r in runs if r.status != "ok")
    return ("<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>" + "".join(body) + "</table>"
            + (f'<p class="note">Not a result (its verdicts are "not comparable"):</p><ul>{reasons}</ul>'
               if reasons else ""))


def sensitivity_html(study: SensitivityStudy) -> str:
    """The study's page."""
    title = f"{study.problem}: sensitivity of the Sec. V verdicts"
    own = study.runs[0] if study.runs else None
    parts = [page.head(title), _banner(study, title),
             "<p>The paper does not give its derivative filter or its hopping profile; the problem file chooses "
             "them. Each table sets the verdict of every Sec. V statement (as in the pipeline report's "
             "reproduction table: agrees / differs / n/a / not comparable) against one choice, the others held at "
             "the problem's values. Hover a verdict for its figure. Per joint group the figures are the worse "
             "leg's.</p>",
             "<ul>" + "".join(f"<li>{_e(n)}</li>" for n in study.notes) + "</ul>"]
    if study.overrides:
        parts.append(f"<p>Overrides of every run: <code>{_e(' '.join(study.overrides))}</code></p>")
    if own is not None:
        parts.append("<h2>Problem as written</h2><table><tr><th>Sec. V statement</th><th>reproduced how</th>"
                     "<th>verdict</th><th>measured</th></tr>"
                     + "".join(f'<tr><td>{_e(s.statement)}</td><td>{_e(s.label)}</td><td class="'
                               f'{s.verdict.replace(" ", "").replace("/", "")}">{_e(s.verdict)}</td>'
                               f"<td>{_e(s.measured)}</td></tr>" for s in own.statements) + "</table>")
    for axis in AXES:
        parts.append(_axis_html(study, axis))
    parts.append("<p>Files: " + ", ".join(f'<a href="{f}">{f}</a>' for f in OWN_FILES[1:]) + "</p>" + page.FOOT)
    return page.finish("\n".join(parts))


def _banner(study: SensitivityStudy, title: str) -> str:
    """The verdict banner: the runs that are results, and how many Sec. V verdicts hold on every one of them."""
    ok = [r for r in study.runs if r.status == "ok"]
    own = study.runs[0] if study.runs else None
    if own is None:
        return page.banner(title, "neutral", "No run.")
    steady = [k for k, s in enumerate(own.statements) if len({r.statements[k].verdict for r in ok}) == 1]
    level = "bad" if len(ok) < len(study.runs) else ("good" if len(steady) == len(own.statements) else "mixed")
    head = (f"{len(ok)} of {len(study.runs)} runs are results; {len(steady)} of {len(own.statements)} Sec. V verdicts "
            "stay the same on every one")
    detail = (f"The problem as written: simulation {own.status}, design {own.design}; "
              + ", ".join(f"S{k + 1} {s.verdict}" for k, s in enumerate(own.statements)) + ".")
    return page.banner(title, level, head, detail)


def _csv_rows(study: SensitivityStudy) -> tuple[list[str], list[list[object]]]:
    statements = [s.statement for s in study.runs[0].statements] if study.runs else []
    head = ["axis", "value", "unit", "overrides", "status", "status_reason", "design"]
    for g in GROUPS:
        head += [f"{g}_time_at_voltage_limit_pct", f"{g}_peak_abs_voltage_cmd_v", f"{g}_rms_tracking_error_q_deg"]
    head += ["peak_grf_stiff_bw", "peak_grf_elastic_bw", "wall_time_s"]
    head += [f"verdict: {s}" for s in statements]
    out = []
    for r in study.runs:
        line: list[object] = [r.axis, r.value, AXES.get(r.axis, ("", "Hz", 1))[1], " ".join(r.overrides), r.status,
                              r.status_reason, r.design]
        for g in GROUPS:
            j = r.joints.get(g)
            line += ([j.time_at_voltage_limit_pct, j.peak_abs_voltage_cmd_v, j.rms_tracking_error_q_deg] if j
                     else ["", "", ""])
        line += [r.peak_grf_stiff_bw, r.peak_grf_elastic_bw, round(r.wall_time_s, 2)]
        line += [s.verdict for s in r.statements]
        out.append(line)
    return head, out


def write_sensitivity_report(study: SensitivityStudy, out_dir: str | Path) -> Path:
    """Write index.html, sensitivity.csv and summary.json into ``out_dir``; returns index.html's path.

    Staged (:class:`~biped_ocp.report.staging.StagedReport`): the files are complete before they
    are moved in, and only an earlier sensitivity report's files are replaced.
    """
    out = Path(out_dir)
    with StagedReport(out, "sensitivity") as staged:
        tmp = staged.folder
        head, rows = _csv_rows(study)
        with open(tmp / "sensitivity.csv", "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(head)
            writer.writerows(rows)
        write_json(tmp / "summary.json", {
            "format": SUMMARY_FORMAT, "study": study,
            "dependence": {axis: study.dependence(axis) for axis in AXES if study.axis_runs(axis)}})
        (tmp / "index.html").write_text(sensitivity_html(study), encoding="utf-8")
        staged.commit()
    return out / "index.html"


@dataclass(frozen=True)
class SensitivityOutcome:
    """What ``biped-ocp sensitivity`` (:func:`biped_ocp.api.sensitivity`) produced.

    Attributes
    ----------
    study : SensitivityStudy
    report : Path or None
        The page (index.html), None when not written.
    """

    study: SensitivityStudy
    report: Path | None
