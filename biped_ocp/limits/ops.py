"""The few operations the limits are written with, on numpy arrays and on CasADi expressions alike.

Each takes either numbers / numpy arrays (a simulated trajectory) or CasADi ``SX`` / ``MX`` / ``DM``
(the OCP's decision variables) and returns the same kind, so that one formula serves both. Signals
are 1-D: an ndarray (N,) or a CasADi column (N x 1); weights are a numeric ndarray (N,) of
quadrature weights [s].
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

_SYMBOLIC = (ca.SX, ca.MX, ca.DM)


def symbolic(*values: Any) -> bool:
    """True when any value is a CasADi expression or matrix."""
    return any(isinstance(v, _SYMBOLIC) for v in values)


def absolute(x: Any) -> Any:
    """|x| element-wise."""
    return ca.fabs(x) if symbolic(x) else np.abs(np.asarray(x, dtype=float))


def maximum(a: Any, b: Any) -> Any:
    """Element-wise max(a, b)."""
    return ca.fmax(a, b) if symbolic(a, b) else np.maximum(a, b)


def sqrt(x: Any) -> Any:
    """Square root."""
    return ca.sqrt(x) if symbolic(x) else np.sqrt(x)


def where(condition: Any, a: Any, b: Any) -> Any:
    """a where ``condition`` else b."""
    return ca.if_else(condition, a, b) if symbolic(condition, a, b) else np.where(condition, a, b)


def peak(x: Any) -> Any:
    """max over the samples of |x| (the OCP imposes this point by point instead)."""
    if symbolic(x):
        return ca.mmax(ca.fabs(x))
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else float("nan")


def mean_square(x: Any, weights: np.ndarray) -> Any:
    """sum_k w_k x_k^2 / sum_k w_k: the time average of x^2 with quadrature weights ``weights`` [s]."""
    w = np.asarray(weights, dtype=float)
    total = float(np.sum(w))
    if symbolic(x):
        return ca.dot(ca.DM(w), x * x) / total
    x = np.asarray(x, dtype=float)
    return float(np.dot(w, x * x) / total) if x.size else float("nan")


def rms(x: Any, weights: np.ndarray) -> Any:
    """Root mean square of x over the record, with quadrature weights ``weights`` [s]."""
    return sqrt(mean_square(x, weights))


def trapezoid_weights(time: np.ndarray) -> np.ndarray:
    """Trapezoidal quadrature weights [s] of the sample times ``time`` (ones for one sample)."""
    t = np.asarray(time, dtype=float)
    if t.size < 2:
        return np.ones(t.size)
    dt = np.diff(t)
    w = np.zeros(t.size)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w
