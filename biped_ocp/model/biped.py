"""The elastic biped: robot tree + actuation units + ground contact, from a validated problem.

One adapter (:class:`BipedModel`) hands out named, cached CasADi functions; state and input layouts
are named slices (:class:`Layout`), never magic indices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from biped_ocp.model.actuator import ActuationUnit, BiarticularSpring
from biped_ocp.model.contact import HuntCrossleyContact
from biped_ocp.model.rigid_body import CasadiDynamics
from biped_ocp.model.robot import RobotModel, build_robot_model
from biped_ocp.model.units import resolve_units
from biped_ocp.spec.loader import LoadedProblem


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
        Voltage limit [V].
    biarticular : tuple of BiarticularSpring
        Passive springs (coordinate indices).
    """

    robot: RobotModel
    dynamics: CasadiDynamics
    actuated: tuple[str, ...]
    groups: tuple[str, ...]
    units: tuple[ActuationUnit, ...]
    contact: HuntCrossleyContact
    supply_voltage: float
    biarticular: tuple[BiarticularSpring, ...] = ()
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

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
        return self.dynamics.points_function(self.robot.contact_frames)

    def contact_expr(self, q, v):
        """Contact forces (3, nc) [N] and their generalized forces (nq,) as SX."""
        p, dp, jac = self.contact_points(q, v)
        cols = []
        for k in range(len(self.robot.contact_frames)):
            fx, fy, fz = self.contact.force(p[2, k], dp[0, k], dp[1, k], dp[2, k])
            cols.append(ca.vertcat(fx, fy, fz))
        forces = ca.horzcat(*cols)
        return forces, jac.T @ ca.vec(forces)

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

    def passive_expr(self, q):
        """Generalized forces of the passive biarticular springs (nq,) as SX."""
        tau = ca.SX.zeros(self.nq)
        for s in self.biarticular:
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
    def summary(self) -> str:
        """Human-readable description: DoF, masses, actuators with reflected inertia and limits."""
        r = self.robot
        lines = [f"robot {r.description.name}: {self.nq} DoF ({', '.join(r.coordinate_names)})",
                 f"  total mass {self.mass:.3f} kg; links: " + ", ".join(
                     f"{link.name} {link.mass_kg:g} kg" for link in r.description.links),
                 f"  contact points: {', '.join(r.contact_frames)}",
                 f"  contact: Hunt-Crossley k={self.contact.stiffness:.3g} N/m^{self.contact.exponent:g}, "
                 f"c={self.contact.damping:g} s/m, mu={self.contact.friction_coefficient:g}",
                 f"  supply voltage {self.supply_voltage:g} V"]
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
        return "\n".join(lines)


#: Compiled simulators shared by every model of the same structure (robot, base, contact, springs);
#: actuator, gain and supply values are inputs of the compiled code, so they do not split it.
_SHARED_CACHES: dict[str, dict] = {}


def _structure_key(loaded: LoadedProblem) -> str:
    p = loaded.problem
    return "|".join([p.robot.model_dump_json(), ",".join(p.motion.base_axes), p.contact.model_dump_json(),
                     "[" + ",".join(s.model_dump_json() for s in p.actuators.biarticular) + "]"])


def build_biped(loaded: LoadedProblem) -> BipedModel:
    """Build the biped model of a validated problem."""
    p = loaded.problem
    robot = build_robot_model(p.robot, p.motion.base_axes)
    group_of = {j.name: j.group for j in p.robot.joints}
    actuated = tuple(n for n in robot.joint_names if group_of.get(n))
    groups = tuple(group_of[n] for n in actuated)
    catalog = loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None
    by_group = {g: resolve_units(a, catalog) for g, a in p.actuators.joints.items()}
    units = tuple(by_group[g] for g in groups)
    c = p.contact
    contact = HuntCrossleyContact(stiffness=c.stiffness_n_per_m_pow, exponent=c.exponent, damping=c.damping_s_per_m,
                                  friction_coefficient=c.friction_coefficient,
                                  friction_velocity=c.friction_velocity_m_per_s, smoothing=c.smoothing_m)
    springs = []
    for s in p.actuators.biarticular:
        for side in sorted({n.rsplit("_", 1)[-1] for n in actuated}):
            try:
                ia = next(robot.q_index(n) for n, g in zip(actuated, groups) if g == s.joints[0] and n.endswith(side))
                ib = next(robot.q_index(n) for n, g in zip(actuated, groups) if g == s.joints[1] and n.endswith(side))
            except StopIteration:
                continue
            springs.append(BiarticularSpring(name=f"{s.name}_{side}", joints=(ia, ib), lever_arms=s.lever_arms_m,
                                             rest_angles=tuple(math.radians(a) for a in s.rest_angles_deg),
                                             stiffness=s.stiffness_n_per_m, one_sided=s.one_sided))
    return BipedModel(robot=robot, dynamics=CasadiDynamics(robot.model), actuated=actuated, groups=groups,
                      units=units, contact=contact, supply_voltage=p.actuators.supply_voltage_v,
                      biarticular=tuple(springs), _cache=_SHARED_CACHES.setdefault(_structure_key(loaded), {}))
