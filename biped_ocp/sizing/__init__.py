"""Actuator sizing: motion demands x catalog -> feasibility, margins, binding limit, ranking.

The package, bottom to top:

* :mod:`.options`: settings (:class:`SizingOptions`, :class:`DerivativeFilter`), names of the checks, errors;
* :mod:`.demand`: joint demands and their preparation (theta_c*, filtered derivatives, basis signals);
* :mod:`.supply`: bus current, positive and regenerated energy, bus-voltage rise of a trajectory;
* :mod:`.result`: result types (candidate table, :class:`UnitSummary`, :class:`CandidateSignals`) and the
  ranking; :mod:`.outcome`: :class:`SizingOutcome`, confirmations, :class:`UnitComparison`; the report
  reads only these (and :mod:`.io`, :class:`~.supply.SupplyFigures`);
* :mod:`.screening`: the vectorized screen over every motor x gearhead x n_p (:func:`screen`);
* :mod:`.io`: CSV, Parquet + JSON files of a screen;
* :mod:`.preselect`: the paper's Sec. IV-B pre-selection;
* :mod:`.confirm`: every screen limit checked on a step-3 trajectory;
* :mod:`.job`: ``biped-ocp size`` (demands from the pipeline, screen, confirmation by step 3);
* :mod:`.compare`: catalog units side by side on one motion (``biped-ocp compare``).

The names of the former ``biped_ocp.sizing`` module are re-exported here; :mod:`.job` and
:mod:`.preselect` are imported from their modules (they need the model and pipeline, or are
separate verbs).
"""

from biped_ocp.sizing.demand import JointDemand, PreparedDemand, prepare_demand
from biped_ocp.sizing.io import (
    CSV_TEXT_COLUMNS,
    load_sizing_result,
    save_sizing_result,
    write_candidates_csv,
    write_signals_csv,
)
from biped_ocp.sizing.options import (
    BASIS,
    CHECKS,
    COPPER_ALPHA,
    MANDATORY_GROUPS,
    SPEED_FLOOR,
    THERMAL_CHECKS,
    DemandError,
    DerivativeFilter,
    EfficiencyModel,
    FilterMethod,
    Objective,
    SizingError,
    SizingOptions,
)
from biped_ocp.sizing.outcome import (
    SATURATION_SHARE,
    Confirmation,
    JointVerdict,
    ProblemUnitCheck,
    SizingOutcome,
    UnitComparison,
)
from biped_ocp.sizing.result import (
    COLUMN_UNITS,
    TABLE_DTYPE,
    CandidateSignals,
    ColumnTable,
    SizingResult,
    UnitSummary,
    empty_table,
    summarize_units,
)
from biped_ocp.sizing.screening import (
    candidate_signals,
    peak_abs,
    peak_abs_dense,
    peak_abs_error_bound,
    screen,
    unit_signals,
)

__all__ = [
    "BASIS",
    "CHECKS",
    "COLUMN_UNITS",
    "COPPER_ALPHA",
    "CSV_TEXT_COLUMNS",
    "MANDATORY_GROUPS",
    "SATURATION_SHARE",
    "SPEED_FLOOR",
    "TABLE_DTYPE",
    "THERMAL_CHECKS",
    "CandidateSignals",
    "ColumnTable",
    "Confirmation",
    "DemandError",
    "DerivativeFilter",
    "EfficiencyModel",
    "FilterMethod",
    "JointDemand",
    "JointVerdict",
    "Objective",
    "PreparedDemand",
    "ProblemUnitCheck",
    "SizingError",
    "SizingOptions",
    "SizingOutcome",
    "SizingResult",
    "UnitComparison",
    "UnitSummary",
    "candidate_signals",
    "empty_table",
    "load_sizing_result",
    "peak_abs",
    "peak_abs_dense",
    "peak_abs_error_bound",
    "prepare_demand",
    "save_sizing_result",
    "screen",
    "summarize_units",
    "unit_signals",
    "write_candidates_csv",
    "write_signals_csv",
]
