"""HTML report of a batch sweep: counts, feasibility maps, Pareto fronts, best designs, failures.

Reads plain result rows only (as :meth:`biped_ocp.batch.store.Store.rows` returns them): each
with ``params`` (axis values), ``status``, ``feasible``, ``margin``, ``binding``, ``mass_kg``,
``energy_j`` and ``figures`` (with ``figures["joints"][group]`` holding that joint's ``motor``,
``gearhead``, ``n_p``, ``k``, ``margin``, ``binding`` and ``feasible``).
"""

from __future__ import annotations

import html
import math
from collections import defaultdict
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from biped_ocp.report import page  # noqa: E402

#: Heat maps per figure (one row of joint maps per unit).
UNITS_PER_FIGURE = 8
_PALETTE = ["#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1", "#ff9da7", "#9c755f",
            "#bab0ac"]


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else str(v)
    return str(v)


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated when both coordinates are minimized, by the first coordinate."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _cells(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, str], dict[tuple[float, float], dict[str, Any]]]:
    """(unit, joint) -> (n_p, K) -> the joint's record with the best margin among the designs in that cell."""
    out: dict[tuple[str, str], dict[tuple[float, float], dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        if r["status"] != "ok":
            continue
        for group, j in (r["figures"].get("joints") or {}).items():
            if j.get("n_p") is None or j.get("k") is None:
                continue
            unit = f"{j.get('motor')} + {j.get('gearhead')}"
            key = (float(j["n_p"]), float(j["k"]))
            prev = out[(unit, group)].get(key)
            m = j.get("margin")
            if prev is None or (m is not None and (prev.get("margin") is None or m > prev["margin"])):
                out[(unit, group)][key] = j
    return out


def feasibility_maps(rows: Sequence[dict[str, Any]], folder: Path, max_units: int = 48) -> list[tuple[Path, str]]:
    """n_p x K maps per unit and joint, cells coloured by the binding limit, feasible cells outlined.

    Units are ordered by their best worst-joint margin; at most ``max_units`` are drawn.

    Returns
    -------
    list of (Path, str)
        PNG files and captions.
    """
    cells = _cells(rows)
    if not cells:
        return []
    joints = list(dict.fromkeys(g for (_, g) in cells))
    units = list(dict.fromkeys(u for (u, _) in cells))

    def unit_score(u: str) -> float:
        best = -math.inf
        for key in set(k for g in joints for k in cells.get((u, g), {})):
            ms = [cells[(u, g)][key].get("margin") for g in joints if key in cells.get((u, g), {})]
            ms = [m for m in ms if m is not None]
            if ms:
                best = max(best, min(ms))
        return best

    units.sort(key=unit_score, reverse=True)
    shown = units[:max_units]
    limits = sorted({str(c.get("binding")) for cell in cells.values() for c in cell.values()})
    colour = {b: _PALETTE[i % len(_PALETTE)] for i, b in enumerate(limits)}
    out = []
    for start in range(0, len(shown), UNITS_PER_FIGURE):
        part = shown[start:start + UNITS_PER_FIGURE]
        fig, axes = plt.subplots(len(part), len(joints), figsize=(3.6 * len(joints), 1.7 * len(part) + 1.2),
                                 squeeze=False, layout="constrained")
        for ui, unit in enumerate(part):
            for ji, group in enumerate(joints):
                ax = axes[ui][ji]
                data = cells.get((unit, group), {})
                n_ps = sorted({k[0] for k in data})
                ks = sorted({k[1] for k in data})
                ax.set_xlim(-0.5, max(len(n_ps), 1) - 0.5)
                ax.set_ylim(-0.5, max(len(ks), 1) - 0.5)
                for (n_p, k), j in data.items():
                    x, y = n_ps.index(n_p), ks.index(k)
                    feasible = bool(j.get("feasible"))
                    ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor=colour[str(j.get("binding"))],
                                           alpha=1.0 if feasible else 0.45, edgecolor="black" if feasible else "white",
                                           linewidth=2.0 if feasible else 0.5))
                    m = j.get("margin")
                    ax.text(x, y, "" if m is None else f"{m:+.2f}", ha="center", va="center", fontsize=7)
                ax.set_xticks(range(len(n_ps)), [f"{v:g}" for v in n_ps], fontsize=7)
                ax.set_yticks(range(len(ks)), [f"{v:g}" for v in ks], fontsize=7)
                if ui == len(part) - 1:
                    ax.set_xlabel("n_p [1]", fontsize=8)
                if ji == 0:
                    ax.set_ylabel("K [N m/rad]", fontsize=7)
                ax.set_title(f"{group}: {unit}", fontsize=7)
        handles = [Patch(facecolor=colour[b], label=b) for b in limits]
        handles.append(Patch(facecolor="white", edgecolor="black", linewidth=2, label="feasible (outlined, opaque)"))
        fig.legend(handles=handles, loc="outside lower center", ncol=min(4, len(handles)), fontsize=7, frameon=False)
        fig.suptitle("Binding limit per joint and design (cell text: margin = 1 - highest utilization)", fontsize=9)
        path = folder / f"feasibility_{start // UNITS_PER_FIGURE + 1}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        out.append((path, f"Feasibility maps, units {start + 1}-{start + len(part)} of {len(shown)}"
                          + (f" (best {len(shown)} of {len(units)} units by margin)" if len(units) > len(shown)
                             else "")))
    return out


