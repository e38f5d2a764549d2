"""Periodic optimal control of the elastic biped: hopping with a flight phase, or tracking a reference.

The OCP reads like the math:

- states x = (q, v, theta*, dtheta*) of the plant (or the mirrored half, see :mod:`.reduced`),
  controls u = motor voltages, parameters p = the plant's parameter vector (an NLP parameter, so
  contact continuation re-solves without rebuilding);
- dynamics: the plant's implicit residual r(x, xdot, u, p) = 0 at the collocation points of the
  chosen transcription (``Function.map`` over all points);
- phases: with a minimum flight time, the cycle is a flight phase (duration T_f >= t_min, every
  contact point above the ground) followed by a stance phase (duration T_s), both with uniform
  meshes; t = 0 is lift-off (the phase anchor). Without one, a single phase anchored at t = 0 of
  the reference;
- periodicity x(T) = x(0); named, scaled constraint groups from the problem file; a weighted sum
  of named cost terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from biped_ocp.errors import UserError
from biped_ocp.limits import UnitRatings
from biped_ocp.limits.definitions import JOINT_LIMITS
from biped_ocp.model.biped import BipedModel
from biped_ocp.model.plant import CABLE_SMOOTHING_SCALE, EFFICIENCY_SWITCH, Plant
from biped_ocp.numeric import softplus
from biped_ocp.ocp.design import design_entries, design_parameters, with_design_inputs
from biped_ocp.ocp.nlp import WARM_START_OPTIONS, Nlp, SolveResult
from biped_ocp.ocp.ratings import (
    SQUARED_SIGNALS,
    apply_ratings,
    design_signal_rows,
    imposed_table,
    needs_squares,
    rating_groups,
)
from biped_ocp.ocp.reduced import ReducedPlant
from biped_ocp.ocp.transcription import make_transcription
from biped_ocp.spec.ocp import ContinuationStage, Ocp

G = 9.81
#: The cost term of the smoothed positive work (``ocp.objective.work_smoothing_w``): the objective's
#: int softplus(U i) dt, kept beside the exact ``positive_work`` integral [J].
SMOOTHED_WORK = "positive_work_smoothed"


def smooth_cables(biped: BipedModel, width_nm: float) -> BipedModel:
    """The model with every u-SEA cable's max(0, tau) replaced by ``softplus(tau, width_nm)`` (for the NLP).

    The simulators use the exact (non-smooth) max; an NLP with an exact Hessian needs the smooth
    one. ``0 < softplus(x, w) - max(x, 0) <= w ln 2`` (at x = 0), falling off as ``w exp(-|x| / w)``:
    at the default 0.1 N m the cable torque is at most 0.069 N m above the exact one, and below
    1e-6 N m once the cable is slack (or taut) by more than 1.2 N m. A model without u-SEAs (or
    whose cables are smooth already) is returned unchanged.
    """
    units = tuple(replace(u, transmission=replace(u.transmission, slack_smoothing=width_nm))
                  if u.transmission.kind == "unidirectional" and u.transmission.slack_smoothing == 0 else u
                  for u in biped.units)
    return biped if units == biped.units else replace(biped, units=units)


@dataclass(frozen=True)
class Limits:
    """What bounds the OCP: the voltage bound, and every limit of the units, imposed or not and why.

    Attributes
    ----------
    values : dict of str -> float
        ``voltage``: the bound on |U| [V].
    sources : dict of str -> str
        Where ``values`` come from.
    imposed : dict of str -> str
        ``"<group>: <limit>"`` -> the rating imposed with its source, "not rated: ..." or
        "not imposed: ..." (:func:`biped_ocp.ocp.ratings.imposed_table`).
    """

    values: dict
    sources: dict
    imposed: dict = field(default_factory=dict)

    def imposes(self, key: str) -> bool:
        """Whether the OCP imposes the limit ``"<group>: <limit>"`` in full (False where its entry says
        "not rated", "not imposed" or "not imposed in full", and for keys it has no entry for: the robot's
        limits)."""
        what = self.imposed.get(key)
        return what is not None and not what.startswith(("not rated", "not imposed"))

    def imposed_limits(self) -> set[str]:
        """The names of the limits the OCP imposes in full on at least one joint group."""
        return {key.split(": ", 1)[1] for key in self.imposed if self.imposes(key)}


def resolve_limits(spec: Ocp, biped: BipedModel, ratings: UnitRatings | None) -> Limits:
    """The voltage bound (the problem file's, else the supply) and the table of the units' limits."""
    c = spec.constraints
    vals = {"voltage": c.voltage.limit_v or biped.supply_voltage}
    src = {"voltage": "ocp.constraints.voltage.limit_v" if c.voltage.limit_v else "actuators.supply_voltage_v"}
    if c.ratings.enabled:
        off, why = c.ratings.not_imposed, "ocp.constraints.ratings.not_imposed"
    else:
        off, why = tuple(lim.name for lim in JOINT_LIMITS), "ocp.constraints.ratings.enabled is false"
    table = imposed_table(ratings, biped.groups, off, why)
    if c.voltage.enabled and ratings is not None and "supply_voltage" in off:
        for g in dict.fromkeys(biped.groups):
            table[f"{g}: supply_voltage"] = (f"not imposed in full: |U| <= {vals['voltage']:g} V ({src['voltage']}, the "
                                             f"voltage group), the hot winding's resistance not ({why})")
    return Limits(vals, src, table)


@dataclass
class PeriodicOcp:
    """The transcribed periodic OCP of a problem (built once, solved many times).

    Parameters
    ----------
    biped : BipedModel
    spec : Ocp
        The problem's ``ocp`` section.
    reference : ReferenceMotion, optional
        Needed by tracking objectives and tolerances.
    ratings : UnitRatings, optional
        The units' ratings (:func:`biped_ocp.limits.problem_ratings`): every rated limit is imposed
        (``ocp.constraints.ratings``); None: none is.
    """

    biped: BipedModel
    spec: Ocp
    reference: object | None = None
    ratings: UnitRatings | None = None
    nlp: Nlp = field(init=False)

    def __post_init__(self) -> None:
        self.plant = self.biped.plant("voltage")  # the model's plant: parameters, re-simulation
        # the NLP's plant: the same equations with smooth u-SEA cables (see smooth_cables)
        smooth = smooth_cables(self.biped, self.spec.cable_smoothing_nm)
        self.nlp_plant = self.plant if smooth is self.biped else Plant(smooth, "voltage")
        self.view = ReducedPlant(self.nlp_plant, self.spec.symmetry == "mirror")
        self.scheme = make_transcription(self.spec.transcription.kind, self.spec.transcription.degree)
        self.limits = resolve_limits(self.spec, self.biped, self.ratings)
        self.unit_p = self.plant.p_value()  # the plant's parameters of the unit the OCP stands for (use_unit)
        #: Built without the problem's rating groups for a continuation stage without the ratings
        #: (set by the store of transcribed problems).
        self.ratings_lifted = False
        self._build()

    # ------------------------------------------------------------------ scaling
    def _x_scale(self) -> np.ndarray:
        out = []
        for lab in self.view.x_labels:
            block = lab.split("[")[0]
            base = "base" in lab
            out.append({"q": 0.1 if base else 0.5, "v": 1.0 if base else 5.0, "theta": 0.5, "dtheta": 5.0,
                        "current": 5.0}[block])
        return np.array(out)

    def _r_scale(self) -> np.ndarray:
        """Residual row scales: velocities [m/s, rad/s], generalized forces [N, N m], motor torques [N m]."""
        w = self.biped.weight
        out = []
        for lab in self.view.x_labels:
            block = lab.split("[")[0]
            base = "base" in lab
            out.append({"q": 1.0 if base else 5.0, "v": w if base else 10.0, "theta": 5.0, "dtheta": 10.0,
                        "current": 1.0}[block])
        return np.array(out)

    # ------------------------------------------------------------------ building
    def _build(self) -> None:
        """Transcribe the problem: phases, decision variables, dynamics, every constraint group
        (one builder each, in a fixed order: the NLP's rows follow it) and the costs."""
        self.nlp = Nlp()
        self._phases()
        self._decision_variables()
        self._dynamics()
        for build in (self._voltage_group, self._rating_groups, self._joint_range_group, self._cable_tension_group,
                      self._friction_cone_group, self._peak_grf_group, self._flight_groups,
                      self._tracking_tolerance_group):
            build()
        self._phase_constraints(self.nlp, self.outs, self.frames)
        self._costs()

    def _phases(self) -> None:
        """Flight then stance with free durations (a minimum flight time given), else one phase: the
        interval lengths ``h``, the cycle time and the segments."""
        spec, nlp = self.spec, self.nlp
        c, cyc, n = spec.constraints, spec.cycle, spec.mesh.intervals
        self.flight = c.flight_time.enabled
        t_guess = cyc.duration_s or 0.5 * (cyc.min_s + cyc.max_s)
        self.t_guess = t_guess
        self.t_f = self.t_s = None
        if self.flight:
            n_f = max(1, min(n - 1, int(round(n * spec.mesh.flight_share))))
            n_s = n - n_f
            self.t_f = nlp.variable("flight_duration", (1, 1), lb=0.0, ub=cyc.longest, scale=t_guess,
                                    guess=c.flight_time.min_s)
            self.t_s = nlp.variable("stance_duration", (1, 1), lb=1e-3, ub=cyc.longest, scale=t_guess,
                                    guess=max(t_guess - c.flight_time.min_s, 1e-3))
            self.h = ca.horzcat(ca.repmat(self.t_f / n_f, 1, n_f), ca.repmat(self.t_s / n_s, 1, n_s))
            self.period = self._cycle_time(self.t_f + self.t_s)
            self.segments = (("flight", n_f), ("stance", n_s))
        else:
            n_f = 0
            if cyc.duration_s is not None:
                self.period = ca.MX(cyc.duration_s)
            else:
                self.period = nlp.variable("cycle_duration", (1, 1), lb=cyc.min_s, ub=cyc.max_s, scale=t_guess,
                                           guess=t_guess)
            self.h = ca.repmat(self.period / n, 1, n)
            self.segments = (("cycle", n),)
        self.n_flight = n_f

    def _decision_variables(self) -> None:
        """States, voltages, the scheme's extra columns and the plant parameter (with the co-design's
        design entries substituted: ocp/design.py)."""
        nlp, view, scheme, n = self.nlp, self.view, self.scheme, self.spec.mesh.intervals
        self.supply = self.limits.values["voltage"]
        xs = self._x_scale()
        self.x_scale = xs
        self.x = nlp.variable("x", (view.nx, scheme.state_columns(n)), scale=xs, labels=view.x_labels)
        self.u = nlp.variable("u", (view.nu, scheme.control_columns(n)), scale=self.supply, labels=view.u_labels)
        self.extra = {k: nlp.variable(k, shape, scale=xs / self.t_guess * 10, labels=view.x_labels)
                      for k, shape in scheme.extra_variables(view.nx, n).items()}
        self.p_sym = nlp.parameter("p", self.plant.p.size, self.plant.p_value())
        self.design = design_entries(self.spec.design, self.plant, self.biped) if self.spec.design is not None else ()
        self.p_expr, self.design_y = design_parameters(nlp, self.p_sym, self.design)

    def _dynamics(self) -> None:
        """The collocation equations and periodicity; the plant's values at every point (one function
        of the point: see :meth:`_point_function`), and the row / label lookups the groups use."""
        nlp, view, cyc = self.nlp, self.view, self.spec.cycle
        self.disc = disc = self.scheme.discretize(view.residual, self.x, self.u, self.h, self.p_expr, self.extra)
        pts = disc.points
        fun, self._rows = self._point_function()
        z = ca.vertcat(pts.x, pts.y, pts.u, pts.h, pts.w)
        if self.design:  # the log design as one more input of every point (see design.with_design_inputs)
            fun, z = with_design_inputs(fun, self.design), ca.vertcat(z, ca.repmat(self.design_y, 1, pts.count))
        self._at_pts = nlp.point_function("plant", fun, z, self.p_sym)
        labels_x, xs, rs = view.x_labels, self.x_scale, self._r_scale()
        for name, d in {**disc.defects, "residual": self.at("residual")}.items():
            nlp.constrain(f"defects_{name}" if name != "residual" else "defects", d, lb=0, ub=0,
                          scale=rs if name == "residual" else xs, times=pts.t if name == "residual" else None,
                          labels=labels_x, description="collocation equations of the plant's residual")
        self._periodicity(nlp, disc, xs, labels_x)
        if self.flight:  # the phases' durations are free: their sum is the cycle, fixed or within bounds
            fixed = cyc.duration_s is not None
            lo, hi = (cyc.duration_s, cyc.duration_s) if fixed else (cyc.min_s, cyc.max_s)
            nlp.constrain("cycle_duration" if fixed else "cycle_time", self.period, lb=lo, ub=hi, scale=self.t_guess, labels=("T",),
                          description=f"cycle time = {lo:g} s" if fixed else "cycle time within bounds [s]",
                          relax="both")
        self.outs = {nm: self.at(nm) for nm in view.outputs.name_out()}
        self.jn = view.joint_names
        self.q_rows = [labels_x.index(f"q[{j}]") for j in self.jn]
        self.th_rows = [labels_x.index(f"theta[{j}]") for j in self.jn]
        self.z_row = next(i for i, lab in enumerate(labels_x) if lab.startswith("q[base_z"))
        self.frames = [self.biped.robot.contact_frames[k] for k in view.contact_points]
        self.ucols_t = self.scheme.control_times_expr(disc.node_t)

    def at(self, name: str) -> ca.MX:
        """The rows ``name`` of the plant's values at the points (see :meth:`_point_function`)."""
        a, b = self._rows[name]
        return self._at_pts[a:b, :]

    # ------------------------------------------------------------------ constraint groups, one builder each
    def _voltage_group(self) -> None:
        if self.spec.constraints.voltage.enabled:
            s = self.supply
            self.nlp.bound("voltage", "u", lb=-s, ub=s, times=self.ucols_t, labels=self.jn,
                           description=f"|U| <= {s:g} V ({self.limits.sources['voltage']})")

    def _rating_groups(self) -> None:
        """Every limit the units rate, as :mod:`biped_ocp.ocp.ratings` forms it (``ocp.constraints.ratings``)."""
        c = self.spec.constraints.ratings
        self.rating_groups = []
        if not c.enabled or self.ratings is None:
            return
        pts = self.disc.points
        self.rating_groups = rating_groups(self, c.not_imposed)
        for g in self.rating_groups:
            self.nlp.constrain(g.name, g.expr, lb=np.array(g.lower), ub=np.array(g.upper), scale=np.array(g.scale),
                               times=pts.t if g.pointwise else None, labels=g.joints, relax="both" if g.pointwise
                               else "upper", description=g.description)

    def _joint_range_group(self) -> None:
        c = self.spec.constraints.joint_range
        if c.enabled:
            rob, jn = self.biped.robot, self.jn
            lo = np.array([rob.lower_limits[rob.q_index(j)] for j in jn]) + math.radians(c.margin_deg)
            hi = np.array([rob.upper_limits[rob.q_index(j)] for j in jn]) - math.radians(c.margin_deg)
            self.nlp.bound("joint_range", "x", lb=lo, ub=hi, rows=self.q_rows,
                           times=self.scheme.path_state_times(self.disc), labels=jn,
                           description="joint ranges of the robot file [rad]")

    def _cable_tension_group(self) -> None:
        c = self.spec.constraints.cable_tension
        if not c.enabled:
            return
        kinds = [self.biped.units[k].transmission for k in self.view.joints]
        cables = [i for i, tr in enumerate(kinds) if tr.kind == "unidirectional"]
        if not cables:
            raise UserError("ocp.constraints.cable_tension is enabled but the robot has no u-SEA (no "
                            "unidirectional transmission): switch the group off or use a robot with cables")
        pts = self.disc.points
        pull = ca.DM([float(kinds[i].pull_direction) for i in cables])
        tension = ca.repmat(pull, 1, pts.count) * self.outs["spring_torque"][cables, :]
        self.nlp.constrain("cable_tension", tension, lb=c.min_nm, scale=c.min_nm, times=pts.t,
                           labels=[self.jn[i] for i in cables], relax="lower",
                           description=f"u-SEA cable pull >= {c.min_nm:g} N m (taut all cycle)")

    def _friction_cone_group(self) -> None:
        if self.spec.constraints.friction_cone.enabled:
            self.nlp.constrain("friction_cone", self.at("friction_cone"), lb=0.0, scale=self.biped.weight**2,
                               times=self.disc.points.t, labels=self.frames,
                               description="(mu F_n)^2 - F_t^2 >= 0 [N^2]")

    def _peak_grf_group(self) -> None:
        c = self.spec.constraints.peak_grf
        if c.enabled:
            w, pts = self.biped.weight, self.disc.points
            fz = self.outs["grf"][2::3, :]
            total = ca.sum1(ca.repmat(ca.DM(self.view.foot_multiplicity), 1, pts.count) * fz)
            self.nlp.constrain("peak_grf", total, ub=c.max_bw * w, scale=w, times=pts.t, labels=("total",),
                               relax="upper", description=f"total vertical GRF <= {c.max_bw:g} BW [N]")

    def _flight_groups(self) -> None:
        """The flight phase: contact points above the ground, its duration, the stance's, the clearance and
        the apex height at mid-flight."""
        if not self.flight:
            return
        c, nlp, disc, frames = self.spec.constraints, self.nlp, self.disc, self.frames
        pts, n_f = disc.points, self.n_flight
        zpos = self.outs["contact_positions"][2::3, :]
        in_flight = list(np.nonzero(pts.interval < n_f)[0])
        nlp.constrain("flight_contact", zpos[:, in_flight], lb=0.0, scale=0.01, times=pts.t[:, in_flight],
                      labels=frames, relax="lower", description="contact points above the ground during the flight phase [m]")
        nlp.constrain("flight_time", self.t_f, lb=c.flight_time.min_s, scale=0.1, labels=("T_flight",),
                      relax="lower", description=f"flight phase >= {c.flight_time.min_s * 1e3:g} ms [s]")
        if c.stance_time.enabled:
            nlp.constrain("stance_time", self.t_s, lb=c.stance_time.min_s, scale=0.1, labels=("T_stance",),
                          relax="lower", description=f"stance phase >= {c.stance_time.min_s * 1e3:g} ms [s]")
        if c.stance_contact.enabled:
            w = self.biped.weight
            stance = list(np.nonzero(pts.interval >= n_f)[0])
            fz = self.outs["grf"][2::3, :]
            total = ca.sum1(ca.repmat(ca.DM(self.view.foot_multiplicity), 1, pts.count) * fz)
            nlp.constrain("stance_contact", total[:, stance], lb=c.stance_contact.min_bw * w, scale=w,
                          times=pts.t[:, stance], labels=("total",), relax="lower",
                          description=f"total vertical GRF >= {c.stance_contact.min_bw:g} BW in stance [N]")
        mid = disc.node_x[:, n_f // 2]
        mid_out = dict(zip(self.view.outputs.name_out(), self.view.outputs(mid, self.u[:, 0], self.p_expr)))
        self.mid_flight_z = mid_out["contact_positions"][2::3]
        if c.clearance.enabled:
            nlp.constrain("clearance", mid_out["contact_positions"][2::3], lb=c.clearance.min_m, scale=0.01,
                          labels=frames, relax="lower",
                          description=f"contact points >= {c.clearance.min_m * 100:g} cm above ground at mid-flight")
        if c.apex_height.enabled:
            z = self.z_row
            nlp.constrain("apex_height", mid[z] - disc.node_x[z, 0], lb=c.apex_height.min_m, scale=0.01,
                          labels=("base_z",), relax="lower", description="base rise from lift-off to mid-flight [m]")

    def _tracking_tolerance_group(self) -> None:
        c = self.spec.constraints.tracking_tolerance
        if c.enabled:
            tol = math.radians(c.tolerance_deg)
            pts = self.disc.points
            err = pts.x[self.q_rows, :] - self._q_ref(pts.t)
            self.nlp.constrain("tracking_tolerance", err, lb=-tol, ub=tol, scale=tol, times=pts.t, labels=self.jn,
                               relax="both", description=f"|q - q_ref| <= {c.tolerance_deg:g} deg")

    # ------------------------------------------------------------------ objective
    def _costs(self) -> None:
        """The weighted cost terms (and the peak-voltage epigraph variables)."""
        ob, nlp, view, u, jn = self.spec.objective, self.nlp, self.view, self.u, self.jn
        supply = self.supply
        mult = ca.DM(view.multiplicity)
        self.cost_exprs = {name: ca.sum1(mult * self._cycle_sum(self.at(f"weighted_{name}")))
                           for name in ("joule_losses", "positive_work", "electrical_work")}
        if ob.joule_losses:
            nlp.cost("joule_losses", self.cost_exprs["joule_losses"], ob.joule_losses)
        if ob.positive_work and ob.work_smoothing_w is not None:
            self.cost_exprs[SMOOTHED_WORK] = ca.sum1(mult * self._cycle_sum(self.at(f"weighted_{SMOOTHED_WORK}")))
            nlp.cost("positive_work", self.cost_exprs[SMOOTHED_WORK], ob.positive_work)
        elif ob.positive_work:
            nlp.cost("positive_work", self._positive_work_epigraph(), ob.positive_work)
        if ob.peak_voltage:
            s = nlp.variable("peak_voltage", (view.nu, 1), lb=0.0, scale=supply, guess=supply, labels=view.u_labels)
            srep = ca.repmat(s, 1, int(u.shape[1]))
            nlp.constrain("peak_voltage_epigraph", ca.vertcat(srep - u, srep + u), lb=0.0, scale=supply,
                          times=self.ucols_t, labels=tuple(f"{j}{sg}" for sg in ("-U", "+U") for j in jn),
                          description="epigraph s_j >= |U_j| [V]")
            nlp.cost("peak_voltage", ca.sum1(mult * s), ob.peak_voltage)
        if ob.tracking:
            nlp.cost("tracking", self._tracking_cost(), ob.tracking)
        if ob.smoothness:
            du = (u - ca.horzcat(u[:, 1:], self._wrap_controls(u[:, :1]))) / supply
            nlp.cost("smoothness", ca.sum1(mult * ca.sum2(du**2)), ob.smoothness)
        if ob.clearance:
            nlp.cost("clearance", -self._clearance_epigraph(), ob.clearance)

    def _tracking_cost(self) -> ca.MX:
        """int |q - q_ref(t)|^2 dt over the cycle, summed over the actuated joints [rad^2 s]."""
        pts = self.disc.points
        wrow = ca.repmat(pts.w, len(self.jn), 1)
        err = pts.x[self.q_rows, :] - self._q_ref(pts.t)
        return ca.sum1(ca.DM(self.view.multiplicity) * ca.sum2(wrow * err**2))

    def _clearance_epigraph(self) -> ca.MX:
        """The clearance at mid-flight, exact: one variable h <= the height of every contact point at the
        flight's middle node; maximized, h is the lowest one's height [m]."""
        c = self.spec.constraints.clearance
        h = self.nlp.variable("clearance_height", (1, 1), lb=0.0, scale=0.01,
                              guess=c.min_m if c.enabled else 0.01, labels=("h",))
        self.nlp.constrain("clearance_epigraph", self.mid_flight_z - h, lb=0.0, scale=0.01, labels=self.frames,
                           description="epigraph h <= every contact point's height at mid-flight [m]")
        return h

    def _positive_work_epigraph(self) -> ca.MX:
        """The positive electrical work per cycle, exact: one variable s >= max(U i, 0) per kept joint and
        point (bounds s >= 0, group s - U i >= 0), integrated; minimized, s = max(U i, 0) at the optimum [J]."""
        nlp, view, pts = self.nlp, self.view, self.disc.points
        scale = self.supply * 2.0  # W: about the power of a few amperes at the supply
        s = nlp.variable("positive_power", (view.nu, pts.count), lb=0.0, scale=scale, guess=scale,
                         labels=view.u_labels)
        nlp.constrain("positive_work_epigraph", s - self.outs["electrical_power"], lb=0.0, scale=scale, times=pts.t,
                      labels=self.jn, description="epigraph s_j >= U_j i_j at every point [W]")
        return ca.sum1(ca.DM(view.multiplicity) * self._cycle_integral(s))

    # ------------------------------------------------------------------ hooks (running.py overrides them)
    def _cycle_time(self, horizon: ca.MX) -> ca.MX:
        """The gait cycle [s] from the transcribed horizon (here the horizon is the whole cycle)."""
        return horizon

    def _periodicity(self, nlp: Nlp, disc, xs: np.ndarray, labels_x: tuple[str, ...]) -> None:
        """The boundary condition that closes the cycle: x(T) = x(0)."""
        nlp.constrain("periodicity", disc.node_x[:, -1] - disc.node_x[:, :1], lb=0, ub=0, scale=xs, labels=labels_x,
                      description="x(T) = x(0)")

    def _cycle_integral(self, f: ca.MX) -> ca.MX:
        """(rows, 1) integrals over the cycle of integrands (rows, points) given per kept joint."""
        return self._cycle_sum(ca.repmat(self.disc.points.w, int(f.shape[0]), 1) * f)

    def _cycle_sum(self, weighted: ca.MX) -> ca.MX:
        """(rows, 1) integrals over the cycle from the quadrature-weighted values (rows, points) per kept joint."""
        return ca.sum2(weighted)

    def _point_function(self) -> tuple[ca.Function, dict[str, tuple[int, int]]]:
        """The SX function of one point the groups and costs take their point values from, and its rows.

        Input z = (x, y, u, h, w): the state, the collocation derivative y (xdot = y / h), the
        voltages, the interval length h [s] and the quadrature weight w [s]; all affine in the
        decision variables. Rows: ``residual`` (the plant's implicit residual at xdot = y / h),
        every named output of the plant (``current``, ``contact_positions``, ...), the weighted
        integrands of the energy terms (``weighted_joule_losses`` w R i^2 [J], ``weighted_positive_work``
        w max(U i, 0) [J] (for the figures: the objective's term is the epigraph of :meth:`_costs`),
        ``weighted_electrical_work`` w U i [J], per kept joint; ``weighted_positive_work_smoothed``
        w softplus(U i) [J] where ``ocp.objective.work_smoothing_w`` asks for it) and, when that
        group is on, ``friction_cone`` (mu F_n)^2 - F_t^2 [N^2] per contact point.
        """
        view = self.view
        x, y, u = ca.SX.sym("x", view.nx), ca.SX.sym("y", view.nx), ca.SX.sym("u", view.nu)
        h, wq = ca.SX.sym("h"), ca.SX.sym("w")
        p = ca.SX.sym("p", self.plant.p.size)
        parts: list[tuple[str, ca.SX]] = [("residual", view.residual(x, y / h, u, p))]
        outs = dict(zip(view.outputs.name_out(), view.outputs(x, u, p)))
        parts += list(outs.items())
        cur, power = outs["current"], outs["electrical_power"]
        res_ = p[self.plant.p["resistance"]][list(view.joints)]
        parts += [("weighted_joule_losses", wq * (res_ * cur**2)),
                  ("weighted_positive_work", wq * ca.fmax(power, 0)),
                  ("weighted_electrical_work", wq * power)]
        width = self.spec.objective.work_smoothing_w
        if self.spec.objective.positive_work and width is not None:
            parts.append((f"weighted_{SMOOTHED_WORK}", wq * softplus(power, width)))
        if needs_squares(self.ratings, self.spec.constraints.ratings, [self.biped.groups[k] for k in view.joints]):
            parts += [(f"weighted_{name}_sq", wq * outs[name] ** 2) for name in SQUARED_SIGNALS]  # RMS integrands
        parts += design_signal_rows(self, outs, p, wq)
        if self.spec.constraints.friction_cone.enabled:
            f = outs["contact_forces"]
            mu = float(self.biped.contact.friction_coefficient)
            parts.append(("friction_cone", (mu * f[2::3]) ** 2 - f[0::3] ** 2))
        rows, k = {}, 0
        for name, e in parts:
            rows[name] = (k, k + int(e.shape[0]))
            k += int(e.shape[0])
        fun = ca.Function("plant_at_point", [ca.vertcat(x, y, u, h, wq), p], [ca.vertcat(*[e for _, e in parts])],
                          ["z", "p"], ["rows"])
        return fun, rows

    def _wrap_controls(self, u0: ca.MX) -> ca.MX:
        """The controls after the horizon's end (the cycle's continuation of the first column)."""
        return u0

    def _phase_constraints(self, nlp: Nlp, outs: dict, frames: list) -> None:
        """Constraint groups of a particular gait (none for hopping)."""

    def _q_ref(self, t: ca.MX) -> ca.MX:
        if self.reference is None:
            raise ValueError("a tracking term needs the problem's reference motion")
        fun = self.reference.casadi_function
        q = fun.map(int(t.shape[1]))(t)[0]
        return q[list(self.view.joints), :]

    # ------------------------------------------------------------------ guess and solving
    def set_guess(self, guess: "Guess") -> None:
        """Initial guess from sampled trajectories (see :mod:`biped_ocp.ocp.guess`)."""
        for name, value in guess.blocks.items():
            self.nlp.set_guess(name, value)

    def use_unit(self, biped: BipedModel, ratings: UnitRatings | None) -> None:
        """Stand for ``biped``'s units (the same robot and NLP structure, other motors, gearheads, lever
        ratios or springs): their plant parameters (every later :meth:`set_stage`) and their ratings."""
        self.unit_p = self.plant.p_value(units=biped.units)
        if self.rating_groups and ratings is not None:
            self.set_ratings(ratings)
        else:
            self.ratings = ratings
            self.limits = resolve_limits(self.spec, self.biped, ratings)
        self.set_stage(None)

    def set_ratings(self, ratings: UnitRatings) -> None:
        """Impose another unit's ratings (the plant's unit parameters go through :meth:`set_stage`'s
        ``base``): the rating groups' numbers change, the NLP is not rebuilt. A limit the new unit rates
        that the OCP has no row for is listed "not imposed" in :attr:`limits` (judged after the
        re-simulation like every limit)."""
        if not self.rating_groups:
            raise ValueError("this OCP imposes no ratings (ocp.constraints.ratings or the problem's units)")
        missing = apply_ratings(self, ratings)
        self.ratings = ratings
        limits = resolve_limits(self.spec, self.biped, ratings)
        self.limits = replace(limits, imposed={**limits.imposed, **missing})

    def set_stage(self, stage: ContinuationStage | None = None, base: np.ndarray | None = None) -> np.ndarray:
        """Plant parameters of the next solve: ``base`` (default the unit's, :attr:`unit_p`) with a
        continuation stage's contact values, u-SEA cable width and gearhead efficiency switch in place
        (None: the problem's own);
        sets and returns the parameter vector."""
        pv = (self.unit_p if base is None else base).copy()
        lay = self.plant.p
        if stage is not None:
            for block, value in (("contact_smoothing", stage.contact_smoothing_m),
                                 ("friction_velocity", stage.friction_velocity_m_per_s),
                                 ("contact_stiffness", stage.contact_stiffness_n_per_m_pow),
                                 ("contact_damping_width", stage.contact_damping_width)):
                if value is not None:
                    pv[lay[block]] = value
            if stage.cable_smoothing_nm is not None:
                pv[lay[CABLE_SMOOTHING_SCALE]] = stage.cable_smoothing_nm / self.spec.cable_smoothing_nm
            if stage.efficiency_switch_w is not None:
                pv[lay[EFFICIENCY_SWITCH]] = stage.efficiency_switch_w
        self.nlp.set_parameter("p", pv)
        return pv

    def solve(self, warm: SolveResult | None = None, max_iter: int | None = None,
              interpolated: bool = False) -> SolveResult:
        """One IPOPT solve with the problem's settings.

        Parameters
        ----------
        warm : SolveResult, optional
            The previous stage on this mesh (primal-dual warm start if the problem asks for it).
        max_iter : int, optional
        interpolated : bool
            The guess is another mesh's solution: monotone barrier from ``mesh_start_mu_init``.
        """
        s = self.spec.solver
        opts = self._solver_options(max_iter, interpolated and warm is None)
        # with warm: IPOPT uses the previous multipliers only under warm_start_init_point (see OcpSolver)
        ws = {**WARM_START_OPTIONS, "ipopt.mu_init": s.warm_start_mu_init, "ipopt.mu_strategy": "monotone"} \
            if s.warm_start else None
        return self.nlp.solve(opts, warm=warm, warm_multipliers=ws)

    def prepare(self, max_iter: int | None = None, interpolated: bool = False) -> None:
        """Build the solver of a cold (or interpolated) :meth:`solve` without solving, with no
        iteration log: the derivative Functions are then generated here, once, and forked workers
        (a multi-start) inherit them."""
        self.nlp.build(self._solver_options(max_iter, interpolated))

    def _solver_options(self, max_iter: int | None, mesh_start: bool) -> dict:
        s = self.spec.solver
        opts = {"ipopt.tol": s.tol, "ipopt.acceptable_tol": s.acceptable_tol,
                "ipopt.max_iter": max_iter or s.max_iter, "ipopt.print_level": s.print_level,
                "ipopt.max_wall_time": s.max_wall_time_s,
                "ipopt.mu_strategy": s.mu_strategy, "ipopt.mu_oracle": s.mu_oracle,
                "ipopt.nlp_scaling_method": s.nlp_scaling, "expand": s.expand,
                "ipopt.mumps_pivot_order": s.mumps_pivot_order, "point_derivatives": s.hessian == "per_point"}
        if mesh_start and s.mesh_start_mu_init is not None:
            opts.update({"ipopt.mu_strategy": "monotone", "ipopt.mu_init": s.mesh_start_mu_init})
        return opts

    def evaluator(self):
        """(w, plant parameters) -> node times, node states, control times, controls, point times, point
        states, the outputs at the points (names of the plant's outputs) and the energy terms."""
        d = self.disc
        outs = [self.outs[k] for k in self.view.outputs.name_out()]
        fun = self.nlp.function("ocp_solution", [d.node_t, d.node_x, self.ucols_t, self.u, d.points.t, d.points.x,
                                                 *outs, *self.cost_exprs.values()])
        return lambda w, p_value: fun(w, self.nlp.parameter_vector(p=p_value))


@dataclass(frozen=True)
class Guess:
    """Initial values of the decision blocks (physical units)."""

    blocks: dict
