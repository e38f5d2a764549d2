"""Analytic sizing screen: motion demands x catalog -> feasibility, margins, binding limit, ranking.

For every joint demand (joint angle q(t) and joint torque tau(t) of a motion, e.g. the stiff-robot
step of the pipeline) and every motor x compatible gearhead x lever ratio n_p, the screen evaluates
the paper's relations (Radkhah and von Stryk, IROS 2011, eqs. 1-5) over the whole profile:

* spring (eq. 2, with transmission damping d_e): K (theta_c* - q) + d_e (dtheta_c* - dq) = tau,
  solved for the joint-side motor angle theta_c* (eq. 4 for d_e = 0: theta_c* = q + tau / K);
* total ratio z = n_g n_p; motor speed omega = z dtheta_c*, acceleration z ddtheta_c*;
* motor torque (eq. 3/5 on the motor side):
  tau_m = (I_m + I_g) z ddtheta_c* + (d_m + d_g) z dtheta_c* + f_eta tau / z, where f_eta = 1/eta
  while the motor drives the load (tau dtheta_c* >= 0) and 1 (``efficiency_model="driving"``,
  default), eta (``"both"``) or 1 (``"none"``, also 1 when driving) while the load drives back;
* current i = tau_m / k_t (+ I_0 sgn(omega) with ``include_no_load_current``: the no-load current
  as Coulomb friction, regularized over 0.1 % of the peak speed);
* voltage (eq. 1) U = R i + k_e omega (+ L di/dt with ``include_inductance``).

Each signal is a linear combination of five joint-level basis signals (ddtheta_c*, dtheta_c*,
tau while driving, tau while driven back, sgn(omega)) with per-candidate coefficients, so RMS values
and cycle energies are exact quadratic forms of a 5x5 Gram matrix, and a peak is one matrix product
(M x 5) @ (5 x N) searched in single precision with the value at the peak sample recomputed in
double precision (:func:`peak_abs`). The whole MGDB catalog (60 000 pairs x 10 n_p x 3 joints,
1.8 million candidates of 1000 samples) screens in seconds.

Checks (utilization = demand / limit; feasible when every utilization <= 1; margin = 1 - max):

========================  =====================================================  ==================
check                      demand                                                limit
========================  =====================================================  ==================
supply_voltage             peak |U|                                              supply voltage
peak_current               peak |i|                                              stall current (or user limit)
rms_torque                 RMS tau_m                                             nominal torque
winding_temperature        periodic steady-state peak winding temperature rise   T_max - T_ambient
motor_speed                peak |omega|                                          max. speed
gearhead_input_speed       RMS |omega| (the rating is continuous)                max. cont. input speed
gearhead_peak_torque       peak |tau| / n_p                                      max. intermittent torque
gearhead_rms_torque        RMS tau / n_p                                         max. continuous torque
========================  =====================================================  ==================

Checks whose limit the catalog lacks are skipped (utilization NaN). Voltage, current, gearhead
torques and at least one thermal check (RMS torque or winding temperature) are mandatory: a
candidate that lacks one of them is not feasible ("missing data").

Thermal model: two nodes (winding, housing), R_th1 winding-housing, R_th2 housing-ambient, the
winding resistance rising with temperature (copper, 0.39 %/K). The demand is taken as repeated back
to back (the motion's cycle). In periodic steady state the mean winding temperature rise is
exactly R_th P_mean (solved with R(T)); the ripple within a cycle is bounded by
R_th1 P_mean T_cycle / tau_w (the winding cannot store more than one cycle's losses), added where
the winding time constant tau_w is known (it is 2-40 s for these motors against a 0.3-0.9 s cycle,
so the bound adds a few %). The mean-power part needs only R_th1 + R_th2, which MGDB gives for all
640 motors.

Derivatives of theta_c*: zero-phase filter and differentiation (:class:`DerivativeFilter`):
``butterworth`` (default, as the pipeline: 4th-order, 40 Hz, applied forward and backward) or
``savgol`` (Savitzky-Golay, 15 ms window, cubic). For a periodic demand (``period_s`` given) both
are periodic: the Butterworth filter is applied in the frequency domain with the forward-backward
magnitude 1 / (1 + (f/f_c)^(2 n)) and differentiated spectrally; Savitzky-Golay wraps around.
Otherwise ``filtfilt`` (odd padding) and second-order central differences, or Savitzky-Golay with
polynomial end fits.
"""

from __future__ import annotations

import csv
import gzip
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy import signal

from biped_ocp.catalog import Catalog, Gearhead, Motor
from biped_ocp.errors import UserError

EfficiencyModel = Literal["driving", "both", "none"]
Objective = Literal["mass", "energy", "margin"]
FilterMethod = Literal["butterworth", "savgol"]

#: Names of the checks, in the order of the utilization columns.
CHECKS: tuple[str, ...] = (
    "supply_voltage",
    "peak_current",
    "rms_torque",
    "winding_temperature",
    "motor_speed",
    "gearhead_input_speed",
    "gearhead_peak_torque",
    "gearhead_rms_torque",
)
#: Checks a feasible candidate must have data for.
MANDATORY_CHECKS: tuple[str, ...] = ("supply_voltage", "peak_current", "gearhead_peak_torque", "gearhead_rms_torque")
#: At least one of these thermal checks must have data.
THERMAL_CHECKS: tuple[str, ...] = ("rms_torque", "winding_temperature")
#: Joint-level basis signals; every motor-side signal is a linear combination of them.
BASIS: tuple[str, ...] = ("ddtheta_c", "dtheta_c", "tau_driving", "tau_driven", "sign_omega")
#: Temperature coefficient of copper resistance [1/K].
COPPER_ALPHA = 0.0039
#: Joint-side speeds below this [rad/s] count as standing still (direction of power flow and the
#: sign of the no-load friction are then taken as "driving" and 0; filter round-off is ~1e-15).
SPEED_FLOOR = 1e-9


class SizingError(UserError, ValueError):
    """Sizing input that cannot be used (options, lever-ratio grid); the CLI prints it and exits 2."""


class DemandError(SizingError):
    """A joint demand that cannot be screened (shapes, non-finite values, bad period)."""


# ---------------------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------------------


