"""Retargeting a human running cycle onto the robot: the periodic running closest to the human's angles.

The running OCP (:class:`~.running.RunningOcp`: half a cycle, legs swapped at T / 2) with

- the task from ``ocp.retarget``: the speed and the cycle time (the human's, or Froude-scaled to the
  robot's leg length), both fixed (:func:`retarget_task`, :func:`resolve_retarget`);
- an event-aligned tracking objective: the human cycle is mapped onto the horizon by its events, the
  human's left toe-off at t = 0 (the robot's left lift-off), its right foot strike at the robot's
  right touch-down (the end of the flight phase), its right toe-off at T / 2, linear in time in
  between. On the uniform meshes of the two phases every collocation point then has a fixed human
  phase, so the human angles at the points are numbers, and the objective
  ``sum_g w_g mean_t (q_j - q_human,j)^2`` [deg^2] is a quadratic of the states (the robot keeps its own
  flight and stance times);
- the constraint group ``touchdown_speed``: every contact point of the landing foot comes down at
  most ``max_touchdown_speed_m_per_s`` at the touch-down node (with ``peak_grf``: a bounded impact);
- with ``stance_contact`` the robot's stance is the stance phase, not a bounce inside it (a small
  ``min_bw``: at a sharp contact the support at the phase's first and last points needs a
  penetration reached within a fraction of an interval, at a landing speed the touch-down bound allows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from biped_ocp.ocp.guess import running_template_guess
from biped_ocp.ocp.periodic import Guess
from biped_ocp.ocp.running import STANCE_SIDE, RunningOcp
from biped_ocp.spec.ocp import DEFAULT_TOE_OFF_PCT, Ocp

#: A vertical GRF below this [BW] counts as swing when the toe-off is read off a gait file's GRF column.
_SWING_GRF_BW = 0.02


@dataclass(frozen=True)
class RetargetTask:
    """What the retargeting asks of the robot, and the human it comes from.

    Attributes
    ----------
    speed_m_per_s, cycle_s : float
        The robot's average speed [m/s] and cycle time [s] (fixed).
    human_speed_m_per_s, human_cycle_s : float
        The human's [m/s, s].
    scaling : str
        ``same_cycle`` or ``froude``.
    factor : float
        sqrt(L_robot / L_human) for ``froude``, else 1 [1].
    robot_leg_m : float
        The robot's leg length (hip to sole, standing straight) [m].
    human_leg_m : float or None
        [m].
    toe_off_pct : float
        The human's toe-off [% of the cycle].
    toe_off_source : str
        Where it comes from.
    weights : dict of str -> float
        Joint group -> weight [1/deg^2].
    max_touchdown_speed_m_per_s : float
    """

    speed_m_per_s: float
    cycle_s: float
    human_speed_m_per_s: float
    human_cycle_s: float
    scaling: str
    factor: float
    robot_leg_m: float
    human_leg_m: float | None
    toe_off_pct: float
    toe_off_source: str
    weights: dict = field(default_factory=dict)
    max_touchdown_speed_m_per_s: float = 0.3

    @property
    def human_flight_s(self) -> float:
        """The human's flight time per step [s] (half a cycle minus the stance)."""
        return (0.5 - self.toe_off_pct / 100.0) * self.human_cycle_s

    def line(self) -> str:
        """The task in one sentence."""
        how = ("the human's speed and cycle time" if self.scaling == "same_cycle" else
               f"the human's Froude number: speed and cycle x sqrt({self.robot_leg_m:.3f} / {self.human_leg_m:.3f} m) "
               f"= x {self.factor:.3f}")
        return (f"{self.speed_m_per_s:.3f} m/s, cycle {self.cycle_s:.4f} s ({how}; human {self.human_speed_m_per_s:g} "
                f"m/s, {self.human_cycle_s:.4f} s, toe-off {self.toe_off_pct:.1f} % from {self.toe_off_source})")


