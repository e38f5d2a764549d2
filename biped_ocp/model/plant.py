"""The elastic biped as a plant ``xdot = f(x, u, p)``: rigid body + SEAs + DC motors + ground contact.

One set of named CasADi Functions serves every user: the pipeline's step 3 (plant + controller),
verification, the optimal-control transcriptions (the implicit residual mapped over nodes), sizing
confirmation and sweeps. Every parameter that a sizing, co-design or batch run may change is an
entry of ``p`` (named by :attr:`Plant.p`), never a constant compiled in.

States ``x`` (:attr:`Plant.x`):
    q, v         generalized coordinates and velocities (base + joints) [m, rad; m/s, rad/s]
    theta        motor angles reflected to the joint side, theta* = theta_motor / z [rad]
    dtheta       their rates [rad/s]
    current      armature currents of the units with inductance [A] (empty without)
Controls ``u`` (:attr:`Plant.u`): motor terminal voltage [V] per actuated joint, or (``control="current"``,
no inductance) the armature current [A], the voltage of eq. (1) then being an output.

Equations (paper eqs. 1-3 with the direction-dependent gearhead efficiency of
:func:`biped_ocp.model.actuator.efficiency_factor`, z = n_g n_p):
    w = z dtheta*;  i = (U - k_v w) / R  (or L di/dt = U - R i - k_v w);  tau_motor = k_t i
    tau_m* = z tau_motor e(tau_motor w);  tau_s = K (theta* - q) + d_e (dtheta* - dq)   (b-/u-SEA)
    I* ddtheta* + d* dtheta* = tau_m* - tau_s,  I* = z^2 (I_m + I_g),  d* = z^2 (d_m + d_g)
    M(q) dv + b(q, v) = S tau_s + J_c^T F_c(q, v) + tau_biarticular(q)
"""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import casadi as ca
import numpy as np

from biped_ocp.model.actuator import ActuationUnit, efficiency_factor
from biped_ocp.model.contact import HuntCrossleyContact
from biped_ocp.model.layout import Layout

if TYPE_CHECKING:  # pragma: no cover
    from biped_ocp.model.biped import BipedModel

Control = Literal["voltage", "current"]

#: Per-actuated-joint parameter blocks of ``p``: (block name, unit part, attribute, SI unit).
UNIT_PARAMETERS: tuple[tuple[str, str, str, str], ...] = (
    ("torque_constant", "motor", "torque_constant", "N m/A"),
    ("back_emf_constant", "motor", "back_emf_constant", "V s/rad"),
    ("resistance", "motor", "resistance", "ohm"),
    ("inductance", "motor", "inductance", "H"),
    ("rotor_inertia", "motor", "rotor_inertia", "kg m^2"),
    ("motor_damping", "motor", "viscous_damping", "N m s/rad"),
    ("gear_ratio", "gearhead", "ratio", "1"),
    ("gear_inertia", "gearhead", "inertia", "kg m^2"),
    ("gear_damping", "gearhead", "viscous_damping", "N m s/rad"),
    ("efficiency", "gearhead", "efficiency", "1"),
    ("backdrive_efficiency", "gearhead", "back_efficiency", "1"),
    ("lever_ratio", "transmission", "lever_ratio", "1"),
    ("stiffness", "transmission", "stiffness", "N m/rad"),
    ("transmission_damping", "transmission", "damping", "N m s/rad"),
)

#: Scalar contact parameter blocks of ``p``: (block name, HuntCrossleyContact attribute, SI unit).
CONTACT_PARAMETERS: tuple[tuple[str, str, str], ...] = (
    ("contact_stiffness", "stiffness", "N/m^n"),
    ("contact_exponent", "exponent", "1"),
    ("contact_damping", "damping", "s/m"),
    ("friction_coefficient", "friction_coefficient", "1"),
    ("friction_velocity", "friction_velocity", "m/s"),
    ("contact_smoothing", "smoothing", "m"),
    ("contact_damping_width", "damping_width", "1"),
)

#: Scalar block of ``p`` scaling the width of every smooth u-SEA cable (the model's
#: ``slack_smoothing``; an exact cable ignores it) [1], default 1: an OCP's continuation stages
#: sharpen the cables without rebuilding the NLP.
CABLE_SMOOTHING_SCALE = "cable_smoothing_scale"

