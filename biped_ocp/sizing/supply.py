"""Supply-side figures of a motion: bus current of all motors together, energy drawn and regenerated,
and the bus-voltage rise a capacitor would see.

Input: motor terminal voltages U_j(t) and currents i_j(t) of every motor on one supply (e.g. the
step-3 trajectory's ``voltage`` and ``current``). Model: each driver's PWM stage passes power
through without loss (ESCON/EPOS4: up to 98 % efficient), so motor j draws i_bus,j = U_j i_j / V_s
from the supply voltage V_s. All drivers share one bus: a motor braking while another drives feeds
it directly; only the net power P(t) = sum_j U_j i_j reaches the supply:

* supply current i_s(t) = P(t) / V_s; peak drawn max(i_s), peak returned max(-i_s);
* positive energy E+ = integral of max(P, 0) dt (drawn from the supply), regenerated energy
  E- = integral of max(-P, 0) dt (pushed back into the bus); per motor alone likewise with U_j i_j;
* a supply that cannot sink current (a battery charger or a diode-protected power supply) leaves the
  returned energy to the bus capacitance C: its excess energy follows e(t) = max(0, e + (-P) dt)
  (charging while the net power is negative, handing the charge back to the motors before the
  supply takes over), and the bus rises to V = sqrt(V_s^2 + 2 max(e) / C).

Signed energy (E+ - E-) is what a trajectory costs when regeneration is fully recovered; the screen's
``energy`` column is that signed figure, E+ alone is what a supply without recovery must deliver.

>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 1001)
>>> u, i = np.full((t.size, 1), 10.0), np.sin(2 * np.pi * t)[:, None]   # 10 V, +/- 1 A
>>> f = supply_figures(t, u, i, 24.0, capacitance=1e-3)
>>> round(f.positive_energy, 4), round(f.regenerated_energy, 4)   # 10 V x 1 A x 1/pi s each
(3.1831, 3.1831)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from biped_ocp.sizing.options import SizingError

#: Bus capacitance used by the reports when the problem names none [F]: 1000 uF, an example of the
#: electrolytic capacitor a 24-48 V servo bus carries (not a datasheet figure of any product).
DEFAULT_BUS_CAPACITANCE_F = 1.0e-3


@dataclass(frozen=True)
class SupplyFigures:
    """Supply-side figures of a trajectory (SI units).

    Attributes
    ----------
    supply_voltage : float
        V_s [V].
    peak_supply_current : float
        Largest current drawn from the supply by all motors together [A].
    peak_regenerated_current : float
        Largest current all motors together push back into the bus [A] (0: never).
    mean_supply_current : float
        Time average of the net supply current [A].
    positive_energy : float
        Energy drawn from the supply, net over the motors [J].
    regenerated_energy : float
        Energy returned to the bus, net over the motors [J].
    positive_energy_per_motor, regenerated_energy_per_motor : tuple of float
        The same for each motor alone [J] (without the sharing on the bus).
    capacitance : float
        Bus capacitance assumed for the rise [F] (NaN: not computed).
    absorbed_energy : float
        Largest energy the capacitor must take up when the supply cannot sink current [J].
    bus_voltage_peak : float
        Bus voltage it reaches [V].
    joints : tuple of str
        Motor names, in the column order of the inputs.
    """

    supply_voltage: float
    peak_supply_current: float
    peak_regenerated_current: float
    mean_supply_current: float
    positive_energy: float
    regenerated_energy: float
    positive_energy_per_motor: tuple[float, ...]
    regenerated_energy_per_motor: tuple[float, ...]
    capacitance: float
    absorbed_energy: float
    bus_voltage_peak: float
    joints: tuple[str, ...] = ()

    @property
    def bus_voltage_rise(self) -> float:
        """Bus-voltage rise above the supply voltage [V]."""
        return self.bus_voltage_peak - self.supply_voltage

    @property
    def net_energy(self) -> float:
        """Positive minus regenerated energy [J] (the signed energy)."""
        return self.positive_energy - self.regenerated_energy


def bus_currents(voltage: np.ndarray, current: np.ndarray, supply_voltage: float) -> np.ndarray:
    """Current each driver draws from the supply, U i / V_s [A] (same shape as the inputs)."""
    _check_supply(supply_voltage)
    return np.asarray(voltage, dtype=float) * np.asarray(current, dtype=float) / supply_voltage


def _check_supply(supply_voltage: float) -> None:
    if not (math.isfinite(supply_voltage) and supply_voltage > 0):
        raise SizingError(f"supply voltage must be a finite number > 0 [V], got {supply_voltage!r}")


def _integral(time: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Trapezoid integral over time along axis 0."""
    dt = np.diff(time)
    return np.sum(0.5 * (values[1:] + values[:-1]) * dt.reshape((-1,) + (1,) * (values.ndim - 1)), axis=0)


