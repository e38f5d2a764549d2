"""Outcome types of ``biped-ocp size`` and ``biped-ocp compare``: step-3 confirmations, the problem's own
unit screen vs step 3, unit comparisons. Plain data; the report reads these (and :mod:`.result`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from biped_ocp.results import DesignVerdict
from biped_ocp.sizing.result import CandidateSignals, SizingResult, UnitSummary
from biped_ocp.sizing.supply import SupplyFigures

# ---------------------------------------------------------------------------------------------
# Outcome of ``biped-ocp size``: confirmations by simulation and the problem's own unit
# ---------------------------------------------------------------------------------------------


#: Share of the record at the voltage limit above which a step-3 joint counts as saturating [1].
SATURATION_SHARE = 0.005


class _Record:
    """Read access by field name (``record["motor"]``) and conversion to a JSON-ready dict.

    Item access keeps the string-keyed callers of the former ``dict`` results working; new code
    uses the attributes.
    """

    def __getitem__(self, name: str) -> Any:
        if name not in {f.name for f in fields(self)}:  # type: ignore[arg-type]
            raise KeyError(name)
        return getattr(self, name)

    def as_dict(self) -> dict[str, Any]:
        """Fields as a plain dict (nested records converted too)."""
        return asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class Confirmation(_Record):
    """Step 2-3 re-simulation of one unit on every joint (the screen's candidate confirmed or not).

    Attributes
    ----------
    status : str
        Status of the pipeline run (``ok`` or why it stopped).
    messages : list of str
        The run's warnings.
    time_at_voltage_limit_pct : dict of str to float
        Per actuated joint, share of the record at the supply-voltage limit [%].
    peak_abs_voltage_cmd_v : dict of str to float
        Per joint, peak |commanded voltage| before clipping [V].
    peak_abs_current_a : dict of str to float
        Per joint, peak |current| [A].
    rms_tracking_error_deg : dict of str to float
        Per joint, RMS of q - q_d [deg].
    saturating_joints : list of str
        Joints at the voltage limit more than :data:`SATURATION_SHARE` of the time.
    motor, gearhead : str
        Catalog keys.
    n_p : dict of str to float
        Lever ratio per joint group [1].
    screen_margin : float
        The screen's margin of the unit [1].
    screen_binding : str
        The screen's binding limit (``joint: check``).
    confirmed : bool
        Status ok and the step-3 design verdict feasible (:func:`biped_ocp.sizing.confirm.step3_verdict`:
        every limit of the unit, as ``run`` judges).
    screen_utilization, step3_utilization : dict
        Joint group -> check -> utilization [1], by the screen and on the step-3 trajectory.
    step3_margin : float
        1 - the largest step-3 utilization [1].
    step3_binding : str
        ``group: check`` of the largest step-3 utilization.
    supply : SupplyFigures or None
        Supply current, positive and regenerated energy, bus-voltage rise of the step-3 run.
    step3 : DesignVerdict or None
        The design verdict of the step-3 trajectory (:mod:`biped_ocp.limits`): every limit's row.
    """

    status: str
    messages: list[str]
    time_at_voltage_limit_pct: dict[str, float]
    peak_abs_voltage_cmd_v: dict[str, float]
    peak_abs_current_a: dict[str, float]
    rms_tracking_error_deg: dict[str, float]
    saturating_joints: list[str]
    motor: str = ""
    gearhead: str = ""
    n_p: dict[str, float] = field(default_factory=dict)
    screen_margin: float = math.nan
    screen_binding: str = ""
    confirmed: bool = False
    screen_utilization: dict[str, dict[str, float]] = field(default_factory=dict)
    step3_utilization: dict[str, dict[str, float]] = field(default_factory=dict)
    step3_margin: float = math.nan
    step3_binding: str = ""
    supply: SupplyFigures | None = None
    step3: DesignVerdict | None = None


@dataclass(frozen=True)
class JointVerdict(_Record):
    """Screen vs step 3 on one joint group of the problem's own unit.

    Attributes
    ----------
    group : str
        Joint group (``hip``, ``knee``, ...).
    n_p : float
        Lever ratio [1].
    screen_peak_voltage_v : float
        The screen's peak |U| [V].
    screen_voltage_utilization : float
        Peak |U| / supply voltage [1].
    screen_binding : str
        The screen's binding check.
    screen_margin : float
        1 - max utilization [1].
    screen_feasible : bool
    step3_time_at_limit_pct : float
        Share of the step-3 record at the voltage limit (right leg) [%].
    step3_peak_voltage_cmd_v : float
        Step-3 peak |commanded voltage| [V].
    agree : bool
        The screen's voltage verdict (utilization > 1) equals step 3's.
    verdict : {"agree", "borderline", "disagree"}
    screen_utilization, step3_utilization : dict
        Check -> utilization [1] by the screen and on the step-3 trajectory (worst leg).
    """

    group: str
    n_p: float
    screen_peak_voltage_v: float
    screen_voltage_utilization: float
    screen_binding: str
    screen_margin: float
    screen_feasible: bool
    step3_time_at_limit_pct: float
    step3_peak_voltage_cmd_v: float
    agree: bool
    verdict: str
    screen_utilization: dict[str, float] = field(default_factory=dict)
    step3_utilization: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ProblemUnitCheck(_Record):
    """The problem's own unit screened at its n_p, per joint against step 3.

    Attributes
    ----------
    motor, gearhead : str
        Catalog keys screened.
    model : str
        Which model the screen used (catalog keys, or Table I parameters as the reference drive).
    joints : list of JointVerdict
    step3_margin : float
        1 - the largest step-3 utilization over joints and checks [1].
    step3_binding : str
        ``group: check`` of that utilization.
    supply : SupplyFigures or None
        Supply-side figures of the problem's step 3.
    step3 : DesignVerdict or None
        The design verdict of the problem's step 3 (every limit; the same as ``run``'s).
    """

    motor: str
    gearhead: str
    model: str
    joints: list[JointVerdict]
    step3_margin: float = math.nan
    step3_binding: str = ""
    supply: SupplyFigures | None = None
    step3: DesignVerdict | None = None


@dataclass(frozen=True)
class SizingOutcome:
    """Result of ``biped-ocp size``.

    Attributes
    ----------
    screen : SizingResult
        Every candidate.
    units : list of UnitSummary
        Ranked unit types (one unit on all joints).
    confirmations : list of Confirmation
        Step-3 re-simulations of the best units.
    problem_unit : ProblemUnitCheck or None
        Screen vs step-3 verdict for the problem's own unit (None: Table I parameters and no
        catalog reference drive).
    demands : list of JointDemand
        The screened demands (right leg, one per joint group).
    catalog : Catalog
        The catalog screened (shipped or the problem's user catalog).
    shortlist : list of list of CandidateSignals
        Signals of the first units of :attr:`units` on every joint (for the report's figures).
    """

    screen: SizingResult
    units: list[UnitSummary]
    confirmations: list[Confirmation]
    problem_unit: ProblemUnitCheck | None
    demands: list[Any]
    catalog: Any
    shortlist: list[list[CandidateSignals]] = field(default_factory=list)


@dataclass(frozen=True)
class UnitComparison(_Record):
    """One unit on the problem's motion: the screen and step 3 on every limit, mass, energy, supply.

    Attributes
    ----------
    label : str
        ``motor + gearhead``.
    motor, gearhead : str
        Catalog keys.
    n_p : dict of str to float
        Lever ratio per joint group [1] (given or the screen's best).
    mass : float
        Motor + gearhead mass of the units on every actuated joint of the robot (both legs) [kg].
    mass_per_joint, mass_per_leg : float
        The same for one joint's unit and for the units of one leg [kg].
    screen_energy : float
        The screen's electrical energy over the demand, summed over the groups of one leg [J].
    screen_utilization, step3_utilization : dict
        Group -> check -> utilization [1].
    screen_margin, step3_margin : float
        1 - the largest utilization [1].
    screen_binding, step3_binding : str
        ``group: check`` of the largest utilization.
    status : str
        Step-3 run status.
    confirmed : bool
        Step 3 ran and kept every limit.
    time_at_voltage_limit_pct, rms_tracking_error_deg, peak_abs_current_a : dict
        Per actuated joint, from step 3.
    supply : SupplyFigures
        Bus current, positive and regenerated energy, bus-voltage rise of the step-3 run.
    step3 : DesignVerdict or None
        The design verdict of the step-3 trajectory (every limit's row).
    time, voltage, current : ndarray
        Step-3 traces [s], [V] (N, joints), [A] (N, joints); not written to JSON.
    signals : list of CandidateSignals
        The screen's motor-side signals per group (torque-speed plane); not written to JSON.
    """

    label: str
    motor: str
    gearhead: str
    n_p: dict[str, float]
    mass: float
    screen_energy: float
    screen_utilization: dict[str, dict[str, float]]
    step3_utilization: dict[str, dict[str, float]]
    screen_margin: float
    step3_margin: float
    screen_binding: str
    step3_binding: str
    status: str
    confirmed: bool
    time_at_voltage_limit_pct: dict[str, float]
    rms_tracking_error_deg: dict[str, float]
    peak_abs_current_a: dict[str, float]
    supply: SupplyFigures
    mass_per_joint: float = math.nan
    mass_per_leg: float = math.nan
    step3: DesignVerdict | None = None
    joints: tuple[str, ...] = ()
    time: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    voltage: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    current: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    signals: list[CandidateSignals] = field(default_factory=list, repr=False)

    def as_dict(self) -> dict:
        """Fields for JSON, without the time series."""
        out = super().as_dict()
        for name in ("time", "voltage", "current", "signals"):
            out.pop(name, None)
        return out
