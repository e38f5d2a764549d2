"""Reference motion as a truncated Fourier series: the result type, range excursions, the smooth
saturation onto the joint ranges and the least-squares Fourier fit.

Conventions (joint order, signs, units): see :mod:`biped_ocp.reference`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Literal, Union

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_ocp.numeric import softplus, tanh

#: The six actuated sagittal joints, in the order used by every array of this module.
JOINT_NAMES: tuple[str, ...] = ("hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l")
#: Joint ranges of BioBiped1 (hip, knee, ankle) in deg, paper Fig. 3.
BIOBIPED1_JOINT_RANGES_DEG: tuple[tuple[float, float], ...] = ((-10.0, 50.0), (-90.0, 0.0), (-60.0, 20.0))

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

    def _kernel(self, t: _Expr, cos: Callable[[_Expr], _Expr], sin: Callable[[_Expr], _Expr]) -> list[list[_Expr]]:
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
    alike, through :mod:`biped_ocp.numeric`.
    """
    zu = (x - upper) / w
    zl = (lower - x) / w
    y = x - w * softplus(zu, 1.0) + w * softplus(zl, 1.0)
    su, sl = 0.5 * (1.0 + tanh(0.5 * zu)), 0.5 * (1.0 + tanh(0.5 * zl))
    dy_dx = 1.0 - su - sl
    d2y_dx2 = (-su * (1.0 - su) + sl * (1.0 - sl)) / w
    return y, dy_dx * dx, d2y_dx2 * dx * dx + dy_dx * ddx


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
