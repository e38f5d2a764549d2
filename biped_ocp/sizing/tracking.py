"""What the step-3 controller commands beyond perfect tracking: the screen's controller-aware signals.

Step 3 of the pipeline (:func:`biped_ocp.pipeline.steps.elastic_robot`) commands the joint-side motor
torque ``tau_cmd = tau_mc + kp (theta_c - theta) + kd (dtheta_c_f - dtheta)`` with the feedforward
``tau_mc = I* ddtheta_c_f + d* dtheta_c_f + tau`` (raw tau, derivatives of the low-passed theta_c),
and inverts eq. (1) with the *measured* motor speed: ``U = R tau_cmd / (k_t z e) + k_v z dtheta``.
The perfect-tracking screen assumes theta = lowpass(theta_c) =: theta_f. The motor cannot follow
the part of theta_c the filter removes (the impact spikes of tau / K): with the joint on its
demanded path and e = theta - theta_f, the motor equation (3) with this controller gives

    I* e'' + (d* + kd + d_e) e' + (kp + K) e = (kp + K) r + K dq,   r = theta_c - theta_f,
    e(0) = r(0), e'(0) = 0   (step 3 starts at the raw theta_c(0) with speed dtheta_c_f(0)),

where dq = q - q_st is the joint's own deviation from its demanded path (the robot's response to
its springs; zero when the joint stays on its path, else taken from step 3 of the problem's own unit,
``sizing.joint_deviation``; the transmission damping's d_e dq' is left out, d_e = 0.05 N m s/rad
against K of 100-300 N m/rad),

and the command then holds two more joint-side torques and one more speed:

    tau_pd = kp (r - e) - kd e'     (the PD on what was not tracked, through R / (k_t z e) into U and i)
    e'                              (the motor's speed beyond dtheta_c_f, through k_v z into U)

The load tau + tau_pd is split into its driving and driven-back rows by the sign of the motor's
predicted power, (I* ddtheta_c + d* dtheta_c + tau + tau_pd)(dtheta_c + e'), as step 3 switches its
gearhead efficiency law on its torque command times the measured speed (a motor of low inertia
crosses zero speed at another time than the demand's dtheta_c: there the current of a gearhead of
efficiency eta jumps by 1/eta^2).

Both are linear in per-candidate coefficients given the loop's two parameters (I*, d*), so the screen
groups candidates into bins of (I*, d* + kd + d_e), 20 % wide on a log scale (I* within 10 % of
the bin's centre, the loop's natural frequency within 5 %), and evaluates each bin's candidates
with one matrix product: the split load tau + tau_pd replaces the basis's two torque rows (driving
/ driven back, same coefficients), e' is one more row (:func:`loop_rows`). The rows are computed exactly for r held at
its mean over each sample step (zero-order-hold discretization in closed form, filtered as ``scipy.signal.lfilter``
does, all bins of a joint in one pass: :func:`loop_responses`), or in the
frequency domain for a periodic demand.

Provenance: the derivation above (the controller of :func:`biped_ocp.pipeline.steps.elastic_robot`
and eq. 3), checked against step 3 with the limits lifted by ``python -m
benchmarks.study_demand_sources --units 21`` (README "Sizing"): on the 72 near-feasible unit-joints
of the two shipped motions the voltage error (screen - step 3, in units of the supply) went from
median -0.026, worst -0.245 (21 beyond -0.05) with perfect tracking to median -0.001, worst -0.093
(6 beyond); the paper's unit, hopping hip: 0.84 -> 1.04 of the supply against 1.08 in step 3. The
deviation term dq (the reference unit's) took the median to +0.027 and the most optimistic to -0.057
(1 beyond), and the unit-joints optimistic beyond 5 % of the supply over all 126 from 35 to 25;
switching the load rows' efficiency on the motor's predicted power (:func:`loop_rows`) instead of
the demand's took the near-feasible peak-current error from worst -1.06 (13 beyond -0.05 of the
limit) to -0.31 (4 beyond), and the voltage rows optimistic beyond 5 % over all 126 to 23 (17 with
the 1 % reserve, all screened at >= 2.9 of the supply). What it leaves out: that another unit's joints deviate otherwise
than the reference unit's (most for units far beyond the supply, whose failing joints move the whole
robot), which the measured voltage reserve (:data:`biped_ocp.sizing.options.VOLTAGE_RESERVE`) covers
near feasibility and its growth beyond the supply (:data:`biped_ocp.sizing.options.VOLTAGE_RESERVE_GROWTH`)
far from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from biped_ocp.filters import lfilter_many
from biped_ocp.sizing.options import SPEED_FLOOR

#: Width of the loop-parameter bins: ratio between neighbouring bin centres (log scale).
BIN_RATIO = 1.2
#: Damping floor [N m s/rad] of the loop (a loop without kd, d* and d_e is undamped).
_DAMPING_FLOOR = 1e-9
#: Names of the rows :func:`loop_rows` adds to the basis.
LOOP_ROWS: tuple[str, ...] = ("load_driving", "load_driven", "de_dt")


def loop_bins(inertia: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """Bin index pairs (M, 2) of the loop parameters: reflected inertia I* [kg m^2] and total damping
    d* + kd + d_e [N m s/rad], rounded on a log scale of ratio :data:`BIN_RATIO`."""
    scale = math.log(BIN_RATIO)
    with np.errstate(divide="ignore", invalid="ignore"):
        bi = np.round(np.log(np.maximum(inertia, 1e-300)) / scale)
        bd = np.round(np.log(np.maximum(damping, _DAMPING_FLOOR)) / scale)
    return np.column_stack([bi, bd]).astype(np.int64)


def bin_values(bins: np.ndarray) -> tuple[float, float]:
    """(I*, damping) at the centre of one bin index pair."""
    return BIN_RATIO ** float(bins[0]), BIN_RATIO ** float(bins[1])


def loop_response(residual: np.ndarray, dt: float, periodic: bool, inertia: float, damping: float,
                  stiffness: float) -> tuple[np.ndarray, np.ndarray]:
    """(e, e') of ``I* e'' + c e' + k e = k r`` for one leg's residual r [rad] sampled at ``dt`` [s].

    ``stiffness`` is k = kp + K [N m/rad]. Periodic: the steady periodic solution (spectral); else
    e(0) = r(0), e'(0) = 0 and r held over each step at its mean there (exact zero-order-hold
    response of the step means; step 3 interpolates theta_c linearly).
    """
    e, de = loop_responses(residual, dt, periodic, [(inertia, damping)], stiffness)
    return e[0], de[0]


def loop_responses(residual: np.ndarray, dt: float, periodic: bool, loops: Sequence[tuple[float, float]],
                   stiffness: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`loop_response` for many loops (I* [kg m^2], c [N m s/rad]) at once: (e, e'), each (m, N).

    Not periodic: one zero-order-hold filter pair per loop, all run in one pass over the samples
    (:func:`biped_ocp.filters.lfilter_many`, scipy's ``lfilter`` numbers), so that the screen's few
    hundred loop bins of a joint cost one filter pass instead of a filter call each.
    """
    if periodic:
        w = 2.0 * np.pi * np.fft.rfftfreq(residual.size, dt)
        jw = 1j * w
        if residual.size % 2 == 0:
            jw[-1] = 0.0
        base = np.fft.rfft(residual)
        out_e, out_de = np.empty((len(loops), residual.size)), np.empty((len(loops), residual.size))
        for i, (inertia, damping) in enumerate(loops):
            spectrum = base * (stiffness / (stiffness - inertia * w * w + 1j * w * damping))
            out_e[i] = np.fft.irfft(spectrum, n=residual.size)
            out_de[i] = np.fft.irfft(jw * spectrum, n=residual.size)
        return out_e, out_de
    filters = [_zoh_filters(dt, inertia, damping, stiffness) for inertia, damping in loops]
    nums = np.array([f[0] for f in filters] + [f[1] for f in filters])
    dens = np.array([f[2] for f in filters] * 2)
    # x = (e - r(0), e'), x[0] = 0; over each step the input is held at the step's mean of r - r(0)
    # (step 3 interpolates theta_c linearly between samples)
    u = residual - residual[0]
    u = np.append(0.5 * (u[:-1] + u[1:]), u[-1])
    both = lfilter_many(nums, dens, u)
    return both[: len(loops)] + residual[0], both[len(loops):]


