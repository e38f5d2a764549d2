"""Analytic sizing screen: motion demands x catalog -> feasibility, margins, binding limit, ranking.

For every joint demand (joint angle q(t) and joint torque tau(t) of a motion, e.g. the stiff-robot
step of the pipeline) and every motor x compatible gearhead x lever ratio n_p, the screen evaluates
the paper's relations (Radkhah and von Stryk, IROS 2011, eqs. 1-5) over the whole profile:

* spring (eq. 2, with transmission damping d_e): K (theta_c* - q) + d_e (dtheta_c* - dq) = tau,
  solved for the joint-side motor angle theta_c* (eq. 4 for d_e = 0: theta_c* = q + tau / K);
* total ratio z = n_g n_p; motor speed omega = z dtheta_c*, acceleration z ddtheta_c*;
* motor torque (eq. 3/5 on the motor side):
  tau_m = (I_m + I_g) z ddtheta_c* + (d_m + d_g) z dtheta_c* + f_eta tau / z, with the plant's
  direction-dependent gearhead law (:func:`biped_ocp.model.actuator.efficiency_factor`): f_eta = 1/eta
  while the motor drives the load (tau dtheta_c* >= 0) and eta_back (the catalog's
  ``backdrive_efficiency``, default eta) while the load drives it back (``efficiency_model="plant"``,
  default; ``"none"``: 1, the paper's eq. 5). The plant switches on the motor's power (tanh over
  ``actuators.efficiency_switch_w``, 0.5 W by default); the perfect-tracking screen on the demand's
  spring-side power, the controller-aware one on the motor's predicted power per loop bin (:func:`biped_ocp.sizing.tracking.loop_rows`), so
  that it stays one matrix product per bin;
* current i = tau_m / k_t (+ I_0 sgn(omega) with ``include_no_load_current``: the no-load current
  as Coulomb friction, regularized over 0.1 % of the peak speed);
* voltage (eq. 1) U = R i + k_e omega (+ L di/dt with ``include_inductance``), times
  (1 + ``voltage_reserve``) in the voltage check, that utilization u then times
  1 + ``voltage_reserve_growth`` max(0, u - 1) (no change up to the supply);
* with the joint's step-3 controller on the demand (``JointDemand.controller``): what that
  controller commands beyond perfect tracking, the PD torque on the part of theta_c the motor cannot
  follow and the back-EMF of the motor's extra speed (:mod:`biped_ocp.sizing.tracking`), in i, U,
  tau_m and omega.

Each signal is a linear combination of five joint-level basis signals (ddtheta_c*, dtheta_c*, tau
while driving, tau while driven back, sgn(omega)); with the controller, per bin of the motor loop's
parameters, the load tau + tau_pd (its PD torque added), split by that bin's predicted motor power,
replaces the two torque rows (it has their coefficients) and de/dt is a sixth row. The coefficients
are per candidate, so RMS values and cycle energies are exact quadratic forms of a Gram matrix, and
a peak is one matrix product (M x K) @ (K x N) searched in single precision with the value at the
peak sample recomputed in double precision (:func:`peak_abs`). A demand of several legs is screened
on all of them (peaks over every leg, RMS values of the worst leg; the winding of the hottest leg sets the
resistance of every leg in the voltage, an upper estimate). The whole MGDB catalog (60 000
pairs x 10 n_p x 3 joints, 1.8 million candidates of 1000 samples) screens in seconds.

Checks: the limits of :mod:`biped_ocp.limits` that the screen predicts, with their names and
ratings (utilization = demand / limit; feasible when every utilization <= 1; margin = 1 - max):

========================  =====================================================  ==================
check                      demand                                                limit
========================  =====================================================  ==================
supply_voltage             peak |U + (R(T_w) - R) i| (winding at its temperature) driver output voltage
peak_current               peak |i|                                              stall current
driver_peak_current        peak |i|                                              driver peak current
rms_torque                 RMS tau_m                                             nominal torque
winding_temperature        periodic steady-state peak winding temperature rise   T_max - T_ambient
motor_speed                peak |omega|                                          max. speed
gearhead_input_speed       RMS |omega| (the rating is continuous)                max. cont. input speed
gearhead_peak_torque       peak |tau| / n_p                                      max. intermittent torque
gearhead_rms_torque        RMS tau / n_p                                         max. continuous torque
driver_continuous_current  RMS i                                                 driver continuous rating
========================  =====================================================  ==================

Checks whose limit the catalog lacks are skipped (utilization NaN). Voltage, current, gearhead
torques and at least one thermal check (RMS torque or winding temperature) are mandatory
(:data:`biped_ocp.limits.MANDATORY`): a candidate that lacks one of them is not feasible ("missing data").

Thermal model: two nodes (winding, housing), R_th1 winding-housing, R_th2 housing-ambient, the
winding resistance rising with temperature (copper, 0.393 %/K; :mod:`biped_ocp.limits.thermal`). The demand is taken as repeated back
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

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from biped_ocp.catalog import Catalog, Gearhead, Motor
from biped_ocp.limits import thermal
from biped_ocp.sizing.demand import JointDemand, PreparedDemand, prepare_demand
from biped_ocp.sizing.options import (
    CHECKS,
    MANDATORY_GROUPS,
    SizingError,
    SizingOptions,
    voltage_utilization,
)
from biped_ocp.sizing.result import (
    CandidateSignals,
    SizingResult,
    UnitSummary,
    _chunks,
    empty_table,
)
from biped_ocp.sizing.tracking import bin_values, loop_bins, loop_drives, loop_responses, loop_rows

# ---------------------------------------------------------------------------------------------
# Catalog parameters as arrays
# ---------------------------------------------------------------------------------------------


def _motor_arrays(motors: Sequence[Motor], options: SizingOptions) -> dict[str, np.ndarray]:
    def col(name: str) -> np.ndarray:
        return np.array([getattr(m, name) for m in motors], dtype=float)

    stall = col("stall_current")
    limit = stall if options.current_limit is None else np.fmin(stall, options.current_limit)
    t_max = col("max_winding_temperature")
    return {
        "k_t": col("torque_constant"),
        "k_e": col("back_emf_constant"),
        "R": col("resistance"),
        "L": np.nan_to_num(col("inductance")),
        "J": col("rotor_inertia"),
        "d": np.nan_to_num(col("viscous_damping")),
        "I0": np.nan_to_num(col("no_load_current")),
        "stall": stall,
        "current_limit": limit,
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
        "eta_back": np.array([g.back_efficiency for g in gearheads], dtype=float),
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


def _coefficients(
    c: _Candidates, options: SizingOptions, aware: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Basis coefficients (M, K) of current i [A], shaft torque tau_m [N m], voltage U [V], and the
    inductive voltage coefficients on the basis rates (M, K); K = 5 (:data:`BASIS`), 6 when ``aware``:
    the controller's PD torques (:data:`biped_ocp.sizing.tracking.LOOP_ROWS`) are added to the
    torque rows they share coefficients with, and its de/dt is the sixth row."""
    m, g, z = c.m, c.g, c.z
    inertia = m["J"] + g["J"]
    damping = m["d"] + g["d"] + options.added_damping
    eta = g["eta"]
    one = np.ones_like(eta)
    f_drive = one if options.efficiency_model == "none" else 1.0 / eta
    f_driven = one if options.efficiency_model == "none" else g["eta_back"]
    zero = np.zeros_like(z)
    cols = [inertia * z, damping * z, f_drive / z, f_driven / z, zero]
    if aware:
        cols.append(zero)
    torque = np.column_stack(cols)
    friction = m["I0"] if options.include_no_load_current else zero
    current = torque / m["k_t"][:, None]
    current[:, 4] = friction
    voltage = m["R"][:, None] * current
    voltage[:, 1] += m["k_e"] * z
    if aware:
        voltage[:, 5] += m["k_e"] * z  # back-EMF of the motor's speed beyond dtheta_c (measured speed)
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


