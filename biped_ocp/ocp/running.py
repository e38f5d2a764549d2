"""Periodic running at a target average speed, transcribed on half a cycle.

A symmetric running gait repeats after half a cycle with the legs swapped. The OCP is transcribed
on that half cycle only, with both legs as decision variables (symmetry ``half_cycle``):

- t = 0 is the lift-off of the left foot (the phase anchor); a flight phase (every contact point
  above the ground, at least ``flight_time.min_s``) is followed by the stance of the right foot
  (the left foot, swinging, at least ``running.swing_clearance_m`` above the ground) that ends
  with the right foot's lift-off at t = T / 2;
- the half-cycle map ``x(T / 2) = S x(0) + d`` closes the cycle: ``S`` swaps every left and right
  entry of q, v, theta* and dtheta*, and ``d`` advances the base by the step length; the base's x
  at t = 0 is 0 (it is otherwise free: the problem is invariant under translation);
- the average forward speed ``(x(T / 2) - x(0)) / (T / 2)`` is an equality or within bounds;
- cycle-wide integrals (energies, RMS currents) count both halves: the integral of joint j over
  the cycle is the horizon's integral of j plus that of its mirror joint S(j); the voltages'
  continuation past T / 2 is ``S_u u(0)`` (the smoothness term's wrap-around);
- the full cycle is unrolled from the half for the report and the re-simulations
  (:meth:`RunningOcp.unroll`).

Everything else (groups, objectives, continuation, scaling) is :class:`~.periodic.PeriodicOcp`'s.
"""

from __future__ import annotations

import re
from functools import cached_property

import casadi as ca
import numpy as np

from biped_ocp.ocp.nlp import Nlp
from biped_ocp.ocp.outcome import GaitMetrics
from biped_ocp.ocp.periodic import PeriodicOcp

_SIDE = re.compile(r"_([lr])(\]|$)")

#: The leg whose foot is on the ground in the horizon's stance phase (the other one swings).
STANCE_SIDE = "r"


def swap_label(label: str) -> str:
    """The mirror label: ``q[hip_r]`` <-> ``q[hip_l]``; labels without a side are their own."""
    return _SIDE.sub(lambda m: f"_{'l' if m.group(1) == 'r' else 'r'}{m.group(2)}", label)


def swap_matrix(labels: tuple[str, ...]) -> np.ndarray:
    """Permutation P with ``(P y)[i] = y[index of swap_label(labels[i])]``."""
    n = len(labels)
    out = np.zeros((n, n))
    for i, lab in enumerate(labels):
        out[i, labels.index(swap_label(lab))] = 1.0
    return out


