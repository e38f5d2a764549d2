"""Elastic mode: name the constraint groups that make an OCP infeasible (one slack per group).

Every inequality group and every bound group (the voltage limit, the joint ranges) is softened, so
a bound no motion can keep is named as well. The solve has the problem's iteration limit
(``ocp.solver.max_iter``, the deterministic bound) and its wall-time limit as the backstop.
"""

from __future__ import annotations

from biped_ocp.ocp.nlp import SolveResult, elastic_copy
from biped_ocp.ocp.outcome import ElasticDiagnosis


def solve_elastic(ocp, start: SolveResult) -> ElasticDiagnosis:
    """Solve the elastic form of ``ocp`` from ``start``; slack [scaled group unit] per softened group.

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
    return ElasticDiagnosis(status=res.status, iterations=res.iterations, penalty=penalty,
                            slack={g: float(res.values[name].ravel()[0]) for g, name in slacks.items()})
