"""Winding temperature of a motor in the periodic steady state of a motion repeated back to back.

Two-node model of the catalog (maxon): winding --R_th1-- housing --R_th2-- ambient, the winding's
resistance rising with its temperature, R(T) = R_25 (1 + alpha (T - 25 C)), alpha = 0.00393 / K
(annealed copper near room temperature; maxon's datasheets use 0.0039). With the motion repeated
its losses settle to a periodic state; the winding's mean temperature rise over a cycle is exactly
R_th P(T) with R_th = R_th1 + R_th2 and P(T) = R(T) mean(i^2). Solved for the rise:

    dT = R_th R_25 m (1 + alpha (T_a - 25)) / (1 - alpha R_th R_25 m),   m = mean(i^2)

(no steady state, thermal runaway, when alpha R_th R_25 m >= 1). The ripple within a cycle is at
most R_th1 P(T) T_cycle / tau_w (the winding cannot store more than one cycle's losses); it is added
only where the catalog gives the winding's time constant tau_w. Every function works on numbers and
numpy arrays and on CasADi expressions (:mod:`.ops`).
"""

from __future__ import annotations

import math
from typing import Any

from biped_ocp.limits import ops

#: Temperature coefficient of the resistance of copper [1/K] (annealed copper at 20-25 C).
COPPER_ALPHA = 0.00393
#: Temperature at which catalog winding resistances are given [C].
REFERENCE_TEMPERATURE_C = 25.0


def resistance_at(resistance_25: Any, temperature_c: Any) -> Any:
    """Winding resistance [ohm] at ``temperature_c`` [C] from its value at 25 C [ohm]."""
    return resistance_25 * (1.0 + COPPER_ALPHA * (temperature_c - REFERENCE_TEMPERATURE_C))


def steady_rise(mean_square_current: Any, resistance_25: Any, rth_total: Any, ambient_c: Any) -> Any:
    """Mean winding temperature rise over ambient in the periodic steady state [K].

    Parameters
    ----------
    mean_square_current : float, ndarray or casadi expression
        mean(i^2) over one cycle [A^2].
    resistance_25 : float
        Winding resistance at 25 C [ohm].
    rth_total : float
        R_th1 + R_th2 [K/W].
    ambient_c : float
        Ambient temperature [C].

    Returns
    -------
    Same kind as ``mean_square_current``: the rise [K], ``inf`` on thermal runaway.
    """
    x = COPPER_ALPHA * rth_total * resistance_25 * mean_square_current
    rise = rth_total * resistance_25 * mean_square_current * (1.0 + COPPER_ALPHA * (ambient_c - 25.0))
    if ops.symbolic(x):
        return ops.where(x < 1.0, rise / (1.0 - x), math.inf)
    return ops.where(x < 1.0, rise / ops.maximum(1.0 - x, 1e-300), math.inf)


def ripple_bound(mean_square_current: Any, resistance_25: Any, rth1: float, tau_w: float,
                 winding_c: Any, cycle_s: float) -> Any:
    """Upper bound of the winding temperature's swing above its cycle mean [K]: R_th1 P T_cycle / tau_w.

    ``winding_c``: the mean winding temperature [C] (the losses are taken at it); 0 where ``tau_w``
    is not finite (the catalog lacks it).
    """
    if not (math.isfinite(tau_w) and tau_w > 0 and math.isfinite(rth1)):
        return 0.0 * mean_square_current
    power = resistance_at(resistance_25, winding_c) * mean_square_current
    return rth1 * power * cycle_s / tau_w


def peak_winding_temperature(mean_square_current: Any, resistance_25: float, rth1: float, rth2: float,
                             tau_w: float, ambient_c: float, cycle_s: float) -> Any:
    """Peak winding temperature [C] of the periodic steady state: ambient + mean rise + ripple bound."""
    rise = steady_rise(mean_square_current, resistance_25, rth1 + rth2, ambient_c)
    mean_c = ambient_c + rise
    return mean_c + ripple_bound(mean_square_current, resistance_25, rth1, tau_w, mean_c, cycle_s)
