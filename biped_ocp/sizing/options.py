"""Settings, names of the checks and errors of the sizing screen."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from biped_ocp.errors import UserError
from biped_ocp.limits.definitions import MANDATORY as LIMITS_MANDATORY
from biped_ocp.limits.thermal import COPPER_ALPHA  # noqa: F401 - the temperature coefficient of copper [1/K]

EfficiencyModel = Literal["plant", "none"]
Objective = Literal["mass", "energy", "margin"]
FilterMethod = Literal["butterworth", "savgol"]

#: Names of the checks, in the order of the utilization columns: the limits of
#: :mod:`biped_ocp.limits` the screen predicts (same names and formulas).
CHECKS: tuple[str, ...] = (
    "supply_voltage",
    "peak_current",
    "driver_peak_current",
    "rms_torque",
    "winding_temperature",
    "motor_speed",
    "gearhead_input_speed",
    "gearhead_peak_torque",
    "gearhead_rms_torque",
    "driver_continuous_current",
)
#: A feasible candidate has data for at least one check of each of these groups (as every verdict).
MANDATORY_GROUPS: tuple[tuple[str, ...], ...] = LIMITS_MANDATORY
#: The thermal group of :data:`MANDATORY_GROUPS`.
THERMAL_CHECKS: tuple[str, ...] = ("rms_torque", "winding_temperature")
#: Joint-level basis signals; every motor-side signal is a linear combination of them.
BASIS: tuple[str, ...] = ("ddtheta_c", "dtheta_c", "tau_driving", "tau_driven", "sign_omega")
#: Reserve on the screen's predicted peak voltage (fraction of it) used by ``biped-ocp size`` unless
#: the problem sets ``sizing.voltage_reserve``. Measured by ``python -m benchmarks.study_demand_sources
#: --units 21`` (stiff demands with the step-3 controller's rows and the joints' step-3 deviation,
#: the default ``sizing.joint_deviation``; 42 units, errors against step 3 with the limits lifted):
#: the smallest reserve that keeps every near-feasible unit-joint of the running motion (36; units
#: whose step-3 voltage utilization is <= 2 on every joint) at most 5 % of the supply optimistic is
#: 0.008; validated on the held-out hopping motion (36 unit-joints): worst -0.008. The other way
#: round (0.000 from hopping) leaves one running unit-joint at -0.057, so the larger one, rounded up
#: to 1 %, is the default (worst near-feasible error -0.048). Without the deviation term the same
#: study gave 0.034. With it no unit-joint of the 126 has a screen voltage utilization <= 1 where
#: step 3 needs more than 1.05 of the supply; the 17 still optimistic beyond 5 % are all
#: screened at >= 2.9 of the supply, in units screened at >= 5.6 of it on some joint, and the
#: reserve's growth beyond the supply (:data:`VOLTAGE_RESERVE_GROWTH`) covers them.
VOLTAGE_RESERVE = 0.01
#: Growth of that reserve beyond the supply, used by ``biped-ocp size`` unless the problem sets
#: ``sizing.voltage_reserve_growth``: the voltage check uses u (1 + growth max(0, u - 1)), u =
#: (1 + reserve) peak |U| / U_supply, so it changes no utilization <= 1 and no verdict (a unit beyond
#: the supply is infeasible either way) and keeps the screened voltage an upper estimate where the
#: screen's linear model of the step-3 controller stops holding: at 3-60x the supply step 3 (limits
#: lifted) departs from the demand by 4-12 deg and needs up to 35 % more than the screen's peak (a
#: relative error that grows with the excess). Measured by the same study (machine of 2026-12-23,
#: 126 unit-joints, the reserve above applied): the smallest growth that keeps every unit-joint of
#: the running motion at most 5 % of the supply optimistic is 0.039, validated on the held-out hopping
#: motion: 0 of 63 beyond, worst -0.011; calibrated on hopping it would be 0.014 and leave 4 running
#: unit-joints beyond (worst -1.67), so the larger one, rounded up, is the default. It makes the
#: screened voltage of a unit at 2 / 10 / 60x the supply 1.04 / 1.36 / 3.3x the bare estimate.
VOLTAGE_RESERVE_GROWTH = 0.04


def voltage_utilization(peak_voltage, supply_voltage: float, reserve: float, growth: float):
    """The voltage check's utilization of a peak |U| [V] against the supply [V]: u = peak (1 +
    ``reserve``) / supply, then u (1 + ``growth`` max(0, u - 1)) (unchanged up to the supply).
    Works on floats and numpy arrays; the screen and the study that calibrates reserve and growth
    (benchmarks/study_demand_sources.py) both use it."""
    u = peak_voltage * (1.0 + reserve) / supply_voltage
    if growth:
        u = u * (1.0 + growth * np.maximum(u - 1.0, 0.0))
    return u
#: Joint-side speeds below this [rad/s] count as standing still (direction of power flow and the
#: sign of the no-load friction are then taken as "driving" and 0; filter round-off is ~1e-15).
SPEED_FLOOR = 1e-9


class SizingError(UserError, ValueError):
    """Sizing input that cannot be used (options, lever-ratio grid); the CLI prints it and exits 2."""


class DemandError(SizingError):
    """A joint demand that cannot be screened (shapes, non-finite values, bad period)."""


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
    continuous_current_limit : float, optional
        Continuous current rating of the motor driver [A], compared with the RMS current (check
        ``driver_continuous_current``; skipped when None).
    current_limit : float, optional
        Peak current limit of the motor driver [A] (check ``driver_peak_current``; skipped when
        None); the motor's own peak is its catalog stall current (check ``peak_current``).
    ambient_temperature : float
        Ambient temperature [C].
    default_max_winding_temperature : float
        Max. winding temperature [C] where the catalog lacks it (MGDB rows): 125 C, the lowest value
        maxon gives for these families.
    efficiency_model : {"plant", "none"}
        How the gearhead efficiency enters: ``plant`` (default), the plant's direction-dependent law
        (:func:`biped_ocp.model.actuator.efficiency_factor`: the motor needs 1/eta times the
        lossless torque while it drives the load and eta_back times it while the load drives it
        back, eta_back = the catalog's ``backdrive_efficiency``, default eta), switched on the
        spring-side power tau dtheta_c* so the screen stays one matrix product (the plant switches
        on the motor's power, smoothed over 0.5 W); or ``none`` (no efficiency, the paper's eq. 5).
        The former ``driving`` (no loss while driven back) is gone: it disagreed with the plant and
        step 3 and made the voltage optimistic while driven back (R i then opposes k_v w).
    voltage_reserve : float
        Reserve on the predicted peak voltage, as a fraction of it: the voltage check uses
        (1 + reserve) peak |U| / U_supply. Default 0 (the bare formulas); ``biped-ocp size`` and
        :func:`biped_ocp.sizing.job.sizing_options` use the measured :data:`VOLTAGE_RESERVE` (or the
        problem's ``sizing.voltage_reserve``), which is calibrated for demands that carry their
        step-3 controller.
    voltage_reserve_growth : float
        Growth of the reserve beyond the supply [1 per unit of utilization]: the voltage check uses
        u (1 + growth max(0, u - 1)) with u the utilization above (utilizations <= 1 unchanged).
        Default 0; ``biped-ocp size`` uses the measured :data:`VOLTAGE_RESERVE_GROWTH` (or the
        problem's ``sizing.voltage_reserve_growth``).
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
    continuous_current_limit: float | None = None
    ambient_temperature: float = 25.0
    default_max_winding_temperature: float = 125.0
    efficiency_model: EfficiencyModel = "plant"
    voltage_reserve: float = 0.0
    voltage_reserve_growth: float = 0.0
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
        if self.continuous_current_limit is not None and not (self.continuous_current_limit > 0):
            raise SizingError(
                f"continuous_current_limit must be > 0 [A] or None, got {self.continuous_current_limit!r}"
            )
        if self.efficiency_model not in ("plant", "none"):
            raise SizingError(f"efficiency_model must be 'plant' or 'none', got {self.efficiency_model!r}")
        if not (math.isfinite(self.voltage_reserve) and self.voltage_reserve >= 0):
            raise SizingError(f"voltage_reserve must be a finite fraction >= 0, got {self.voltage_reserve!r}")
        if not (math.isfinite(self.voltage_reserve_growth) and self.voltage_reserve_growth >= 0):
            raise SizingError(f"voltage_reserve_growth must be finite and >= 0, got {self.voltage_reserve_growth!r}")
        if self.chunk_size < 1 or self.workers < 0:
            raise SizingError("chunk_size must be >= 1 and workers >= 0")

    @classmethod
    def paper(cls, **changes: Any) -> SizingOptions:
        """The paper's model: eqs. 1 and 5 without efficiency, friction or inductance; Table I's
        gearbox viscous damping 1e-5 N m s/rad on the motor side."""
        base = dict(
            efficiency_model="none", include_no_load_current=False, include_inductance=False, added_damping=1e-5
        )
        base.update(changes)
        return cls(**base)
