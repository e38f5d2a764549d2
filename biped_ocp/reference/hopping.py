"""Synchronous two-legged hopping between two postures (paper Sec. V-A)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from biped_ocp.reference.series import (
    BIOBIPED1_JOINT_RANGES_DEG,
    ReferenceMotion,
    _join,
    _leg_vector,
    _ranges_rad,
    _rpm,
)

#: Hopping posture q1 (extended) as (hip, knee, ankle) in deg, paper Sec. V-A.
HOPPING_Q1_DEG: tuple[float, float, float] = (0.0, -10.0, -35.0)
#: Hopping posture q2 (flexed) as (hip, knee, ankle) in deg, paper Sec. V-A.
HOPPING_Q2_DEG: tuple[float, float, float] = (20.0, -50.0, 0.0)
#: Hopping cycle time in s (3.125 Hz), paper Sec. V-A.
HOPPING_CYCLE_S = 0.32
#: Default turnaround time of the hopping profile in s (4 sigma of the Gaussian smoothing).
HOPPING_TURNAROUND_S = 0.006
_HOPPING_TAIL = 1e-13  # relative size of the first neglected Gaussian factor of the hopping series
_HOPPING_MAX_HARMONICS = 1000  # refuse turnarounds so short that the series gets longer than this


def hopping_reference(
    q1_deg: Sequence[float] = HOPPING_Q1_DEG,
    q2_deg: Sequence[float] = HOPPING_Q2_DEG,
    cycle_s: float = HOPPING_CYCLE_S,
    *,
    turnaround_s: float = HOPPING_TURNAROUND_S,
    n_harmonics: int | None = None,
    start_at: Literal["q1", "q2"] = "q1",
    joint_ranges_deg: Sequence[tuple[float, float]] = BIOBIPED1_JOINT_RANGES_DEG,
) -> ReferenceMotion:
    """Synchronous two-legged hopping between the postures q1 and q2 (paper Sec. V-A).

    Profile: the triangle wave between q1 and q2 (constant joint speed, the paper's reported
    maximum speeds are range / (cycle / 2)), convolved with a periodic Gaussian kernel of standard
    deviation sigma = turnaround_s / 4, and rescaled so that q1 and q2 are reached exactly. In
    Fourier form (odd harmonics k only, omega = 2 pi / cycle_s)::

        q(t) = m + (q_start - m) * g(t) / g(0),   m = (q1 + q2) / 2,
        g(t) = sum_k (8 / (pi k)^2) exp(-(k omega sigma)^2 / 2) cos(k omega t).

    Why this shape: the Gaussian kernel is positive, so the joint velocity (a square wave
    convolved with it) passes monotonically from one plateau to the other, with no Gibbs
    overshoot; the result is C-infinity (an entire function of t); and all coefficients of g
    are positive, so the extremes are exactly g(0) and g(cycle/2) = -g(0), i.e. q_start at
    t = 0 and the other posture at t = cycle/2, to rounding (about 1e-15 rad). The series is
    truncated where the Gaussian factor falls below 1e-13, so truncation changes q, dq and ddq
    by less than about 1e-12 of their peaks.

    Because of the rescaling, the velocity plateau is range / (cycle/2) / (1 - 4 sqrt(2/pi)
    sigma / cycle) approximately: with the defaults (cycle 0.32 s, turnaround 6 ms) about
    1.5 % above the ideal triangle's 20.8 / 41.7 / 36.5 rpm, i.e. about 21.2 / 42.3 / 37.0 rpm
    for hip / knee / ankle, each of which rounds to the paper's 21 / 42 / 37 rpm. The price of
    the short turnaround is the acceleration at the reversals, 2 v_max / (sigma sqrt(2 pi)):
    about 1.2e3 / 2.4e3 / 2.1e3 rad/s^2 (hip / knee / ankle) with the defaults; a longer
    turnaround lowers it in proportion and raises the plateau speed (1 rpm is exceeded on the
    knee above about 12 ms). :meth:`ReferenceMotion.peak_rates` measures both.

    Parameters
    ----------
    q1_deg : sequence of 3 float
        Extended posture (hip, knee, ankle), deg, robot conventions.
    q2_deg : sequence of 3 float
        Flexed posture (hip, knee, ankle), deg.
    cycle_s : float
        Cycle time (q_start -> other posture -> q_start), s.
    turnaround_s : float
        Duration of each velocity reversal, s, defined as 4 sigma of the Gaussian kernel (the
        velocity passes from -95 % to +95 % of its plateau within it). 0 < turnaround_s <=
        cycle_s / 2.
    n_harmonics : int or None
        Number of odd harmonics (1, 3, ..., 2 n - 1). None: as many as needed for the 1e-13
        truncation rule above. Fewer terms give a coarser but still C-infinity profile whose
        extremes are still exactly q1 and q2.
    start_at : {"q1", "q2"}
        Posture at t = 0.
    joint_ranges_deg : sequence of 3 (lower, upper) pairs
        Joint ranges (hip, knee, ankle), deg, for :attr:`ReferenceMotion.range_excursions`.

    Returns
    -------
    ReferenceMotion
        Both legs identical; ``human_vgrf_bw`` returns None.
    """
    q1, q2, ranges = _checked_arguments(q1_deg, q2_deg, cycle_s, turnaround_s, start_at, joint_ranges_deg)
    omega = 2.0 * math.pi / cycle_s
    sigma = 0.25 * turnaround_s
    k = np.arange(1, 2 * _n_terms(omega, sigma, turnaround_s, n_harmonics), 2)
    ref = _profile(q1 if start_at == "q1" else q2, 0.5 * (q1 + q2), k, omega, sigma, cycle_s, ranges)
    description = _description(ref, q1, q2, start_at, cycle_s, turnaround_s, k.size)
    excursions = ref.range_excursions
    if excursions:
        description += " Leaves the joint ranges: " + "; ".join(str(e) for e in excursions) + "."
    return dataclasses.replace(ref, description=description)


def _checked_arguments(q1_deg: Sequence[float], q2_deg: Sequence[float], cycle_s: float, turnaround_s: float,
                       start_at: str, joint_ranges_deg: Sequence[tuple[float, float]],
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The postures q1, q2 [rad] and the joint ranges [rad], after checking every argument but the harmonics."""
    q1 = np.deg2rad(_leg_vector(q1_deg, "q1_deg"))
    q2 = np.deg2rad(_leg_vector(q2_deg, "q2_deg"))
    if not (math.isfinite(cycle_s) and cycle_s > 0.0):
        raise ValueError(f"cycle_s must be a positive number of seconds, got {cycle_s!r}")
    if not (math.isfinite(turnaround_s) and 0.0 < turnaround_s <= 0.5 * cycle_s):
        raise ValueError(f"turnaround_s must be in (0, cycle_s / 2] = (0, {0.5 * cycle_s:g}] s, got {turnaround_s!r}")
    if start_at not in ("q1", "q2"):
        raise ValueError(f"start_at must be 'q1' or 'q2', got {start_at!r}")
    return q1, q2, _ranges_rad(joint_ranges_deg)


