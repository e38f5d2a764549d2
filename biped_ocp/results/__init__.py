"""Plain result types of the pipeline, with save/load as NPZ + CSV + JSON (never pickle).

The types here are the contracts between the layers: the pipeline produces a
:class:`PipelineResult` (trajectories, :class:`StepStats`, :class:`RunMetadata`), verification adds a
:class:`Verification` (residuals and the :class:`ConvergenceCheck`), the plausibility checks add
:class:`Verdicts`; the report and the CLI read only these.

JSON
----
Every JSON file of the tool is written by :func:`write_json` (one rule for non-finite numbers):
NaN and +/-inf are written as ``null``, and the document gets a top-level ``"non_finite"`` list
naming each such value by its path (``"metrics.joints.knee_r.rms_current_a": "nan"``), so a reader
can tell a missing value from an infinite one. Strict JSON (``allow_nan=False``) is guaranteed.

Modules: :mod:`.trajectory` (Trajectory, StepStats, RunMetadata, PipelineResult),
:mod:`.verification`, :mod:`.metrics`, :mod:`.verdicts`, :mod:`.jsonio` (the JSON writer); every
name is importable from :mod:`biped_ocp.results`.
"""

from biped_ocp.results.jsonio import json_document, to_jsonable, write_json
from biped_ocp.results.metrics import FlightMetrics, FootMetrics, GaitFigures, JointMetrics, PipelineMetrics
from biped_ocp.results.trajectory import ActuatorInfo, PipelineResult, RunMetadata, StepStats, Trajectory
from biped_ocp.results.verdicts import (
    CheckResult,
    DesignStatus,
    DesignVerdict,
    JointLimitUse,
    LimitStatus,
    LimitUse,
    SimulationStatus,
    Verdicts,
    margin_text,
)
from biped_ocp.results.verification import ConvergenceCheck, ResidualStat, Verification

__all__ = [
    "ActuatorInfo", "CheckResult", "ConvergenceCheck", "DesignStatus", "DesignVerdict", "LimitStatus",
    "LimitUse", "FlightMetrics", "FootMetrics", "GaitFigures",
    "JointLimitUse", "JointMetrics", "PipelineMetrics", "PipelineResult", "ResidualStat", "RunMetadata",
    "SimulationStatus", "StepStats", "Trajectory", "Verdicts", "Verification", "json_document", "to_jsonable",
    "margin_text", "write_json",
]
