"""Plain result types of the pipeline, with save/load as NPZ + CSV + JSON (never pickle)."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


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
            w = csv.writer(fh)
            w.writerow(header)
            for row in data:
                w.writerow([f"{x:.9g}" for x in row])
        return path

    def save_npz(self, path: Path) -> Path:
        """Save as compressed NPZ (arrays only; column labels in a JSON side entry)."""
        np.savez_compressed(path, time=self.time, **{f"s__{k}": v for k, v in self.signals.items()},
                            columns=np.array(json.dumps({k: list(v) for k, v in self.columns.items()})))
        return path

    @classmethod
    def load_npz(cls, path: Path) -> "Trajectory":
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
    metadata : dict
        Joint names, groups, feet, settings, provenance.
    """

    problem_name: str
    status: str
    stiff: Trajectory
    computed: Trajectory
    elastic: Trajectory
    reference: Trajectory
    stats: dict[str, StepStats]
    metadata: dict[str, Any]

    @property
    def success(self) -> bool:
        """True when every step integrated to the end."""
        return self.status == "ok"
