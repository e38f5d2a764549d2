"""Report of an OCP solve: ``<report dir>/ocp/`` with summary.json, trajectories, figures and index.html.

Reads an :class:`biped_ocp.ocp.outcome.OcpOutcome` only. The whole folder is written into a staging
folder next to it and moved into place when complete (:class:`~biped_ocp.report.staging.StagedReport`),
so an interrupted or failed write leaves the previous report as it was; the pipeline report's files
in the parent folder are never touched.
"""

from __future__ import annotations

import dataclasses
import html
import json
import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from biped_ocp.report import page
from biped_ocp.report.staging import StagedReport


def _capitalized(sentence: str) -> str:
    """A console line as the start of a report sentence (its first letter upper case)."""
    return sentence[:1].upper() + sentence[1:]


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=100)
    return path


def _json(obj, path: Path) -> None:
    path.write_text(json.dumps(obj, indent=2, default=_default), encoding="utf-8")


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)


def summary_dict(outcome) -> dict:
    """The machine-readable summary of an OCP outcome."""
    s = outcome.solve
    out = {"problem": outcome.problem_name, "status": outcome.verdict, "success": outcome.success,
           "ipopt_status": s.status,
           "iterations": s.iterations, "objective": s.objective, "costs": s.costs, "metrics": outcome.metrics.to_dict(),
           "stages": [st.to_dict() for st in outcome.stages], "timing": {**outcome.timing.to_dict(), **s.timing},
           "limits": {"values": outcome.limits.values, "sources": outcome.limits.sources},
           "metadata": outcome.metadata.to_dict(),
           "groups": [g.to_dict() for g in s.groups], "violated": [g.name for g in s.violated(1e-6)],
           "resimulation": outcome.resimulation.summary() if outcome.resimulation else None,
           "elastic": dataclasses.asdict(outcome.elastic) if outcome.elastic is not None else None,
           "closed_loop": outcome.closed_loop.summary() if outcome.closed_loop is not None else None,
           "mesh_check": outcome.mesh_check.summary() if outcome.mesh_check is not None else None,
           "design": dataclasses.asdict(outcome.design) if outcome.design is not None else None,
           "limits_imposed": outcome.limits.imposed}
    return out


_SIDE = re.compile(r"_([lr])(?=\b|_|$)")


def _leg_style(label: str, colors: dict) -> dict:
    """Line style of a series: one colour per joint or foot, the right leg wide and pale, the left dashed
    over it (a mirrored optimum's legs coincide: both stay visible)."""
    side = _SIDE.search(label)
    key = _SIDE.sub("", label)
    color = colors.setdefault(key, f"C{len(colors) % 10}")
    if side is None:
        return {"color": color, "lw": 1.2}
    if side.group(1) == "r":  # wide and pale: a left leg on top of it stays visible
        return {"color": color, "lw": 2.8, "alpha": 0.45}
    return {"color": color, "ls": "--", "lw": 1.1}


