"""Every limit evaluated on numbers, and the one design verdict made of them.

:func:`joint_uses` and :func:`robot_uses` evaluate the limits of :mod:`.definitions` on numeric
signals and return :class:`~biped_ocp.results.LimitUse` rows; :func:`worst_leg` keeps the worse
leg of each joint group; :func:`design_verdict` makes the verdict: feasible when every mandatory
limit is rated and every utilization is <= 1; margin = 1 - the largest utilization; binding = the
limit with that utilization. A limit without a rating is "not rated", listed, never passed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from biped_ocp.limits.definitions import JOINT_LIMITS, LIMIT_NAMES, LIMITS, MANDATORY, ROBOT_LIMITS, TRACKING
from biped_ocp.limits.ratings import JointRatings, Rating, RobotRatings
from biped_ocp.results import CheckResult, DesignVerdict, LimitUse, Verdicts, margin_text

_MANDATORY_NAMES = frozenset(n for group in MANDATORY for n in group)


def use(name: str, where: str, demand: float, rating: Rating) -> LimitUse:
    """One row: ``demand`` [rating.unit] against ``rating``."""
    lim = LIMITS[name]
    demand = float(demand)
    if not rating.rated:
        return LimitUse(name, where, demand, math.nan, rating.unit, math.nan, "not rated", rating.source,
                        name in _MANDATORY_NAMES)
    if lim.inverse:
        util = rating.value / demand if demand > 0 else math.inf
    else:
        util = demand / rating.value
    status = "ok" if util <= 1.0 else "exceeded"
    return LimitUse(name, where, demand, rating.value, rating.unit, float(util), status, rating.source,
                    name in _MANDATORY_NAMES)


def joint_uses(signals: Mapping[str, np.ndarray], weights: np.ndarray, ratings: JointRatings,
               robot: RobotRatings | None = None, where: str | None = None) -> list[LimitUse]:
    """Every joint limit (and the tracking check, with ``robot``) on one joint's numeric signals.

    Parameters
    ----------
    signals : Mapping[str, ndarray (N,)]
        ``voltage`` [V], ``current`` [A], ``motor_speed`` [rad/s], ``spring_torque`` [N m],
        ``deflection`` [rad], ``tracking`` [rad] (the last two optional: not rated without them).
    weights : ndarray (N,)
        Quadrature weights [s] (:func:`biped_ocp.limits.ops.trapezoid_weights`).
    ratings : JointRatings
    robot : RobotRatings, optional
        For the tracking check.
    where : str, optional
        Row label (default ``ratings.group``).
    """
    where = where or ratings.group
    out = []
    for lim in JOINT_LIMITS:
        rating = ratings[lim.name]
        if any(k not in signals for k in lim.inputs):
            rating = Rating(math.nan, rating.unit, "not rated: the trajectory has no " + "/".join(lim.inputs))
            out.append(use(lim.name, where, math.nan, rating))
            continue
        out.append(use(lim.name, where, lim.demand(signals, weights, ratings), rating))
    if robot is not None and "tracking" in signals:
        out.append(use(TRACKING.name, where, TRACKING.demand(signals, weights, robot), robot[TRACKING.name]))
    return out


def robot_uses(signals: Mapping[str, Any], weights: np.ndarray, ratings: RobotRatings) -> list[LimitUse]:
    """The robot's limits: bus voltage (``net_power`` [W], ``time`` [s]), peak GRF (``grf_bw``
    (N, feet) [BW]) and stances (``stances_per_foot``: foot -> count); a missing signal is not rated."""
    out = []
    for lim in ROBOT_LIMITS:
        rating = ratings[lim.name]
        if any(k not in signals for k in lim.inputs):
            out.append(use(lim.name, "robot", math.nan,
                           Rating(math.nan, rating.unit, "not rated: no " + "/".join(lim.inputs))))
            continue
        demand = lim.demand(signals, weights, ratings) if rating.rated else math.nan
        out.append(use(lim.name, "robot", demand, rating))
    return out


def worst_leg(rows: Iterable[LimitUse]) -> list[LimitUse]:
    """One row per (where, name): the larger utilization (NaN-aware: a rated row beats an unrated
    one; between unrated rows the larger demand), in first-seen order."""
    best: dict[tuple[str, str], LimitUse] = {}
    for row in rows:
        key = (row.where, row.name)
        old = best.get(key)
        if old is None or _worse(row, old):
            best[key] = row
    return list(best.values())


def _worse(a: LimitUse, b: LimitUse) -> bool:
    if math.isnan(b.utilization):
        return not math.isnan(a.utilization) or (a.demand > b.demand)
    return not math.isnan(a.utilization) and a.utilization > b.utilization


def design_verdict(rows: Iterable[LimitUse]) -> DesignVerdict:
    """The verdict of a design from its rows (every joint group and the robot).

    Returns
    -------
    DesignVerdict
        ``feasible`` when every utilization is <= 1 and each :data:`MANDATORY` group of every joint
        group has a rated limit; ``infeasible`` when a utilization exceeds 1; ``not rated`` otherwise.
        Margin 1 - the largest utilization (NaN if nothing is rated): feasible implies margin >= 0.
    """
    rows = sorted(rows, key=lambda r: (r.where == "robot", LIMIT_NAMES.index(r.name)))
    rated = [r for r in rows if not math.isnan(r.utilization)]
    worst = max(rated, key=lambda r: r.utilization, default=None)
    margin = 1.0 - worst.utilization if worst is not None else math.nan
    binding = f"{worst.where}: {worst.name}" if worst is not None else ""
    not_rated = tuple(f"{r.where}: {r.name}" for r in rows if r.status == "not rated")
    missing = _missing_mandatory(rows)
    exceeded = [r for r in rated if r.utilization > 1.0]
    if exceeded:
        status = "infeasible"
        reason = "exceeded: " + "; ".join(f"{r.where}: {r.name} {r.utilization:.3f}" for r in exceeded)
    elif missing:
        status = "not rated"
        reason = "no rating for " + "; ".join(missing) + " (every rated limit holds)"
    else:
        status, reason = "feasible", ""
    return DesignVerdict(status=status, margin=margin, binding=binding, limits=tuple(rows), not_rated=not_rated,
                         reason=reason)


def _missing_mandatory(rows: list[LimitUse]) -> list[str]:
    rated = {(r.where, r.name) for r in rows if not math.isnan(r.utilization)}
    groups = sorted({r.where for r in rows if r.where != "robot"}, key=[r.where for r in rows].index)
    out = []
    for where in groups:
        for names in MANDATORY:
            if not any((where, n) in rated for n in names):
                out.append(f"{where}: {' or '.join(names)}")
    return out


def not_assessed(reason: str) -> DesignVerdict:
    """The verdict when there is no trajectory to judge."""
    return DesignVerdict(status="not assessed", margin=math.nan, binding="", limits=(), reason=reason)


def check_results(verdict: DesignVerdict) -> tuple[CheckResult, ...]:
    """The verdict's rows as the report's named checks (passed None: not rated)."""
    out = []
    for r in verdict.limits:
        lim = LIMITS[r.name]
        passed = None if r.status == "not rated" else r.status == "ok"
        util = "not rated" if passed is None else f"utilization {r.utilization:.3f}"
        detail = f"{r.where}: {lim.title}, {lim.formula}; {util}"
        out.append(CheckResult(r.name, passed, r.demand, None if passed is None else r.rating, r.unit, r.where,
                               detail, r.source))
    return tuple(out)


def with_design(verdicts: Verdicts, verdict: DesignVerdict, groups: Mapping[str, str] | None = None) -> Verdicts:
    """``verdicts`` with the design verdict of the limits: status, reason and checks from ``verdict``
    (a simulation that is not ``ok`` keeps ``not assessed``); each joint's ``binding`` becomes the
    limit of highest utilization of its group (``groups``: actuated joint -> joint group)."""
    from dataclasses import replace

    if verdicts.status != "ok":
        return replace(verdicts, limits=verdict)
    if groups:
        worst: dict[str, LimitUse] = {}
        for r in verdict.limits:
            if not math.isnan(r.utilization) and (r.where not in worst or r.utilization > worst[r.where].utilization):
                worst[r.where] = r
        joints = tuple(replace(j, binding=worst[groups[j.joint]].name) if groups.get(j.joint) in worst else j
                       for j in verdicts.joints)
        verdicts = replace(verdicts, joints=joints)
    reason = ""
    if verdict.status != "feasible":
        reason = (f"The design is {verdict.status.upper()} for this motion (margin {margin_text(verdict.margin)}, binding "
                  f"{verdict.binding}): {verdict.reason}.")
    return replace(verdicts, design=verdict.status, design_reason=reason, design_checks=check_results(verdict),
                   limits=verdict)
