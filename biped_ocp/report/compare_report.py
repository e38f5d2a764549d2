"""Side-by-side report of catalog units on one motion (``biped-ocp compare``).

Reads :class:`biped_ocp.sizing.outcome.UnitComparison` results only and writes ``out_dir``::

    index.html               the table below, per-limit utilization per joint (screen and step 3), figures
    comparison.csv           one row per unit: mass, margins, binding limits, energy, supply figures,
                             then every utilization as <group>:<check>:<screen|step3>
    summary.json             the same, nested
    torque_speed_<group>.png the units' motor torque-speed operating points (screen) with each voltage limit
    traces_<group>.png       step-3 voltage and current of the group's right-leg joint for every unit

The folder is written into a staging folder next to ``out_dir`` and moved into place when complete
(:class:`~biped_ocp.report.staging.StagedReport`); the previous comparison stays as it was until then.
"""

from __future__ import annotations

import base64
import csv
import html
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from biped_ocp.limits import LIMIT_NAMES  # noqa: E402
from biped_ocp.report import page  # noqa: E402
from biped_ocp.report.staging import StagedReport  # noqa: E402
from biped_ocp.results import write_json  # noqa: E402
from biped_ocp.sizing.outcome import UnitComparison  # noqa: E402

RPM = 2.0 * math.pi / 60.0
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray")


def write_compare_report(units: Sequence[UnitComparison], out_dir: str | Path, title: str = "Unit comparison") -> Path:
    """Write the comparison report; returns the path of index.html."""
    out_dir = Path(out_dir)
    with StagedReport(out_dir, "compare") as staged:
        tmp = staged.folder
        groups = list(units[0].n_p) if units else []
        figures = []
        for g in groups:
            figures.append(_torque_speed(units, g, tmp / f"torque_speed_{g}.png"))
            figures.append(_traces(units, g, tmp / f"traces_{g}.png"))
        _write_csv(units, groups, tmp / "comparison.csv")
        write_json(tmp / "summary.json", {"title": title, "units": [u.as_dict() for u in units]})
        (tmp / "index.html").write_text(_page(units, groups, figures, title), encoding="utf-8")
        staged.commit()
    return out_dir / "index.html"


def _scalar_columns(u: UnitComparison) -> dict[str, object]:
    s = u.supply
    return {
        "unit": u.label,
        "motor": u.motor,
        "gearhead": u.gearhead,
        "n_p": " ".join(f"{g}={v:g}" for g, v in u.n_p.items()),
        "mass per leg [kg]": u.mass_per_leg,
        "mass, robot [kg]": u.mass,
        "screen margin [1]": u.screen_margin,
        "screen binding": u.screen_binding,
        "step3 margin [1]": u.step3_margin,
        "step3 binding": u.step3_binding,
        "step3 status": u.status,
        "confirmed": int(u.confirmed),
        "screen energy per leg [J]": u.screen_energy,
        "max time at voltage limit [%]": max(u.time_at_voltage_limit_pct.values()),
        "max RMS tracking error [deg]": max(u.rms_tracking_error_deg.values()),
        "peak supply current [A]": s.peak_supply_current,
        "peak regenerated current [A]": s.peak_regenerated_current,
        "energy drawn [J]": s.positive_energy,
        "energy regenerated [J]": s.regenerated_energy,
        "bus voltage peak [V]": s.bus_voltage_peak,
        "bus capacitance [F]": s.capacitance,
    }


def _write_csv(units: Sequence[UnitComparison], groups: Sequence[str], path: Path) -> Path:
    rows = []
    for u in units:
        row = _scalar_columns(u)
        for g in groups:
            for c in LIMIT_NAMES:
                row[f"{g}:{c}:screen"] = u.screen_utilization.get(g, {}).get(c, math.nan)
                row[f"{g}:{c}:step3"] = u.step3_utilization.get(g, {}).get(c, math.nan)
        rows.append(row)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]) if rows else ["unit"])
        writer.writeheader()
        writer.writerows({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()} for r in rows)
    return path