def _fig_lines(t, series: dict, ylabel: str, title: str, path: Path, hlines=(), drawstyle: str = "default") -> Path:
    fig = Figure(figsize=(8, 3.2))
    ax = fig.add_subplot(111)
    colors: dict = {}
    for label, y in series.items():
        ax.plot(t, y, label=label, drawstyle=drawstyle, **_leg_style(label, colors))
    for y in hlines:
        ax.axhline(y, color="k", ls="--", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    return _save(fig, path)


def codesign_html(codesign) -> str:
    """The co-design section: baseline, relaxation, discrete designs, the chosen one, active bounds and
    the sensitivity check ('' without a co-design)."""
    if codesign is None:
        return ""
    e = html.escape

    def num(v, fmt=".4g"):
        return "" if v is None else format(float(v), fmt)

    rows = "".join(f"<tr><td>{e(r.label)} [{e(r.unit)}]</td><td>{num(r.lower)} .. {num(r.upper)}</td>"
                   f"<td>{num(r.start)}</td><td>{num(r.relaxed)}</td><td>{num(r.chosen)}</td>"
                   f"<td>{e(r.at_bound) or 'no'}</td><td>{num(r.bound_multiplier, '.3e')}</td>"
                   f"<td>{num(r.sensitivity, '.3e')}</td></tr>" for r in codesign.entries)
    cands = "".join(f"<tr><td>{e(c.name())}</td><td>{e(', '.join(f'{k} {v:.4g}' for k, v in c.stiffness.items()))}</td>"
                    f"<td>{e(c.status)}</td><td>{c.iterations}</td><td>{num(c.objective, '.6g')}</td>"
                    f"<td>{num(c.wall_s, '.1f')}</td></tr>" for c in codesign.candidates)
    solves = "".join(f"<tr><td>{e(r.what)}</td><td>{e(r.status)}</td><td>{r.iterations}</td>"
                     f"<td>{num(r.objective, '.6g')}</td><td>{num(r.wall_s, '.1f')}</td></tr>" for r in codesign.solves)
    fds = "".join(f"<tr><td>{e(fd.entry)}</td><td>{num(fd.predicted)}</td><td>{num(fd.measured)}</td>"
                  f"<td>{e(', '.join(fd.statuses))}</td><td>{'yes' if fd.agrees else 'NO'}</td></tr>"
                  for fd in codesign.finite_differences)
    bounds = "".join(f"<li>{e(b.label)} at its {b.at_bound} bound: the bound, not the physics, decides it</li>"
                     for b in codesign.at_bounds)
    chosen = codesign.chosen.name() if codesign.chosen is not None else "none"
    fd_step = codesign.finite_differences[0].step_log if codesign.finite_differences else None
    return f"""<h2>Co-design of springs and lever ratios</h2>
<p>Baseline (the problem's own K and n_p, solved with its continuation, starts and tolerances):
{num(codesign.baseline_objective, '.6g')}; relaxed optimum (K and n_p continuous): {num(codesign.relaxed_objective, '.6g')};
the reported discrete design ({e(chosen)}), solved as an ordinary problem: {num(codesign.final_objective, '.6g')}:
{e(codesign.comparison())}. Available n_p:
{e(', '.join(f'{c:g}' for c in codesign.lever_ratio_choices))}.
The design as a problem file: <a href="codesigned.yaml">codesigned.yaml</a>.</p>
{f'<ul>{bounds}</ul>' if bounds else ''}
<table><tr><th>parameter</th><th>bounds</th><th>baseline</th><th>relaxed</th><th>reported</th><th>at a bound</th>
<th>bound multiplier at the relaxation [objective per unit log bound; + upper]</th><th>d J / d log p at the reported design</th></tr>
{rows}</table>
<h3>Discrete designs tried</h3>
<table><tr><th>lever ratios</th><th>springs at their optimum [N m/rad]</th><th>IPOPT status</th><th>iterations</th>
<th>objective</th><th>wall [s]</th></tr>{cands}</table>
<h3>Sensitivity check</h3>
<p>{e(codesign.sensitivity_method)}{f' (step {fd_step:g} in log p)' if fd_step else ''}; agreement: within
{100 * codesign.finite_differences[0].tolerance if codesign.finite_differences else 0:g} % or both below
1 % of the objective per unit of log p (a stationary entry).</p>
<table><tr><th>entry</th><th>multipliers</th><th>finite difference</th><th>re-solves</th><th>agrees</th></tr>{fds}</table>
<p>Closed-loop re-simulation: {e(codesign.gains_rule)}; gains used: {e(_gains_text(codesign.gains))}.</p>
<table><tr><th>solve</th><th>IPOPT status</th><th>iterations</th><th>objective</th><th>wall [s]</th></tr>{solves}</table>
<p>Published co-design results beside this one (what is and is not comparable): the guide docs/codesign.md of
biped_ocp, section "Beside published co-design results". The lever ratio changes no mass, inertia or friction of
the robot here: a design at a large n_p is not charged for them.</p>"""


def _gains_text(gains: dict) -> str:
    """``kp hip 355.6, knee 355.6, ankle 14.22 N m/rad; kd ... N m s/rad``."""
    units = {"kp": "N m/rad", "kd": "N m s/rad"}
    return "; ".join(f"{k} " + ", ".join(f"{g} {v:.4g}" for g, v in gains[k].items()) + f" {units[k]}"
                     for k in ("kp", "kd") if k in gains)


def _limits_html(outcome) -> str:
    """The design verdict on the re-simulated cycle with every limit's row, and what the OCP imposed."""
    e = html.escape
    d = outcome.design
    head = f"<p>{e(_capitalized(outcome.design_line()))}.</p>"
    rows = "" if d is None else "".join(
        f"<tr><td>{e(r.where)}</td><td>{e(r.name)}</td><td>{r.demand:.4g}</td><td>{r.rating:.4g}</td>"
        f"<td>{e(r.unit)}</td><td>{'' if r.utilization != r.utilization else format(r.utilization, '.3f')}</td>"
        f"<td>{e(r.status)}</td><td>{e(r.source)}</td></tr>" for r in d.limits)
    table = "" if d is None else ("<table><tr><th>where</th><th>limit</th><th>demand</th><th>rating</th><th>unit</th>"
                                  f"<th>utilization</th><th>status</th><th>rating source</th></tr>{rows}</table>")
    imposed = "".join(f"<tr><td>{e(k)}</td><td>{e(v)}</td></tr>" for k, v in outcome.limits.imposed.items())
    return (head + table + "<p>Imposed on the OCP at the collocation points (ocp.constraints.ratings):</p>"
            f"<table><tr><th>limit</th><th>rating imposed, or why not</th></tr>{imposed}</table>")


def running_html(metrics) -> str:
    """The running gait's figures (step length, speed, flight time, peak vertical GRF), or '' for hopping."""
    gait = metrics.gait
    if gait is None:
        return ""
    feet = ", ".join(f"{html.escape(f)} {v:.2f}" for f, v in gait.peak_vertical_grf_bw_by_foot.items())
    volts = ", ".join(f"{html.escape(j)} {v:.2f} V" for j, v in metrics.peak_voltage_v.items())
    return (f"<h2>Running gait</h2><p>Average forward speed {gait.average_speed_m_per_s:.3f} m/s, step length "
            f"{gait.step_length_m:.3f} m, cycle {metrics.cycle_time_s * 1000:.1f} ms (two steps), flight "
            f"per step {gait.flight_time_per_step_s * 1000:.1f} ms (total vertical GRF below 0.1 % BW), peak "
            f"vertical GRF {gait.peak_vertical_grf_bw:.2f} BW (by foot: {feet} BW); peak |U| per joint: "
            f"{volts}. Solved on half a cycle (right-foot stance) and unrolled with the legs swapped.</p>")


def _running_figure(pts, weight: float, path: Path) -> Path:
    """Base height and forward speed over the cycle, flight (no vertical GRF) shaded."""
    fig = Figure(figsize=(8, 3.6))
    ax = fig.add_subplot(111)
    names = list(pts.columns["q"])
    t = pts.time
    ax.plot(t, pts["q"][:, names.index("base_z")] * 100, label="base height [cm]")
    ax2 = ax.twinx()
    ax2.plot(t, pts["v"][:, names.index("base_x")], color="C1", label="forward speed [m/s]")
    air = pts["grf_z"].sum(axis=1) < 1e-3 * weight
    ax.fill_between(t, 0, 1, where=air, transform=ax.get_xaxis_transform(), color="0.85", label="flight")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("base height [cm]")
    ax2.set_ylabel("forward speed [m/s]")
    ax.set_title("Running: base height and forward speed (flight shaded)")
    ax.grid(alpha=0.3)
    fig.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return _save(fig, path)


def write_ocp_report(outcome, out_dir: Path) -> Path:
    """Write the OCP report folder (staged: the previous report stays until this one is complete); returns it."""
    with StagedReport(out_dir, "ocp") as staged:
        _ocp_files(outcome, staged.folder)
        return staged.commit()


def _figures(outcome, out_dir: Path) -> list[Path]:
    """The OCP report's figures, drawn into ``out_dir``, in page order."""
    pts, nodes = outcome.points, outcome.nodes
    act = pts.columns["voltage"]
    supply = outcome.metadata.supply_voltage_v
    figs = []
    tu = nodes.time
    u = nodes["u"]
    if len(u) == 2 * len(tu) - 1:  # Hermite-Simpson: voltages at the nodes and the interval midpoints
        step_t = np.empty(len(u))
        step_t[0::2], step_t[1::2] = tu, 0.5 * (tu[:-1] + tu[1:])
        title, held = "Optimal motor voltages (at the nodes and interval midpoints)", "default"
    else:  # Radau: one per interval, the last repeated at the cycle's end
        step_t, title, held = tu[:len(u)], "Optimal motor voltages (held per interval)", "steps-post"
    figs.append(_fig_lines(step_t, {j: u[:, i] for i, j in enumerate(act)}, "voltage [V]", title,
                           out_dir / "voltage.png", hlines=(supply, -supply), drawstyle=held))
    figs.append(_fig_lines(pts.time, {j: np.degrees(pts["q"][:, pts.columns["q"].index(j)]) for j in act},
                           "joint angle [deg]", "Joint angles", out_dir / "joint_angles.png"))
    w = outcome.metadata.mass_kg * 9.81
    figs.append(_fig_lines(pts.time, {f"{f} foot": pts["grf_z"][:, i] / w for i, f in enumerate(pts.columns["grf_z"])},
                           "vertical GRF [BW]", "Ground reaction force", out_dir / "grf.png"))
    figs.append(_fig_lines(pts.time, {c: pts["contact_z"][:, i] * 100 for i, c in enumerate(pts.columns["contact_z"])},
                           "height [cm]", "Contact point heights", out_dir / "contact_heights.png", hlines=(0.0,)))
    if outcome.metrics.gait is not None:
        figs.append(_running_figure(pts, w, out_dir / "running.png"))
    hist = outcome.solve.history
    if hist.get("obj"):
        fig = Figure(figsize=(8, 3.2))
        ax = fig.add_subplot(111)
        ax.semilogy(np.abs(hist["obj"]), label="|objective|")
        ax.semilogy(hist["inf_pr"], label="primal infeasibility")
        ax.semilogy(hist["inf_du"], label="dual infeasibility")
        ax.set_xlabel("IPOPT iteration (final stage)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Convergence")
        fig.tight_layout()
        figs.append(_save(fig, out_dir / "convergence.png"))
    rs = outcome.resimulation
    if rs is not None:
        names = list(pts.columns["q"])
        fig = Figure(figsize=(8, 3.6))
        ax = fig.add_subplot(111)
        for j in act:
            i = names.index(j)
            line, = ax.plot(rs.time, np.degrees(rs.optimum[:, i]), lw=1.2, label=f"{j} OCP")
            ax.plot(rs.time, np.degrees(rs.states[:, i]), ls="--", color=line.get_color(), lw=1.0, label=f"{j} sim")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("joint angle [deg]")
        ax.set_title(f"Open-loop re-simulation (CVODES): max joint error {rs.max_joint_error_deg:.2f} deg, "
                     f"base {rs.max_base_error_m * 1000:.1f} mm")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=4)
        fig.tight_layout()
        figs.append(_save(fig, out_dir / "resimulation.png"))
    cl = outcome.closed_loop
    if cl is not None:
        names = list(pts.columns["q"])
        fig = Figure(figsize=(8, 3.6))
        ax = fig.add_subplot(111)
        for j in act[:3]:
            i = names.index(j)
            line, = ax.plot(cl.time, np.degrees(cl.q_opt[:, i]), lw=1.2, label=f"{j} OCP (repeated)")
            ax.plot(cl.time, np.degrees(cl.q[:, i]), ls="--", color=line.get_color(), lw=1.0, label=f"{j} closed loop")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("joint angle [deg]")
        ax.set_title(f"Closed-loop re-simulation, {cl.cycles} cycles")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=3)
        fig.tight_layout()
        figs.append(_save(fig, out_dir / "closed_loop.png"))
    return figs


