"""Schema of the ``checks:`` section: the thresholds of the two verdicts on every simulation.

A pipeline simulation gets two separate verdicts (:mod:`biped_ocp.verify.plausibility`):

* the **simulation status**: ``ok``, ``failed`` (an integration stopped early) or ``implausible``
  (physically impossible or numerically untrustworthy), from :class:`PlausibilityChecks`;
* the **design verdict**: ``feasible`` or ``infeasible`` with the reason, from :class:`DesignChecks`.

Every threshold has a default chosen from the shipped problems (the reasons are in each field's
description) and can be changed in the problem file or by an override such as
``checks.design.max_time_at_voltage_limit_pct=5``.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, Field, Strict

from biped_ocp.spec.base import Frozen, PositiveFloat, StrictInt

_Pct = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=100)]


class PlausibilityChecks(Frozen):
    """Thresholds of the simulation status (``implausible`` when one is exceeded).

    Attributes
    ----------
    ground_penetration_factor : float
        A body point (skeleton point: joint origins, trunk, contact points) or the base below the
        ground by more than this many *reference penetrations* is implausible. The reference
        penetration is the static penetration of the whole body weight on one contact point,
        ``(m g / k)^(1 / n)`` of the Hunt-Crossley law (1.3 mm on BioBiped1). Default 5: the shipped
        problems' deepest point stays under 3 reference penetrations (their impacts reach 3-4 body
        weights on two points); a start inside the ground or a collapse goes far beyond.
    joint_limit_margin_deg : float
        A joint beyond its hard limit (the robot file's range) by more than this [deg] is
        implausible. Default 10 deg: the model's soft joint-range limit lets a joint press a few
        degrees into its stop; 10 deg beyond it the leg is folding through itself.
    tolerance_voltage_change_v : float
        The tolerance re-run (integrator tolerances / 100, ``biped-ocp run`` only) may change any
        joint's peak |U| by at most this [V]. Default 0.5 V (the shipped problems: under 0.1 V).
    tolerance_grf_change_bw : float
        ... and any foot's peak vertical GRF by at most this [body weights]. Default 0.25 BW (the
        shipped problems: under 0.05 BW; rtol 0.5 gives changes of 100 BW).
    tolerance_saturation_change_pct : float
        ... and any joint's share of time at the voltage limit by at most this [percentage points].
        Default 2.
    """

    ground_penetration_factor: PositiveFloat = 5.0
    joint_limit_margin_deg: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=180)] = 10.0
    tolerance_voltage_change_v: PositiveFloat = 0.5
    tolerance_grf_change_bw: PositiveFloat = 0.25
    tolerance_saturation_change_pct: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=100)] = 2.0


class DesignChecks(Frozen):
    """Thresholds of the design verdict (``infeasible`` when one is exceeded).

    Attributes
    ----------
    max_rms_tracking_error_deg : float
        Largest RMS joint tracking error ``RMS(q_el - q_d)`` of any joint [deg]. Default 10 deg:
        the shipped problems track within 1-4 deg RMS (the paper's "sufficiently well"); a knee
        that cannot hold the robot or a collapse loses 20-40 deg.
    max_time_at_voltage_limit_pct : float
        Largest share of time any joint's commanded voltage may sit at the supply [%]. Default
        20 %: the paper accepts its hopping knee, which is at the limit about 15 % of the time
        while tracking well; a unit at the limit for more than a fifth of the motion has no
        reserve left. Set 0 to accept no saturation at all.
    current_limit_a : float, optional
        Largest peak |I| of any motor [A]; no current check when absent (the motor models have no
        current limit of their own; the sizing screen checks currents against the catalog).
    min_stances_per_foot : int
        Every foot must be on the ground (vertical GRF above 1 % of body weight) in at least this
        many contact phases of the elastic robot; hopping and running both need stance. Default 1.
    max_peak_grf_bw : float
        Largest vertical GRF of any foot, stiff or elastic robot [body weights]. Default 10 BW:
        the shipped problems peak at 2-6 BW (human running 2.5-3 BW); 10 BW and more break a leg.
    """

    max_rms_tracking_error_deg: PositiveFloat = 10.0
    max_time_at_voltage_limit_pct: _Pct = 20.0
    current_limit_a: PositiveFloat | None = None
    min_stances_per_foot: StrictInt = Field(default=1, ge=0)
    max_peak_grf_bw: PositiveFloat = 10.0


class Checks(Frozen):
    """The ``checks:`` section of a problem file.

    Attributes
    ----------
    plausibility : PlausibilityChecks
        Thresholds of the simulation status.
    design : DesignChecks
        Thresholds of the design verdict.
    """

    plausibility: PlausibilityChecks = PlausibilityChecks()
    design: DesignChecks = DesignChecks()
