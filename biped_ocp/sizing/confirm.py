"""Every limit of the screen, checked on a step-3 trajectory: the truth a screen verdict is confirmed by.

For a unit (motor, gearhead, n_p per joint group) simulated by step 3 of the pipeline, the same
utilizations as :func:`biped_ocp.sizing.screen` (demand / limit, the limits of the same catalog
records and the same :class:`SizingOptions`) are computed from the simulated signals instead of the
screen's perfect-tracking model:

==========================  =========================================================================
check                       step-3 demand
==========================  =========================================================================
supply_voltage              peak |U_cmd| (commanded, before the clip) / voltage limit; a joint fails
                            when it sits at the limit more than :data:`SATURATION_SHARE` of the time
peak_current                peak |i|
rms_torque                  k_t RMS(i) (the shaft torque the current makes, no-load friction included)
winding_temperature         the screen's two-node model with the losses R mean(i^2)
motor_speed                 peak |omega|
gearhead_input_speed        RMS |omega|
gearhead_peak_torque        peak |tau_spring| / n_p (the spring transmits what the gearhead delivers)
gearhead_rms_torque         RMS tau_spring / n_p
driver_continuous_current   RMS i
==========================  =========================================================================

Values are the worst joint of each group (both legs). Supply-side figures (bus current,
regeneration) come from :mod:`biped_ocp.sizing.supply`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from biped_ocp.catalog import Gearhead, Motor
from biped_ocp.model.biped import BipedModel
from biped_ocp.results import PipelineResult
from biped_ocp.sizing.options import CHECKS, SizingOptions
from biped_ocp.sizing.outcome import SATURATION_SHARE, Confirmation
from biped_ocp.sizing.result import SizingResult, UnitSummary
from biped_ocp.sizing.screening import _gear_arrays, _motor_arrays, _winding_temperature
from biped_ocp.sizing.supply import DEFAULT_BUS_CAPACITANCE_F, SupplyFigures, supply_figures


def _rms(x: np.ndarray, time: np.ndarray) -> float:
    """Root mean square over the record (trapezoid rule), per column."""
    dt = np.diff(time)
    sq = 0.5 * (x[1:] ** 2 + x[:-1] ** 2)
    return float(np.sqrt(np.dot(dt, sq) / (time[-1] - time[0])))


def step3_utilization(
    result: PipelineResult,
    biped: BipedModel,
    motor: Motor,
    gearhead: Gearhead,
    n_p: Mapping[str, float],
    options: SizingOptions,
) -> dict[str, dict[str, float]]:
    """Utilization of every screen check on the step-3 trajectory, per joint group.

    Parameters
    ----------
    result : PipelineResult
        A run with ``motor`` + ``gearhead`` on every joint (its elastic trajectory is used).
    biped : BipedModel
        The model of that run (joint names and groups).
    motor, gearhead : Motor, Gearhead
        Catalog records (their limits).
    n_p : Mapping[str, float]
        Lever ratio per joint group [1].
    options : SizingOptions
        The screen's settings (voltage and current limits, ambient temperature).

    Returns
    -------
    dict
        group -> check (:data:`CHECKS`) -> utilization [1] (NaN: the limit is unknown), the worst
        joint of the group, and ``time_at_voltage_limit`` (share of the record, [1]).
    """
    e = result.elastic
    time = np.asarray(e.time, dtype=float)
    m, g = _motor_arrays([motor], options), _gear_arrays([gearhead])
    limit = {k: float(v[0]) for k, v in m.items()}
    glim = {k: float(v[0]) for k, v in g.items()}
    cont = options.continuous_current_limit or math.nan
    out: dict[str, dict[str, float]] = {}
    for j, group in enumerate(biped.groups):
        u_cmd = np.asarray(e["voltage_cmd"][:, j], dtype=float)
        i = np.asarray(e["current"][:, j], dtype=float)
        w = np.asarray(e["motor_speed"][:, j], dtype=float)
        tau = np.asarray(e["tau_el"][:, j], dtype=float)
        rms_i = _rms(i, time)
        duration = float(time[-1] - time[0])
        losses = limit["R"] * rms_i**2
        temp = float(_winding_temperature({k: v[:1] for k, v in m.items()}, np.array([losses]), duration, options)[0])
        ratio = float(n_p[group])
        util = {
            "supply_voltage": float(np.max(np.abs(u_cmd))) / options.supply_voltage,
            "peak_current": float(np.max(np.abs(i))) / limit["current_limit"],
            "rms_torque": limit["k_t"] * rms_i / limit["nominal_torque"],
            "winding_temperature": (temp - options.ambient_temperature)
            / (limit["t_max"] - options.ambient_temperature),
            "motor_speed": float(np.max(np.abs(w))) / limit["max_speed"],
            "gearhead_input_speed": _rms(w, time) / glim["max_speed"],
            "gearhead_peak_torque": float(np.max(np.abs(tau))) / ratio / glim["int"],
            "gearhead_rms_torque": _rms(tau, time) / ratio / glim["cont"],
            "driver_continuous_current": rms_i / cont,
            "time_at_voltage_limit": float(np.mean(e["saturated"][:, j])),
        }
        seen = out.setdefault(group, {})
        for check, value in util.items():  # the worse leg (fmax: NaN only where both are unknown)
            seen[check] = float(np.fmax(seen.get(check, math.nan), value))
    return out


def step3_verdict(util: Mapping[str, Mapping[str, float]]) -> tuple[bool, float, str]:
    """(every limit kept, margin 1 - largest utilization, binding ``group: check``) of :func:`step3_utilization`.

    The voltage is kept when the joint is at the limit no more than :data:`SATURATION_SHARE` of the
    time (the clip is the controller's, a short touch is not a failure); its utilization still counts
    for the margin.
    """
    worst, binding, ok = -math.inf, "", True
    for group, checks in util.items():
        for check in CHECKS:
            value = checks.get(check, math.nan)
            if math.isnan(value):
                continue
            if value > worst:
                worst, binding = value, f"{group}: {check}"
            if check == "supply_voltage":
                ok &= checks.get("time_at_voltage_limit", 0.0) <= SATURATION_SHARE
            elif value > 1.0:
                ok = False
    return ok, 1.0 - worst, binding


def screen_utilization(result: SizingResult, unit: UnitSummary) -> dict[str, dict[str, float]]:
    """The screen's utilizations of ``unit`` at its n_p, per joint group (for the side-by-side table)."""
    return {joint: {c: float(result.table[f"util_{c}"][row]) for c in CHECKS} for joint, row in unit.rows.items()}


def trajectory_supply(
    result: PipelineResult, biped: BipedModel, capacitance: float = DEFAULT_BUS_CAPACITANCE_F
) -> SupplyFigures:
    """Supply-side figures of a run's step 3 (all motors on one supply of the driver's voltage)."""
    e = result.elastic
    driver = biped.driver
    supply = driver.supply_voltage if driver is not None else biped.supply_voltage
    return supply_figures(
        np.asarray(e.time),
        np.asarray(e["voltage"]),
        np.asarray(e["current"]),
        supply,
        capacitance=capacitance,
        joints=tuple(biped.actuated),
    )


def step3_summary(result: PipelineResult, biped: BipedModel, status: str | None = None, **unit: Any) -> Confirmation:
    """Step-3 figures of a pipeline run; ``unit``: the remaining :class:`Confirmation` fields.

    ``status``: the run's simulation status (:func:`biped_ocp.verify.plausibility.simulation_status`);
    default the integrator's (``ok`` / ``failed``).
    """
    e = result.elastic
    idx = biped.actuated_index
    err = np.degrees(np.sqrt(np.mean((e["q"][:, idx] - result.reference["q_d"]) ** 2, axis=0)))
    share = e["saturated"].mean(axis=0)
    return Confirmation(
        status=status if status is not None else result.status,
        messages=list(result.metadata.get("messages", [])),
        time_at_voltage_limit_pct=dict(zip(biped.actuated, (100 * share).tolist())),
        peak_abs_voltage_cmd_v=dict(zip(biped.actuated, np.abs(e["voltage_cmd"]).max(axis=0).tolist())),
        peak_abs_current_a=dict(zip(biped.actuated, np.abs(e["current"]).max(axis=0).tolist())),
        rms_tracking_error_deg=dict(zip(biped.actuated, err.tolist())),
        saturating_joints=[n for n, x in zip(biped.actuated, share) if x > SATURATION_SHARE],
        **unit,
    )
