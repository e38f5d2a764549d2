"""Schema of the ``ocp:`` section of a problem file: a periodic optimal-control problem.

Transcription and mesh, cycle time, the named constraint groups (each switchable and bounded),
the objective as a weighted sum of named terms, continuation on the contact model, the initial
guess, re-simulation tolerances and IPOPT settings. Units are SI unless the key's suffix says
otherwise (``*_deg``, ``*_rpm``, ``*_ms``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AllowInfNan, Field, Strict, model_validator

from biped_ocp.results.verdicts import BETWEEN_POINTS_ALLOWANCE
from biped_ocp.spec.base import FieldProblems, Frozen, StrictBool, StrictInt

Share = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, lt=1)]


def _in(lo: float, hi: float, *, open_low: bool = False) -> object:
    """A strict finite float in [lo, hi] ((lo, hi] with ``open_low``)."""
    low = {"gt": lo} if open_low else {"ge": lo}
    return Annotated[float, Strict(), AllowInfNan(False), Field(le=hi, **low)]


#: Physical ranges of the OCP's settings (the problem schema's, see :mod:`biped_ocp.spec.problem`):
#: a cycle of 0.05-10 s; 1-400 V; 10 mA - 1000 A; motor speeds up to 200 000 rpm; gearhead and joint
#: torques up to 10 kN m; angles within half a turn; heights, clearances and tolerances of the base
#: up to 1 m (a leg length); forces up to 1000 body weights; forward speeds up to 15 m/s (faster than
#: any legged robot or sprinter; 20 m/s made IPOPT iterate for over 10 minutes); weights up to 1e6,
#: penalties up to 1e12, and contact settings as in the problem's ``contact:`` section (the damping
#: factor's softplus width at most 1, the model's 0.01 times 100); a u-SEA cable's softplus width at
#: most 100 N m (BioBiped1's cables pull up to about 50 N m; the shipped OCPs use 0.1).
_Cycle = _in(0.05, 10.0)
_Volts = _in(1.0, 400.0)
_Amperes = _in(0.01, 1000.0)
_Rpm = _in(0.0, 2.0e5, open_low=True)
_Torque = _in(0.0, 1.0e4, open_low=True)
_Degrees = _in(0.0, 180.0, open_low=True)
_Metres = _in(0.0, 1.0, open_low=True)
_Seconds = _in(0.0, 10.0, open_low=True)
_Weight = _in(0.0, 1.0e6)
_Speed = _in(0.0, 15.0, open_low=True)


class Transcription(Frozen):
    """Direct-collocation scheme.

    Attributes
    ----------
    kind : {"radau", "hermite_simpson"}
        Radau IIA (L-stable, order 2 degree - 1) or separated Hermite-Simpson (order 4).
    degree : int
        Radau stages per interval (1 = implicit Euler); ignored by Hermite-Simpson.
    """

    kind: Literal["radau", "hermite_simpson"] = "radau"
    degree: StrictInt = Field(default=3, ge=1, le=9)


class MeshCheck(Frozen):
    """What ``biped-ocp optimize --check-mesh`` demands of an optimum re-solved on twice the intervals.

    The check holds when the objective moves by at most ``objective`` (relative) and every joint's
    peak voltage and peak current by at most ``peak`` (relative) or the absolute floor
    (``voltage_v``, ``current_a``), whichever is larger. An optimum that fails it is not mesh-converged:
    its status is then ``implausible``.

    Attributes
    ----------
    objective : float
        Relative change of the objective [1].
    peak : float
        Relative change of each peak voltage and current [1].
    voltage_v : float
        Absolute floor of a peak voltage's change [V].
    current_a : float
        Absolute floor of a peak current's change [A].
    """

    objective: Annotated[float, Field(gt=0, le=1)] = 0.02
    peak: Annotated[float, Field(gt=0, le=1)] = 0.02
    voltage_v: Annotated[float, Field(gt=0, le=24)] = 0.2
    current_a: Annotated[float, Field(gt=0, le=100)] = 0.2


class Mesh(Frozen):
    """Uniform mesh of each phase.

    Attributes
    ----------
    intervals : int
        Intervals per cycle (>= 2; the reflected motor time constant of ~3 ms wants >= 160 per 0.32 s).
    flight_share : float
        Share of the intervals given to the flight phase when a minimum flight time is asked for.
    check : MeshCheck
        Tolerances of the mesh check (``--check-mesh``).
    """

    intervals: StrictInt = Field(default=160, ge=2, le=5000)
    flight_share: Share = 0.5
    check: MeshCheck = MeshCheck()


class Cycle(Frozen):
    """Cycle duration: fixed (``duration_s``) or free within [min_s, max_s].

    Attributes
    ----------
    duration_s : float, optional
        Fixed cycle time [s].
    min_s, max_s : float
        Bounds of a free cycle time [s].
    """

    duration_s: _Cycle | None = None
    min_s: _Cycle = 0.2
    max_s: _Cycle = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> "Cycle":
        if self.min_s > self.max_s:
            raise FieldProblems([(("min_s",), f"value {self.min_s}: larger than max_s = {self.max_s}; "
                                  "allowed: min_s <= max_s")])
        return self

    @property
    def longest(self) -> float:
        """The longest cycle the bounds allow [s]."""
        return self.duration_s if self.duration_s is not None else self.max_s


class Group(Frozen):
    """A constraint group that can be switched off."""

    enabled: StrictBool = True


class VoltageLimit(Group):
    """|U| <= limit at every control point; default limit: the supply voltage."""

    limit_v: _Volts | None = None


#: The limits of a unit (the joint limits of :mod:`biped_ocp.limits`, by name) that a problem file can
#: name: the OCP imposes each the unit rates unless ``ocp.constraints.ratings.not_imposed`` lists it.
JointLimitName = Literal["supply_voltage", "peak_current", "driver_peak_current", "driver_continuous_current",
                         "rms_torque", "winding_temperature", "motor_speed", "gearhead_input_speed",
                         "gearhead_peak_torque", "gearhead_rms_torque", "spring_deflection"]


class RatingsImposed(Group):
    """Every limit the units rate imposed as a constraint group (the same formulas as the verdict of a
    simulated trajectory); ``not_imposed`` names those switched off (the report says so beside each).
    Ratings come from the catalog records of the units, the driver and ``actuators.ratings``."""

    not_imposed: tuple[JointLimitName, ...] = ()


class JointRange(Group):
    """Joint angles within the robot's ranges shrunk by ``margin_deg``."""

    margin_deg: _in(0.0, 180.0) = 0.0