def _as_vector(name: str, joint: str, value: Any) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.ndim != 1:
        raise DemandError(f"joint demand {joint!r}: {name} must be 1-D, got shape {array.shape}.")
    if not np.all(np.isfinite(array)):
        bad = int(np.flatnonzero(~np.isfinite(array))[0])
        raise DemandError(f"joint demand {joint!r}: {name}[{bad}] = {array[bad]} is not finite.")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class JointDemand:
    """What a motion asks of one joint.

    Parameters
    ----------
    name : str
        Joint name (``hip``, ``knee``, ``ankle``).
    time_s : ndarray, shape (N,)
        Sample times [s], strictly increasing (uniform spacing is not required; the screen
        resamples to N uniform samples if needed).
    q : ndarray, shape (N,)
        Joint angle [rad].
    tau : ndarray, shape (N,)
        Joint torque demand [N m] (the torque the actuator must apply at the joint, e.g. tau_st of
        the stiff-robot step).
    stiffness : float
        Spring stiffness K [N m/rad] of the series elastic transmission (``inf``: rigid).
    damping : float
        Transmission damping d_e [N m s/rad] (Table I: 0.05).
    period_s : float, optional
        Period [s] if the demand is one cycle of a periodic motion; the samples then cover one period,
        with or without the end point (a duplicate end point is dropped). ``None``: not periodic.
    """

    name: str
    time_s: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    stiffness: float
    damping: float
    period_s: float | None = None

    def __post_init__(self) -> None:
        name = str(self.name)
        object.__setattr__(self, "name", name)
        for attr in ("time_s", "q", "tau"):
            object.__setattr__(self, attr, _as_vector(attr, name, getattr(self, attr)))
        n = self.time_s.size
        if self.q.size != n or self.tau.size != n:
            raise DemandError(f"joint demand {name!r}: time_s, q and tau need the same length, got {n}, {self.q.size}, {self.tau.size}.")
        if n < 8:
            raise DemandError(f"joint demand {name!r}: needs at least 8 samples, got {n}.")
        if not np.all(np.diff(self.time_s) > 0):
            raise DemandError(f"joint demand {name!r}: time_s must be strictly increasing.")
        if not (self.stiffness > 0):
            raise DemandError(f"joint demand {name!r}: stiffness must be > 0 [N m/rad] (inf for rigid), got {self.stiffness!r}.")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise DemandError(f"joint demand {name!r}: damping must be a finite number >= 0 [N m s/rad], got {self.damping!r}.")
        if self.period_s is not None and not (math.isfinite(self.period_s) and self.period_s > 0):
            raise DemandError(f"joint demand {name!r}: period_s must be > 0 [s] or None, got {self.period_s!r}.")


@dataclass(frozen=True)
class DerivativeFilter:
    """Zero-phase filter and differentiation of theta_c*.

    Parameters
    ----------
    method : {"butterworth", "savgol"}
        Butterworth low-pass applied forward and backward (periodic: in the frequency domain), or
        Savitzky-Golay.
    cutoff_hz : float
        Butterworth cut-off [Hz] (default 40 Hz, as the shipped problems' pipeline filter).
    order : int
        Butterworth order (applied twice: forward and backward).
    savgol_window_s : float
        Savitzky-Golay window [s] (rounded to an odd number of samples).
    savgol_polyorder : int
        Savitzky-Golay polynomial order.
    """

    method: FilterMethod = "butterworth"
    cutoff_hz: float = 40.0
    order: int = 4
    savgol_window_s: float = 0.015
    savgol_polyorder: int = 3


@dataclass(frozen=True)
class SizingOptions:
    """Settings of the screen.

    Parameters
    ----------
    supply_voltage : float
        Supply voltage U_supply [V] (BioBiped1: 24 V).
    current_limit : float, optional
        Peak current limit of the motor driver [A]; the catalog stall current is used when None
        (and the smaller of the two when given).
    ambient_temperature : float
        Ambient temperature [C].
    default_max_winding_temperature : float
        Max. winding temperature [C] where the catalog lacks it (MGDB rows): 125 C, the lowest value
        maxon gives for these families.
    efficiency_model : {"driving", "both", "none"}
        How the gearhead efficiency enters: 1/eta on the load torque while the motor drives and no
        loss while driven back (``driving``, conservative), eta while driven back as well (``both``),
        or not at all (``none``, as the paper's eq. 5).
    include_no_load_current : bool
        Add I_0 sgn(omega) to the current (no-load friction of motor and brushes).
    include_inductance : bool
        Add L di/dt to the voltage (the paper neglects it).
    added_damping : float
        Viscous damping added on the motor side [N m s/rad] to the catalog's d_m + d_g (unknown
        catalog damping counts as 0; Table I uses 1e-5 for the gearbox).
    derivative_filter : DerivativeFilter
    chunk_size : int
        Candidates evaluated at once per worker (memory only).
    workers : int
        Threads evaluating chunks in parallel (0: one per CPU core).
    """

    supply_voltage: float = 24.0
    current_limit: float | None = None
    ambient_temperature: float = 25.0
    default_max_winding_temperature: float = 125.0
    efficiency_model: EfficiencyModel = "driving"
    include_no_load_current: bool = True
    include_inductance: bool = False
    added_damping: float = 0.0
    derivative_filter: DerivativeFilter = field(default_factory=DerivativeFilter)
    chunk_size: int = 16384
    workers: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.supply_voltage) and self.supply_voltage > 0):
            raise SizingError(f"supply_voltage must be > 0 [V], got {self.supply_voltage!r}")
        if self.current_limit is not None and not (self.current_limit > 0):
            raise SizingError(f"current_limit must be > 0 [A] or None, got {self.current_limit!r}")
        if self.efficiency_model not in ("driving", "both", "none"):
            raise SizingError(f"efficiency_model must be 'driving', 'both' or 'none', got {self.efficiency_model!r}")
        if self.chunk_size < 1 or self.workers < 0:
            raise SizingError("chunk_size must be >= 1 and workers >= 0")

    @classmethod
    def paper(cls, **changes: Any) -> SizingOptions:
        """The paper's model: eqs. 1 and 5 without efficiency, friction or inductance; Table I's
        gearbox viscous damping 1e-5 N m s/rad on the motor side."""
        base = dict(efficiency_model="none", include_no_load_current=False, include_inductance=False, added_damping=1e-5)
        base.update(changes)
        return cls(**base)


# ---------------------------------------------------------------------------------------------
# Demand preparation: joint-level basis signals
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PreparedDemand:
    """A joint demand on a uniform grid with theta_c*, its derivatives and the basis signals.

    Attributes
    ----------
    name : str
    time : ndarray (N,)
        Uniform sample times [s] (one period without its end point if periodic).
    periodic : bool
    duration : float
        Integration span [s] (the period if periodic).
    q, tau : ndarray (N,)
        Joint angle [rad] and torque [N m] on the grid.
    theta_c, dtheta_c, ddtheta_c : ndarray (N,)
        Joint-side motor angle [rad], speed [rad/s], acceleration [rad/s^2] (filtered).
    driving : ndarray of bool (N,)
        True where tau * dtheta_c >= 0 (the motor drives the load).
    basis : ndarray (5, N)
        Rows :data:`BASIS`.
    basis_rate : ndarray (5, N)
        Time derivatives of the basis rows (for L di/dt).
    weights : ndarray (N,)
        Quadrature weights [s] (rectangle rule if periodic, trapezoid otherwise).
    """

    name: str
    time: np.ndarray
    periodic: bool
    duration: float
    q: np.ndarray
    tau: np.ndarray
    theta_c: np.ndarray
    dtheta_c: np.ndarray
    ddtheta_c: np.ndarray
    driving: np.ndarray
    basis: np.ndarray
    basis_rate: np.ndarray
    weights: np.ndarray

    @property
    def dt(self) -> float:
        """Sample spacing [s]."""
        return float(self.time[1] - self.time[0])

    def integral(self, values: np.ndarray) -> float:
        """Integral over the demand of ``values`` sampled on :attr:`time`."""
        return float(np.dot(self.weights, values))

    def rms(self, values: np.ndarray) -> float:
        """Root mean square over the demand."""
        return math.sqrt(self.integral(np.asarray(values) ** 2) / self.duration)


