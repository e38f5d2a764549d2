"""The two verdicts of a run: simulation status and design verdict, with their checks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

# ------------------------------------------------------------------------------------------ verdicts

SimulationStatus = Literal["ok", "failed", "implausible"]
DesignStatus = Literal["feasible", "infeasible", "not assessed"]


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
    """

    status: SimulationStatus
    status_reason: str
    plausibility: tuple[CheckResult, ...]
    design: DesignStatus
    design_reason: str
    design_checks: tuple[CheckResult, ...]
    joints: tuple[JointLimitUse, ...] = ()

    @property
    def comparable(self) -> bool:
        """True when the figures may be compared with anything (status ``ok``)."""
        return self.status == "ok"


