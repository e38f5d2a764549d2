"""Trajectories, step statistics, run metadata and the pipeline result."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
class ActuatorInfo(_ItemAccess):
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


@dataclass(frozen=True)
class RunMetadata(_ItemAccess):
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
        Wall-clock time of the pipeline [s], compilation included.
    compile_time_s : float
        Part of ``wall_time_s`` spent generating and compiling C code for simulators not yet in the
        compile cache [s] (0 on a warm cache); the integration's own time is in the steps' stats.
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
    leg_length_m : float, optional
        Vertical distance from the base to the lowest contact point with every joint at zero (the
        legs straight down) [m]: the scale of the absolute ground-penetration floor and of the
        base-height check.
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
    compile_time_s: float = 0.0
    skeleton_edges: tuple[tuple[int, int], ...] = ()
    actuators: dict[str, ActuatorInfo] = field(default_factory=dict)
    messages: tuple[str, ...] = ()
    joint_limits_rad: dict[str, tuple[float, float]] = field(default_factory=dict)
    reference_penetration_m: float | None = None
    leg_length_m: float | None = None
    overrides: tuple[str, ...] = ()
    legs: tuple[str | None, ...] = ()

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

    def timing(self) -> dict[str, float]:
        """The pipeline's wall time and its parts [s]: ``total``, ``compiling`` (C code of simulators not
        yet in the compile cache), ``integrating`` (every step's integrator) and ``rest`` (models,
        filters, kinematics)."""
        total = float(self.metadata.wall_time_s)
        compiling = float(self.metadata.compile_time_s)
        integrating = float(sum(s.wall_time_s for s in self.stats.values()))
        return {"total": total, "compiling": compiling, "integrating": integrating,
                "rest": max(0.0, total - compiling - integrating)}

    def timing_text(self) -> str:
        """:meth:`timing` in words, e.g. ``pipeline 24.87 s: compiling 23.90 s, integrating 0.06 s, other 0.91 s``."""
        t = self.timing()
        return (f"pipeline {t['total']:.2f} s: compiling {t['compiling']:.2f} s, integrating {t['integrating']:.2f} s, "
                f"other {t['rest']:.2f} s")

    def __post_init__(self) -> None:
        if isinstance(self.metadata, Mapping):  # results built by older code or loaded from JSON
            object.__setattr__(self, "metadata", RunMetadata.from_dict(self.metadata))