def _zoh_filters(dt: float, inertia: float, damping: float, stiffness: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numerators of e and e' and the common denominator (in z^-1) of the zero-order-hold
    discretization of ``I* e'' + c e' + k e = k u``, in closed form (a 2 x 2 matrix exponential by
    its eigenvalues; ``scipy.signal.cont2discrete`` gives the same, 100x slower for stiff loops)."""
    a, b = stiffness / inertia, damping / inertia  # A = [[0, 1], [-a, -b]], B = [0, a]
    half = -0.5 * b
    root = np.sqrt(complex(0.25 * b * b - a))
    l1, l2 = half + root, half - root
    e1, e2 = np.exp(l1 * dt), np.exp(l2 * dt)
    c0 = 0.5 * (e1 + e2)  # e^{half dt} cosh(root dt)
    s0 = (e1 - e2) / (2.0 * root) if abs(root * dt) > 1e-8 else dt * np.exp(half * dt)  # e^{half dt} sinh/root
    # e^{A dt} = e^{half dt} (cosh I + sinh/root (A - half I)), A - half I = [[-half, 1], [-a, -b - half]]
    ad = np.real(np.array([[c0 - half * s0, s0], [-a * s0, c0 + (-b - half) * s0]]))
    # B_d = A^{-1} (A_d - I) B with A^{-1} = [[-b, -1], [a, 0]] / a
    col = (ad - np.eye(2)) @ np.array([0.0, a])
    bd = np.array([-b * col[0] - col[1], a * col[0]]) / a
    (p, q), (r, t) = ad
    den = np.array([1.0, -(p + t), p * t - q * r])
    num_e = np.array([0.0, bd[0], -t * bd[0] + q * bd[1]])
    num_de = np.array([0.0, bd[1], r * bd[0] - p * bd[1]])
    return num_e, num_de, den


def loop_rows(residual_all: np.ndarray, tau_all: np.ndarray, dtheta_all: np.ndarray, ddtheta_all: np.ndarray,
              legs: int, dt: float, periodic: bool, inertia: float, damping: float, kp: float, kd: float,
              stiffness: float, transmission_damping: float = 0.0,
              deviation_all: np.ndarray | None = None,
              responses: Sequence[tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
    """The three basis rows (:data:`LOOP_ROWS`, shape (3, L N)) of one loop-parameter bin.

    The load rows are tau + tau_pd with tau_pd = kp (r - e) - kd e' [N m], split by the direction
    of the motor's power as step 3 switches its gearhead efficiency law (on the sign of its torque
    command times the measured motor speed, :meth:`biped_ocp.model.plant.Plant.inverse_motor`):
    driving where (I* ddtheta_c + d* dtheta_c + tau + tau_pd)(dtheta_c + e') >= 0 or the motor is
    still (below :data:`~biped_ocp.sizing.options.SPEED_FLOOR`), with I* and d* = damping - kd - d_e
    of the bin; the third row is e' [rad/s]; every leg in turn. ``deviation_all``: the joint's
    deviation dq from its demanded path [rad]; the loop is then driven by (kp + K) r + K dq (the
    spring torque the deviation adds). ``responses``: the loop's (e, e') per leg, computed already
    (:func:`loop_responses` on :func:`loop_drives`).
    """
    n = residual_all.size // legs
    rows = np.empty((3, residual_all.size))
    d_star = max(damping - kd - transmission_damping, 0.0)
    drives = loop_drives(residual_all, legs, kp, stiffness, deviation_all) if responses is None else None
    for k in range(legs):
        part = slice(k * n, (k + 1) * n)
        r = residual_all[part]
        if responses is None:
            e, de = loop_response(drives[k], dt, periodic, inertia, damping, kp + stiffness)
        else:
            e, de = responses[k]
        load = tau_all[part] + kp * (r - e) - kd * de
        speed = dtheta_all[part] + de
        command = inertia * ddtheta_all[part] + d_star * dtheta_all[part] + load
        driving = (command * speed >= 0.0) | (np.abs(speed) < SPEED_FLOOR)
        rows[0, part] = np.where(driving, load, 0.0)
        rows[1, part] = np.where(driving, 0.0, load)
        rows[2, part] = de
    return rows


def loop_drives(residual_all: np.ndarray, legs: int, kp: float, stiffness: float,
                deviation_all: np.ndarray | None = None) -> list[np.ndarray]:
    """What drives the motor loop of each leg [rad]: the residual r, plus K / (kp + K) dq with the
    joint's deviation dq (see :func:`loop_rows`)."""
    n = residual_all.size // legs
    out = []
    for k in range(legs):
        part = slice(k * n, (k + 1) * n)
        r = residual_all[part]
        out.append(r if deviation_all is None else r + stiffness / (kp + stiffness) * deviation_all[part])
    return out