class CableTension(Group):
    """Every u-SEA cable pulls at least ``min_nm`` [N m] at every collocation point (taut all cycle).

    A slack cable leaves its joint to the passive springs: no controller can correct it there, and
    near slack the NLP's smooth cable differs from the real one (``cable_smoothing_nm``). Needs a
    robot with u-SEAs; pull above 12 ``cable_smoothing_nm`` makes the smooth cable exact to 1e-6 N m.
    """

    enabled: StrictBool = False
    min_nm: _Torque = 1.5


class FrictionCone(Group):
    """|F_t| <= mu F_n at every contact point (the regularized friction keeps it; a check)."""

    enabled: StrictBool = False


class Clearance(Group):
    """Lowest contact point at least ``min_m`` above the ground at mid-flight."""

    min_m: _Metres = 0.05


class FlightTime(Group):
    """A flight phase of at least ``min_s``: every contact point above the ground during it."""

    min_s: _Seconds = 0.2


class StanceTime(Group):
    """A stance phase of at least ``min_s``: without it the optimizer shrinks stance to an impulsive
    bounce that the collocation points do not resolve (peak GRF of hundreds of BW)."""

    min_s: _Seconds = 0.08


class StanceContact(Group):
    """In the stance phase the total vertical GRF is at least ``min_bw`` body weights at every
    collocation point: the robot touches down and lifts off at the phase boundaries, which are
    mesh knots, instead of between collocation points inside the stance phase (where an event
    costs the mesh its order of convergence)."""

    enabled: StrictBool = False
    min_bw: Annotated[float, Field(gt=0, le=1)] = 0.02


class PeakGrf(Group):
    """Total vertical GRF at most ``max_bw`` body weights at every collocation point."""

    max_bw: _in(0.0, 1000.0, open_low=True) = 6.0


class ApexHeight(Group):
    """Base height at mid-flight at least ``min_m`` above its lowest value."""

    enabled: StrictBool = False
    min_m: _Metres = 0.05


class TrackingTolerance(Group):
    """|q - q_ref(t)| <= tolerance_deg for every actuated joint at every collocation point."""

    enabled: StrictBool = False
    tolerance_deg: _Degrees = 5.0


class Constraints(Frozen):
    """The named constraint groups (collocation defects and periodicity are always on)."""

    voltage: VoltageLimit = VoltageLimit()
    ratings: RatingsImposed = RatingsImposed()
    joint_range: JointRange = JointRange()
    cable_tension: CableTension = CableTension()
    friction_cone: FrictionCone = FrictionCone()
    clearance: Clearance = Clearance()
    flight_time: FlightTime = FlightTime()
    stance_time: StanceTime = StanceTime()
    stance_contact: StanceContact = StanceContact()
    peak_grf: PeakGrf = PeakGrf()
    apex_height: ApexHeight = ApexHeight()
    tracking_tolerance: TrackingTolerance = TrackingTolerance()


class Objective(Frozen):
    """Weights of the objective terms (a weighted sum; at least one weight > 0).

    Attributes
    ----------
    joule_losses : float
        Weight of sum_j int R i_j^2 dt over the cycle [1/J].
    positive_work : float
        Weight of the electrical work drawn from the supply, int max(U i, 0) dt [1/J]: exact, through
        one epigraph variable per joint and point (s >= U i, s >= 0; at the optimum s = max(U i, 0)).
    peak_voltage : float
        Weight of the sum over actuator groups of the peak |U| (epigraph variables) [1/V].
    tracking : float
        Weight of int |q - q_ref|^2 dt [1/(rad^2 s)].
    smoothness : float
        Weight of sum (U_{k+1} - U_k)^2 / supply^2 [1].
    clearance : float
        Weight of the clearance at mid-flight (the lowest contact point's height, through one epigraph
        variable), maximized: the objective gets -weight x clearance [1/m]. Needs the flight phase
        (``constraints.flight_time``): the highest hop the units can do within their ratings.
    work_smoothing_w : float or None
        None (the default): the positive work is exact (the epigraph above). A width [W]: the
        objective's positive work is int softplus(U i, width) dt instead, a smooth upper bound on the
        exact integral that exceeds it by at most width x ln 2 per joint and second of the cycle. For
        problems whose exact form IPOPT does not converge on (an optimum with long stretches at
        U i = 0, where both bounds of the epigraph are active); the figures stay exact: the outcome
        gives the exact integral, the objective's smoothed term and the bound on their difference.
    """

    joule_losses: _Weight = 0.0
    positive_work: _Weight = 0.0
    peak_voltage: _Weight = 0.0
    tracking: _Weight = 0.0
    smoothness: _Weight = 0.0
    clearance: _Weight = 0.0
    work_smoothing_w: _in(0.0, 100.0, open_low=True) | None = None

    @model_validator(mode="after")
    def _something(self) -> "Objective":
        terms = ("joule_losses", "positive_work", "peak_voltage", "tracking", "smoothness", "clearance")
        if all(getattr(self, t) == 0 for t in terms):
            raise FieldProblems([((), f"all objective weights are zero; allowed: at least one of "
                                  f"{', '.join(terms)} > 0")])
        return self


