"""The pipeline report folder: figures, summary.json, time series as CSV and an index.html.

:func:`write_pipeline_report` reads a :class:`~biped_ocp.results.PipelineResult` (and, optionally,
the verification residuals and an HTML fragment from the caller) and writes::

    out_dir/
      index.html                 self-contained page (inline CSS, images by relative path)
      summary.json               metrics + status + integrator stats + metadata (+ verification)
      timeseries_stiff.csv       step 1, one column per signal component, unit-suffixed headers
      timeseries_computed.csv    step 2
      timeseries_elastic.csv     step 3
      timeseries_reference.csv   q_d, dq_d, ddq_d (and the human GRF for running)
      timeseries_*.npz           the same trajectories, lossless (``Trajectory.load_npz``)
      fig5.png                   combined Fig.-5-style figure
      grf.png, angles_<group>.png, torque_voltage_<group>.png, filmstrip.png
      animation.gif, animation_0.25x.gif   (when ``animation`` is true)

Everything is written into a hidden temporary sibling directory which replaces ``out_dir`` only
when complete; on an exception the temporary directory is removed and an existing ``out_dir`` is
left as it was, so nothing half-written is ever left looking like a result.

A failed result (``status == "failed"``) still gets a complete report, marked FAILED with the
integrator's messages; its figures and metrics cover the part that was integrated, and a figure
that cannot be drawn from the truncated record is listed with the reason instead.
"""

from __future__ import annotations

import html
import json
import os
import shutil
import tempfile
import uuid
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

from biped_ocp.metrics import json_ready, pipeline_metrics, summary_table
from biped_ocp.report import figures
from biped_ocp.results import PipelineResult, Trajectory