def _uniform_grid(demand: JointDemand) -> tuple[np.ndarray, np.ndarray, np.ndarray, float | None]:
    """Samples on a uniform grid; a periodic demand loses its duplicate end point."""
    t, q, tau = demand.time_s, demand.q, demand.tau
    period = demand.period_s
    if period is not None:
        span = t[-1] - t[0]
        if abs(span - period) <= 1e-6 * period:
            t, q, tau = t[:-1], q[:-1], tau[:-1]
        elif span >= period:
            raise DemandError(
                f"joint demand {demand.name!r}: period_s = {period} s but the samples span {span} s; "
                "give one period with or without its end point."
            )
        uniform = t[0] + np.arange(t.size) * (period / t.size)
    else:
        uniform = np.linspace(t[0], t[-1], t.size)
    if np.allclose(t, uniform, rtol=0.0, atol=1e-9 * max(1.0, abs(uniform[-1]))):
        return uniform, q.copy(), tau.copy(), period
    kw = {"period": period} if period is not None else {}
    return uniform, np.interp(uniform, t, q, **kw), np.interp(uniform, t, tau, **kw), period


def _spring_deflection(tau: np.ndarray, k: float, d_e: float, dt: float, periodic: bool) -> np.ndarray:
    """delta = theta_c* - q solving d_e ddelta/dt + K delta = tau (eq. 2 with damping)."""
    if math.isinf(k):
        return np.zeros_like(tau)
    if d_e == 0.0:
        return tau / k
    if periodic:
        omega = 2.0 * np.pi * np.fft.rfftfreq(tau.size, dt)
        return np.fft.irfft(np.fft.rfft(tau) / (k + 1j * omega * d_e), n=tau.size)
    # exact for tau held constant over each step, starting at the static deflection
    a = math.exp(-dt * k / d_e)
    out, _ = signal.lfilter([(1.0 - a) / k], [1.0, -a], tau[:-1], zi=[a * tau[0] / k])
    return np.concatenate(([tau[0] / k], out))


def _derivatives(x: np.ndarray, dt: float, periodic: bool, flt: DerivativeFilter) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filtered signal and its first and second derivatives (zero phase)."""
    if flt.method == "savgol":
        return _savgol_derivatives(x, dt, periodic, flt)
    if flt.method != "butterworth":
        raise SizingError(f"unknown derivative filter {flt.method!r}; allowed: butterworth, savgol")
    nyquist = 0.5 / dt
    if not (0.0 < flt.cutoff_hz < nyquist):
        raise SizingError(f"derivative filter cut-off {flt.cutoff_hz} Hz must lie in (0, {nyquist:g}) Hz (half the sampling rate)")
    if periodic:
        return _spectral_derivatives(x, dt, flt)
    b, a = signal.butter(flt.order, flt.cutoff_hz, fs=1.0 / dt)
    padlen = min(3 * max(len(a), len(b)), x.size - 1)
    xf = signal.filtfilt(b, a, x, padtype="odd", padlen=padlen)
    dx = np.gradient(xf, dt, edge_order=2)
    return xf, dx, np.gradient(dx, dt, edge_order=2)


def _spectral_derivatives(x: np.ndarray, dt: float, flt: DerivativeFilter) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = x.size
    freq = np.fft.rfftfreq(n, dt)
    gain = 1.0 / (1.0 + (freq / flt.cutoff_hz) ** (2 * flt.order))
    spectrum = np.fft.rfft(x) * gain
    jw = 2j * np.pi * freq
    if n % 2 == 0:
        jw[-1] = 0.0  # the Nyquist term of a real signal has no derivative
    return (
        np.fft.irfft(spectrum, n=n),
        np.fft.irfft(jw * spectrum, n=n),
        np.fft.irfft(jw * jw * spectrum, n=n),
    )


def _savgol_derivatives(x: np.ndarray, dt: float, periodic: bool, flt: DerivativeFilter) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    window = max(int(round(flt.savgol_window_s / dt)) | 1, flt.savgol_polyorder + 2 | 1)
    if window > x.size:
        raise SizingError(f"Savitzky-Golay window of {window} samples is longer than the demand ({x.size} samples)")
    mode = "wrap" if periodic else "interp"
    kw = dict(window_length=window, polyorder=flt.savgol_polyorder, delta=dt, mode=mode)
    return tuple(signal.savgol_filter(x, deriv=k, **kw) for k in (0, 1, 2))  # type: ignore[return-value]


def _rate(x: np.ndarray, dt: float, periodic: bool, flt: DerivativeFilter) -> np.ndarray:
    return _derivatives(x, dt, periodic, flt)[1]


def prepare_demand(demand: JointDemand, options: SizingOptions | None = None) -> PreparedDemand:
    """Uniform grid, theta_c* (eq. 2/4), filtered derivatives and the basis signals of one joint.

    Parameters
    ----------
    demand : JointDemand
    options : SizingOptions, optional

    Returns
    -------
    PreparedDemand
    """
    options = options or SizingOptions()
    t, q, tau, period = _uniform_grid(demand)
    periodic = period is not None
    dt = float(t[1] - t[0])
    theta_c = q + _spring_deflection(tau, demand.stiffness, demand.damping, dt, periodic)
    _, dtheta, ddtheta = _derivatives(theta_c, dt, periodic, options.derivative_filter)
    still = np.abs(dtheta) < SPEED_FLOOR
    driving = (tau * dtheta >= 0.0) | still
    scale = 1e-3 * float(np.max(np.abs(dtheta)))
    sign = np.where(still, 0.0, np.tanh(dtheta / scale)) if scale >= SPEED_FLOOR else np.zeros_like(dtheta)
    basis = np.vstack([ddtheta, dtheta, np.where(driving, tau, 0.0), np.where(driving, 0.0, tau), sign])
    if options.include_inductance:
        rate = np.vstack([_rate(row, dt, periodic, options.derivative_filter) for row in basis])
    else:
        rate = np.zeros_like(basis)
    duration = float(period) if periodic else float(t[-1] - t[0])
    weights = np.full(t.size, dt) if periodic else np.full(t.size, dt) * np.r_[0.5, np.ones(t.size - 2), 0.5]
    for array in (t, q, tau, theta_c, dtheta, ddtheta, driving, basis, rate, weights):
        array.setflags(write=False)
    return PreparedDemand(demand.name, t, periodic, duration, q, tau, theta_c, dtheta, ddtheta, driving, basis, rate, weights)


# ---------------------------------------------------------------------------------------------
# Catalog parameters as arrays
# ---------------------------------------------------------------------------------------------


def _motor_arrays(motors: Sequence[Motor], options: SizingOptions) -> dict[str, np.ndarray]:
    def col(name: str) -> np.ndarray:
        return np.array([getattr(m, name) for m in motors], dtype=float)

    stall = col("stall_current")
    if options.current_limit is not None:
        stall = np.fmin(stall, options.current_limit)
    t_max = col("max_winding_temperature")
    return {
        "k_t": col("torque_constant"),
        "k_e": col("back_emf_constant"),
        "R": col("resistance"),
        "L": np.nan_to_num(col("inductance")),
        "J": col("rotor_inertia"),
        "d": np.nan_to_num(col("viscous_damping")),
        "I0": np.nan_to_num(col("no_load_current")),
        "current_limit": stall,
        "nominal_torque": col("nominal_torque"),
        "max_speed": col("max_speed"),
        "rth1": col("thermal_resistance_winding_housing"),
        "rth2": col("thermal_resistance_housing_ambient"),
        "tau_w": col("thermal_time_constant_winding"),
        "t_max": np.where(np.isnan(t_max), options.default_max_winding_temperature, t_max),
        "mass": col("mass"),
    }


def _gear_arrays(gearheads: Sequence[Gearhead]) -> dict[str, np.ndarray]:
    def col(name: str) -> np.ndarray:
        return np.array([getattr(g, name) for g in gearheads], dtype=float)

    return {
        "ratio": col("ratio"),
        "J": col("inertia"),
        "eta": col("efficiency"),
        "d": np.nan_to_num(col("viscous_damping")),
        "cont": col("max_continuous_torque"),
        "int": col("max_intermittent_torque"),
        "max_speed": col("max_input_speed"),
        "mass": col("mass"),
    }


@dataclass(frozen=True)
class _Candidates:
    """Parameters of a block of candidates (one joint), all arrays of length M."""

    motor: np.ndarray
    gear: np.ndarray
    n_p: np.ndarray
    m: dict[str, np.ndarray]
    g: dict[str, np.ndarray]

    @property
    def z(self) -> np.ndarray:
        return self.g["ratio"] * self.n_p


def _coefficients(c: _Candidates, options: SizingOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Basis coefficients (M, 5) of current i [A], shaft torque tau_m [N m], voltage U [V], and the
    inductive voltage coefficients on the basis rates (M, 5)."""
    m, g, z = c.m, c.g, c.z
    inertia = m["J"] + g["J"]
    damping = m["d"] + g["d"] + options.added_damping
    eta = g["eta"]
    one = np.ones_like(eta)
    f_drive = one if options.efficiency_model == "none" else 1.0 / eta
    f_driven = eta if options.efficiency_model == "both" else one
    torque = np.column_stack([inertia * z, damping * z, f_drive / z, f_driven / z, np.zeros_like(z)])
    friction = m["I0"] if options.include_no_load_current else np.zeros_like(z)
    current = torque / m["k_t"][:, None]
    current[:, 4] = friction
    voltage = m["R"][:, None] * current
    voltage[:, 1] += m["k_e"] * z
    inductive = m["L"][:, None] * current if options.include_inductance else np.zeros_like(current)
    return current, torque, voltage, inductive