class ContinuationStage(Frozen):
    """One warm-started solve with a softer contact than the problem's (unset: the problem's value).

    Attributes
    ----------
    contact_smoothing_m : float, optional
        Penetration smoothing length [m].
    friction_velocity_m_per_s : float, optional
        Friction regularization speed [m/s].
    contact_stiffness_n_per_m_pow : float, optional
        Hunt-Crossley stiffness [N/m^n].
    contact_damping_width : float, optional
        Width of the softplus keeping the Hunt-Crossley damping factor positive [1] (model: 0.01).
    cable_smoothing_nm : float, optional
        Width [N m] of the u-SEA cables' softplus in this stage (default ``ocp.cable_smoothing_nm``):
        a wide cable first, the problem's sharper one last.
    efficiency_switch_w : float, optional
        Width [W] of the smooth switch between a lossy gearhead's motoring and back-driven
        efficiency in this stage (default the model's 0.5 W, which the final solve and every
        simulation use): a wide switch first where a rough guess makes the sharp one diverge.
    ratings : bool, optional
        ``false``: this stage is solved on an NLP without the units' rating groups; the next stage, and
        always the final solve, imposes them again (default: as the problem does), started from its
        solution. An unrated optimum that holds every rating is the rated problem's too, and the
        solve from it starts inside them.
    max_iter : int, optional
        Iteration limit of this stage.
    intervals : int, optional
        Intervals of this stage's mesh (mesh continuation: a coarse solve interpolated onto the
        next stage's mesh); default the problem's.
    symmetry : {"mirror", "none"}, optional
        Hopping: solve this stage on the base and one leg (``mirror``) or on both legs (``none``);
        default the problem's ``symmetry``. Mirrored stages before a both-legs problem find the
        synchronous hop at about half the cost per iteration; the next stage starts from their
        solution with the left leg copied (a symmetric point of the both-legs problem).
    transcription : Transcription, optional
        This stage's collocation scheme (default the problem's ``ocp.transcription``): e.g. coarse
        stages of a higher Radau degree before the problem's own on the fine mesh.
    """

    contact_smoothing_m: _in(1.0e-7, 1.0e-2) | None = None
    friction_velocity_m_per_s: _in(1.0e-5, 1.0) | None = None
    contact_stiffness_n_per_m_pow: _in(1.0e3, 1.0e12) | None = None
    contact_damping_width: _in(0.0, 1.0, open_low=True) | None = None
    cable_smoothing_nm: _in(0.0, 100.0, open_low=True) | None = None
    efficiency_switch_w: _in(0.0, 1000.0, open_low=True) | None = None
    ratings: StrictBool | None = None
    max_iter: StrictInt | None = Field(default=None, ge=1, le=100_000)
    intervals: StrictInt | None = Field(default=None, ge=2, le=5000)
    symmetry: Literal["mirror", "none"] | None = None
    transcription: Transcription | None = None


class Elastic(Frozen):
    """Elastic mode: one slack per constraint group, penalized, to name what makes a problem infeasible.

    Attributes
    ----------
    enabled : bool
        Solve the elastic problem after a failed solve.
    penalty : float
        Penalty per unit of scaled slack.
    """

    enabled: StrictBool = True
    penalty: _in(0.0, 1.0e12, open_low=True) = 100.0