def _torque_speed(units: Sequence[UnitComparison], group: str, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(10.0, 5.5))
    fig.subplots_adjust(left=0.09, right=0.6, top=0.9, bottom=0.1)
    peak = 0.0
    for u, color in zip(units, COLORS):
        s = next((x for x in u.signals if x.joint == group), None)
        if s is None:
            continue
        lim = s.limits
        w = np.linspace(-1.1, 1.1, 200) * max(float(np.max(np.abs(s.motor_speed))), 1e-9)
        for sign in (1.0, -1.0):
            tau = lim["torque_constant"] * (
                (sign * lim["supply_voltage"] - lim["back_emf_constant"] * w) / lim["resistance"]
                - lim["no_load_current"] * np.sign(w)
            )
            ax.plot(w / RPM, tau * 1e3, color=color, lw=1.0, ls="--")
        ax.plot(s.motor_speed / RPM, s.motor_torque * 1e3, ".", ms=2.0, color=color, label=f"{u.label} (n_p {s.n_p:g})")
        peak = max(peak, float(np.max(np.abs(s.motor_torque))) * 1e3)
    if peak > 0:
        ax.set_ylim(-1.6 * peak, 1.6 * peak)
    ax.set_xlabel("motor speed [rpm]")
    ax.set_ylabel("motor torque [mN m]")
    ax.set_title(f"{group}: operating points of the screen; dashed: each unit's voltage limit", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _traces(units: Sequence[UnitComparison], group: str, path: Path) -> Path:
    fig, (ax_u, ax_i) = plt.subplots(2, 1, figsize=(10.0, 5.5), sharex=True)
    fig.subplots_adjust(left=0.09, right=0.64, top=0.9, bottom=0.1, hspace=0.12)
    for u, color in zip(units, COLORS):
        j = next(
            (k for k, name in enumerate(u.joints) if name.startswith(group) and name.endswith("_r")),
            next((k for k, name in enumerate(u.joints) if name.startswith(group)), None),
        )
        if j is None or u.time.size == 0:
            continue
        ax_u.plot(u.time, u.voltage[:, j], color=color, lw=0.9, label=f"{u.label} ({u.joints[j]})")
        ax_i.plot(u.time, u.current[:, j], color=color, lw=0.9)
    ax_u.set_ylabel("voltage U [V]")
    ax_i.set_ylabel("current i [A]")
    ax_i.set_xlabel("time [s]")
    ax_u.set_title(f"{group}: step-3 voltage and current", fontsize=9)
    for ax in (ax_u, ax_i):
        ax.grid(alpha=0.3)
    ax_u.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _num(value: object, digits: int = 3) -> str:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return "-" if not math.isfinite(value) else f"{value:.{digits}g}"
    return html.escape(str(value))


def _banner(units: Sequence[UnitComparison], title: str) -> str:
    """The verdict banner: how many units step 3 confirms, each unit's design verdict and binding limit."""
    good = sum(u.confirmed for u in units)
    level = "good" if units and good == len(units) else ("bad" if good == 0 else "mixed")
    detail = "; ".join(f"{u.label} (n_p {', '.join(f'{g} {v:g}' for g, v in u.n_p.items())}): design "
                       f"{u.step3.status.upper() if u.step3 else 'NOT ASSESSED'}, margin {u.step3_margin:+.3f}, "
                       f"binding {u.step3_binding}" for u in units)
    return page.banner(title, level, f"{good} of {len(units)} units confirmed by step 3 (every limit holds on the "
                       "simulated trajectory)", detail)


def _heading(u: UnitComparison) -> str:
    """A unit's column heading: motor + gearhead and its n_p (two columns may differ in n_p only)."""
    n_p = ", ".join(f"{g} {v:g}" for g, v in u.n_p.items())
    return f"{html.escape(u.label)}<br><span class='note'>n_p {html.escape(n_p)}</span>"


def _summary_table(units: Sequence[UnitComparison]) -> str:
    """One column per unit, one row per figure (a wide table of many units scrolls sideways)."""
    columns = [_scalar_columns(u) for u in units]
    names = list(columns[0]) if columns else []
    rows = []
    for name in names[1:]:
        cells = []
        for col in columns:
            v = col[name]
            text = page.yes_no(v) if name == "confirmed" else _num(v)
            cells.append(f"<td class='t'>{text}</td>" if isinstance(v, str) else f"<td>{text}</td>")
        rows.append(f"<tr><td class='t'>{html.escape(name)}</td>{''.join(cells)}</tr>")
    head = "".join(f"<th>{_heading(u)}</th>" for u in units)
    return f"<table><tr><th>unit</th>{head}</tr>{''.join(rows)}</table>"


def _page(units: Sequence[UnitComparison], groups: Sequence[str], figures: Sequence[Path], title: str) -> str:
    parts = [
        page.head(title),
        _banner(units, title),
        "<p>Each unit on every joint, screened at its n_p (demand / limit; the screen uses the stiff robot's "
        "joint torques) and simulated by step 3 of the pipeline with that unit, every limit checked on the "
        "trajectory. Tables: <a href='comparison.csv'>comparison.csv</a>, <a href='summary.json'>summary.json</a>."
        "</p>",
        "<h2>Units side by side</h2>",
        _summary_table(units),
    ]
    for g in [*groups, "robot"]:
        parts.append(
            f"<h2>{html.escape(g)}: utilization per limit (screen / step 3)</h2><table><tr><th rowspan='2'>limit</th>"
            + "".join(f"<th colspan='2'>{_heading(u)}</th>" for u in units)
            + "</tr><tr>" + "<th>screen</th><th>step 3</th>" * len(units) + "</tr>"
        )
        for c in LIMIT_NAMES:
            if all(c not in u.screen_utilization.get(g, {}) and c not in u.step3_utilization.get(g, {}) for u in units):
                continue  # not a limit of this group
            cells = []
            for u in units:
                screen_value = u.screen_utilization.get(g, {}).get(c, math.nan)
                for v in (screen_value, u.step3_utilization.get(g, {}).get(c, math.nan)):
                    cls = " class='bad'" if math.isfinite(v) and v > 1 else ""
                    cells.append(f"<td{cls}>{_num(v)}</td>")
            parts.append(f"<tr><td class='t'>{c}</td>{''.join(cells)}</tr>")
        parts.append("</table>")
    for fig in figures:
        data = base64.b64encode(fig.read_bytes()).decode("ascii")
        parts.append(f"<img src='data:image/png;base64,{data}' alt='{html.escape(fig.name)}'>")
    parts.append(page.FOOT)
    return page.finish("\n".join(parts))
