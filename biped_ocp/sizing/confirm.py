"""Step 3 judged by every limit of the unit: the truth a screen verdict is confirmed by.

For a unit (motor, gearhead, n_p per joint group) simulated by step 3 of the pipeline, the design
verdict is :func:`biped_ocp.limits.judge_pipeline` of its trajectory with the unit's ratings
(:func:`biped_ocp.limits.problem_ratings`): the same rows, names and numbers as ``run`` gives for
the same trajectory. Supply-side figures (bus current, regeneration) come from
:mod:`biped_ocp.sizing.supply`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from biped_ocp.catalog import Catalog, Gearhead, Motor
from biped_ocp.limits import judge_pipeline, problem_ratings
from biped_ocp.model.biped import BipedModel
from biped_ocp.results import DesignVerdict, PipelineResult
from biped_ocp.sizing.options import CHECKS
from biped_ocp.sizing.outcome import SATURATION_SHARE, Confirmation
from biped_ocp.sizing.result import SizingResult, UnitSummary
from biped_ocp.sizing.supply import DEFAULT_BUS_CAPACITANCE_F, SupplyFigures, supply_figures
from biped_ocp.spec.loader import LoadedProblem


def step3_verdict(loaded: LoadedProblem, result: PipelineResult, biped: BipedModel, catalog: Catalog | None,
                  unit: tuple[Motor, Gearhead] | None = None,
                  n_p: Mapping[str, float] | None = None) -> DesignVerdict:
    """The design verdict of a step-3 run (every limit of the unit; ``unit`` and ``n_p``: a catalog unit
    on every joint instead of the problem's own, see :func:`biped_ocp.limits.problem_ratings`)."""
    return judge_pipeline(result, biped, problem_ratings(loaded, biped, catalog, unit, n_p))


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