class OcpSolver(Frozen):
    """IPOPT settings (MUMPS, exact Hessian).

    Attributes
    ----------
    max_iter : int
    tol : float
    acceptable_tol : float
    print_level : int
    mu_strategy : {"monotone", "adaptive"}
        IPOPT's barrier update.
    mu_oracle : {"quality-function", "probing", "loqo"}
        How IPOPT's adaptive barrier update picks the next barrier parameter (IPOPT's ``mu_oracle``;
        used by cold starts with ``mu_strategy: adaptive``). Measured on the 40-interval soft hopping
        stage alone (the pipeline guess and three starts perturbed by 1e-3 of each scale, machine of
        2026-12-24): 1872 iterations in 39.4 s with quality-function, 1309 in 22.2 s with probing, 2039
        in 33.2 s with loqo; but the whole ocp_hopping continuation with probing took 376 s (the first
        stage 865 iterations, then two contact steps halved) against 38 s: not adopted.
    nlp_scaling : {"none", "gradient-based"}
        IPOPT's own scaling on top of the problem's (variables and groups are scaled already).
    expand : bool
        Expand the MX graph to SX before differentiating (20x cheaper Hessians, longer set-up).
    warm_start : bool
        A stage warm-started from the previous one on the same mesh starts IPOPT from its
        primal-dual point (``warm_start_init_point``, monotone barrier from ``warm_start_mu_init``);
        off: only the primal point is reused (IPOPT ignores given multipliers then).
    warm_start_mu_init : float
        Initial barrier parameter of a warm start.
    mesh_start_mu_init : float or None
        A stage started from the previous stage's solution interpolated onto another mesh (a good
        primal point, no multipliers) runs IPOPT's monotone barrier from this value instead of the
        adaptive one from IPOPT's default 0.1; None (the default): the ``mu_strategy`` as for a
        cold start. Measured on ocp_running, 30 -> 80 intervals at the soft contact: 199 iterations
        (31.5 s) adaptive, 52 (8.4 s) from 1e-3 (same optimum, J 17.1154); straight onto the
        problem's contact: 55 iterations (11.2 s) from 1e-3, 137 from 1e-2 (set in ocp_running.yaml).
        On ocp_hopping, both legs, 40 -> 160 intervals, it did not pay: 153 iterations at the soft
        contact, then 413 to IPOPT's acceptable level at the shipped one (289 s of solve against 226 s
        without it); straight from 40 soft onto the shipped contact: not done after 16 min. Mirrored
        (the shipped file, and the mirrored stages of the both-legs benchmark), on the machine of
        2026-12-21: 46 + 28 iterations (6.7 s) from 1e-3 against 298 + 52 (38 s) adaptive (set in
        ocp_hopping.yaml).
    mumps_pivot_order : int
        MUMPS's fill-reducing ordering (IPOPT's ``mumps_pivot_order``: 0 AMD, 2 AMF, 3 SCOTCH, 4 PORD,
        5 METIS, 6 QAMD, 7 automatic). Measured on the 40-interval soft hopping stage: 60 iterations
        in 55-70 s with 7, 7.9 s with 0 (AMD), 11.6 s with 2, 77 s with 6.
    hessian : {"per_point", "expanded"}
        How the exact Hessian of the Lagrangian and the constraint Jacobian are computed.
        ``per_point`` (default): assembled from one compiled Hessian (and Jacobian) of the plant's
        point function (residual, outputs, weighted integrands) and the SX derivatives of the rest
        (:meth:`biped_ocp.ocp.nlp.Nlp.point_function`); at 160 intervals of ocp_hopping, mirrored:
        Hessian 4.3 ms instead of 38-51 ms per evaluation, Jacobian 6.8 ms instead of 28 ms (both
        legs), set-up and memory about a third. ``expanded``: CasADi's derivatives of the whole NLP
        expanded to SX (the Hessian an interpreted function of 7.8 M instructions). The same
        derivatives to rounding, so IPOPT's iterates agree at first and may part later (another local
        optimum is possible: compare optima, not paths). The rating groups and the co-design (its log
        design one more input of every point) keep this structure; a problem whose groups are not
        affine in the point values with constant weights falls back to ``expanded`` (the Jacobian alone
        where a group weights point values by parameters) and the summary's metadata says why. Needs a
        C compiler (else the per-point functions are interpreted).
    max_wall_time_s : float
        IPOPT's wall-time limit per solve [s] (``max_wall_time``): a backstop behind ``max_iter``, the
        deterministic bound; a solve it stops says so and is not reproducible (it depends on the
        machine's speed). IPOPT checks it between iterations; a solve still running 10 % of the limit
        (at least 1 s) after it, inside one iteration, is ended (it runs in a child process) and
        reported the same way. The elastic diagnosis has the same limit.
    """

    max_iter: StrictInt = Field(default=1000, ge=1, le=100_000)
    max_wall_time_s: Annotated[float, Field(gt=0, le=86400.0)] = 1800.0
    tol: Annotated[float, Field(gt=0, lt=1)] = 1e-6
    acceptable_tol: Annotated[float, Field(gt=0, lt=1)] = 1e-4
    print_level: StrictInt = Field(default=0, ge=0, le=12)
    mu_strategy: Literal["monotone", "adaptive"] = "adaptive"
    mu_oracle: Literal["quality-function", "probing", "loqo"] = "quality-function"
    nlp_scaling: Literal["none", "gradient-based"] = "none"
    expand: StrictBool = True
    warm_start: StrictBool = True
    warm_start_mu_init: Annotated[float, Field(gt=0, lt=1)] = 1e-4
    mesh_start_mu_init: Annotated[float, Field(gt=0, lt=1)] | None = None
    mumps_pivot_order: Literal[0, 2, 3, 4, 5, 6, 7] = 7
    hessian: Literal["per_point", "expanded"] = "per_point"


class Resimulation(Frozen):
    """Open-loop re-simulation of the optimum with the forward simulator (CVODES).

    Attributes
    ----------
    joint_tolerance_deg : float
        Largest accepted joint-angle difference over one cycle [deg].
    base_tolerance_m : float
        Largest accepted base-height difference [m].
    velocity_tolerance, current_tolerance : float
        Largest joint velocity and motor current difference at the interval boundaries, each as a
        fraction of the joint's peak on the optimum [1].
    current_floor_a : float
        A current difference up to this is accepted whatever the joint's peak [A] (the mesh check's
        floor: 0.2 A is 0.12 V across the RE 30's winding). At a large gear ratio the current is the
        small difference of the voltage and the back-EMF, so a 0.1 % velocity difference can be a
        quarter of a small peak current.
    rtol, atol : float
        Integrator tolerances.
    closed_loop_cycles : int
        Cycles of the closed-loop re-simulation (the pipeline's step-3 controller tracking the
        optimum's motor angles with its motor torques as feedforward); 0 switches it off.
    closed_loop_joint_tolerance_deg, closed_loop_base_tolerance_m : float
        Accepted tracking errors of the closed loop [deg, m].
    rating_tolerance : float
        Largest excess over 1 of the utilization of a limit the OCP imposed at its collocation points, on the
        open-loop re-simulation, before the optimum counts as implausible (optimum and simulation disagree
        about the limit) [1]; the default is the design verdict's allowance between the collocation points.
    """

    joint_tolerance_deg: _Degrees = 2.0
    base_tolerance_m: _Metres = 0.01
    velocity_tolerance: Annotated[float, Field(gt=0, le=1)] = 0.1
    current_tolerance: Annotated[float, Field(gt=0, le=1)] = 0.1
    current_floor_a: Annotated[float, Field(ge=0, le=100)] = 0.2
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-8
    atol: Annotated[float, Field(gt=0, lt=1)] = 1e-10
    closed_loop_cycles: StrictInt = Field(default=5, ge=0, le=50)
    closed_loop_joint_tolerance_deg: _Degrees = 5.0
    closed_loop_base_tolerance_m: _Metres = 0.02
    rating_tolerance: Annotated[float, Field(ge=BETWEEN_POINTS_ALLOWANCE, le=100)] = BETWEEN_POINTS_ALLOWANCE