def _peak_chunk(n_samples: int, n_basis: int, budget: int = 600_000) -> int:
    """Rows per product of ``budget`` multiply-adds at most. The default stays under BLAS's
    multithreading threshold (about 1e6 multiply-adds; threaded small products were seen to run 50x
    slower on a busy machine); the screen, whose products run with one BLAS thread, uses
    :data:`_SCREEN_PRODUCT`."""
    return int(max(8, min(1024, budget // max(1, n_samples * n_basis))))


#: Multiply-adds per product in the screen (one BLAS thread, threadpoolctl): about 530 candidates x
#: 6 basis rows x 1501 samples, 3.2 MB of float32 per thread. Measured on the hopping screen (2 cores,
#: medians of 3): 66 rows (the 0.6 M default) 3.27 s, 133 rows 2.83 s, 266 rows 2.73 s, 532 rows 2.61 s.
_SCREEN_PRODUCT = 4_800_000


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


def _joint_grid(n_p_grid: Sequence[float] | Mapping[str, Sequence[float]], joint: str) -> np.ndarray:
    if isinstance(n_p_grid, Mapping) and joint not in n_p_grid:
        raise SizingError(f"lever ratio grid has no entry for joint {joint!r} (has: {', '.join(map(str, n_p_grid))})")
    values = n_p_grid[joint] if isinstance(n_p_grid, Mapping) else n_p_grid
    grid = np.asarray(values, dtype=float).ravel()
    if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        raise SizingError(f"lever ratio grid of joint {joint!r} must be non-empty, finite and > 0, got {values!r}")
    return grid


@dataclass(frozen=True)
class _Block:
    """Basis of one group of candidates of a joint (one loop-parameter bin, or all without a
    controller): peak-search bases, per-leg Gram matrices and the motor-side speed figures."""

    basis: _Basis
    extended: _Basis | None
    grams: np.ndarray  # (L, K2, K2), K2 = 2 K (basis and rates) with inductance, else K
    speed_peak: float
    speed_rms: float
    aware: bool


def _block(d: PreparedDemand, options: SizingOptions, loop: tuple[float, float] | None = None,
           responses: Sequence[tuple[np.ndarray, np.ndarray]] | None = None) -> _Block:
    """The basis block of a joint, perfect tracking (``loop`` None) or with the controller's rows for
    the loop parameters ``loop`` = (I* [kg m^2], d* + kd + d_e [N m s/rad]); ``responses``: that
    loop's (e, e') per leg if computed already (:func:`_loop_responses`)."""
    rows, rate = d.basis, d.basis_rate
    speed = d.dtheta_all
    if loop is not None and d.controller is not None:
        extra = loop_rows(d.residual_all, d.tau_all, d.dtheta_all, rows[0], d.legs, d.dt, d.periodic, loop[0],
                          loop[1], d.controller.kp, d.controller.kd, d.stiffness, d.damping, d.deviation_all,
                          responses)
        # the load tau + tau_pd, split by the motor's predicted power, replaces the demand's split tau
        # rows (same coefficients); e' is a new row
        rows = np.vstack([rows[:2], extra[:2], rows[4:], extra[2:]])
        if options.include_inductance:
            extra_rate = np.gradient(extra, d.dt, axis=1)
            rate = np.vstack([rate[:2], extra_rate[:2], rate[4:], extra_rate[2:]])
        else:
            rate = np.vstack([rate, np.zeros_like(extra[2:])])
        speed = speed + extra[2]
    extended = np.vstack([rows, rate]) if options.include_inductance else rows
    grams = np.stack([(extended[:, s] * d.weights[s]) @ extended[:, s].T for s in d.leg_slices()])
    return _Block(
        basis=_Basis.of(rows),
        extended=_Basis.of(extended) if options.include_inductance else None,
        grams=grams,
        speed_peak=float(np.max(np.abs(speed))),
        speed_rms=d.rms_worst(speed),
        aware=rows.shape[0] > len(d.basis),
    )


def _worst_quadratic(a: np.ndarray, grams: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise max over the legs of a_m^T G_leg b_m."""
    return np.max(np.stack([_quadratic(a, g, b) for g in grams]), axis=0)


def _evaluate(c: _Candidates, d: PreparedDemand, block: _Block, options: SizingOptions) -> dict[str, np.ndarray]:
    """Every value and utilization column for a block of candidates of one joint (the limits of
    :mod:`biped_ocp.limits` on the screen's signals: the voltage with the winding at its
    steady-state temperature, R(T_w) - R added to the current's coefficient)."""
    cur, torque, volt, induct = _coefficients(c, options, block.aware)
    m, g, z = c.m, c.g, c.z
    k = cur.shape[1]
    g_k = block.grams[:, :k, :k]
    out: dict[str, np.ndarray] = {}
    n = block.basis.phi.shape[1]
    mean_i2 = _worst_quadratic(cur, g_k, cur) / d.duration
    out["winding_temperature"] = _winding_temperature(m, mean_i2, d.duration, options)
    hot = np.where(np.isfinite(out["winding_temperature"]),
                   thermal.resistance_at(m["R"], out["winding_temperature"]) - m["R"], 0.0)
    hot = np.where(np.isnan(out["winding_temperature"]), 0.0, hot)  # no thermal data: the catalog's R
    volt = volt + hot[:, None] * cur
    if options.include_inductance:
        volt_ext, cur_ext = np.hstack([volt, induct]), np.hstack([cur, np.zeros_like(cur)])
        out["peak_voltage"] = peak_abs(volt_ext, block.extended,
                                       _peak_chunk(n, volt_ext.shape[1], _SCREEN_PRODUCT))
        out["energy"] = _worst_quadratic(volt_ext, block.grams, cur_ext)
    else:
        out["peak_voltage"] = peak_abs(volt, block.basis, _peak_chunk(n, k, _SCREEN_PRODUCT))
        out["energy"] = _worst_quadratic(volt, g_k, cur)
    out["peak_current"] = peak_abs(cur, block.basis, _peak_chunk(n, k, _SCREEN_PRODUCT))
    out["rms_current"] = np.sqrt(np.maximum(mean_i2, 0.0))
    out["rms_torque"] = np.sqrt(np.maximum(_worst_quadratic(torque, g_k, torque), 0.0) / d.duration)
    out["joule_loss"] = m["R"] * mean_i2 * d.duration
    out["peak_motor_speed"] = z * block.speed_peak
    out["rms_motor_speed"] = z * block.speed_rms
    out["gear_peak_torque"] = float(np.max(np.abs(d.tau_all))) / c.n_p
    out["gear_rms_torque"] = d.rms_worst(d.tau_all) / c.n_p
    u_volt = voltage_utilization(out["peak_voltage"], options.supply_voltage, options.voltage_reserve,
                                 options.voltage_reserve_growth)
    util = {
        "supply_voltage": u_volt,
        "peak_current": out["peak_current"] / m["stall"],
        "driver_peak_current": out["peak_current"] / (options.current_limit or math.nan),
        "rms_torque": out["rms_torque"] / m["nominal_torque"],
        "winding_temperature": (out["winding_temperature"] - options.ambient_temperature)
        / (m["t_max"] - options.ambient_temperature),
        "motor_speed": out["peak_motor_speed"] / m["max_speed"],
        "gearhead_input_speed": out["rms_motor_speed"] / g["max_speed"],
        "gearhead_peak_torque": out["gear_peak_torque"] / g["int"],
        "gearhead_rms_torque": out["gear_rms_torque"] / g["cont"],
        "driver_continuous_current": out["rms_current"] / (options.continuous_current_limit or math.nan),
    }
    out.update({f"util_{name}": value for name, value in util.items()})
    return out


def _winding_temperature(
    m: dict[str, np.ndarray], mean_square_current: np.ndarray, cycle: float, options: SizingOptions
) -> np.ndarray:
    """Periodic steady-state peak winding temperature [C] (:func:`biped_ocp.limits.thermal.peak_winding_temperature`);
    NaN where the motor has no thermal resistances."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rise = thermal.steady_rise(mean_square_current, m["R"], m["rth1"] + m["rth2"], options.ambient_temperature)
        mean_c = options.ambient_temperature + rise
        ripple = np.where(np.isfinite(m["tau_w"]) & np.isfinite(m["rth1"]),
                          m["rth1"] * thermal.resistance_at(m["R"], mean_c) * mean_square_current * cycle / m["tau_w"],
                          0.0)
        peak = mean_c + ripple
    return np.where(np.isnan(m["rth1"] + m["rth2"]), np.nan, peak)


def _verdict(cols: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """feasible, margin (1 - max utilization), binding check index, missing-data bit mask (the rule of
    :func:`biped_ocp.limits.design_verdict`: every check of a :data:`MANDATORY_GROUPS` group
    without data marks the group missing)."""
    util = np.column_stack([cols[f"util_{c}"] for c in CHECKS])
    known = ~np.isnan(util)
    missing = np.zeros(util.shape[0], dtype=np.int16)
    for group in MANDATORY_GROUPS:
        idx = [CHECKS.index(c) for c in group]
        none = ~known[:, idx].any(axis=1)
        for i in idx:
            missing |= np.where(none, 1 << i, 0).astype(np.int16)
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


def _loop_parameters(
    d: PreparedDemand, options: SizingOptions, motor_idx: np.ndarray, gear_idx: np.ndarray, n_p: np.ndarray,
    motors: dict[str, np.ndarray], gears: dict[str, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """The step-3 motor loop's reflected inertia I* [kg m^2] and damping d* + kd + d_e [N m s/rad]."""
    z2 = (gears["ratio"][gear_idx] * n_p) ** 2
    inertia = z2 * (motors["J"][motor_idx] + gears["J"][gear_idx])
    kd = d.controller.kd if d.controller is not None else 0.0
    damping = z2 * (motors["d"][motor_idx] + gears["d"][gear_idx] + options.added_damping) + kd + d.damping
    return inertia, damping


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
    """Fill ``out`` (column name -> contiguous array of this joint's rows), chunks in parallel.

    With the joint's step-3 controller (``d.controller``) the candidates are evaluated bin by bin of
    their motor-loop parameters (:mod:`biped_ocp.sizing.tracking`), each bin with its own basis."""
    motor_idx = np.repeat(pairs[:, 0], grid.size)
    gear_idx = np.repeat(pairs[:, 1], grid.size)
    n_p = np.tile(grid, len(pairs))

    if d.controller is None:
        tasks = [(None, part) for part in _chunks(motor_idx.size, options.chunk_size)]
        order = None
    else:  # candidates sorted by loop bin; each task a contiguous range of that order
        bins = loop_bins(*_loop_parameters(d, options, motor_idx, gear_idx, n_p, motors, gears))
        order = np.lexsort((bins[:, 1], bins[:, 0]))
        sorted_bins = bins[order]
        del bins
        starts = np.flatnonzero(np.r_[True, np.any(sorted_bins[1:] != sorted_bins[:-1], axis=1)])
        stops = np.r_[starts[1:], order.size]
        loops = [bin_values(sorted_bins[a]) for a in starts]
        responses = _loop_responses(d, loops)
        tasks = []
        for i, (a, b) in enumerate(zip(starts, stops)):
            tasks += [((loops[i], responses[i]), slice(a + part.start, a + part.stop))
                      for part in _chunks(int(b - a), options.chunk_size)]
    plain = _block(d, options) if d.controller is None else None
    if order is not None:  # the columns that do not depend on the bin, in table order at once
        out["joint"][:] = joint
        out["motor"][:], out["gearhead"][:], out["n_p"][:] = motor_idx, gear_idx, n_p
        out["ratio"][:] = gears["ratio"][gear_idx] * n_p
        out["mass"][:] = motors["mass"][motor_idx] + gears["mass"][gear_idx]

    def run(task: tuple[tuple[tuple[float, float], list] | None, slice]) -> None:
        bin_loop, part = task
        rows = part if order is None else order[part]
        block = plain if bin_loop is None else _block(d, options, *bin_loop)
        mi, gi = motor_idx[rows], gear_idx[rows]
        cand = _Candidates(mi, gi, n_p[rows], {k: v[mi] for k, v in motors.items()}, {k: v[gi] for k, v in gears.items()})
        cols = _evaluate(cand, d, block, options)
        cols["feasible"], cols["margin"], cols["binding"], cols["missing"] = _verdict(cols)
        if order is None:
            cols.update(
                joint=joint, motor=cand.motor, gearhead=cand.gear, n_p=cand.n_p, ratio=cand.z,
                mass=cand.m["mass"] + cand.g["mass"],
            )
        # a bin's rows go straight to their places in table order (a scatter per column, in this
        # thread: no staged copy of the joint's table and no gather afterwards)
        for name, values in cols.items():
            out[name][rows] = values
        if bar is not None:
            bar.update(part.stop - part.start)

    workers = options.workers or os.cpu_count() or 1
    # one BLAS thread per worker: the products are small (a chunk of candidates x a few basis rows x
    # the samples), and OpenBLAS's threads on them cost more than they share (measured, python -m
    # benchmarks.bench_screen on 2 cores: 2 workers 6.0 s median with OpenBLAS's default threads,
    # 3.7 s with one; 1 worker 6.5-7.9 s with them, 3.9-4.0 s with one)
    with threadpool_limits(limits=1, user_api="blas"):
        if workers == 1 or len(tasks) == 1:
            for task in tasks:
                run(task)
        else:
            with ThreadPoolExecutor(max_workers=workers) as pool:
                for done in pool.map(run, tasks):  # numpy releases the GIL in the products and reductions
                    del done


def _loop_responses(d: PreparedDemand, loops: Sequence[tuple[float, float]]
                    ) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """The motor loop's (e, e') of every bin ``loops`` (I*, damping) and leg of a joint, [bin][leg],
    computed for all bins in one pass per leg (:func:`biped_ocp.sizing.tracking.loop_responses`)."""
    c = d.controller
    per_leg = [loop_responses(drive, d.dt, d.periodic, loops, c.kp + d.stiffness)
               for drive in loop_drives(d.residual_all, d.legs, c.kp, d.stiffness, d.deviation_all)]
    return [[(e[i], de[i]) for e, de in per_leg] for i in range(len(loops))]


def _demand_summary(d: PreparedDemand) -> dict[str, Any]:
    return {
        "joint": d.name,
        "samples": int(d.time.size),
        "duration_s": d.duration,
        "periodic": d.periodic,
        "peak_joint_speed_rad_per_s": float(np.max(np.abs(np.gradient(d.q, d.dt)))),
        "legs": d.legs,
        "peak_motor_side_speed_rad_per_s": float(np.max(np.abs(d.dtheta_all))),
        "peak_torque_nm": float(np.max(np.abs(d.tau_all))),
        "rms_torque_nm": d.rms_worst(d.tau_all),
        "motor_tracking": None if d.controller is None else {"kp": d.controller.kp, "kd": d.controller.kd},
        "peak_joint_deviation_rad": None if d.deviation_all is None else float(np.max(np.abs(d.deviation_all))),
    }


# ---------------------------------------------------------------------------------------------
# Time series of one candidate (for reports and for confirming by simulation)
# ---------------------------------------------------------------------------------------------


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
    loop = None
    if d.controller is not None:  # the bin centre the screen uses for this candidate
        zero = np.zeros(1, int)
        loop = bin_values(loop_bins(*_loop_parameters(d, options, zero, zero, cand.n_p, m, g))[0])
    block = _block(d, options, loop)
    cur, torque, volt, induct = _coefficients(cand, options, block.aware)
    k = cur.shape[1]
    mean_i2 = _worst_quadratic(cur, block.grams[:, :k, :k], cur) / d.duration
    temperature = _winding_temperature(m, mean_i2, d.duration, options)
    hot = thermal.resistance_at(m["R"], temperature) - m["R"] if np.all(np.isfinite(temperature)) else 0.0 * m["R"]
    volt = volt + hot[:, None] * cur  # the winding at its steady-state temperature, as in the screen
    z = float(cand.z[0])
    first = slice(0, d.time.size)
    rows = block.basis.phi[:, first]
    voltage = volt[0] @ rows
    if options.include_inductance:
        voltage = voltage + induct[0] @ block.extended.phi[rows.shape[0]:, first]
    speed = d.dtheta_c + (rows[5] if block.aware else 0.0)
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
        motor_speed=z * speed,
        motor_torque=torque[0] @ rows,
        current=cur[0] @ rows,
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
