"""The elastic biped: robot tree + actuation units + ground contact, from a validated problem.

One adapter (:class:`BipedModel`) hands out named, cached CasADi functions; state and input layouts
are named slices (:class:`Layout`), never magic indices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from biped_ocp.model.actuator import EFFICIENCY_SWITCH_POWER_W, ActuationUnit, BiarticularSpring, MonoarticularSpring
from biped_ocp.model.cache import BuildCache
from biped_ocp.model.contact import HuntCrossleyContact
from biped_ocp.model.mounts import unit_masses
from biped_ocp.model.rigid_body import CasadiDynamics
from biped_ocp.model.robot import RobotModel, build_robot_model
from biped_ocp.model.units import resolve_units
from biped_ocp.spec.urdf_reduce import expand_user

if TYPE_CHECKING:  # pragma: no cover
    from biped_ocp.catalog.drivers import DriverLimits
    from biped_ocp.model.plant import Plant
    from biped_ocp.spec.problem import Problem


@dataclass(frozen=True)
class BipedModel:
    """Everything the pipeline and the OCP need to know about the machine.

    Attributes
    ----------
    robot : RobotModel
        Pinocchio model and coordinate names.
    dynamics : CasadiDynamics
        CasADi rigid-body functions.
    actuated : tuple of str
        Actuated joint names in configuration order (e.g. hip_r, knee_r, ...).
    groups : tuple of str
        Actuator group of each actuated joint.
    units : tuple of ActuationUnit
        Motor-gear-spring unit of each actuated joint.
    contact : HuntCrossleyContact
        Ground model.
    supply_voltage : float
        Voltage limit at the motor terminals [V]: the supply less the driver's PWM headroom.
    biarticular : tuple of BiarticularSpring
        Passive springs (coordinate indices).
    joints : tuple of ActuatedJoint
        The joint map: group and leg of each actuated joint.
    passive : tuple of MonoarticularSpring
        Passive monoarticular springs of the robot (coordinate indices).
    driver : DriverLimits or None
        The motor driver's limits (:func:`biped_ocp.catalog.drivers.resolve_driver`); None: the
        paper's model (full supply, no current limit).
    cache : BuildCache
        Where compiled simulators built for this model are kept (shared with other models only
        when the caller passes the same cache; keys are content hashes).
    efficiency_switch_w : float
        Width of the gearheads' efficiency switch [W] (``actuators.efficiency_switch_w``).
    efficiency_switch_varies : bool
        The width of the gearheads' efficiency switch is read from the plant parameters (a problem
        whose OCP continuation widens it in a stage); False: the model's constant, the same value,
        in the expressions (their compiled code, and so the rounding of every simulation and solve,
        then stays that of a model without the parameter).
    """

    robot: RobotModel
    dynamics: CasadiDynamics
    actuated: tuple[str, ...]
    groups: tuple[str, ...]
    units: tuple[ActuationUnit, ...]
    contact: HuntCrossleyContact
    supply_voltage: float
    biarticular: tuple[BiarticularSpring, ...] = ()
    joints: tuple["ActuatedJoint", ...] = ()
    driver: "DriverLimits | None" = None
    passive: tuple[MonoarticularSpring, ...] = ()
    cache: BuildCache = field(default_factory=BuildCache, compare=False, repr=False)
    efficiency_switch_w: float = EFFICIENCY_SWITCH_POWER_W
    efficiency_switch_varies: bool = False

    # ------------------------------------------------------------------ layout
    @property
    def nq(self) -> int:
        """Generalized coordinates (base + joints)."""
        return self.robot.nq

    @property
    def na(self) -> int:
        """Actuated joints."""
        return len(self.actuated)

    @cached_property
    def actuated_index(self) -> np.ndarray:
        """Coordinate index of each actuated joint."""
        return np.array([self.robot.q_index(n) for n in self.actuated], dtype=int)

    @cached_property
    def selection(self) -> np.ndarray:
        """(nq, na) matrix mapping actuator joint torques to generalized forces."""
        s = np.zeros((self.nq, self.na))
        s[self.actuated_index, np.arange(self.na)] = 1.0
        return s

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return self.robot.total_mass

    @property
    def weight(self) -> float:
        """Total weight [N]."""
        return self.mass * 9.81

    def vector(self, values_by_group: dict[str, float]) -> np.ndarray:
        """Per-actuated-joint vector from a per-group mapping (e.g. PD gains)."""
        return np.array([float(values_by_group[g]) for g in self.groups])

    @cached_property
    def stiffness(self) -> np.ndarray:
        """K per actuated joint [N m/rad]."""
        return np.array([u.transmission.stiffness for u in self.units])

    @cached_property
    def reflected_inertia(self) -> np.ndarray:
        """I* per actuated joint [kg m^2]."""
        return np.array([u.reflected_inertia for u in self.units])

    @cached_property
    def reflected_damping(self) -> np.ndarray:
        """d* per actuated joint [N m s/rad]."""
        return np.array([u.reflected_damping for u in self.units])

    # ------------------------------------------------------------------ expressions
    @cached_property
    def contact_points(self) -> ca.Function:
        """``p, dp, J = contact_points(q, v)`` for every contact frame."""
        return self.memo(("contact_points",), lambda: self.dynamics.points_function(self.robot.contact_frames))

    def contact_expr(self, q, v, contact: HuntCrossleyContact | None = None):
        """Contact forces (3, nc) [N] and their generalized forces (nq,) as SX.

        ``contact`` replaces the model's ground parameters (e.g. by symbols of a plant's ``p``).
        """
        contact = self.contact if contact is None else contact
        p, dp, jac = self.contact_points(q, v)
        cols = []
        for k in range(len(self.robot.contact_frames)):
            fx, fy, fz = contact.force(p[2, k], dp[0, k], dp[1, k], dp[2, k])
            cols.append(ca.vertcat(fx, fy, fz))
        forces = ca.horzcat(*cols)
        return forces, jac.T @ ca.vec(forces)

    @property
    def feet(self) -> tuple[str, ...]:
        """Foot names, sorted (the order of per-foot signals)."""
        return tuple(sorted(set(self.robot.contact_feet)))

    def per_foot(self, forces):
        """Sum contact forces (3, nc) per foot -> (3 * n_feet,) ordered (fx, fy, fz) per foot."""
        cols = []
        for foot in self.feet:
            idx = [k for k, f in enumerate(self.robot.contact_feet) if f == foot]
            cols.append(sum((forces[:, k] for k in idx), ca.SX.zeros(3)))
        return ca.vertcat(*cols)

    @cached_property
    def fingerprint(self) -> str:
        """SHA-256 (24 hex digits) of everything the model's compiled expressions are built from.

        The robot description and base axes (the Pinocchio tree, contact points, feet), the ground
        and biarticular-spring parameters, and the structure of each unit (SEA kind, pull
        direction, slack smoothing, whether its current is a state), and the units' net masses on
        their mount links (they change the links' inertias, which the expressions hold). Motor, gear
        and spring numbers are not in it otherwise: they are inputs of the compiled code. Two models
        with equal fingerprints have identical expressions.
        """
        import hashlib
        import json

        structure = [(u.transmission.kind, u.transmission.pull_direction, u.transmission.slack_smoothing,
                      u.motor.inductance > 0) for u in self.units]
        content = json.dumps([self.robot.description.model_dump_json(), list(self.robot.base_axes),
                              repr(self.contact), [repr(s) for s in self.biarticular],
                              [repr(s) for s in self.passive], list(self.actuated), structure]
                             + self._mass_key(), sort_keys=True)
        return hashlib.sha256(content.encode()).hexdigest()[:24]

    def _mass_key(self) -> list:
        """The units' net masses by joint [kg] for :attr:`fingerprint` (nothing for a robot without mounts)."""
        masses = self.robot.unit_masses
        return [[(m.joint, m.net.hex()) for m in masses]] if masses else []

    def memo(self, key, build):
        """What ``build()`` returned for ``key`` on this model or any model of the same :attr:`fingerprint`.

        Kept in :attr:`cache` under ``(fingerprint, *key)``: models built with one cache (a sizing
        run's candidate units, a sweep's designs) share simulators without rebuilding or
        re-hashing their expressions; below this level the simulators themselves are keyed by
        the hash of their serialized expressions.
        """
        return self.cache.get_or_build(("model", self.fingerprint, *key), build)

    def plant(self, control: str = "voltage") -> "Plant":
        """The elastic plant f(x, u, p) of this model (built once per control kind)."""
        from biped_ocp.model.plant import Plant

        plants = self.__dict__.setdefault("_plants", {})
        if control not in plants:
            plants[control] = Plant(self, control)
        return plants[control]

    @cached_property
    def contact_forces(self) -> ca.Function:
        """``F, tau_ext = contact_forces(q, v)``."""
        q, v = ca.SX.sym("q", self.nq), ca.SX.sym("v", self.nq)
        f, tau = self.contact_expr(q, v)
        return ca.Function("contact_forces", [q, v], [f, tau], ["q", "v"], ["F", "tau_ext"])

    @cached_property
    def skeleton(self) -> tuple[ca.Function, tuple[str, ...], tuple[tuple[int, int], ...]]:
        """Points of a stick figure: every joint origin, the trunk top and the contact points.

        Returns
        -------
        function : casadi.Function
            ``P = f(q)`` with P of shape (3, n_points) [m].
        names : tuple of str
            Point names.
        edges : tuple of (int, int)
            Point index pairs to draw as lines.
        """
        return self.memo(("skeleton",), self._build_skeleton)

    def _build_skeleton(self) -> tuple[ca.Function, tuple[str, ...], tuple[tuple[int, int], ...]]:
        """Build :attr:`skeleton` (once per model fingerprint and cache)."""
        model = self.robot.model
        q = ca.SX.sym("q", self.nq)
        rots, poss = self.dynamics._world_poses(q)
        names, pts, edges = [], [], []
        index_of_joint = {}
        for i in range(1, model.njoints):
            if model.names[i].startswith("base_"):
                continue
            index_of_joint[i] = len(pts)
            names.append(model.names[i])
            pts.append(poss[i])
        base_joint = self.n_base  # joint id carrying the trunk (0 for a fixed base)
        base_pos = poss[base_joint]
        names.append("base")
        pts.append(base_pos)
        base_idx = len(pts) - 1
        trunk = next(link for link in self.robot.description.links if link.name == self.robot.description.base_link)
        height = 2.0 * trunk.shape.center_m[2]
        names.append("trunk_top")
        pts.append(base_pos + rots[base_joint] @ ca.DM([0.0, 0.0, height]))
        edges.append((base_idx, len(pts) - 1))
        for i, k in index_of_joint.items():
            parent = int(model.parents[i])
            edges.append((index_of_joint.get(parent, base_idx), k))
        for frame in self.robot.contact_frames:
            names.append(frame)
            pts.append(self.dynamics.frame_position_expr(q, frame))
            jid = int(model.frames[model.getFrameId(frame)].parentJoint)
            edges.append((index_of_joint.get(jid, base_idx), len(pts) - 1))
        feet = {}
        for frame, foot in zip(self.robot.contact_frames, self.robot.contact_feet):
            feet.setdefault(foot, []).append(names.index(frame))
        for idx in feet.values():
            edges.extend((idx[k], idx[k + 1]) for k in range(len(idx) - 1))
        fun = ca.Function("skeleton", [q], [ca.horzcat(*pts)], ["q"], ["points"])
        return fun, tuple(names), tuple(edges)

    def passive_expr(self, q, stiffness=None, mono_stiffness=None):
        """Generalized forces of the passive biarticular and monoarticular springs (nq,) as SX.

        ``stiffness`` [N/m] per biarticular spring and ``mono_stiffness`` [N m/rad] per
        monoarticular one replace the model's values (e.g. symbols of a plant's ``p``).
        """
        tau = ca.SX.zeros(self.nq)
        for k, m in enumerate(self.passive):
            if mono_stiffness is not None:
                m = replace(m, stiffness=mono_stiffness[k])
            tau[m.joint] += m.torque(q[m.joint])
        for k, s in enumerate(self.biarticular):
            if stiffness is not None:
                s = replace(s, stiffness=stiffness[k])
            ta, tb = s.torques(q[s.joints[0]], q[s.joints[1]])
            tau[s.joints[0]] += ta
            tau[s.joints[1]] += tb
        return tau

    def spring_torque_expr(self, theta, q_act, dtheta, dq_act):
        """SEA joint torques (na,) for reflected motor angles and joint angles, as SX."""
        return ca.vertcat(*[u.transmission.torque(theta[i], q_act[i], dtheta[i], dq_act[i])
                            for i, u in enumerate(self.units)])

    # ------------------------------------------------------------------ initial state
    def standing_height(self, q_joints: np.ndarray, clearance: float | None) -> float:
        """Base height [m] putting the lowest contact point at ``clearance`` above the ground.

        ``None`` places it at the static penetration of the robot's weight shared by the points
        within 1 mm of the lowest one.
        """
        q = np.zeros(self.nq)
        q[self.n_base:] = q_joints
        zi = self.robot.base_axes.index("z") if "z" in self.robot.base_axes else None
        if zi is None:
            return 0.0
        p, _, _ = self.contact_points(q, np.zeros(self.nq))
        z = np.array(p)[2]
        lowest = float(z.min())
        if clearance is None:
            n_touch = int(np.sum(z < lowest + 1e-3))
            clearance = -self.contact.static_penetration(self.weight / max(n_touch, 1))
        return clearance - lowest

    @property
    def n_base(self) -> int:
        """Base coordinates."""
        return self.robot.n_base

    # ------------------------------------------------------------------ summary
    def _mass_lines(self) -> list[str]:
        """The mounted units' masses and the links' masses with them (nothing for a robot without mounts)."""
        r = self.robot
        if not r.unit_masses:
            return []
        added = r.added_mass
        file_total = r.description.total_mass_kg
        lines = [f"  {m.describe()}" for m in r.unit_masses]
        lines.append("  links with the units' net masses: " + ", ".join(
            f"{name} {r.link_mass(name):.4g} kg ({dm:+.4g})" for name, dm in added.items())
            + f"; robot {self.mass:.4g} kg ({self.mass - file_total:+.4g} kg on the robot file's {file_total:.4g})")
        return lines

    def summary(self) -> str:
        """Human-readable description: DoF, masses, actuators with reflected inertia and limits.

        For a robot with actuator mounts, one line per mounted unit (its mass, the included mass and
        what it adds, or "mass not known: the link masses' own"), then each mount link's mass with its
        units' net masses and the robot's total against the robot file's.
        """
        r = self.robot
        lines = [f"robot {r.description.name}: {self.nq} DoF ({', '.join(r.coordinate_names)})",
                 f"  total mass {self.mass:.3f} kg; links{' in the robot file' if r.unit_masses else ''}: " + ", ".join(
                     f"{link.name} {link.mass_kg:g} kg" for link in r.description.links)]
        lines += self._mass_lines()
        lines += [
                 f"  contact points: {', '.join(r.contact_frames)}",
                 f"  contact: Hunt-Crossley k={self.contact.stiffness:.3g} N/m^{self.contact.exponent:g}, "
                 f"c={self.contact.damping:g} s/m, mu={self.contact.friction_coefficient:g}",
                 f"  supply voltage {self.supply_voltage:g} V"
                 + (f"; driver {self.driver.describe()}" if self.driver is not None else "")]
        lines += [f"  imported: {statement}" for statement in r.description.reduction]
        lo, hi = r.lower_limits, r.upper_limits
        for i, name in enumerate(self.actuated):
            u = self.units[i]
            k = self.actuated_index[i]
            m = u.motor
            w_nl = m.no_load_speed(self.supply_voltage) / u.total_ratio
            lines.append(
                f"  {name:8s} range [{math.degrees(lo[k]):.0f}, {math.degrees(hi[k]):.0f}] deg | {m.name} + "
                f"{u.gearhead.name}, n_g={u.gearhead.ratio:.4g}, n_p={u.transmission.lever_ratio:g}, "
                f"z={u.total_ratio:.4g} | {u.transmission.kind} SEA K={u.transmission.stiffness:g} N m/rad | "
                f"I*={u.reflected_inertia:.4g} kg m^2, d*={u.reflected_damping:.3g} N m s/rad | "
                f"joint no-load speed {w_nl * 30 / math.pi:.1f} rpm, stall torque "
                f"{u.reflected_torque(m.stall_torque(self.supply_voltage)):.1f} N m")
        for s in self.biarticular:
            lines.append(f"  biarticular {s.name}: k={s.stiffness:g} N/m, arms {s.lever_arms} m")
        for m in self.passive:
            lines.append(f"  passive spring {m.name} at {r.coordinate_names[m.joint]}: K={m.stiffness:g} N m/rad, "
                         f"rest {math.degrees(m.rest_angle):g} deg, acts {m.acts}")
        return "\n".join(lines)


@dataclass(frozen=True)
class ActuatedJoint:
    """One entry of the joint map: where an actuated joint sits in the robot.

    Attributes
    ----------
    name : str
        Joint name (a coordinate of the model).
    group : str
        Actuator group (problem ``actuators.joints`` key: units, gains and references are per group).
    leg : str or None
        The foot (contact ``foot`` label) whose contact points lie below this joint in the tree,
        None for a joint above no foot.
    """

    name: str
    group: str
    leg: str | None


def joint_map(description, actuated: tuple[str, ...]) -> tuple[ActuatedJoint, ...]:
    """The joint map of a robot description, read from its tree (no name-suffix parsing).

    Parameters
    ----------
    description : RobotDescription
        Links, joints (with ``group``) and contact points (with ``foot``).
    actuated : tuple of str
        Actuated joint names in configuration order.
    """
    child_of = {j.name: j.child for j in description.joints}
    group_of = {j.name: j.group for j in description.joints}
    children: dict[str, list[str]] = {}
    for j in description.joints:
        children.setdefault(j.parent, []).append(j.child)

    def below(link: str) -> set[str]:
        out, stack = set(), [link]
        while stack:
            cur = stack.pop()
            if cur in out:
                continue
            out.add(cur)
            stack.extend(children.get(cur, ()))
        return out

    entries = []
    for name in actuated:
        links = below(child_of[name])
        feet = sorted({c.foot for c in description.contacts if c.link in links and c.foot})
        entries.append(ActuatedJoint(name=name, group=group_of[name], leg=feet[0] if len(feet) == 1 else None))
    return tuple(entries)


def build_biped(problem: "Problem", base_dir: str | Path, *, cache: BuildCache | None = None) -> BipedModel:
    """Build the biped model of a validated problem.

    The links carry the net masses of the problem's units where the robot file mounts them
    (:mod:`biped_ocp.model.mounts`): each mounted unit of known mass adds its mass less the
    included mass at its mount; with the units the link masses hold, the model is the file's.

    Parameters
    ----------
    problem : Problem
        The validated problem.
    base_dir : path
        Directory relative paths of the problem (user catalog) resolve against.
    cache : BuildCache, optional
        Where compiled simulators are kept; pass the same cache to models that should share them.
    """
    p = problem
    base = Path(base_dir)
    catalog = None
    if p.actuators.catalog:
        cat = expand_user(p.actuators.catalog)
        catalog = cat if cat.is_absolute() else base / cat
    by_group = {g: resolve_units(a, catalog) for g, a in p.actuators.joints.items()}
    if p.actuators.inductance == "neglected":
        by_group = {g: replace(u, motor=replace(u.motor, inductance=0.0)) for g, u in by_group.items()}
    by_joint = {j.name: by_group[j.group] for j in p.robot.joints if j.group in by_group}
    robot = build_robot_model(p.robot, p.motion.base_axes, unit_masses(p.robot, by_joint))
    group_of = {j.name: j.group for j in p.robot.joints}
    actuated = tuple(n for n in robot.joint_names if group_of.get(n))
    jmap = joint_map(p.robot, actuated)
    groups = tuple(e.group for e in jmap)
    units = tuple(by_group[g] for g in groups)
    c = p.contact
    contact = HuntCrossleyContact(stiffness=c.stiffness_n_per_m_pow, exponent=c.exponent, damping=c.damping_s_per_m,
                                  friction_coefficient=c.friction_coefficient,
                                  friction_velocity=c.friction_velocity_m_per_s, smoothing=c.smoothing_m)
    springs = []
    legs = sorted({e.leg for e in jmap if e.leg is not None})
    for s in p.actuators.biarticular:
        for leg in legs:
            try:
                ia, ib = (next(robot.q_index(e.name) for e in jmap if e.group == g and e.leg == leg)
                          for g in s.joints)
            except StopIteration:
                continue
            springs.append(BiarticularSpring(name=f"{s.name}_{leg}", joints=(ia, ib), lever_arms=s.lever_arms_m,
                                             rest_angles=tuple(math.radians(a) for a in s.rest_angles_deg),
                                             stiffness=s.stiffness_n_per_m, one_sided=s.one_sided))
    driver = None
    if p.actuators.driver is not None:
        from biped_ocp.catalog.drivers import resolve_driver

        driver = resolve_driver(p.actuators.driver, p.actuators.supply_voltage_v)
    supply = driver.max_output_voltage if driver is not None else p.actuators.supply_voltage_v
    passive = tuple(MonoarticularSpring(name=sp.name, joint=robot.q_index(sp.joint), stiffness=sp.stiffness_nm_per_rad,
                                        rest_angle=math.radians(sp.rest_angle_deg), acts=sp.acts)
                    for sp in p.robot.passive_springs)
    return BipedModel(robot=robot, dynamics=CasadiDynamics(robot.model), actuated=actuated, groups=groups,
                      units=units, contact=contact, supply_voltage=supply, biarticular=tuple(springs), joints=jmap,
                      driver=driver, passive=passive, cache=cache if cache is not None else BuildCache(),
                      efficiency_switch_w=p.actuators.efficiency_switch_w,
                      efficiency_switch_varies=p.ocp is not None and any(
                          st.efficiency_switch_w is not None for st in p.ocp.continuation))
