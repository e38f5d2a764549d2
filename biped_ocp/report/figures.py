"""Figures of a pipeline result in the style of the paper's Fig. 5 (stick figures: :mod:`.stick`).

Every public function takes a :class:`~biped_ocp.results.PipelineResult` and an output path,
draws on matplotlib's Agg canvas (no pyplot, no display, no global backend switch), writes the
file and returns its path. Nothing here changes the result.

Figures
-------
* :func:`grf_figure` - vertical GRF per foot in body weights: stiff robot, elastic robot and, when
  the reference carries it, the human's (already scaled to body weight, Fig. 5 diagram 1).
* :func:`angle_figure` - one joint group: desired q_d, elastic joint q_el, motor theta (elastic
  robot) and computed motor angle theta_c, in degrees (Fig. 5 diagrams 2, 4, 6).
* :func:`torque_voltage_figure` - one joint group: tau_st, tau_el, tau_m [N m] (left axis) and the
  motor voltage U [V] (right axis) with the supply limits and the saturated intervals shaded
  (Fig. 5 diagrams 3, 5, 7).
* :func:`fig5_figure` - all of the above stacked on one time axis.
* :func:`biped_ocp.report.stick.stick_animation` - a GIF of the stick figure, real time or slowed
  down (0.25x); :func:`biped_ocp.report.stick.filmstrip_figure` - snapshots over one cycle.

Legs: by default the right leg is drawn; when the left leg's reference differs from the right's
(running) the left leg is added dashed. Pass ``legs`` to choose.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Sequence

import numpy as np
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from biped_ocp.metrics import GRAVITY
from biped_ocp.results import PipelineResult

#: A leg: the foot (contact ``foot`` label) below the joint; "right" / "left" on BioBiped1.
Leg = str
Which = Literal["elastic", "stiff", "both"]

GROUPS: tuple[str, ...] = ("hip", "knee", "ankle")

_STYLE = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 1.2,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.framealpha": 0.85,
}

# signal colours, shared by all figures
_C = {
    "stiff": "#1f77b4",
    "elastic": "#d62728",
    "human": "#555555",
    "q_d": "#000000",
    "q_el": "#1f77b4",
    "theta": "#ff7f0e",
    "theta_c": "#2ca02c",
    "tau_st": "#000000",
    "tau_el": "#1f77b4",
    "tau_m": "#ff7f0e",
    "U": "#d62728",
    "right": "#d62728",
    "left": "#1f77b4",
    "trunk": "#333333",
}
_LEG_STYLE = {"right": "-", "left": "--"}


# ------------------------------------------------------------------------------------------ helpers


def _weight(result: PipelineResult) -> float:
    return float(result.metadata.mass_kg) * GRAVITY


def joint_name(result: PipelineResult, group: str, leg: Leg) -> str:
    """Actuated joint of ``group`` on ``leg`` (from the run's joint map, ``metadata.legs``).

    Parameters
    ----------
    result : PipelineResult
    group : str
        ``"hip"``, ``"knee"`` or ``"ankle"``.
    leg : str
        A foot name of the robot (``"right"`` / ``"left"`` on BioBiped1).

    Returns
    -------
    str

    Raises
    ------
    KeyError
        If the robot has no such joint.
    """
    legs = tuple(result.metadata.legs)
    if not legs:  # runs saved before the joint map: BioBiped1's _r / _l names
        legs = tuple("right" if n.endswith("_r") else "left" if n.endswith("_l") else None
                     for n in result.metadata.actuated)
    for name, g, lg in zip(result.metadata.actuated, result.metadata.groups, legs):
        if g == group and lg == leg:
            return name
    raise KeyError(f"no actuated {group} joint on the {leg} leg in {result.metadata.actuated}")


def figure_groups(result: PipelineResult) -> tuple[str, ...]:
    """The robot's actuated joint groups in the order of :data:`GROUPS`, then any others."""
    present = list(dict.fromkeys(result.metadata.groups))
    return tuple([g for g in GROUPS if g in present] + [g for g in present if g not in GROUPS])


def default_legs(result: PipelineResult) -> tuple[Leg, ...]:
    """``("right",)`` when both legs follow the same reference (hopping), else ``("right", "left")``;
    a one-legged robot's only leg."""
    legs = [lg for lg in dict.fromkeys(result.metadata.legs) if lg]
    if len(legs) == 1:
        return (legs[0],)
    ref = result.reference
    try:
        diff = max(float(np.max(np.abs(ref.column("q_d", joint_name(result, g, "right"))
                                       - ref.column("q_d", joint_name(result, g, "left")))))
                   for g in GROUPS)
    except (KeyError, ValueError):
        return ("right",)
    return ("right",) if diff < 1e-9 else ("right", "left")


def _t_end(result: PipelineResult) -> float:
    ends = [float(tr.time[-1]) for tr in (result.stiff, result.elastic) if tr.time.size]
    return max(ends) if ends else 1.0


def _mark_failure(ax: Axes, result: PipelineResult) -> None:
    """Vertical line where a failed elastic integration stopped."""
    if result.status != "ok" and result.elastic.time.size and result.elastic.time[-1] < _t_end(result) - 1e-9:
        ax.axvline(result.elastic.time[-1], color="k", lw=1.0, ls="-.", alpha=0.7)


def _intervals(time: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals [s] where ``flag`` is true (each sample covers half a step either side)."""
    f = np.asarray(flag) != 0
    if not f.any():
        return []
    t = np.asarray(time, dtype=float)
    edges = np.diff(np.concatenate([[0], f.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    half = 0.5 * (float(np.median(np.diff(t))) if t.size > 1 else 0.0)
    return [(float(t[a]) - half, float(t[b]) + half) for a, b in zip(starts, stops)]


def _new_figure(**kwargs: Any) -> Figure:
    """A figure on its own Agg canvas: no pyplot, no global backend or figure registry."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


# ------------------------------------------------------------------------------------------ panels


def draw_grf(ax: Axes, result: PipelineResult) -> None:
    """Draw the vertical GRF per foot [body weights] into ``ax`` (Fig. 5 diagram 1).

    Stiff robot blue, elastic robot red, human grey; right foot solid, left foot dashed.

    Parameters
    ----------
    ax : Axes
    result : PipelineResult
        Body weight from ``metadata.mass_kg`` [kg] and g = 9.81 m/s^2; the human GRF
        (``reference["human_grf_z_bw"]``) is already in body weights.
    """
    w = _weight(result)
    feet = list(result.metadata.feet)
    feet.sort(key=lambda f: 0 if f == "right" else 1)
    ref = result.reference
    human = "human_grf_z_bw" in ref.signals
    for foot in feet:
        ls = _LEG_STYLE.get(foot, "-")
        tag = "fr" if foot == "right" else "fl" if foot == "left" else foot
        if human and foot in ref.columns.get("human_grf_z_bw", ()):
            ax.plot(ref.time, ref.column("human_grf_z_bw", foot), color=_C["human"], ls=ls, lw=1.6, alpha=0.7,
                    label=f"{tag} (human)")
        for name, traj in (("stiff", result.stiff), ("elastic", result.elastic)):
            if traj.time.size:
                ax.plot(traj.time, traj.column("grf_z", foot) / w, color=_C[name], ls=ls,
                        label=f"{tag} ({name} robot)")
    ax.set_ylabel("vertical GRF [BW]")
    ax.set_ylim(bottom=-0.05 * max(ax.get_ylim()[1], 1.0))
    title = "Ground reaction forces"
    if "left" in feet and "right" in feet:
        same = all(traj.time.size == 0 or np.allclose(traj.column("grf_z", "left"), traj.column("grf_z", "right"),
                                                      rtol=0.0, atol=1e-4 * w)
                   for traj in (result.stiff, result.elastic))
        if same:
            title += " (left and right foot coincide: fl dashed on fr)"
    ax.set_title(title)
    _mark_failure(ax, result)


def draw_angles(ax: Axes, result: PipelineResult, group: str, legs: Sequence[Leg] | None = None) -> None:
    """Draw q_d, q_el, theta and theta_c [deg] of one joint group into ``ax`` (Fig. 5 diagrams 2/4/6).

    Parameters
    ----------
    ax : Axes
    result : PipelineResult
    group : str
        ``"hip"``, ``"knee"`` or ``"ankle"``.
    legs : sequence of {"right", "left"}, optional
        Default :func:`default_legs`; the left leg is dashed.
    """
    legs = tuple(legs or default_legs(result))
    el, ref, comp = result.elastic, result.reference, result.computed
    for leg in legs:
        j = joint_name(result, group, leg)
        ls = _LEG_STYLE.get(leg, "-")
        tag = "" if len(legs) == 1 else f", {leg[0]}"
        ax.plot(ref.time, np.degrees(ref.column("q_d", j)), color=_C["q_d"], ls=":" if leg == "right" else (0, (1, 3)),
                lw=1.6, label=f"q_d desired{tag}")
        if el.time.size:
            ax.plot(el.time, np.degrees(el.column("q", j)), color=_C["q_el"], ls=ls, label=f"q_el joint, elastic{tag}")
            ax.plot(el.time, np.degrees(el.column("theta", j)), color=_C["theta"], ls=ls,
                    label=f"θ motor, elastic{tag}")
        ax.plot(comp.time, np.degrees(comp.column("theta_c", j)), color=_C["theta_c"], ls=ls, lw=0.9, alpha=0.9,
                label=f"θ_c computed motor{tag}")
    ax.set_ylabel(f"{group} angle [deg]")
    ax.set_title(f"{group.capitalize()} angles" + (" (right leg)" if legs == ("right",) else ""))
    _mark_failure(ax, result)


def draw_torque_voltage(ax: Axes, result: PipelineResult, group: str, legs: Sequence[Leg] | None = None) -> Axes:
    """Draw tau_st, tau_el, tau_m [N m] and U [V] of one joint group (Fig. 5 diagrams 3/5/7).

    Torques use ``ax``; the voltage uses a twin axis on the right with the +/- supply limit drawn
    as horizontal lines and the intervals at the limit (``saturated``) shaded. Both axes are
    symmetric about zero, so zero torque and zero voltage share a height.

    Parameters
    ----------
    ax : Axes
        Torque axis [N m].
    result : PipelineResult
    group : str
        ``"hip"``, ``"knee"`` or ``"ankle"``.
    legs : sequence of {"right", "left"}, optional
        Default :func:`default_legs`; the left leg is dashed.

    Returns
    -------
    Axes
        The voltage axis.
    """
    legs = tuple(legs or default_legs(result))
    st, el = result.stiff, result.elastic
    supply = float(result.metadata.supply_voltage_v)
    ax_u = ax.twinx()
    ax_u.grid(False)
    ax.set_zorder(ax_u.get_zorder() + 1)  # torques drawn over the voltage
    ax.patch.set_visible(False)
    for leg in legs:
        j = joint_name(result, group, leg)
        ls = _LEG_STYLE.get(leg, "-")
        tag = "" if len(legs) == 1 else f", {leg[0]}"
        if el.time.size and "saturated" in el.signals:
            for a, b in _intervals(el.time, el.column("saturated", j)):
                ax.axvspan(a, b, color=_C["U"], alpha=0.10 if leg == "right" else 0.05, lw=0)
        if el.time.size:
            ax.plot(el.time, el.column("tau_m", j), color=_C["tau_m"], ls=ls, lw=0.9, alpha=0.9,
                    label=f"τ_m motor (joint side), elastic{tag}")
        ax.plot(st.time, st.column("tau_st", j), color=_C["tau_st"], ls=ls, lw=1.3, label=f"τ_st joint, stiff{tag}")
        if el.time.size:
            ax.plot(el.time, el.column("tau_el", j), color=_C["tau_el"], ls=ls, lw=1.3,
                    label=f"τ_el joint, elastic{tag}")
            ax_u.plot(el.time, el.column("voltage", j), color=_C["U"], ls=ls, lw=0.9, alpha=0.75,
                      label=f"U motor, elastic{tag}")
    for k, s in enumerate((supply, -supply)):
        ax_u.axhline(s, color=_C["U"], lw=0.8, ls=(0, (4, 2)), alpha=0.8,
                     label=f"±{supply:g} V supply limit" if k == 0 else None)
    ax_u.set_ylim(-1.6 * supply, 1.6 * supply)
    ax_u.set_ylabel("voltage U [V]", color=_C["U"])
    ax_u.tick_params(axis="y", colors=_C["U"])
    lo, hi = ax.get_ylim()
    m = max(abs(lo), abs(hi))
    ax.set_ylim(-1.1 * m, 1.1 * m)  # zero on both axes at the same height
    ax.set_ylabel("torque [N m]")
    ax.set_title(f"{group.capitalize()} torques / voltage" + (" (right leg)" if legs == ("right",) else "")
                 + f"; shaded: |U_cmd| ≥ {supply:g} V")
    _mark_failure(ax, result)
    return ax_u


def _legend(ax: Axes, extra: Axes | None = None) -> None:
    """Legend outside the axes on the right, merging a twin axis' entries."""
    h, lab = ax.get_legend_handles_labels()
    if extra is not None:
        h2, l2 = extra.get_legend_handles_labels()
        h, lab = h + h2, lab + l2
    order = ("τ_st", "τ_el", "τ_m", "U ", "±")  # the paper's legend order; others keep theirs
    rank = [next((k for k, p in enumerate(order) if text.startswith(p)), -1) for text in lab]
    if all(r >= 0 for r in rank):
        pairs = sorted(zip(rank, range(len(lab)), h, lab))
        h, lab = [p[2] for p in pairs], [p[3] for p in pairs]
    width_in = ax.get_position().width * ax.figure.get_size_inches()[0]
    gap_in = 0.7 if extra is not None else 0.08  # room for the twin axis' tick labels and label
    ax.legend(h, lab, loc="upper left", bbox_to_anchor=(1.0 + gap_in / width_in, 1.0), borderaxespad=0.0)


def _time_axis(ax: Axes, result: PipelineResult) -> None:
    ax.set_xlim(0.0, _t_end(result))
    ax.set_xlabel("time [s]")


def _footer(fig: Figure, result: PipelineResult) -> None:
    """Problem name and how far the integration got, as the figure's super-title (red when it stopped early).

    It names the solver's outcome only: whether the simulation is plausible and the design feasible
    is decided afterwards from the whole result (the report's verdicts), so a figure never says "OK".
    """
    text = f"{result.problem_name}: integrated to the end (verdicts: see the report)"
    if result.status != "ok":
        text = f"{result.problem_name}: integration FAILED"
        text += f"; elastic robot integrated to t = {result.elastic.time[-1]:.3f} s (dash-dot line)" \
            if result.elastic.time.size else "; elastic robot not integrated"
    fig.suptitle(text, fontsize=8, color="k" if result.status == "ok" else "#b00000", x=0.01, ha="left",
                 y=1.0 - 0.06 / fig.get_size_inches()[1], va="top")


#: Fixed margins [inches] instead of matplotlib's constrained layout, which draws every figure twice
#: (half of the drawing time); the right margin holds the legends outside the axes.
_MARGIN_LEFT_IN, _MARGIN_RIGHT_IN, _MARGIN_TOP_IN, _MARGIN_BOTTOM_IN = 0.75, 3.0, 0.62, 0.5


def _fixed_layout(fig: Figure, hspace_in: float = 0.0, n_rows: int = 1) -> None:
    w, h = fig.get_size_inches()
    panel = (h - _MARGIN_TOP_IN - _MARGIN_BOTTOM_IN - hspace_in * (n_rows - 1)) / n_rows
    fig.subplots_adjust(left=_MARGIN_LEFT_IN / w, right=1.0 - _MARGIN_RIGHT_IN / w, top=1.0 - _MARGIN_TOP_IN / h,
                        bottom=_MARGIN_BOTTOM_IN / h, hspace=hspace_in / panel if n_rows > 1 else 0.2)


# ------------------------------------------------------------------------------------------ figures


def _single_panel(result: PipelineResult, path: Path, dpi: int, height: float, draw) -> Path:
    """One time-series panel (``draw(ax)`` may return a twin axis whose legend is merged)."""
    with rc_context(_STYLE):
        fig = _new_figure(figsize=(10, height))
        _fixed_layout(fig)
        ax = fig.subplots()
        twin = draw(ax)
        _time_axis(ax, result)
        _legend(ax, twin if isinstance(twin, Axes) else None)
        _footer(fig, result)
        return _save(fig, path, dpi)


def grf_figure(result: PipelineResult, path: Path, dpi: int = 100) -> Path:
    """Vertical GRF per foot in body weights vs time (stiff, elastic, human if present).

    Parameters
    ----------
    result : PipelineResult
    path : Path
        Output PNG.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
    """
    return _single_panel(result, path, dpi, 3.2, lambda ax: draw_grf(ax, result))


def angle_figure(result: PipelineResult, group: str, path: Path, legs: Sequence[Leg] | None = None,
                 dpi: int = 100) -> Path:
    """Fig. 5 angle panel of one joint group: q_d, q_el, theta, theta_c [deg] vs time.

    Parameters
    ----------
    result : PipelineResult
    group : str
        ``"hip"``, ``"knee"`` or ``"ankle"``.
    path : Path
        Output PNG.
    legs : sequence of {"right", "left"}, optional
        Default :func:`default_legs`.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
    """
    return _single_panel(result, path, dpi, 3.0, lambda ax: draw_angles(ax, result, group, legs))


def torque_voltage_figure(result: PipelineResult, group: str, path: Path, legs: Sequence[Leg] | None = None,
                          dpi: int = 100) -> Path:
    """Fig. 5 torque/voltage panel of one joint group: tau_st, tau_el, tau_m [N m] and U [V].

    Parameters
    ----------
    result : PipelineResult
    group : str
        ``"hip"``, ``"knee"`` or ``"ankle"``.
    path : Path
        Output PNG.
    legs : sequence of {"right", "left"}, optional
        Default :func:`default_legs`.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
    """
    return _single_panel(result, path, dpi, 3.0, lambda ax: draw_torque_voltage(ax, result, group, legs))


def fig5_figure(result: PipelineResult, path: Path, legs: Sequence[Leg] | None = None, dpi: int = 100) -> Path:
    """Combined Fig.-5-style figure: GRF, then angle and torque/voltage rows per joint group.

    Parameters
    ----------
    result : PipelineResult
    path : Path
        Output PNG.
    legs : sequence of {"right", "left"}, optional
        Default :func:`default_legs`.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
    """
    with rc_context(_STYLE):
        groups = figure_groups(result)
        n = 1 + 2 * len(groups)
        fig = _new_figure(figsize=(11, 2.05 * n))
        _fixed_layout(fig, hspace_in=0.45, n_rows=n)
        axes = fig.subplots(n, 1, sharex=True)
        draw_grf(axes[0], result)
        _legend(axes[0])
        for k, g in enumerate(groups):
            a_ang, a_tq = axes[1 + 2 * k], axes[2 + 2 * k]
            draw_angles(a_ang, result, g, legs)
            ax_u = draw_torque_voltage(a_tq, result, g, legs)
            if k == 0:  # one legend per panel type, the signals are the same in every group
                _legend(a_ang)
                _legend(a_tq, ax_u)
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        _time_axis(axes[-1], result)
        _footer(fig, result)
        return _save(fig, path, dpi)