def _ocp_files(outcome, out_dir: Path) -> None:
    """Every file of the OCP report, into ``out_dir`` (the staging folder)."""
    figs = _figures(outcome, out_dir)
    pts, nodes = outcome.points, outcome.nodes
    pts.to_csv(out_dir / "trajectory.csv")
    pts.save_npz(out_dir / "trajectory.npz")
    nodes.save_npz(out_dir / "nodes.npz")
    summary = summary_dict(outcome)
    _json(summary, out_dir / "summary.json")
    groups = sorted(outcome.solve.groups, key=lambda g: -g.multiplier_sum)
    _json([g.to_dict() for g in groups], out_dir / "constraints.json")
    (out_dir / "index.html").write_text(_index_html(outcome, groups, figs), encoding="utf-8")
    cd = outcome.metadata.codesign
    if cd is not None and cd.problem_yaml:
        (out_dir / "codesigned.yaml").write_text(cd.problem_yaml, encoding="utf-8")


def _index_html(outcome, groups: list, figs: list[Path]) -> str:
    """The OCP report's page: status, figures of the optimum, stages, groups, limits, re-simulations."""
    m = outcome.metrics
    from biped_ocp.ocp.outcome import group_kind  # loaded already: the outcome came from it

    rows = "".join(f"<tr><td>{html.escape(g.name)}</td><td>{group_kind(g.name)}</td>"
                   f"<td>{html.escape(g.description)}</td><td>{g.size}</td>"
                   f"<td>{g.active}</td><td>{g.multiplier_sum:.4g}</td><td>{html.escape(g.where_active)}</td>"
                   f"<td>{g.max_violation:.2e}</td></tr>" for g in groups)
    vrows, mesh = _voltage_rows(outcome), _mesh_html(outcome)
    clear = m.clearance_mid_flight_m
    clearance = "not computed (no flight segment in the mesh)" if clear is None else f"{clear * 100:.2f} cm"
    stages = "".join(f"<tr><td>{html.escape(st.setting.text())}</td><td>{st.status}</td><td>{st.iterations}</td>"
                     f"<td>{st.objective:.5g}</td><td>{st.wall_time_s:.1f}</td><td>{html.escape(st.start)}</td>"
                     f"<td>{'yes' if st.kept else 'no: another start is reported'}</td></tr>"
                     for st in outcome.stages)
    status = {"ok": "solved", "failed": "NOT solved", "implausible": "solved, implausible",
              "unchecked": "solved, not re-simulated"}[outcome.verdict]
    reg = outcome.regularization_line() if outcome.success else ""
    regularization = f"<p class='unchecked'>{html.escape(_capitalized(reg))}.</p>" if reg else ""
    starts = _starts_html(outcome)
    para = {"ok": "", "failed": f"<p class='fail'>{html.escape(outcome.failure_paragraph())}</p>",
            "implausible": f"<p class='fail'>{html.escape(outcome.implausible_paragraph())}</p>",
            "unchecked": f"<p class='unchecked'>{html.escape(outcome.unchecked_paragraph())}</p>"}[outcome.verdict]
    resim = _resimulation_html(outcome)
    imgs = "".join(f"<p><img src='{p.name}' alt='{p.stem}'></p>" for p in figs)
    design_word = f"; design {outcome.design.status.upper()}" if outcome.design is not None else ""
    energy = ", ".join(f"{k} {v:.4g} J" for k, v in m.energy_j.items())
    smoothing = f"<p>{html.escape(_capitalized(m.work_smoothing.line()))}.</p>" \
        if m.work_smoothing is not None else ""
    body = f"""{page.head(f"{outcome.problem_name}: optimal control ({status}){design_word}")}
{_banner(outcome, status)}{para}
{starts}
<p>IPOPT status <b>{html.escape(outcome.solve.status)}</b>, {outcome.solve.iterations} iterations (final stage),
objective {outcome.solve.objective:.6g}; cycle {m.cycle_time_s * 1000:.1f} ms, flight (GRF below 0.1 % BW)
{m.flight_time_s * 1000:.1f} ms, clearance at mid-flight {clearance},
peak GRF {m.peak_grf_bw:.2f} BW; energies per cycle (both legs): {html.escape(energy)}.</p>
{smoothing}{running_html(m)}
<h2>Peak voltage per joint</h2><table><tr><th>joint</th><th>OCP [V]</th><th>pipeline step 3, settled cycle [V]</th></tr>{vrows}</table>
{mesh}
<h2>Continuation</h2><table><tr><th>stage (mesh; contact)</th><th>status</th><th>iterations</th><th>objective</th><th>wall [s]</th>
<th>start</th><th>reported</th></tr>{stages}</table>
<h2>Constraint groups and multipliers</h2>
<p>Sum of |multiplier|: objective decrease per unit relaxation of every bound of the group (group units).
Kind: a physical limit, the task asked for, a regularization bound (no physical limit: an optimum it decides is the
bound's), or the structure of the transcription.</p>{regularization}
<table><tr><th>group</th><th>kind</th><th>what</th><th>size</th><th>active</th><th>sum |multiplier|</th><th>largest at</th>
<th>max violation</th></tr>{rows}</table>
{codesign_html(outcome.metadata.codesign)}
<h2>Re-simulation</h2>{resim}
<h2>Limits of the units</h2>{_limits_html(outcome)}
<h2>Figures</h2>{imgs}
<p>Data: summary.json, constraints.json, trajectory.csv / trajectory.npz (collocation points), nodes.npz.</p>
{page.FOOT}"""
    return page.finish(body)


