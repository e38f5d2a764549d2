"""Co-design parameters inside the NLP: the plant's parameter vector as an expression of design variables.

Without a design section the NLP's plant parameters are the NLP parameter ``p`` itself. With one,
each co-design entry (spring stiffness K or lever ratio n_p of one joint group) is a decision
variable ``y`` (the block ``log_design``), and the plant sees

    p_plant = p  with  p_plant[k] = exp(y_e)  for every actuated joint k of entry e's group,

so left and right joints of a group share one variable, the log-scaling keeps K (hundreds of
N m/rad) and n_p (a few) at O(1) steps, and every expression built on ``p_plant`` (residual,
outputs, costs, the gearhead torque ``tau_m* / n_p``) follows the design.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from biped_ocp.model.biped import BipedModel
from biped_ocp.model.plant import Plant
from biped_ocp.ocp.nlp import Nlp
from biped_ocp.spec.ocp import Design

#: Design kinds: spec field -> (plant parameter block, label, SI unit).
KINDS: dict[str, tuple[str, str, str]] = {
    "stiffness_nm_per_rad": ("stiffness", "K", "N m/rad"),
    "lever_ratio": ("lever_ratio", "n_p", "1"),
}

#: Name of the NLP's block of log design variables.
BLOCK = "log_design"


@dataclass(frozen=True)
class DesignEntry:
    """One co-design variable.

    Attributes
    ----------
    kind : str
        Plant parameter block (``stiffness`` or ``lever_ratio``).
    group : str
        Joint group.
    label : str
        ``K[knee]``, ``n_p[hip]``.
    unit : str
    lower, upper, start : float
        Bounds and initial value (the problem's own unit) in the parameter's unit.
    rows : tuple of int
        Entries of the plant's parameter vector it sets.
    """

    kind: str
    group: str
    label: str
    unit: str
    lower: float
    upper: float
    start: float
    rows: tuple[int, ...]


def design_entries(design: Design, plant: Plant, biped: BipedModel) -> tuple[DesignEntry, ...]:
    """The design variables of a problem in a fixed order (kind, then the robot's group order)."""
    p0 = plant.p_value()
    lay = plant.p
    out = []
    order = list(dict.fromkeys(biped.groups))
    for field, (block, short, unit) in KINDS.items():
        ranges = getattr(design, field)
        for g in sorted(ranges, key=order.index):
            rows = tuple(lay[block].start + i for i, gi in enumerate(biped.groups) if gi == g)
            start = float(p0[rows[0]])
            r = ranges[g]
            out.append(DesignEntry(block, g, f"{short}[{g}]", unit, float(r.min), float(r.max),
                                   min(max(start, float(r.min)), float(r.max)), rows))
    return tuple(out)


def design_parameters(nlp: Nlp, p: ca.MX, entries: tuple[DesignEntry, ...]) -> ca.MX:
    """The plant parameter expression: ``p`` with the design entries substituted by ``exp(y)``.

    Creates the block :data:`BLOCK` (one log variable per entry, bounded by the log bounds, guess
    the log of the start) on ``nlp``; returns ``p`` unchanged when ``entries`` is empty.
    """
    if not entries:
        return p
    lo = np.log([e.lower for e in entries])
    hi = np.log([e.upper for e in entries])
    y = nlp.variable(BLOCK, (len(entries), 1), lb=lo, ub=hi, scale=1.0, guess=np.log([e.start for e in entries]))
    n = int(p.shape[0])
    owner = {r: k for k, e in enumerate(entries) for r in e.rows}
    keep = ca.DM([0.0 if r in owner else 1.0 for r in range(n)])
    place = np.zeros((n, len(entries)))
    for r, k in owner.items():
        place[r, k] = 1.0
    return keep * p + ca.DM(place) @ ca.exp(y)


def design_values(entries: tuple[DesignEntry, ...], log_values: np.ndarray) -> dict[str, float]:
    """Label -> value [parameter unit] of a solution's log design block."""
    y = np.asarray(log_values, dtype=float).ravel()
    return {e.label: float(math.exp(v)) for e, v in zip(entries, y)}


def round_lever_ratio(value: float, choices: list[float]) -> float:
    """The available lever ratio nearest to ``value`` in log (a ratio 2.4 -> 2, 2.5 -> 3 of [2, 3])."""
    return float(min(choices, key=lambda c: (abs(math.log(c / value)), c)))
