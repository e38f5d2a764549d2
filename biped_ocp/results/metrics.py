"""Figures of a pipeline run per joint, foot and flight phase."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from biped_ocp.results.verification import Verification

# ------------------------------------------------------------------------------------------ metrics


@dataclass(frozen=True)
class JointMetrics:
    """Key figures of one actuated joint (elastic robot unless stated; SI with unit suffixes).

    Attributes
    ----------
    group : str
    peak_abs_voltage_v, peak_abs_voltage_cmd_v : float
        Peak |U| and peak |U_cmd| (before clipping) [V].
    peak_abs_voltage_over_supply : float
        Peak |U| / supply [-].
    time_at_voltage_limit_pct, time_at_voltage_limit_s : float
        Share [%] and time [s] of the record with |U_cmd| >= supply.
    peak_motor_speed_rpm, peak_motor_speed_joint_side_rpm : float
        Peak motor speed at the motor and reflected to the joint [rpm].
    peak_joint_speed_rpm : float
        Peak joint speed of the elastic robot [rpm].
    peak_reference_speed_rpm : float, optional
        Peak speed of q_d [rpm].
    peak_abs_motor_torque_joint_side_nm, rms_motor_torque_joint_side_nm : float
        tau_m reflected to the joint side [N m].
    peak_abs_current_a, rms_current_a : float
        Motor current [A].
    rms_tracking_error_q_deg, max_abs_tracking_error_q_deg : float
        q_el - q_d [deg].
    rms_tracking_error_theta_deg : float
        theta - theta_c [deg].
    peak_abs_tau_st_nm, peak_abs_tau_el_nm, rms_tau_st_minus_tau_el_nm, rms_tau_st_nm : float
        Joint torques of the stiff and elastic robot [N m].
    total_ratio, gear_efficiency : float, optional
        z and eta, when the result names its units.
    peak_abs_motor_torque_nm, rms_motor_torque_nm : float, optional
        Motor-side torque tau_m / (eta z) [N m], when z and eta are known.
    """

    group: str
    peak_abs_voltage_v: float
    peak_abs_voltage_cmd_v: float
    peak_abs_voltage_over_supply: float
    time_at_voltage_limit_pct: float
    time_at_voltage_limit_s: float
    peak_motor_speed_rpm: float
    peak_motor_speed_joint_side_rpm: float
    peak_joint_speed_rpm: float
    peak_reference_speed_rpm: float | None
    peak_abs_motor_torque_joint_side_nm: float
    rms_motor_torque_joint_side_nm: float
    peak_abs_current_a: float
    rms_current_a: float
    rms_tracking_error_q_deg: float
    max_abs_tracking_error_q_deg: float
    rms_tracking_error_theta_deg: float
    peak_abs_tau_st_nm: float
    peak_abs_tau_el_nm: float
    rms_tau_st_minus_tau_el_nm: float
    rms_tau_st_nm: float
    total_ratio: float | None = None
    gear_efficiency: float | None = None
    peak_abs_motor_torque_nm: float | None = None
    rms_motor_torque_nm: float | None = None


@dataclass(frozen=True)
class GaitFigures:
    """Contact phases of one foot for one source (stiff robot, elastic robot or human).

    Attributes
    ----------
    peak_grf_z_bw : float, optional
        Peak vertical GRF [body weights].
    n_stances : int
        Contact phases, including ones cut by the record's ends.
    humps_per_stance : list of int
        GRF humps of every contact phase, in time order.
    max_humps_per_stance : int, optional
    mean_contact_time_s, mean_swing_time_s : float, optional
        Means over complete phases / gaps [s] (None if there is none).
    stance_start_times_s, contact_times_s, swing_times_s : list of float
        Per phase [s].
    """

    peak_grf_z_bw: float | None
    n_stances: int
    humps_per_stance: list[int]
    max_humps_per_stance: int | None
    mean_contact_time_s: float | None
    mean_swing_time_s: float | None
    stance_start_times_s: list[float] = field(default_factory=list)
    contact_times_s: list[float] = field(default_factory=list)
    swing_times_s: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class FootMetrics:
    """GRF figures of one foot.

    Attributes
    ----------
    stiff, elastic : GaitFigures
    human : GaitFigures, optional
        When the reference carries the human's GRF.
    """

    stiff: GaitFigures
    elastic: GaitFigures
    human: GaitFigures | None = None

    def source(self, name: str) -> GaitFigures | None:
        """``stiff``, ``elastic`` or ``human``."""
        return getattr(self, name)


@dataclass(frozen=True)
class FlightMetrics:
    """Intervals with no foot on the ground.

    Attributes
    ----------
    flight_times_stiff_s, flight_times_elastic_s : list of float
        Complete flight phases [s].
    mean_flight_time_stiff_s, mean_flight_time_elastic_s : float, optional
    """

    flight_times_stiff_s: list[float]
    flight_times_elastic_s: list[float]
    mean_flight_time_stiff_s: float | None
    mean_flight_time_elastic_s: float | None


@dataclass(frozen=True)
class PipelineMetrics:
    """Key figures of a pipeline result.

    Attributes
    ----------
    problem : str
    solver_status : str
        ``ok`` or ``failed``: did every integration reach the end (not the verdict on the
        simulation, which is :class:`Verdicts`).
    duration_s : float
        Length of the elastic record [s].
    duration_requested_s : float
    supply_voltage_v, mass_kg, body_weight_n : float
    definitions : dict of str -> str or float
        How the figures are defined (thresholds, averages).
    joints : dict of str -> JointMetrics
    feet : dict of str -> FootMetrics
    flight : FlightMetrics
    motor_side_torque_available : bool
    verification : Verification, optional
    """

    problem: str
    solver_status: str
    duration_s: float
    duration_requested_s: float | None
    supply_voltage_v: float
    mass_kg: float
    body_weight_n: float
    definitions: dict[str, Any]
    joints: dict[str, JointMetrics]
    feet: dict[str, FootMetrics]
    flight: FlightMetrics
    motor_side_torque_available: bool
    verification: Verification | None = None



