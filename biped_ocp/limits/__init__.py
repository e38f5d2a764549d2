"""Every limit of a unit and of the robot, defined once; the one design verdict made of them.

Used by every verb (``run``, ``size``, ``compare``, ``batch``) to judge a trajectory, and by the OCP
to impose the same limits as constraints. Layout:

* :mod:`.definitions`: the limits (:data:`LIMITS`; name, formula, kind, signals read), written
  with :mod:`.ops` so that they take numpy arrays and CasADi expressions alike;
* :mod:`.ratings`: ratings with their sources (catalog records, driver, problem file, defaults);
  :mod:`.problem` builds them for a problem's design;
* :mod:`.thermal`: the winding's periodic steady-state temperature;
* :mod:`.verdict`: rows (:class:`~biped_ocp.results.LimitUse`) and the design verdict
  (:class:`~biped_ocp.results.DesignVerdict`);
* :mod:`.trajectory`: a pipeline result judged; :mod:`.constraints`: the OCP's constraint form.

Numeric use (a trajectory)::

    ratings = problem_ratings(loaded, biped, catalog)
    verdict = judge_pipeline(result, biped, ratings)   # .status, .margin, .binding, .limits

Symbolic use (the OCP; signals are CasADi columns over the nodes, ``w`` the quadrature weights)::

    r = ratings.joints["knee"]
    c = constraint("gearhead_peak_torque", {"spring_torque": tau_s}, w, r)   # -7.5 <= tau_s / n_p <= 7.5
    u = LIMITS["winding_temperature"].utilization({"current": i}, w, r)     # expression, <= 1
"""

from biped_ocp.limits.constraints import LimitConstraint, constraint
from biped_ocp.limits.definitions import JOINT_LIMITS, LIMIT_NAMES, LIMITS, MANDATORY, ROBOT_LIMITS, TRACKING, Limit
from biped_ocp.limits.problem import problem_ratings
from biped_ocp.limits.ratings import JointRatings, Rating, RobotRatings, UnitRatings, joint_ratings, robot_ratings
from biped_ocp.limits.thermal import COPPER_ALPHA
from biped_ocp.limits.trajectory import judge, judge_pipeline, output_signals, trajectory_uses, with_cycle
from biped_ocp.limits.verdict import design_verdict, joint_uses, not_assessed, robot_uses, worst_leg

__all__ = [
    "COPPER_ALPHA", "JOINT_LIMITS", "LIMITS", "LIMIT_NAMES", "MANDATORY", "ROBOT_LIMITS", "TRACKING", "JointRatings",
    "Limit", "LimitConstraint", "Rating", "RobotRatings", "UnitRatings", "constraint", "design_verdict",
    "joint_ratings", "joint_uses", "judge", "judge_pipeline", "not_assessed", "output_signals", "problem_ratings",
    "robot_ratings", "robot_uses", "trajectory_uses", "with_cycle", "worst_leg",
]
