"""The sizing report's section of the OCP in the loop: per unit, the fixed motion's verdict beside the
optimized motion's, and the units only one of them makes feasible."""

from __future__ import annotations

import html
import math

from biped_ocp.ocp.unit_loop import OptimizedUnit, UnitLoop
from biped_ocp.results import DesignVerdict, margin_text


def _task(task: dict) -> str:
    cycle = task["cycle_s"]
    cyc = f"{cycle:g} s" if not isinstance(cycle, list) else f"{cycle[0]:g}-{cycle[1]:g} s"
    flight = "not asked" if task.get("flight_s") is None else f"{1e3 * task['flight_s']:.0f} ms"
    clear = "not asked" if task.get("clearance_m") is None else f"{1e3 * task['clearance_m']:.1f} mm"
    return f"cycle {cyc}, flight {flight}, clearance at mid-flight {clear}"


def _verdict(v: DesignVerdict | None, empty: str, why: str = "") -> str:
    if v is None:
        text = html.escape(empty) + (f"<br><small>{html.escape(why)}</small>" if why else "")
        return f"<td class='t'>{text}</td>"
    word = "FEASIBLE" if v.status == "feasible" else v.status.upper()
    return f"<td class='t'>{word}, margin {margin_text(v.margin)}<br><small>binding {html.escape(str(v.binding))}</small></td>"


def _row(u: OptimizedUnit) -> str:
    n_p = ", ".join(f"{k} {v:g}" for k, v in u.n_p.items())
    objective = f"{u.objective:.4g}" if u.outcome == "motion found" and math.isfinite(u.objective) else "-"
    return (f"<tr><td>{u.screen_rank}</td><td class='t'>{html.escape(u.motor)}<br>+ {html.escape(u.gearhead)}</td>"
            f"<td class='t'>{html.escape(n_p)}</td><td>{u.mass_per_leg_kg:.3f}</td><td>{u.screen_margin:+.3f}</td>"
            + _verdict(u.fixed_verdict, "not simulated") + _verdict(u.verdict, u.outcome, u.why)
            + f"<td>{objective}</td><td class='t'>{html.escape(u.start)}<br><small>{u.iterations} iterations, "
            f"{u.wall_s:.1f} s</small></td></tr>")


def unit_loop_html(loop: UnitLoop, objective: str = "mass") -> str:
    """The section: the task of both sides, the ranking by the optimized motion, the table, the units one
    side alone makes feasible."""
    parts = ["<h2>The motion re-optimized for each unit (the OCP in the loop)</h2>",
             f"<p>Asked of the OCP: {_task(loop.task)}; done by the fixed motion (step 1, the reference on the "
             f"stiff robot): {_task(loop.fixed_task)}. Each unit's optimum is re-simulated and judged by the same "
             "limits as the fixed motion's step 3.</p>",
             "<div class='scroll'><table><tr><th>screen rank</th><th>unit</th><th>lever ratios</th>"
             "<th>mass per leg [kg]</th><th>screen margin</th><th>fixed motion (step 3)</th>"
             "<th>optimized motion</th><th>OCP objective</th><th>solve</th></tr>"]
    parts += [_row(u) for u in loop.units]
    parts.append("</table></div>")
    best = [u for u in loop.ranked(objective) if u.optimized_feasible]
    parts.append(f"<p>Ranked by the optimized motion ({html.escape(objective)}, feasible units first): "
                 + (", ".join(f"{k}. {html.escape(u.label)}" for k, u in enumerate(best, 1)) or
                    "no unit has a feasible optimized motion") + ".</p>")
    only_opt, only_fixed = loop.only_optimized(), loop.only_fixed()
    parts.append("<p>Feasible only with the optimized motion: "
                 + (", ".join(html.escape(u.label) for u in only_opt) or "none") + ". Feasible only on the fixed "
                 "motion: " + (", ".join(html.escape(u.label) for u in only_fixed) or "none") + ".</p>")
    parts.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in loop.notes) + "</ul>")
    return "".join(parts)