class Running(Frozen):
    """Periodic running at a target average speed, solved on half a cycle (legs swapped at T / 2).

    The transcribed horizon is half a cycle: t = 0 at the lift-off of the left foot, a flight
    phase, then the stance of the right foot up to its lift-off at T / 2, where
    x(T / 2) = S x(0) with S swapping the left and right legs and the base advanced by
    ``speed * T / 2``.

    Attributes
    ----------
    speed_m_per_s : float, optional
        Average forward speed [m/s] (an equality); or give ``min_speed_m_per_s`` and ``max_speed_m_per_s``.
    min_speed_m_per_s, max_speed_m_per_s : float, optional
        Bounds of the average forward speed [m/s].
    swing_clearance_m : float
        Lowest contact point of the swing foot at least this high during the stance phase [m] (0: off).
    guess : {"template", "pipeline"}
        Initial guess: a template gait at the target speed built from the robot's kinematics, or
        the pipeline's running cycle (its lift-off to lift-off half cycle, time-mapped onto the phases).
    """

    speed_m_per_s: _Speed | None = None
    min_speed_m_per_s: _Speed | None = None
    max_speed_m_per_s: _Speed | None = None
    swing_clearance_m: _in(0.0, 1.0) = 0.01
    guess: Literal["template", "pipeline"] = "template"

    @model_validator(mode="after")
    def _speed(self) -> "Running":
        lo, hi = self.min_speed_m_per_s, self.max_speed_m_per_s
        if self.speed_m_per_s is None and (lo is None) != (hi is None):
            raise FieldProblems([(("speed_m_per_s",), "missing; allowed: speed_m_per_s, or both "
                                  "min_speed_m_per_s and max_speed_m_per_s")])
        if self.speed_m_per_s is not None and (lo is not None or hi is not None):
            raise FieldProblems([(("speed_m_per_s",), f"value {self.speed_m_per_s} given with speed bounds; allowed: "
                                  "either speed_m_per_s or min/max_speed_m_per_s")])
        if lo is not None and hi is not None and lo > hi:
            raise FieldProblems([(("min_speed_m_per_s",), f"value {lo}: larger than max_speed_m_per_s = {hi}; "
                                  "allowed: min_speed_m_per_s <= max_speed_m_per_s")])
        return self

    @property
    def speed_given(self) -> bool:
        """A speed or both speed bounds are set (else the retargeting derives it: ``ocp.retarget``)."""
        return self.speed_m_per_s is not None or self.min_speed_m_per_s is not None

    @property
    def speed_bounds(self) -> tuple[float, float]:
        """(lower, upper) average speed [m/s]."""
        if self.speed_m_per_s is not None:
            return self.speed_m_per_s, self.speed_m_per_s
        return self.min_speed_m_per_s, self.max_speed_m_per_s


