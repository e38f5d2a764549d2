"""Figures of a catalog screen: torque-speed planes, voltage and current traces, margins of the best units."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter  # noqa: E402

from biped_ocp.sizing.result import CHECKS, CandidateSignals, SizingResult, UnitSummary  # noqa: E402

RPM = 2.0 * math.pi / 60.0
JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")



# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------


def _unit_title(unit: UnitSummary) -> str:
    n_p = ", ".join(f"{j} {v:g}" for j, v in unit.n_p.items())
    verdict = "feasible" if unit.feasible else "not feasible"
    return f"{unit.motor} + {unit.gearhead}\nn_p: {n_p}; {verdict}, margin {unit.margin:.3g}, binding {unit.binding}"


def plot_torque_speed(signals: Sequence[CandidateSignals], unit: UnitSummary, path: Path) -> Path:
    """Motor torque-speed plane of one unit with its limits and the operating points of each joint.

    Lines: continuous (+/- nominal torque), intermittent (+/- k_t times the peak current limit),
    voltage (U = +/- U_supply: tau = k_t ((+/-U_supply - k_e omega) / R - I_0 sgn omega)) and the
    max. speed. Points: (omega(t), tau_m(t)) of every joint over the cycle.
    """
    lim = signals[0].limits
    fig, ax = plt.subplots(figsize=(10.5, 6.0))
    fig.subplots_adjust(left=0.08, right=0.6, top=0.9, bottom=0.09)  # fixed margins: the legend sits right
    peak_speed = max(float(np.max(np.abs(s.motor_speed))) for s in signals)
    speed_max = lim["max_speed"] if math.isfinite(lim["max_speed"]) else peak_speed
    w = np.linspace(-1.15, 1.15, 400) * max(speed_max, peak_speed)
    k_t, k_e, r = lim["torque_constant"], lim["back_emf_constant"], lim["resistance"]
    for sign, label in ((1.0, f"voltage limit +/-{lim['supply_voltage']:g} V"), (-1.0, None)):
        tau_u = k_t * ((sign * lim["supply_voltage"] - k_e * w) / r - lim["no_load_current"] * np.sign(w))
        ax.plot(w / RPM, tau_u * 1e3, color="crimson", lw=1.6, label=label)
    peak_torque = max(float(np.max(np.abs(s.motor_torque))) for s in signals)
    y = 1.4 * max(peak_torque, lim["nominal_torque"] if math.isfinite(lim["nominal_torque"]) else 0.0) * 1e3
    for value, color, ls, text in (
        (lim["nominal_torque"] * 1e3, "black", "--", "continuous (nominal)"),
        (
            k_t * lim["current_limit"] * 1e3,
            "dimgray",
            ":",
            f"intermittent (k_t I_max, I_max {lim['current_limit']:.3g} A)",
        ),
    ):
        off = " - off scale" if math.isfinite(value) and value > y else ""
        _hlines(ax, value, color, ls, f"{text} {value:.4g} mN m{off}")
    if math.isfinite(lim["max_speed"]):
        for sign in (1, -1):
            ax.axvline(
                sign * lim["max_speed"] / RPM, color="purple", ls="-.", lw=1.0, label="max. speed" if sign > 0 else None
            )
    for s, color in zip(signals, JOINT_COLORS):
        ax.plot(
            s.motor_speed / RPM,
            s.motor_torque * 1e3,
            ".",
            ms=2.5,
            color=color,
            label=f"{s.joint} (n_p {s.n_p:g}, z {s.ratio:.4g})",
        )
    ax.set_ylim(-y, y)
    ax.set_xlim(w[0] / RPM, w[-1] / RPM)
    ax.axhline(0, color="0.8", lw=0.8)
    ax.axvline(0, color="0.8", lw=0.8)
    ax.set_xlabel("motor speed [rpm]")
    ax.set_ylabel("motor torque [mN m]")
    ax.set_title(_unit_title(unit), fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _hlines(ax: plt.Axes, value: float, color: str, ls: str, label: str) -> None:
    if not math.isfinite(value):
        return
    ax.axhline(value, color=color, ls=ls, lw=1.2, label=label)
    ax.axhline(-value, color=color, ls=ls, lw=1.2)


def plot_voltage_current(signals: Sequence[CandidateSignals], unit: UnitSummary, path: Path) -> Path:
    """Voltage and current of each joint over the cycle, with the supply and peak-current limits."""
    lim = signals[0].limits
    fig, (ax_u, ax_i) = plt.subplots(2, 1, figsize=(10.0, 6.0), sharex=True)
    fig.subplots_adjust(left=0.08, right=0.74, top=0.9, bottom=0.09, hspace=0.12)
    for s, color in zip(signals, JOINT_COLORS):
        t = s.time - s.time[0]
        ax_u.plot(t, s.voltage, color=color, label=f"{s.joint} (n_p {s.n_p:g})")
        ax_i.plot(t, s.current, color=color, label=s.joint)
    peak_i = max(float(np.max(np.abs(s.current))) for s in signals)
    i_lim = lim["current_limit"]
    off = " - off scale" if i_lim > 1.3 * peak_i else ""
    for sign in (1, -1):
        ax_u.axhline(
            sign * lim["supply_voltage"],
            color="crimson",
            ls="--",
            lw=1.2,
            label=f"supply +/-{lim['supply_voltage']:g} V" if sign > 0 else None,
        )
        ax_i.axhline(
            sign * i_lim,
            color="dimgray",
            ls=":",
            lw=1.2,
            label=f"peak current limit {i_lim:.3g} A{off}" if sign > 0 else None,
        )
    top = 1.15 * i_lim if not off else 1.3 * max(peak_i, 1e-9)
    ax_i.set_ylim(-top, top)
    ax_u.set_ylabel("voltage U [V]")
    ax_i.set_ylabel("current i [A]")
    ax_i.set_xlabel("time in cycle [s]")
    ax_u.set_title(_unit_title(unit), fontsize=9)
    for ax in (ax_u, ax_i):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_margins(result: SizingResult, units: Sequence[UnitSummary], path: Path, n_units: int = 15) -> Path:
    """Left: utilization (demand / limit, worst joint) of every check for the best units.
    Right: total mass against margin for every unit (feasible ones in colour)."""
    top = list(units[:n_units])
    util = np.array([[_unit_utilization(result, u, c) for c in CHECKS] for u in top])
    height = 0.38 * len(top) + 2.6
    fig, (ax_h, ax_s) = plt.subplots(1, 2, figsize=(13.0, height), gridspec_kw={"width_ratios": [1.5, 1.0]})
    fig.subplots_adjust(left=0.3, right=0.98, top=1 - 0.45 / height, bottom=0.75 / height, wspace=0.25)
    shown = np.where(np.isnan(util), np.nan, np.clip(util, 0.0, 2.0))
    image = ax_h.imshow(shown, cmap="RdYlGn_r", vmin=0.0, vmax=2.0, aspect="auto")
    for (i, j), value in np.ndenumerate(util):
        ax_h.text(j, i, "-" if np.isnan(value) else f"{value:.2f}", ha="center", va="center", fontsize=7)
    ax_h.set_xticks(range(len(CHECKS)), [c.replace("_", "\n") for c in CHECKS], fontsize=7)
    ax_h.set_yticks(range(len(top)), [f"{k + 1}. {u.motor} + {u.gearhead}" for k, u in enumerate(top)], fontsize=7)
    ax_h.set_title("utilization (demand / limit, worst joint; > 1 fails)", fontsize=9)
    fig.colorbar(image, ax=ax_h, shrink=0.8)
    mass = np.array([u.mass for u in units])
    margin = np.array([u.margin for u in units])
    feasible = np.array([u.feasible for u in units])
    # markers of a line artist: one path for tens of thousands of units (scatter draws each as its own path)
    ax_s.plot(mass[~feasible], margin[~feasible], ".", ms=2.5, color="0.7", label="not feasible", rasterized=True)
    ax_s.plot(mass[feasible], margin[feasible], ".", ms=3.5, color="tab:green", label="feasible")
    ax_s.axhline(0.0, color="black", lw=0.8)
    finite = margin[np.isfinite(margin)]
    if finite.size:
        ax_s.set_ylim(max(float(finite.min()), -3.0) - 0.1, float(finite.max()) + 0.1)
    ax_s.set_xscale("log")
    ax_s.xaxis.set_major_locator(FixedLocator([0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50]))
    ax_s.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax_s.xaxis.set_minor_formatter(NullFormatter())
    ax_s.set_xlabel(f"mass of the units on {len(result.joints)} joints [kg]")
    ax_s.set_ylabel("margin (1 - max utilization)")
    ax_s.set_title(f"{len(units)} units, {int(feasible.sum())} feasible", fontsize=9)
    ax_s.legend(fontsize=8)
    ax_s.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _unit_utilization(result: SizingResult, unit: UnitSummary, check: str) -> float:
    values = [result.table[f"util_{check}"][row] for row in unit.rows.values()]
    values = [v for v in values if not np.isnan(v)]
    return float(max(values)) if values else math.nan