def _voltage_rows(outcome) -> str:
    """The table rows of the peak voltage [V] per joint: the optimum's and the pipeline's settled cycle's."""
    m = outcome.metrics
    pipe = outcome.metadata.pipeline_peak_voltage_v
    return "".join(f"<tr><td>{html.escape(j)}</td><td>{m.peak_voltage_v[j]:.2f}</td>"
                   f"<td>{pipe[j]:.2f}</td></tr>" if j in pipe else
                   f"<tr><td>{html.escape(j)}</td><td>{m.peak_voltage_v[j]:.2f}</td><td>not run</td></tr>"
                   for j in outcome.points.columns["voltage"])


def _mesh_html(outcome) -> str:
    """What the mesh check found, or that the peak voltages were not checked on a finer mesh."""
    check = outcome.mesh_check
    line = check.line() if check is not None else ""
    return (f"<p>{html.escape(_capitalized(line))}. The peak voltages are "
            "those at the collocation points of this mesh; where they move on the finer one, a sizing decision "
            "should use the finer mesh.</p>") if check is not None else \
        f"<p>Peak voltages at the collocation points of {outcome.metadata.intervals} intervals, not checked " \
        "on a finer mesh (<code>biped-ocp optimize --check-mesh</code> re-solves on twice the intervals).</p>"