def toe_off_pct(reference, spec_value: float | None) -> tuple[float, str]:
    """The human's toe-off [%] and its source: the problem's value, the file's GRF column, else the default."""
    if spec_value is not None:
        return float(spec_value), "ocp.retarget.toe_off_pct"
    table = getattr(reference, "vgrf_table", None)
    if table is not None:
        phase, grf = (np.asarray(a, dtype=float) for a in table)
        loaded = grf > _SWING_GRF_BW
        first_swing = np.nonzero(~loaded & (phase > 0.05))[0]
        if loaded[0] and first_swing.size:
            k = int(first_swing[0])  # linear crossing between the last loaded sample and the first unloaded one
            f0, f1 = grf[k - 1] - _SWING_GRF_BW, grf[k] - _SWING_GRF_BW
            pct = 100.0 * (phase[k - 1] + (phase[k] - phase[k - 1]) * f0 / (f0 - f1))
            return float(pct), "the gait file's vertical GRF column"
    return DEFAULT_TOE_OFF_PCT, "the default (BMC-RIC runners' duty factor)"


def retarget_task(spec: Ocp, reference, robot_leg_m: float) -> RetargetTask:
    """The task of ``spec.retarget`` for a reference (the human cycle, ``period_s`` its cycle time)."""
    r = spec.retarget
    factor = 1.0 if r.scaling == "same_cycle" else math.sqrt(robot_leg_m / r.human_leg_length_m)
    pct, source = toe_off_pct(reference, r.toe_off_pct)
    return RetargetTask(speed_m_per_s=r.human_speed_m_per_s * factor, cycle_s=float(reference.period_s) * factor,
                        human_speed_m_per_s=r.human_speed_m_per_s, human_cycle_s=float(reference.period_s),
                        scaling=r.scaling, factor=factor, robot_leg_m=robot_leg_m, human_leg_m=r.human_leg_length_m,
                        toe_off_pct=pct, toe_off_source=source, weights=dict(r.weights),
                        max_touchdown_speed_m_per_s=r.max_touchdown_speed_m_per_s)


def task_spec(spec: Ocp, task: RetargetTask) -> Ocp:
    """The ``ocp`` section with the task's speed and cycle time in place (what the OCP is built from)."""
    running = spec.running.model_copy(update={"speed_m_per_s": task.speed_m_per_s, "min_speed_m_per_s": None,
                                              "max_speed_m_per_s": None})
    cycle = spec.cycle.model_copy(update={"duration_s": task.cycle_s})
    return spec.model_copy(update={"running": running, "cycle": cycle})


def resolve_retarget(loaded, biped, reference):
    """``loaded`` with its ``ocp`` section's speed and cycle derived by ``ocp.retarget``, and the task.

    Returns ``(loaded, None)`` unchanged for a problem without ``ocp.retarget`` (or one resolved already).
    """
    from dataclasses import replace

    from biped_ocp.pipeline.run import leg_length

    spec = loaded.problem.ocp
    if spec is None or spec.retarget is None:
        return loaded, None
    task = retarget_task(spec, reference, leg_length(biped))
    if spec.running.speed_given:
        return loaded, task
    problem = loaded.problem.model_copy(update={"ocp": task_spec(spec, task)})
    return replace(loaded, problem=problem), task