class RunningOcp(PeriodicOcp):
    """The half-cycle running OCP (see the module docstring); built and solved like a :class:`PeriodicOcp`.

    Attributes
    ----------
    period : casadi.MX
        The full cycle time T = 2 (T_flight + T_stance) [s].
    """

    # ------------------------------------------------------------------ symmetry
    @cached_property
    def swap_x(self) -> np.ndarray:
        """(nx, nx) leg swap of the states."""
        return swap_matrix(self.view.x_labels)

    @cached_property
    def swap_u(self) -> np.ndarray:
        """(nu, nu) leg swap of the voltages."""
        return swap_matrix(self.view.u_labels)

    @cached_property
    def swap_joints(self) -> np.ndarray:
        """(nj, nj) leg swap of the actuated joints."""
        return swap_matrix(self.view.joint_names)

    @cached_property
    def base_x_row(self) -> int:
        """Row of the base's forward position in the state."""
        return self.view.x_labels.index("q[base_x]")

    # ------------------------------------------------------------------ hooks of PeriodicOcp
    def _cycle_time(self, horizon: ca.MX) -> ca.MX:
        return 2 * horizon

    def _periodicity(self, nlp: Nlp, disc, xs: np.ndarray, labels_x: tuple[str, ...]) -> None:
        rows = [i for i in range(len(labels_x)) if i != self.base_x_row]
        gap = disc.node_x[:, -1] - ca.DM(self.swap_x) @ disc.node_x[:, :1]
        nlp.constrain("periodicity", gap[rows, :], lb=0, ub=0, scale=xs[rows], labels=tuple(labels_x[i] for i in rows),
                      description="x(T/2) = S x(0): legs swapped after half a cycle (base x: average_speed)")

    def _cycle_sum(self, weighted: ca.MX) -> ca.MX:
        half = super()._cycle_sum(weighted)
        return half + ca.DM(self.swap_joints) @ half

    def _wrap_controls(self, u0: ca.MX) -> ca.MX:
        return ca.DM(self.swap_u) @ u0

    def _phase_constraints(self, nlp: Nlp, outs: dict, frames: list) -> None:
        run = self.spec.running
        bx = self.base_x_row
        node_x = self.disc.node_x
        nlp.constrain("base_x_anchor", node_x[bx, 0], lb=0.0, ub=0.0, scale=0.1, labels=("base_x",),
                      description="base x = 0 at t = 0 (translation invariance)")
        lo, hi = run.speed_bounds
        horizon = self.period / 2
        speed = (node_x[bx, -1] - node_x[bx, 0]) / horizon
        self.speed_expr = speed
        nlp.constrain("average_speed", speed, lb=lo, ub=hi, scale=1.0, labels=("v_avg",), relax="both",
                      description=(f"average forward speed = {lo:g} m/s" if lo == hi else
                                   f"average forward speed in [{lo:g}, {hi:g}] m/s"))
        if run.swing_clearance_m > 0:
            pts = self.disc.points
            stance = list(np.nonzero(pts.interval >= self.n_flight)[0])
            swing = [k for k, f in enumerate(frames) if not f.endswith(f"_{STANCE_SIDE}")]
            zpos = outs["contact_positions"][2::3, :]
            nlp.constrain("swing_clearance", zpos[swing, stance], lb=run.swing_clearance_m, scale=0.01,
                          times=pts.t[:, stance], labels=tuple(frames[k] for k in swing), relax="lower",
                          description=f"swing foot >= {run.swing_clearance_m * 100:g} cm above the ground in stance")

    # ------------------------------------------------------------------ the full cycle
    def unroll(self, node_t: np.ndarray, x_nodes: np.ndarray, u: np.ndarray, pt_t: np.ndarray,
               x_pts: np.ndarray, u_pts: np.ndarray, u_t: np.ndarray | None = None) -> tuple:
        """The full cycle from the half: the second half is the first with the legs swapped.

        Parameters
        ----------
        node_t : ndarray (N + 1,)
            Node times of the half cycle [s].
        x_nodes, x_pts : ndarray (.., nx_full)
            Full-robot states at the nodes and at the points (rows in time).
        u, u_pts : ndarray (.., nu_full)
            Voltages at the control columns and at the points.
        pt_t : ndarray
            Point times [s].
        u_t : ndarray, optional
            Control-column times [s] (default: Radau's interval starts).

        Returns
        -------
        tuple
            ``(node_t, x_nodes, u, pt_t, x_pts, u_pts)`` over the full cycle.
        """
        plant = self.plant
        sx = swap_matrix(plant.x.labels)
        su = swap_matrix(plant.u.labels)
        bx = plant.x.labels.index("q[base_x]")
        half = float(node_t[-1])
        step = float(x_nodes[-1, bx] - x_nodes[0, bx])
        u_t = np.asarray(node_t)[:-1] if u_t is None else np.asarray(u_t)

        def second(t, y, s, shift):
            y2 = y @ s.T
            if shift:
                y2[:, bx] += step
            return t + half, y2

        def join(t, y, s, shift):
            t2, y2 = second(t, y, s, shift)
            keep = len(t) - 1 if t2[0] <= t[-1] + 1e-12 else len(t)  # a column at T/2 is the second half's first
            return np.concatenate([t[:keep], t2]), np.vstack([y[:keep], y2])

        nt, xn = join(np.asarray(node_t), x_nodes, sx, True)
        _, uu = join(u_t, u, su, False)
        pt, xp = join(np.asarray(pt_t), x_pts, sx, True)
        _, up = join(np.asarray(pt_t), u_pts, su, False)
        return nt, xn, uu, pt, xp, up

    def gait_metrics(self, points, nodes) -> tuple[GaitMetrics, float]:
        """The gait's figures over the full cycle (step length, average speed, flight time per step,
        peak vertical GRF) and the base height's range [m]."""
        t = points.time
        grf = points["grf_z"].sum(axis=1)
        w = np.diff(np.concatenate([[0.0], t]))
        air = grf < 1e-3 * self.biped.weight
        bx = self.plant.x.labels.index("q[base_x]")
        x = nodes["x"]
        period = float(nodes.time[-1])
        step = float(x[-1, bx] - x[0, bx]) / 2
        z = points["q"][:, self.biped.robot.coordinate_names.index("base_z")]
        gait = GaitMetrics(step_length_m=step, average_speed_m_per_s=2 * step / period,
                           flight_time_per_step_s=float(np.sum(w[air])) / 2,
                           peak_vertical_grf_bw=float(grf.max() / self.biped.weight),
                           peak_vertical_grf_bw_by_foot={f: float(points["grf_z"][:, i].max() / self.biped.weight)
                                                         for i, f in enumerate(self.biped.feet)},
                           stance_side_in_horizon=STANCE_SIDE)
        return gait, float(np.ptp(z))


def ocp_class(spec) -> type[PeriodicOcp]:
    """The OCP class of a problem's ``ocp`` section: running (a ``running`` section) or hopping."""
    if spec.retarget is not None:
        from biped_ocp.ocp.retarget import RetargetOcp

        return RetargetOcp
    return RunningOcp if spec.running is not None else PeriodicOcp


def initial_guess(ocp: PeriodicOcp, pipeline_result, cycle_s: float):
    """The first stage's guess: hopping from the pipeline's settled cycle; running as ``running.guess`` says."""
    from biped_ocp.ocp.guess import pipeline_guess, running_pipeline_guess, running_template_guess

    if not isinstance(ocp, RunningOcp):
        return pipeline_guess(ocp, pipeline_result, cycle_s)
    if ocp.spec.running.guess == "pipeline":
        return running_pipeline_guess(ocp, pipeline_result, cycle_s)
    if hasattr(ocp, "human_guess"):  # the retargeting: the human's angles on the template gait
        return ocp.human_guess()
    return running_template_guess(ocp)