class Retarget(Frozen):
    """Retargeting of a human running cycle (the problem's ``reference.file``) onto the robot.

    The OCP finds the periodic running motion of the robot (``running``: half cycle, legs swapped)
    closest to the human's joint angles: the objective's ``tracking`` term becomes the weighted mean
    square distance over the cycle, sum_g w_g mean_t (q_j - q_human,j)^2 [deg^2] over the joints j of
    each group g, with the human cycle aligned by its events (the human's foot strike at the robot's
    touch-down, its toe-off at the robot's lift-off, linear in time between them), so the robot may
    keep its own flight and stance times. The task: the speed and cycle time below (both fixed), the
    problem's flight, stance and peak-GRF groups and a bounded touch-down (``max_touchdown_speed_m_per_s``).

    Attributes
    ----------
    human_speed_m_per_s : float
        The human's running speed in the gait file [m/s].
    scaling : {"same_cycle", "froude"}
        ``same_cycle``: the robot runs at the human's speed and cycle time (``reference.cycle_s``);
        ``froude``: at the human's Froude number, speed and cycle scaled by sqrt(L_robot / L_human)
        (L_robot the robot's leg length, hip to sole when standing straight).
    human_leg_length_m : float, optional
        The human's leg length (greater trochanter to floor) [m]; needed by ``froude``.
    toe_off_pct : float, optional
        The human's toe-off [% of the cycle from foot strike]; default: where the file's vertical GRF
        column falls to zero, else :data:`DEFAULT_TOE_OFF_PCT`.
    weights : dict of str -> float
        Joint group -> weight of its mean square distance [1/deg^2]; groups not named weigh 1.
    max_touchdown_speed_m_per_s : float
        Largest downward speed of any contact point of the landing foot at touch-down [m/s]
        (constraint group ``touchdown_speed``).
    """

    human_speed_m_per_s: _Speed
    scaling: Literal["same_cycle", "froude"] = "same_cycle"
    human_leg_length_m: _in(0.2, 2.0) | None = None
    toe_off_pct: _in(5.0, 49.0) | None = None
    weights: dict[str, _Weight] = Field(default_factory=dict)
    max_touchdown_speed_m_per_s: _in(0.0, 10.0, open_low=True) = 0.3

    @model_validator(mode="after")
    def _leg(self) -> "Retarget":
        if self.scaling == "froude" and self.human_leg_length_m is None:
            raise FieldProblems([(("human_leg_length_m",), "missing: the Froude scaling needs the human's leg "
                                  "length; allowed: a length in m, or scaling 'same_cycle'")])
        return self

    def group_problems(self, groups: list[str]) -> list[tuple[tuple, str]]:
        """(field path, message) for every weight whose group is not one of the robot's ``groups``."""
        import difflib

        out = []
        for g in self.weights:
            if g not in groups:
                close = difflib.get_close_matches(g, groups, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                out.append((("weights", g), f"{g!r} is not a joint group of the robot{hint}; allowed: {groups}"))
        return out


#: The human toe-off [% of the cycle] when neither ``ocp.retarget.toe_off_pct`` nor a vertical GRF column
#: gives it: the BMC-RIC runners' duty factor at 2.5 m/s (38.2-40.5 %, see the shipped gait README).
DEFAULT_TOE_OFF_PCT = 39.0


class DesignRange(Frozen):
    """Bounds of one co-design parameter of one joint group (the NLP optimizes its logarithm).

    Attributes
    ----------
    min, max : float
        Bounds in the parameter's unit (> 0; ``min <= max``; equal bounds fix it).
    """

    min: _in(0.01, 3.0e5)  # the union of the lever-ratio and SEA-stiffness ranges; Design checks each
    max: _in(0.01, 3.0e5)

    @model_validator(mode="after")
    def _ordered(self) -> "DesignRange":
        if self.min > self.max:
            raise FieldProblems([(("min",), f"value {self.min}: larger than max = {self.max}; allowed: min <= max")])
        return self


class Design(Frozen):
    """Co-design: spring stiffness and lever ratio per joint group as NLP decision variables.

    Each entry is a variable y with ``p = exp(y)`` substituted into the plant's parameter vector for
    every actuated joint of the group (left and right share it), bounded by ``log(min) <= y <= log(max)``
    and started at the problem's own value. After the continuous solve (the relaxation) each
    neighbouring discrete design (per lever ratio the available values just below and above the
    relaxed one) is solved with its lever ratios fixed and the springs free, reached from the
    relaxation in ``rounding_steps`` steps of the lever ratios' bounds; the best one is re-solved as
    an ordinary problem (K and n_p fixed), re-simulated and checked.

    Attributes
    ----------
    stiffness_nm_per_rad : dict of str -> DesignRange
        Joint group -> bounds of the SEA spring stiffness K [N m/rad].
    lever_ratio : dict of str -> DesignRange
        Joint group -> bounds of the lever ratio n_p [1].
    lever_ratio_choices : list of float
        The available lever ratios [1] (rounding of the optimum; needed when ``lever_ratio`` is given).
    resolve_rounded : bool
        Solve the discrete designs and report the best one (false: report the relaxation's own,
        continuous design); either is re-solved fixed, re-simulated and checked.
    rounding_steps : int
        Steps from the relaxed lever ratios to a discrete design's (geometric in n_p) [1].
    finite_difference_step : float
        Step in log p of the central-difference check of every entry's sensitivity at the chosen
        design (two warm re-solves per entry; 0 switches it off).
    finite_difference_tolerance : float
        Relative agreement the check asks of the finite difference and the multiplier sensitivity
        (an entry where both are within 1 % of the objective per unit of log p agrees: a stationary spring) [1].
    closed_loop_gains : str
        ``scaled``: the step-3 motor PD gains of the closed-loop re-simulation follow the design
        (kp and kd in proportion to the reflected inertia: the problem's loop frequency and damping);
        ``problem``: the problem's gains as they are.
    """

    stiffness_nm_per_rad: dict[str, DesignRange] = Field(default_factory=dict)
    lever_ratio: dict[str, DesignRange] = Field(default_factory=dict)
    lever_ratio_choices: list[_in(0.01, 100.0)] = Field(default_factory=list)
    resolve_rounded: StrictBool = True
    rounding_steps: Annotated[int, Strict(), Field(ge=1, le=20)] = 4
    finite_difference_step: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=0.5)] = 0.02
    finite_difference_tolerance: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=1.0)] = 0.1
    closed_loop_gains: Literal["scaled", "problem"] = "scaled"

    @model_validator(mode="after")
    def _something(self) -> "Design":
        out = []
        if not self.stiffness_nm_per_rad and not self.lever_ratio:
            out.append(((), "no co-design parameter; allowed: at least one group under stiffness_nm_per_rad "
                        "or lever_ratio"))
        if self.lever_ratio and not self.lever_ratio_choices:
            out.append((("lever_ratio_choices",), "empty: the optimum's lever ratios are rounded to these; "
                        "allowed: a list of available n_p, e.g. [1.0, 2.0, 3.0, 4.0]"))
        for kind, (lo, hi) in (("lever_ratio", (0.01, 100.0)), ("stiffness_nm_per_rad", (0.1, 3.0e5))):
            for g, r in getattr(self, kind).items():  # the ranges of actuators.joints.<group>.<kind>
                for end in ("min", "max"):
                    value = getattr(r, end)
                    if not lo <= value <= hi:
                        out.append(((kind, g, end), f"value {value:g}: allowed: {lo:g} <= x <= {hi:g} (the range of "
                                    f"actuators.joints.<group>.{kind})"))
        for g, r in self.lever_ratio.items():
            if self.lever_ratio_choices and not any(r.min <= c <= r.max for c in self.lever_ratio_choices):
                out.append((("lever_ratio", g), f"bounds [{r.min}, {r.max}] contain none of lever_ratio_choices "
                            f"{self.lever_ratio_choices}; allowed: bounds that contain an available n_p"))
        if out:
            raise FieldProblems(out)
        return self

    def group_problems(self, groups: list[str]) -> list[tuple[tuple, str]]:
        """(field path, message) for every group name that is not one of the robot's ``groups``."""
        import difflib

        out = []
        for kind in ("stiffness_nm_per_rad", "lever_ratio"):
            for g in getattr(self, kind):
                if g not in groups:
                    close = difflib.get_close_matches(g, groups, n=1)
                    hint = f" (did you mean {close[0]!r}?)" if close else ""
                    out.append(((kind, g), f"{g!r} is not a joint group of the robot{hint}; allowed: {groups}"))
        return out


