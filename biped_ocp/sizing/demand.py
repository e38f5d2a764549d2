"""Joint demands of a motion and their preparation for the screen: uniform grid, the joint-side motor
angle theta_c* of the series elastic transmission (eqs. 2/4), its filtered derivatives and the
joint-level basis signals (see :mod:`biped_ocp.sizing.screening`).

A demand may carry the step-3 controller of its joint (:class:`MotorTracking`, the motor PD gains)
and the same group's other legs (``more_legs``): the screen then predicts what that controller
commands (:mod:`biped_ocp.sizing.tracking`) and takes the worst leg."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from biped_ocp.filters import butter_lowpass, filtfilt, lfilter
from biped_ocp.sizing.options import (
    SPEED_FLOOR,
    DemandError,
    DerivativeFilter,
    SizingError,
    SizingOptions,
)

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


@dataclass(frozen=True)
class MotorTracking:
    """The step-3 motor controller of a joint: PD on the joint-side motor angle (pipeline step 3).

    Parameters
    ----------
    kp : float
        Proportional gain [N m/rad] on theta_c - theta (joint side), >= 0.
    kd : float
        Derivative gain [N m s/rad] on dtheta_c - dtheta (joint side), >= 0.
    """

    kp: float
    kd: float

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise DemandError(f"motor tracking gain {name} must be a finite number >= 0, got {value!r}.")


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
    controller : MotorTracking, optional
        The motor PD of step 3 on this joint; the screen then adds what that controller commands
        beyond perfect tracking (:mod:`biped_ocp.sizing.tracking`). ``None``: perfect tracking.
    more_legs : tuple of (q, tau)
        Joint angle [rad] and torque [N m] of the group's other legs on the same times (the screen
        checks the worst leg).
    deviations : tuple of ndarray
        The joint's deviation from its demanded path in a step 3 [rad] (q_el - q), one per leg
        (this demand's, then ``more_legs``'), on the same times; empty: the joint on its path. The
        controller's rows then see the spring torque it adds (:mod:`biped_ocp.sizing.tracking`).
    """

    name: str
    time_s: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    stiffness: float
    damping: float
    period_s: float | None = None
    controller: MotorTracking | None = None
    more_legs: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    deviations: tuple[np.ndarray, ...] = ()

    def __post_init__(self) -> None:
        name = str(self.name)
        object.__setattr__(self, "name", name)
        for attr in ("time_s", "q", "tau"):
            object.__setattr__(self, attr, _as_vector(attr, name, getattr(self, attr)))
        n = self.time_s.size
        if self.q.size != n or self.tau.size != n:
            raise DemandError(
                f"joint demand {name!r}: time_s, q and tau need the same length, "
                f"got {n}, {self.q.size}, {self.tau.size}."
            )
        if n < 8:
            raise DemandError(f"joint demand {name!r}: needs at least 8 samples, got {n}.")
        if not np.all(np.diff(self.time_s) > 0):
            raise DemandError(f"joint demand {name!r}: time_s must be strictly increasing.")
        if not (self.stiffness > 0):
            raise DemandError(
                f"joint demand {name!r}: stiffness must be > 0 [N m/rad] (inf for rigid), got {self.stiffness!r}."
            )
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise DemandError(
                f"joint demand {name!r}: damping must be a finite number >= 0 [N m s/rad], got {self.damping!r}."
            )
        if self.period_s is not None and not (math.isfinite(self.period_s) and self.period_s > 0):
            raise DemandError(f"joint demand {name!r}: period_s must be > 0 [s] or None, got {self.period_s!r}.")
        legs = []
        for k, leg in enumerate(self.more_legs):
            q_k, tau_k = (_as_vector(f"more_legs[{k}].{a}", name, v) for a, v in zip(("q", "tau"), leg))
            if q_k.size != n or tau_k.size != n:
                raise DemandError(f"joint demand {name!r}: more_legs[{k}] needs {n} samples of q and tau, "
                                  f"got {q_k.size}, {tau_k.size}.")
            legs.append((q_k, tau_k))
        object.__setattr__(self, "more_legs", tuple(legs))
        if self.deviations:
            if len(self.deviations) != 1 + len(legs):
                raise DemandError(f"joint demand {name!r}: {len(self.deviations)} deviations for {1 + len(legs)} "
                                  "legs; give one per leg or none.")
            devs = tuple(_as_vector(f"deviations[{k}]", name, d) for k, d in enumerate(self.deviations))
            if any(d.size != n for d in devs):
                raise DemandError(f"joint demand {name!r}: every deviation needs {n} samples.")
            object.__setattr__(self, "deviations", devs)

    def leg(self, k: int) -> JointDemand:
        """Leg ``k`` (0: this demand's own q, tau) as a one-leg demand."""
        devs = (self.deviations[k],) if self.deviations else ()
        if k == 0:
            return replace(self, more_legs=(), deviations=devs)
        q, tau = self.more_legs[k - 1]
        return replace(self, q=q, tau=tau, more_legs=(), deviations=devs)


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
    legs : int
        Number of legs L; ``basis``, ``basis_rate``, ``weights`` and the ``*_all`` arrays hold the
        legs one after the other (L N samples), the other arrays the first leg only.
    tau_all, dtheta_all, residual_all : ndarray (L N,)
        Torque [N m], filtered motor-side speed [rad/s] and the controller's angle
        residual r = theta_c - lowpass(theta_c) [rad] with step 3's theta_c = q + tau / K (what
        the P term sees beyond the filtered angle) of every leg.
    deviation_all : ndarray (L N,) or None
        The joint's deviation from its demanded path [rad] of every leg (None: on its path).
    controller : MotorTracking or None
    stiffness, damping : float
        K [N m/rad] and d_e [N m s/rad] of the transmission.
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
    legs: int = 1
    tau_all: np.ndarray | None = None
    dtheta_all: np.ndarray | None = None
    residual_all: np.ndarray | None = None
    deviation_all: np.ndarray | None = None
    controller: MotorTracking | None = None
    stiffness: float = math.inf
    damping: float = 0.0

    @property
    def dt(self) -> float:
        """Sample spacing [s]."""
        return float(self.time[1] - self.time[0])

    def integral(self, values: np.ndarray) -> float:
        """Integral over the demand of ``values`` sampled on :attr:`time` (first leg)."""
        return float(np.dot(self.weights[: self.time.size], values))

    def rms(self, values: np.ndarray) -> float:
        """Root mean square over the demand (first leg)."""
        return math.sqrt(self.integral(np.asarray(values) ** 2) / self.duration)

    def leg_slices(self) -> list[slice]:
        """Sample ranges of each leg in the ``*_all`` arrays and the basis."""
        n = self.time.size
        return [slice(k * n, (k + 1) * n) for k in range(self.legs)]

    def rms_worst(self, values_all: np.ndarray) -> float:
        """Largest root mean square over the legs of an ``*_all`` signal."""
        w = self.weights
        return max(math.sqrt(float(np.dot(w[s], values_all[s] ** 2)) / self.duration) for s in self.leg_slices())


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
    out, _ = lfilter([(1.0 - a) / k], [1.0, -a], tau[:-1], zi=np.array([a * tau[0] / k]))
    return np.concatenate(([tau[0] / k], out))


