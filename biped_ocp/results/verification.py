"""Verification results: residual statistics and the tolerance re-run."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from biped_ocp.results.trajectory import _ItemAccess

# ------------------------------------------------------------------------------------------ verification


@dataclass(frozen=True)
class ResidualStat(_ItemAccess):
    """Size of one residual along a trajectory.

    Attributes
    ----------
    max_abs : float
        max |r| [unit].
    rms : float
        RMS of r [unit].
    scale : float
        Peak magnitude of the balanced terms [unit].
    max_rel : float
        max |r| / scale [-].
    unit : str
    median_rel, p99_rel : float, optional
        Median and 99th percentile of |r| / scale (finite-difference residuals only).
    """

    max_abs: float
    rms: float
    scale: float
    max_rel: float
    unit: str = ""
    median_rel: float | None = None
    p99_rel: float | None = None


@dataclass(frozen=True)
class ConvergenceCheck(_ItemAccess):
    """The tolerance re-run: the pipeline again at tolerances / factor, and what changed.

    Attributes
    ----------
    rtol, atol : (float, float)
        Tolerances of the run and of the re-run.
    status_tight : str
        Status of the re-run.
    peak_voltage_change_v : dict of str -> float
        Change of peak |U| per joint [V].
    max_peak_voltage_change_v : float
        Largest |change| of peak |U| [V].
    peak_grf_elastic_change_bw, peak_grf_stiff_change_bw : float
        Largest |change| of a foot's peak vertical GRF [body weights].
    rms_voltage_change_v : float
        Largest |change| of a joint's RMS voltage [V].
    saturation_share_change_pct : float
        Largest |change| of a joint's share of time at the voltage limit [percentage points].
    """

    rtol: tuple[float, float]
    atol: tuple[float, float]
    status_tight: str
    peak_voltage_change_v: dict[str, float]
    max_peak_voltage_change_v: float
    peak_grf_elastic_change_bw: float
    peak_grf_stiff_change_bw: float
    rms_voltage_change_v: float
    saturation_share_change_pct: float

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ConvergenceCheck:
        """From the dict of :func:`biped_ocp.verify.convergence_check`."""
        names = {f.name for f in dataclasses.fields(cls)}
        kw = {k: v for k, v in data.items() if k in names}
        kw["rtol"], kw["atol"] = tuple(kw["rtol"]), tuple(kw["atol"])
        kw["peak_voltage_change_v"] = dict(kw["peak_voltage_change_v"])
        return cls(**kw)


@dataclass(frozen=True)
class Verification:
    """Residuals of eqs. (1)-(5) and of the rigid-body dynamics, and the tolerance re-run.

    Attributes
    ----------
    residuals : dict of str -> ResidualStat
        ``eq1`` ... ``eq5``, ``eq3_fd``, ``rigid_body_{stiff,elastic}[_fd]``.
    convergence : ConvergenceCheck, optional
        Present when the tolerance re-run was made (``biped-ocp run``).
    note : str
        How the residuals are scaled.
    """

    residuals: dict[str, ResidualStat] = field(default_factory=dict)
    convergence: ConvergenceCheck | None = None
    note: str = ""

    def __getitem__(self, key: str) -> Any:
        """Transitional dict-style access: ``v["eq1"]`` (a residual), ``v["tolerance_convergence"]``."""
        if key == "tolerance_convergence" and self.convergence is not None:
            return self.convergence
        if key == "note":
            return self.note
        return self.residuals[key]

    def __contains__(self, key: str) -> bool:
        return key in self.residuals or (key == "tolerance_convergence" and self.convergence is not None)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> Verification:
        """From the dict of :func:`biped_ocp.verify.verify_pipeline` (+ ``tolerance_convergence``)."""
        data = dict(data or {})
        names = {f.name for f in dataclasses.fields(ResidualStat)}
        residuals = {k: ResidualStat(**{kk: vv for kk, vv in v.items() if kk in names})
                     for k, v in data.items() if isinstance(v, Mapping) and "max_abs" in v}
        conv = data.get("tolerance_convergence")
        if isinstance(conv, ConvergenceCheck) or conv is None:
            convergence = conv
        else:
            convergence = ConvergenceCheck.from_dict(conv)
        return cls(residuals=residuals, convergence=convergence, note=str(data.get("note", "")))