# ---------------------------------------------------------------------------------------------
# Peaks: single-precision search for the peak sample, double-precision value there
# ---------------------------------------------------------------------------------------------

#: Unit round-off of float32.
_U32 = 2.0**-24


@dataclass(frozen=True)
class _Basis:
    """Basis signals (K, N) in double and single precision, with each row's peak magnitude."""

    phi: np.ndarray
    phi32: np.ndarray
    phi_t: np.ndarray  # (N, K) contiguous, for gathering the peak samples
    row_peak: np.ndarray

    @classmethod
    def of(cls, phi: np.ndarray) -> _Basis:
        return cls(phi, phi.astype(np.float32), np.ascontiguousarray(phi.T), np.abs(phi).max(axis=1))


def _peak_chunk(n_samples: int, n_basis: int) -> int:
    """Rows per product: small enough to stay in cache and under BLAS's multithreading threshold
    (about 1e6 multiply-adds; threaded small products were seen to run 50x slower on a busy machine)."""
    return int(max(8, min(128, 600_000 // max(1, n_samples * n_basis))))


def peak_abs(coef: np.ndarray, basis: _Basis, chunk: int | None = None) -> np.ndarray:
    """Peak over time of |coef @ phi(t)| for every row of ``coef`` (M, K).

    The peak sample is searched in single precision (one BLAS product and one pass over the
    M x N values, the cost that dominates the screen) and the value there is recomputed in double
    precision. The result is exact unless another sample lies within the single-precision error of
    the peak; it is then low by at most 2 (K + 2) 2^-24 sum_k |c_k| max|phi_k| (about 1e-6 of the
    peak; bound returned by :func:`peak_abs_error_bound`, tested against :func:`peak_abs_dense`).
    """
    m = coef.shape[0]
    chunk = chunk or _peak_chunk(basis.phi.shape[1], basis.phi.shape[0])
    coef32 = coef.astype(np.float32)
    buffer = np.empty((chunk, basis.phi.shape[1]), dtype=np.float32)
    at = np.empty(m, dtype=np.intp)
    for part in _chunks(m, chunk):
        y = buffer[: part.stop - part.start]
        np.matmul(coef32[part], basis.phi32, out=y)
        np.abs(y, out=y)
        y.argmax(axis=1, out=at[part])
    return np.abs(np.sum(coef * basis.phi_t[at], axis=1))


def peak_abs_error_bound(coef: np.ndarray, basis: _Basis) -> np.ndarray:
    """Upper bound on (true peak - :func:`peak_abs`) for each row of ``coef``."""
    return 2.0 * (coef.shape[1] + 2) * _U32 * (np.abs(coef) @ basis.row_peak)


def peak_abs_dense(coef: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Reference for :func:`peak_abs`: max over time of |coef @ phi| by full evaluation."""
    return np.abs(coef @ phi).max(axis=1)


def _quadratic(a: np.ndarray, gram: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a_m^T G b_m."""
    return ((a @ gram) * b).sum(axis=1)


# ---------------------------------------------------------------------------------------------
# The screen
# ---------------------------------------------------------------------------------------------

_VALUE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("peak_voltage", "V"),
    ("peak_current", "A"),
    ("rms_current", "A"),
    ("rms_torque", "N m"),
    ("winding_temperature", "C"),
    ("peak_motor_speed", "rad/s"),
    ("rms_motor_speed", "rad/s"),
    ("gear_peak_torque", "N m"),
    ("gear_rms_torque", "N m"),
    ("energy", "J"),
    ("joule_loss", "J"),
)
#: Units of the value columns of :attr:`SizingResult.table`.
COLUMN_UNITS: dict[str, str] = {"n_p": "1", "ratio": "1", "mass": "kg", "margin": "1", **dict(_VALUE_COLUMNS)}
COLUMN_UNITS.update({f"util_{c}": "1" for c in CHECKS})

TABLE_DTYPE = np.dtype(
    [("joint", "i2"), ("motor", "i4"), ("gearhead", "i4"), ("n_p", "f8"), ("ratio", "f8"), ("mass", "f8"),
     ("feasible", "?"), ("margin", "f8"), ("binding", "i1"), ("missing", "i2")]
    + [(f"util_{c}", "f8") for c in CHECKS]
    + [(name, "f8") for name, _ in _VALUE_COLUMNS]
)


class ColumnTable(Mapping[str, np.ndarray]):
    """Columns of equal length (name -> 1-D array), indexed like a NumPy structured array.

    ``table["margin"]`` is a column; ``table[rows]`` (int array, slice or list) is a new table of those
    rows; ``table[i]`` is one row as a dict of scalars. Columns are contiguous, which keeps filling and
    reading them fast for millions of candidates.
    """

    def __init__(self, columns: Mapping[str, np.ndarray]):
        self._columns = {name: np.asarray(values) for name, values in columns.items()}
        sizes = {v.shape for v in self._columns.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of different lengths: {sizes}")

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, in order."""
        return tuple(self._columns)

    @property
    def size(self) -> int:
        """Number of rows."""
        return int(next(iter(self._columns.values())).size) if self._columns else 0

    def __len__(self) -> int:
        return len(self._columns)

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            return self._columns[key]
        if isinstance(key, (int, np.integer)):
            return {name: values[key] for name, values in self._columns.items()}
        index = np.asarray(key) if isinstance(key, list) else key
        return ColumnTable({name: values[index] for name, values in self._columns.items()})


def empty_table(n: int) -> ColumnTable:
    """A table of :data:`TABLE_DTYPE` columns with ``n`` uninitialized rows."""
    return ColumnTable({name: np.empty(n, dtype=TABLE_DTYPE[name]) for name in TABLE_DTYPE.names})


def _joint_grid(n_p_grid: Sequence[float] | Mapping[str, Sequence[float]], joint: str) -> np.ndarray:
    if isinstance(n_p_grid, Mapping) and joint not in n_p_grid:
        raise SizingError(f"lever ratio grid has no entry for joint {joint!r} (has: {', '.join(map(str, n_p_grid))})")
    values = n_p_grid[joint] if isinstance(n_p_grid, Mapping) else n_p_grid
    grid = np.asarray(values, dtype=float).ravel()
    if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        raise SizingError(f"lever ratio grid of joint {joint!r} must be non-empty, finite and > 0, got {values!r}")
    return grid


def _chunks(n: int, size: int) -> Iterator[slice]:
    for start in range(0, n, size):
        yield slice(start, min(n, start + size))


def _evaluate(c: _Candidates, d: PreparedDemand, blocks: dict[str, _Basis], gram: np.ndarray, options: SizingOptions) -> dict[str, np.ndarray]:
    """Every value and utilization column for a block of candidates of one joint."""
    cur, torque, volt, induct = _coefficients(c, options)
    m, g, z = c.m, c.g, c.z
    out: dict[str, np.ndarray] = {}
    if options.include_inductance:
        volt_ext, cur_ext = np.hstack([volt, induct]), np.hstack([cur, np.zeros_like(cur)])
        out["peak_voltage"] = peak_abs(volt_ext, blocks["extended"])
        out["energy"] = _quadratic(volt_ext, gram, cur_ext)
    else:
        out["peak_voltage"] = peak_abs(volt, blocks["basis"])
        out["energy"] = _quadratic(volt, gram[:5, :5], cur)
    out["peak_current"] = peak_abs(cur, blocks["basis"])
    g5 = gram[:5, :5]
    mean_i2 = _quadratic(cur, g5, cur) / d.duration
    out["rms_current"] = np.sqrt(np.maximum(mean_i2, 0.0))
    out["rms_torque"] = np.sqrt(np.maximum(_quadratic(torque, g5, torque), 0.0) / d.duration)
    out["joule_loss"] = m["R"] * mean_i2 * d.duration
    speed_peak, speed_rms = float(np.max(np.abs(d.dtheta_c))), d.rms(d.dtheta_c)
    out["peak_motor_speed"] = z * speed_peak
    out["rms_motor_speed"] = z * speed_rms
    out["gear_peak_torque"] = float(np.max(np.abs(d.tau))) / c.n_p
    out["gear_rms_torque"] = d.rms(d.tau) / c.n_p
    out["winding_temperature"] = _winding_temperature(m, out["joule_loss"] / d.duration, d.duration, options)
    util = {
        "supply_voltage": out["peak_voltage"] / options.supply_voltage,
        "peak_current": out["peak_current"] / m["current_limit"],
        "rms_torque": out["rms_torque"] / m["nominal_torque"],
        "winding_temperature": (out["winding_temperature"] - options.ambient_temperature) / (m["t_max"] - options.ambient_temperature),
        "motor_speed": out["peak_motor_speed"] / m["max_speed"],
        "gearhead_input_speed": out["rms_motor_speed"] / g["max_speed"],
        "gearhead_peak_torque": out["gear_peak_torque"] / g["int"],
        "gearhead_rms_torque": out["gear_rms_torque"] / g["cont"],
    }
    out.update({f"util_{name}": value for name, value in util.items()})
    return out


def _winding_temperature(m: dict[str, np.ndarray], power_25: np.ndarray, cycle: float, options: SizingOptions) -> np.ndarray:
    """Periodic steady-state peak winding temperature [C] of the two-node model (see module doc)."""
    t_a = options.ambient_temperature
    rth = m["rth1"] + m["rth2"]
    x = COPPER_ALPHA * rth * power_25
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(x < 1.0, rth * power_25 * (1.0 + COPPER_ALPHA * (t_a - 25.0)) / (1.0 - x), np.inf)
        rise = np.where(np.isnan(x), np.nan, rise)  # no thermal data: check skipped, not a runaway
        hot_power = power_25 * (1.0 + COPPER_ALPHA * (t_a + rise - 25.0))
        ripple = np.where(np.isfinite(m["tau_w"]), m["rth1"] * hot_power * cycle / m["tau_w"], 0.0)
    return t_a + rise + ripple


def _verdict(cols: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """feasible, margin (1 - max utilization), binding check index, missing-data bit mask."""
    util = np.column_stack([cols[f"util_{c}"] for c in CHECKS])
    known = ~np.isnan(util)
    missing = np.zeros(util.shape[0], dtype=np.int16)
    for i, name in enumerate(CHECKS):
        if name in MANDATORY_CHECKS:
            missing |= np.where(known[:, i], 0, 1 << i).astype(np.int16)
    thermal = [CHECKS.index(c) for c in THERMAL_CHECKS]
    no_thermal = ~known[:, thermal].any(axis=1)
    for i in thermal:
        missing |= np.where(no_thermal, 1 << i, 0).astype(np.int16)
    filled = np.where(known, util, -np.inf)
    binding = np.argmax(filled, axis=1).astype(np.int8)
    worst = filled[np.arange(util.shape[0]), binding]
    feasible = (worst <= 1.0) & (missing == 0)
    return feasible, 1.0 - worst, binding, missing


def screen(
    demands: Sequence[JointDemand],
    catalog: Catalog,
    n_p_grid: Sequence[float] | Mapping[str, Sequence[float]] = tuple(range(1, 11)),
    options: SizingOptions | None = None,
    *,
    progress: bool = False,
) -> SizingResult:
    """Screen every motor x compatible gearhead x n_p of ``catalog`` against each joint demand.

    Parameters
    ----------
    demands : sequence of JointDemand
        One per joint (names unique).
    catalog : Catalog
        Motors and gearheads to screen (restrict with :meth:`Catalog.subset` and
        :meth:`Catalog.filter_motors`).
    n_p_grid : sequence of float or Mapping[str, sequence of float]
        Lever ratios n_p [1] to try, for all joints or per joint name (default 1..10).
    options : SizingOptions, optional
    progress : bool
        Show a progress bar (tqdm) over candidate chunks.

    Returns
    -------
    SizingResult
        One row per (joint, motor, gearhead, n_p), in that nesting order.

    Examples
    --------
    From the stiff-robot step of a pipeline result (q_st, tau_st per joint, one hopping cycle):

    >>> demands = [JointDemand(name, t, q_st[:, i], tau_st[:, i], stiffness=k[name], damping=0.05,
    ...                        period_s=0.32) for i, name in enumerate(("hip", "knee", "ankle"))]
    >>> catalog = load_catalog()                       # doctest: +SKIP
    >>> result = screen(demands, catalog, range(1, 11), SizingOptions(supply_voltage=24.0))  # doctest: +SKIP
    >>> units = summarize_units(result, "mass")        # one unit type on all joints, ranked  # doctest: +SKIP
    >>> shortlist = [unit_signals(u, demands, catalog) for u in units[:3]]  # doctest: +SKIP
    >>> write_sizing_report(result, "reports/hopping/sizing", units, shortlist)  # doctest: +SKIP
    """
    options = options or SizingOptions()
    names = [d.name for d in demands]
    if len(set(names)) != len(names) or not names:
        raise SizingError(f"joint demands need unique names, got {names}")
    prepared = [prepare_demand(d, options) for d in demands]
    pairs = np.array(catalog.pairs(), dtype=np.int64).reshape(-1, 2)
    motors, gears = _motor_arrays(catalog.motors, options), _gear_arrays(catalog.gearheads)
    grids = [_joint_grid(n_p_grid, n) for n in names]
    n_rows = [len(pairs) * g.size for g in grids]
    table = empty_table(sum(n_rows))
    bar = _progress_bar(sum(n_rows), progress)
    offset = 0
    for j, (d, grid) in enumerate(zip(prepared, grids)):
        part = slice(offset, offset + n_rows[j])
        _screen_joint({k: table[k][part] for k in table.names}, j, d, grid, pairs, motors, gears, options, bar)
        offset = part.stop
    if bar is not None:
        bar.close()
    return SizingResult(
        joints=tuple(names),
        motors=tuple(m.key for m in catalog.motors),
        gearheads=tuple(g.key for g in catalog.gearheads),
        table=table,
        options=options,
        demands=tuple(_demand_summary(d) for d in prepared),
        catalog_description=catalog.description,
    )


def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="cand", desc="sizing screen")


def _screen_joint(
    out: dict[str, np.ndarray],
    joint: int,
    d: PreparedDemand,
    grid: np.ndarray,
    pairs: np.ndarray,
    motors: dict[str, np.ndarray],
    gears: dict[str, np.ndarray],
    options: SizingOptions,
    bar: Any,
) -> None:
    """Fill ``out`` (column name -> contiguous array of this joint's rows), chunks in parallel."""
    extended = np.vstack([d.basis, d.basis_rate])
    blocks = {"basis": _Basis.of(d.basis)}
    if options.include_inductance:
        blocks["extended"] = _Basis.of(extended)
    gram = (extended * d.weights) @ extended.T
    motor_idx = np.repeat(pairs[:, 0], grid.size)
    gear_idx = np.repeat(pairs[:, 1], grid.size)
    n_p = np.tile(grid, len(pairs))

    def run(part: slice) -> None:
        mi, gi = motor_idx[part], gear_idx[part]
        cand = _Candidates(mi, gi, n_p[part], {k: v[mi] for k, v in motors.items()}, {k: v[gi] for k, v in gears.items()})
        cols = _evaluate(cand, d, blocks, gram, options)
        cols["feasible"], cols["margin"], cols["binding"], cols["missing"] = _verdict(cols)
        cols.update(joint=joint, motor=mi, gearhead=gi, n_p=cand.n_p, ratio=cand.z, mass=cand.m["mass"] + cand.g["mass"])
        for name, values in cols.items():
            out[name][part] = values
        if bar is not None:
            bar.update(part.stop - part.start)

    parts = list(_chunks(motor_idx.size, options.chunk_size))
    workers = options.workers or os.cpu_count() or 1
    if workers == 1 or len(parts) == 1:
        for part in parts:
            run(part)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for done in pool.map(run, parts):  # numpy releases the GIL in the products and reductions
            del done


def _demand_summary(d: PreparedDemand) -> dict[str, Any]:
    return {
        "joint": d.name,
        "samples": int(d.time.size),
        "duration_s": d.duration,
        "periodic": d.periodic,
        "peak_joint_speed_rad_per_s": float(np.max(np.abs(np.gradient(d.q, d.dt)))),
        "peak_motor_side_speed_rad_per_s": float(np.max(np.abs(d.dtheta_c))),
        "peak_torque_nm": float(np.max(np.abs(d.tau))),
        "rms_torque_nm": d.rms(d.tau),
    }


# ---------------------------------------------------------------------------------------------
# Results, ranking, unit summaries
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SizingResult:
    """Outcome of :func:`screen`: one row per (joint, motor, gearhead, n_p) candidate.

    Attributes
    ----------
    joints, motors, gearheads : tuple of str
        Names; the table's ``joint``, ``motor`` and ``gearhead`` columns index them.
    table : ColumnTable
        Columns (:data:`TABLE_DTYPE`, units in :data:`COLUMN_UNITS`): ``n_p``, ``ratio`` (z),
        ``mass`` (motor + gearhead) [kg], ``feasible``, ``margin`` (1 - max utilization),
        ``binding`` (index into :data:`CHECKS` of the highest utilization), ``missing`` (bit i set:
        check i lacks data and is mandatory), ``util_<check>`` (demand / limit; NaN: skipped), and
        the demands ``peak_voltage`` [V], ``peak_current`` [A], ``rms_current`` [A],
        ``rms_torque`` [N m], ``winding_temperature`` [C], ``peak_motor_speed`` [rad/s],
        ``rms_motor_speed`` [rad/s], ``gear_peak_torque`` [N m], ``gear_rms_torque`` [N m],
        ``energy`` (electrical energy per cycle, integral of U i) [J], ``joule_loss`` [J].
    options : SizingOptions
    demands : tuple of dict
        Summary of each prepared demand.
    catalog_description : str
    """

    joints: tuple[str, ...]
    motors: tuple[str, ...]
    gearheads: tuple[str, ...]
    table: ColumnTable
    options: SizingOptions
    demands: tuple[dict[str, Any], ...] = ()
    catalog_description: str = ""

    def __len__(self) -> int:
        return int(self.table.size)

    @property
    def n_feasible(self) -> int:
        """Number of feasible candidates."""
        return int(self.table["feasible"].sum())

    def rows(self, joint: str | None = None) -> np.ndarray:
        """Indices of the rows of one joint (all rows if None)."""
        if joint is None:
            return np.arange(self.table.size)
        return np.flatnonzero(self.table["joint"] == self.joints.index(joint))

    def binding_name(self, row: int) -> str:
        """Name of the binding check of ``row``, or ``missing data: ...``."""
        return str(_binding_names(self.table[row : row + 1])[0])

    def ranked(self, objective: Objective = "mass", joint: str | None = None) -> np.ndarray:
        """Row indices sorted feasible first, then by ``objective``.

        ``mass``: lightest first (unknown mass last), ties by larger margin; ``energy``: least
        electrical energy per cycle first, ties by margin; ``margin``: largest margin first.
        """
        rows = self.rows(joint)
        t = self.table[rows]
        order = _rank_order(t["feasible"], t["mass"], t["energy"], t["margin"], objective)
        return rows[order]

    def candidate(self, row: int) -> dict[str, Any]:
        """One row as a plain dict with names (for display and JSON)."""
        r = self.table[row]
        out: dict[str, Any] = {
            "joint": self.joints[int(r["joint"])],
            "motor": self.motors[int(r["motor"])],
            "gearhead": self.gearheads[int(r["gearhead"])],
            "binding": self.binding_name(row),
        }
        for name in self.table.names:
            if name in ("joint", "motor", "gearhead", "binding", "missing"):
                continue
            value = r[name].item()
            out[name] = _json_number(value)
        return out

    def find(self, joint: str, motor: str, gearhead: str, n_p: float) -> int:
        """Row index of one candidate (KeyError if it was not screened)."""
        t = self.table
        hit = np.flatnonzero(
            (t["joint"] == self.joints.index(joint))
            & (t["motor"] == self.motors.index(motor))
            & (t["gearhead"] == self.gearheads.index(gearhead))
            & np.isclose(t["n_p"], n_p, rtol=1e-12, atol=0)
        )
        if hit.size == 0:
            raise KeyError(f"candidate {joint}/{motor}/{gearhead}/n_p={n_p} was not screened")
        return int(hit[0])


def _rank_order(feasible: np.ndarray, mass: np.ndarray, energy: np.ndarray, margin: np.ndarray, objective: Objective) -> np.ndarray:
    """Feasible first, ordered by ``objective``; then the infeasible ones, largest margin first
    (closest to feasible). Ties: margin, then energy. Unknown values sort last."""
    def last(x: np.ndarray) -> np.ndarray:
        return np.where(np.isnan(x), np.inf, x)

    by_margin = last(-margin)
    if objective == "mass":
        primary = last(mass)
    elif objective == "energy":
        primary = last(energy)
    elif objective == "margin":
        primary = by_margin
    else:
        raise SizingError(f"unknown objective {objective!r}; allowed: mass, energy, margin")
    primary = np.where(feasible, primary, by_margin)
    return np.lexsort((last(energy), by_margin, primary, ~feasible))


def _json_number(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


@dataclass(frozen=True)
class UnitSummary:
    """One motor-gear unit used on every joint, each joint with its best n_p.

    Attributes
    ----------
    motor, gearhead : str
        Keys.
    feasible : bool
        Feasible on every joint.
    mass : float
        Total mass of the units on all joints [kg].
    energy : float
        Sum over joints of the electrical energy per cycle [J].
    margin : float
        Smallest margin over the joints [1].
    binding : str
        ``joint: check`` of the joint with the smallest margin.
    n_p : Mapping[str, float]
        Chosen lever ratio per joint.
    rows : Mapping[str, int]
        Table row per joint.
    """

    motor: str
    gearhead: str
    feasible: bool
    mass: float
    energy: float
    margin: float
    binding: str
    n_p: Mapping[str, float]
    rows: Mapping[str, int]


def summarize_units(result: SizingResult, objective: Objective = "mass", *, limit: int | None = None) -> list[UnitSummary]:
    """Rank motor-gear units as one choice for all joints (the paper's use: one unit type).

    For each (motor, gearhead) pair and joint the best n_p is taken: among feasible n_p the best by
    ``objective`` (for ``mass``, where n_p does not change the mass, the largest margin), otherwise
    the one with the largest margin. A unit is feasible when it is feasible on every joint.

    Parameters
    ----------
    result : SizingResult
    objective : {"mass", "energy", "margin"}
    limit : int, optional
        Return only the first ``limit`` units.

    Returns
    -------
    list of UnitSummary
        Feasible units first, then by objective.
    """
    t = result.table
    if t.size == 0:
        return []
    pair_id = t["motor"].astype(np.int64) * (len(result.gearheads) + 1) + t["gearhead"]
    per_joint = [_best_rows_per_pair(result, j, pair_id, objective) for j in range(len(result.joints))]
    common = set(per_joint[0])
    for best in per_joint[1:]:
        common &= set(best)
    pairs = np.array(sorted(common), dtype=np.int64)
    if pairs.size == 0:
        return []
    rows = np.array([[best[p] for p in pairs] for best in per_joint])  # (joints, units)
    feasible = t["feasible"][rows].all(axis=0)
    mass = t["mass"][rows].sum(axis=0)
    energy = t["energy"][rows].sum(axis=0)
    margins = t["margin"][rows]
    worst_joint = np.argmin(np.where(np.isnan(margins), np.inf, margins), axis=0)
    margin = margins[worst_joint, np.arange(pairs.size)]
    order = _rank_order(feasible, mass, energy, margin, objective)
    if limit is not None:
        order = order[:limit]
    return [_unit(result, rows[:, u], bool(feasible[u]), mass[u], energy[u], margin[u], int(worst_joint[u])) for u in order]


def _best_rows_per_pair(result: SizingResult, joint: int, pair_id: np.ndarray, objective: Objective) -> dict[int, int]:
    t = result.table
    rows = np.flatnonzero(t["joint"] == joint)
    sub = t[rows]
    key = {"mass": -sub["margin"], "energy": sub["energy"], "margin": -sub["margin"]}[objective]
    key = np.where(np.isnan(key), np.inf, key)
    fallback = np.where(np.isnan(sub["margin"]), np.inf, -sub["margin"])
    order = np.lexsort((fallback, key, ~sub["feasible"], pair_id[rows]))
    ids = pair_id[rows][order]
    first = np.r_[True, ids[1:] != ids[:-1]]
    return dict(zip(ids[first].tolist(), rows[order][first].tolist()))


def _unit(result: SizingResult, rows: np.ndarray, feasible: bool, mass: float, energy: float, margin: float, worst: int) -> UnitSummary:
    t = result.table
    first = t[int(rows[0])]
    return UnitSummary(
        motor=result.motors[int(first["motor"])],
        gearhead=result.gearheads[int(first["gearhead"])],
        feasible=feasible,
        mass=float(mass),
        energy=float(energy),
        margin=float(margin),
        binding=f"{result.joints[worst]}: {result.binding_name(int(rows[worst]))}",
        n_p={name: float(t["n_p"][int(r)]) for name, r in zip(result.joints, rows)},
        rows={name: int(r) for name, r in zip(result.joints, rows)},
    )


# ---------------------------------------------------------------------------------------------
# Time series of one candidate (for reports and for confirming by simulation)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CandidateSignals:
    """Motor-side signals of one candidate over the demand, with the unit's limits.

    Attributes
    ----------
    joint, motor, gearhead : str
    n_p, ratio : float
        Lever ratio and total ratio z [1].
    time : ndarray
        [s]
    motor_speed : ndarray
        omega [rad/s].
    motor_torque : ndarray
        Shaft torque tau_m [N m] (without no-load friction).
    current : ndarray
        i [A].
    voltage : ndarray
        U [V].
    gear_output_torque : ndarray
        tau / n_p [N m].
    limits : Mapping[str, float]
        ``supply_voltage`` [V], ``torque_constant`` [N m/A], ``back_emf_constant`` [V s/rad],
        ``resistance`` [ohm], ``no_load_current`` [A], ``nominal_torque`` [N m], ``current_limit`` [A],
        ``max_speed`` [rad/s], ``gear_max_input_speed`` [rad/s], ``gear_continuous_torque`` [N m],
        ``gear_intermittent_torque`` [N m] (NaN where unknown).
    """

    joint: str
    motor: str
    gearhead: str
    n_p: float
    ratio: float
    time: np.ndarray
    motor_speed: np.ndarray
    motor_torque: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    gear_output_torque: np.ndarray
    limits: Mapping[str, float]


def candidate_signals(
    demand: JointDemand | PreparedDemand,
    motor: Motor,
    gearhead: Gearhead,
    n_p: float,
    options: SizingOptions | None = None,
) -> CandidateSignals:
    """Time series of one candidate, by the same formulas as :func:`screen`.

    Parameters
    ----------
    demand : JointDemand or PreparedDemand
    motor, gearhead : Motor, Gearhead
    n_p : float
        Lever ratio [1].
    options : SizingOptions, optional

    Returns
    -------
    CandidateSignals
    """
    options = options or SizingOptions()
    d = demand if isinstance(demand, PreparedDemand) else prepare_demand(demand, options)
    m, g = _motor_arrays([motor], options), _gear_arrays([gearhead])
    cand = _Candidates(np.zeros(1, int), np.zeros(1, int), np.array([float(n_p)]), m, g)
    cur, torque, volt, induct = _coefficients(cand, options)
    z = float(cand.z[0])
    voltage = volt[0] @ d.basis + (induct[0] @ d.basis_rate if options.include_inductance else 0.0)
    limits = {
        "supply_voltage": options.supply_voltage,
        "torque_constant": motor.torque_constant,
        "back_emf_constant": motor.back_emf_constant,
        "resistance": motor.resistance,
        "no_load_current": motor.no_load_current if options.include_no_load_current else 0.0,
        "nominal_torque": motor.nominal_torque,
        "current_limit": float(m["current_limit"][0]),
        "max_speed": motor.max_speed,
        "gear_max_input_speed": gearhead.max_input_speed,
        "gear_continuous_torque": gearhead.max_continuous_torque,
        "gear_intermittent_torque": gearhead.max_intermittent_torque,
    }
    return CandidateSignals(
        joint=d.name,
        motor=motor.key,
        gearhead=gearhead.key,
        n_p=float(n_p),
        ratio=z,
        time=d.time,
        motor_speed=z * d.dtheta_c,
        motor_torque=torque[0] @ d.basis,
        current=cur[0] @ d.basis,
        voltage=voltage,
        gear_output_torque=d.tau / float(n_p),
        limits=limits,
    )


def unit_signals(
    unit: UnitSummary,
    demands: Sequence[JointDemand | PreparedDemand],
    catalog: Catalog,
    options: SizingOptions | None = None,
) -> list[CandidateSignals]:
    """Signals of a unit on each joint at its chosen n_p (for the report's figures)."""
    motor, gearhead = catalog.motor(unit.motor), catalog.gearhead(unit.gearhead)
    by_name = {d.name: d for d in demands}
    return [candidate_signals(by_name[j], motor, gearhead, n_p, options) for j, n_p in unit.n_p.items()]


# ---------------------------------------------------------------------------------------------
# Saving and loading (CSV + JSON, never pickle)
# ---------------------------------------------------------------------------------------------

CSV_TEXT_COLUMNS = ("joint", "motor", "gearhead", "binding")


def write_candidates_csv(
    result: SizingResult,
    path: str | Path,
    rows: np.ndarray | None = None,
    *,
    digits: int = 17,
    columns: Sequence[str] | None = None,
) -> Path:
    """Write candidate rows (all, or ``rows`` in that order) to CSV with names and units in the header.

    Columns: joint, motor, gearhead, binding, then the numeric columns of the table (all, or those
    named in ``columns``) as ``name [unit]`` (``feasible`` as 0/1), with ``digits`` significant
    digits (17: exact round trip). Non-finite values are written ``nan`` / ``inf`` / ``-inf``.
    A path ending in ``.gz`` is written gzip-compressed.
    """
    path = Path(path)
    rows = np.arange(len(result)) if rows is None else np.asarray(rows)
    numeric = [n for n in result.table.names if n not in ("joint", "motor", "gearhead", "binding", "missing")]
    if columns is not None:
        numeric = [n for n in numeric if n in columns]
    header = list(CSV_TEXT_COLUMNS) + [f"{n} [{COLUMN_UNITS[n]}]" if n in COLUMN_UNITS else n for n in numeric]
    t = result.table[rows]
    values = [
        np.asarray(result.joints, dtype=object)[t["joint"]].tolist(),
        np.asarray(result.motors, dtype=object)[t["motor"]].tolist(),
        np.asarray(result.gearheads, dtype=object)[t["gearhead"]].tolist(),
        _binding_names(t).tolist(),
    ]
    values += [t[n].astype(int).tolist() if n == "feasible" else t[n].tolist() for n in numeric]
    fmt = ",".join(["%s"] * len(CSV_TEXT_COLUMNS) + ["%d" if n == "feasible" else f"%.{digits}g" for n in numeric])
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "wt", encoding="utf-8", **({"compresslevel": 1} if path.suffix == ".gz" else {})) as handle:
        handle.write(",".join(header) + "\n")
        for part in _chunks(rows.size, 100_000):
            lines = [fmt % row for row in zip(*(c[part] for c in values))]
            handle.write("\n".join(lines) + "\n" if lines else "")
    return path


def _binding_names(t: ColumnTable) -> np.ndarray:
    names = np.asarray(CHECKS, dtype=object)[t["binding"]]
    for i in np.flatnonzero(t["missing"] != 0):
        names[i] = "missing data: " + "+".join(c for k, c in enumerate(CHECKS) if int(t["missing"][i]) >> k & 1)
    return names


def save_sizing_result(result: SizingResult, directory: str | Path) -> tuple[Path, Path]:
    """Write ``candidates.csv`` (every row) and ``sizing.json`` (names, options, demands) to ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    csv_path = write_candidates_csv(result, directory / "candidates.csv")
    meta = {
        "format": "biped_ocp.sizing/1",
        "joints": list(result.joints),
        "motors": list(result.motors),
        "gearheads": list(result.gearheads),
        "checks": list(CHECKS),
        "options": asdict(result.options),
        "demands": list(result.demands),
        "catalog_description": result.catalog_description,
        "candidates": len(result),
        "feasible": result.n_feasible,
    }
    json_path = directory / "sizing.json"
    json_path.write_text(json.dumps(meta, indent=2, default=_json_number), encoding="utf-8")
    return csv_path, json_path


def load_sizing_result(directory: str | Path) -> SizingResult:
    """Read what :func:`save_sizing_result` wrote."""
    directory = Path(directory)
    meta = json.loads((directory / "sizing.json").read_text(encoding="utf-8"))
    opts = dict(meta["options"])
    opts["derivative_filter"] = DerivativeFilter(**opts["derivative_filter"])
    result_names = {"joint": meta["joints"], "motor": meta["motors"], "gearhead": meta["gearheads"]}
    with (directory / "candidates.csv").open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = [h.split(" [")[0] for h in next(reader)]
        rows = list(reader)
    table = empty_table(len(rows))
    cols = list(zip(*rows)) if rows else [[] for _ in header]
    for name, values in zip(header, cols):
        if name in result_names:
            lookup = {n: i for i, n in enumerate(result_names[name])}
            table[name][:] = [lookup[v] for v in values]
        elif name == "binding":
            table["binding"][:], table["missing"][:] = _parse_binding(values)
        else:
            table[name][:] = np.array(values, dtype=float)
    return SizingResult(
        joints=tuple(meta["joints"]),
        motors=tuple(meta["motors"]),
        gearheads=tuple(meta["gearheads"]),
        table=table,
        options=SizingOptions(**opts),
        demands=tuple(meta["demands"]),
        catalog_description=meta.get("catalog_description", ""),
    )


def _parse_binding(values: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    binding = np.zeros(len(values), dtype=np.int8)
    missing = np.zeros(len(values), dtype=np.int16)
    for i, text in enumerate(values):
        if text.startswith("missing data: "):
            for name in text[len("missing data: ") :].split("+"):
                missing[i] |= 1 << CHECKS.index(name)
        else:
            binding[i] = CHECKS.index(text)
    return binding, missing


def write_signals_csv(signals: Sequence[CandidateSignals], path: str | Path) -> Path:
    """Long-format CSV of candidate time series (one row per joint and sample)."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["joint", "motor", "gearhead", "n_p", "time [s]", "motor_speed [rad/s]", "motor_torque [N m]",
                         "current [A]", "voltage [V]", "gear_output_torque [N m]"])
        for s in signals:
            for k in range(s.time.size):
                writer.writerow([s.joint, s.motor, s.gearhead, repr(s.n_p), repr(float(s.time[k])), repr(float(s.motor_speed[k])),
                                 repr(float(s.motor_torque[k])), repr(float(s.current[k])), repr(float(s.voltage[k])),
                                 repr(float(s.gear_output_torque[k]))])
    return path
