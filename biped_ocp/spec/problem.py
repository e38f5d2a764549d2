"""Schema of a problem file: robot, motion, reference, actuators, contact, pipeline, solver, report.

Every field has a default in code where the paper gives one; unknown keys are errors. Units are SI
except where the key's suffix says otherwise (``*_deg``, ``*_rpm``); :mod:`biped_ocp.model` converts.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AllowInfNan, Field, Strict, field_validator

from biped_ocp.spec.base import (
    FiniteFloat,
    Frozen,
    NonNegativeFloat,
    PositiveFloat,
    StrictBool,
    StrictInt,
)
from biped_ocp.spec.checks_schema import Checks
from biped_ocp.spec.robot_schema import RobotDescription

MotionKind = Literal["hopping", "running"]
SeaKind = Literal["bidirectional", "unidirectional"]


def _key_to_str(v: object) -> object:
    """Catalog keys may be written as bare order numbers (``310007``)."""
    return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


class Motion(Frozen):
    """Which base motion the robot may perform.

    Attributes
    ----------
    kind : {"hopping", "running"}
        ``hopping``: the base moves vertically only (1-D); ``running``: the base moves in the
        sagittal plane (x and z) with the trunk pitch held, as on a boom (2-D).
    initial_clearance_m : float
        Height of the lowest contact point above the undeformed ground at t = 0 [m]; a negative
        value starts in penetration. The default starts at the static equilibrium penetration.
    initial_speed_m_per_s : float
        Initial forward speed of the base [m/s] (running only).
    """

    kind: MotionKind
    initial_clearance_m: FiniteFloat | None = None
    initial_speed_m_per_s: FiniteFloat = 0.0

    @property
    def base_axes(self) -> tuple[str, ...]:
        """Translational base degrees of freedom, in order."""
        return ("z",) if self.kind == "hopping" else ("x", "z")


class HoppingReference(Frozen):
    """Synchronous two-legged hopping between two leg configurations (paper Sec. V-A).

    Attributes
    ----------
    q1_deg, q2_deg : dict
        Joint angles of the two configurations per actuator group [deg].
    cycle_s : float
        Duration of one oscillation q1 -> q2 -> q1 [s].
    turnaround_s : float
        Duration of each velocity reversal of the Gaussian-smoothed triangle-wave profile [s]
        (shorter = closer to the paper's constant-speed profile, higher peak accelerations).
    start : {"q1", "q2"}
        Configuration at t = 0.
    """

    kind: Literal["hopping"] = "hopping"
    q1_deg: dict[str, FiniteFloat] = Field(default_factory=lambda: {"hip": 0.0, "knee": -10.0, "ankle": -35.0})
    q2_deg: dict[str, FiniteFloat] = Field(default_factory=lambda: {"hip": 20.0, "knee": -50.0, "ankle": 0.0})
    cycle_s: PositiveFloat = 0.32
    turnaround_s: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=0.1)] = 0.006
    start: Literal["q1", "q2"] = "q1"


class RunningReference(Frozen):
    """Running from human mean joint angles, time-scaled to ``cycle_s`` (paper Sec. V-B).

    Attributes
    ----------
    file : str, optional
        CSV of the shipped form (gait_cycle_pct, hip/knee/ankle columns); relative paths are
        relative to the problem file. Default: the shipped BMC-RIC mean cycle at 2.5 m/s.
    cycle_s : float
        Stride (gait cycle) duration [s]; default the paper's 0.8621 s.
    clip_to_range : bool
        Smoothly limit the human angles to the robot's joint ranges.
    """

    kind: Literal["running"] = "running"
    file: str | None = None
    cycle_s: PositiveFloat = 0.8621
    clip_to_range: StrictBool = False


class MotorParameters(Frozen):
    """Explicit DC-motor parameters (instead of a catalog key).

    Attributes
    ----------
    torque_constant_nm_per_a : float
        k_t [N m/A].
    back_emf_constant_v_s_per_rad : float
        k_v (the paper's "speed constant") [V s/rad].
    resistance_ohm : float
        Terminal resistance R_a [ohm].
    inductance_h : float
        Terminal inductance [H]; 0 neglects it, as the paper does.
    rotor_inertia_kg_m2 : float
        I_m [kg m^2].
    viscous_damping_nm_s_per_rad : float
        d_m, motor-side viscous friction [N m s/rad].
    nominal_current_a, max_speed_rpm : float, optional
        Limits for sizing checks.
    """

    name: str = "explicit motor"
    torque_constant_nm_per_a: PositiveFloat
    back_emf_constant_v_s_per_rad: PositiveFloat
    resistance_ohm: PositiveFloat
    inductance_h: NonNegativeFloat = 0.0
    rotor_inertia_kg_m2: PositiveFloat
    viscous_damping_nm_s_per_rad: NonNegativeFloat = 0.0
    nominal_current_a: PositiveFloat | None = None
    max_speed_rpm: PositiveFloat | None = None


class GearheadParameters(Frozen):
    """Explicit gearhead parameters (instead of a catalog key).

    Attributes
    ----------
    ratio : float
        n_g, input speed / output speed (> 0).
    inertia_kg_m2 : float
        I_g, at the input [kg m^2].
    viscous_damping_nm_s_per_rad : float
        d_g, input side [N m s/rad].
    efficiency : float
        Mechanical efficiency in (0, 1]; 1 keeps the paper's loss model (viscous only).
    """

    name: str = "explicit gearhead"
    ratio: PositiveFloat
    inertia_kg_m2: NonNegativeFloat = 0.0
    viscous_damping_nm_s_per_rad: NonNegativeFloat = 0.0
    efficiency: Annotated[float, Field(gt=0, le=1)] = 1.0


class JointActuator(Frozen):
    """Actuation unit of one joint group: geared DC motor + elastic (cable/spring) transmission.

    Attributes
    ----------
    motor : str or MotorParameters
        Catalog key / order number, or explicit parameters.
    gearhead : str or GearheadParameters
        Catalog key / order number, or explicit parameters.
    lever_ratio : float
        n_p, the cable lever-arm ratio of the elastic transmission (> 0).
    stiffness_nm_per_rad : float
        Torsional spring stiffness K at the joint [N m/rad] (> 0).
    damping_nm_s_per_rad : float
        Transmission damping d_e [N m s/rad].
    sea : {"bidirectional", "unidirectional"}
        b-SEA (spring both ways) or u-SEA (one cable that only pulls).
    pull_direction : {1, -1}
        For a u-SEA: the sign of joint torque the cable can produce (+1 pulls toward + angles).
    """

    motor: str | MotorParameters
    gearhead: str | GearheadParameters
    lever_ratio: PositiveFloat
    stiffness_nm_per_rad: PositiveFloat
    damping_nm_s_per_rad: NonNegativeFloat = 0.05
    sea: SeaKind = "bidirectional"
    pull_direction: Literal[1, -1] = 1

    _k = field_validator("motor", "gearhead", mode="before")(_key_to_str)


class BiarticularSpring(Frozen):
    """Passive cable with a spring spanning two joints (RF, BF, GAS of the paper's Fig. 2).

    The cable length change is ``sum(lever_arm_i * (q_i - rest_angle_i))``; the spring force is
    ``stiffness * stretch`` when ``one_sided`` and the stretch is positive (a cable only pulls),
    and its joint torques are ``-lever_arm_i * force``.

    Attributes
    ----------
    name : str
        Label (e.g. ``"GAS"``).
    joints : (str, str)
        The two actuator groups spanned (applied to both legs).
    lever_arms_m : (float, float)
        Signed moment arms [m].
    rest_angles_deg : (float, float)
        Joint angles at which the cable is just taut [deg].
    stiffness_n_per_m : float
        Linear spring stiffness [N/m].
    one_sided : bool
        Cable (pulls only) or linear spring (both ways).
    """

    name: str
    joints: tuple[str, str]
    lever_arms_m: tuple[FiniteFloat, FiniteFloat]
    rest_angles_deg: tuple[FiniteFloat, FiniteFloat] = (0.0, 0.0)
    stiffness_n_per_m: PositiveFloat
    one_sided: StrictBool = True


class Actuators(Frozen):
    """Actuation of all joint groups (the same unit in both legs).

    Attributes
    ----------
    supply_voltage_v : float
        Supply (PWM) voltage limit [V]; 24 V on BioBiped1.
    catalog : str, optional
        Directory or file of a user catalog; default the shipped maxon catalog.
    joints : dict
        Actuator per joint group (keys are the robot's joint ``group`` labels).
    biarticular : list
        Optional passive biarticular springs.
    """

    supply_voltage_v: PositiveFloat = 24.0
    catalog: str | None = None
    joints: dict[str, JointActuator]
    biarticular: list[BiarticularSpring] = Field(default_factory=list)


class Contact(Frozen):
    """Compliant ground contact: Hunt-Crossley normal force and regularized Coulomb friction.

    Normal force ``F_n = k * d**n * (1 + 1.5 * c * dd)`` for penetration ``d`` > 0 (smoothed by
    ``smoothing_m``), friction ``F_t = -mu * F_n * tanh(v_t / v_eps)``.

    Attributes
    ----------
    stiffness_n_per_m_pow : float
        k [N/m^n].
    exponent : float
        n (1.5 for Hertzian contact).
    damping_s_per_m : float
        Hunt-Crossley c [s/m].
    friction_coefficient : float
        mu.
    friction_velocity_m_per_s : float
        v_eps, tangential speed at which friction reaches tanh(1) = 76 % of mu F_n [m/s].
    smoothing_m : float
        Penetration smoothing length of the softplus that replaces max(d, 0) [m].
    """

    model: Literal["hunt_crossley"] = "hunt_crossley"
    stiffness_n_per_m_pow: PositiveFloat = 2.0e6
    exponent: Annotated[float, Field(ge=1.0, le=3.0)] = 1.5
    damping_s_per_m: NonNegativeFloat = 1.0
    friction_coefficient: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=3.0)] = 0.8
    friction_velocity_m_per_s: PositiveFloat = 0.01
    smoothing_m: PositiveFloat = 1.0e-4


class PDGains(Frozen):
    """Proportional and derivative gains per joint group.

    Attributes
    ----------
    kp : dict
        [N m/rad] per group.
    kd : dict
        [N m s/rad] per group.
    """

    kp: dict[str, NonNegativeFloat]
    kd: dict[str, NonNegativeFloat]


class DerivativeFilter(Frozen):
    """Numerical differentiation and filtering of theta_c (paper step 3).

    Attributes
    ----------
    cutoff_hz : float
        Cut-off of the zero-phase 4th-order Butterworth low-pass applied before differencing [Hz].
    """

    cutoff_hz: PositiveFloat = 40.0


class Integrator(Frozen):
    """Stiff integrator settings for the forward simulations (steps 1 and 3).

    Attributes
    ----------
    method : {"cvodes", "idas"}
        SUNDIALS BDF integrator through CasADi.
    rtol, atol : float
        Relative and absolute tolerance.
    output_step_s : float
        Sample period of the recorded signals [s].
    """

    method: Literal["cvodes", "idas"] = "cvodes"
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-5
    atol: Annotated[float, Field(gt=0, lt=1)] = 1e-7
    output_step_s: PositiveFloat = 1e-3


class Pipeline(Frozen):
    """The three-step pipeline of the paper (Sec. IV-A).

    Attributes
    ----------
    duration_s : float
        Simulated time [s].
    stiff_pd : PDGains
        Step 1 joint PD gains (stiff robot).
    motor_pd : PDGains
        Step 3 motor PD gains (on theta_c, joint side, reflected).
    feedforward : bool
        Add tau_mc of eq. (5) as feedforward in step 3.
    voltage_clip_smoothing_v : float
        Corner rounding of the supply-voltage clip [V] (0: exact clip).
    derivative_filter : DerivativeFilter
        How dtheta_c and ddtheta_c are obtained.
    integrator : Integrator
        Integration settings.
    """

    duration_s: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=60.0)] = 1.5
    stiff_pd: PDGains
    motor_pd: PDGains
    feedforward: StrictBool = True
    voltage_clip_smoothing_v: NonNegativeFloat = 0.05
    derivative_filter: DerivativeFilter = DerivativeFilter()
    integrator: Integrator = Integrator()


class Solver(Frozen):
    """IPOPT settings for optimal-control problems.

    Attributes
    ----------
    max_iter : int
        Iteration limit.
    tol : float
        IPOPT convergence tolerance.
    print_level : int
        IPOPT verbosity (0-12).
    """

    max_iter: StrictInt = Field(default=500, ge=1)
    tol: Annotated[float, Field(gt=0, lt=1)] = 1e-6
    print_level: StrictInt = Field(default=0, ge=0, le=12)


class Sizing(Frozen):
    """Catalog screen settings (``biped-ocp size``).

    Attributes
    ----------
    lever_ratios : list of float
        n_p grid tried for every joint group [1].
    objective : {"mass", "energy", "margin"}
        Ranking of the candidates.
    efficiency_model : {"driving", "both", "none"}
        How gearhead efficiency enters the screen (see :class:`biped_ocp.sizing.SizingOptions`).
    motor_families : list of str
        Restrict the screen to these motor families (empty: all).
    current_limit_a : float, optional
        Peak current of the motor driver [A] (default: the catalog's stall current).
    ambient_temperature_c : float
        Ambient temperature of the thermal model [C].
    shortlist : int
        Units drawn in the report's figures.
    confirm : int
        Best units re-checked by the full step-3 simulation.
    """

    lever_ratios: list[PositiveFloat] = Field(default_factory=lambda: [float(n) for n in range(1, 11)], min_length=1)
    objective: Literal["mass", "energy", "margin"] = "mass"
    efficiency_model: Literal["driving", "both", "none"] = "driving"
    motor_families: list[str] = Field(default_factory=list)
    current_limit_a: PositiveFloat | None = None
    ambient_temperature_c: Annotated[float, Strict(), AllowInfNan(False), Field(ge=-40, le=80)] = 25.0
    shortlist: StrictInt = Field(default=3, ge=0, le=10)
    confirm: StrictInt = Field(default=3, ge=0, le=10)


class Report(Frozen):
    """Report settings.

    Attributes
    ----------
    directory : str
        Parent folder of the report; the report goes to ``<directory>/<problem name>/``.
    animation : bool
        Write the stick-figure animation (GIF).
    """

    directory: str = "reports"
    animation: StrictBool = True


class Problem(Frozen):
    """A complete problem file.

    Attributes
    ----------
    name : str
        Problem name (default: the file stem); names the report folder.
    description : str
        Free text.
    robot : RobotDescription
        The robot (a path to a robot file is resolved by the loader).
    motion, reference, actuators, contact, pipeline, solver, sizing, report
        See the respective classes.
    """

    name: str = Field(default="", pattern=r"^[A-Za-z0-9_.\-]*$")
    description: str = ""
    robot: RobotDescription
    motion: Motion
    reference: Annotated[HoppingReference | RunningReference, Field(discriminator="kind")]
    actuators: Actuators
    contact: Contact = Contact()
    pipeline: Pipeline
    solver: Solver = Solver()
    sizing: Sizing = Sizing()
    report: Report = Report()
    checks: Checks = Checks()  # thresholds of the simulation status and design verdict
