"""Elementwise operations for floats, numpy arrays and CasADi symbols (re-exported from :mod:`biped_ocp.numeric`)."""

from biped_ocp.numeric import clip, fmax, fmin, is_symbolic, softplus, tanh

__all__ = ["clip", "fmax", "fmin", "is_symbolic", "softplus", "tanh"]