#: Scalar block of ``p``: the width [W] of the smooth switch between a gearhead's motoring and
#: back-driven efficiency (:func:`~biped_ocp.model.actuator.efficiency_factor`), default the model's
#: ``actuators.efficiency_switch_w`` (``BipedModel.efficiency_switch_w``); the same value in the simulation and
#: the OCP. An OCP's continuation stages may widen it (a lossy gearhead's sharp switch makes the first
#: iterations from a rough guess diverge) and end at the model's; the plant reads it only where the
#: model says so (``BipedModel.efficiency_switch_varies``), else the constant.
EFFICIENCY_SWITCH = "efficiency_switch_power"

#: Output names of :attr:`Plant.outputs` with their SI units.
OUTPUTS: tuple[tuple[str, str], ...] = (
    ("spring_torque", "N m"), ("current", "A"), ("voltage", "V"), ("motor_speed", "rad/s"),
    ("motor_torque", "N m"), ("joint_motor_torque", "N m"), ("electrical_power", "W"),
    ("grf", "N"), ("contact_forces", "N"), ("contact_positions", "m"),
)


class Plant:
    """Named CasADi Functions of the elastic biped (explicit, implicit and outputs).

    Parameters
    ----------
    biped : BipedModel
        Structure (robot tree, SEA kinds, which motors have inductance, contact points, springs)
        and default parameter values.
    control : {"voltage", "current"}
        What ``u`` is. ``"current"`` requires motors without inductance.

    Notes
    -----
    The Functions are built on SX once per instance and accept SX, MX and DM arguments; ``.map(N)``
    evaluates them over N nodes without Python loops.
    """

    def __init__(self, biped: "BipedModel", control: Control = "voltage") -> None:
        if control not in ("voltage", "current"):
            raise ValueError(f"control must be 'voltage' or 'current', not {control!r}")
        inductive = tuple(u.motor.inductance > 0 for u in biped.units)
        if control == "current" and any(inductive):
            raise ValueError("current as the control needs motors without inductance (the current is then "
                             "algebraic); these units have inductance: "
                             + ", ".join(n for n, ind in zip(biped.actuated, inductive) if ind))
        self.biped = biped
        self.control: Control = control
        self.inductive = inductive
        names = biped.robot.coordinate_names
        act = biped.actuated
        inductive_names = tuple(n for n, ind in zip(act, inductive) if ind)
        self.x = Layout.of({"q": names, "v": names, "theta": act, "dtheta": act, "current": inductive_names},
                           q=biped.nq, v=biped.nq, theta=biped.na, dtheta=biped.na, current=len(inductive_names))
        self.u = Layout.of({control: act}, **{control: biped.na})
        springs = tuple(s.name for s in biped.biarticular)
        sizes = {name: biped.na for name, *_ in UNIT_PARAMETERS}
        sizes.update({name: 1 for name, *_ in CONTACT_PARAMETERS})
        sizes["biarticular_stiffness"] = len(springs)
        sizes["passive_stiffness"] = len(biped.passive)
        sizes[CABLE_SMOOTHING_SCALE] = 1
        sizes[EFFICIENCY_SWITCH] = 1
        members = {name: act for name, *_ in UNIT_PARAMETERS}
        members["biarticular_stiffness"] = springs
        members["passive_stiffness"] = tuple(m.name for m in biped.passive)
        self.p = Layout.of(members, **sizes)

    # ------------------------------------------------------------------ parameters
    def p_value(self, units: tuple[ActuationUnit, ...] | None = None,
                contact: HuntCrossleyContact | None = None,
                biarticular_stiffness: np.ndarray | None = None) -> np.ndarray:
        """Numeric parameter vector.

        Parameters
        ----------
        units : tuple of ActuationUnit, optional
            One per actuated joint (default: the model's).
        contact : HuntCrossleyContact, optional
            Default: the model's.
        biarticular_stiffness : ndarray, optional
            [N/m] per biarticular spring (default: the model's).
        """
        units = self.biped.units if units is None else tuple(units)
        contact = self.biped.contact if contact is None else contact
        if len(units) != self.biped.na:
            raise ValueError(f"{len(units)} units for {self.biped.na} actuated joints")
        out = np.empty(self.p.size)
        for name, part, attr, _ in UNIT_PARAMETERS:
            out[self.p[name]] = [float(getattr(getattr(u, part), attr)) for u in units]
        for name, attr, _ in CONTACT_PARAMETERS:
            out[self.p[name]] = float(getattr(contact, attr))
        k_bi = [s.stiffness for s in self.biped.biarticular] if biarticular_stiffness is None else biarticular_stiffness
        out[self.p["biarticular_stiffness"]] = np.asarray(k_bi, dtype=float)
        out[self.p["passive_stiffness"]] = [m.stiffness for m in self.biped.passive]
        out[self.p[CABLE_SMOOTHING_SCALE]] = 1.0
        out[self.p[EFFICIENCY_SWITCH]] = self.biped.efficiency_switch_w
        return out

    def symbolic_units(self, p) -> tuple[tuple[ActuationUnit, ...], HuntCrossleyContact]:
        """Copies of the model's units and contact whose numbers are the entries of ``p`` (SX).

        The structure (SEA kind, pull direction, whether a cable is smooth) is the model's; a smooth
        cable's width is the model's times ``p``'s :data:`CABLE_SMOOTHING_SCALE`.
        """
        units = []
        scale = p[self.p[CABLE_SMOOTHING_SCALE].start]
        for i, unit in enumerate(self.biped.units):
            parts = {"motor": {}, "gearhead": {}, "transmission": {}}
            for name, part, attr, _ in UNIT_PARAMETERS:
                key = "backdrive_efficiency" if attr == "back_efficiency" else attr
                parts[part][key] = p[self.p[name].start + i]
            if unit.transmission.slack_smoothing > 0:
                parts["transmission"]["slack_smoothing"] = unit.transmission.slack_smoothing * scale
            units.append(replace(unit, motor=replace(unit.motor, **parts["motor"]),
                                 gearhead=replace(unit.gearhead, **parts["gearhead"]),
                                 transmission=replace(unit.transmission, **parts["transmission"])))
        contact = replace(self.biped.contact, **{attr: p[self.p[name].start] for name, attr, _ in CONTACT_PARAMETERS})
        return tuple(units), contact

    # ------------------------------------------------------------------ expressions
    def _switch_width(self, p):
        """The gearheads' efficiency switch width [W]: ``p``'s entry where the model lets it vary, else the
        model's constant (the same number)."""
        return p[self.p[EFFICIENCY_SWITCH].start] if self.biped.efficiency_switch_varies else self.biped.efficiency_switch_w

    def _terms(self, x, u, p) -> dict:
        """All intermediate SX expressions of the plant at (x, u, p)."""
        b = self.biped
        lay = self.x
        q, v, th, dth, cur = (x[lay[k]] for k in ("q", "v", "theta", "dtheta", "current"))
        units, contact = self.symbolic_units(p)
        idx = [int(k) for k in b.actuated_index]
        k_bi = p[self.p["biarticular_stiffness"]]
        k_mono = p[self.p["passive_stiffness"]]
        switch_w = self._switch_width(p)
        voltage, current, w_m, tau_motor, tau_star, dcur = [], [], [], [], [], []
        li = 0
        for i, unit in enumerate(units):
            m = unit.motor
            w = unit.total_ratio * dth[i]
            if self.control == "current":
                ii = u[i]
                ui = m.voltage(m.torque_constant * ii, w)
            else:
                ui = u[i]
                if self.inductive[i]:
                    ii = cur[li]
                    dcur.append(m.current_rate(ui, ii, w))
                    li += 1
                else:
                    ii = m.torque_from_voltage(ui, w) / m.torque_constant
            tm = m.torque_constant * ii
            factor = efficiency_factor(tm * w, unit.gearhead.efficiency, unit.gearhead.backdrive_efficiency, switch_w)
            voltage.append(ui)
            current.append(ii)
            w_m.append(w)
            tau_motor.append(tm)
            tau_star.append(unit.total_ratio * tm * factor)
        tau_s = ca.vertcat(*[u_.transmission.torque(th[i], q[idx[i]], dth[i], v[idx[i]]) for i, u_ in enumerate(units)])
        i_star = ca.vertcat(*[u_.reflected_inertia for u_ in units])
        d_star = ca.vertcat(*[u_.reflected_damping for u_ in units])
        tau_star = ca.vertcat(*tau_star)
        forces, tau_ext = b.contact_expr(q, v, contact)
        generalized = ca.DM(b.selection) @ tau_s + tau_ext + b.passive_expr(q, k_bi, k_mono)
        voltage, current = ca.vertcat(*voltage), ca.vertcat(*current)
        positions, _, _ = b.contact_points(q, v)
        return {"q": q, "v": v, "theta": th, "dtheta": dth, "cur": cur, "units": units,
                "voltage": voltage, "current": current, "motor_speed": ca.vertcat(*w_m),
                "motor_torque": ca.vertcat(*tau_motor), "joint_motor_torque": tau_star, "spring_torque": tau_s,
                "i_star": i_star, "d_star": d_star, "current_rate": ca.vertcat(*dcur), "forces": forces,
                "generalized": generalized, "electrical_power": voltage * current,
                "grf": b.per_foot(forces), "contact_forces": ca.vec(forces), "contact_positions": ca.vec(positions)}

    def _symbols(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        return ca.SX.sym("x", self.x.size), ca.SX.sym("u", self.u.size), ca.SX.sym("p", self.p.size)

    @cached_property
    def f(self) -> ca.Function:
        """``xdot = f(x, u, p)``: explicit dynamics (mass matrix by an unrolled LDL^T solve)."""
        x, u, p = self._symbols()
        t = self._terms(x, u, p)
        a = self.biped.dynamics.forward_dynamics_expr(t["q"], t["v"], t["generalized"])
        ddth = (t["joint_motor_torque"] - t["spring_torque"] - t["d_star"] * t["dtheta"]) / t["i_star"]
        xdot = ca.vertcat(t["v"], a, t["dtheta"], ddth, t["current_rate"])
        return ca.Function("plant_f", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])

    @cached_property
    def residual(self) -> ca.Function:
        """``r = residual(x, xdot, u, p)``, zero exactly on the dynamics (no mass-matrix solve).

        Blocks (sizes of x's blocks): dq - v [m/s, rad/s]; RNEA(q, v, dv) - generalized forces
        [N, N m]; dtheta*_dot - dtheta* [rad/s]; I* ddtheta* + d* dtheta* + tau_s - tau_m* [N m];
        L di/dt - (U - R i - k_v w) [V].
        """
        x, u, p = self._symbols()
        xd = ca.SX.sym("xdot", self.x.size)
        t = self._terms(x, u, p)
        lay = self.x
        dq, dv, dth_, ddth, di = (xd[lay[k]] for k in ("q", "v", "theta", "dtheta", "current"))
        rigid = self.biped.dynamics.rnea_expr(t["q"], t["v"], dv) - t["generalized"]
        motor = t["i_star"] * ddth + t["d_star"] * t["dtheta"] + t["spring_torque"] - t["joint_motor_torque"]
        elec = []
        li = 0
        for i, unit in enumerate(t["units"]):
            if self.inductive[i] and self.control == "voltage":
                m = unit.motor
                ii = t["cur"][li]
                elec.append(m.inductance * di[li] - (t["voltage"][i] - m.resistance * ii
                                                     - m.back_emf_constant * t["motor_speed"][i]))
                li += 1
        r = ca.vertcat(dq - t["v"], rigid, dth_ - t["dtheta"], motor, *elec)
        return ca.Function("plant_residual", [x, xd, u, p], [r], ["x", "xdot", "u", "p"], ["r"])

    @cached_property
    def outputs(self) -> ca.Function:
        """Named outputs at (x, u, p); see :data:`OUTPUTS` for names and units."""
        x, u, p = self._symbols()
        t = self._terms(x, u, p)
        names = [n for n, _ in OUTPUTS]
        return ca.Function("plant_outputs", [x, u, p], [t[n] for n in names], ["x", "u", "p"], names)

    @cached_property
    def inverse_motor(self) -> ca.Function:
        """``voltage = inverse_motor(tau_joint, dtheta, p)``: eq. (1) inverted, steady state (L di/dt = 0).

        The voltage [V] at which each motor produces the joint-side torque ``tau_joint`` [N m] at
        the reflected speed ``dtheta`` [rad/s], with the efficiency law switched on the sign of the
        commanded power ``tau_joint * dtheta`` (the controller's model of the plant).
        """
        na = self.biped.na
        tau, dth, p = ca.SX.sym("tau_joint", na), ca.SX.sym("dtheta", na), ca.SX.sym("p", self.p.size)
        units, _ = self.symbolic_units(p)
        switch_w = self._switch_width(p)
        out = []
        for i, unit in enumerate(units):
            z = unit.total_ratio
            g = unit.gearhead
            factor = efficiency_factor(tau[i] * dth[i], g.efficiency, g.backdrive_efficiency, switch_w)
            out.append(unit.motor.voltage(tau[i] / (z * factor), z * dth[i]))
        return ca.Function("inverse_motor", [tau, dth, p], [ca.vertcat(*out)], ["tau_joint", "dtheta", "p"],
                           ["voltage"])
