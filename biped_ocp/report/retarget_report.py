"""The retargeting report: verdict banner, the task, human vs robot angles, GRF and speeds, the pipeline on it."""

from __future__ import annotations

import html
import json
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from biped_ocp.report.page import banner, finish, head

_GROUPS = ("hip", "knee", "ankle")


def _figure(cycle, path: Path) -> Path:
    """Human vs robot angles of the right leg and the vertical GRF over the robot's cycle."""
    fig = Figure(figsize=(8, 8))
    FigureCanvasAgg(fig)
    for k, g in enumerate(_GROUPS):
        ax = fig.add_subplot(4, 1, k + 1)
        ax.plot(cycle.pct, cycle.human_deg[g], color="0.4", ls="--", label="human (event-aligned)")
        ax.plot(cycle.pct, cycle.robot_deg[g], color="C0", label="robot (retargeted)")
        ax.set_ylabel(f"{g} [deg]")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    ax = fig.add_subplot(4, 1, 4)
    if cycle.human_vgrf_bw is not None:
        ax.plot(cycle.pct, cycle.human_vgrf_bw, color="0.4", ls="--", label="human")
    ax.plot(cycle.pct, cycle.robot_vgrf_bw, color="C3", label="robot (optimum)")
    ax.set_ylabel("right vGRF [BW]")
    ax.set_xlabel("robot cycle [%] from the right touch-down")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def summary(rt) -> dict:
    """The JSON-ready summary of a :class:`biped_ocp.api.RetargetOutcome`."""
    out = {"format": "biped_ocp.retarget/1", "status": rt.status, "reason": rt.reason, "gait_file": str(rt.source),
           "task": rt.task.line(), "wall_time_s": rt.wall_time_s}
    if rt.ocp is not None:
        m = rt.ocp.metrics
        out["optimum"] = {"ocp_verdict": rt.ocp.verdict, "cycle_s": m.cycle_time_s,
                          "speed_m_per_s": m.gait.average_speed_m_per_s if m.gait else None,
                          "flight_time_per_step_s": m.gait.flight_time_per_step_s if m.gait else None,
                          "peak_grf_bw": m.peak_grf_bw, "peak_voltage_v": m.peak_voltage_v,
                          "objective": m.objective, "design": rt.ocp.design_line()}
    if rt.cycle is not None:
        out["changes_deg"] = rt.cycle.changes_deg
        out["retargeted_file"] = str(rt.gait)
    if rt.pipeline is not None:
        out["pipeline"] = rt.pipeline_summary()
    return out


def _changes_table(rt) -> str:
    rows = "".join(f"<tr><td>{g}</td><td>{c['rms']:.2f}</td><td>{c['max']:.2f}</td><td>{c['mean']:+.2f}</td>"
                   f"<td>{rt.task.weights.get(g, 1.0):g}</td></tr>" for g, c in rt.cycle.changes_deg.items())
    return ("<h2>What was changed (robot minus human, over the cycle)</h2><table><tr><th>joint group</th>"
            "<th>RMS [deg]</th><th>largest [deg]</th><th>mean [deg]</th><th>weight [1/deg^2]</th></tr>"
            f"{rows}</table>")


def write_retarget_page(rt, folder: Path) -> Path:
    """Write index.html, summary.json and the figure of a retargeting into ``folder``; returns index.html."""
    data = summary(rt)
    (folder / "summary.json").write_text(json.dumps(data, indent=1, default=float) + "\n", encoding="utf-8")
    level = "good" if rt.status == "ok" else "bad"
    page = [head(f"Retargeting {rt.source.name}"),
            banner(f"Retargeting {rt.source.name}", level, f"status {rt.status}", rt.reason)]
    page.append(f"<p>Task: {html.escape(rt.task.line())}.</p>")
    if rt.cycle is not None:
        m = rt.ocp.metrics
        page.append(f"<p>Optimum: {m.gait.average_speed_m_per_s:.3f} m/s, cycle {m.cycle_time_s:.4f} s, flight "
                    f"{m.gait.flight_time_per_step_s * 1e3:.0f} ms per step, robot toe-off {rt.cycle.toe_off_pct:.1f} % "
                    f"(human {rt.task.toe_off_pct:.1f} %), peak GRF {m.peak_grf_bw:.2f} BW; "
                    f"{html.escape(rt.ocp.design_line())}. <a href='ocp/index.html'>OCP report</a>.</p>")
        page.append(_changes_table(rt))
        _figure(rt.cycle, folder / "retarget.png")
        page.append("<img src='retarget.png' alt='human and robot angles and GRF'>")
        page.append(f"<p>Retargeted gait file: {html.escape(rt.gait.name)} (with its .meta.json).</p>")
    if rt.pipeline is not None:
        p = rt.pipeline_summary()
        page.append(f"<h2>The pipeline on the retargeted reference</h2><p>{html.escape(p['line'])}. "
                    "<a href='pipeline/index.html'>Pipeline report</a> (with the reproduction table).</p>")
        page.append(rt.reproduction_html)
    path = folder / "index.html"
    path.write_text(finish("".join(page) + "</body></html>"), encoding="utf-8")
    return path

