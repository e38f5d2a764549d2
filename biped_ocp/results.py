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
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np


class _ItemAccess:
    """Transitional read access by field name (``record["max_rel"]``) for callers written against the
    former string-keyed dicts; new code uses the attributes."""

    def __getitem__(self, key: str) -> Any:
        try:
            return getattr(self, key)
        except AttributeError:
            raise KeyError(key) from None

    def get(self, key: str, default: Any = None) -> Any:
        """Attribute ``key`` or ``default``."""
        return getattr(self, key, default)



@dataclass(frozen=True)
class Trajectory:
    """Time series on a common grid.

    Attributes
    ----------
    time : ndarray (N,)
        Sample times [s].
    signals : dict of str -> ndarray (N,) or (N, k)
        Named signals in SI units (names carry the unit suffix in CSV exports).
    columns : dict of str -> tuple of str
        Column labels of the 2-D signals (e.g. joint names).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    columns: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def column(self, name: str, label: str) -> np.ndarray:
        """One column of a 2-D signal by label."""
        return self.signals[name][:, self.columns[name].index(label)]

    def to_csv(self, path: Path, units: dict[str, str] | None = None) -> Path:
        """Write all signals as one CSV (one column per signal component)."""
        units = units or {}
        header = ["time_s"]
        cols = [self.time]
        for name, arr in self.signals.items():
            unit = units.get(name, "")
            suffix = f"_{unit}" if unit else ""
            if arr.ndim == 1:
                header.append(f"{name}{suffix}")
                cols.append(arr)
            else:
                labels = self.columns.get(name, tuple(str(i) for i in range(arr.shape[1])))
                for k, label in enumerate(labels):
                    header.append(f"{name}_{label}{suffix}")
                    cols.append(arr[:, k])
        data = np.column_stack(cols)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerow(header)
            if data.size:  # one %-format per row (9 significant digits), as fast as numpy writes text
                np.savetxt(fh, np.atleast_2d(data), fmt="%.9g", delimiter=",", newline="\r\n")
        return path

    def save_npz(self, path: Path) -> Path:
        """Save as compressed NPZ (arrays only; column labels in a JSON side entry)."""
        np.savez_compressed(path, time=self.time, **{f"s__{k}": v for k, v in self.signals.items()},
                            columns=np.array(json.dumps({k: list(v) for k, v in self.columns.items()})))
        return path

    @classmethod
    def load_npz(cls, path: Path) -> Trajectory:
        """Inverse of :meth:`save_npz`."""
        with np.load(path, allow_pickle=False) as z:
            signals = {k[3:]: z[k] for k in z.files if k.startswith("s__")}
            columns = {k: tuple(v) for k, v in json.loads(str(z["columns"])).items()}
            return cls(time=z["time"], signals=signals, columns=columns)


@dataclass(frozen=True)
class StepStats:
    """Integrator statistics of one simulation step.

    Attributes
    ----------
    wall_time_s : float
        Wall-clock time of the integration [s].
    steps : int
        Accepted integrator steps (-1 if unknown).
    rhs_evaluations : int
        Right-hand-side evaluations (-1 if unknown).
    success : bool
        The integrator reached the final time.
    message : str
        Integrator message on failure.
    """

    wall_time_s: float
    steps: int = -1
    rhs_evaluations: int = -1
    success: bool = True
    message: str = ""


@dataclass(frozen=True)
class ActuatorInfo:
    """The unit of one actuated joint, as simulated (provenance for the report).

    Attributes
    ----------
    group : str
        Joint group (hip, knee, ankle, ...).
    motor, gearhead : str
        Names of the motor and gearhead records.
    gear_ratio : float
        Gearhead ratio n_g [-].
    lever_ratio : float
        Lever arm ratio n_p [-].
    total_ratio : float
        z = n_g n_p [-].
    efficiency : float
        Gearhead efficiency [-].
    torque_constant_nm_per_a : float
    back_emf_constant_v_s_per_rad : float
    resistance_ohm : float
    stiffness_nm_per_rad : float
        SEA spring stiffness K [N m/rad].
    sea : str
        ``bidirectional`` or ``unidirectional``.
    reflected_inertia_kg_m2 : float
        I_m* = z^2 (I_m + I_g) [kg m^2].
    reflected_damping_nm_s_per_rad : float
        d_m* [N m s/rad].
    """

    group: str
    motor: str
    gearhead: str
    gear_ratio: float
    lever_ratio: float
    total_ratio: float
    efficiency: float = 1.0
    torque_constant_nm_per_a: float = math.nan
    back_emf_constant_v_s_per_rad: float = math.nan
    resistance_ohm: float = math.nan
    stiffness_nm_per_rad: float = math.nan
    sea: str = "bidirectional"
    reflected_inertia_kg_m2: float = math.nan
    reflected_damping_nm_s_per_rad: float = math.nan

    def __getitem__(self, key: str) -> Any:  # transitional read access for code written against the dict
        return getattr(self, key)

    def get(self, key: str, default: Any = None) -> Any:
        """Attribute ``key`` or ``default`` (transitional dict-style access)."""
        return getattr(self, key, default)


@dataclass(frozen=True)
class RunMetadata:
    """What a pipeline run simulated, with which settings, and where it came from.

    Attributes
    ----------
    problem : str
        Problem name.
    actuated : tuple of str
        Actuated joint names in model order.
    groups : tuple of str
        Group of each actuated joint.
    feet : tuple of str
        Foot names (columns of ``grf_z``).
    mass_kg : float
        Total mass [kg].
    supply_voltage_v : float
        Supply voltage [V].
    duration_s : float
        Requested duration [s].
    description : str
    motion : str
        ``hopping`` or ``running``.
    coordinates : tuple of str
        Generalized coordinate names (columns of ``q``).
    reference : str
        Provenance of the reference motion.
    integrator, derivative_filter : dict
        The settings used (as in the problem file).
    wall_time_s : float
        Wall-clock time of the pipeline [s].
    skeleton_edges : tuple of (int, int)
        Stick-figure edges (indices into the ``skeleton_x`` columns).
    actuators : dict of str -> ActuatorInfo
        Unit per actuated joint.
    messages : tuple of str
        Integrator messages (failures).
    joint_limits_rad : dict of str -> (float, float)
        Hard limits (lower, upper) of each non-base coordinate [rad], from the robot file.
    reference_penetration_m : float, optional
        Static contact penetration of the whole body weight on one contact point [m], the scale
        of the ground-penetration check.
    overrides : tuple of str
        The ``key=value`` overrides the problem was loaded with.
    legs : tuple of (str or None)
        Leg (foot) of each actuated joint, from the model's joint map.
    """

    problem: str
    actuated: tuple[str, ...]
    groups: tuple[str, ...]
    feet: tuple[str, ...]
    mass_kg: float
    supply_voltage_v: float
    duration_s: float
    description: str = ""
    motion: str = "hopping"
    coordinates: tuple[str, ...] = ()
    reference: str = ""
    integrator: dict[str, Any] = field(default_factory=dict)
    derivative_filter: dict[str, Any] = field(default_factory=dict)
    wall_time_s: float = 0.0
    skeleton_edges: tuple[tuple[int, int], ...] = ()
    actuators: dict[str, ActuatorInfo] = field(default_factory=dict)
    messages: tuple[str, ...] = ()
    joint_limits_rad: dict[str, tuple[float, float]] = field(default_factory=dict)
    reference_penetration_m: float | None = None
    overrides: tuple[str, ...] = ()
    legs: tuple[str | None, ...] = ()

    def __getitem__(self, key: str) -> Any:
        """Transitional dict-style read access (``metadata["messages"]``); prefer attributes."""
        try:
            return getattr(self, key)
        except AttributeError:
            raise KeyError(key) from None

    def get(self, key: str, default: Any = None) -> Any:
        """Attribute ``key`` or ``default`` (transitional dict-style access)."""
        return getattr(self, key, default)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunMetadata:
        """Build from a plain mapping (e.g. a summary.json's ``metadata``); unknown keys are ignored."""
        names = {f.name for f in dataclasses.fields(cls)}
        kw = {k: v for k, v in data.items() if k in names}
        for key in ("actuated", "groups", "feet", "coordinates", "messages", "overrides"):
            if key in kw:
                kw[key] = tuple(kw[key])
        if "skeleton_edges" in kw:
            kw["skeleton_edges"] = tuple(tuple(int(i) for i in e) for e in kw["skeleton_edges"])
        if "joint_limits_rad" in kw:
            kw["joint_limits_rad"] = {k: (float(a), float(b)) for k, (a, b) in kw["joint_limits_rad"].items()}
        acts = {}
        act_names = {f.name for f in dataclasses.fields(ActuatorInfo)}
        for name, rec in dict(kw.get("actuators", {})).items():
            if isinstance(rec, ActuatorInfo):
                acts[name] = rec
            else:
                rec = dict(rec)
                rec.setdefault("group", "")
                rec.setdefault("motor", "")
                rec.setdefault("gearhead", "")
                rec.setdefault("gear_ratio", math.nan)
                rec.setdefault("lever_ratio", math.nan)
                rec.setdefault("total_ratio", math.nan)
                acts[name] = ActuatorInfo(**{k: v for k, v in rec.items() if k in act_names})
        kw["actuators"] = acts
        for key in ("problem", "description", "motion", "reference"):
            kw.setdefault(key, "")
        kw.setdefault("actuated", ())
        kw.setdefault("groups", ())
        kw.setdefault("feet", ())
        kw.setdefault("mass_kg", math.nan)
        kw.setdefault("supply_voltage_v", math.nan)
        kw.setdefault("duration_s", math.nan)
        return cls(**kw)



@dataclass(frozen=True)
class PipelineResult:
    """Outcome of the three-step pipeline.

    Attributes
    ----------
    problem_name : str
    status : {"ok", "failed"}
        ``failed`` when an integration did not reach the final time.
    stiff : Trajectory
        Step 1 (stiff robot): q, v, tau_st, grf, ...
    computed : Trajectory
        Step 2: theta_c, dtheta_c, ddtheta_c, tau_mc.
    elastic : Trajectory
        Step 3 (elastic robot): q, theta, tau_el, tau_m, voltage, current, motor_speed, saturated, grf.
    reference : Trajectory
        q_d, dq_d, ddq_d on the output grid.
    stats : dict of str -> StepStats
        Per step.
    metadata : RunMetadata
        Joint names, groups, feet, settings, provenance.
    """

    problem_name: str
    status: str
    stiff: Trajectory
    computed: Trajectory
    elastic: Trajectory
    reference: Trajectory
    stats: dict[str, StepStats]
    metadata: RunMetadata

    @property
    def success(self) -> bool:
        """True when every step integrated to the end."""
        return self.status == "ok"

    def __post_init__(self) -> None:
        if isinstance(self.metadata, Mapping):  # results built by older code or loaded from JSON
            object.__setattr__(self, "metadata", RunMetadata.from_dict(self.metadata))


# ------------------------------------------------------------------------------------------ verification


@dataclass(frozen=True)
class ResidualStat(_ItemAccess):
    """Size of one residual along a trajectory.

    Attributes
    ----------
    max_abs : float
        max |r| [unit].
    rms : float
        RMS of r [unit].
    scale : float
        Peak magnitude of the balanced terms [unit].
    max_rel : float
        max |r| / scale [-].
    unit : str
    median_rel, p99_rel : float, optional
        Median and 99th percentile of |r| / scale (finite-difference residuals only).
    """

    max_abs: float
    rms: float
    scale: float
    max_rel: float
    unit: str = ""
    median_rel: float | None = None
    p99_rel: float | None = None


@dataclass(frozen=True)
class ConvergenceCheck(_ItemAccess):
    """The tolerance re-run: the pipeline again at tolerances / factor, and what changed.

    Attributes
    ----------
    rtol, atol : (float, float)
        Tolerances of the run and of the re-run.
    status_tight : str
        Status of the re-run.
    peak_voltage_change_v : dict of str -> float
        Change of peak |U| per joint [V].
    max_peak_voltage_change_v : float
        Largest |change| of peak |U| [V].
    peak_grf_elastic_change_bw, peak_grf_stiff_change_bw : float
        Largest |change| of a foot's peak vertical GRF [body weights].
    rms_voltage_change_v : float
        Largest |change| of a joint's RMS voltage [V].
    saturation_share_change_pct : float
        Largest |change| of a joint's share of time at the voltage limit [percentage points].
    """

    rtol: tuple[float, float]
    atol: tuple[float, float]
    status_tight: str
    peak_voltage_change_v: dict[str, float]
    max_peak_voltage_change_v: float
    peak_grf_elastic_change_bw: float
    peak_grf_stiff_change_bw: float
    rms_voltage_change_v: float
    saturation_share_change_pct: float

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ConvergenceCheck:
        """From the dict of :func:`biped_ocp.verify.convergence_check`."""
        names = {f.name for f in dataclasses.fields(cls)}
        kw = {k: v for k, v in data.items() if k in names}
        kw["rtol"], kw["atol"] = tuple(kw["rtol"]), tuple(kw["atol"])
        kw["peak_voltage_change_v"] = dict(kw["peak_voltage_change_v"])
        return cls(**kw)


@dataclass(frozen=True)
class Verification:
    """Residuals of eqs. (1)-(5) and of the rigid-body dynamics, and the tolerance re-run.

    Attributes
    ----------
    residuals : dict of str -> ResidualStat
        ``eq1`` ... ``eq5``, ``eq3_fd``, ``rigid_body_{stiff,elastic}[_fd]``.
    convergence : ConvergenceCheck, optional
        Present when the tolerance re-run was made (``biped-ocp run``).
    note : str
        How the residuals are scaled.
    """

    residuals: dict[str, ResidualStat] = field(default_factory=dict)
    convergence: ConvergenceCheck | None = None
    note: str = ""

    def __getitem__(self, key: str) -> Any:
        """Transitional dict-style access: ``v["eq1"]`` (a residual), ``v["tolerance_convergence"]``."""
        if key == "tolerance_convergence" and self.convergence is not None:
            return self.convergence
        if key == "note":
            return self.note
        return self.residuals[key]

    def __contains__(self, key: str) -> bool:
        return key in self.residuals or (key == "tolerance_convergence" and self.convergence is not None)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> Verification:
        """From the dict of :func:`biped_ocp.verify.verify_pipeline` (+ ``tolerance_convergence``)."""
        data = dict(data or {})
        names = {f.name for f in dataclasses.fields(ResidualStat)}
        residuals = {k: ResidualStat(**{kk: vv for kk, vv in v.items() if kk in names})
                     for k, v in data.items() if isinstance(v, Mapping) and "max_abs" in v}
        conv = data.get("tolerance_convergence")
        if isinstance(conv, ConvergenceCheck) or conv is None:
            convergence = conv
        else:
            convergence = ConvergenceCheck.from_dict(conv)
        return cls(residuals=residuals, convergence=convergence, note=str(data.get("note", "")))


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


# ------------------------------------------------------------------------------------------ JSON


def to_jsonable(obj: Any, path: str = "", non_finite: dict[str, str] | None = None) -> Any:
    """Plain-Python copy of ``obj`` for strict JSON (the tool's one rule for non-finite numbers).

    Parameters
    ----------
    obj : any
        Dataclasses, mappings, sequences, numpy arrays and scalars, str, None.
    path : str
        Dotted path of ``obj`` in the document (for the note on non-finite values).
    non_finite : dict, optional
        Filled with ``path -> "nan" | "inf" | "-inf"`` for every non-finite float replaced by None.

    Returns
    -------
    any
        Dicts with str keys, lists, bool, int, float, str and None only.
    """
    def sub(key: Any) -> str:
        return f"{path}.{key}" if path else str(key)

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name), sub(f.name), non_finite) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v, sub(k), non_finite) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), path, non_finite)
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v, sub(i), non_finite) for i, v in enumerate(obj)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isfinite(x):
            return x
        if non_finite is not None:
            non_finite[path] = "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_document(obj: Any) -> dict[str, Any] | Any:
    """``obj`` as strict JSON data; a mapping gets a ``"non_finite"`` note when values were replaced.

    Parameters
    ----------
    obj : any

    Returns
    -------
    any
        See :func:`to_jsonable`; for a mapping with non-finite values, the key ``"non_finite"``
        maps each replaced value's dotted path to ``"nan"``, ``"inf"`` or ``"-inf"``.
    """
    notes: dict[str, str] = {}
    data = to_jsonable(obj, "", notes)
    if notes and isinstance(data, dict):
        data["non_finite"] = notes
    return data


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as strict, indented JSON (atomically: a temporary file renamed into place).

    Non-finite numbers follow :func:`json_document`: ``null`` plus a ``"non_finite"`` note.

    Parameters
    ----------
    path : str or Path
    obj : any

    Returns
    -------
    Path
    """
    path = Path(path)
    text = json.dumps(json_document(obj), indent=2, allow_nan=False)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
