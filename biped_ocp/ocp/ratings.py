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
import numpy as np

from biped_ocp.limits import LIMITS, UnitRatings, thermal
from biped_ocp.limits.definitions import JOINT_LIMITS


@dataclass(frozen=True)
class RatingGroup:
    """One limit as the OCP's constraint group over the kept joints that rate it.

    The unit-dependent numbers of the group (an RMS rating, the winding's largest mean square
    current, the hot winding's resistance rise) are an NLP parameter and the peak ratings are the
    bounds, so another unit's ratings change the group without rebuilding (:func:`apply_ratings`).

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
    rows : tuple of int
        Kept-joint index of each row.
    parameter : str or None
        The NLP parameter holding the group's per-row numbers (None: the bounds are all).
    """

    name: str
    expr: ca.MX
    lower: list
    upper: list
    scale: list
    joints: tuple
    pointwise: bool
    description: str
    rows: tuple = ()
    parameter: str | None = None


def problem_unit_ratings(loaded, biped) -> UnitRatings:
    """The ratings of the problem's units on ``biped`` (catalog records where the problem names catalog
    keys, the driver, ``actuators.ratings`` and the checks: :func:`biped_ocp.limits.problem_ratings`)."""
    from biped_ocp.limits.problem import problem_catalog, problem_ratings

    return problem_ratings(loaded, biped, problem_catalog(loaded))


def imposed_table(ratings: UnitRatings | None, groups: tuple[str, ...], off: tuple[str, ...],
                  why_off: str = "ocp.constraints.ratings.not_imposed") -> dict[str, str]:
    """limit -> what the OCP does with it, per joint group: the rating and its source, "not rated: ..."
    or "not imposed: <why_off>" (switched off in the problem file)."""
    out = {}
    for lim in JOINT_LIMITS:
        for g in dict.fromkeys(groups):
            key = f"{g}: {lim.name}"
            if ratings is None:
                out[key] = "not imposed: no ratings for the units"
                continue
            r = ratings.joints[g][lim.name]
            if lim.name in off:
                out[key] = f"not imposed: {why_off}"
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


def _unit_signals(ocp) -> list[dict]:
    """The limits' input signals at the points per kept joint (a co-design's n_p-dependent signals come
    from the point function instead: :func:`design_signal_rows`)."""
    pts, outs = ocp.disc.points, ocp.outs
    return [{"voltage": pts.u[i, :], "current": outs["current"][i, :], "motor_speed": outs["motor_speed"][i, :],
             "spring_torque": outs["spring_torque"][i, :],
             "deflection": pts.x[ocp.th_rows[i], :] - pts.x[ocp.q_rows[i], :]}
            for i in range(len(ocp.view.joints))]


def _factor(lim, r) -> float:
    """c of a limit whose signal is c x for its one plant output x (the definition at x = 1) [1]."""
    (base,) = lim.inputs
    return float(lim.signal({base: 1.0}, None, r))


def _kept_ratings(ocp, ratings: UnitRatings) -> list:
    """The numeric ratings of each kept joint."""
    return [ratings.joints[ocp.biped.groups[k]] for k in ocp.view.joints]


def _hot(r) -> bool:
    """Whether the supply rule of a joint takes the hot winding (its thermal data and rating known)."""
    return bool(r.thermal.known and r["winding_temperature"].rated)


def _cycle_longest(ocp) -> float:
    """The longest cycle the problem allows [s] (the winding ripple's upper estimate)."""
    return ocp.spec.cycle.duration_s or ocp.spec.cycle.longest


def group_numbers(ocp, name: str, rows: tuple, kept: list) -> tuple[list, list, list]:
    """Bounds and parameter values of group ``name`` on ``rows`` for the numeric ratings ``kept``
    (a row whose limit the unit does not rate is unbounded).

    A peak or RMS limit whose signal is c x (c from the unit: 1 / n_p, k_t) bounds x by rating / c,
    so that the NLP's weights of the point values stay constants. Where c follows a co-design's
    variables (1 / n_p of a designed lever ratio), the point function gives the limit's signal c x
    itself (:func:`design_signal_rows`) and the bound is the rating.
    """
    lim, inf = LIMITS[name], ca.inf
    lower, upper, values = [], [], []
    for i in rows:
        r = kept[i]
        rated = r[name].rated and (name != "supply_voltage" or _hot(r))
        if name == "supply_voltage":  # |U + rise i| <= U_max as |U / rise + i| <= U_max / rise (rise > 0)
            rise = _resistance_rise(r) if rated else 0.0
            rated = rated and rise > 0.0
            v = r[name].value / rise if rated else inf
            lower.append(-v)
            upper.append(v)
            values.append(1.0 / rise if rated else 0.0)
            continue
        if name == "winding_temperature":
            lower.append(-inf)
            upper.append(0.0 if rated else inf)
            values.append(largest_mean_square_current(r, _cycle_longest(ocp)) if rated else 0.0)
            continue
        v = (r[name].value if follows_design(ocp, lim) else r[name].value / abs(_factor(lim, r))) if rated else inf
        if lim.kind == "peak":
            lower.append(-v)
            upper.append(v)
        else:
            lower.append(-inf)
            upper.append(0.0 if rated else inf)
            values.append(v if rated else 0.0)
    return lower, upper, values