def absorbed_energy(time: np.ndarray, power: np.ndarray) -> float:
    """Largest energy a bus capacitor takes up when the supply cannot sink current [J].

    The excess energy follows e_{k+1} = max(0, e_k - P_k dt_k) (Lindley recursion): it grows while
    the net power ``power`` [W] is negative (returned) and is spent first when it turns positive.
    """
    time = np.asarray(time, dtype=float)
    step = -0.5 * (power[1:] + power[:-1]) * np.diff(time)
    # e_k = S_k - min_{j <= k} S_j with S the running sum (and S_0 = 0): vectorized Lindley recursion
    running = np.concatenate(([0.0], np.cumsum(step)))
    return float(np.max(running - np.minimum.accumulate(running)))


def bus_voltage_peak(supply_voltage: float, energy: float, capacitance: float) -> float:
    """Bus voltage after a capacitor C [F] at V_s [V] takes up ``energy`` [J]: sqrt(V_s^2 + 2 E / C)."""
    _check_supply(supply_voltage)
    if not (capacitance > 0):
        raise SizingError(f"bus capacitance must be > 0 [F], got {capacitance!r}")
    return math.sqrt(supply_voltage**2 + 2.0 * max(energy, 0.0) / capacitance)


def supply_figures(
    time: np.ndarray,
    voltage: np.ndarray,
    current: np.ndarray,
    supply_voltage: float,
    capacitance: float | None = DEFAULT_BUS_CAPACITANCE_F,
    joints: Sequence[str] = (),
) -> SupplyFigures:
    """Supply current, positive and regenerated energy and bus-voltage rise of a trajectory.

    Parameters
    ----------
    time : ndarray (N,)
        [s], strictly increasing.
    voltage, current : ndarray (N, J)
        Motor terminal voltage [V] and current [A] of the J motors on the supply.
    supply_voltage : float
        V_s [V].
    capacitance : float or None
        Bus capacitance [F] for the voltage rise (None: not computed, NaN).
    joints : sequence of str
        Motor names (for display).

    Returns
    -------
    SupplyFigures
    """
    time = np.asarray(time, dtype=float)
    u = np.asarray(voltage, dtype=float)
    i = np.asarray(current, dtype=float)
    if u.ndim == 1:
        u, i = u[:, None], i[:, None]
    if u.shape != i.shape or u.shape[0] != time.size or time.size < 2:
        raise SizingError(f"voltage {u.shape}, current {i.shape} and time ({time.size},) do not match (N >= 2 samples)")
    if not np.all(np.diff(time) > 0):
        raise SizingError("time must be strictly increasing")
    _check_supply(supply_voltage)
    power = u * i  # (N, J): electrical power into each motor [W]
    net = power.sum(axis=1)
    bus = net / supply_voltage
    duration = float(time[-1] - time[0])
    absorbed = absorbed_energy(time, net)
    cap = math.nan if capacitance is None else float(capacitance)
    peak_v = math.nan if capacitance is None else bus_voltage_peak(supply_voltage, absorbed, cap)
    return SupplyFigures(
        supply_voltage=float(supply_voltage),
        peak_supply_current=float(max(bus.max(), 0.0)),
        peak_regenerated_current=float(max(-bus.min(), 0.0)),
        mean_supply_current=float(_integral(time, bus) / duration),
        positive_energy=float(_integral(time, np.maximum(net, 0.0))),
        regenerated_energy=float(_integral(time, np.maximum(-net, 0.0))),
        positive_energy_per_motor=tuple(float(x) for x in _integral(time, np.maximum(power, 0.0))),
        regenerated_energy_per_motor=tuple(float(x) for x in _integral(time, np.maximum(-power, 0.0))),
        capacitance=cap,
        absorbed_energy=absorbed,
        bus_voltage_peak=peak_v,
        joints=tuple(joints),
    )