def pareto_figure(rows: Sequence[dict[str, Any]], folder: Path) -> tuple[Path, str] | None:
    """Mass vs energy and mass vs margin, the fronts of the feasible designs (of all, if none is feasible)."""
    pts = [r for r in rows if r["status"] == "ok" and r.get("mass_kg") is not None and r.get("energy_j") is not None]
    if not pts:
        return None
    feasible = [r for r in pts if r.get("feasible")]
    base = feasible or pts
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, sign, label in ((a1, "energy_j", 1, "electrical energy drawn [J]"),
                                 (a2, "margin", -1, "margin (1 - highest utilization)")):
        usable = [r for r in pts if r.get(key) is not None]
        inf = [r for r in usable if not r.get("feasible")]
        ok = [r for r in usable if r.get("feasible")]
        ax.scatter([r["mass_kg"] for r in inf], [r[key] for r in inf], s=10, c="#bbbbbb", label="infeasible")
        ax.scatter([r["mass_kg"] for r in ok], [r[key] for r in ok], s=14, c="#4e79a7", label="feasible")
        cand = [r for r in (feasible or usable) if r.get(key) is not None]
        front = pareto_front([(r["mass_kg"], sign * r[key]) for r in cand])
        ax.plot([cand[i]["mass_kg"] for i in front], [cand[i][key] for i in front], "-o", c="#e15759", ms=4,
                label="Pareto front" + ("" if feasible else " (all designs: none feasible)"))
        ax.set_xlabel("actuator mass, motors + gearheads [kg]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{len(base)} {'feasible' if feasible else ''} designs of {len(rows)}", fontsize=9)
    fig.tight_layout()
    path = folder / "pareto.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path, "Pareto fronts: actuator mass against energy (both minimized) and against margin (maximized)"


