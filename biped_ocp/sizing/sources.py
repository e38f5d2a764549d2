"""Demand sources of the screen: which motion the catalog is screened against.

- ``stiff``: the stiff robot of step 1 (q_st, tau_st; the paper's eqs. 4, 5 and 1), impact
  spikes of the rigid joints included;
- ``elastic``: the elastic robot of step 3 with the problem's own unit (q_el and the spring torque
  tau_el): what the SEAs actually carry, filtered by the springs;
- ``ocp``: an optimal motion (joint angles and spring torques of an OCP optimum), given as a
  trajectory with the same signal names.

Each source gives one :class:`~biped_ocp.sizing.demand.JointDemand` per joint group, from the
first leg of the joint map (:func:`demand_joints`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from biped_ocp.model.biped import BipedModel
from biped_ocp.results import PipelineResult, Trajectory
from biped_ocp.sizing.demand import JointDemand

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


def demands_from_trajectory(traj: Trajectory, biped: BipedModel, torque: str,
                            period_s: float | None = None) -> list[JointDemand]:
    """Joint demands of one leg from a trajectory with ``q`` (all coordinates) and a joint torque signal.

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
    """
    chosen = set(demand_joints(biped).values())
    out = []
    for i, (name, group) in enumerate(zip(biped.actuated, biped.groups)):
        if name not in chosen:
            continue
        k = biped.actuated_index[i]
        unit = biped.units[i]
        out.append(JointDemand(group, np.asarray(traj.time), np.asarray(traj["q"][:, k]),
                               np.asarray(traj[torque][:, i]), stiffness=float(unit.transmission.stiffness),
                               damping=float(unit.transmission.damping), period_s=period_s))
    return out


def demands(result: PipelineResult, biped: BipedModel, source: DemandSource = "stiff") -> list[JointDemand]:
    """The screen's demands from a pipeline result: step 1 (``stiff``) or step 3 (``elastic``)."""
    if source == "stiff":
        return demands_from_trajectory(result.stiff, biped, "tau_st")
    if source == "elastic":
        return demands_from_trajectory(result.elastic, biped, "tau_el")
    raise ValueError(f"demand source {source!r} needs an OCP optimum (use demands_from_trajectory with its "
                     f"trajectory); allowed here: 'stiff', 'elastic'")
