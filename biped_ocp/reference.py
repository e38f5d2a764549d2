"""Reference motions: the desired joint trajectories q_d(t) of the three-step pipeline.

One responsibility: turn a motion description (the paper's hopping postures, or a human gait
cycle in a CSV file) into a :class:`ReferenceMotion`, a truncated Fourier series per actuated
joint that evaluates q_d, dq_d/dt and d^2q_d/dt^2 exactly, both in NumPy and as a CasADi
expression (so an integrator can use the reference inside its right-hand side).

Robot joint conventions (all sagittal joints rotate about -y; x forward, z up):

* hip   + = flexion (thigh forward), range [-10, 50] deg;
* knee  0 = straight, negative = flexion, range [-90, 0] deg;
* ankle + = dorsiflexion (toes up), 0 = foot perpendicular to the shank, range [-60, 20] deg.

Joint order everywhere: :data:`JOINT_NAMES` = (hip_r, knee_r, ankle_r, hip_l, knee_l, ankle_l).
Angles are in rad, times in s inside this module; degrees only in ``*_deg`` arguments and in
the gait CSV files.

Reference: K. Radkhah, O. von Stryk, "Actuation requirements for hopping and running of the
musculoskeletal robot BioBiped1", IROS 2011, Sec. V.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal, Union

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_ocp.errors import ReferenceDataError
from biped_ocp.model.numeric import softplus, tanh
from biped_ocp.paths import DATA_DIR

__all__ = [
    "BIOBIPED1_JOINT_RANGES_DEG",
    "DEFAULT_RUNNING_CSV",
    "HOPPING_CYCLE_S",
    "HOPPING_Q1_DEG",
    "HOPPING_Q2_DEG",
    "HOPPING_TURNAROUND_S",
    "JOINT_NAMES",
    "RUNNING_CYCLE_S",
    "RUNNING_N_HARMONICS",
    "GaitCycle",
    "RangeExcursion",
    "ReferenceMotion",
    "fit_fourier_series",
    "hopping_reference",
    "load_gait_csv",
    "running_reference",
]

#: The six actuated sagittal joints, in the order used by every array of this module.
JOINT_NAMES: tuple[str, ...] = ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
#: Joint ranges of BioBiped1 (hip, knee, ankle) in deg, paper Fig. 3.
BIOBIPED1_JOINT_RANGES_DEG: tuple[tuple[float, float], ...] = ((-10.0, 50.0), (-90.0, 0.0), (-60.0, 20.0))

#: Hopping posture q1 (extended) as (hip, knee, ankle) in deg, paper Sec. V-A.
HOPPING_Q1_DEG: tuple[float, float, float] = (0.0, -10.0, -35.0)
#: Hopping posture q2 (flexed) as (hip, knee, ankle) in deg, paper Sec. V-A.
HOPPING_Q2_DEG: tuple[float, float, float] = (20.0, -50.0, 0.0)
#: Hopping cycle time in s (3.125 Hz), paper Sec. V-A.
HOPPING_CYCLE_S = 0.32
#: Default turnaround time of the hopping profile in s (4 sigma of the Gaussian smoothing).
HOPPING_TURNAROUND_S = 0.006
#: Running cycle time of the paper's human subject in s, paper Sec. V-B.
RUNNING_CYCLE_S = 0.8621
#: Default number of harmonics of the least-squares fit of the running cycle.
RUNNING_N_HARMONICS = 12
#: The shipped human running mean cycle (BMC-RIC data, CC BY 4.0; see data/gait/README.md).
DEFAULT_RUNNING_CSV = DATA_DIR / "gait" / "running_mean_cycle.csv"

#: Column names of the gait CSV form (right leg, human conventions, degrees).
GAIT_PCT_COLUMN = "gait_cycle_pct"
GAIT_ANGLE_COLUMNS: tuple[str, str, str] = (
    "hip_flexion_r_deg",
    "knee_flexion_r_deg",
    "ankle_dorsiflexion_r_deg",
)
#: Optional column: right-leg vertical ground reaction force of the human in body weights.
GAIT_VGRF_COLUMN = "vgrf_r_bw_subject1"
#: Fewest data rows a gait CSV may have (one sample every 5 % of the cycle).
GAIT_MIN_SAMPLES = 21
#: Largest plausible |joint angle| in a gait CSV, deg.
GAIT_MAX_ABS_ANGLE_DEG = 180.0
#: Plausible range of the vertical GRF column, body weights (small negative force-plate noise allowed).
GAIT_VGRF_RANGE_BW: tuple[float, float] = (-0.1, 10.0)

# human -> robot sign of (hip_flexion, knee_flexion, ankle_dorsiflexion) -> (hip, knee, ankle)
_HUMAN_TO_ROBOT_SIGN = np.array([1.0, -1.0, 1.0])
_PCT_TOL = 1e-6  # tolerance on the 0 % and 100 % end points of gait_cycle_pct
_FIT_MAX_COND = 1e8  # largest condition number of the least-squares design matrix
_HOPPING_TAIL = 1e-13  # relative size of the first neglected Gaussian factor of the hopping series
_HOPPING_MAX_HARMONICS = 1000  # refuse turnarounds so short that the series gets longer than this
_ANALYSIS_SAMPLES = 20000  # samples per cycle for range excursions and peak rates

_PROPORTIONAL_RTOL = 8.0 * np.finfo(float).eps  # rows this close to proportional share one series

#: a NumPy array of times or a CasADi scalar: what the evaluation kernel computes with
_Expr = Union[NDArray[np.float64], ca.SX, float]


@dataclass(frozen=True)
class _Plan:
    """Evaluation plan of a ReferenceMotion (see ReferenceMotion._plan)."""

    terms: NDArray[np.float64]  # (n_series, K, 6): q cos/sin, dq cos/sin, ddq cos/sin coefficients
    group: tuple[int, ...]  # per joint: index of its shared series, -1 = constant joint
    scale: tuple[float, ...]  # per joint: factor on its shared series


# --------------------------------------------------------------------------------------------
# result types
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RangeExcursion:
    """Where a reference leaves one side of a joint's range during one cycle.

    Attributes
    ----------
    joint : str
        Joint name from :data:`JOINT_NAMES`.
    side : {"lower", "upper"}
        Which limit is crossed.
    limit : float
        The crossed limit, rad.
    extreme : float
        The most extreme reference angle beyond the limit, rad.
    t_extreme_s : float
        Time of the extreme within the first cycle, s.
    fraction_outside : float
        Fraction of the cycle spent beyond the limit, 0..1.
    """

    joint: str
    side: Literal["lower", "upper"]
    limit: float
    extreme: float
    t_extreme_s: float
    fraction_outside: float

    @property
    def excess(self) -> float:
        """How far the extreme lies beyond the limit, rad (>= 0)."""
        return abs(self.extreme - self.limit)

    def __str__(self) -> str:
        return (
            f"{self.joint} beyond its {self.side} limit {math.degrees(self.limit):.1f} deg by "
            f"{math.degrees(self.excess):.2f} deg (extreme {math.degrees(self.extreme):.2f} deg at "
            f"t = {self.t_extreme_s:.4f} s; {100.0 * self.fraction_outside:.1f} % of the cycle outside)"
        )


@dataclass(frozen=True, eq=False)
class GaitCycle:
    """One gait cycle read from a CSV file, in the file's (human) conventions and units.

    Attributes
    ----------
    path : Path
        The file read.
    pct : ndarray, shape (n,)
        Gait cycle in %, strictly increasing from 0 to 100.
    hip_flexion_deg, knee_flexion_deg, ankle_dorsiflexion_deg : ndarray, shape (n,)
        Right-leg joint angles in deg; + = flexion, flexion, dorsiflexion.
    vgrf_bw : ndarray, shape (n,), or None
        Right-leg vertical ground reaction force in body weights, if the file has the column.
    lines : ndarray of int, shape (n,)
        Line number of each sample in the file (1 = header), for messages.
    """

    path: Path
    pct: NDArray[np.float64]
    hip_flexion_deg: NDArray[np.float64]
    knee_flexion_deg: NDArray[np.float64]
    ankle_dorsiflexion_deg: NDArray[np.float64]
    vgrf_bw: NDArray[np.float64] | None
    lines: NDArray[np.int64]

    @property
    def angles_deg(self) -> NDArray[np.float64]:
        """(hip_flexion, knee_flexion, ankle_dorsiflexion) as an (n, 3) array, deg."""
        return np.column_stack([self.hip_flexion_deg, self.knee_flexion_deg, self.ankle_dorsiflexion_deg])

    @property
    def closure_mismatch_deg(self) -> NDArray[np.float64]:
        """Angles at 100 % minus angles at 0 % per joint, deg (0 for a perfectly closed cycle)."""
        a = self.angles_deg
        return a[-1] - a[0]


@dataclass(frozen=True, eq=False)
class ReferenceMotion:
    """Desired joint trajectories q_d(t) of the six actuated joints as a truncated Fourier series.

    Per joint j, with omega = 2 pi / period_s::

        x_j(t) = mean_j + sum_i cos_coeffs[j, i] cos(k_i omega t) + sin_coeffs[j, i] sin(k_i omega t)

    and q_j = x_j, or, if ``soft_limit_width`` is set, q_j = s_j(x_j) with the smooth, strictly
    increasing saturation ``s(x) = x - w softplus((x - U)/w) + w softplus((L - x)/w)`` onto the
    joint range (L, U) of width w, which stays strictly inside (L, U) and differs from x by less
    than w exp(-d/w) at a distance d from both limits.

    Derivatives are analytic (term-by-term, and the chain rule through the saturation);
    :meth:`evaluate` (NumPy) and :meth:`casadi` (CasADi SX/MX) run the same operations in the
    same order, so they agree to rounding (bit for bit without the saturation).

    Attributes
    ----------
    name : str
        Short name of the motion ("hopping", "running").
    period_s : float
        Cycle time, s.
    mean : ndarray, shape (6,)
        Constant term per joint, rad.
    harmonics : ndarray of int, shape (K,)
        Harmonic numbers k_i >= 1, strictly increasing.
    cos_coeffs, sin_coeffs : ndarray, shape (6, K)
        Fourier coefficients per joint and harmonic, rad.
    description : str
        Provenance for reports: source, angle mapping, time scaling, smoothing or fit.
    joint_ranges : ndarray, shape (6, 2)
        (lower, upper) joint limits, rad, used for :attr:`range_excursions` and soft limiting.
    soft_limit_width : float or None
        Width w of the smooth saturation onto ``joint_ranges``, rad; None = no limiting.
    vgrf_table : tuple of two ndarrays or None
        (phase in [0, 1], right-leg human vertical GRF in body weights), or None.
    joint_names : tuple of str
        Names of the six joints, :data:`JOINT_NAMES`.
    """

    name: str
    period_s: float
    mean: NDArray[np.float64]
    harmonics: NDArray[np.int64]
    cos_coeffs: NDArray[np.float64]
    sin_coeffs: NDArray[np.float64]
    description: str
    joint_ranges: NDArray[np.float64]
    soft_limit_width: float | None = None
    vgrf_table: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    joint_names: tuple[str, ...] = JOINT_NAMES

    def __post_init__(self) -> None:
        nj = len(self.joint_names)
        if not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f"period_s must be a positive finite number of seconds, got {self.period_s!r}")
        harmonics = np.asarray(self.harmonics, dtype=np.int64).reshape(-1)
        if np.any(harmonics < 1) or np.any(np.diff(harmonics) <= 0):
            raise ValueError(f"harmonics must be strictly increasing integers >= 1, got {harmonics.tolist()}")
        k = harmonics.size
        arrays = {
            "mean": (self.mean, (nj,)),
            "cos_coeffs": (self.cos_coeffs, (nj, k)),
            "sin_coeffs": (self.sin_coeffs, (nj, k)),
            "joint_ranges": (self.joint_ranges, (nj, 2)),
        }
        for field_name, (value, shape) in arrays.items():
            arr = np.array(value, dtype=np.float64)
            if arr.shape != shape:
                raise ValueError(f"{field_name} must have shape {shape}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{field_name} must be finite")
            arr.setflags(write=False)
            object.__setattr__(self, field_name, arr)
        harmonics.setflags(write=False)
        object.__setattr__(self, "harmonics", harmonics)
        if np.any(self.joint_ranges[:, 0] >= self.joint_ranges[:, 1]):
            raise ValueError("joint_ranges must have lower < upper for every joint")
        if self.soft_limit_width is not None and not (0.0 < self.soft_limit_width < math.inf):
            raise ValueError(f"soft_limit_width must be > 0 rad or None, got {self.soft_limit_width!r}")
        if self.vgrf_table is not None:
            phase, value = (np.array(a, dtype=np.float64) for a in self.vgrf_table)
            if phase.shape != value.shape or phase.ndim != 1 or np.any(np.diff(phase) <= 0.0):
                raise ValueError("vgrf_table must be two equal-length 1-D arrays with increasing phase")
            phase.setflags(write=False)
            value.setflags(write=False)
            object.__setattr__(self, "vgrf_table", (phase, value))

    def __repr__(self) -> str:
        return (
            f"ReferenceMotion(name={self.name!r}, period_s={self.period_s:g}, "
            f"harmonics={self.harmonics.size}, soft_limit_width={self.soft_limit_width!r})"
        )

    # ---------------------------------------------------------------- derived constants
    @property
    def omega(self) -> float:
        """Fundamental angular frequency 2 pi / period_s, rad/s."""
        return 2.0 * math.pi / self.period_s

    @cached_property
    def _plan(self) -> _Plan:
        """How the series is evaluated: shared shape series, their coefficients and mixing.

        Joints whose coefficient rows are proportional (all joints of the hopping reference)
        share one series phi_i(t); q_j = mean_j + scale_j phi_i(t). Each shared series is a
        sum over harmonics of (coefficient x cos/sin), for q, dq and ddq separately.
        """
        rows = np.hstack([self.cos_coeffs, self.sin_coeffs])
        basis: list[NDArray[np.float64]] = []
        group: list[int] = []
        scale: list[float] = []
        for row in rows:
            peak = float(np.max(np.abs(row)))
            if peak == 0.0:
                group.append(-1)
                scale.append(0.0)
                continue
            for i, brow in enumerate(basis):
                p = int(np.argmax(np.abs(brow)))
                lam = float(row[p] / brow[p])
                if np.max(np.abs(row - lam * brow)) <= _PROPORTIONAL_RTOL * peak:
                    group.append(i)
                    scale.append(lam)
                    break
            else:
                group.append(len(basis))
                scale.append(1.0)
                basis.append(row)
        k = self.harmonics.size
        coef = np.array(basis).reshape(len(basis), 2 * k)
        a, b = coef[:, :k], coef[:, k:]
        kw = self.harmonics.astype(np.float64) * self.omega
        # per series and harmonic: (q_cos, q_sin, dq_cos, dq_sin, ddq_cos, ddq_sin)
        terms = np.stack([a, b, kw * b, -kw * a, -(kw**2) * a, -(kw**2) * b], axis=-1)
        return _Plan(terms=terms, group=tuple(group), scale=tuple(scale))

    def _kernel(
        self, t: _Expr, cos: Callable[[_Expr], _Expr], sin: Callable[[_Expr], _Expr]
    ) -> list[list[_Expr]]:
        """q, dq, ddq per joint (lists of 6) for NumPy arrays or CasADi scalars, same operations.

        cos(k omega t) and sin(k omega t) come from the angle-addition recurrence from one
        harmonic to the next (one cos and one sin per distinct harmonic step instead of per
        harmonic), which keeps the CasADi expression cheap; its rounding error grows with the
        number of harmonics, about 1e-14 relative for 200 harmonics.
        """
        plan = self._plan
        n_series = plan.terms.shape[0]
        acc: list[list[_Expr]] = [[0.0] * 3 for _ in range(n_series)]
        steps: dict[int, tuple[_Expr, _Expr]] = {}
        c = s = 0.0
        k_prev = 0
        for i, k in enumerate(self.harmonics):
            k = int(k)
            if i == 0:
                arg = (float(k) * self.omega) * t
                c, s = cos(arg), sin(arg)
            else:
                d = k - k_prev
                if d not in steps:
                    arg = (float(d) * self.omega) * t
                    steps[d] = (cos(arg), sin(arg))
                cd, sd = steps[d]
                c, s = c * cd - s * sd, s * cd + c * sd
            k_prev = k
            for m in range(n_series):
                coeffs = plan.terms[m, i]
                for order in range(3):
                    ac, bs = float(coeffs[2 * order]), float(coeffs[2 * order + 1])
                    if ac != 0.0:
                        acc[m][order] = acc[m][order] + ac * c
                    if bs != 0.0:
                        acc[m][order] = acc[m][order] + bs * s
        out: list[list[_Expr]] = [[], [], []]
        for j, (g, lam) in enumerate(zip(plan.group, plan.scale)):
            for order in range(3):
                base = float(self.mean[j]) if order == 0 else 0.0
                out[order].append(base if g < 0 else base + lam * acc[g][order])
        return out

    # ---------------------------------------------------------------- numeric evaluation
    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Desired joint angles, velocities and accelerations at times ``t``.

        Parameters
        ----------
        t : array_like, shape (n,) or scalar
            Times, s.

        Returns
        -------
        q, dq, ddq : ndarray, shape (n, 6)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s^2), exact analytic
            derivatives of the series, joints in :attr:`joint_names` order.
        """
        t = np.asarray(t, dtype=np.float64)
        if t.ndim > 1:
            raise ValueError(f"t must be a scalar or a 1-D array of times in s, got shape {t.shape}")
        t = np.atleast_1d(t)
        q, dq, ddq = (
            np.column_stack([np.broadcast_to(np.asarray(x, dtype=np.float64), t.shape) for x in cols])
            for cols in self._kernel(t, np.cos, np.sin)
        )
        if self.soft_limit_width is not None:
            lo, hi = self.joint_ranges[:, 0], self.joint_ranges[:, 1]
            q, dq, ddq = _soft_limit(q, dq, ddq, lo, hi, self.soft_limit_width)
        return q, dq, ddq

    # ---------------------------------------------------------------- symbolic evaluation
    @cached_property
    def casadi_function(self) -> ca.Function:
        """The reference as a CasADi function ``(t) -> (q, dq, ddq)``.

        Input ``t`` (scalar, s); outputs ``q`` (6x1, rad), ``dq`` (6x1, rad/s), ``ddq`` (6x1,
        rad/s^2). Built from SX once per object and cached; call it with SX or MX arguments.
        """
        t = ca.SX.sym("t")
        qv, dqv, ddqv = (ca.vertcat(*[ca.SX(x) for x in cols]) for cols in self._kernel(t, ca.cos, ca.sin))
        if self.soft_limit_width is not None:
            lo, hi = ca.DM(self.joint_ranges[:, 0]), ca.DM(self.joint_ranges[:, 1])
            qv, dqv, ddqv = _soft_limit(qv, dqv, ddqv, lo, hi, self.soft_limit_width)
        return ca.Function(f"reference_{self.name}", [t], [qv, dqv, ddqv], ["t"], ["q", "dq", "ddq"])

    def casadi(self, t: ca.SX | ca.MX) -> tuple[ca.SX | ca.MX, ca.SX | ca.MX, ca.SX | ca.MX]:
        """The same reference as :meth:`evaluate`, as CasADi expressions of a scalar time.

        Parameters
        ----------
        t : casadi.SX or casadi.MX, scalar
            Time, s (a symbol or any scalar expression).

        Returns
        -------
        q, dq, ddq : casadi.SX or casadi.MX, shape (6, 1)
            Joint angles (rad), velocities (rad/s), accelerations (rad/s^2); SX in, SX out
            (inlined), MX in, MX out (a call of :attr:`casadi_function`).
        """
        shape = getattr(t, "shape", None)
        if shape != (1, 1):
            raise ValueError(f"t must be a scalar CasADi SX or MX expression, got {type(t).__name__} {shape}")
        q, dq, ddq = self.casadi_function(t)
        return q, dq, ddq

    # ---------------------------------------------------------------- analyses for reports
    def human_vgrf_bw(self, t: ArrayLike) -> NDArray[np.float64] | None:
        """Vertical ground reaction force of the human the reference comes from, if known.

        Parameters
        ----------
        t : array_like, shape (n,) or scalar
            Times, s (the human cycle time-scaled to :attr:`period_s`).

        Returns
        -------
        ndarray, shape (n, 2), or None
            (right, left) vertical GRF in body weights, linearly interpolated between the
            file's samples; the left foot is the right one shifted by half a cycle. None if the
            reference has no GRF data (hopping, or a CSV without the column).
        """
        if self.vgrf_table is None:
            return None
        phase_table, value = self.vgrf_table
        phase = np.atleast_1d(np.asarray(t, dtype=np.float64)) / self.period_s
        right = np.interp(np.mod(phase, 1.0), phase_table, value)
        left = np.interp(np.mod(phase + 0.5, 1.0), phase_table, value)
        return np.column_stack([right, left])

    @cached_property
    def range_excursions(self) -> tuple[RangeExcursion, ...]:
        """Every (joint, side) where the reference leaves :attr:`joint_ranges` within a cycle.

        Found on a grid of 20000 samples per cycle (the extreme's time is accurate to
        period_s / 20000). Empty if the reference stays within the ranges.
        """
        t = np.arange(_ANALYSIS_SAMPLES) * (self.period_s / _ANALYSIS_SAMPLES)
        q, _, _ = self.evaluate(t)
        found = []
        for j, joint in enumerate(self.joint_names):
            lower, upper = self.joint_ranges[j]
            for side, outside, pick in (
                ("lower", q[:, j] < lower, np.argmin),
                ("upper", q[:, j] > upper, np.argmax),
            ):
                if np.any(outside):
                    i = int(pick(q[:, j]))
                    found.append(
                        RangeExcursion(
                            joint=joint,
                            side=side,
                            limit=float(lower if side == "lower" else upper),
                            extreme=float(q[i, j]),
                            t_extreme_s=float(t[i]),
                            fraction_outside=float(np.mean(outside)),
                        )
                    )
        return tuple(found)

    def peak_rates(self, n_samples: int = _ANALYSIS_SAMPLES) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Largest |velocity| and |acceleration| per joint over one cycle.

        Parameters
        ----------
        n_samples : int
            Uniform samples per cycle.

        Returns
        -------
        dq_max : ndarray, shape (6,)
            max |dq_d|, rad/s.
        ddq_max : ndarray, shape (6,)
            max |ddq_d|, rad/s^2.
        """
        if n_samples < 2:
            raise ValueError(f"n_samples must be >= 2, got {n_samples}")
        t = np.arange(n_samples) * (self.period_s / n_samples)
        _, dq, ddq = self.evaluate(t)
        return np.max(np.abs(dq), axis=0), np.max(np.abs(ddq), axis=0)


# --------------------------------------------------------------------------------------------
# smooth saturation onto the joint ranges
# --------------------------------------------------------------------------------------------


def _soft_limit(x, dx, ddx, lower, upper, w: float):
    """Smooth saturation y = x - w softplus((x - upper)/w) + w softplus((lower - x)/w), with its rates.

    Works on numpy arrays (x of shape (n, 6), limits (6,)) and CasADi columns (x (6, 1), limits DM)
    alike, through :mod:`biped_ocp.model.numeric`.
    """
    zu = (x - upper) / w
    zl = (lower - x) / w
    y = x - w * softplus(zu, 1.0) + w * softplus(zl, 1.0)
    su, sl = 0.5 * (1.0 + tanh(0.5 * zu)), 0.5 * (1.0 + tanh(0.5 * zl))
    dy_dx = 1.0 - su - sl
    d2y_dx2 = (-su * (1.0 - su) + sl * (1.0 - sl)) / w
    return y, dy_dx * dx, d2y_dx2 * dx * dx + dy_dx * ddx


# --------------------------------------------------------------------------------------------
# hopping
# --------------------------------------------------------------------------------------------


def _leg_vector(values: Sequence[float], what: str) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be three finite numbers (hip, knee, ankle), got {values!r}")
    return arr


def _ranges_rad(joint_ranges_deg: Sequence[tuple[float, float]]) -> NDArray[np.float64]:
    leg = np.asarray(joint_ranges_deg, dtype=np.float64)
    if leg.shape != (3, 2) or not np.all(np.isfinite(leg)) or np.any(leg[:, 0] >= leg[:, 1]):
        raise ValueError(
            "joint_ranges_deg must be three finite (lower, upper) pairs with lower < upper for "
            f"(hip, knee, ankle), got {joint_ranges_deg!r}"
        )
    return np.deg2rad(np.vstack([leg, leg]))


def _rpm(rad_s: NDArray[np.float64]) -> NDArray[np.float64]:
    return rad_s * 60.0 / (2.0 * math.pi)


def _join(values: ArrayLike, fmt: str) -> str:
    """'a/b/c' of the formatted values, for descriptions."""
    return "/".join(format(float(x), fmt) for x in np.asarray(values).reshape(-1))


def hopping_reference(
    q1_deg: Sequence[float] = HOPPING_Q1_DEG,
    q2_deg: Sequence[float] = HOPPING_Q2_DEG,
    cycle_s: float = HOPPING_CYCLE_S,
    *,
    turnaround_s: float = HOPPING_TURNAROUND_S,
    n_harmonics: int | None = None,
    start_at: Literal["q1", "q2"] = "q1",
    joint_ranges_deg: Sequence[tuple[float, float]] = BIOBIPED1_JOINT_RANGES_DEG,
) -> ReferenceMotion:
    """Synchronous two-legged hopping between the postures q1 and q2 (paper Sec. V-A).

    Profile: the triangle wave between q1 and q2 (constant joint speed, the paper's reported
    maximum speeds are range / (cycle / 2)), convolved with a periodic Gaussian kernel of standard
    deviation sigma = turnaround_s / 4, and rescaled so that q1 and q2 are reached exactly. In
    Fourier form (odd harmonics k only, omega = 2 pi / cycle_s)::

        q(t) = m + (q_start - m) * g(t) / g(0),   m = (q1 + q2) / 2,
        g(t) = sum_k (8 / (pi k)^2) exp(-(k omega sigma)^2 / 2) cos(k omega t).

    Why this shape: the Gaussian kernel is positive, so the joint velocity (a square wave
    convolved with it) passes monotonically from one plateau to the other, with no Gibbs
    overshoot; the result is C-infinity (an entire function of t); and all coefficients of g
    are positive, so the extremes are exactly g(0) and g(cycle/2) = -g(0), i.e. q_start at
    t = 0 and the other posture at t = cycle/2, to rounding (about 1e-15 rad). The series is
    truncated where the Gaussian factor falls below 1e-13, so truncation changes q, dq and ddq
    by less than about 1e-12 of their peaks.

    Because of the rescaling, the velocity plateau is range / (cycle/2) / (1 - 4 sqrt(2/pi)
    sigma / cycle) approximately: with the defaults (cycle 0.32 s, turnaround 6 ms) about
    1.5 % above the ideal triangle's 20.8 / 41.7 / 36.5 rpm, i.e. about 21.2 / 42.3 / 37.0 rpm
    for hip / knee / ankle, each of which rounds to the paper's 21 / 42 / 37 rpm. The price of
    the short turnaround is the acceleration at the reversals, 2 v_max / (sigma sqrt(2 pi)):
    about 1.2e3 / 2.4e3 / 2.1e3 rad/s^2 (hip / knee / ankle) with the defaults; a longer
    turnaround lowers it in proportion and raises the plateau speed (1 rpm is exceeded on the
    knee above about 12 ms). :meth:`ReferenceMotion.peak_rates` measures both.

    Parameters
    ----------
    q1_deg : sequence of 3 float
        Extended posture (hip, knee, ankle), deg, robot conventions.
    q2_deg : sequence of 3 float
        Flexed posture (hip, knee, ankle), deg.
    cycle_s : float
        Cycle time (q_start -> other posture -> q_start), s.
    turnaround_s : float
        Duration of each velocity reversal, s, defined as 4 sigma of the Gaussian kernel (the
        velocity passes from -95 % to +95 % of its plateau within it). 0 < turnaround_s <=
        cycle_s / 2.
    n_harmonics : int or None
        Number of odd harmonics (1, 3, ..., 2 n - 1). None: as many as needed for the 1e-13
        truncation rule above. Fewer terms give a coarser but still C-infinity profile whose
        extremes are still exactly q1 and q2.
    start_at : {"q1", "q2"}
        Posture at t = 0.
    joint_ranges_deg : sequence of 3 (lower, upper) pairs
        Joint ranges (hip, knee, ankle), deg, for :attr:`ReferenceMotion.range_excursions`.

    Returns
    -------
    ReferenceMotion
        Both legs identical; ``human_vgrf_bw`` returns None.
    """
    q1 = np.deg2rad(_leg_vector(q1_deg, "q1_deg"))
    q2 = np.deg2rad(_leg_vector(q2_deg, "q2_deg"))
    if not (math.isfinite(cycle_s) and cycle_s > 0.0):
        raise ValueError(f"cycle_s must be a positive number of seconds, got {cycle_s!r}")
    if not (math.isfinite(turnaround_s) and 0.0 < turnaround_s <= 0.5 * cycle_s):
        raise ValueError(
            f"turnaround_s must be in (0, cycle_s / 2] = (0, {0.5 * cycle_s:g}] s, got {turnaround_s!r}"
        )
    if start_at not in ("q1", "q2"):
        raise ValueError(f"start_at must be 'q1' or 'q2', got {start_at!r}")
    ranges = _ranges_rad(joint_ranges_deg)

    omega = 2.0 * math.pi / cycle_s
    sigma = 0.25 * turnaround_s
    if n_harmonics is None:
        k_needed = math.sqrt(2.0 * math.log(1.0 / _HOPPING_TAIL)) / (omega * sigma)
        n_terms = int(math.ceil((k_needed + 1.0) / 2.0))
        if n_terms > _HOPPING_MAX_HARMONICS:
            raise ValueError(
                f"turnaround_s = {turnaround_s:g} s needs {n_terms} harmonics (more than "
                f"{_HOPPING_MAX_HARMONICS}); use a longer turnaround or set n_harmonics"
            )
    else:
        if int(n_harmonics) != n_harmonics or n_harmonics < 1:
            raise ValueError(f"n_harmonics must be a positive integer or None, got {n_harmonics!r}")
        n_terms = int(n_harmonics)
    k = np.arange(1, 2 * n_terms, 2)
    weights = 8.0 / (math.pi * k) ** 2 * np.exp(-0.5 * (k * omega * sigma) ** 2)
    g0 = float(np.sum(weights))
    q_start = q1 if start_at == "q1" else q2
    mid = 0.5 * (q1 + q2)
    half = np.concatenate([q_start - mid, q_start - mid])
    cos_coeffs = np.outer(half, weights / g0)

    ref = ReferenceMotion(
        name="hopping",
        period_s=float(cycle_s),
        mean=np.concatenate([mid, mid]),
        harmonics=k,
        cos_coeffs=cos_coeffs,
        sin_coeffs=np.zeros_like(cos_coeffs),
        description="",
        joint_ranges=ranges,
    )
    dq_max, ddq_max = ref.peak_rates()
    description = (
        "Hopping (computer generated, Radkhah & von Stryk 2011 Sec. V-A): both legs together "
        f"between q1 = ({_join(np.rad2deg(q1), '.3g')}) deg and q2 = ({_join(np.rad2deg(q2), '.3g')}) deg "
        f"(hip/knee/ankle), starting at {start_at}, cycle {cycle_s:g} s; profile: triangle wave "
        f"smoothed by a Gaussian kernel (turnaround {1e3 * turnaround_s:g} ms = 4 sigma), "
        f"{k.size} odd harmonics, rescaled to reach q1 and q2 exactly; peak joint speed "
        f"{_join(_rpm(dq_max[:3]), '.1f')} rpm, peak acceleration "
        f"{_join(ddq_max[:3], '.0f')} rad/s^2 (hip/knee/ankle)."
    )
    excursions = ref.range_excursions
    if excursions:
        description += " Leaves the joint ranges: " + "; ".join(str(e) for e in excursions) + "."
    return dataclasses.replace(ref, description=description)


# --------------------------------------------------------------------------------------------
# gait CSV loading and fitting
# --------------------------------------------------------------------------------------------


def _data_error(path: Path, where: str, problem: str, allowed: str) -> ReferenceDataError:
    where_text = f", {where}" if where else ""
    return ReferenceDataError(f"reference data file '{path}'{where_text}: {problem}. Allowed: {allowed}.")


_FORM = (
    f"a comma-separated text file whose first line names the columns {GAIT_PCT_COLUMN}, "
    f"{', '.join(GAIT_ANGLE_COLUMNS)} (other columns are ignored, {GAIT_VGRF_COLUMN} is used "
    "if present), followed by one row of numbers per sample"
)


def load_gait_csv(path: str | Path) -> GaitCycle:
    """Read one gait cycle from a CSV file of the form of ``running_mean_cycle.csv``.

    The form: a header line with the columns ``gait_cycle_pct`` (0..100 % of the cycle, strictly
    increasing, first 0 and last 100), ``hip_flexion_r_deg``, ``knee_flexion_r_deg``,
    ``ankle_dorsiflexion_r_deg`` (right leg, deg, + = flexion / flexion / dorsiflexion) and
    optionally ``vgrf_r_bw_subject1`` (right-leg vertical GRF, body weights); other columns are
    allowed and ignored; at least :data:`GAIT_MIN_SAMPLES` data rows; |angle| <= 180 deg.
    Blank lines are skipped.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    GaitCycle
        The samples, in the file's conventions and units.

    Raises
    ------
    ReferenceDataError
        If the file is missing, empty, not CSV text or breaks the form; the message names the
        file, the line and column, the bad value and what is allowed.
    """
    path = Path(path)
    rows = _read_rows(path)
    header_line, header = rows[0]
    index = _column_index(path, header_line, header)
    data_rows = rows[1:]
    if len(data_rows) < GAIT_MIN_SAMPLES:
        first = data_rows[0][0] if data_rows else header_line + 1
        last = data_rows[-1][0] if data_rows else header_line + 1
        lines_text = f"line {first}" if first == last else f"lines {first}-{last}"
        raise _data_error(
            path,
            f"{lines_text}, column {GAIT_PCT_COLUMN!r}",
            f"too few samples: {len(data_rows)} data row{'s' if len(data_rows) != 1 else ''}",
            f"at least {GAIT_MIN_SAMPLES} data rows (one sample every 5 % of the cycle or denser)",
        )
    values = {c: np.empty(len(data_rows)) for c in index}
    lines = np.array([ln for ln, _ in data_rows], dtype=np.int64)
    for r, (line, fields) in enumerate(data_rows):
        if len(fields) != len(header):
            raise _data_error(
                path,
                f"line {line}",
                f"the row has {len(fields)} fields but the header has {len(header)}",
                "the same number of comma-separated fields in every row as in the header",
            )
        for c, i in index.items():
            values[c][r] = _parse_number(path, line, c, fields[i])
    _check_values(path, values, lines)
    for arr in (*values.values(), lines):
        arr.setflags(write=False)
    return GaitCycle(
        path=path,
        pct=values[GAIT_PCT_COLUMN],
        hip_flexion_deg=values[GAIT_ANGLE_COLUMNS[0]],
        knee_flexion_deg=values[GAIT_ANGLE_COLUMNS[1]],
        ankle_dorsiflexion_deg=values[GAIT_ANGLE_COLUMNS[2]],
        vgrf_bw=values.get(GAIT_VGRF_COLUMN),
        lines=lines,
    )


def _read_rows(path: Path) -> list[tuple[int, list[str]]]:
    """Non-blank rows of a CSV text file as (line number, stripped fields); file-level checks."""
    if not path.exists():
        raise _data_error(path, "", "the file does not exist", "the path of an existing CSV file")
    if path.is_dir():
        raise _data_error(path, "", "this is a directory, not a file", "the path of a CSV file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise _data_error(path, "", f"the file cannot be read ({exc.strerror})", "a readable CSV file") from exc
    if not raw.strip():
        raise _data_error(path, "line 1", "the file is empty", _FORM)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise _data_error(
            path, f"line {line}", f"byte {exc.start} is not UTF-8 text, so this is not a CSV file", _FORM
        ) from exc
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise _data_error(path, f"line {line}", "the file contains NUL bytes, so this is not a CSV file", _FORM)
    reader = csv.reader(io.StringIO(text))
    rows: list[tuple[int, list[str]]] = []
    try:
        for fields in reader:
            if any(f.strip() for f in fields):
                rows.append((reader.line_num, [f.strip() for f in fields]))
    except csv.Error as exc:
        raise _data_error(path, f"line {reader.line_num}", f"not valid CSV ({exc})", _FORM) from exc
    return rows


def _column_index(path: Path, header_line: int, header: list[str]) -> dict[str, int]:
    """Field index of each column used (the required ones, and the GRF column if present)."""
    if len(header) < 2:
        raise _data_error(
            path,
            f"line {header_line}",
            f"the header {_short(','.join(header))!r} is not a comma-separated list of column names "
            f"(found {len(header)} field)",
            _FORM,
        )
    used = (GAIT_PCT_COLUMN, *GAIT_ANGLE_COLUMNS, GAIT_VGRF_COLUMN)
    for name in used:
        if header.count(name) > 1:
            raise _data_error(path, f"line {header_line}, column {name!r}", "the column appears twice", _FORM)
    missing = [c for c in used[:-1] if c not in header]
    if missing:
        raise _data_error(
            path,
            f"line {header_line}",
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(repr(c) for c in missing)} "
            f"(the header has {', '.join(repr(h) for h in header)})",
            _FORM,
        )
    return {c: header.index(c) for c in used if c in header}


def _check_values(path: Path, values: dict[str, NDArray[np.float64]], lines: NDArray[np.int64]) -> None:
    """Cycle coverage and monotonicity of gait_cycle_pct, plausible angles and GRF."""
    pct = values[GAIT_PCT_COLUMN]
    for r in range(1, pct.size):
        if not pct[r] > pct[r - 1]:
            raise _data_error(
                path,
                f"line {lines[r]}, column {GAIT_PCT_COLUMN!r}",
                f"value {pct[r]:g} does not increase on {pct[r - 1]:g} at line {lines[r - 1]}",
                "strictly increasing gait cycle percentages from 0 to 100",
            )
    for r, expected in ((0, 0.0), (pct.size - 1, 100.0)):
        if abs(pct[r] - expected) > _PCT_TOL:
            raise _data_error(
                path,
                f"line {lines[r]}, column {GAIT_PCT_COLUMN!r}",
                f"the cycle {'starts' if r == 0 else 'ends'} at {pct[r]:g} %, so the samples do not "
                "cover the whole cycle 0..100 %",
                f"a first value of 0 and a last value of 100 (within {_PCT_TOL:g})",
            )
    limits = {c: (-GAIT_MAX_ABS_ANGLE_DEG, GAIT_MAX_ABS_ANGLE_DEG) for c in GAIT_ANGLE_COLUMNS}
    limits[GAIT_VGRF_COLUMN] = GAIT_VGRF_RANGE_BW
    for c, (lo, hi) in limits.items():
        if c not in values:
            continue
        bad = np.nonzero((values[c] < lo) | (values[c] > hi))[0]
        if bad.size:
            r = int(bad[0])
            if c == GAIT_VGRF_COLUMN:
                what = "body weights is not a plausible vertical ground reaction force"
                allowed = f"values in [{lo:g}, {hi:g}] body weights"
            else:
                what = "deg is not a plausible joint angle"
                allowed = f"angles in degrees with |angle| <= {hi:g}"
            raise _data_error(path, f"line {lines[r]}, column {c!r}", f"value {values[c][r]:g} {what}", allowed)


def _short(text: str, n: int = 60) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def _parse_number(path: Path, line: int, column: str, text: str) -> float:
    where = f"line {line}, column {column!r}"
    allowed = "a finite decimal number" + (" (deg)" if column in GAIT_ANGLE_COLUMNS else "")
    try:
        value = float(text)
    except ValueError:
        shown = repr(_short(text)) if text else "an empty field"
        raise _data_error(path, where, f"value {shown} is not a number", allowed) from None
    if math.isnan(value):
        raise _data_error(path, where, f"value {text!r} is NaN (a missing sample)", allowed)
    if math.isinf(value):
        raise _data_error(path, where, f"value {text!r} is infinite", allowed)
    return value


def _design_matrix(phase_pct: NDArray[np.float64], n_harmonics: int) -> NDArray[np.float64]:
    x = 2.0 * math.pi * np.asarray(phase_pct, dtype=np.float64) / 100.0
    cols = [np.ones_like(x)]
    for k in range(1, n_harmonics + 1):
        cols += [np.cos(k * x), np.sin(k * x)]
    return np.column_stack(cols)


def fit_fourier_series(
    phase_pct: ArrayLike, values: ArrayLike, n_harmonics: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares Fourier series f(p) = a0 + sum_k a_k cos(2 pi k p/100) + b_k sin(2 pi k p/100).

    Parameters
    ----------
    phase_pct : array_like, shape (n,)
        Sample phases p in % of the cycle (give each phase of the periodic cycle once: drop a
        100 % sample that repeats 0 %).
    values : array_like, shape (n,) or (n, m)
        Samples of m signals (any unit; the coefficients have the same unit).
    n_harmonics : int
        Highest harmonic K >= 1; needs n >= 2 K + 1 samples.

    Returns
    -------
    a0 : ndarray, shape (m,)
    cos_coeffs, sin_coeffs : ndarray, shape (m, K)
        a_k and b_k for k = 1..K. For 1-D ``values``, m = 1.
    """
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise ValueError(f"n_harmonics must be a positive integer, got {n_harmonics!r}")
    p = np.asarray(phase_pct, dtype=np.float64).reshape(-1)
    y = np.asarray(values, dtype=np.float64)
    y = y.reshape(-1, 1) if y.ndim == 1 else y
    if y.shape[0] != p.size:
        raise ValueError(f"values has {y.shape[0]} samples but phase_pct has {p.size}")
    if p.size < 2 * n_harmonics + 1:
        raise ValueError(f"{p.size} samples are too few for {n_harmonics} harmonics (need {2 * n_harmonics + 1})")
    coeffs, *_ = np.linalg.lstsq(_design_matrix(p, int(n_harmonics)), y, rcond=None)
    return coeffs[0], coeffs[1::2].T.copy(), coeffs[2::2].T.copy()


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------