#: Format tag written into summary.json.
SUMMARY_FORMAT = "biped_ocp.pipeline_report/1"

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
.ok{background:#2e7d32}.failed{background:#c62828}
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


def _verification_html(verification: dict | None) -> str:
    if not verification:
        return '<p class="note">No verification residuals were supplied with this result.</p>'
    residual_rows, other = [], []
    for key, val in verification.items():
        if isinstance(val, dict) and "max_abs" in val:
            residual_rows.append((key, _num(val.get("max_abs")), _num(val.get("rms")), _num(val.get("scale")),
                                  _num(val.get("max_rel")), val.get("unit", "")))
        else:
            other += _flatten(val, key)
    parts = []
    if residual_rows:
        parts.append(_table(("residual", "max |r|", "RMS r", "scale", "max |r| / scale", "unit"), residual_rows))
    if other:
        rows = [(k, json.dumps(json_ready(v)) if isinstance(v, (list, tuple)) else _num(v, "{:.4g}"))
                for k, v in other]
        parts.append(_table(("item", "value"), rows))
    return "\n".join(parts)


def _stats_html(result: PipelineResult) -> str:
    rows = [(step, f"{s.wall_time_s:.3f}", s.steps, s.rhs_evaluations, "yes" if s.success else "NO", s.message or "")
            for step, s in result.stats.items()]
    md = result.metadata
    settings = [("integrator", json.dumps(md.get("integrator"))), ("derivative filter", json.dumps(md.get("derivative_filter"))),
                ("pipeline wall time [s]", _num(md.get("wall_time_s"), "{:.3f}")),
                ("requested duration [s]", _num(md.get("duration_s"), "{:g}"))]
    return (_table(("step", "wall time [s]", "steps", "RHS evaluations", "reached the end", "message"), rows)
            + _table(("setting", "value"), settings))


def _figure_html(name: str, caption: str, drawn: dict[str, str | None]) -> str:
    if name not in drawn:
        return ""
    err = drawn[name]
    if err is not None:
        return f'<p class="missing">{_e(name)} not drawn: {_e(err)}</p>'
    return f'<figure><img src="{_e(name)}" alt="{_e(caption)}"><figcaption>{_e(caption)}</figcaption></figure>'


def _index_html(result: PipelineResult, metrics: dict[str, Any], drawn: dict[str, str | None],
                extra_html: str, files: list[str]) -> str:
    md = result.metadata
    failed = result.status != "ok"
    status = "FAILED" if failed else "OK"
    title = f"{result.problem_name}: three-step pipeline report"
    el_end = float(result.elastic.time[-1]) if result.elastic.time.size else 0.0
    parts = [f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{_e(title)} ({status})</title>',
             f"<style>{_CSS}</style></head><body>",
             f'<h1>{_e(result.problem_name)} <span class="badge {"failed" if failed else "ok"}">{status}</span></h1>',
             f"<p>{_e(md.get('description', ''))}</p>",
             '<nav><a href="#summary">key figures</a><a href="#reproduction">reproduction</a>'
             '<a href="#figures">figures</a><a href="#verification">verification</a>'
             '<a href="#integrator">integrator</a><a href="#files">files</a></nav>']
    if failed:
        msgs = "".join(f"<li>{_e(m)}</li>" for m in md.get("messages", [])) or "<li>(no message)</li>"
        parts.append(f'<div class="banner"><b>FAILED</b>: the pipeline did not integrate to the end. '
                     f"The elastic robot reached t = {el_end:.4f} s of {_e(md.get('duration_s'))} s; "
                     f"figures and key figures cover the integrated part only and are not a result."
                     f"<ul>{msgs}</ul></div>")
    parts.append("<h2>Problem</h2>")
    parts.append(_table(("item", "value"), [
        ("problem", result.problem_name), ("motion", md.get("motion", "")),
        ("actuated joints", ", ".join(md.get("actuated", []))), ("mass [kg]", _num(md.get("mass_kg"), "{:.3f}")),
        ("supply voltage [V]", _num(md.get("supply_voltage_v"), "{:g}")),
        ("duration requested / integrated [s]", f"{_num(md.get('duration_s'), '{:g}')} / {el_end:.4f}"),
    ]))
    parts.append(f"<h3>Reference motion (provenance)</h3><pre>{_e(md.get('reference', ''))}</pre>")

    parts.append('<h2 id="summary">Key figures</h2>')
    parts.append('<p class="note">Elastic robot (step 3) unless stated; joint-side quantities are reflected '
                 "through the total ratio z = n_g n_p. BW = body weight "
                 f"({metrics['body_weight_n']:.1f} N). Time at the voltage limit: share of the record with "
                 "|U_cmd| &ge; supply. GRF humps: local maxima with height and prominence &ge; "
                 f"{100 * metrics['definitions']['hump_fraction_of_phase_peak']:.0f} % of their contact phase's "
                 "peak, one figure per contact phase in time order.</p>")
    if not metrics.get("motor_side_torque_available"):
        parts.append('<p class="note">Motor-side torques need the total ratio and gear efficiency per joint '
                     '(<code>metadata["actuators"]</code>); this result does not carry them, so torques are '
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
    for g in figures.GROUPS:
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
    parts.append(_verification_html(metrics.get("verification")))
    parts.append('<h2 id="integrator">Integrator</h2>')
    parts.append(_stats_html(result))
    parts.append('<h2 id="files">Files</h2><ul>'
                 + "".join(f'<li><a href="{_e(f)}">{_e(f)}</a></li>' for f in files) + "</ul>")
    parts.append("</body></html>")
    return "\n".join(parts)


# ------------------------------------------------------------------------------------------ writer


def _draw(drawn: dict[str, str | None], out: Path, name: str, result: PipelineResult,
          fn: Callable[[Path], Any]) -> None:
    """Draw one figure; a failed result's figure may fail on its truncated record (recorded, not raised)."""
    try:
        fn(out / name)
        drawn[name] = None
    except Exception as exc:  # noqa: BLE001 - only for failed results, reported in the page
        if result.success:
            raise
        drawn[name] = f"{type(exc).__name__}: {exc}"
        (out / name).unlink(missing_ok=True)


def _replace_dir(tmp: Path, out_dir: Path) -> None:
    """Move the finished ``tmp`` to ``out_dir``, replacing an existing one."""
    if out_dir.exists():
        old = out_dir.parent / f".{out_dir.name}.{uuid.uuid4().hex[:8]}.old"
        out_dir.rename(old)
        try:
            tmp.rename(out_dir)
        except BaseException:
            old.rename(out_dir)
            raise
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out_dir)


def write_pipeline_report(result: PipelineResult, out_dir: Path, verification: dict | None = None,
                          animation: bool = True, extra_html: str = "") -> Path:
    """Write the report folder of a pipeline result.

    Parameters
    ----------
    result : PipelineResult
        Output of :func:`biped_ocp.pipeline.run.run_pipeline` (ok or failed).
    out_dir : Path
        Report folder, e.g. ``reports/<problem file stem>``; replaced as a whole when complete.
    verification : dict, optional
        Residuals (:mod:`biped_ocp.verify`), stored verbatim in summary.json and tabulated.
    animation : bool
        Also write the stick-figure GIFs (real time and 0.25x).
    extra_html : str
        HTML fragment inserted in the page's "Reproduction of the paper" section (trusted, not escaped).

    Returns
    -------
    Path
        ``out_dir``.
    """
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".partial", dir=out_dir.parent))
    try:
        os.chmod(tmp, 0o755)
        metrics = pipeline_metrics(result, verification)
        files = []
        for step, traj in (("stiff", result.stiff), ("computed", result.computed), ("elastic", result.elastic),
                           ("reference", result.reference)):
            name = f"timeseries_{step}.csv"
            write_timeseries_csv(traj, tmp / name)
            files.append(name)
            traj.save_npz(tmp / f"timeseries_{step}.npz")  # lossless, for reloading with Trajectory.load_npz
            files.append(f"timeseries_{step}.npz")

        drawn: dict[str, str | None] = {}
        _draw(drawn, tmp, "fig5.png", result, lambda p: figures.fig5_figure(result, p))
        _draw(drawn, tmp, "grf.png", result, lambda p: figures.grf_figure(result, p))
        for g in figures.GROUPS:
            _draw(drawn, tmp, f"angles_{g}.png", result, lambda p, g=g: figures.angle_figure(result, g, p))
            _draw(drawn, tmp, f"torque_voltage_{g}.png", result,
                  lambda p, g=g: figures.torque_voltage_figure(result, g, p))
        _draw(drawn, tmp, "filmstrip.png", result, lambda p: figures.filmstrip_figure(result, p))
        if animation:
            _draw(drawn, tmp, "animation.gif", result, lambda p: figures.stick_animation(result, p, speed=1.0))
            _draw(drawn, tmp, "animation_0.25x.gif", result, lambda p: figures.stick_animation(result, p, speed=0.25))
        files += [n for n, err in drawn.items() if err is None]

        summary = {
            "format": SUMMARY_FORMAT,
            "problem": result.problem_name,
            "status": result.status,
            "messages": list(result.metadata.get("messages", [])),
            "metrics": metrics,
            "stats": {k: asdict(v) for k, v in result.stats.items()},
            "metadata": result.metadata,
            "figures_not_drawn": {k: v for k, v in drawn.items() if v is not None},
        }
        files.insert(0, "summary.json")
        (tmp / "summary.json").write_text(json.dumps(json_ready(summary), indent=2, allow_nan=False), encoding="utf-8")
        (tmp / "index.html").write_text(_index_html(result, metrics, drawn, extra_html, files), encoding="utf-8")
        _replace_dir(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir
