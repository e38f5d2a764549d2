"""The ratings of a problem's design: its units' catalog records, driver, problem-file ratings and checks."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

from biped_ocp.catalog import Catalog, Gearhead, Motor
from biped_ocp.limits.ratings import UnitRatings, joint_ratings, robot_ratings
from biped_ocp.spec.loader import LoadedProblem
from biped_ocp.spec.problem import HoppingReference

if TYPE_CHECKING:  # pragma: no cover
    from biped_ocp.model.biped import BipedModel


def _records(loaded: LoadedProblem, catalog: Catalog | None, group: str) -> tuple[Motor | None, Gearhead | None]:
    act = loaded.problem.actuators.joints[group]
    if catalog is None:
        return None, None
    motor = catalog.motor(act.motor) if isinstance(act.motor, str) else None
    gear = catalog.gearhead(act.gearhead) if isinstance(act.gearhead, str) else None
    return motor, gear


def problem_catalog(loaded: LoadedProblem) -> Catalog | None:
    """The catalog the problem's unit keys refer to (None when every unit is given by parameters)."""
    acts = loaded.problem.actuators.joints.values()
    if not any(isinstance(a.motor, str) or isinstance(a.gearhead, str) for a in acts):
        return None
    from biped_ocp.catalog import load_catalog

    p = loaded.problem
    return load_catalog(loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)


def cycle_duration(loaded: LoadedProblem) -> float:
    """The motion's cycle [s]: a hopping reference's ``cycle_s``, else NaN (the record's duration is used)."""
    ref = loaded.problem.reference
    return float(ref.cycle_s) if isinstance(ref, HoppingReference) else math.nan


def problem_ratings(loaded: LoadedProblem, biped: "BipedModel", catalog: Catalog | None,
                    unit: tuple[Motor, Gearhead] | None = None,
                    n_p: Mapping[str, float] | None = None) -> UnitRatings:
    """Every rating of the problem's design, or of ``unit`` (motor, gearhead on every joint) at ``n_p``.

    Parameters
    ----------
    loaded : LoadedProblem
    biped : BipedModel
        The model that was simulated (its supply, driver and winding resistances).
    catalog : Catalog or None
        The catalog the problem's keys refer to (None: no catalog ratings).
    unit : (Motor, Gearhead), optional
        A catalog unit on every joint instead of the problem's.
    n_p : Mapping[str, float], optional
        Lever ratio per joint group (default the problem's).
    """
    p = loaded.problem
    acts = p.actuators.joints
    checks = p.checks.design
    limits = ((p.sizing.current_limit_a, "sizing.current_limit_a"),
              (checks.current_limit_a, "checks.design.current_limit_a"))
    resistance = {g: float(u.motor.resistance) for g, u in zip(biped.groups, biped.units)}
    joints = {}
    for group in dict.fromkeys(biped.groups):
        motor, gear = unit if unit is not None else _records(loaded, catalog, group)
        ratio = float(n_p[group]) if n_p is not None else float(acts[group].lever_ratio)
        joints[group] = joint_ratings(group, ratio, motor, gear, output_voltage=float(biped.supply_voltage),
                                      driver=biped.driver, peak_current_limits=limits,
                                      ambient_c=p.sizing.ambient_temperature_c, cycle_s=cycle_duration(loaded),
                                      simulated_resistance=resistance[group],
                                      max_spring_deflection_deg=p.actuators.ratings.max_spring_deflection_deg)
    supply = biped.driver.supply_voltage if biped.driver is not None else p.actuators.supply_voltage_v
    robot = robot_ratings(supply_voltage=float(supply), bus_capacitance_f=p.actuators.ratings.bus_capacitance_f,
                          max_bus_voltage_v=p.actuators.ratings.max_bus_voltage_v, driver=biped.driver,
                          max_rms_tracking_error_deg=checks.max_rms_tracking_error_deg,
                          max_peak_grf_bw=checks.max_peak_grf_bw, min_stances_per_foot=checks.min_stances_per_foot)
    return UnitRatings(joints=joints, robot=robot)