def _starts_html(outcome) -> str:
    """The starts' line and, where some starts disagree, their paragraph."""
    line = outcome.metadata.starts_line()
    starts = f"<p>{html.escape(_capitalized(line))} (ocp.starts; every start's stages below).</p>" if line else ""
    if outcome.starts_paragraph():
        starts += f"<p class='unchecked'>{html.escape(outcome.starts_paragraph())}</p>"
    return starts


def _resimulation_html(outcome) -> str:
    """The open-loop re-simulation's agreement and energies [J], and the closed loop's errors."""
    rs, m = outcome.resimulation, outcome.metrics
    resim = (f"<p>Open-loop re-simulation over one cycle: {html.escape(rs.line())}. Energies along the simulated "
             "motion [J]: " + html.escape(", ".join(f"{k} {v:.4g} (optimum {m.energy_j[k]:.4g})"
                                                   for k, v in rs.energy_j.items())) + ".</p>") if rs else \
        "<p>No re-simulation (the solve failed or it was switched off).</p>"
    cl = outcome.closed_loop
    if cl is not None:
        resim += (f"<p>Closed loop (the pipeline's step-3 motor PD with the optimum's motor torques as feedforward) "
                  f"over {cl.cycles} cycles: max joint error {cl.max_joint_error_deg:.2f} deg (RMS "
                  f"{cl.rms_joint_error_deg:.2f} deg; tolerance {cl.tolerances['joint_deg']:g} deg), base "
                  f"{cl.max_base_error_m * 1000:.1f} mm (tolerance {cl.tolerances['base_m'] * 1000:g} mm), peak |U| "
                  f"{cl.max_voltage_v:.2f} V: {'within tolerance' if cl.within_tolerance else 'OUTSIDE tolerance'}.</p>")
    return resim


def _banner(outcome, status: str) -> str:
    """The verdict banner of an OCP report: the solve's status and the design verdict with its binding limit."""
    from biped_ocp.ocp.judge import verdict_margin  # loaded already: the outcome came from it

    d = outcome.design
    design = d.status if d is not None else "not assessed"
    level = ("bad" if outcome.verdict in ("failed", "implausible") or design == "infeasible" else
             "good" if outcome.verdict == "ok" and design == "feasible" else "neutral")
    head = f"Optimum {status}; design {design.upper()}" + (f", margin {verdict_margin(d)}, binding {d.binding}"
                                                           if d is not None and design != "not assessed" else "")
    badges = ((outcome.verdict, f"OCP {status}"), (design.replace(" ", "-"), f"design {design.upper()}"))
    detail = "" if d is None else (
        f"{len(d.not_rated)} limit(s) not rated (listed under Limits of the units)." if d.status == "not rated"
        else d.reason)
    return page.banner(f"{outcome.problem_name}: optimal control", level, head, detail.strip(), badges)
