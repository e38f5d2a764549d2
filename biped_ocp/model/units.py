"""Problem actuator settings -> :class:`ActuationUnit` (explicit parameters or catalog keys)."""

from __future__ import annotations

import math
from pathlib import Path

from biped_ocp.model.actuator import ActuationUnit, DCMotor, ElasticTransmission, Gearhead
from biped_ocp.spec.problem import GearheadParameters, JointActuator, MotorParameters


def _nan_to_none(x) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def motor_from_parameters(p: MotorParameters) -> DCMotor:
    """DC motor from explicit problem-file parameters."""
    return DCMotor(torque_constant=p.torque_constant_nm_per_a, back_emf_constant=p.back_emf_constant_v_s_per_rad,
                   resistance=p.resistance_ohm, rotor_inertia=p.rotor_inertia_kg_m2, inductance=p.inductance_h,
                   viscous_damping=p.viscous_damping_nm_s_per_rad, name=p.name, nominal_current=p.nominal_current_a,
                   max_speed=None if p.max_speed_rpm is None else p.max_speed_rpm * math.pi / 30.0, mass=p.mass_kg)


def gearhead_from_parameters(p: GearheadParameters) -> Gearhead:
    """Gearhead from explicit problem-file parameters."""
    return Gearhead(ratio=p.ratio, inertia=p.inertia_kg_m2, viscous_damping=p.viscous_damping_nm_s_per_rad,
                    efficiency=p.efficiency, name=p.name, backdrive_efficiency=p.backdrive_efficiency, mass=p.mass_kg)


def motor_from_catalog(record) -> DCMotor:
    """DC motor from a :class:`biped_ocp.catalog.Motor` record."""
    damping = _nan_to_none(getattr(record, "viscous_damping", None)) or 0.0
    inductance = _nan_to_none(getattr(record, "inductance", None)) or 0.0
    return DCMotor(torque_constant=record.torque_constant, back_emf_constant=record.back_emf_constant,
                   resistance=record.resistance, rotor_inertia=record.rotor_inertia, inductance=inductance,
                   viscous_damping=damping, name=f"{record.name} ({record.order_number})".strip(),
                   nominal_current=_nan_to_none(record.nominal_current), max_speed=_nan_to_none(record.max_speed),
                   mass=_nan_to_none(record.mass))


def gearhead_from_catalog(record) -> Gearhead:
    """Gearhead from a :class:`biped_ocp.catalog.Gearhead` record."""
    damping = _nan_to_none(getattr(record, "viscous_damping", None)) or 0.0
    eff = _nan_to_none(record.efficiency) or 1.0
    inertia = _nan_to_none(record.inertia) or 0.0
    return Gearhead(ratio=record.ratio, inertia=inertia, viscous_damping=damping, efficiency=eff,
                    backdrive_efficiency=_nan_to_none(getattr(record, "backdrive_efficiency", None)),
                    name=f"{record.name} ({record.order_number})".strip() if hasattr(record, "name") else record.key,
                    mass=_nan_to_none(record.mass))


def resolve_units(act: JointActuator, catalog_path: Path | None = None) -> ActuationUnit:
    """Build the actuation unit of one joint group.

    Parameters
    ----------
    act : JointActuator
        Problem settings of the group.
    catalog_path : Path, optional
        User catalog; default the shipped maxon catalog.

    Raises
    ------
    biped_ocp.errors.CatalogError
        Unknown motor or gearhead key, or a gearhead that does not fit the motor.
    """
    motor_rec = gear_rec = None
    if isinstance(act.motor, str) or isinstance(act.gearhead, str):
        from biped_ocp.catalog import load_catalog

        catalog = load_catalog(catalog_path)
        if isinstance(act.motor, str):
            motor_rec = catalog.motor(act.motor)
        if isinstance(act.gearhead, str):
            gear_rec = catalog.gearhead(act.gearhead)
        if motor_rec is not None and gear_rec is not None and not catalog.fits(motor_rec, gear_rec):
            from biped_ocp.errors import CatalogError

            raise CatalogError(f"gearhead {act.gearhead!r} does not fit motor {act.motor!r} according to the "
                               f"catalog's compatibility list; allowed: one of the motor's compatible gearheads "
                               f"(see `biped-ocp catalog show {act.motor}`)")
    motor = motor_from_catalog(motor_rec) if motor_rec is not None else motor_from_parameters(act.motor)
    gear = gearhead_from_catalog(gear_rec) if gear_rec is not None else gearhead_from_parameters(act.gearhead)
    trans = ElasticTransmission(lever_ratio=act.lever_ratio, stiffness=act.stiffness_nm_per_rad,
                                damping=act.damping_nm_s_per_rad, kind=act.sea, pull_direction=act.pull_direction)
    return ActuationUnit(motor=motor, gearhead=gear, transmission=trans)
