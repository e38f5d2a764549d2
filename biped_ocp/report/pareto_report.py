"""The report of ``biped-ocp pareto``: actuator mass against the task's energy, the motion re-optimized per unit.

Reads :class:`biped_ocp.ocp.pareto.ParetoFront` only and writes ``out_dir``::

    index.html    verdict banner, the front figure, one row per point (the front first), what was solved
    summary.json  the same, nested (:meth:`~biped_ocp.ocp.pareto.ParetoFront.to_dict`)
    front.png     mass [kg] against energy [J]: the front's points joined, the dominated ones hollow, the
                  infeasible ones and those without a motion found as crosses on the axes' floor

The folder is written into a staging folder next to ``out_dir`` and moved into place when complete
(:class:`~biped_ocp.report.staging.StagedReport`); the previous report stays as it was until then.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from biped_ocp.ocp.pareto import DOMINATED, ENERGY_NAMES, FRONT, MASS_NAME, ParetoFront, ParetoPoint  # noqa: E402
from biped_ocp.report import page  # noqa: E402
from biped_ocp.report.staging import StagedReport  # noqa: E402
from biped_ocp.results import margin_text, write_json  # noqa: E402

#: Marker styles of each place in the figure.
_STYLES = {FRONT: dict(c="#2e7d32", marker="o", s=46, zorder=3, label="on the front (feasible, not dominated)"),
           DOMINATED: dict(facecolors="none", edgecolors="#4e79a7", marker="o", s=40, zorder=2,
                           label="feasible, dominated")}


def write_pareto_report(front: ParetoFront, out_dir: str | Path, title: str, summary: dict) -> Path:
    """Write the report folder; returns the path of index.html.

    Parameters
    ----------
    front : ParetoFront
    out_dir : str or Path
    title : str
        The page's heading.
    summary : dict
        Fields of summary.json beside the front's (problem, overrides, the screen's figures).
    """
    out_dir = Path(out_dir)
    with StagedReport(out_dir, "pareto") as staged:
        tmp = staged.folder
        figure = front_figure(front, tmp / "front.png")
        write_json(tmp / "summary.json", {"format": "biped_ocp.pareto_report/1", **summary, **front.to_dict()})
        (tmp / "index.html").write_text(_page(front, title, figure), encoding="utf-8")
        staged.commit()
    return out_dir / "index.html"


def front_figure(front: ParetoFront, path: Path) -> Path:
    """The figure: actuator mass [kg] against energy [J], the front joined by a step line, labels."""
    fig, ax = plt.subplots(figsize=(8.6, 5.2))
    solved = [p for p in front.points if math.isfinite(p.energy_j)]
    for place, style in _STYLES.items():
        sel = [p for p in front.points if p.place == place]
        if sel:
            ax.scatter([p.mass_kg for p in sel], [p.energy_j for p in sel], **style)
    on = sorted(front.front, key=lambda p: p.mass_kg)
    if len(on) > 1:
        ax.step([p.mass_kg for p in on], [p.energy_j for p in on], where="post", color="#2e7d32", lw=1.2, alpha=0.8)
    _off_front(ax, front, solved)
    for k, p in enumerate(front.points):  # lightest first: alternate above and below against overlaps
        y = p.energy_j if math.isfinite(p.energy_j) else _floor(solved)
        ax.annotate(_short(p.unit), (p.mass_kg, y), textcoords="offset points",
                    xytext=(6, 5 if k % 2 == 0 else -11), fontsize=7, alpha=0.85)
    if front.points:  # room on the right for the heaviest point's label
        lo, hi = min(p.mass_kg for p in front.points), max(p.mass_kg for p in front.points)
        ax.set_xlim(lo - 0.05 * (hi - lo + 1.0), hi + 0.25 * (hi - lo + 1.0))
    ax.set_xlabel("actuator mass, motors + gearheads, both legs [kg]")
    ax.set_ylabel(f"{front.energy.replace('_', ' ')} per cycle, both legs [J]")
    ax.set_title(f"Actuator mass against the task's energy, the motion re-optimized per unit "
                 f"({len(front.front)} on the front of {len(front.points)})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _short(u) -> str:
    """A point's label in the figure: motor frame + gearhead family (the keys' parts where those are blank)."""
    parts = u.motor.split("_")
    motor = parts[1] if u.frame == "MM" and len(parts) > 1 else u.frame
    return f"{motor} + {u.family or u.gearhead}"


def _floor(solved: list[ParetoPoint]) -> float:
    """Where a point without an energy is drawn: below the lowest solved energy (0 without any)."""
    values = [p.energy_j for p in solved]
    return 0.9 * min(values) if values else 0.0


def _off_front(ax, front: ParetoFront, solved: list[ParetoPoint]) -> None:
    """Infeasible points at their energy, points without a motion found on the floor: red crosses."""
    bad = [p for p in front.points if p.place not in _STYLES]
    if not bad:
        return
    ys = [p.energy_j if math.isfinite(p.energy_j) else _floor(solved) for p in bad]
    ax.scatter([p.mass_kg for p in bad], ys, marker="x", c="#c62828", s=44, zorder=2,
               label="infeasible or no feasible motion found (no energy: on the floor)")


def _banner(front: ParetoFront, title: str) -> str:
    """The verdict banner: how many points are valid and on the front, the front's ends."""
    n, valid, on = len(front.points), len(front.valid), front.front
    level = "bad" if not valid else ("good" if valid == n else "mixed")
    cheapest = min(on, key=lambda p: p.energy_j) if on else None
    if cheapest is None:
        ends = "no unit has a feasible optimized motion"
    elif cheapest is on[0]:
        ends = f"the lightest feasible unit is also the cheapest: {_figures(cheapest)}"
    else:
        ends = f"lightest {_figures(on[0])}; cheapest {_figures(cheapest)}"
    return page.banner(title, level, f"{len(on)} unit{'' if len(on) == 1 else 's'} on the front; {valid} of {n} "
                       "points feasible with the motion re-optimized for them", ends,
                       badges=(("good" if valid else "bad", f"{valid} / {n} feasible"),))