def rating_groups(ocp, off: tuple[str, ...]) -> list[RatingGroup]:
    """The constraint groups of every rated, imposed joint limit of ``ocp`` (a transcribed PeriodicOcp)."""
    ratings: UnitRatings = ocp.ratings
    signals = _unit_signals(ocp)
    kept = _kept_ratings(ocp, ratings)
    groups = [ocp.biped.groups[k] for k in ocp.view.joints]
    squares = ({name: ocp._cycle_sum(ocp.at(f"weighted_{name}_sq")) for name in SQUARED_SIGNALS}
               if needs_squares(ratings, ocp.spec.constraints.ratings, groups) else {})
    names = ocp.view.joint_names
    out = []
    for lim in JOINT_LIMITS:
        if lim.name in off:
            continue
        rows = tuple(i for i, r in enumerate(kept) if r[lim.name].rated
                     and (lim.name != "supply_voltage" or _hot(r)))
        if not rows:
            continue
        lower, upper, values = group_numbers(ocp, lim.name, rows, kept)
        param = None
        if lim.name == "supply_voltage" or lim.kind != "peak":
            param = f"rating_{lim.name}"
            sym = ocp.nlp.parameter(param, len(rows), values)
        if lim.name == "winding_temperature":
            expr = _winding_expr(ocp, rows, squares["current"], sym)
        elif lim.name == "supply_voltage":
            expr = _supply_expr(signals, rows, sym)
        elif lim.kind == "peak":
            expr = _peak_expr(ocp, lim, signals, rows)
        else:
            expr = _rms_expr(ocp, lim.name, rows, squares, sym)
        scale = _scales(ocp, lim, upper, values)
        out.append(RatingGroup(lim.name, expr, lower, upper, list(scale), tuple(names[i] for i in rows),
                               lim.kind == "peak" or lim.name == "supply_voltage", _description(lim, values),
                               rows, param))
    return out


#: Scale of the supply rule's rows, U / (R(T_max) - R) + i [A] (the same for every unit).
SUPPLY_RULE_SCALE = 50.0
#: Reference magnitude of each plant signal a rating group bounds (its scale for IPOPT, the same for
#: every unit, so that an NLP reused for another unit solves the problem a fresh build would):
#: current [A], motor speed [rad/s], spring torque [N m], spring deflection [rad].
SIGNAL_SCALES = {"current": 5.0, "motor_speed": 500.0, "spring_torque": 10.0, "deflection": 0.5}


def _scales(ocp, lim, upper: list, values: list) -> list:
    """Row scales of a rating group: where the signal follows a co-design's n_p the rating's own; else the
    signal's reference magnitude (:data:`SIGNAL_SCALES`; the supply voltage for the supply rule), squared
    times the cycle's guess for the cycle integrals."""
    if lim.name == "supply_voltage":
        return [SUPPLY_RULE_SCALE] * len(upper)
    base = SIGNAL_SCALES[lim.inputs[0]] if lim.name != "winding_temperature" else SIGNAL_SCALES["current"]
    if lim.kind == "peak":
        return list(upper) if follows_design(ocp, lim) else [base] * len(upper)
    if follows_design(ocp, lim):
        return [v ** 2 * ocp.t_guess for v in values]
    return [base ** 2 * ocp.t_guess] * len(upper)


def _description(lim, values: list) -> str:
    if lim.name == "winding_temperature":
        return (f"{lim.title}: {lim.formula} <= 1 (as int i^2 dt <= m_max T; m_max "
                + ", ".join(f"{m:.4g}" for m in values) + " A^2)")
    if lim.name == "supply_voltage":
        return (f"{lim.title}: |U + (R(T_max) - R) i| / U_max <= 1 at every point (winding at its rated maximum; "
                "as |U / (R(T_max) - R) + i| <= U_max / (R(T_max) - R) [A])")
    if lim.kind == "peak":
        return f"{lim.title}: {lim.formula} <= 1 at every point"
    return f"{lim.title}: {lim.formula} <= 1 over the cycle (int signal^2 dt - rating^2 T [{lim.unit}^2 s])"


def follows_n_p(name: str) -> bool:
    """Whether a limit's signal is the spring torque over n_p (the gearhead torques: their bound on the
    spring torque is rating x n_p)."""
    return LIMITS[name].inputs == ("spring_torque",)


def follows_design(ocp, lim) -> bool:
    """Whether the factor c of a limit's signal c x follows the co-design's variables (1 / n_p of a
    designed lever ratio: the gearhead torques)."""
    return bool(ocp.design) and follows_n_p(lim.name) and any(e.kind == "lever_ratio" for e in ocp.design)