def _derivatives(
    x: np.ndarray, dt: float, periodic: bool, flt: DerivativeFilter
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filtered signal and its first and second derivatives (zero phase)."""
    if flt.method == "savgol":
        return _savgol_derivatives(x, dt, periodic, flt)
    if flt.method != "butterworth":
        raise SizingError(f"unknown derivative filter {flt.method!r}; allowed: butterworth, savgol")
    nyquist = 0.5 / dt
    if not (0.0 < flt.cutoff_hz < nyquist):
        raise SizingError(
            f"derivative filter cut-off {flt.cutoff_hz} Hz must lie in (0, {nyquist:g}) Hz (half the sampling rate)"
        )
    if periodic:
        return _spectral_derivatives(x, dt, flt)
    b, a = butter_lowpass(flt.order, flt.cutoff_hz, fs=1.0 / dt)
    padlen = min(3 * max(len(a), len(b)), x.size - 1)
    xf = filtfilt(b, a, x, padlen=padlen)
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


def _savgol_derivatives(
    x: np.ndarray, dt: float, periodic: bool, flt: DerivativeFilter
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    window = max(int(round(flt.savgol_window_s / dt)) | 1, flt.savgol_polyorder + 2 | 1)
    if window > x.size:
        raise SizingError(f"Savitzky-Golay window of {window} samples is longer than the demand ({x.size} samples)")
    mode = "wrap" if periodic else "interp"
    kw = dict(window_length=window, polyorder=flt.savgol_polyorder, delta=dt, mode=mode)
    from scipy import signal  # here: importing scipy.signal costs about 1 s (biped_ocp.filters)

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
    if demand.more_legs:
        return _join_legs([prepare_demand(demand.leg(k), options) for k in range(1 + len(demand.more_legs))])
    t, q, tau, period = _uniform_grid(demand)
    # the deviation on the same grid: resampled as the torque is (the demand with it in place of tau)
    deviation = _uniform_grid(replace(demand, tau=demand.deviations[0]))[2] if demand.deviations else None
    periodic = period is not None
    dt = float(t[1] - t[0])
    theta_c = q + _spring_deflection(tau, demand.stiffness, demand.damping, dt, periodic)
    theta_f, dtheta, ddtheta = _derivatives(theta_c, dt, periodic, options.derivative_filter)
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
    # the step-3 controller is fed theta_c = q + tau / K (eq. 4, pipeline step 2, no transmission damping)
    theta_ctrl = q + (tau / demand.stiffness if math.isfinite(demand.stiffness) else 0.0)
    residual = theta_ctrl - _derivatives(theta_ctrl, dt, periodic, options.derivative_filter)[0]
    for array in (t, q, tau, theta_c, dtheta, ddtheta, driving, basis, rate, weights, residual):
        array.setflags(write=False)
    if deviation is not None:
        deviation.setflags(write=False)
    return PreparedDemand(
        demand.name, t, periodic, duration, q, tau, theta_c, dtheta, ddtheta, driving, basis, rate, weights,
        legs=1, tau_all=tau, dtheta_all=dtheta, residual_all=residual,
        deviation_all=deviation, controller=demand.controller, stiffness=float(demand.stiffness), damping=float(demand.damping),
    )


def _join_legs(legs: list[PreparedDemand]) -> PreparedDemand:
    """One prepared demand of several legs: the first leg's series, every leg's samples in turn."""
    first = legs[0]

    def cat(name: str, axis: int = 0) -> np.ndarray:
        out = np.concatenate([getattr(leg, name) for leg in legs], axis=axis)
        out.setflags(write=False)
        return out

    return replace(first, basis=cat("basis", 1), basis_rate=cat("basis_rate", 1), weights=cat("weights"),
                   legs=len(legs), tau_all=cat("tau_all"), dtheta_all=cat("dtheta_all"),
                   residual_all=cat("residual_all"),
                   deviation_all=None if first.deviation_all is None else cat("deviation_all"))