def _figures(p: ParetoPoint) -> str:
    return f"{p.label} ({p.mass_kg:.3f} kg, {p.energy_j:.4g} J)"


def _row(p: ParetoPoint) -> str:
    u = p.unit
    n_p = ", ".join(f"{k} {v:g}" for k, v in u.n_p.items())
    verdict = "-" if u.verdict is None else f"{u.verdict.status.upper()}, margin {margin_text(u.verdict.margin)}"
    binding = "" if u.verdict is None else html.escape(str(u.verdict.binding))
    cls = {FRONT: "ok", DOMINATED: ""}.get(p.place, "no")
    energy = f"{p.energy_j:.4g}" if math.isfinite(p.energy_j) else "-"
    return (f"<tr class='{cls}'><td>{html.escape(p.place)}</td><td class='t'>{html.escape(p.label)}</td>"
            f"<td class='t'>{html.escape(n_p)}</td><td>{p.mass_kg:.3f}</td><td>{p.model_mass_kg:.3f}</td>"
            f"<td>{energy}</td><td class='t'>{verdict}<br><small>{binding}</small></td>"
            f"<td class='t'>{html.escape(p.source)}<br><small>{html.escape(u.start)}, {u.iterations} iterations, "
            f"{u.wall_s:.1f} s</small></td><td class='t'>{html.escape(p.reason) or '-'}</td></tr>")


def _page(front: ParetoFront, title: str, figure: Path) -> str:
    data = base64.b64encode(figure.read_bytes()).decode("ascii")
    order = sorted(front.points, key=lambda p: (p.place != FRONT, p.place != DOMINATED, p.mass_kg))
    parts = [page.head(title), _banner(front, title),
             f"<p>Mass axis: {html.escape(MASS_NAME)} [kg]. Energy axis: {html.escape(ENERGY_NAMES[front.energy])} "
             "[J] (<code>pareto.energy</code>). A point is on the front when its optimized motion is found, every "
             "limit of its unit holds on the motion's open-loop re-simulation, and no other such point is lighter "
             "and cheaper (or as light and cheaper, or lighter and as cheap). Tables: "
             "<a href='summary.json'>summary.json</a>.</p>",
             f"<figure><img src='data:image/png;base64,{data}' alt='front.png'><figcaption>Actuator mass against "
             "energy per cycle, each point labelled by its motor frame and gearhead family; green: the front (a "
             "step line joins it), hollow: dominated, red crosses: infeasible or no feasible motion found."
             "</figcaption></figure>",
             "<h2>Points</h2><table><tr><th>place</th><th>unit</th><th>lever ratios</th><th>actuator mass [kg]</th>"
             "<th>robot mass in the model [kg]</th><th>energy [J]</th><th>design verdict (optimized motion)</th>"
             "<th>start</th><th>why not on the front's candidates</th></tr>",
             *[_row(p) for p in order], "</table>",
             "<h2>What was solved</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in front.notes) + "</ul>",
             page.FOOT]
    return page.finish("\n".join(parts))
