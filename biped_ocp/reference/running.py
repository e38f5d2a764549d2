"""Running from a human gait cycle (paper Sec. V-B)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from biped_ocp.paths import DATA_DIR
from biped_ocp.reference.gait import (
    _PCT_TOL,
    GAIT_PCT_COLUMN,
    GaitCycle,
    _data_error,
    load_gait_csv,
)
from biped_ocp.reference.series import (
    BIOBIPED1_JOINT_RANGES_DEG,
    ReferenceMotion,
    _design_matrix,
    _join,
    _ranges_rad,
    fit_fourier_series,
)

#: Running cycle time of the paper's human subject in s, paper Sec. V-B.
RUNNING_CYCLE_S = 0.8621
#: Default number of harmonics of the least-squares fit of the running cycle.
RUNNING_N_HARMONICS = 12
#: The shipped human running mean cycle (BMC-RIC data, CC BY 4.0; see data/gait/README.md).
DEFAULT_RUNNING_CSV = DATA_DIR / "gait" / "running_mean_cycle.csv"
# human -> robot sign of (hip_flexion, knee_flexion, ankle_dorsiflexion) -> (hip, knee, ankle)
_HUMAN_TO_ROBOT_SIGN = np.array([1.0, -1.0, 1.0])
_FIT_MAX_COND = 1e8  # largest condition number of the least-squares design matrix


def _provenance(csv_path: Path) -> str:
    meta_path = csv_path.with_name(csv_path.stem + ".meta.json")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        source = str(meta["source"])
        return f"source: {source}"
    except (OSError, ValueError, KeyError, TypeError):
        return f"no readable provenance file {meta_path.name}"


def running_reference(
    csv_path: str | Path | None = None,
    cycle_s: float = RUNNING_CYCLE_S,
    *,
    n_harmonics: int = RUNNING_N_HARMONICS,
    clip_to_range: bool = False,
    clip_width_deg: float = 1.0,
    joint_ranges_deg: Sequence[tuple[float, float]] = BIOBIPED1_JOINT_RANGES_DEG,
) -> ReferenceMotion:
    """Running from a human gait cycle (paper Sec. V-B), time-scaled to ``cycle_s``.

    Steps:

    1. :func:`load_gait_csv` reads the cycle (default: the shipped BMC-RIC mean of 46 runners
       at 2.5 m/s, :data:`DEFAULT_RUNNING_CSV`, CC BY 4.0).
    2. Human -> robot conventions: hip = +hip_flexion, knee = -knee_flexion,
       ankle = +ankle_dorsiflexion (human angles are relative to the standing calibration
       posture, in which the foot is about perpendicular to the shank, the robot's ankle zero).
    3. Least-squares Fourier fit with ``n_harmonics`` harmonics of the samples with
       gait_cycle_pct < 100 (the 100 % sample is the 0 % sample of the next stride). The
       shipped mean cycle does not close exactly (100 % minus 0 %: hip +0.23, knee flexion
       -0.90, ankle +0.63 deg), so no periodic curve follows the last percent; with the
       default 12 harmonics every sample from 0 to 98 % is reproduced within 0.2 deg (8
       harmonics, as in ``running_mean_cycle_fourier.csv``, miss the ankle by up to 0.33 deg
       inside the cycle).
    4. Time scaling: 0..100 % -> 0..cycle_s (default the paper's 0.8621 s; the data's own
       runner took 0.765 s). Right leg = the data (t = 0 at right foot strike), left leg = the
       right one half a cycle later (symmetry assumed).

    Joint ranges: the human cycle leaves BioBiped1's ranges (shipped data: hip -13.7 deg below
    -10, knee flexion 91.3 deg beyond -90, ankle 22.1 deg dorsiflexion above 20). By default the
    data are kept and the excursions reported in :attr:`ReferenceMotion.range_excursions` and
    the description. ``clip_to_range=True`` instead passes each joint through a smooth,
    strictly increasing saturation of width ``clip_width_deg`` onto its range (see
    :class:`ReferenceMotion`), which stays inside the range, leaves angles farther than a few
    widths from the limits unchanged (by < w exp(-d/w)), and raises accelerations near the
    limits.

    Parameters
    ----------
    csv_path : str or Path or None
        Gait CSV of the form described in :func:`load_gait_csv`; None = the shipped mean cycle.
    cycle_s : float
        Cycle time the 0..100 % cycle is scaled to, s.
    n_harmonics : int
        Harmonics of the least-squares fit.
    clip_to_range : bool
        Smoothly limit the reference to ``joint_ranges_deg`` (False: keep the data, report the
        excursions).
    clip_width_deg : float
        Width of the smooth saturation, deg; between 0 and a quarter of the narrowest range.
    joint_ranges_deg : sequence of 3 (lower, upper) pairs
        Joint ranges (hip, knee, ankle), deg.

    Returns
    -------
    ReferenceMotion
        With ``human_vgrf_bw`` available if the CSV has the ``vgrf_r_bw_subject1`` column.

    Raises
    ------
    ReferenceDataError
        If the CSV is missing or malformed, or too sparse for the fit.
    """
    n_harmonics, ranges = _checked_arguments(cycle_s, n_harmonics, clip_to_range, clip_width_deg, joint_ranges_deg)
    path = Path(csv_path) if csv_path is not None else DEFAULT_RUNNING_CSV
    gait = load_gait_csv(path)
    in_cycle = gait.pct < 100.0 - _PCT_TOL
    n_fit = int(np.count_nonzero(in_cycle))
    _check_fit_samples(path, gait.pct[in_cycle], n_harmonics)
    a0, a, b, max_err_in = _fit_cycle(gait, in_cycle, n_harmonics)
    ref = _robot_motion(a0, a, b, n_harmonics, cycle_s, ranges, gait)
    description = _description(path, gait, n_harmonics, n_fit, max_err_in, cycle_s, ref.vgrf_table is not None)
    return _note_ranges(ref, description, clip_to_range, clip_width_deg)


def _checked_arguments(cycle_s: float, n_harmonics: int, clip_to_range: bool, clip_width_deg: float,
                       joint_ranges_deg: Sequence[tuple[float, float]]) -> tuple[int, np.ndarray]:
    """The harmonics as an int and the joint ranges [rad], after checking the scalar arguments."""
    if not (math.isfinite(cycle_s) and cycle_s > 0.0):
        raise ValueError(f"cycle_s must be a positive number of seconds, got {cycle_s!r}")
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise ValueError(f"n_harmonics must be a positive integer, got {n_harmonics!r}")
    ranges = _ranges_rad(joint_ranges_deg)
    if clip_to_range:
        narrowest = float(np.min(np.rad2deg(ranges[:, 1] - ranges[:, 0])))
        if not (math.isfinite(clip_width_deg) and 0.0 < clip_width_deg <= 0.25 * narrowest):
            raise ValueError(
                f"clip_width_deg must be in (0, {0.25 * narrowest:g}] deg (a quarter of the narrowest "
                f"range), got {clip_width_deg!r}"
            )
    return int(n_harmonics), ranges


def _check_fit_samples(path: Path, pct_fit: np.ndarray, n_harmonics: int) -> None:
    """Refuse samples too few or too unevenly spread for an ``n_harmonics``-harmonic fit."""
    if pct_fit.size < 2 * n_harmonics + 1:
        raise _data_error(
            path,
            f"column {GAIT_PCT_COLUMN!r}",
            f"{pct_fit.size} samples below 100 % are too few for a {n_harmonics}-harmonic fit",
            f"at least {2 * n_harmonics + 1} samples, or fewer harmonics",
        )
    cond = np.linalg.cond(_design_matrix(pct_fit, n_harmonics))
    if not cond < _FIT_MAX_COND:
        raise _data_error(
            path,
            f"column {GAIT_PCT_COLUMN!r}",
            f"the samples are spread too unevenly over the cycle for a {n_harmonics}-harmonic fit "
            f"(condition number {cond:.3g})",
            "samples spread over the whole cycle without large gaps, or fewer harmonics",
        )


def _fit_cycle(gait: GaitCycle, in_cycle: np.ndarray,
               n_harmonics: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fourier fit of the human angles over the samples ``in_cycle``.

    Parameters
    ----------
    gait : GaitCycle
        The loaded cycle.
    in_cycle : ndarray of bool
        The samples below 100 %.
    n_harmonics : int
        Harmonics of the fit.

    Returns
    -------
    a0, a, b : ndarray
        Mean (3,), cosine and sine coefficients (3, n_harmonics) of the human angles, deg.
    max_err_in : ndarray
        Largest fit error per joint over the samples in the cycle, deg.
    """
    human_deg = gait.angles_deg
    a0, a, b = fit_fourier_series(gait.pct[in_cycle], human_deg[in_cycle], n_harmonics)
    design = _design_matrix(gait.pct, n_harmonics)
    fitted_deg = a0 + design[:, 1::2] @ a.T + design[:, 2::2] @ b.T
    error_deg = np.abs(fitted_deg - human_deg)
    return a0, a, b, error_deg[in_cycle].max(axis=0)


