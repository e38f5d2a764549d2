"""The units' ratings imposed on the OCP: every limit of :mod:`biped_ocp.limits` that the units rate,
as named constraint groups on the transcription's points, with the same formulas.

For the kept joints of the transcribed model (one leg mirrored, or both) the signals of
:mod:`biped_ocp.limits.definitions` are taken at the collocation points: the voltage (the control,
whose hard bound is the ``voltage`` group), the current, the motor speed, the spring torque and the
spring deflection. Every group is affine in the plant's values at the points (so the NLP keeps its
per-point derivatives); per limit kind:

* ``peak``: ``-rating <= signal <= rating`` at every point (the limit's own per-point signal);
* ``rms``: the signal is c x for one plant output x (the definition evaluated on x = 1 gives c):
  ``c^2 int x^2 dt <= rating^2 T`` over the cycle T (the transcription's quadrature; both legs of a
  half-cycle running OCP counted);
* ``winding_temperature``: the periodic steady state's peak temperature rise of
  :mod:`biped_ocp.limits.thermal` grows with the cycle's mean square current, so the rating is a
  largest mean square current m_max (solved once from the same formula, with the ripple of the
  longest cycle the problem allows: an upper estimate): ``int i^2 dt <= m_max T``;
* ``supply_voltage``: where the winding's thermal data are known, |U + (R(T_max) - R) i| <= U_max at
  every point, with the winding at its rated maximum temperature T_max; with the ``voltage`` group's
  |U| <= U_max this holds for every winding temperature up to T_max (the set of resistances meeting
  it is an interval), so it implies the definition's rule at the steady-state temperature.

A limit the units do not rate is not imposed, and one switched off in the problem file
(``ocp.constraints.ratings.not_imposed``) neither: both are listed with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca

from biped_ocp.limits import LIMITS, UnitRatings, thermal
from biped_ocp.limits.definitions import JOINT_LIMITS

#: Joint limits the OCP imposes through their own group kinds (the rest are ``peak`` or ``rms``).
_OWN_FORM = ("supply_voltage", "winding_temperature")


@dataclass(frozen=True)
class RatingGroup:
    """One limit as the OCP's constraint group over the kept joints that rate it.

    Attributes
    ----------
    name : str
        The limit's name (the group's).
    expr : casadi.MX
        (rows, points) for a pointwise group, (rows, 1) for a cycle figure.
    lower, upper : list of float
        Bounds per row.
    scale : list of float
        The rating per row (the group's scale).
    joints : tuple of str
        Row labels.
    pointwise : bool
    description : str
    """

    name: str
    expr: ca.MX
    lower: list
    upper: list
    scale: list
    joints: tuple
    pointwise: bool
    description: str


def problem_unit_ratings(loaded, biped) -> UnitRatings:
    """The ratings of the problem's units on ``biped`` (catalog records where the problem names catalog
    keys, the driver, ``actuators.ratings`` and the checks: :func:`biped_ocp.limits.problem_ratings`)."""
    from biped_ocp.limits.problem import problem_catalog, problem_ratings

    return problem_ratings(loaded, biped, problem_catalog(loaded))


def imposed_table(ratings: UnitRatings | None, groups: tuple[str, ...], off: tuple[str, ...]) -> dict[str, str]:
    """limit -> what the OCP does with it, per joint group: the rating and its source, "not rated: ..."
    or "not imposed: ..." (switched off in the problem file)."""
    out = {}
    for lim in JOINT_LIMITS:
        for g in dict.fromkeys(groups):
            key = f"{g}: {lim.name}"
            if ratings is None:
                out[key] = "not imposed: no ratings for the units"
                continue
            r = ratings.joints[g][lim.name]
            if lim.name in off:
                out[key] = "not imposed: ocp.constraints.ratings.not_imposed"
            elif not r.rated:
                out[key] = r.source
            else:
                out[key] = f"{r.value:.6g} {r.unit} ({r.source})"
    return out


#: Plant outputs whose quadrature-weighted squares the point function gives (the RMS limits' integrands).
SQUARED_SIGNALS = ("current", "motor_speed", "spring_torque")


def needs_squares(ratings: UnitRatings | None, spec, groups: list[str]) -> bool:
    """Whether any RMS or winding limit is rated and imposed on ``groups`` (the point function then gives the
    weighted squares; a problem without one keeps the point function it had without ratings)."""
    if ratings is None or not spec.enabled:
        return False
    cycle = [lim.name for lim in JOINT_LIMITS if lim.kind != "peak" and lim.name not in spec.not_imposed]
    return any(ratings.joints[g][name].rated for g in groups for name in cycle)


def rating_groups(ocp, off: tuple[str, ...]) -> list[RatingGroup]:
    """The constraint groups of every rated, imposed joint limit of ``ocp`` (a transcribed PeriodicOcp)."""
    ratings: UnitRatings = ocp.ratings
    pts, outs, view = ocp.disc.points, ocp.outs, ocp.view
    groups = [ocp.biped.groups[k] for k in view.joints]
    n_p = ocp.p_expr[ocp.plant.p["lever_ratio"]][list(view.joints)]
    signals = []
    for i, g in enumerate(groups):
        r = ratings.joints[g]
        signals.append((r if not ocp.design else replace(r, n_p=n_p[i]),
                        {"voltage": pts.u[i, :], "current": outs["current"][i, :],
                         "motor_speed": outs["motor_speed"][i, :], "spring_torque": outs["spring_torque"][i, :],
                         "deflection": pts.x[ocp.th_rows[i], :] - pts.x[ocp.q_rows[i], :]}))
    squares = ({name: ocp._cycle_sum(ocp.at(f"weighted_{name}_sq")) for name in SQUARED_SIGNALS}
               if needs_squares(ratings, ocp.spec.constraints.ratings, groups) else {})
    longest = ocp.spec.cycle.duration_s or ocp.spec.cycle.longest
    out = []
    for lim in JOINT_LIMITS:
        if lim.name in off:
            continue
        rows = [i for i, (r, _) in enumerate(signals) if r[lim.name].rated]
        if not rows:
            continue
        if lim.name == "winding_temperature":
            out.append(_winding_group(ocp, signals, rows, squares["current"], longest, view.joint_names))
        elif lim.name == "supply_voltage":
            group = _supply_group(signals, rows, view.joint_names)
            if group is not None:
                out.append(group)
        elif lim.kind == "peak":
            out.append(_peak_group(lim.name, signals, rows, view.joint_names))
        else:
            out.append(_rms_group(ocp, lim.name, signals, rows, squares, view.joint_names))
    return out


def _peak_group(name: str, signals: list, rows: list[int], joints: tuple) -> RatingGroup:
    lim = LIMITS[name]
    per_point = ca.vertcat(*[lim.signal(signals[i][1], None, signals[i][0]) for i in rows])
    rating = [signals[i][0][name].value for i in rows]
    return RatingGroup(name, per_point, [-v for v in rating], rating, rating, tuple(joints[i] for i in rows), True,
                       f"{lim.title}: {lim.formula} <= 1 at every point")


def _rms_group(ocp, name: str, signals: list, rows: list[int], squares: dict, joints: tuple) -> RatingGroup:
    """c^2 int x^2 dt - rating^2 T <= 0 per joint, the limit's signal being c x (c from the definition at x = 1)."""
    lim = LIMITS[name]
    (base,) = lim.inputs
    exprs, scale = [], []
    for i in rows:
        r = signals[i][0]
        c = lim.signal({base: 1.0}, None, r)
        rating = r[name].value
        exprs.append(c ** 2 * squares[base][i] - rating ** 2 * ocp.period)
        scale.append(rating ** 2 * ocp.t_guess)
    return RatingGroup(name, ca.vertcat(*exprs), [-ca.inf] * len(rows), [0.0] * len(rows), scale,
                       tuple(joints[i] for i in rows), False,
                       f"{lim.title}: {lim.formula} <= 1 over the cycle (int signal^2 dt - rating^2 T [{lim.unit}^2 s])")


