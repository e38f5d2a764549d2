"""Elementwise operations that work on floats, numpy arrays and CasADi symbols alike.

Bottom layer (imports only numpy and casadi), so that the reference motions and the model can both use it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

_CASADI = (ca.SX, ca.MX, ca.DM)


def is_symbolic(*xs) -> bool:
    """True if any argument is a CasADi matrix (SX, MX or DM)."""
    return any(isinstance(x, _CASADI) for x in xs)


def fmax(a, b):
    """Elementwise maximum."""
    return ca.fmax(a, b) if is_symbolic(a, b) else np.maximum(a, b)


def fmin(a, b):
    """Elementwise minimum."""
    return ca.fmin(a, b) if is_symbolic(a, b) else np.minimum(a, b)


def tanh(x):
    """Hyperbolic tangent."""
    return ca.tanh(x) if is_symbolic(x) else np.tanh(x)


def softplus(x, width: float):
    """Smooth max(x, 0): ``width * log(1 + exp(x / width))``, evaluated without overflow.

    Parameters
    ----------
    x : float, ndarray or casadi
        Argument (same unit as ``width``).
    width : float or casadi
        Smoothing length (> 0); the error against max(x, 0) is at most ``width * log 2``.
    """
    if is_symbolic(x):
        return ca.fmax(x, 0) + width * ca.log1p(ca.exp(-ca.fabs(x) / width))
    x = np.asarray(x, dtype=float)
    return np.maximum(x, 0.0) + width * np.log1p(np.exp(-np.abs(x) / width))


def clip(x, lo, hi):
    """Elementwise clip to [lo, hi]."""
    return fmin(fmax(x, lo), hi)