def design_signal_rows(ocp, outs: dict, p, wq) -> list[tuple[str, ca.SX]]:
    """The rows a co-design's point function adds: per limit whose factor follows the design, its
    signal c x at the point (``<limit>_signal``, per kept joint, c at the point's plant parameters
    ``p``) and, for an RMS limit, its quadrature-weighted square (``weighted_<limit>_sq``)."""
    if not ocp.design or ocp.ratings is None or not ocp.spec.constraints.ratings.enabled:
        return []
    joints = list(ocp.view.joints)
    n_p = p[ocp.plant.p["lever_ratio"]]
    out = []
    for lim in JOINT_LIMITS:
        if not follows_design(ocp, lim) or lim.name in ocp.spec.constraints.ratings.not_imposed:
            continue
        (base,) = lim.inputs
        sig = ca.vertcat(*[lim.signal({base: outs[base][i]}, None,
                                      replace(ocp.ratings.joints[ocp.biped.groups[k]], n_p=n_p[k]))
                           for i, k in enumerate(joints)])
        out.append((f"{lim.name}_signal", sig))
        if lim.kind != "peak":
            out.append((f"weighted_{lim.name}_sq", wq * sig**2))
    return out


def _peak_expr(ocp, lim, signals: list, rows: tuple) -> ca.MX:
    """x per joint at every point (bounded by rating / c); where c follows the design the signal c x
    from the point function (bounded by the rating)."""
    if follows_design(ocp, lim):
        return ocp.at(f"{lim.name}_signal")[list(rows), :]
    (base,) = lim.inputs
    return ca.vertcat(*[signals[i][base] for i in rows])


def _rms_expr(ocp, name: str, rows: tuple, squares: dict, rating: ca.MX) -> ca.MX:
    """int x^2 dt - (rating / c)^2 T per joint, the limit's signal being c x for its one plant output x
    (c from the definition at x = 1); where c follows the design int (c x)^2 dt - rating^2 T."""
    lim = LIMITS[name]
    (base,) = lim.inputs
    if follows_design(ocp, lim):
        sq = ocp._cycle_sum(ocp.at(f"weighted_{name}_sq"))
        return ca.vertcat(*[sq[i] - rating[j] ** 2 * ocp.period for j, i in enumerate(rows)])
    return ca.vertcat(*[squares[base][i] - rating[j] ** 2 * ocp.period for j, i in enumerate(rows)])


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


def _winding_expr(ocp, rows: tuple, current_sq, m_max: ca.MX) -> ca.MX:
    """int i^2 dt - m_max T per joint."""
    return ca.vertcat(*[current_sq[i] - m_max[j] * ocp.period for j, i in enumerate(rows)])


def _resistance_rise(r) -> float:
    """R(T_max) - R of a joint's winding [ohm]: at its rated maximum temperature, against the plant's."""
    t = r.thermal
    t_max = t.ambient_c + r["winding_temperature"].value
    return float(thermal.resistance_at(t.resistance_25, t_max)) - t.simulated_resistance


def _supply_expr(signals: list, rows: tuple, inverse_rise: ca.MX) -> ca.MX:
    """U / (R(T_max) - R) + i per hot joint: the definition's U + (R(T_max) - R) i divided by the rise (a
    unit's parameter, so that it multiplies the control, never a point value of the plant: the NLP's
    weights of those stay constants). Bounded by +-U_max / rise; with the ``voltage`` group's
    |U| <= U_max the rule holds for every winding temperature up to T_max."""
    return ca.vertcat(*[signals[i]["voltage"] * inverse_rise[j] + signals[i]["current"]
                        for j, i in enumerate(rows)])


def apply_ratings(ocp, ratings: UnitRatings) -> dict[str, str]:
    """Impose another unit's ratings on a built OCP (its rating groups' parameters and bounds; no rebuild).

    Returns ``"<group>: <limit>"`` -> why a limit the new unit rates is not imposed: the NLP has no
    row for it (the unit it was built for does not rate it there).
    """
    kept = _kept_ratings(ocp, ratings)
    built = {}
    for g in ocp.rating_groups:
        lower, upper, values = group_numbers(ocp, g.name, g.rows, kept)
        ocp.nlp.set_bounds(g.name, lb=np.array(lower), ub=np.array(upper))
        if g.parameter is not None:
            ocp.nlp.set_parameter(g.parameter, values)
        built[g.name] = {ocp.biped.groups[ocp.view.joints[i]] for i in g.rows}
    missing = {}
    off = ocp.spec.constraints.ratings.not_imposed
    for lim in JOINT_LIMITS:
        for group in dict.fromkeys(ocp.biped.groups[k] for k in ocp.view.joints):
            if lim.name in off or not ratings.joints[group][lim.name].rated:
                continue
            if group not in built.get(lim.name, ()):
                missing[f"{group}: {lim.name}"] = ("not imposed: the OCP was built for a unit that does not rate it "
                                                   "(judged after the re-simulation)")
    return missing
