"""A retargeted optimum as a gait file of the shipped form, with its provenance and the human beside it.

The file: one running cycle of the robot's right leg from its touch-down (0 %) to the next (100 %),
101 samples, in the gait form's human conventions (hip flexion, knee flexion, ankle dorsiflexion
[deg]) so that the pipeline replays it like any gait file; ignored columns carry the human's angles
at the same instants (the human cycle aligned by its events, as in the OCP's objective) and the
optimum's vertical GRF. The human's vertical GRF, where the source file has it, is carried in the
``vgrf_r_bw_subject1`` column at the aligned phase (the pipeline compares the robot's GRF with it).
The ``.meta.json`` beside it: source file and its digest, task, weights, and per joint group how far
the robot's angles are from the human's (RMS, largest, mean).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_ocp.ocp.running import STANCE_SIDE
from biped_ocp.reference.gait import GAIT_ANGLE_COLUMNS, GAIT_PCT_COLUMN, GAIT_VGRF_COLUMN

#: Human -> robot sign per group (hip = +flexion, knee = -flexion, ankle = +dorsiflexion), as the reader's.
_SIGN = {"hip": 1.0, "knee": -1.0, "ankle": 1.0}
_GROUPS = ("hip", "knee", "ankle")
#: Samples of the cycle for the RMS distances (uniform in time).
_RMS_SAMPLES = 2000


@dataclass(frozen=True)
class RetargetedCycle:
    """The robot's and the human's right-leg angles over one robot cycle from touch-down.

    Attributes
    ----------
    pct : ndarray (101,)
        Cycle [%] from the right touch-down.
    robot_deg, human_deg : dict of str -> ndarray
        Group -> robot-convention angles [deg] at ``pct``.
    robot_vgrf_bw : ndarray
        The optimum's right-foot vertical GRF [BW] at ``pct``.
    human_vgrf_bw : ndarray or None
        The human's, at the aligned phase [BW].
    changes_deg : dict of str -> dict
        Group -> ``rms``, ``max``, ``mean`` of robot minus human over the cycle [deg].
    toe_off_pct : float
        The robot's right lift-off [% of its cycle].
    """

    pct: np.ndarray
    robot_deg: dict
    human_deg: dict
    robot_vgrf_bw: np.ndarray
    human_vgrf_bw: np.ndarray | None
    changes_deg: dict
    toe_off_pct: float


def human_phase(t: np.ndarray, t_f: float, t_s: float, toe_off: float) -> np.ndarray:
    """The human's right-leg phase [fraction of its cycle from foot strike] at robot times ``t`` [s] of the
    full cycle (t = 0 at the left lift-off; right touch-down at ``t_f``, lift-off at ``t_f + t_s``)."""
    half = t_f + t_s
    t = np.mod(np.asarray(t, dtype=float), 2 * half)
    second = t >= half
    tau = np.where(second, t - half, t)
    f_h = 0.5 - toe_off
    phase = np.where(tau < t_f, -f_h + tau / t_f * f_h, (tau - t_f) / t_s * toe_off)
    return np.mod(phase + np.where(second, 0.5, 0.0), 1.0)


def retargeted_cycle(task, ref, biped, outcome) -> RetargetedCycle:
    """The optimum's right leg and the human's over one cycle (see the module docstring).

    Parameters
    ----------
    task : biped_ocp.ocp.retarget.RetargetTask
    ref : ReferenceMotion
        The human cycle.
    biped : BipedModel
    outcome : OcpOutcome
        The solved retargeting (its full-cycle points and nodes).
    """
    points, nodes = outcome.points, outcome.nodes
    period = float(nodes.time[-1])
    t_f = float(outcome.metrics.flight_phase_s)
    t_s = period / 2 - t_f
    s_h = task.toe_off_pct / 100.0
    act = list(biped.actuated)
    right = {biped.groups[k]: k for k, j in enumerate(act) if j.endswith(f"_{STANCE_SIDE}")}
    coords = biped.robot.coordinate_names
    foot = list(biped.feet).index("right")

    def at(t):
        q = {g: np.interp(t, points.time, points["q"][:, coords.index(act[k])], period=period) for g, k in right.items()}
        hq, _, _ = ref.evaluate(human_phase(t, t_f, t_s, s_h) * float(ref.period_s))
        hq = np.atleast_2d(np.asarray(hq, dtype=float))
        return q, {g: hq[:, k] for g, k in right.items()}

    pct = np.linspace(0.0, 100.0, 101)
    t = t_f + pct / 100.0 * period
    rq, hq = at(t)
    tt = np.linspace(0.0, period, _RMS_SAMPLES, endpoint=False)
    rq_all, hq_all = at(tt)
    changes = {}
    for g in right:
        d = np.degrees(rq_all[g] - hq_all[g])
        changes[g] = {"rms": float(np.sqrt(np.mean(d**2))), "max": float(np.max(np.abs(d))), "mean": float(np.mean(d))}
    grf = np.interp(t, points.time, points["grf_z"][:, foot], period=period) / biped.weight
    hv = ref.human_vgrf_bw(human_phase(t, t_f, t_s, s_h) * float(ref.period_s))
    return RetargetedCycle(pct=pct, robot_deg={g: np.degrees(v) for g, v in rq.items()},
                           human_deg={g: np.degrees(v) for g, v in hq.items()}, robot_vgrf_bw=grf,
                           human_vgrf_bw=None if hv is None else np.asarray(hv, dtype=float)[:, 0], changes_deg=changes,
                           toe_off_pct=100.0 * t_s / period)


def gait_csv(cycle: RetargetedCycle) -> str:
    """The gait file's text (the shipped form; human conventions)."""
    cols = [GAIT_PCT_COLUMN, *GAIT_ANGLE_COLUMNS]
    data = [cycle.pct] + [_SIGN[g] * cycle.robot_deg[g] for g in _GROUPS]
    cols += [f"human_{c}" for c in GAIT_ANGLE_COLUMNS]
    data += [_SIGN[g] * cycle.human_deg[g] for g in _GROUPS]
    cols.append("robot_vgrf_r_bw")
    data.append(cycle.robot_vgrf_bw)
    if cycle.human_vgrf_bw is not None:
        cols.append(GAIT_VGRF_COLUMN)
        data.append(np.maximum(cycle.human_vgrf_bw, 0.0))
    rows = [",".join(cols)]
    rows += [",".join(f"{v:.4f}" if k else f"{v:g}" for k, v in enumerate(col)) for col in np.column_stack(data)]
    return "\n".join(rows) + "\n"


