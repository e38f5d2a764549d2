"""Every limit of a unit and of the robot, defined once as a function of the plant's outputs.

A limit turns signals (the plant's outputs over a trajectory, one joint's columns) into a demand,
compares it with a rating (:mod:`.ratings`) and gives the utilization demand / rating; the limit
holds when the utilization is <= 1. The same functions take numpy arrays (a simulated trajectory)
and CasADi expressions (an OCP's nodes), see :mod:`.ops`.

Signals of a joint (1-D, one value per sample; all joint side unless said):

=================  ======  ===============================================================  =================
name               unit    what                                                             plant output
=================  ======  ===============================================================  =================
``voltage``        V       the voltage the motion needs at the motor terminals: a clipping   ``voltage`` (u)
                           controller's command before its clip, an OCP's control
``current``        A       armature current i                                               ``current``
``motor_speed``    rad/s   motor shaft speed omega                                          ``motor_speed``
``spring_torque``  N m     joint torque of the SEA spring tau_s                             ``spring_torque``
``deflection``     rad     spring deflection theta* - q                                     states theta, q
``tracking``       rad     q - q_d                                                          state q
=================  ======  ===============================================================  =================

Optional: ``resistance_rise`` [ohm], R(T_w) - R given instead of computed (:func:`required_voltage`).

The voltage rule: the voltage a motion needs must stay within the driver's output voltage at every
point, |U(t) + (R(T_w) - R) i(t)| <= U_max, with R(T_w) the winding resistance at the periodic
steady-state winding temperature (:mod:`.thermal`) and R the resistance the plant was simulated
with. The OCP imposes it point by point; a simulated trajectory is judged on its controller's
command before the clip, so that a clipped command counts as what it is: a demand beyond the supply.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from biped_ocp.limits import ops, thermal
from biped_ocp.limits.ratings import JointRatings, RobotRatings

Kind = Literal["peak", "rms", "steady_state", "count"]
Signals = Mapping[str, Any]


@dataclass(frozen=True)
class Limit:
    """One limit: its name, formula, rating and how its demand is formed.

    Attributes
    ----------
    name : str
        Unique name (also the rating's key).
    title : str
        A few words for tables.
    formula : str
        Demand / rating, as the README's table prints it.
    unit : str
        Unit of the demand and the rating.
    kind : {"peak", "rms", "steady_state", "count"}
        ``peak``: max over the samples of |signal| (the OCP: -rating <= signal <= rating at every
        point); ``rms``: RMS of the signal over the record (the OCP: mean(signal^2) <= rating^2 over
        the cycle); ``steady_state``: a figure of the whole record (the OCP: demand <= rating);
        ``count``: a number of events (numeric only).
    inputs : tuple of str
        Signals it reads.
    signal : callable or None
        ``signal(signals, weights, ratings) -> per-point expression`` (peak and rms kinds).
    figure : callable or None
        ``figure(signals, weights, ratings) -> demand`` (steady_state and count kinds).
    inverse : bool
        The demand is a floor, not a ceiling (more is better): utilization = rating / demand.
    """

    name: str
    title: str
    formula: str
    unit: str
    kind: Kind
    inputs: tuple[str, ...]
    signal: Callable[[Signals, np.ndarray, Any], Any] | None = None
    figure: Callable[[Signals, np.ndarray, Any], Any] | None = None
    inverse: bool = False

    def demand(self, signals: Signals, weights: np.ndarray, ratings: Any) -> Any:
        """The demand of ``signals`` (numbers or CasADi) [unit]."""
        if self.kind == "peak":
            return ops.peak(self.signal(signals, weights, ratings))
        if self.kind == "rms":
            return ops.rms(self.signal(signals, weights, ratings), weights)
        return self.figure(signals, weights, ratings)

    def utilization(self, signals: Signals, weights: np.ndarray, ratings: Any) -> Any:
        """demand / rating [1] (rating / demand for an ``inverse`` limit; NaN when not rated)."""
        demand = self.demand(signals, weights, ratings)
        rating = ratings[self.name].value
        if self.inverse:
            return rating / demand if demand > 0 else np.inf
        return demand / rating


# ------------------------------------------------------------------------------------------ joint

def winding_temperature_rise(signals: Signals, weights: np.ndarray, r: JointRatings) -> Any:
    """Peak winding temperature over ambient in the periodic steady state [K] (:mod:`.thermal`)."""
    t = r.thermal
    m = ops.mean_square(signals["current"], weights)
    peak = thermal.peak_winding_temperature(m, t.resistance_25, t.rth1, t.rth2, t.tau_w, t.ambient_c, t.cycle_s)
    return peak - t.ambient_c


def hot_resistance_rise(signals: Signals, weights: np.ndarray, r: JointRatings) -> Any:
    """R(T_w) - R_simulated [ohm]: the winding's resistance at its steady-state peak temperature
    less the plant's (0 where the motor's thermal data are missing)."""
    t = r.thermal
    if not t.known:
        return 0.0
    hot = t.ambient_c + winding_temperature_rise(signals, weights, r)
    return thermal.resistance_at(t.resistance_25, hot) - t.simulated_resistance


def required_voltage(signals: Signals, weights: np.ndarray, r: JointRatings) -> Any:
    """U + (R(T_w) - R) i [V]: the voltage needed with the winding at its steady-state temperature.

    A ``resistance_rise`` signal [ohm] (a number or an expression) replaces R(T_w) - R: an OCP may fix
    it at the last iterate's value so that each node's row depends on that node only.
    """
    rise = signals["resistance_rise"] if "resistance_rise" in signals else hot_resistance_rise(signals, weights, r)
    return signals["voltage"] + rise * signals["current"]


def _column(name: str, scale: Callable[[JointRatings], float] | None = None):
    def signal(signals: Signals, weights: np.ndarray, r: JointRatings) -> Any:
        x = signals[name]
        return x if scale is None else x * (1.0 / scale(r))
    return signal


def _gear(r: JointRatings) -> float:
    return r.n_p


JOINT_LIMITS: tuple[Limit, ...] = (
    Limit("supply_voltage", "supply voltage", "peak |U + (R(T_w) - R) i| / U_max", "V", "peak",
          ("voltage", "current"), signal=required_voltage),
    Limit("peak_current", "motor peak current", "peak |i| / stall current", "A", "peak", ("current",),
          signal=_column("current")),
    Limit("driver_peak_current", "driver peak current", "peak |i| / driver peak current", "A", "peak", ("current",),
          signal=_column("current")),
    Limit("driver_continuous_current", "driver continuous current", "RMS i / driver continuous current", "A",
          "rms", ("current",), signal=_column("current")),
    Limit("rms_torque", "motor RMS current (as torque)", "k_t RMS i / nominal torque", "N m", "rms", ("current",),
          signal=lambda s, w, r: s["current"] * r.torque_constant),
    Limit("winding_temperature", "winding temperature", "(T_w,peak - T_a) / (T_max - T_a), periodic steady state",
          "K", "steady_state", ("current",), figure=winding_temperature_rise),
    Limit("motor_speed", "motor speed", "peak |omega| / max. speed", "rad/s", "peak", ("motor_speed",),
          signal=_column("motor_speed")),
    Limit("gearhead_input_speed", "gearhead input speed", "RMS omega / max. continuous input speed", "rad/s", "rms",
          ("motor_speed",), signal=_column("motor_speed")),
    Limit("gearhead_peak_torque", "gearhead peak torque", "peak |tau_s| / n_p / max. intermittent torque", "N m",
          "peak", ("spring_torque",), signal=_column("spring_torque", _gear)),
    Limit("gearhead_rms_torque", "gearhead RMS torque", "RMS tau_s / n_p / max. continuous torque", "N m", "rms",
          ("spring_torque",), signal=_column("spring_torque", _gear)),
    Limit("spring_deflection", "spring deflection", "peak |theta* - q| / max. deflection", "rad", "peak",
          ("deflection",), signal=_column("deflection")),
)


# ------------------------------------------------------------------------------------------ robot

def absorbed_energy(time: np.ndarray, power: Any) -> Any:
    """Largest energy the bus capacitor takes up when the supply cannot sink current [J].

    The excess follows e_{k+1} = max(0, e_k - P_k dt_k) (trapezoid P_k between samples), the net
    power ``power`` [W] of every motor on the bus; returns max_k e_k.
    """
    time = np.asarray(time, dtype=float)
    dt = np.diff(time)
    if ops.symbolic(power):
        e, worst = 0.0, 0.0
        for k in range(dt.size):
            e = ops.maximum(0.0, e - 0.5 * (power[k] + power[k + 1]) * dt[k])
            worst = ops.maximum(worst, e)
        return worst
    power = np.asarray(power, dtype=float)
    step = -0.5 * (power[1:] + power[:-1]) * dt
    running = np.concatenate(([0.0], np.cumsum(step)))
    return float(np.max(running - np.minimum.accumulate(running)))


def bus_voltage_peak(signals: Signals, weights: np.ndarray, r: RobotRatings) -> Any:
    """sqrt(V_s^2 + 2 E_absorbed / C) [V]: the bus under regeneration (``net_power`` [W], ``time`` [s])."""
    energy = absorbed_energy(signals["time"], signals["net_power"])
    return ops.sqrt(r.supply_voltage ** 2 + 2.0 * energy / r.bus_capacitance)


def _fewest_stances(signals: Signals, weights: np.ndarray, r: RobotRatings) -> float:
    """The fewest contact phases of any foot [1]."""
    counts = signals["stances_per_foot"]
    return float(min(counts.values())) if counts else 0.0


ROBOT_LIMITS: tuple[Limit, ...] = (
    Limit("bus_voltage", "bus voltage under regeneration", "sqrt(V_s^2 + 2 E_absorbed / C) / max. bus voltage", "V",
          "steady_state", ("net_power", "time"), figure=bus_voltage_peak),
    Limit("peak_grf", "peak ground reaction force", "peak vertical GRF / allowed", "BW", "peak", ("grf_bw",),
          signal=lambda s, w, r: s["grf_bw"]),
    Limit("stance", "stances per foot", "needed / fewest contact phases of any foot", "contact phases", "count",
          ("stances_per_foot",), figure=_fewest_stances, inverse=True),
)

#: Per-joint limit that reads the problem's design checks (its rating is the robot's).
TRACKING = Limit("tracking_error", "tracking error", "RMS (q - q_d) / allowed", "deg", "rms", ("tracking",),
                 signal=lambda s, w, r: s["tracking"] * (180.0 / np.pi))

#: Every limit by name.
LIMITS: dict[str, Limit] = {lim.name: lim for lim in (*JOINT_LIMITS, TRACKING, *ROBOT_LIMITS)}
#: Names of every limit, in table order.
LIMIT_NAMES: tuple[str, ...] = tuple(LIMITS)
#: A feasible design has a rating for at least one limit of each of these groups.
MANDATORY: tuple[tuple[str, ...], ...] = (
    ("supply_voltage",), ("peak_current", "driver_peak_current"), ("rms_torque", "winding_temperature"),
    ("gearhead_peak_torque",), ("gearhead_rms_torque",),
)