class StepControl(Frozen):
    """Step control of the contact continuation: a warm-started stage on the previous stage's mesh
    that fails, or whose objective rises by more than ``objective_rise`` (a fraction of the previous
    stage's), is solved again after a stage halfway (each contact value the geometric mean of the
    two stages'), from the last accepted point; at most ``max_halvings`` halfway stages per stage,
    the best successful attempt kept. Sharpening the contact changes an optimum by a few percent
    (ocp_hopping: 9.94 -> 9.79, ocp_hopping_built: 22.06 -> 22.04); a rise of 2x or a failure
    means IPOPT left the optimum's basin (measured on ocp_hopping's multi-start: 7.75 -> 16.7 in 682
    iterations, 9.87 -> 65.8 in 553; README "Local optima"). Stages started from another mesh
    or symmetry are not controlled.

    Attributes
    ----------
    max_halvings : int
        Halfway stages per stage (0: off).
    objective_rise : float
        Largest accepted rise of the objective over the previous stage's, as a fraction of it.
    max_iter : int or None
        Iteration limit of each attempt at a controlled stage (and of its halfway stages) where it is
        below the stage's own limit (the stage's ``max_iter``, else ``ocp.solver.max_iter``): an
        attempt stopped by it counts as failed and the step is halved. Where no attempt at the stage
        succeeded and one was stopped by this limit, the stage is solved once more from the last
        accepted point with its own limit, so a step that converges within that limit still does.
        Successful contact steps of ocp_hopping took 18-121 iterations; the failures ran to 1000 (60-140 s
        each at 160 intervals) or ended in another basin after 553-682 (measured, README "Local optima").
        None: every attempt has the stage's own limit.
    """

    max_halvings: StrictInt = Field(default=2, ge=0, le=6)
    objective_rise: Annotated[float, Field(gt=0, le=100)] = 0.25
    max_iter: StrictInt | None = Field(default=150, ge=1, le=100_000)


class Starts(Frozen):
    """Multi-start: the whole continuation from several initial guesses, the best optimum reported.

    The hopping OCP has many local optima, and IPOPT's path to one is chaotic: on ocp_hopping's
    first stage (40 intervals, soft contact) guesses that differ by 1e-9 of each variable's scale
    reach objectives from 8.2 to 78, and the best first-stage optimum need not survive the contact
    sharpening (measured, README "Local optima"). ``count`` runs of the continuation are made, from
    the guess itself and from ``count - 1`` copies of it perturbed by Gaussian noise of ``spread``
    times each variable's scale (start k uses the seed k, so a run is repeatable on one machine);
    the result is the best successful final stage (none successful: the first start's).

    Attributes
    ----------
    count : int
        Number of runs of the continuation (1: the guess only).
    spread : float
        Standard deviation of the perturbation, as a fraction of each decision variable's scale
        (volts by the supply, times by the cycle, ...).
    tolerance : float
        A start whose final objective is within this fraction of the best one reached it; where
        fewer than all solved starts did, the result says so (the problem has other local optima
        on the way).
    from_store : bool
        Also start the final stage from the nearest stored optimum of a neighbouring problem (the
        same NLP structure; see :mod:`biped_ocp.ocp.store`), beside the other starts, and store the
        optimum found.
    """

    count: StrictInt = Field(default=1, ge=1, le=32)
    spread: Annotated[float, Field(gt=0, le=0.5)] = 0.01
    tolerance: Annotated[float, Field(gt=0, le=1)] = 0.01
    from_store: bool = True


