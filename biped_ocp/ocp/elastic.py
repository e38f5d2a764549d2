"""Elastic mode: name the constraint groups that make an OCP infeasible (one slack per group).

Every inequality group and every bound group (the voltage limit, the joint ranges) is softened, so
a bound no motion can keep is named as well. The solve has the problem's iteration limit
(``ocp.solver.max_iter``, the deterministic bound) and its wall-time limit as the backstop.
"""

from __future__ import annotations

import re

import numpy as np

from biped_ocp.ocp.nlp import Nlp, SolveResult, elastic_copy
from biped_ocp.ocp.outcome import ElasticDiagnosis

#: The unit a group's description names last, as in "contact points above the ground [m]".
_UNIT = re.compile(r"\[([^\[\]]+)\]")


def solve_elastic(ocp, start: SolveResult) -> ElasticDiagnosis:
    """Solve the elastic form of ``ocp`` from ``start``; slack per softened group, scaled and physical.

    Parameters
    ----------
    ocp : PeriodicOcp
    start : SolveResult
        The failed solve (its point starts the elastic one).

    Returns
    -------
    ElasticDiagnosis
    """
    penalty = ocp.spec.elastic.penalty
    nlp, slacks = elastic_copy(ocp.nlp, penalty, start)
    s = ocp.spec.solver
    res = nlp.solve({"ipopt.tol": s.tol, "ipopt.max_iter": s.max_iter, "ipopt.print_level": s.print_level,
                     "ipopt.mu_strategy": "adaptive", "ipopt.max_wall_time": s.max_wall_time_s})
    slack = {g: float(res.values[name].ravel()[0]) for g, name in slacks.items()}
    physical, units = physical_slacks(nlp, slack)
    return ElasticDiagnosis(status=res.status, iterations=res.iterations, penalty=penalty, slack=slack,
                            physical=physical, units=units)


def physical_slacks(elastic: Nlp, slack: dict[str, float]) -> tuple[dict[str, float], dict[str, str]]:
    """Each group's slack in the group's physical unit, and that unit where the description names it.

    A slack ``s`` [1] relaxes row ``r`` of its group by ``s * scale[r]`` (:func:`~biped_ocp.ocp.nlp.elastic_copy`):
    the physical slack is the largest of these, the relaxation of the group's limit that the elastic
    solve needed. The unit is the last ``[...]`` of the group's description ("" when there is none).

    Parameters
    ----------
    elastic : Nlp
        The elastic form (its groups carry the softened groups' scales and descriptions).
    slack : dict of str -> float
        Slack per softened group [1] (scaled).

    Returns
    -------
    physical : dict of str -> float
        [the group's unit]
    units : dict of str -> str
    """
    groups = {g.name: g for g in elastic._groups}
    physical, units = {}, {}
    for name, value in slack.items():
        g = groups[name]
        physical[name] = float(value * np.max(np.abs(g.scale)))
        found = _UNIT.findall(g.description)
        units[name] = found[-1] if found else ""
    return physical, units