def _robot_motion(a0: np.ndarray, a: np.ndarray, b: np.ndarray, n_harmonics: int, cycle_s: float,
                  ranges: np.ndarray, gait: GaitCycle) -> ReferenceMotion:
    """Both robot legs from the human fit (left = right half a cycle later), without a description yet."""
    sign = _HUMAN_TO_ROBOT_SIGN
    k = np.arange(1, n_harmonics + 1)
    shift = (-1.0) ** k  # half a cycle later: cos/sin(k (w t + pi)) = (-1)^k cos/sin(k w t)
    mean = np.deg2rad(np.concatenate([sign * a0, sign * a0]))
    cos_r = np.deg2rad(sign[:, None] * a)
    sin_r = np.deg2rad(sign[:, None] * b)
    vgrf_table = (gait.pct / 100.0, gait.vgrf_bw) if gait.vgrf_bw is not None else None
    return ReferenceMotion(
        name="running",
        period_s=float(cycle_s),
        mean=mean,
        harmonics=k,
        cos_coeffs=np.vstack([cos_r, cos_r * shift]),
        sin_coeffs=np.vstack([sin_r, sin_r * shift]),
        description="",
        joint_ranges=ranges,
        vgrf_table=vgrf_table,
    )


def _description(path: Path, gait: GaitCycle, n_harmonics: int, n_fit: int, max_err_in: np.ndarray,
                 cycle_s: float, with_vgrf: bool) -> str:
    """The provenance and fit quality of the running reference, before any note on the joint ranges."""
    closure = gait.closure_mismatch_deg
    return (
        f"Running from the human gait cycle '{path.name}' ({_provenance(path)}); mapping hip = "
        "+hip_flexion, knee = -knee_flexion, ankle = +ankle_dorsiflexion; "
        f"{n_harmonics}-harmonic least-squares Fourier fit of the {n_fit} samples below 100 % "
        f"(max error hip/knee/ankle {_join(max_err_in, '.2f')} deg; the cycle's "
        f"100 % minus 0 % mismatch {_join(closure, '+.2f')} deg); 0..100 % time-scaled to {cycle_s:g} s; right "
        "leg from the data (t = 0 at right foot strike), left leg half a cycle later"
        + ("; human vertical GRF of one runner available." if with_vgrf else ".")
    )


def _note_ranges(ref: ReferenceMotion, description: str, clip_to_range: bool, clip_width_deg: float) -> ReferenceMotion:
    """``ref`` with its description completed by the range excursions, and smoothly limited if asked."""
    excursions = ref.range_excursions
    if not clip_to_range:
        if excursions:
            description += " Leaves the joint ranges (data kept): " + "; ".join(str(e) for e in excursions) + "."
        return dataclasses.replace(ref, description=description)
    width = math.radians(clip_width_deg)
    description += f" Smoothly limited to the joint ranges (saturation width {clip_width_deg:g} deg)"
    if excursions:
        description += "; before limiting: " + "; ".join(str(e) for e in excursions)
    return dataclasses.replace(ref, description=description + ".", soft_limit_width=width)
