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

from biped_ocp.spec.base import Frozen, StrictInt

_Pct = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=100)]
#: Upper ends of the thresholds, each far beyond any use: 1000 reference penetrations (the
#: absolute floor of the check binds long before); a 100 V change of a peak voltage or a 100 BW
#: change of a peak force (the shipped problems change by 0.002 V and 0.0007 BW); a tracking error
#: of 180 deg (half a turn); 1000 A (the largest servo drives); 1000 contact phases; 1000 BW.
_Factor = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1000.0)]
_Volts = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=100.0)]
_BodyWeights = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1000.0)]
_Degrees = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=180.0)]
_Amperes = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0.01, le=1000.0)]  # 10 mA moves no leg


class PlausibilityChecks(Frozen):
    """Thresholds of the simulation status (``implausible`` when one is exceeded).

    Attributes
    ----------
    ground_penetration_factor : float
        A body point (skeleton point: joint origins, trunk, contact points) or the base below the
        ground by more than this many *reference penetrations* is implausible. The reference
        penetration is the static penetration of the whole body weight on one contact point,
        ``(m g / k)^(1 / n)`` of the Hunt-Crossley law (1.27 mm for the hopping problem's contact,
        5.07 mm for running's). Default 5: the shipped problems' deepest point is 2.7 (hopping,
        3.4 mm) and 2.8 (running, 14.1 mm) reference penetrations deep, at impacts; a start 0.5 m
        inside the ground (400) or a leg folding through the floor (280) goes far beyond. Whatever
        the factor allows, a point deeper than 2 cm (or 10 % of a shorter leg's length) is
        implausible (:func:`biped_ocp.verify.plausibility.penetration_floor_m`): the static
        penetration grows without bound on a soft ground.
    joint_limit_margin_deg : float
        A joint beyond its hard limit (the robot file's range) by more than this [deg] is
        implausible. Default 15 deg: the model's soft joint-range limit lets a joint press into its
        stop (the shipped running problem's ankle: 8.2 deg at a touch-down); a collapsing knee goes
        30-40 deg beyond -90 deg.
    tolerance_voltage_change_v : float
        The tolerance re-run (integrator tolerances / 100, ``biped-ocp run`` only) may change any
        joint's peak |U| by at most this [V]. Default 0.5 V (the shipped problems: at most 0.002 V).
    tolerance_grf_change_bw : float
        ... and any foot's peak vertical GRF by at most this [body weights]. Default 0.25 BW (the
        shipped problems: at most 0.0007 BW; rtol 0.5 changes it by 116 BW).
    tolerance_saturation_change_pct : float
        ... and any joint's share of time at the voltage limit by at most this [percentage points].
        Default 2 (the shipped problems: at most 0.07; rtol 0.5: 4.2).
    """

    ground_penetration_factor: _Factor = 5.0
    joint_limit_margin_deg: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=180)] = 15.0
    tolerance_voltage_change_v: _Volts = 0.5
    tolerance_grf_change_bw: _BodyWeights = 0.25
    tolerance_saturation_change_pct: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=100)] = 2.0


class DesignChecks(Frozen):
    """Thresholds of the design verdict (``infeasible`` when one is exceeded).

    Attributes
    ----------
    max_rms_tracking_error_deg : float
        Largest RMS joint tracking error ``RMS(q_el - q_d)`` of any joint [deg]. Default 10 deg:
        the shipped problems track within 5.5 deg (hopping knee, at the voltage limit) and 2.1 deg
        (running), the paper's "sufficiently well"; a knee motor of 20 ohm loses 12.6 deg, a
        collapse 20-50 deg.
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
        many contact phases of the elastic robot; hopping and running both need stance. Default 1
        (a start 1000 m up has none).
    max_peak_grf_bw : float
        Largest vertical GRF of any foot of the elastic robot (the design; the stiff robot of step 1
        is the idealization it is compared with) [body weights]. Default 15 BW: the shipped hopping
        problem peaks at 1.9 BW; running at 10.4 BW in a heel-strike impact of a few milliseconds
        (its stances peak near the human's 2.2 BW, see the reproduction table); collapsed gaits reach
        17 BW and more.
    """

    max_rms_tracking_error_deg: _Degrees = 10.0
    max_time_at_voltage_limit_pct: _Pct = 20.0
    current_limit_a: _Amperes | None = None
    min_stances_per_foot: StrictInt = Field(default=1, ge=0, le=1000)
    max_peak_grf_bw: _BodyWeights = 15.0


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