def _n_terms(omega: float, sigma: float, turnaround_s: float, n_harmonics: int | None) -> int:
    """Number of odd harmonics: ``n_harmonics``, or (None) as many as the truncation rule needs.

    Parameters
    ----------
    omega : float
        Fundamental angular frequency, rad/s.
    sigma : float
        Standard deviation of the Gaussian kernel, s.
    turnaround_s : float
        Turnaround, s (for the message).
    n_harmonics : int or None
        The caller's choice.

    Returns
    -------
    int
        The number of odd harmonics 1, 3, ..., 2 n - 1.
    """
    if n_harmonics is None:
        k_needed = math.sqrt(2.0 * math.log(1.0 / _HOPPING_TAIL)) / (omega * sigma)
        n_terms = int(math.ceil((k_needed + 1.0) / 2.0))
        if n_terms > _HOPPING_MAX_HARMONICS:
            raise ValueError(
                f"turnaround_s = {turnaround_s:g} s needs {n_terms} harmonics (more than "
                f"{_HOPPING_MAX_HARMONICS}); use a longer turnaround or set n_harmonics"
            )
        return n_terms
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise ValueError(f"n_harmonics must be a positive integer or None, got {n_harmonics!r}")
    return int(n_harmonics)


def _profile(q_start: np.ndarray, mid: np.ndarray, k: np.ndarray, omega: float, sigma: float, cycle_s: float,
             ranges: np.ndarray) -> ReferenceMotion:
    """The smoothed triangle wave from ``q_start`` about ``mid`` [rad], both legs, without a description yet."""
    weights = 8.0 / (math.pi * k) ** 2 * np.exp(-0.5 * (k * omega * sigma) ** 2)
    g0 = float(np.sum(weights))
    half = np.concatenate([q_start - mid, q_start - mid])
    cos_coeffs = np.outer(half, weights / g0)
    return ReferenceMotion(
        name="hopping",
        period_s=float(cycle_s),
        mean=np.concatenate([mid, mid]),
        harmonics=k,
        cos_coeffs=cos_coeffs,
        sin_coeffs=np.zeros_like(cos_coeffs),
        description="",
        joint_ranges=ranges,
    )


def _description(ref: ReferenceMotion, q1: np.ndarray, q2: np.ndarray, start_at: str, cycle_s: float,
                 turnaround_s: float, n_odd: int) -> str:
    """The hopping profile's parameters and peak rates, before any note on the joint ranges."""
    dq_max, ddq_max = ref.peak_rates()
    return (
        "Hopping (computer generated, Radkhah & von Stryk 2011 Sec. V-A): both legs together "
        f"between q1 = ({_join(np.rad2deg(q1), '.3g')}) deg and q2 = ({_join(np.rad2deg(q2), '.3g')}) deg "
        f"(hip/knee/ankle), starting at {start_at}, cycle {cycle_s:g} s; profile: triangle wave "
        f"smoothed by a Gaussian kernel (turnaround {1e3 * turnaround_s:g} ms = 4 sigma), "
        f"{n_odd} odd harmonics, rescaled to reach q1 and q2 exactly; peak joint speed "
        f"{_join(_rpm(dq_max[:3]), '.1f')} rpm, peak acceleration "
        f"{_join(ddq_max[:3], '.0f')} rad/s^2 (hip/knee/ankle)."
    )
