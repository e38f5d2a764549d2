"""The limits as OCP constraints: the same definitions (:mod:`.definitions`) on CasADi expressions.

For a limit and a joint's signals at the OCP's nodes (CasADi columns, e.g. the plant's named outputs
``plant.outputs`` mapped over the nodes, see :mod:`.definitions` for the signal names), with the
quadrature weights of the nodes:

* ``peak`` limits: ``lower <= expr <= upper`` at every node, expr the per-node signal (N x 1) and
  the bounds -rating, +rating;
* ``rms`` limits: one constraint over the cycle, expr = mean(signal^2), upper = rating^2;
* ``steady_state`` limits: one constraint, expr = the demand (e.g. the winding's temperature rise),
  upper = the rating.

Their utilization is :meth:`Limit.utilization` of the same signals, a CasADi expression too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_ocp.limits.definitions import LIMITS
from biped_ocp.limits.ratings import JointRatings, RobotRatings


@dataclass(frozen=True)
class LimitConstraint:
    """One limit as a constraint group ``lower <= expr <= upper``.

    Attributes
    ----------
    name : str
        The limit's name (the group's name in the OCP).
    expr : casadi.SX or casadi.MX
        Per node (N x 1) when ``pointwise``, else a scalar.
    lower, upper : float
        Bounds [unit of expr].
    pointwise : bool
        One row per node (peak limits) or one row for the cycle.
    rating : float
        The rating [unit of the limit].
    source : str
        Where the rating comes from.
    """

    name: str
    expr: Any
    lower: float
    upper: float
    pointwise: bool
    rating: float
    source: str


def constraint(name: str, signals: Mapping[str, Any], weights: np.ndarray,
               ratings: JointRatings | RobotRatings) -> LimitConstraint | None:
    """The limit ``name`` as a constraint on ``signals`` (None when it is not rated: the OCP then
    imposes nothing and says "not rated").

    Parameters
    ----------
    name : str
        A limit of :data:`biped_ocp.limits.LIMITS` of kind peak, rms or steady_state.
    signals : Mapping[str, casadi expression]
        The signals the limit reads (:attr:`Limit.inputs`), one column of N nodes each.
    weights : ndarray (N,)
        Quadrature weights of the nodes [s] (sum: the cycle's duration).
    ratings : JointRatings or RobotRatings
    """
    lim = LIMITS[name]
    rating = ratings[name]
    if not rating.rated:
        return None
    if lim.kind == "peak":
        expr = lim.signal(signals, weights, ratings)
        return LimitConstraint(name, expr, -rating.value, rating.value, True, rating.value, rating.source)
    if lim.kind == "rms":
        from biped_ocp.limits import ops

        expr = ops.mean_square(lim.signal(signals, weights, ratings), weights)
        return LimitConstraint(name, expr, -math.inf, rating.value ** 2, False, rating.value, rating.source)
    if lim.kind == "steady_state":
        expr = lim.demand(signals, weights, ratings)
        return LimitConstraint(name, expr, -math.inf, rating.value, False, rating.value, rating.source)
    raise ValueError(f"limit {name!r} ({lim.kind}) has no constraint form; the OCP imposes it by its own groups")