def _provenance(csv_path: Path) -> str:
    meta_path = csv_path.with_name(csv_path.stem + ".meta.json")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        source = str(meta["source"])
        return f"source: {source}"
    except (OSError, ValueError, KeyError, TypeError):
        return f"no readable provenance file {meta_path.name}"


def running_reference(
    csv_path: str | Path | None = None,
    cycle_s: float = RUNNING_CYCLE_S,
    *,
    n_harmonics: int = RUNNING_N_HARMONICS,
    clip_to_range: bool = False,
    clip_width_deg: float = 1.0,
    joint_ranges_deg: Sequence[tuple[float, float]] = BIOBIPED1_JOINT_RANGES_DEG,
) -> ReferenceMotion:
    """Running from a human gait cycle (paper Sec. V-B), time-scaled to ``cycle_s``.

    Steps:

    1. :func:`load_gait_csv` reads the cycle (default: the shipped BMC-RIC mean of 46 runners
       at 2.5 m/s, :data:`DEFAULT_RUNNING_CSV`, CC BY 4.0).
    2. Human -> robot conventions: hip = +hip_flexion, knee = -knee_flexion,
       ankle = +ankle_dorsiflexion (human angles are relative to the standing calibration
       posture, in which the foot is about perpendicular to the shank, the robot's ankle zero).
    3. Least-squares Fourier fit with ``n_harmonics`` harmonics of the samples with
       gait_cycle_pct < 100 (the 100 % sample is the 0 % sample of the next stride). The
       shipped mean cycle does not close exactly (100 % minus 0 %: hip +0.23, knee flexion
       -0.90, ankle +0.63 deg), so no periodic curve follows the last percent; with the
       default 12 harmonics every sample from 0 to 98 % is reproduced within 0.2 deg (8
       harmonics, as in ``running_mean_cycle_fourier.csv``, miss the ankle by up to 0.33 deg
       inside the cycle).
    4. Time scaling: 0..100 % -> 0..cycle_s (default the paper's 0.8621 s; the data's own
       runner took 0.765 s). Right leg = the data (t = 0 at right foot strike), left leg = the
       right one half a cycle later (symmetry assumed).

    Joint ranges: the human cycle leaves BioBiped1's ranges (shipped data: hip -13.7 deg below
    -10, knee flexion 91.3 deg beyond -90, ankle 22.1 deg dorsiflexion above 20). By default the
    data are kept and the excursions reported in :attr:`ReferenceMotion.range_excursions` and
    the description. ``clip_to_range=True`` instead passes each joint through a smooth,
    strictly increasing saturation of width ``clip_width_deg`` onto its range (see
    :class:`ReferenceMotion`), which stays inside the range, leaves angles farther than a few
    widths from the limits unchanged (by < w exp(-d/w)), and raises accelerations near the
    limits.

    Parameters
    ----------
    csv_path : str or Path or None
        Gait CSV of the form described in :func:`load_gait_csv`; None = the shipped mean cycle.
    cycle_s : float
        Cycle time the 0..100 % cycle is scaled to, s.
    n_harmonics : int
        Harmonics of the least-squares fit.
    clip_to_range : bool
        Smoothly limit the reference to ``joint_ranges_deg`` (False: keep the data, report the
        excursions).
    clip_width_deg : float
        Width of the smooth saturation, deg; between 0 and a quarter of the narrowest range.
    joint_ranges_deg : sequence of 3 (lower, upper) pairs
        Joint ranges (hip, knee, ankle), deg.

    Returns
    -------
    ReferenceMotion
        With ``human_vgrf_bw`` available if the CSV has the ``vgrf_r_bw_subject1`` column.

    Raises
    ------
    ReferenceDataError
        If the CSV is missing or malformed, or too sparse for the fit.
    """
    if not (math.isfinite(cycle_s) and cycle_s > 0.0):
        raise ValueError(f"cycle_s must be a positive number of seconds, got {cycle_s!r}")
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise ValueError(f"n_harmonics must be a positive integer, got {n_harmonics!r}")
    n_harmonics = int(n_harmonics)
    ranges = _ranges_rad(joint_ranges_deg)
    if clip_to_range:
        narrowest = float(np.min(np.rad2deg(ranges[:, 1] - ranges[:, 0])))
        if not (math.isfinite(clip_width_deg) and 0.0 < clip_width_deg <= 0.25 * narrowest):
            raise ValueError(
                f"clip_width_deg must be in (0, {0.25 * narrowest:g}] deg (a quarter of the narrowest "
                f"range), got {clip_width_deg!r}"
            )

    path = Path(csv_path) if csv_path is not None else DEFAULT_RUNNING_CSV
    gait = load_gait_csv(path)
    in_cycle = gait.pct < 100.0 - _PCT_TOL
    pct_fit = gait.pct[in_cycle]
    if pct_fit.size < 2 * n_harmonics + 1:
        raise _data_error(
            path,
            f"column {GAIT_PCT_COLUMN!r}",
            f"{pct_fit.size} samples below 100 % are too few for a {n_harmonics}-harmonic fit",
            f"at least {2 * n_harmonics + 1} samples, or fewer harmonics",
        )
    cond = np.linalg.cond(_design_matrix(pct_fit, n_harmonics))
    if not cond < _FIT_MAX_COND:
        raise _data_error(
            path,
            f"column {GAIT_PCT_COLUMN!r}",
            f"the samples are spread too unevenly over the cycle for a {n_harmonics}-harmonic fit "
            f"(condition number {cond:.3g})",
            "samples spread over the whole cycle without large gaps, or fewer harmonics",
        )
    human_deg = gait.angles_deg
    a0, a, b = fit_fourier_series(pct_fit, human_deg[in_cycle], n_harmonics)
    design = _design_matrix(gait.pct, n_harmonics)
    fitted_deg = a0 + design[:, 1::2] @ a.T + design[:, 2::2] @ b.T
    error_deg = np.abs(fitted_deg - human_deg)
    max_err_in = error_deg[in_cycle].max(axis=0)

    sign = _HUMAN_TO_ROBOT_SIGN
    k = np.arange(1, n_harmonics + 1)
    shift = (-1.0) ** k  # half a cycle later: cos/sin(k (w t + pi)) = (-1)^k cos/sin(k w t)
    mean = np.deg2rad(np.concatenate([sign * a0, sign * a0]))
    cos_r = np.deg2rad(sign[:, None] * a)
    sin_r = np.deg2rad(sign[:, None] * b)
    vgrf_table = (gait.pct / 100.0, gait.vgrf_bw) if gait.vgrf_bw is not None else None

    ref = ReferenceMotion(
        name="running",
        period_s=float(cycle_s),
        mean=mean,
        harmonics=k,
        cos_coeffs=np.vstack([cos_r, cos_r * shift]),
        sin_coeffs=np.vstack([sin_r, sin_r * shift]),
        description="",
        joint_ranges=ranges,
        vgrf_table=vgrf_table,
    )
    closure = gait.closure_mismatch_deg
    description = (
        f"Running from the human gait cycle '{path.name}' ({_provenance(path)}); mapping hip = "
        "+hip_flexion, knee = -knee_flexion, ankle = +ankle_dorsiflexion; "
        f"{n_harmonics}-harmonic least-squares Fourier fit of the {pct_fit.size} samples below 100 % "
        f"(max error hip/knee/ankle {_join(max_err_in, '.2f')} deg; the cycle's "
        f"100 % minus 0 % mismatch {_join(closure, '+.2f')} deg); 0..100 % time-scaled to {cycle_s:g} s; right "
        "leg from the data (t = 0 at right foot strike), left leg half a cycle later"
        + ("; human vertical GRF of one runner available." if vgrf_table is not None else ".")
    )
    excursions = ref.range_excursions
    if not clip_to_range:
        if excursions:
            description += " Leaves the joint ranges (data kept): " + "; ".join(str(e) for e in excursions) + "."
        return dataclasses.replace(ref, description=description)
    width = math.radians(clip_width_deg)
    description += f" Smoothly limited to the joint ranges (saturation width {clip_width_deg:g} deg)"
    if excursions:
        description += "; before limiting: " + "; ".join(str(e) for e in excursions)
    return dataclasses.replace(ref, description=description + ".", soft_limit_width=width)
