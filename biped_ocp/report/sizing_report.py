"""Sizing report: comparison tables (CSV, HTML) and figures of a catalog screen.

Reads results only (:mod:`biped_ocp.sizing.result`: :class:`SizingResult`, unit summaries, the time
series of the short-listed units :class:`CandidateSignals`, and for ``biped-ocp size`` the whole
:class:`SizingOutcome` with its confirmations) and writes ``out_dir``::

    index.html              self-contained page (figures embedded), links to the CSVs
    candidates.csv          the feasible candidates, per joint, ranked by the objective
    candidates_all.parquet  only when asked (``all_candidates=True``): every candidate (the whole MGDB
                            screen is 1.8 million rows; candidates_all.csv.gz without pyarrow)
    units.csv               one motor-gear unit on all joints (best n_p per joint), ranked
    summary.json            counts, options, the short list
    torque_speed_<k>.png    torque-speed plane of short-listed unit k: continuous, intermittent and
                            voltage limit lines, the motion's operating points per joint
    voltage_current_<k>.png voltage and current over the cycle per joint
    margins.png             utilization of every check for the best units; mass vs margin of all units

The folder is written into a staging folder next to ``out_dir`` first and moved into place when
complete (:class:`~biped_ocp.report.staging.StagedReport`), so a failed or interrupted run never
leaves a half-written report behind and the previous one stays as it was; a folder holding another
command's report (a run report) is refused.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

from biped_ocp import workers  # noqa: E402
from biped_ocp.limits import LIMIT_NAMES
from biped_ocp.report import page  # noqa: E402
from biped_ocp.report.sizing_figures import (  # noqa: E402  (re-exported)
    plot_margins,
    plot_torque_speed,
    plot_voltage_current,
)
from biped_ocp.report.staging import StagedReport  # noqa: E402
from biped_ocp.results import write_json  # noqa: E402
from biped_ocp.sizing.io import write_candidates_csv, write_candidates_table  # noqa: E402
from biped_ocp.sizing.outcome import SizingOutcome  # noqa: E402
from biped_ocp.sizing.result import CHECKS, CandidateSignals, Objective, SizingResult, UnitSummary  # noqa: E402
from biped_ocp.sizing.supply import SupplyFigures  # noqa: E402

RPM = 2.0 * math.pi / 60.0
#: Numeric columns of the report's candidate table (the full table: biped_ocp.sizing.save_sizing_result).
REPORT_COLUMNS = (
    "n_p",
    "ratio",
    "mass",
    "feasible",
    "margin",
    *(f"util_{c}" for c in CHECKS),
    "peak_voltage",
    "peak_current",
    "rms_torque",
    "winding_temperature",
    "peak_motor_speed",
    "energy",
    "joule_loss",
)


@dataclass(frozen=True)
class SizingReport:
    """Paths written by :func:`write_sizing_report`."""

    out_dir: Path
    html: Path
    candidates_csv: Path
    units_csv: Path
    summary_json: Path
    figures: tuple[Path, ...]
    all_candidates: Path | None = None


def write_sizing_report(
    result: SizingResult,
    out_dir: str | Path,
    units: Sequence[UnitSummary],
    shortlist: Sequence[Sequence[CandidateSignals]],
    *,
    objective: Objective = "mass",
    title: str = "Actuator sizing",
    top_n: int = 40,
    extra_html: str = "",
    extra_json: dict | None = None,
    all_candidates: bool = False,
) -> SizingReport:
    """Write the sizing report of a screen.

    Parameters
    ----------
    result : SizingResult
        The screen (:func:`biped_ocp.sizing.screen`).
    out_dir : path
        Folder to write, e.g. ``reports/<problem>/sizing`` (an earlier sizing report there is replaced;
        a folder holding anything else is refused).
    units : sequence of UnitSummary
        Ranked units (:func:`biped_ocp.sizing.summarize_units`), best first.
    shortlist : sequence of sequence of CandidateSignals
        For each of the first ``len(shortlist)`` units, its signals on every joint
        (:func:`biped_ocp.sizing.unit_signals`).
    objective : {"mass", "energy", "margin"}
        Ranking used for the candidate table.
    title : str
        Page title (e.g. the problem's description).
    top_n : int
        Rows shown in the HTML tables (the CSVs hold every row).
    extra_html : str
        HTML inserted after the summary paragraph (e.g. confirmation by simulation).
    extra_json : dict, optional
        Entries added to summary.json.
    all_candidates : bool
        Also write every candidate (Parquet with pyarrow, else gzip CSV); by default only the feasible
        candidates are written (the full MGDB table is 1.8 million rows, 80 MB as CSV).

    Returns
    -------
    SizingReport
    """
    with SizingReportWriter(result, out_dir, units, shortlist, objective=objective, top_n=top_n,
                            all_candidates=all_candidates) as writer:
        return writer.finish(title, extra_html, extra_json)


class SizingReportWriter:
    """:func:`write_sizing_report` in two halves, so that the caller can work between them.

    Construction starts drawing the figures (in forked worker processes when there are CPUs for
    them, ``BIPED_OCP_REPORT_WORKERS``, and no other thread runs in this process; else
    :meth:`finish` draws them here) and writes the tables into a staging folder next to ``out_dir``;
    :meth:`finish` adds the summary and the page (which may report what was computed meanwhile,
    e.g. the step-3 confirmations), waits for the figures and puts the folder in place of
    ``out_dir``. Use it as a context manager: leaving it without :meth:`finish` (an error, Ctrl-C)
    stops the workers and removes the partial folder; ``out_dir`` is left as it was.
    """

    def __init__(self, result: SizingResult, out_dir: str | Path, units: Sequence[UnitSummary],
                 shortlist: Sequence[Sequence[CandidateSignals]], *, objective: Objective = "mass", top_n: int = 40,
                 all_candidates: bool = False) -> None:
        self.out_dir = Path(out_dir)
        self._staged = StagedReport(self.out_dir, "sizing")
        self._partial = self._staged.folder
        self._result, self._units, self._shortlist = result, units, shortlist
        self._objective, self._top_n = objective, top_n
        self._pool = None
        self._open = True
        try:
            self._start(all_candidates)
        except OSError as exc:  # a full disk, the file-size limit: said so
            self._abort()
            raise self._staged.error(exc) from None
        except BaseException:
            self._abort()
            raise

    def _start(self, all_candidates: bool) -> None:
        result, units, out = self._result, self._units, self._partial
        tasks = [(kind, k) for k in range(1, len(self._shortlist) + 1) for kind in ("torque_speed", "voltage_current")]
        tasks += [("margins", 0)] if units else []
        # drawn in the order of their cost: the margins figure (60 000 units) takes as long as three of
        # the others (0.7 s here); started last it would keep one worker busy after the other had finished
        self._tasks = sorted(tasks, key=lambda task: task[0] != "margins")  # the page keeps its order
        _FIGURE_JOB.update(result=result, units=units, shortlist=self._shortlist, out=out)
        # not forked while other threads run (size forks them while the confirmation pool's handler
        # threads do): drawn here in finish() then, about 1.5 s more than in workers on 2 CPUs
        self._pool = workers.forked_pool(len(self._tasks), "BIPED_OCP_REPORT_WORKERS", alone=True)
        self._pending = [self._pool.apply_async(_draw, task) for task in self._tasks] if self._pool else []
        # the whole order only for the full table; else the feasible rows and the top_n shown per joint
        rank = result.ranked if all_candidates else (lambda o, j: result.ranked_head(o, j, self._top_n))
        self._ranked = {joint: rank(self._objective, joint) for joint in result.joints}
        self._order = np.concatenate(list(self._ranked.values()))
        feasible = self._order[result.table["feasible"][self._order]]
        self._candidates_csv = write_candidates_csv(
            result, out / "candidates.csv", feasible, digits=7, columns=REPORT_COLUMNS
        )
        self._everything = write_candidates_table(result, out / "candidates_all", self._order) \
            if all_candidates else None
        self._units_csv = _write_units_csv(units, result.joints, out / "units.csv")

    def finish(self, title: str = "Actuator sizing", extra_html: str = "", extra_json: dict | None = None,
               verdict: str = "") -> SizingReport:
        """Summary, page and figures; the folder replaces ``out_dir``. See :func:`write_sizing_report`."""
        result, units, out = self._result, self._units, self._partial
        try:
            if self._pool is not None:
                drawn = [Path(workers.result(self._pool, job)) for job in self._pending]
            else:
                drawn = [Path(_draw(*task)) for task in self._tasks]
            workers.close(self._pool, failed=False)
            self._pool = None
            _FIGURE_JOB.clear()
            figures = [drawn[k] for k in sorted(range(len(self._tasks)), key=lambda k: self._tasks[k][0] == "margins")]
            summary = _summary(result, units, self._objective, len(self._shortlist), self._ranked)
            summary.update(extra_json or {})
            summary_json = write_json(out / "summary.json", summary)
            text = _html_page(result, units, self._order, figures, summary, title, self._top_n, extra_html,
                              self._everything, verdict)
            html_path = out / "index.html"
            html_path.write_text(text, encoding="utf-8")
            report = SizingReport(out, html_path, self._candidates_csv, self._units_csv, summary_json,
                                  tuple(figures), self._everything)
            self._staged.commit()
        except OSError as exc:  # a full disk, the file-size limit: said so
            self._abort()
            raise self._staged.error(exc) from None
        except BaseException:
            self._abort()
            raise
        self._open = False
        return _moved(report, self._partial, self.out_dir)

    def _abort(self) -> None:
        if self._open:
            self._open = False
            workers.close(self._pool, failed=True)
            self._pool = None
            _FIGURE_JOB.clear()
            self._staged.abort()

    def close(self) -> None:
        """Abandon the report if :meth:`finish` did not end it (stop the workers, remove the partial
        folder); nothing to do after :meth:`finish`."""
        self._abort()

    def __enter__(self) -> SizingReportWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _moved(report: SizingReport, old: Path, new: Path) -> SizingReport:
    def move(path: Path) -> Path:
        return new / path.relative_to(old)

    return SizingReport(
        out_dir=new,
        html=move(report.html),
        candidates_csv=move(report.candidates_csv),
        units_csv=move(report.units_csv),
        summary_json=move(report.summary_json),
        figures=tuple(move(p) for p in report.figures),
        all_candidates=move(report.all_candidates) if report.all_candidates is not None else None,
    )


#: What the figure workers draw from (set before the fork, so nothing is pickled but the task names).
_FIGURE_JOB: dict = {}


def _draw(kind: str, k: int) -> str:
    """Draw one figure of :data:`_FIGURE_JOB` (in a worker process or here); returns its path."""
    job = _FIGURE_JOB
    out, units = job["out"], job["units"]
    if kind == "torque_speed":
        return str(plot_torque_speed(job["shortlist"][k - 1], units[k - 1], out / f"torque_speed_{k}.png"))
    if kind == "voltage_current":
        return str(plot_voltage_current(job["shortlist"][k - 1], units[k - 1], out / f"voltage_current_{k}.png"))
    return str(plot_margins(job["result"], units, out / "margins.png"))


# ---------------------------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------------------------


def _write_units_csv(units: Sequence[UnitSummary], joints: Sequence[str], path: Path) -> Path:
    header = ["rank", "motor", "gearhead", "feasible", "mass per leg [kg]", "energy [J]", "margin [1]", "binding"]
    header += [f"n_p {j}" for j in joints]
    # column by column (60 000 units: 0.1 s instead of 0.4 s row by row); floats as repr (round trip)
    columns = [
        map(str, range(1, len(units) + 1)),
        (u.motor for u in units),
        (u.gearhead for u in units),
        ("1" if u.feasible else "0" for u in units),
        map(repr, [u.mass for u in units]),
        map(repr, [u.energy for u in units]),
        map(repr, [u.margin for u in units]),
        (f'"{u.binding}"' for u in units),
    ]
    columns += [map(repr, [u.n_p[j] for u in units]) for j in joints]
    lines = [",".join(header)]
    lines += map(",".join, zip(*columns))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _summary(
    result: SizingResult,
    units: Sequence[UnitSummary],
    objective: Objective,
    n_short: int,
    ranked: dict[str, np.ndarray],
) -> dict:
    per_joint = {}
    for joint in result.joints:
        rows = result.rows(joint)
        best = ranked[joint][:1]
        per_joint[joint] = {
            "candidates": int(rows.size),
            "feasible": int(result.table["feasible"][rows].sum()),
            "best": result.candidate(int(best[0])) if best.size else None,
        }
    return {
        "objective": objective,
        "candidates": len(result),
        "feasible": result.n_feasible,
        "units": len(units),
        "feasible_units": sum(u.feasible for u in units),
        "joints": per_joint,
        "shortlist": [asdict(u) for u in units[:n_short]],
        "options": asdict(result.options),
        "demands": list(result.demands),
    }

# ---------------------------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------------------------

def _num(value: float, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.{digits}g}"


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}">'


def _units_table(units: Sequence[UnitSummary], joints: Sequence[str], top_n: int) -> str:
    head = "".join(
        f"<th>{h}</th>" for h in ["#", "motor", "gearhead", "feasible", "mass per leg [kg]", "energy [J]", "margin",
                                   "binding"]
    )
    head += "".join(f"<th>n_p {html.escape(j)}</th>" for j in joints)
    rows = []
    for k, u in enumerate(units[:top_n], start=1):
        cls = "ok" if u.feasible else "no"
        cells = [
            str(k),
            u.motor,
            u.gearhead,
            "yes" if u.feasible else "no",
            _num(u.mass),
            _num(u.energy),
            _num(u.margin, 3),
            u.binding,
        ]
        cells += [_num(u.n_p[j]) for j in joints]
        rows.append(
            f'<tr class="{cls}">'
            + "".join(
                f'<td class="t">{html.escape(c)}</td>' if i in (1, 2, 7) else f"<td>{html.escape(c)}</td>"
                for i, c in enumerate(cells)
            )
            + "</tr>"
        )
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


_CANDIDATE_COLUMNS = (
    ("n_p", 3),
    ("mass", 4),
    ("margin", 3),
    ("peak_voltage", 4),
    ("peak_current", 4),
    ("rms_torque", 4),
    ("winding_temperature", 4),
    ("peak_motor_speed", 4),
    ("gear_peak_torque", 4),
    ("energy", 4),
)


def _candidates_table(result: SizingResult, rows: np.ndarray) -> str:
    head = ["motor", "gearhead", "feasible", "binding"] + [c for c, _ in _CANDIDATE_COLUMNS]
    units = {
        "mass": "kg",
        "peak_voltage": "V",
        "peak_current": "A",
        "rms_torque": "N m",
        "winding_temperature": "C",
        "peak_motor_speed": "rad/s",
        "gear_peak_torque": "N m",
        "energy": "J",
    }
    th = "".join(f"<th>{html.escape(h)}{' [' + units[h] + ']' if h in units else ''}</th>" for h in head)
    out = []
    for row in rows:
        c = result.candidate(int(row))
        cls = "ok" if c["feasible"] else "no"
        cells = [
            f'<td class="t">{html.escape(c["motor"])}</td>',
            f'<td class="t">{html.escape(c["gearhead"])}</td>',
            f"<td>{'yes' if c['feasible'] else 'no'}</td>",
            f'<td class="t">{html.escape(c["binding"])}</td>',
        ]
        cells += [
            f"<td>{_num(c[name] if isinstance(c[name], float) else math.nan, d)}</td>" for name, d in _CANDIDATE_COLUMNS
        ]
        out.append(f'<tr class="{cls}">' + "".join(cells) + "</tr>")
    return f"<table><tr>{th}</tr>{''.join(out)}</table>"


def _html_page(
    result: SizingResult,
    units: Sequence[UnitSummary],
    order: np.ndarray,
    figures: Sequence[Path],
    summary: dict,
    title: str,
    top_n: int,
    extra_html: str = "",
    everything: Path | None = None,
    verdict: str = "",
) -> str:
    opts = result.options
    full = (
        f"<a href='{everything.name}'>{everything.name}</a> (every candidate), "
        if everything is not None
        else "the table of every candidate is written on request (all_candidates), "
    )
    growth = (f" (beyond the supply the utilization u also times 1 + {opts.voltage_reserve_growth:g} (u - 1): an upper "
              "estimate where the screen's controller model stops holding; no verdict changes)"
              if opts.voltage_reserve_growth else "")
    deviating = any(d.get("peak_joint_deviation_rad") is not None for d in result.demands)
    deviation = ", joints deviating from their path as in step 3 of the problem's unit" if deviating else ""
    parts = [
        page.head(title),
        screen_banner(title, units, verdict),
        f"<p>{len(result)} candidates (joint x motor x compatible gearhead x n_p), {result.n_feasible} feasible; "
        f"{summary['units']} motor-gear units on all joints, {summary['feasible_units']} feasible. "
        f"Ranking: feasible first, then by {html.escape(summary['objective'])}. Supply {opts.supply_voltage:g} V, "
        f"efficiency model '{opts.efficiency_model}', voltage reserve {100 * opts.voltage_reserve:.1f} % of the "
        f"predicted peak{growth}, voltage and current "
        f"{'with' if any(d.get('motor_tracking') for d in result.demands) else 'without'} the step-3 controller's "
        f"corrections (beyond perfect tracking"
        f"{deviation}), "
        f"no-load current {'on' if opts.include_no_load_current else 'off'}, "
        f"inductance {'on' if opts.include_inductance else 'off'}, ambient {opts.ambient_temperature:g} C.</p>",
        "<p>Utilization = demand / limit; margin = 1 - the largest utilization; the binding limit is the check with "
        "the largest utilization. Tables: <a href='candidates.csv'>candidates.csv</a> (the feasible candidates), "
        f"{full}"
        "<a href='units.csv'>units.csv</a>, <a href='summary.json'>summary.json</a>.</p>",
        extra_html,
        f"<h2>Motor-gear units (same unit on every joint, best n_p per joint), top {min(top_n, len(units))}</h2>",
        _units_table(units, result.joints, top_n),
    ]
    for fig in figures:
        parts.append(_img(fig))
    for joint in result.joints:
        rows = order[result.table["joint"][order] == result.joints.index(joint)][:top_n]
        parts.append(f"<h2>Joint {html.escape(joint)}: top {rows.size} candidates</h2>")
        parts.append(_candidates_table(result, rows))
    parts.append(page.FOOT)
    return page.finish("\n".join(parts))


def screen_banner(title: str, units: Sequence[UnitSummary], step3: str = "") -> str:
    """The verdict banner of a sizing report: feasible unit types, the best one's margin and binding
    limit, then ``step3`` (what the step-3 simulations confirmed; empty: none ran)."""
    feasible = sum(u.feasible for u in units)
    best = units[0] if units else None
    level = "bad" if not feasible else ("mixed" if "none confirmed" in step3 else "good")
    head = f"{feasible} of {len(units)} motor-gear unit types feasible on every joint (screen)"
    if best is not None:
        head += (f"; best {best.motor} + {best.gearhead}: {'feasible' if best.feasible else 'INFEASIBLE'}, "
                 f"margin {best.margin:+.3f}, binding {best.binding}")
    return page.banner(title, level, head, step3)


def step3_sentence(outcome: SizingOutcome) -> str:
    """What step 3 said: confirmations of the best units, the problem's own unit's verdict."""
    parts = []
    c = outcome.confirmations
    if c:
        good = sum(x.confirmed for x in c)
        parts.append(f"Step 3 confirms {good} of the {len(c)} best units" if good else
                     f"Step 3: none confirmed of the {len(c)} best units")
    pu = outcome.problem_unit
    if pu is not None and pu.step3 is not None:
        parts.append(f"the problem's unit {pu.motor} + {pu.gearhead}: design {pu.step3.status.upper()}, margin "
                     f"{pu.step3.margin:+.3f}, binding {pu.step3.binding}")
    return "; ".join(parts) + ("." if parts else "")


# ---------------------------------------------------------------------------------------------
# ``biped-ocp size``: the problem's own unit and the confirmations by simulation
# ---------------------------------------------------------------------------------------------


def sizing_html(outcome: SizingOutcome) -> str:
    """HTML sections: the problem's own unit (screen vs step 3) and the step-3 confirmations."""
    parts = []
    pu = outcome.problem_unit
    if pu is not None:
        parts.append(
            f"<h2>The problem's unit: analytic screen vs. step-3 simulation</h2><p>{html.escape(pu.motor)} + "
            f"{html.escape(pu.gearhead)} ({html.escape(pu.model)}). Both judge the voltage by one rule: the voltage the motion needs, "
            "with the winding at its steady-state temperature, within the supply at every point (step 3: its "
            "controller's command before the clip).</p>"
        )
        parts.append(
            "<table><tr><th>joint</th><th>n_p</th><th>screen peak U [V]</th><th>voltage utilization</th>"
            "<th>binding limit</th><th>margin</th><th>step 3 peak U_cmd [V]</th><th>step 3 time at limit [%]</th>"
            "<th>verdicts</th></tr>"
        )
        for r in pu.joints:
            parts.append(
                f"<tr><td>{r.group}</td><td>{r.n_p:g}</td><td>{r.screen_peak_voltage_v:.1f}</td>"
                f"<td>{r.screen_voltage_utilization:.2f}</td><td>{html.escape(r.screen_binding)}</td>"
                f"<td>{r.screen_margin:.2f}</td><td>{r.step3_peak_voltage_cmd_v:.1f}</td>"
                f"<td>{r.step3_time_at_limit_pct:.1f}</td><td>{r.verdict}</td></tr>"
            )
        parts.append("</table>")
        parts.append(
            _limits_table(
                "Every limit: screen vs step 3 (utilization = demand / limit; > 1 fails)",
                {r.group: r.screen_utilization for r in pu.joints},
                {r.group: r.step3_utilization for r in pu.joints},
                pu.step3_margin,
                pu.step3_binding,
            )
        )
        if pu.supply is not None:
            parts.append(_supply_html(pu.supply, "the problem's unit in step 3"))
    if outcome.confirmations:
        parts.append(
            "<h2>Best units confirmed by the full step-3 simulation</h2><table><tr><th>motor</th>"
            "<th>gearhead</th><th>n_p</th><th>screen margin</th><th>screen binding</th><th>status</th>"
            "<th>joints at the limit</th><th>max RMS tracking error [deg]</th><th>confirmed</th></tr>"
        )
        for c in outcome.confirmations:
            n_p = ", ".join(f"{k} {v:g}" for k, v in c.n_p.items())
            parts.append(
                f"<tr><td>{html.escape(c.motor)}</td><td>{html.escape(c.gearhead)}</td><td>{n_p}</td>"
                f"<td>{c.screen_margin:.2f}</td><td>{html.escape(c.screen_binding)}</td>"
                f"<td>{c.status}</td><td>{', '.join(c.saturating_joints) or 'none'}</td>"
                f"<td>{max(c.rms_tracking_error_deg.values()):.1f}</td>"
                f"<td>{'yes' if c.confirmed else 'no'}</td></tr>"
            )
        parts.append("</table>")
        for k, c in enumerate(outcome.confirmations, start=1):
            parts.append(
                _limits_table(
                    f"Unit {k}, {html.escape(c.motor)} + {html.escape(c.gearhead)}: every limit, screen vs step 3",
                    c.screen_utilization,
                    c.step3_utilization,
                    c.step3_margin,
                    c.step3_binding,
                )
            )
            if c.supply is not None:
                parts.append(_supply_html(c.supply, f"unit {k} in step 3"))
    return "\n".join(parts)


def _limits_table(title: str, screen: dict, step3: dict, margin: float, binding: str) -> str:
    """Per joint group and limit (:data:`biped_ocp.limits.LIMIT_NAMES`): the screen's and step 3's
    utilization side by side, with the difference (blank: the screen does not predict that limit)."""
    groups = list(dict.fromkeys([*screen, *step3]))
    head = "".join(f"<th colspan='3'>{html.escape(g)}</th>" for g in groups)
    sub = "<th>screen</th><th>step 3</th><th>difference</th>" * len(groups)
    rows = [
        f"<h3>{title}</h3><p>Step 3: margin {_num(margin, 3)}, binding {html.escape(binding or '-')} (the verdict "
        "<code>run</code> gives for the same trajectory; NaN: not rated or not predicted).</p>",
        f"<table><tr><th rowspan='2'>limit</th>{head}</tr><tr>{sub}</tr>",
    ]
    for check in LIMIT_NAMES:
        cells = []
        for g in groups:
            a, b = (_finite(screen.get(g, {}).get(check)), _finite(step3.get(g, {}).get(check)))
            for value in (a, b, a - b):
                bad = " style='background:#fdd'" if value is not (a - b) and math.isfinite(value) and value > 1 else ""
                cells.append(f"<td{bad}>{_num(value, 3)}</td>")
        rows.append(f"<tr><td class='t'>{check}</td>{''.join(cells)}</tr>")
    rows.append("</table>")
    return "".join(rows)


def _finite(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _supply_html(s: SupplyFigures, what: str) -> str:
    """Supply current, positive and regenerated energy, bus-voltage rise of one run."""
    rise = (
        f"; with {1e6 * s.capacitance:.0f} uF on the bus and a supply that cannot sink current the "
        f"capacitor takes up {s.absorbed_energy:.3g} J and the bus rises to {s.bus_voltage_peak:.2f} V "
        f"(+{s.bus_voltage_rise:.2f} V)"
        if math.isfinite(s.capacitance)
        else ""
    )
    return (
        f"<p><b>Supply ({what}, all {len(s.joints)} motors on one {s.supply_voltage:g} V bus):</b> peak supply "
        f"current {s.peak_supply_current:.2f} A drawn, {s.peak_regenerated_current:.2f} A returned; mean "
        f"{s.mean_supply_current:.2f} A; energy drawn {s.positive_energy:.3g} J, regenerated "
        f"{s.regenerated_energy:.3g} J (net {s.net_energy:.3g} J; each motor alone: drawn "
        f"{sum(s.positive_energy_per_motor):.3g} J, regenerated {sum(s.regenerated_energy_per_motor):.3g} J){rise}.</p>"
    )


def write_sizing(
    outcome: SizingOutcome,
    out_dir: str | Path,
    title: str,
    shortlist_size: int = 3,
    objective: Objective = "mass",
    all_candidates: bool = False,
    started: SizingReportWriter | None = None,
    ocp_loop=None,
) -> SizingReport:
    """Write the report of ``biped-ocp size`` (tables, figures of the first ``shortlist_size`` units of
    the outcome's short list, the problem's unit and the confirmations) to ``out_dir``.

    ``started``: the report's first half, begun by :func:`start_sizing` while the confirmations ran
    (then ``out_dir``, ``shortlist_size``, ``objective`` and ``all_candidates`` are those it was begun with).
    ``ocp_loop``: the OCP in the loop (:class:`biped_ocp.ocp.unit_loop.UnitLoop`), its section and entry.
    """
    from biped_ocp.report.unit_loop_report import unit_loop_html

    pu = outcome.problem_unit
    extra = {
        "problem_unit": pu.as_dict() if pu is not None else {},
        "confirmations": [c.as_dict() for c in outcome.confirmations],
    }
    if ocp_loop is not None:
        extra["ocp_in_the_loop"] = ocp_loop.to_dict(objective)
    writer = started or start_sizing(outcome.screen, outcome.units, outcome.shortlist, out_dir, shortlist_size,
                                     objective, all_candidates)
    with writer:
        html = sizing_html(outcome) + (unit_loop_html(ocp_loop, objective) if ocp_loop is not None else "")
        return writer.finish(title, extra_html=html, extra_json=extra, verdict=step3_sentence(outcome))


def start_sizing(result: SizingResult, units: Sequence[UnitSummary], shortlist: Sequence[Sequence[CandidateSignals]],
                 out_dir: str | Path, shortlist_size: int = 3, objective: Objective = "mass",
                 all_candidates: bool = False) -> SizingReportWriter:
    """The first half of :func:`write_sizing` (figures started, tables written), from what the screen
    gave before the step-3 confirmations are in."""
    return SizingReportWriter(result, out_dir, units, shortlist[:shortlist_size], objective=objective,
                              all_candidates=all_candidates)
