"""An optimum judged by the one design verdict: every limit of :mod:`biped_ocp.limits` on its open-loop
re-simulation, as a simulated trajectory of any other verb is judged.

The signals are the plant's outputs along the re-simulated cycle (4 output steps per interval), so
what happens between the collocation points counts. The OCP imposes its ratings at the collocation
points only: an excess of at most :data:`BETWEEN_POINTS_ALLOWANCE` between them is reported beside
the verdict, not counted against it; beyond it the design is infeasible for the motion.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from biped_ocp.limits import UnitRatings, design_verdict
from biped_ocp.limits.trajectory import judge
from biped_ocp.results import DesignVerdict, margin_text
from biped_ocp.results.verdicts import BETWEEN_POINTS_ALLOWANCE

#: Standard gravity [m/s^2].
GRAVITY = 9.81


def verdict_margin(verdict: DesignVerdict) -> str:
    """An optimum's verdict margin [1] as printed: :func:`~biped_ocp.results.margin_text`, and for a
    negative margin the verdict counts as held, which allowance held it (else "feasible, margin
    -1.7e-05" reads as a contradiction)."""
    text = margin_text(verdict.margin)
    if verdict.margin < 0 and verdict.status in ("feasible", "not rated"):
        text += (f" (held within the {100 * BETWEEN_POINTS_ALLOWANCE:g} % allowance between the collocation "
                 "points)")
    return text


def _signals(plant, time: np.ndarray, states: np.ndarray, voltage: np.ndarray, p_value: np.ndarray) -> tuple:
    outs = plant.outputs.map(len(time))(states.T, voltage.T, p_value)
    fo = {n: np.asarray(v.full()).T for n, v in zip(plant.outputs.name_out(), outs)}
    biped = plant.biped
    q = states[:, plant.x["q"]]
    theta = states[:, plant.x["theta"]]
    idx = [int(k) for k in biped.actuated_index]
    joints = {name: {"voltage": voltage[:, j], "current": fo["current"][:, j], "motor_speed": fo["motor_speed"][:, j],
                     "spring_torque": fo["spring_torque"][:, j], "deflection": theta[:, j] - q[:, idx[j]]}
              for j, name in enumerate(biped.actuated)}
    robot = {"time": time, "net_power": np.sum(fo["electrical_power"], axis=1),
             "grf_bw": fo["grf"][:, 2::3] / (float(biped.mass) * GRAVITY)}
    return joints, robot


def judge_optimum(plant, resimulation, p_value: np.ndarray, ratings: UnitRatings | None) -> DesignVerdict | None:
    """The design verdict of an optimum's open-loop re-simulation (None: no ratings, or the simulation failed).

    Its status counts an excess of at most :data:`BETWEEN_POINTS_ALLOWANCE` between the collocation
    points as held (the reason then names those limits); its margin and rows are the simulation's own.

    Parameters
    ----------
    plant : Plant
        The model's plant (full robot).
    resimulation : Resimulation
    p_value : ndarray
        Plant parameters of the optimum.
    ratings : UnitRatings or None
    """
    if ratings is None or resimulation is None or not resimulation.success:
        return None
    time = resimulation.fine_time
    joints, robot = _signals(plant, time, resimulation.fine_states, resimulation.fine_voltage, p_value)
    verdict = judge(time, {name: (group, joints[name]) for name, group in zip(plant.biped.actuated, plant.biped.groups)},
                    robot, ratings)
    rows = list(verdict.limits)
    small = [r for r in rows if 1.0 < r.utilization <= 1.0 + BETWEEN_POINTS_ALLOWANCE]
    if verdict.status != "infeasible" or not small:
        return verdict
    held = design_verdict([replace(r, utilization=1.0, status="ok") if r in small else r for r in rows])
    note = ("exceeded between the collocation points by at most "
            f"{100 * BETWEEN_POINTS_ALLOWANCE:g} % (counted as held): "
            + "; ".join(f"{r.where}: {r.name} {r.utilization:.4f}" for r in small))
    return replace(verdict, status=held.status, reason="; ".join(x for x in (held.reason, note) if x))
