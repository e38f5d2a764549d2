"""A simulated trajectory judged by every limit: the signals of a pipeline result, and its verdict.

The pipeline's step 3 runs a clipping controller: the voltage judged is its command before the clip
(``voltage_cmd``), the voltage the motion needs (:mod:`.definitions`). Signals are taken per
actuated joint; each joint group's row is its worse leg.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from biped_ocp.limits import ops
from biped_ocp.limits.ratings import JointRatings, UnitRatings
from biped_ocp.limits.verdict import design_verdict, joint_uses, not_assessed, robot_uses, worst_leg
from biped_ocp.results import DesignVerdict, LimitUse, PipelineResult

if TYPE_CHECKING:  # pragma: no cover
    from biped_ocp.model.biped import BipedModel

#: Standard gravity [m/s^2], for body weights.
GRAVITY = 9.81
#: Vertical GRF above which a foot is in contact [body weights] (the metrics' default).
CONTACT_THRESHOLD_BW = 0.01


def contact_phases(force: np.ndarray, threshold: float) -> list[tuple[int, int]]:
    """Maximal runs of samples with ``force > threshold``: half-open (start, stop) index ranges."""
    on = np.asarray(force, dtype=float) > threshold
    if on.size == 0:
        return []
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _on_grid(time: np.ndarray, ref_time: np.ndarray, values: np.ndarray) -> np.ndarray:
    if ref_time.shape == time.shape and np.array_equal(ref_time, time):
        return values
    return np.column_stack([np.interp(time, ref_time, values[:, k]) for k in range(values.shape[1])])


def joint_signals(result: PipelineResult, biped: "BipedModel") -> dict[str, dict[str, np.ndarray]]:
    """actuated joint -> the signals of :mod:`.definitions` from the elastic trajectory of ``result``."""
    e = result.elastic
    time = np.asarray(e.time, dtype=float)
    idx = [int(k) for k in biped.actuated_index]
    q = np.asarray(e["q"], dtype=float)
    ref = result.reference
    q_d = _on_grid(time, np.asarray(ref.time, dtype=float), np.asarray(ref["q_d"], dtype=float)) \
        if "q_d" in ref.signals else None
    voltage = e["voltage_cmd"] if "voltage_cmd" in e.signals else e["voltage"]
    out = {}
    for j, name in enumerate(biped.actuated):
        s = {"voltage": np.asarray(voltage[:, j], dtype=float), "current": np.asarray(e["current"][:, j], dtype=float),
             "motor_speed": np.asarray(e["motor_speed"][:, j], dtype=float),
             "spring_torque": np.asarray(e["tau_el"][:, j], dtype=float),
             "deflection": np.asarray(e["theta"][:, j], dtype=float) - q[:, idx[j]]}
        if q_d is not None:
            s["tracking"] = q[:, idx[j]] - q_d[:, j]
        out[name] = s
    return out


def robot_signals(result: PipelineResult, biped: "BipedModel") -> dict:
    """The robot's signals: net electrical power of every motor [W], time [s], vertical GRF [BW] per
    foot and contact phases per foot of the elastic trajectory."""
    e = result.elastic
    weight = float(biped.mass) * GRAVITY
    grf = np.asarray(e["grf_z"], dtype=float) / weight
    feet = tuple(biped.feet)
    power = np.sum(np.asarray(e["voltage"], dtype=float) * np.asarray(e["current"], dtype=float), axis=1)
    return {"time": np.asarray(e.time, dtype=float), "net_power": power, "grf_bw": grf,
            "stances_per_foot": {f: len(contact_phases(grf[:, k], CONTACT_THRESHOLD_BW)) for k, f in enumerate(feet)}}


def judge(time: np.ndarray, joints: Mapping[str, tuple[str, Mapping[str, np.ndarray]]], robot: Mapping,
          ratings: UnitRatings) -> DesignVerdict:
    """The design verdict of any trajectory given as signals (a pipeline run, a re-simulated optimum).

    Parameters
    ----------
    time : ndarray (N,)
        Sample times [s].
    joints : Mapping[str, (str, Mapping[str, ndarray])]
        Actuated joint -> (its joint group, its signals of :mod:`.definitions`).
    robot : Mapping
        The robot's signals (:func:`biped_ocp.limits.robot_uses`).
    ratings : UnitRatings
    """
    return design_verdict(_uses(time, joints, robot, ratings))


def _uses(time: np.ndarray, joints: Mapping[str, tuple[str, Mapping[str, np.ndarray]]], robot: Mapping,
          ratings: UnitRatings) -> list[LimitUse]:
    time = np.asarray(time, dtype=float)
    weights = ops.trapezoid_weights(time)
    duration = float(time[-1] - time[0]) if time.size > 1 else math.nan
    rows: list[LimitUse] = []
    for group, signals in joints.values():
        rows += joint_uses(signals, weights, with_cycle(ratings.joints[group], duration), ratings.robot, where=group)
    return worst_leg(rows) + robot_uses(robot, weights, ratings.robot)


def trajectory_uses(result: PipelineResult, biped: "BipedModel", ratings: UnitRatings) -> list[LimitUse]:
    """Every limit on the elastic trajectory of ``result``: one row per joint group (worse leg) and limit,
    then the robot's rows."""
    signals = joint_signals(result, biped)
    joints = {name: (group, signals[name]) for name, group in zip(biped.actuated, biped.groups)}
    return _uses(np.asarray(result.elastic.time), joints, robot_signals(result, biped), ratings)


def with_cycle(r: JointRatings, cycle_s: float) -> JointRatings:
    """``r`` with the motion's cycle ``cycle_s`` [s] for the winding's ripple, where it has none."""
    if math.isfinite(r.thermal.cycle_s):
        return r
    return replace(r, thermal=replace(r.thermal, cycle_s=cycle_s))


def judge_pipeline(result: PipelineResult, biped: "BipedModel", ratings: UnitRatings) -> DesignVerdict:
    """The design verdict of a pipeline run: every limit on its step-3 trajectory.

    A run whose integration stopped early is ``not assessed`` (its figures cover part of the motion).
    """
    if result.status != "ok" or len(result.elastic.time) < 2:
        return not_assessed(f"no design verdict: the simulation status is {result.status}")
    return design_verdict(trajectory_uses(result, biped, ratings))


def output_signals(outputs: Mapping[str, Any], j: int, deflection: Any = None, tracking: Any = None) -> dict:
    """One joint's signals from the plant's named outputs over N nodes (:attr:`biped_ocp.model.plant.Plant.outputs`
    mapped: each output (na x N), a CasADi matrix or an ndarray), for :func:`biped_ocp.limits.constraint` and
    :meth:`Limit.utilization`: ``voltage``, ``current``, ``motor_speed``, ``spring_torque`` of joint ``j``
    (column j of the actuated joints), plus ``deflection`` (theta* - q) and ``tracking`` (q - q_d) when given
    (N-vectors the caller forms from the states)."""
    out = {}
    for name in ("voltage", "current", "motor_speed", "spring_torque"):
        x = outputs[name]
        out[name] = x[j, :].T if ops.symbolic(x) else np.asarray(x, dtype=float)[j, :]
    if deflection is not None:
        out["deflection"] = deflection
    if tracking is not None:
        out["tracking"] = tracking
    return out