def provenance(source: Path, task, cycle: RetargetedCycle, metrics, problem_name: str, robot: str) -> dict:
    """The ``.meta.json`` of a retargeted gait file."""
    src_meta = source.with_name(source.stem + ".meta.json")
    try:
        src_source = str(json.loads(src_meta.read_text(encoding="utf-8"))["source"])
    except (OSError, ValueError, KeyError, TypeError):
        src_source = "no provenance file beside it"
    g = metrics.gait
    return {
        "file": "",
        "description": (f"One running cycle of {robot}'s right leg (0 % = its touch-down), retargeted by biped_ocp "
                        f"from the human cycle '{source.name}': the periodic running of the robot closest to the "
                        "human angles (weighted mean square distance, human cycle aligned by foot strike and toe-off)"),
        "source": f"retargeted from {source.name} (its source: {src_source})",
        "source_file": str(source),
        "source_sha256": hashlib.sha256(source.read_bytes()).hexdigest(),
        "problem": problem_name,
        "task": {"speed_m_per_s": task.speed_m_per_s, "cycle_s": task.cycle_s, "scaling": task.scaling,
                 "factor": task.factor, "human_speed_m_per_s": task.human_speed_m_per_s,
                 "human_cycle_s": task.human_cycle_s, "human_toe_off_pct": task.toe_off_pct,
                 "human_toe_off_from": task.toe_off_source, "robot_leg_m": task.robot_leg_m,
                 "human_leg_m": task.human_leg_m, "max_touchdown_speed_m_per_s": task.max_touchdown_speed_m_per_s},
        "weights_per_deg2": {gr: float(task.weights.get(gr, 1.0)) for gr in _GROUPS},
        "changes_deg": {gr: {k: round(v, 3) for k, v in c.items()} for gr, c in cycle.changes_deg.items()},
        "changes_note": "robot minus human angle (robot conventions: knee negative in flexion) over the cycle",
        "robot": {"speed_m_per_s": g.average_speed_m_per_s, "cycle_s": metrics.cycle_time_s,
                  "step_length_m": g.step_length_m, "flight_time_per_step_s": g.flight_time_per_step_s,
                  "toe_off_pct": cycle.toe_off_pct, "peak_vertical_grf_bw": g.peak_vertical_grf_bw},
        "columns": {"human_*": "the human's angles at the same instants (ignored by the reader)",
                    "robot_vgrf_r_bw": "the optimum's right-foot vertical GRF [BW] (ignored by the reader)",
                    GAIT_VGRF_COLUMN: "the source's human vertical GRF at the aligned phase (if the source has it)"},
        "license": "derived from the source file: its license applies (shipped data: CC BY 4.0, see README.md)",
    }


def write_gait(folder: Path, stem: str, cycle: RetargetedCycle, meta: dict) -> Path:
    """Write ``<stem>.csv`` and ``<stem>.meta.json`` into ``folder``; returns the CSV's path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{stem}.csv"
    path.write_text(gait_csv(cycle), encoding="utf-8")
    path.with_name(f"{stem}.meta.json").write_text(json.dumps({**meta, "file": path.name}, indent=1) + "\n",
                                                   encoding="utf-8")
    return path