class RetargetOcp(RunningOcp):
    """The running OCP with the retargeting's objective and touch-down group (see the module docstring).

    Built from a resolved ``ocp`` section (:func:`resolve_retarget`: speed and cycle fixed).
    """

    def __post_init__(self) -> None:
        from biped_ocp.pipeline.run import leg_length

        self.task = retarget_task(self.spec, self.reference, leg_length(self.biped))
        super().__post_init__()

    # ------------------------------------------------------------------ the human at the points
    def point_phases(self, local: np.ndarray, interval: np.ndarray) -> np.ndarray:
        """The human phase [fraction of its cycle, right leg from foot strike] at points of the horizon.

        ``local``: each point's fraction of its phase (flight or stance) [1]; ``interval``: its interval.
        """
        s_h = self.task.toe_off_pct / 100.0
        f_h = 0.5 - s_h
        flight = interval < self.n_flight
        return np.where(flight, -f_h + local * f_h, local * s_h)

    def _local_fractions(self) -> np.ndarray:
        """Each collocation point's fraction of its phase (the phases' meshes are uniform)."""
        n_f, n_s = (n for _, n in self.segments)
        node_t = np.concatenate([np.linspace(0.0, 1.0, n_f + 1)[:-1], 1.0 + np.linspace(0.0, 1.0, n_s + 1)])
        t = np.asarray(self.scheme.point_times(node_t), dtype=float).ravel()
        return np.where(self.disc.points.interval < n_f, t, t - 1.0)

    def human_angles(self, phase: np.ndarray) -> np.ndarray:
        """(kept joints, len(phase)) human angles [rad] at human phases (both legs, robot conventions)."""
        t = np.mod(np.asarray(phase, dtype=float), 1.0) * float(self.reference.period_s)
        q, _, _ = self.reference.evaluate(t)
        return np.asarray(q, dtype=float).T[list(self.view.joints), :]

    def joint_weights(self) -> np.ndarray:
        """(kept joints,) weight of each joint [1/deg^2]: its group's (default 1)."""
        groups = [self.biped.groups[k] for k in self.view.joints]
        return np.array([float(self.task.weights.get(g, 1.0)) for g in groups])

    def _tracking_cost(self) -> ca.MX:
        """sum_j w_j mean over the cycle of (q_j - q_human,j)^2 [deg^2] (both legs over half a cycle are one
        leg over the cycle)."""
        pts = self.disc.points
        self.target = self.human_angles(self.point_phases(self._local_fractions(), pts.interval))
        err = (pts.x[self.q_rows, :] - ca.DM(self.target)) * (180.0 / math.pi)
        wq = ca.repmat(pts.w, len(self.jn), 1)
        per_joint = ca.sum2(wq * err**2) / self.task.cycle_s
        self.tracking_by_joint = per_joint
        return ca.dot(ca.DM(self.joint_weights()), per_joint)

    # ------------------------------------------------------------------ the touch-down
    def _phase_constraints(self, nlp, outs: dict, frames: list) -> None:
        super()._phase_constraints(nlp, outs, frames)
        self._touchdown_group(nlp, frames)

    def _touchdown_group(self, nlp, frames: list) -> None:
        """Every contact point of the landing foot descends at most ``max_touchdown_speed_m_per_s`` at touch-down."""
        view, task = self.view, self.task
        x = ca.SX.sym("x", view.nx)
        p = ca.SX.sym("p", self.plant.p.size)
        pos = dict(zip(view.outputs.name_out(), view.outputs(x, ca.SX.zeros(view.nu), p)))["contact_positions"]
        labels = view.x_labels
        rate = ca.SX.zeros(view.nx)
        for i, lab in enumerate(labels):
            if lab.startswith("q["):
                rate[i] = x[labels.index("v[" + lab[2:])]
        zdot = ca.Function("contact_z_rate", [x, p], [ca.jtimes(pos[2::3], x, rate)])
        landing = [k for k, f in enumerate(frames) if f.endswith(f"_{STANCE_SIDE}")]
        vz = zdot(self.disc.node_x[:, self.n_flight], self.p_expr)[landing]
        v = task.max_touchdown_speed_m_per_s
        nlp.constrain("touchdown_speed", vz, lb=-v, scale=0.1, labels=tuple(frames[k] for k in landing),
                      relax="lower", description=f"landing foot's contact points descend <= {v:g} m/s at touch-down")

    # ------------------------------------------------------------------ the guess
    def human_guess(self) -> Guess:
        """The human angles on the template gait (base at the target speed, stance foot on the ground), with
        the human's stance share of the cycle; each angle kept 1 deg inside the joint range."""
        rob, s_h, act = self.biped.robot, self.task.toe_off_pct / 100.0, list(self.biped.actuated)
        right = {self.biped.groups[k]: k for k, j in enumerate(act) if j.endswith(f"_{STANCE_SIDE}")}
        lo = {g: rob.lower_limits[rob.q_index(act[k])] + math.radians(1) for g, k in right.items()}
        hi = {g: rob.upper_limits[rob.q_index(act[k])] - math.radians(1) for g, k in right.items()}

        def leg(tau, t_f, t_s):
            half = t_f + t_s
            s = np.mod(tau - t_f, 2 * half)  # time since the right touch-down
            st = s <= t_s
            phase = np.where(st, s / t_s * s_h, s_h + (s - t_s) / (2 * half - t_s) * (1.0 - s_h))
            q, _, _ = self.reference.evaluate(np.mod(phase, 1.0) * float(self.reference.period_s))
            q = np.atleast_2d(np.asarray(q, dtype=float))
            return {g: np.clip(q[:, k], lo[g], hi[g]) for g, k in right.items()}, st

        half = self.task.cycle_s / 2
        t_s = s_h * self.task.cycle_s
        return running_template_guess(self, leg=leg, timing=(half - t_s, t_s))