def largest_mean_square_current(r, cycle_s: float) -> float:
    """The mean square current [A^2] at which the winding's periodic steady-state peak rise
    (:func:`biped_ocp.limits.thermal.peak_winding_temperature`, ripple of a ``cycle_s`` cycle) reaches
    its rating (bisection to 1e-12 relative; the rise grows with the mean square)."""
    t = r.thermal
    rating = r["winding_temperature"].value

    def rise(m: float) -> float:
        return float(thermal.peak_winding_temperature(m, t.resistance_25, t.rth1, t.rth2, t.tau_w, t.ambient_c,
                                                      cycle_s)) - t.ambient_c

    lo, hi = 0.0, 1.0
    while rise(hi) < rating:
        lo, hi = hi, 2.0 * hi
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rise(mid) < rating else (lo, mid)
    return lo


def _winding_group(ocp, signals: list, rows: list[int], current_sq, cycle_s: float, joints: tuple) -> RatingGroup:
    lim = LIMITS["winding_temperature"]
    m_max = [largest_mean_square_current(signals[i][0], cycle_s) for i in rows]
    expr = ca.vertcat(*[current_sq[i] - m * ocp.period for i, m in zip(rows, m_max)])
    return RatingGroup(lim.name, expr, [-ca.inf] * len(rows), [0.0] * len(rows), [m * ocp.t_guess for m in m_max],
                       tuple(joints[i] for i in rows), False,
                       f"{lim.title}: {lim.formula} <= 1 (as int i^2 dt <= m_max T; m_max "
                       + ", ".join(f"{m:.4g}" for m in m_max) + " A^2)")


def _supply_group(signals: list, rows: list[int], joints: tuple) -> RatingGroup | None:
    """|U + (R(T_max) - R) i| <= U_max at every point, for the joints whose winding's thermal data are known
    (None: none; the ``voltage`` group's bound on U is then the whole rule)."""
    hot = [i for i in rows if signals[i][0].thermal.known and signals[i][0]["winding_temperature"].rated]
    if not hot:
        return None
    lim = LIMITS["supply_voltage"]
    exprs = []
    for i in hot:
        r, s = signals[i]
        t = r.thermal
        t_max = t.ambient_c + r["winding_temperature"].value
        rise = float(thermal.resistance_at(t.resistance_25, t_max)) - t.simulated_resistance
        exprs.append(lim.signal({**s, "resistance_rise": rise}, None, r))  # U + rise i
    rating = [signals[i][0]["supply_voltage"].value for i in hot]
    return RatingGroup(lim.name, ca.vertcat(*exprs), [-v for v in rating], rating, rating,
                       tuple(joints[i] for i in hot), True,
                       f"{lim.title}: |U + (R(T_max) - R) i| / U_max <= 1 at every point (winding at its rated maximum)")