def frontier_figure(rows: Sequence[dict[str, Any]], folder: Path) -> tuple[Path, str] | None:
    """The task frontier of OCP jobs that maximize the clearance: per design, the highest hop found with the
    motion optimized for it (feasible designs filled), against its actuator mass."""
    pts = [r for r in rows if r["status"] == "ok" and (r.get("figures") or {}).get("maximized") == "clearance"
           and r["figures"].get("clearance_mid_flight_m") is not None and r.get("mass_kg") is not None
           and r["figures"].get("verdict") == "ok"]
    if not pts:
        return None
    fig, ax = plt.subplots(figsize=(8, 4.6))
    for ok, style in ((False, dict(facecolors="none", edgecolors="#999999")), (True, dict(c="#4e79a7"))):
        sel = [r for r in pts if bool(r.get("feasible")) == ok]
        ax.scatter([r["mass_kg"] for r in sel], [100 * r["figures"]["clearance_mid_flight_m"] for r in sel], s=22,
                   label="every limit holds" if ok else "a limit exceeded on the re-simulation", **style)
    for r in pts:
        ax.annotate(" ".join(str(v) for v in r["params"].values())[:28], (r["mass_kg"],
                    100 * r["figures"]["clearance_mid_flight_m"]), fontsize=6, alpha=0.7)
    ax.set_xlabel("actuator mass, motors + gearheads, both legs [kg]")
    ax.set_ylabel("highest clearance found at mid-flight [cm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = folder / "frontier.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path, (f"Task frontier of {len(pts)} designs: the highest hop found with the motion optimized for each "
                  "(the best found over its starts, not a bound), against its actuator mass")


def rank(rows: Sequence[dict[str, Any]], objective: str) -> list[dict[str, Any]]:
    """Designs that ran, best first: the feasible ones by ``objective`` (``mass``, ``energy``,
    ``margin``; ties by margin), then the infeasible ones closest to feasible (largest margin)."""
    ok = [r for r in rows if r["status"] == "ok" and r.get("feasible")]
    near = sorted((r for r in rows if r["status"] == "ok" and not r.get("feasible")),
                  key=lambda r: -(r.get("margin") if r.get("margin") is not None else -math.inf))

    def key(r: dict[str, Any]) -> tuple:
        m = -(r.get("margin") if r.get("margin") is not None else -math.inf)
        if objective == "margin":
            return (m,)
        v = r.get("mass_kg" if objective == "mass" else "energy_j")
        return (v if v is not None else math.inf, m)

    return sorted(ok, key=key) + near


def _figure_sections(figs: list, par: tuple | None, front: tuple | None) -> list[str]:
    """The feasibility maps, the Pareto front and the task frontier (when drawn): HTML parts."""
    e = html.escape
    parts = ["<h2>Feasibility maps</h2>"]
    if figs:
        parts.append("<p>One row per motor-gear unit, one map per joint: n_p across, spring stiffness K up; the colour "
                     "is the binding limit (the check with the highest utilization), feasible designs are opaque and "
                     "outlined, the number is the margin. Where other axes vary too, a cell shows the best of its "
                     "designs.</p>")
        parts += [f"<figure><img src='figures/{e(p.name)}'><figcaption>{e(c)}</figcaption></figure>" for p, c in figs]
    else:
        parts.append("<p>No per-joint records to map.</p>")
    parts.append("<h2>Pareto front</h2>")
    parts.append(f"<figure><img src='figures/{e(par[0].name)}'><figcaption>{e(par[1])}</figcaption></figure>"
                 if par else "<p>No design has both a mass and an energy figure (explicit units have no catalog "
                             "mass).</p>")
    if front is not None:
        parts.append("<h2>Task frontier</h2>")
        parts.append(f"<figure><img src='figures/{e(front[0].name)}'><figcaption>{e(front[1])}</figcaption></figure>")
    return parts


def _best_designs(ranked: list, params: list[str], links: dict[str, str], objective: str) -> list[str]:
    """The table of the best designs by ``objective``, each linked to its full report: HTML parts."""
    e = html.escape
    parts = [f"<h2>Best designs by {e(objective)}</h2>"]
    if ranked and not ranked[0].get("feasible"):
        parts.append("<p>No design is feasible; these are the closest (largest margin).</p>")
    if not ranked:
        return [*parts, "<p>No design ran to its end.</p>"]
    parts.append("<table><tr><th>#</th>" + "".join(f"<th>{e(p)}</th>" for p in params)
                 + "<th>feasible</th><th>mass [kg]</th><th>energy [J]</th><th>margin</th><th>binding</th>"
                 "<th>report</th></tr>")
    for i, r in enumerate(ranked, 1):
        link = links.get(r["id"])
        parts.append(f"<tr><td>{i}</td>" + "".join(f"<td>{e(_fmt(r['params'].get(p)))}</td>" for p in params)
                     + f"<td>{page.yes_no(r.get('feasible'))}</td>"
                     f"<td>{_fmt(r.get('mass_kg'))}</td><td>{_fmt(r.get('energy_j'))}</td>"
                     f"<td>{_fmt(r.get('margin'))}</td><td>{e(_fmt(r.get('binding')))}</td>"
                     + (f"<td><a href='{e(link)}'>full report</a></td>" if link else "<td></td>") + "</tr>")
    parts.append("</table>")
    return parts


def _failed_jobs(rows: Sequence[dict[str, Any]], params: list[str]) -> list[str]:
    """The failed and timed-out jobs (the first 50) with their errors: HTML parts (none when all ran)."""
    e = html.escape
    bad = [r for r in rows if r["status"] != "ok"]
    if not bad:
        return []
    parts = [f"<h2>Failed and timed-out jobs ({len(bad)})</h2><table><tr><th>#</th>"
             + "".join(f"<th>{e(p)}</th>" for p in params) + "<th>status</th><th>error</th></tr>"]
    for r in bad[:50]:
        parts.append(f"<tr><td>{r['idx']}</td>" + "".join(f"<td>{e(_fmt(r['params'].get(p)))}</td>" for p in params)
                     + f"<td>{r['status']}</td><td>{e(r.get('error') or '')}</td></tr>")
    parts.append("</table>")
    return parts


def write_batch_report(rows: Sequence[dict[str, Any]], out_dir: str | Path, title: str, description: str = "",
                       objective: str = "mass", best: int = 10, links: dict[str, str] | None = None,
                       files: dict[str, str] | None = None, summary: dict[str, Any] | None = None) -> Path:
    """Write ``index.html`` and its figures into ``out_dir`` (figures in ``out_dir/figures``).

    ``out_dir`` is the staging folder of the sweep's results (:func:`biped_ocp.batch.run.write_results`
    moves it into place), so the files are written directly.

    Parameters
    ----------
    rows : sequence of dict
        Result rows of the sweep's jobs.
    out_dir : path
    title, description : str
    objective : {"mass", "energy", "margin"}
        Ranking of the best designs.
    best : int
        Number of best designs listed.
    links : dict, optional
        Job id -> relative link to the design's full report.
    files : dict, optional
        Label -> relative link (results CSV, database, ...).
    summary : dict, optional
        Extra facts shown at the top (engine, workers, wall time).

    Returns
    -------
    Path
        The HTML file.
    """
    out = Path(out_dir)
    final_fig = out / "figures"
    final_fig.mkdir(parents=True, exist_ok=True)
    figs = feasibility_maps(rows, final_fig)
    par = pareto_figure(rows, final_fig)
    links = links or {}
    counts = defaultdict(int)
    for r in rows:
        counts[r["status"]] += 1
    n_feasible = sum(1 for r in rows if r["status"] == "ok" and r.get("feasible"))
    params = list(dict.fromkeys(k for r in rows for k in r["params"]))
    e = html.escape
    ranked = rank(rows, objective)[:best]
    parts = [page.head(title), _banner(title, rows, counts, n_feasible, ranked, objective), f"<p>{e(description)}</p>",
             "<table><tr><th>designs</th><th>ran to the end</th><th>failed</th><th>timed out</th><th>feasible</th></tr>"
             f"<tr><td>{len(rows)}</td><td>{counts['ok']}</td><td>{counts['failed']}</td><td>{counts['timeout']}</td>"
             f"<td>{n_feasible}</td></tr></table>"]
    if summary:
        parts.append("<p>" + "; ".join(f"{e(str(k))}: {e(_fmt(v))}" for k, v in summary.items()) + "</p>")
    if files:
        parts.append("<p>" + " | ".join(f"<a href='{e(href)}'>{e(label)}</a>" for label, href in files.items())
                     + "</p>")
    parts += _figure_sections(figs, par, frontier_figure(rows, final_fig))
    parts += _best_designs(ranked, params, links, objective)
    parts += _failed_jobs(rows, params)
    parts.append(page.FOOT)
    path = out / "index.html"
    path.write_text(page.finish("\n".join(parts)), encoding="utf-8")
    return path


def _banner(title: str, rows: Sequence[dict[str, Any]], counts: dict[str, int], n_feasible: int,
            ranked: Sequence[dict[str, Any]], objective: str) -> str:
    """The verdict banner: jobs that ran, feasible designs, and the best design's margin and binding limit."""
    bad = counts["failed"] + counts["timeout"]
    level = "bad" if not n_feasible else ("mixed" if bad else "good")
    head = (f"{n_feasible} of {len(rows)} designs feasible; {counts['ok']} ran to the end, {counts['failed']} failed, "
            f"{counts['timeout']} timed out")
    top = ranked[0] if ranked else None
    detail = "" if top is None else (
        f"Best by {objective}: " + ", ".join(f"{k}={_fmt(v)}" for k, v in top["params"].items())
        + f": {'feasible' if top.get('feasible') else 'INFEASIBLE'}, margin {_fmt(top.get('margin'))}, binding "
        f"{_fmt(top.get('binding'))}")
    return page.banner(title, level, head, detail)