class Ocp(Frozen):
    """A periodic optimal-control problem on the problem's robot, actuators and contact.

    Attributes
    ----------
    transcription, mesh, cycle, constraints, objective, continuation, starts, step_control, elastic, solver,
    resimulation
        See the classes.
    design : Design, optional
        Co-design of springs and lever ratios (absent: the problem's own, fixed).
    symmetry : {"mirror", "none", "half_cycle"}
        ``mirror``: synchronous hopping solved on one leg and the base (the left leg copies the
        right); ``none``: both legs are decision variables; ``half_cycle``: running, both legs on
        half a cycle with the legs swapped at its end (needs ``running``).
    running : Running, optional
        Periodic running at a target speed (absent: hopping).
    retarget : Retarget, optional
        Retarget the reference's human running cycle onto the robot (needs ``running``; derives its
        speed and the cycle time).
    anchor : {"liftoff", "reference"}
        Phase anchor: t = 0 at the start of the flight phase, or at t = 0 of the reference cycle
        (tracking problems; needs a fixed cycle).
    initial_guess : {"pipeline", "reference"}
        A settled cycle of the pipeline's step 3, or the reference motion with the robot standing.
    settle_cycles : int
        Cycles of the pipeline skipped before the one used as the guess.
    cable_smoothing_nm : float
        Width [N m] of the softplus that replaces a u-SEA cable's max(0, tau) in the NLP's plant
        (the simulators keep the exact max); the smooth torque exceeds the exact one by at most
        ``cable_smoothing_nm * ln 2``.
    """

    transcription: Transcription = Transcription()
    mesh: Mesh = Mesh()
    cycle: Cycle = Cycle()
    symmetry: Literal["mirror", "none", "half_cycle"] = "mirror"
    anchor: Literal["liftoff", "reference"] = "liftoff"
    constraints: Constraints = Constraints()
    objective: Objective
    continuation: list[ContinuationStage] = Field(default_factory=list)
    starts: Starts = Starts()
    step_control: StepControl = StepControl()
    initial_guess: Literal["pipeline", "reference"] = "pipeline"
    settle_cycles: StrictInt = Field(default=3, ge=0, le=50)
    cable_smoothing_nm: _in(0.0, 100.0, open_low=True) = 0.1
    elastic: Elastic = Elastic()
    solver: OcpSolver = OcpSolver()
    resimulation: Resimulation = Resimulation()
    design: Design | None = None
    running: Running | None = None
    retarget: Retarget | None = None

    @model_validator(mode="after")
    def _consistent(self) -> "Ocp":
        c = self.constraints
        out = []
        if c.flight_time.enabled and c.stance_time.enabled and \
                c.flight_time.min_s + c.stance_time.min_s > self.cycle.longest:
            out.append((("constraints", "stance_time", "min_s"),
                        f"value {c.stance_time.min_s}: with the minimum flight {c.flight_time.min_s} s longer than the "
                        f"longest cycle {self.cycle.longest} s; allowed: flight_time.min_s + stance_time.min_s <= "
                        "the cycle"))
        if c.flight_time.enabled and c.flight_time.min_s >= self.cycle.longest:
            out.append((("constraints", "flight_time", "min_s"),
                        f"value {c.flight_time.min_s}: not shorter than the longest cycle {self.cycle.longest} s; "
                        "allowed: a minimum flight time below the cycle (cycle.max_s or cycle.duration_s)"))
        if self.anchor == "reference" and self.cycle.duration_s is None:
            out.append((("anchor",), "value 'reference' needs a fixed cycle; allowed: cycle.duration_s set"))
        if self.anchor == "reference" and c.flight_time.enabled:
            out.append((("constraints", "flight_time", "enabled"), "value true: anchor 'reference' has no flight "
                        "phase; allowed: false"))
        if self.objective.clearance > 0 and not c.flight_time.enabled:
            out.append((("objective", "clearance"), f"value {self.objective.clearance}: the clearance is measured at "
                        "mid-flight, and the problem has no flight phase; allowed: 0, or constraints.flight_time "
                        "enabled"))
        out.extend(self._retarget_problems())
        if self.objective.tracking > 0 and self.anchor != "reference" and self.retarget is None:
            out.append((("objective", "tracking"), f"value {self.objective.tracking}: a tracking term needs the "
                        "reference's time; allowed: 0, or anchor 'reference'"))
        if c.tracking_tolerance.enabled and self.anchor != "reference":
            out.append((("constraints", "tracking_tolerance", "enabled"), "value true: needs anchor 'reference'; "
                        "allowed: false, or anchor 'reference'"))
        if (self.running is not None) != (self.symmetry == "half_cycle"):
            out.append((("symmetry",), f"value {self.symmetry!r}: "
                        + ("running needs the half-cycle symmetry; allowed: 'half_cycle'" if self.running is not None
                           else "'half_cycle' is for running; allowed: 'mirror' or 'none', or add a running section")))
        for k, st in enumerate(self.continuation):
            if st.symmetry is not None and self.symmetry == "half_cycle":
                out.append((("continuation", k, "symmetry"), f"value {st.symmetry!r}: running solves every stage on "
                            "the half cycle; allowed: unset"))
        if self.running is not None and not c.flight_time.enabled:
            out.append((("constraints", "flight_time", "enabled"), "value false: running has a flight phase; "
                        "allowed: true"))
        if out:
            raise FieldProblems(out)
        return self

    def _retarget_problems(self) -> list[tuple[tuple, str]]:
        """The retargeting's needs: a running section whose speed it derives, no fixed cycle, a tracking weight."""
        run, out = self.running, []
        if self.retarget is None:
            if run is not None and not run.speed_given:
                out.append((("running", "speed_m_per_s"), "missing; allowed: speed_m_per_s, or both "
                            "min_speed_m_per_s and max_speed_m_per_s (or an ocp.retarget section, which derives it)"))
            return out
        if run is None:
            out.append((("retarget",), "retargeting finds a running motion; allowed: with an ocp.running section"))
        elif run.speed_given:
            out.append((("running", "speed_m_per_s"), "given with ocp.retarget, which derives the speed from "
                        "retarget.human_speed_m_per_s and retarget.scaling; allowed: unset"))
        if self.cycle.duration_s is not None:
            out.append((("cycle", "duration_s"), f"value {self.cycle.duration_s}: ocp.retarget derives the cycle "
                        "time from reference.cycle_s and retarget.scaling; allowed: unset"))
        if self.objective.tracking <= 0:
            out.append((("objective", "tracking"), f"value {self.objective.tracking}: the retargeting's objective "
                        "is the distance to the human angles; allowed: a weight > 0"))
        return out
