"""Demand sources of the screen: which motion the catalog is screened against.

- ``stiff``: the stiff robot of step 1 (q_st, tau_st; the paper's eqs. 4, 5 and 1), impact
  spikes of the rigid joints included;
- ``elastic``: the elastic robot of step 3 with the problem's own unit (q_el and the spring torque
  tau_el): what the SEAs actually carry, filtered by the springs;
- ``ocp``: an optimal motion (joint angles and spring torques of an OCP optimum), given as a
  trajectory with the same signal names.

Each source gives one :class:`~biped_ocp.sizing.demand.JointDemand` per joint group: the first leg
of the joint map (:func:`demand_joints`) as its own series, the group's other legs as ``more_legs``
(the screen takes the worst leg: the two legs of the shipped running motion differ by up to 5 V in
step 3 over its first 1.5 s; legs equal to within :data:`SAME_LEG_TOLERANCE`, as in hopping, count
once), and, given the problem's motor PD
(:func:`motor_tracking`), the step-3 controller of each joint, so the screen predicts what that
controller commands (:mod:`biped_ocp.sizing.tracking`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import numpy as np

from biped_ocp.model.biped import BipedModel
from biped_ocp.results import PipelineResult, Trajectory
from biped_ocp.sizing.demand import JointDemand, MotorTracking
from biped_ocp.spec.problem import Pipeline, Problem

DemandSource = Literal["stiff", "elastic", "ocp"]

#: Signal names (joint angle, joint torque) each source reads from its trajectory.
SOURCE_SIGNALS: dict[str, tuple[str, str]] = {"stiff": ("q", "tau_st"), "elastic": ("q", "tau_el"),
                                              "ocp": ("q", "tau_el")}


def demand_joints(biped: BipedModel) -> dict[str, str]:
    """Group -> the actuated joint whose demand stands for it: the first leg of the joint map.

    "right" comes first when the feet are so named (the legs of the shipped motions are mirror
    images or half a cycle apart, so one leg carries every demand); joints above no foot count as
    their own leg.
    """
    legs = sorted({e.leg or "" for e in biped.joints}, key=lambda leg: (leg != "right", leg))
    out: dict[str, str] = {}
    for e in sorted(biped.joints, key=lambda e: legs.index(e.leg or "")):
        out.setdefault(e.group, e.name)
    return out


def motor_tracking(pipeline: Pipeline) -> dict[str, MotorTracking]:
    """Group -> the step-3 motor PD of the problem's pipeline settings (``pipeline.motor_pd``)."""
    pd = pipeline.motor_pd
    return {g: MotorTracking(kp=float(pd.kp[g]), kd=float(pd.kd[g])) for g in pd.kp}


def demands_from_trajectory(traj: Trajectory, biped: BipedModel, torque: str,
                            period_s: float | None = None,
                            tracking: Mapping[str, MotorTracking] | None = None,
                            deviation: np.ndarray | None = None) -> list[JointDemand]:
    """Joint demands per group from a trajectory with ``q`` (all coordinates) and a joint torque signal.

    Parameters
    ----------
    traj : Trajectory
        ``q`` [rad or m] over the model's coordinates and ``torque`` [N m] over its actuated joints.
    biped : BipedModel
        Joint map, springs (stiffness, transmission damping).
    torque : str
        Name of the joint torque signal (``tau_st``, ``tau_el``).
    period_s : float, optional
        Set when the trajectory is exactly one period of a periodic motion (an OCP cycle).
    tracking : Mapping[str, MotorTracking], optional
        The step-3 motor PD per group (:func:`motor_tracking`); None: perfect tracking.
    deviation : ndarray (N, actuated joints), optional
        Each joint's deviation from ``q`` in a step 3 [rad] (:func:`joint_deviation`).
    """
    first = demand_joints(biped)
    series: dict[str, list[tuple[np.ndarray, ...]]] = {}
    for i, (name, group) in enumerate(zip(biped.actuated, biped.groups)):
        k = biped.actuated_index[i]
        leg = (np.asarray(traj["q"][:, k]), np.asarray(traj[torque][:, i]))
        if deviation is not None:
            leg += (np.asarray(deviation[:, i]),)
        legs = series.setdefault(group, [])
        legs.insert(0, leg) if name == first[group] else legs.append(leg)
    out = []
    for group, legs in series.items():
        unit = biped.units[biped.groups.index(group)]
        kept = [legs[0], *(leg for leg in legs[1:] if not _same_leg(legs[0], leg))]
        out.append(JointDemand(group, np.asarray(traj.time), kept[0][0], kept[0][1],
                               stiffness=float(unit.transmission.stiffness),
                               damping=float(unit.transmission.damping), period_s=period_s,
                               controller=(tracking or {}).get(group), more_legs=tuple(leg[:2] for leg in kept[1:]),
                               deviations=tuple(leg[2] for leg in kept) if deviation is not None else ()))
    return out


def joint_deviation(result: PipelineResult, biped: BipedModel) -> np.ndarray:
    """q_el - q_st per actuated joint [rad] on step 1's times: how far step 3 of the problem's own
    unit leaves the stiff robot's joint path (the elastic robot's response to its springs)."""
    st, el = result.stiff, result.elastic
    t = np.asarray(st.time)
    idx = list(biped.actuated_index)
    q_el = np.column_stack([np.interp(t, np.asarray(el.time), np.asarray(el["q"][:, k])) for k in idx])
    return q_el - np.asarray(st["q"])[:, idx]


#: Legs whose joint angle and torque agree within this fraction of their peaks are one demand (the
#: two legs of the shipped hopping motion agree to 1e-10, the integrator's round-off; the screen's
#: peak search is exact to about 1e-6 of the peak).
SAME_LEG_TOLERANCE = 1e-6


def _same_leg(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return all(np.max(np.abs(x - y)) <= SAME_LEG_TOLERANCE * max(np.max(np.abs(x)), 1e-12) for x, y in zip(a, b))


def demands(result: PipelineResult, biped: BipedModel, source: DemandSource = "stiff",
            tracking: Mapping[str, MotorTracking] | None = None, deviation: bool = False) -> list[JointDemand]:
    """The screen's demands from a pipeline result: step 1 (``stiff``) or step 3 (``elastic``);
    ``tracking``: the step-3 motor PD per group (:func:`motor_tracking`), None for perfect tracking;
    ``deviation``: with the joints' deviation from step 1's path in step 3 (:func:`joint_deviation`;
    stiff source with tracking only)."""
    if source == "stiff":
        dev = joint_deviation(result, biped) if deviation and tracking is not None else None
        return demands_from_trajectory(result.stiff, biped, "tau_st", tracking=tracking, deviation=dev)
    if source == "elastic":
        return demands_from_trajectory(result.elastic, biped, "tau_el", tracking=tracking)
    raise ValueError(f"demand source {source!r} needs an OCP optimum (use demands_from_trajectory with its "
                     f"trajectory); allowed here: 'stiff', 'elastic'")


def problem_demands(result: PipelineResult, biped: BipedModel, problem: Problem) -> list[JointDemand]:
    """The screen's demands as the problem's sizing section asks: its ``demand_source``, the step-3
    controller of its pipeline (:func:`motor_tracking`) and, with ``joint_deviation``, the joints'
    deviation in step 3 of the problem's own unit (:func:`joint_deviation`)."""
    s = problem.sizing
    return demands(result, biped, s.demand_source, motor_tracking(problem.pipeline), deviation=s.joint_deviation)
