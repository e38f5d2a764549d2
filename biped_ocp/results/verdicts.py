"""The two verdicts of a run: simulation status and design verdict, with their checks."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

# ------------------------------------------------------------------------------------------ verdicts

SimulationStatus = Literal["ok", "failed", "implausible"]
DesignStatus = Literal["feasible", "infeasible", "not rated", "not assessed"]
#: How one limit came out: within its rating, beyond it, or without a rating (never a silent pass).
LimitStatus = Literal["ok", "exceeded", "not rated"]


@dataclass(frozen=True)
class CheckResult:
    """One named check of a verdict.

    Attributes
    ----------
    name : str
        Check name, as in the problem file's ``checks:`` section (e.g. ``ground_penetration``).
    passed : bool or None
        None when the check could not be made (e.g. no tolerance re-run).
    value : float or None
        The measured figure [unit].
    threshold : float or None
        The bound it is compared with [unit].
    unit : str
    where : str
        The joint, foot, point or figure the value belongs to.
    detail : str
        One sentence for the reader.
    setting : str
        The problem-file path of the threshold (``checks.design.max_peak_grf_bw``).
    """

    name: str
    passed: bool | None
    value: float | None
    threshold: float | None
    unit: str = ""
    where: str = ""
    detail: str = ""
    setting: str = ""


@dataclass(frozen=True)
class JointLimitUse:
    """How close one joint's unit came to its electrical limits.

    Attributes
    ----------
    joint : str
    at_voltage_limit : bool
        The commanded voltage reached the supply at some time.
    time_at_voltage_limit_pct : float
        Share of the record at the voltage limit [%].
    peak_voltage_cmd_v : float
        Peak |U_cmd| [V].
    voltage_margin_v : float
        Supply minus peak |U_cmd| [V] (negative: the command was clipped).
    peak_current_a : float
        Peak |I| [A].
    current_limit_a : float, optional
        Current bound of the design check [A].
    current_margin_a : float, optional
        Bound minus peak |I| [A].
    binding : str
        ``voltage`` or ``current``: the limit with the smaller relative margin.
    rms_tracking_error_deg : float
        RMS(q_el - q_d) [deg].
    """

    joint: str
    at_voltage_limit: bool
    time_at_voltage_limit_pct: float
    peak_voltage_cmd_v: float
    voltage_margin_v: float
    peak_current_a: float
    current_limit_a: float | None
    current_margin_a: float | None
    binding: str
    rms_tracking_error_deg: float


@dataclass(frozen=True)
class LimitUse:
    """One limit of a design on one trajectory (or one screen row): demand, rating, utilization.

    Attributes
    ----------
    name : str
        Limit name (:data:`biped_ocp.limits.LIMIT_NAMES`), e.g. ``gearhead_peak_torque``.
    where : str
        Joint group (the worse leg), or ``robot`` for limits of the whole robot.
    demand : float
        What the motion asks [unit] (NaN: not computed).
    rating : float
        What the unit may give [unit] (NaN: not rated).
    unit : str
        Unit of demand and rating.
    utilization : float
        demand / rating [1] (NaN: not rated); the limit holds when it is <= 1.
    status : {"ok", "exceeded", "not rated"}
    source : str
        Where the rating comes from (catalog field, driver, problem-file path, default).
    mandatory : bool
        A feasible design needs this limit rated.
    """

    name: str
    where: str
    demand: float
    rating: float
    unit: str
    utilization: float
    status: LimitStatus
    source: str
    mandatory: bool = False


#: Excess of a utilization over 1 between the collocation points that an optimum's design verdict
#: tolerates [1] (the OCP imposes its ratings at the points only; :mod:`biped_ocp.ocp.judge`).
BETWEEN_POINTS_ALLOWANCE = 0.02


def margin_text(margin: float) -> str:
    """A margin [1] as printed: signed, three decimals ("+0.105"); one that is not zero but rounds to
    zero in two significant digits ("-1.7e-05"), so that a tiny excess never reads "-0.000"."""
    if math.isfinite(margin) and margin != 0.0 and abs(margin) < 5e-4:
        return f"{margin:+.2g}"
    return f"{margin:+.3f}"


@dataclass(frozen=True)
class DesignVerdict:
    """One verdict on a design: every limit, the binding one and the margin.

    Attributes
    ----------
    status : {"feasible", "infeasible", "not rated", "not assessed"}
        ``feasible``: every limit rated where mandatory and every utilization <= 1; ``infeasible``:
        some utilization > 1; ``not rated``: none exceeded but a mandatory limit has no rating;
        ``not assessed``: no trajectory to judge.
    margin : float
        1 - the largest utilization [1] (NaN when nothing is rated); negative when feasible only for an
        optimum whose small excess between its collocation points is held (:mod:`biped_ocp.ocp.judge`).
        Printed with :func:`margin_text`.
    binding : str
        ``where: name`` of the largest utilization.
    limits : tuple of LimitUse
    not_rated : tuple of str
        ``where: name`` of every limit without a rating.
    reason : str
        One sentence for the reader (empty when feasible).
    """

    status: DesignStatus
    margin: float
    binding: str
    limits: tuple[LimitUse, ...]
    not_rated: tuple[str, ...] = ()
    reason: str = ""

    @property
    def feasible(self) -> bool:
        """True when the status is ``feasible``."""
        return self.status == "feasible"

    def utilization(self) -> dict[str, dict[str, float]]:
        """where -> limit name -> utilization [1] (NaN: not rated)."""
        out: dict[str, dict[str, float]] = {}
        for row in self.limits:
            out.setdefault(row.where, {})[row.name] = row.utilization
        return out

    def row(self, where: str, name: str) -> LimitUse:
        """The row of limit ``name`` at ``where`` (KeyError if absent)."""
        for r in self.limits:
            if r.where == where and r.name == name:
                return r
        raise KeyError(f"{where}: {name}")


@dataclass(frozen=True)
class Verdicts:
    """The two verdicts on a simulation, each with its named checks.

    Attributes
    ----------
    status : {"ok", "failed", "implausible"}
        Simulation status: did the integration finish, and is what it produced physically possible
        and numerically trustworthy?
    status_reason : str
        One paragraph (empty for ``ok``).
    plausibility : tuple of CheckResult
    design : {"feasible", "infeasible", "not assessed"}
        Can this design do this motion? ``not assessed`` when the status is not ``ok``.
    design_reason : str
        One paragraph naming the failed checks (empty for ``feasible``).
    design_checks : tuple of CheckResult
    joints : tuple of JointLimitUse
        Per joint: at the limit or not, for how long, the binding limit and its margin.
    limits : DesignVerdict or None
        Every limit of the unit (:mod:`biped_ocp.limits`): the design verdict ``design`` is its
        status when given.
    """

    status: SimulationStatus
    status_reason: str
    plausibility: tuple[CheckResult, ...]
    design: DesignStatus
    design_reason: str
    design_checks: tuple[CheckResult, ...]
    joints: tuple[JointLimitUse, ...] = ()
    limits: DesignVerdict | None = None

    @property
    def comparable(self) -> bool:
        """True when the figures may be compared with anything (status ``ok``)."""
        return self.status == "ok"


