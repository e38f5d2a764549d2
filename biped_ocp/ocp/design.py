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

import itertools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from biped_ocp.model.biped import BipedModel
from biped_ocp.model.plant import Plant
from biped_ocp.ocp.nlp import Nlp
from biped_ocp.spec.ocp import Design
from biped_ocp.spec.problem import Pipeline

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


def design_parameters(nlp: Nlp, p: ca.MX, entries: tuple[DesignEntry, ...]) -> tuple[ca.MX, ca.MX | None]:
    """The plant parameter expression ``p`` with the design entries substituted by ``exp(y)``, and ``y``.

    Creates the block :data:`BLOCK` (one log variable per entry, bounded by the log bounds, guess
    the log of the start) on ``nlp``; returns ``(p, None)`` when ``entries`` is empty.
    """
    if not entries:
        return p, None
    lo = np.log([e.lower for e in entries])
    hi = np.log([e.upper for e in entries])
    y = nlp.variable(BLOCK, (len(entries), 1), lb=lo, ub=hi, scale=1.0, guess=np.log([e.start for e in entries]))
    return substitute_design(p, y, entries), y


def substitute_design(p, y, entries: tuple[DesignEntry, ...]):
    """``p`` (column, MX or SX) with the rows of each entry replaced by ``exp(y_e)``."""
    n = int(p.shape[0])
    owner = {r: k for k, e in enumerate(entries) for r in e.rows}
    keep = ca.DM([0.0 if r in owner else 1.0 for r in range(n)])
    place = np.zeros((n, len(entries)))
    for r, k in owner.items():
        place[r, k] = 1.0
    return keep * p + ca.DM(place) @ ca.exp(y)


def with_design_inputs(fun: ca.Function, entries: tuple[DesignEntry, ...]) -> ca.Function:
    """The point function ``fun(z, p)`` as ``fun_d((z, y), p) = fun(z, p with the design exp(y))``.

    The NLP's point functions need their inputs affine in the decision variables and their
    parameter independent of them (for the per-point Hessian and Jacobian): the log design ``y``,
    repeated at every point, is then one more input of each point, and the substitution happens
    inside the compiled point function.
    """
    z = ca.SX.sym("z", int(fun.size1_in(0)))
    y = ca.SX.sym("y", len(entries))
    p = ca.SX.sym("p", int(fun.size1_in(1)))
    out = fun(z, substitute_design(p, y, entries))
    return ca.Function(f"{fun.name()}_with_design", [ca.vertcat(z, y), p], [out], ["z", "p"], ["rows"])


def design_values(entries: tuple[DesignEntry, ...], log_values: np.ndarray) -> dict[str, float]:
    """Label -> value [parameter unit] of a solution's log design block."""
    y = np.asarray(log_values, dtype=float).ravel()
    return {e.label: float(math.exp(v)) for e, v in zip(entries, y)}


def round_lever_ratio(value: float, choices: list[float]) -> float:
    """The available lever ratio nearest to ``value`` in log (a ratio 2.4 -> 2, 2.5 -> 3 of [2, 3])."""
    return float(min(choices, key=lambda c: (abs(math.log(c / value)), c)))


def discrete_neighbours(entries: tuple[DesignEntry, ...], relaxed: dict[str, float],
                        choices: list[float]) -> list[dict[str, float]]:
    """The discrete lever-ratio designs around a relaxed optimum, nearest (in log) first.

    Per lever-ratio entry, the available ratios within its bounds just below and just above the
    relaxed value (one where the value is available to 1e-6); every combination of these.

    Returns
    -------
    list of dict
        Entry label -> n_p [1], for the lever-ratio entries only.
    """
    options = []
    for e in entries:
        if e.kind != "lever_ratio":
            continue
        v = relaxed[e.label]
        allowed = sorted(c for c in choices if e.lower * (1 - 1e-9) <= c <= e.upper * (1 + 1e-9)) or [
            round_lever_ratio(v, choices)]
        exact = [c for c in allowed if abs(math.log(c / v)) < 1e-6]
        below = [c for c in allowed if c <= v]
        above = [c for c in allowed if c >= v]
        near = exact or sorted({*(below[-1:]), *(above[:1])})
        options.append([(e.label, c) for c in near])
    combos = [dict(c) for c in itertools.product(*options)]
    return sorted(combos, key=lambda d: sum(math.log(v / relaxed[k]) ** 2 for k, v in d.items()))


#: The rule by which step 3's motor PD gains follow a changed design (said in the report).
GAINS_RULE = ("step-3 motor PD gains scaled per joint by the reflected inertia I* = (n_g n_p)^2 (I_m + I_g) of the "
              "design over the problem's own: kp and kd in proportion to I*, which keeps the motor loop's natural "
              "frequency sqrt(kp / I*) and damping ratio kd / (2 sqrt(kp I*)) of the problem's gains")


def design_gains(settings: Pipeline, reference: BipedModel, design: BipedModel) -> Pipeline:
    """The pipeline settings with the motor PD gains of :data:`GAINS_RULE` for ``design``.

    Parameters
    ----------
    settings : Pipeline
        The problem's pipeline settings (gains tuned for ``reference``).
    reference, design : BipedModel
        The problem's own model and the changed design's (same joints and groups).
    """
    ratio: dict[str, float] = {}
    for g, ref, new in zip(reference.groups, reference.units, design.units):
        ratio[g] = new.reflected_inertia / ref.reflected_inertia
    pd = settings.motor_pd
    gains = pd.model_copy(update={"kp": {g: float(v) * ratio.get(g, 1.0) for g, v in pd.kp.items()},
                                  "kd": {g: float(v) * ratio.get(g, 1.0) for g, v in pd.kd.items()}})
    return settings.model_copy(update={"motor_pd": gains})
