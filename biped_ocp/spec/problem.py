"""Schema of a problem file: robot, motion, reference, actuators, contact, pipeline, solver, report.

Every field has a default in code where the paper gives one; unknown keys are errors. Units are SI
except where the key's suffix says otherwise (``*_deg``, ``*_rpm``); :mod:`biped_ocp.model` converts.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import AllowInfNan, Field, Strict, field_validator, model_validator

from biped_ocp.spec.base import (
    FieldProblems,
    FiniteFloat,
    Frozen,
    StrictBool,
    StrictInt,
)
from biped_ocp.spec.checks_schema import Checks
from biped_ocp.spec.driver import Driver
from biped_ocp.spec.ocp import Ocp
from biped_ocp.spec.ratings import Ratings
from biped_ocp.spec.robot_schema import RobotDescription

MotionKind = Literal["hopping", "running"]
SeaKind = Literal["bidirectional", "unidirectional"]

#: Shortest motion cycle [s] (hopping oscillation or running stride): 20 Hz, several times the
#: fastest hopping or stride frequency of legged robots (a few Hz; BioBiped1 hops at 3.1 Hz).
#: A 1 ms cycle passed validation and the stiff integration then never finished.
MIN_CYCLE_S = 0.05
#: Most harmonics of the hopping profile. The reference is compiled into the simulator's C code,
#: and its size grows with the harmonics: measured on the 2-core development machine, the first
#: (uncached) build took 34 s with 264 harmonics (turnaround 3 ms, cycle 0.32 s) and 180 s with
#: 790 (0.8 ms); 300 keeps it under about a minute. In turnaround terms: at least about cycle / 120
#: (2.6 ms for the paper's 0.32 s cycle); the shipped problems use 6-10 ms (80-130 harmonics).
MAX_HARMONICS = 300
#: Default harmonics of the running fit; equals :data:`biped_ocp.reference.RUNNING_N_HARMONICS`.
RUNNING_HARMONICS = 12
#: Most harmonics of the running fit: a gait CSV with one sample per percent of the cycle
#: supports at most 49 (2 K + 1 <= 100 samples below 100 %).
MAX_RUNNING_HARMONICS = 49
#: Largest PD gain [N m/rad for kp, N m s/rad for kd]: 1000x the paper's largest kp (200, Table I).
#: With kp = 2e5 N m/rad on a light link (about 1e-3 kg m^2 about its joint, a foot) the closed
#: loop rings at sqrt(kp / I) = 1.4e4 rad/s, which the stiff integrator still resolves in some 1e5
#: steps per simulated second; kp = 1e12 (3e7 rad/s) ran for more than 7 min.
MAX_GAIN = 2.0e5
#: Largest spring stiffness of an elastic transmission [N m/rad]: 1000x the paper's 100-290 N m/rad
#: (Table I); a stiffer "spring" is a rigid transmission and makes step 3 as stiff as a 1e12 gain.
MAX_SEA_STIFFNESS_NM_PER_RAD = 3.0e5
#: Finest output step [s]: 1e-5 s is 300x finer than the fastest actuator dynamics (the
#: reflected motor time constant, about 3 ms) and 100x finer than the default 1 ms; a finer grid
#: records nothing new. 1e-9 s asked for an 11 GiB allocation.
MIN_OUTPUT_STEP_S = 1.0e-5
#: Most output samples per simulation (duration / output step). Measured on the hopping problem: a
#: run holds about 10 kB per sample (stiff and elastic trajectories, signals, skeleton points;
#: 0.5 s at 1e-5 s = 50 000 samples raised the peak memory by 500 MB). 60 000 keeps a run near
#: 600 MB, below the 2 GB target, and admits the longest duration (60 s) at the default 1 ms step.
MAX_OUTPUT_SAMPLES = 60_000
#: Fewest output samples per simulation: step 2 differentiates theta_c after a zero-phase
#: 4th-order Butterworth filter, whose forward-backward pass pads 15 samples at each end.
MIN_OUTPUT_SAMPLES = 32
#: Largest derivative-filter cut-off as a fraction of the Nyquist frequency 1 / (2 output_step):
#: the digital Butterworth design needs a normalized cut-off below 1; 0.99 is where step 2 used to
#: clamp a larger value silently.
MAX_CUTOFF_FRACTION_OF_NYQUIST = 0.99

#: Longest motion cycle [s]: a hop or stride of 10 s is slower than any gait a legged robot
#: performs (BioBiped1 hops at 0.32 s, runs at 0.86 s).
MAX_CYCLE_S = 10.0
#: Physical ranges of the problem's parameters, from a 0.5 kg hopper to a 100 kg humanoid driven
#: by geared DC motors; each states why. A value outside is a typo or a unit mistake, not a design.
#: Lever (pulley) ratio n_p: a ratio of two radii on the robot's links, at most 1 cm against 1 m
#: either way; BioBiped1 uses 3 (the screen's default grid 1-10).
LEVER_RATIO_RANGE = (0.01, 100.0)
#: Gearhead ratio n_g: 1 (direct drive) to 10 000 (maxon's largest multi-stage gearheads are
#: near 6000:1); a ratio below 1 is a speed-up no gearhead of the catalog has.
GEAR_RATIO_RANGE = (1.0, 1.0e4)
#: Gearhead efficiency: at least 0.05 (a self-locking worm stage is about 0.3; below 5 % nothing
#: moves), at most 1 (a gearhead cannot give more power than it gets).
EFFICIENCY_RANGE = (0.05, 1.0)
#: Torque constant k_t [N m/A] and back-EMF constant k_e [V s/rad] (one constant in SI): from
#: 0.1 mN m/A (the smallest coreless motors, about 1 mN m/A) to 10 N m/A (large torque motors,
#: about 1 N m/A).
MOTOR_CONSTANT_RANGE = (1.0e-4, 10.0)
#: How far k_t [N m/A] and k_e [V s/rad] may differ, relative: they are one constant in SI units
#: (maxon's k_n k_t = 30000/pi rule, printed to 3 digits, so within 1 %); 5 % keeps rounded
#: datasheet values and refuses a motor that gives more mechanical than electrical power.
MOTOR_CONSTANT_MISMATCH = 0.05
#: Terminal resistance [ohm]: 1 mohm (large low-voltage motors, about 0.03 ohm) to 1 kohm (small
#: high-voltage windings, a few hundred ohm).
RESISTANCE_RANGE_OHM = (1.0e-3, 1.0e3)
#: Terminal inductance [H]: 0 (neglected, as the paper does) to 0.1 H (small motors: a few mH).
MAX_INDUCTANCE_H = 0.1
#: Mass of a motor or a gearhead [kg]: above 0, at most 20 kg, over five times the heaviest motor (2.1 kg)
#: and gearhead (3.7 kg) of the shipped maxon catalog; a heavier figure is grams written as kilograms.
MAX_PART_MASS_KG = 20.0
#: Rotor (and gearhead input) inertia [kg m^2]: 1e-10 (0.001 g cm^2, below the smallest maxon
#: rotors) to 0.01 (above the largest flat motors, 0.3 g m^2).
INERTIA_RANGE_KG_M2 = (1.0e-10, 1.0e-2)
#: Largest motor- or gearhead-side viscous damping [N m s/rad]: maxon motors have about 1e-6;
#: 0.1 would stall a large motor at a fraction of its no-load speed.
MAX_MOTOR_DAMPING_NM_S_PER_RAD = 0.1
#: Largest transmission damping d_e at the joint [N m s/rad]: 10x the largest PD kd of the
#: shipped problems (50 N m s/rad; their cables have 0.05); more is a brake, not a cable.
MAX_TRANSMISSION_DAMPING_NM_S_PER_RAD = 500.0
#: Softest SEA spring [N m/rad]: 0.1 N m/rad turns by a radian under 0.1 N m, about the weight
#: of a 0.5 kg hopper's foot on a 2 cm lever (BioBiped1's springs are 100-290 N m/rad).
MIN_SEA_STIFFNESS_NM_PER_RAD = 0.1
#: Supply voltage [V]: 1 V to 400 V (maxon motors are wound for 6-48 V; large humanoids run
#: 48-100 V buses; 400 V is an industrial drive's DC link).
SUPPLY_VOLTAGE_RANGE_V = (1.0, 400.0)
#: Current [A] of a limit (motor, driver, screen): at least 10 mA (the smallest maxon motors draw
#: tens of mA; less moves no leg), at most 1000 A (the biggest maxon drivers give 50 A peak,
#: industrial servo drives a few hundred).
MIN_CURRENT_A = 0.01
MAX_CURRENT_A = 1000.0
#: Largest motor speed [rpm] of a limit: maxon's fastest motors turn at 100 000 rpm.
MAX_MOTOR_SPEED_RPM = 2.0e5
#: Contact stiffness k of the Hunt-Crossley law [N/m^n]: from 1e3 (a gym mat: a 0.5 kg hopper
#: sinks 3 cm into it at n = 1.5) to 1e12 (steel on steel); the shipped problems use 2e6.
#: 1e-3 let the robot sink 1.27 km into the ground.
CONTACT_STIFFNESS_RANGE = (1.0e3, 1.0e12)
#: Largest Hunt-Crossley damping c [s/m]: the contact literature uses 0.1-5 s/m (the shipped
#: problems 1-3); at 100 s/m an impact at 1 m/s multiplies the spring force by 150.
MAX_CONTACT_DAMPING_S_PER_M = 100.0
#: Friction regularization speed v_eps [m/s]: 0.01 mm/s (below it the friction law is as stiff
#: as a rigid stick) to 1 m/s (beyond it the feet slide at running speed with no friction).
FRICTION_VELOCITY_RANGE_M_PER_S = (1.0e-5, 1.0)
#: Penetration smoothing length [m]: 1e-7 (a tenth of a micrometre) to 1 cm (the smoothing
#: would be as deep as the largest plausible penetration).
SMOOTHING_RANGE_M = (1.0e-7, 1.0e-2)
#: Initial clearance of the lowest contact point [m]: 1 m into the ground (still simulated, so
#: that the plausibility check reports it) to 10 m up (no robot drops from higher).
INITIAL_CLEARANCE_RANGE_M = (-1.0, 10.0)
#: Initial forward speed [m/s]: 15 m/s is faster than any legged robot or human sprinter (12 m/s).
MAX_INITIAL_SPEED_M_PER_S = 15.0
#: Derivative-filter cut-off [Hz]: at least 0.1 Hz, a tenth of the slowest motion cycle's
#: frequency; a lower cut-off filters the motion itself away.
MIN_CUTOFF_HZ = 0.1
#: Smallest integrator tolerance: 1e-14 is a hundred times double precision; a tighter
#: tolerance cannot be met.
MIN_TOLERANCE = 1.0e-14
#: Largest rounding of the voltage clip [V]: 10 V would blur a 24 V supply's limit.
MAX_CLIP_SMOOTHING_V = 10.0
#: Biarticular spring: lever arms at most 0.5 m (longer than a thigh's width by far), stiffness
#: at most 1e7 N/m (a steel cable of 1 m; BioBiped1's are 1e3-1e4 N/m).
MAX_BIARTICULAR_LEVER_M = 0.5
MAX_BIARTICULAR_STIFFNESS_N_PER_M = 1.0e7
#: Most IPOPT iterations: 100x the default 500; the shipped OCPs converge in a few hundred, and an
#: iteration of a 160-interval mesh takes about 0.1 s, so 1e5 is already hours.
MAX_SOLVER_ITERATIONS = 100_000
#: Angles [deg] given in the problem file (rest angles): within one turn either way.
MAX_ANGLE_DEG = 360.0


#: Default width [W] of the smooth switch between the motoring and back-driven efficiency of a gearhead
#: (``actuators.efficiency_switch_w``).
EFFICIENCY_SWITCH_POWER_W = 0.5


def _ranged(lo: float | None = None, hi: float | None = None, *, gt: float | None = None) -> object:
    """A strict finite float within [lo, hi] (or above ``gt``)."""
    return Annotated[float, Strict(), AllowInfNan(False), Field(ge=lo, gt=gt, le=hi)]


_Gain = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=MAX_GAIN)]
_Cycle = Annotated[float, Strict(), AllowInfNan(False), Field(ge=MIN_CYCLE_S, le=MAX_CYCLE_S)]
_LeverRatio = _ranged(*LEVER_RATIO_RANGE)
_Current = _ranged(MIN_CURRENT_A, MAX_CURRENT_A)
_Angle = _ranged(-MAX_ANGLE_DEG, MAX_ANGLE_DEG)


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
    initial_clearance_m: _ranged(*INITIAL_CLEARANCE_RANGE_M) | None = None
    initial_speed_m_per_s: _ranged(-MAX_INITIAL_SPEED_M_PER_S, MAX_INITIAL_SPEED_M_PER_S) = 0.0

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
        Duration of one oscillation q1 -> q2 -> q1 [s], at least :data:`MIN_CYCLE_S`.
    turnaround_s : float
        Duration of each velocity reversal of the Gaussian-smoothed triangle-wave profile [s]
        (shorter = closer to the paper's constant-speed profile, higher peak accelerations); at
        most half the cycle, and long enough that the profile needs at most
        :data:`MAX_HARMONICS` harmonics (about cycle_s / 120).
    n_harmonics : int, optional
        Odd harmonics of the profile; default as many as the 1e-13 truncation rule of
        :func:`biped_ocp.reference.hopping_reference` needs.
    start : {"q1", "q2"}
        Configuration at t = 0.
    """

    kind: Literal["hopping"] = "hopping"
    q1_deg: dict[str, FiniteFloat] = Field(default_factory=lambda: {"hip": 0.0, "knee": -10.0, "ankle": -35.0})
    q2_deg: dict[str, FiniteFloat] = Field(default_factory=lambda: {"hip": 20.0, "knee": -50.0, "ankle": 0.0})
    cycle_s: _Cycle = 0.32
    turnaround_s: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=0.1)] = 0.006
    n_harmonics: Annotated[int, Strict(), Field(ge=1, le=MAX_HARMONICS)] | None = None
    start: Literal["q1", "q2"] = "q1"

    @model_validator(mode="after")
    def _profile_fits(self) -> "HoppingReference":
        if self.turnaround_s > 0.5 * self.cycle_s:
            raise FieldProblems([(("turnaround_s",), f"value {self.turnaround_s:g} s is longer than half the cycle; "
                                  f"allowed: at most cycle_s / 2 = {0.5 * self.cycle_s:g} s")])
        if self.n_harmonics is None:
            needed = hopping_harmonics_needed(self.cycle_s, self.turnaround_s)
            if needed > MAX_HARMONICS:
                shortest = shortest_hopping_turnaround_s(self.cycle_s)
                raise FieldProblems([(("turnaround_s",), f"value {self.turnaround_s:g} s: the profile would need "
                                      f"{needed} harmonics (more than {MAX_HARMONICS}); allowed: at least "
                                      f"{shortest:.3g} s for cycle_s {self.cycle_s:g} s, or set n_harmonics")])
        return self


def hopping_harmonics_needed(cycle_s: float, turnaround_s: float) -> int:
    """Odd harmonics the hopping profile needs for its 1e-13 truncation rule.

    The same rule as :func:`biped_ocp.reference.hopping_reference`: the Gaussian factor
    ``exp(-(k omega sigma)^2 / 2)`` (sigma = turnaround / 4, omega = 2 pi / cycle) of the first
    neglected harmonic k falls below 1e-13.

    Parameters
    ----------
    cycle_s, turnaround_s : float
        Cycle and turnaround [s], both > 0.

    Returns
    -------
    int
        Number of odd harmonics (1, 3, ..., 2 n - 1).
    """
    return int(math.ceil((_highest_harmonic_times_turnaround(cycle_s) / turnaround_s + 1.0) / 2.0))


def _highest_harmonic_times_turnaround(cycle_s: float) -> float:
    omega = 2.0 * math.pi / cycle_s
    return math.sqrt(2.0 * math.log(1.0e13)) / (omega * 0.25)


def shortest_hopping_turnaround_s(cycle_s: float) -> float:
    """Shortest turnaround [s] whose profile needs at most :data:`MAX_HARMONICS` harmonics (about cycle / 120)."""
    return _highest_harmonic_times_turnaround(cycle_s) / (2 * MAX_HARMONICS - 1)


class RunningReference(Frozen):
    """Running from human mean joint angles, time-scaled to ``cycle_s`` (paper Sec. V-B).

    Attributes
    ----------
    file : str, optional
        CSV of the shipped form (gait_cycle_pct, hip/knee/ankle columns); relative paths are
        relative to the problem file. Default: the shipped BMC-RIC mean cycle at 2.5 m/s.
    cycle_s : float
        Stride (gait cycle) duration [s]; default the paper's 0.8621 s; at least :data:`MIN_CYCLE_S`.
    n_harmonics : int
        Harmonics of the least-squares Fourier fit of the gait cycle; the file needs at least
        2 n_harmonics + 1 samples below 100 % of the cycle.
    clip_to_range : bool
        Smoothly limit the human angles to the robot's joint ranges.
    """

    kind: Literal["running"] = "running"
    file: str | None = None
    cycle_s: _Cycle = 0.8621
    n_harmonics: Annotated[int, Strict(), Field(ge=1, le=MAX_RUNNING_HARMONICS)] = RUNNING_HARMONICS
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
    mass_kg : float, optional
        Motor mass [kg]; with the gearhead's, the unit mass a robot with actuator mounts carries
        (:mod:`biped_ocp.model.mounts`). None: not known, the link masses' own.
    """

    name: str = "explicit motor"
    torque_constant_nm_per_a: _ranged(*MOTOR_CONSTANT_RANGE)
    back_emf_constant_v_s_per_rad: _ranged(*MOTOR_CONSTANT_RANGE)
    resistance_ohm: _ranged(*RESISTANCE_RANGE_OHM)
    inductance_h: _ranged(0.0, MAX_INDUCTANCE_H) = 0.0
    rotor_inertia_kg_m2: _ranged(*INERTIA_RANGE_KG_M2)
    viscous_damping_nm_s_per_rad: _ranged(0.0, MAX_MOTOR_DAMPING_NM_S_PER_RAD) = 0.0
    nominal_current_a: _Current | None = None
    max_speed_rpm: _ranged(gt=0, hi=MAX_MOTOR_SPEED_RPM) | None = None
    mass_kg: _ranged(gt=0, hi=MAX_PART_MASS_KG) | None = None

    @model_validator(mode="after")
    def _one_constant(self) -> "MotorParameters":
        kt, ke = self.torque_constant_nm_per_a, self.back_emf_constant_v_s_per_rad
        if abs(kt / ke - 1.0) > MOTOR_CONSTANT_MISMATCH:
            raise FieldProblems([(("back_emf_constant_v_s_per_rad",),
                                  f"value {ke:g} V s/rad differs from torque_constant_nm_per_a {kt:g} N m/A by "
                                  f"{100 * abs(ke / kt - 1.0):.3g} %; allowed: within "
                                  f"{100 * MOTOR_CONSTANT_MISMATCH:g} % of it (in SI units k_e and k_t are one "
                                  "constant; otherwise the motor would give more mechanical power than it draws)")])
        return self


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
    backdrive_efficiency : float, optional
        Efficiency eta_back in (0, 1] while the load drives the motor; default ``efficiency``
        (maxon datasheets give one figure).
    mass_kg : float, optional
        Gearhead mass [kg], as :attr:`MotorParameters.mass_kg`.
    """

    name: str = "explicit gearhead"
    ratio: _ranged(*GEAR_RATIO_RANGE)
    inertia_kg_m2: _ranged(0.0, INERTIA_RANGE_KG_M2[1]) = 0.0
    viscous_damping_nm_s_per_rad: _ranged(0.0, MAX_MOTOR_DAMPING_NM_S_PER_RAD) = 0.0
    efficiency: _ranged(*EFFICIENCY_RANGE) = 1.0
    backdrive_efficiency: _ranged(gt=0, hi=1.0) | None = None
    mass_kg: _ranged(gt=0, hi=MAX_PART_MASS_KG) | None = None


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
        Torsional spring stiffness K at the joint [N m/rad], in (0, :data:`MAX_SEA_STIFFNESS_NM_PER_RAD`].
    damping_nm_s_per_rad : float
        Transmission damping d_e [N m s/rad].
    sea : {"bidirectional", "unidirectional"}
        b-SEA (spring both ways) or u-SEA (one cable that only pulls).
    pull_direction : {1, -1}
        For a u-SEA: the sign of joint torque the cable can produce (+1 pulls toward + angles).
    """

    motor: str | MotorParameters
    gearhead: str | GearheadParameters
    lever_ratio: _LeverRatio
    stiffness_nm_per_rad: _ranged(MIN_SEA_STIFFNESS_NM_PER_RAD, MAX_SEA_STIFFNESS_NM_PER_RAD)
    damping_nm_s_per_rad: _ranged(0.0, MAX_TRANSMISSION_DAMPING_NM_S_PER_RAD) = 0.05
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
    lever_arms_m: tuple[_ranged(-MAX_BIARTICULAR_LEVER_M, MAX_BIARTICULAR_LEVER_M),
                        _ranged(-MAX_BIARTICULAR_LEVER_M, MAX_BIARTICULAR_LEVER_M)]
    rest_angles_deg: tuple[_Angle, _Angle] = (0.0, 0.0)
    stiffness_n_per_m: _ranged(gt=0, hi=MAX_BIARTICULAR_STIFFNESS_N_PER_M)
    one_sided: StrictBool = True


class Actuators(Frozen):
    """Actuation of all joint groups (the same unit in both legs).

    Attributes
    ----------
    supply_voltage_v : float
        Supply (PWM) voltage limit [V]; 24 V on BioBiped1.
    catalog : str, optional
        Directory or file of a user catalog; default the shipped maxon catalog.
    driver : Driver, optional
        Motor driver: current limits and PWM headroom.
    joints : dict
        Actuator per joint group (keys are the robot's joint ``group`` labels).
    biarticular : list
        Optional passive biarticular springs.
    ratings : Ratings
        Ratings the catalog does not hold (bus capacitance, spring deflection; :mod:`biped_ocp.spec.ratings`).
    inductance : {"catalog", "neglected"}
        The catalog motors' terminal inductance as a state of the plant (``catalog``), or neglected as in
        the paper's eq. (1) (``neglected``: the armature current follows the voltage at once; an RE 30's
        0.12 mH gives a 0.2 ms electrical time constant that a 2 ms collocation interval does not resolve).
    efficiency_switch_w : float
        Width of the gearheads' smooth switch between the motoring and the back-driven efficiency, a tanh
        of the motor's mechanical power [W] (:func:`biped_ocp.model.actuator.efficiency_factor`). The
        switch is the law's one smoothing: its sign change inside a collocation interval is what a mesh
        resolves last, so an OCP whose joints work near zero power may need a wider one (say so in the file).
    """

    supply_voltage_v: _ranged(*SUPPLY_VOLTAGE_RANGE_V) = 24.0
    catalog: str | None = None
    driver: Driver | None = None  # motor driver: current limits, PWM headroom (biped_ocp.spec.driver)
    joints: dict[str, JointActuator]
    biarticular: list[BiarticularSpring] = Field(default_factory=list)
    ratings: Ratings = Ratings()
    inductance: Literal["catalog", "neglected"] = "catalog"
    efficiency_switch_w: _ranged(gt=0.0, hi=1000.0) = EFFICIENCY_SWITCH_POWER_W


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
    stiffness_n_per_m_pow: _ranged(*CONTACT_STIFFNESS_RANGE) = 2.0e6
    exponent: Annotated[float, Strict(), AllowInfNan(False), Field(ge=1.0, le=3.0)] = 1.5
    damping_s_per_m: _ranged(0.0, MAX_CONTACT_DAMPING_S_PER_M) = 1.0
    friction_coefficient: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=3.0)] = 0.8
    friction_velocity_m_per_s: _ranged(*FRICTION_VELOCITY_RANGE_M_PER_S) = 0.01
    smoothing_m: _ranged(*SMOOTHING_RANGE_M) = 1.0e-4


class PDGains(Frozen):
    """Proportional and derivative gains per joint group.

    Attributes
    ----------
    kp : dict
        [N m/rad] per group, in [0, :data:`MAX_GAIN`].
    kd : dict
        [N m s/rad] per group, in [0, :data:`MAX_GAIN`].
    """

    kp: dict[str, _Gain]
    kd: dict[str, _Gain]


class DerivativeFilter(Frozen):
    """Numerical differentiation and filtering of theta_c (paper step 3).

    Attributes
    ----------
    cutoff_hz : float
        Cut-off of the zero-phase 4th-order Butterworth low-pass applied before differencing [Hz].
    """

    cutoff_hz: _ranged(MIN_CUTOFF_HZ) = 40.0


class Integrator(Frozen):
    """Stiff integrator settings for the forward simulations (steps 1 and 3).

    Attributes
    ----------
    method : {"cvodes", "idas"}
        SUNDIALS BDF integrator through CasADi.
    rtol, atol : float
        Relative and absolute tolerance.
    output_step_s : float
        Sample period of the recorded signals [s], at least :data:`MIN_OUTPUT_STEP_S`.
    max_steps : int
        Most integrator steps in one integrator call (one chunk of up to 250 output samples;
        SUNDIALS ``max_num_steps``); a simulation that needs more stops with status failed and
        says so. The shipped problems take about 3000-5000 steps per 1.5 s simulation.
    max_wall_time_s : float
        Wall time after which a simulation stops with status failed [s]; default 120 s, about
        100x what a shipped problem takes (about 1 s).
    """

    method: Literal["cvodes", "idas"] = "cvodes"
    rtol: Annotated[float, Strict(), AllowInfNan(False), Field(ge=MIN_TOLERANCE, lt=1)] = 1e-5
    atol: Annotated[float, Strict(), AllowInfNan(False), Field(ge=MIN_TOLERANCE, lt=1)] = 1e-7
    output_step_s: Annotated[float, Strict(), AllowInfNan(False), Field(ge=MIN_OUTPUT_STEP_S)] = 1e-3
    max_steps: Annotated[int, Strict(), Field(ge=100, le=100_000_000)] = 100_000
    max_wall_time_s: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=86_400.0)] = 120.0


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
    voltage_clip_smoothing_v: _ranged(0.0, MAX_CLIP_SMOOTHING_V) = 0.05
    derivative_filter: DerivativeFilter = DerivativeFilter()
    integrator: Integrator = Integrator()

    @model_validator(mode="after")
    def _sampling(self) -> "Pipeline":
        step = self.integrator.output_step_s
        where = ("integrator", "output_step_s")
        n = self.duration_s / step
        out = []
        if n < MIN_OUTPUT_SAMPLES:
            out.append((where, f"value {step:g} s gives {n:.3g} samples over duration_s {self.duration_s:g} s; "
                        f"allowed: at most duration_s / {MIN_OUTPUT_SAMPLES} = "
                        f"{self.duration_s / MIN_OUTPUT_SAMPLES:.3g} s "
                        f"(step 2 filters and differentiates the sampled signals and needs at least "
                        f"{MIN_OUTPUT_SAMPLES} samples)"))
        elif n > MAX_OUTPUT_SAMPLES:
            out.append((where, f"value {step:g} s gives {n:.3g} samples over duration_s {self.duration_s:g} s; "
                        f"allowed: at least duration_s / {MAX_OUTPUT_SAMPLES} = "
                        f"{self.duration_s / MAX_OUTPUT_SAMPLES:.3g} s (at most {MAX_OUTPUT_SAMPLES} samples per "
                        "simulation)"))
        nyquist = 0.5 / step
        highest = MAX_CUTOFF_FRACTION_OF_NYQUIST * nyquist
        if self.derivative_filter.cutoff_hz > highest:
            out.append((("derivative_filter", "cutoff_hz"),
                        f"value {self.derivative_filter.cutoff_hz:g} Hz is at or above the Nyquist frequency "
                        f"{nyquist:g} Hz of the output step {step:g} s (or within 1 % of it); allowed: at most "
                        f"{highest:g} Hz, or a shorter output step"))
        if out:
            raise FieldProblems(out)
        return self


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

    max_iter: StrictInt = Field(default=500, ge=1, le=MAX_SOLVER_ITERATIONS)
    tol: Annotated[float, Field(gt=0, lt=1)] = 1e-6
    print_level: StrictInt = Field(default=0, ge=0, le=12)


class SizingOcp(Frozen):
    """The OCP in the loop of sizing (``biped-ocp size --ocp``): the screen's units, each with the
    problem's ``ocp`` task re-optimized for it, its ratings imposed, re-simulated and judged by the one
    design verdict (:mod:`biped_ocp.ocp.unit_loop`).

    Attributes
    ----------
    enabled : bool
        Run it (``size --ocp`` sets it); needs an ``ocp`` section.
    units : int
        Units re-optimized: the best unit type of each motor frame x gearhead family, in the screen's order.
    screen_margin : float
        Candidates are the unit types whose screen margin on the fixed motion is at least
        -``screen_margin`` (near-feasible ones too: the optimized motion may need less) [1].
    intervals : int, optional
        Mesh of every OCP here (default the ``ocp`` section's).
    """

    enabled: StrictBool = False
    units: StrictInt = Field(default=8, ge=1, le=64)
    screen_margin: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=1)] = 0.1
    intervals: StrictInt | None = Field(default=None, ge=4, le=2000)


class Pareto(Frozen):
    """The Pareto front of actuator mass against the task's energy (``biped-ocp pareto``): catalog units
    from the screen's shortlist, each with the problem's ``ocp`` task re-optimized for it, its ratings
    imposed, re-simulated and judged by the one design verdict (:mod:`biped_ocp.ocp.pareto`).

    Attributes
    ----------
    points : int
        Units solved: the best unit type of each motor frame x gearhead family within the screen's
        margin, spread evenly over the actuator mass (the lightest and the heaviest kept) when there are more.
    screen_margin : float
        Candidates are the unit types whose screen margin on the fixed motion is at least
        -``screen_margin`` [1].
    intervals : int, optional
        Mesh of every OCP here (default the ``ocp`` section's).
    energy : {"positive_work", "objective", "joule_losses", "electrical_work"}
        The energy axis, per cycle, both legs [J]: ``positive_work`` the electrical work drawn from the
        supply (int max(U i, 0) dt), ``objective`` the OCP's objective (its weighted sum), ``joule_losses``
        int R i^2 dt, ``electrical_work`` int U i dt (regeneration counted), each at the optimum.
    """

    points: StrictInt = Field(default=8, ge=1, le=64)
    screen_margin: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=1)] = 0.1
    intervals: StrictInt | None = Field(default=None, ge=4, le=2000)
    energy: Literal["positive_work", "objective", "joule_losses", "electrical_work"] = "positive_work"


class Sizing(Frozen):
    """Catalog screen settings (``biped-ocp size``).

    Attributes
    ----------
    lever_ratios : list of float
        n_p grid tried for every joint group [1].
    objective : {"mass", "energy", "margin"}
        Ranking of the candidates.
    efficiency_model : {"plant"}
        Removed option, kept so that old files get a clear error: the screen uses the plant's
        direction-dependent gearhead efficiency law (as step 3 does; eta_back from the catalog's
        ``backdrive_efficiency``, default eta). ``plant`` is accepted, ``driving``, ``both`` and
        ``none`` are refused with that reason at their file:line.
    voltage_reserve : float, optional
        Reserve on the screen's predicted peak voltage, a fraction of it (default: the measured
        :data:`biped_ocp.sizing.options.VOLTAGE_RESERVE`).
    voltage_reserve_growth : float, optional
        Growth of that reserve beyond the supply: the voltage check uses u (1 + growth max(0, u - 1)),
        u the utilization with the reserve, so nothing changes up to the supply (default: the measured
        :data:`biped_ocp.sizing.options.VOLTAGE_RESERVE_GROWTH`; 0 turns it off).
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
    demand_source : {"stiff", "elastic"}
        What the screen's demands are (:mod:`biped_ocp.sizing.sources`): ``stiff`` (default), step 1's
        stiff robot (the paper's eqs. 4, 5 and 1, rigid-joint impact spikes included); ``elastic``, the
        joint angles and spring torques of step 3 with the problem's own unit. Chosen by
        ``python -m benchmarks.study_demand_sources --units 21`` (42 units on the two shipped motions,
        errors against step 3 with the limits lifted, in units of each limit; 72 near-feasible
        unit-joints, both sources with the step-3 controller's rows): voltage median -0.001 (stiff)
        / -0.034 (elastic), most optimistic -0.09 / -0.39; peak current median -0.006 / -0.059;
        gearhead peak torque median +0.30 / +0.003 (the stiff robot's impact spikes). The stiff
        source is the one whose voltage a small measured reserve (``voltage_reserve``) keeps
        within 5 % of the supply; the elastic one is the accurate one on torque only.
    joint_deviation : bool
        With the stiff source and the step-3 controller: drive the screen's motor loop also by the
        spring torque K (q_el - q_st) of the joints' deviation from step 1's path in step 3 of the
        problem's own unit (:func:`biped_ocp.sizing.sources.joint_deviation`). Default on, chosen
        by the same study: near-feasible voltage error without a reserve median +0.027, most
        optimistic -0.057 (off: -0.001 / -0.093); with the measured reserve every unit-joint
        optimistic by more than 5 % of the supply is screened at >= 2.9 of it (off: >= 1.03), where
        ``voltage_reserve_growth`` covers it.
    ocp : SizingOcp
        The OCP in the loop (``size --ocp``).
    """

    lever_ratios: list[_LeverRatio] = Field(default_factory=lambda: [float(n) for n in range(1, 11)], min_length=1)
    objective: Literal["mass", "energy", "margin"] = "mass"
    efficiency_model: str = "plant"
    voltage_reserve: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=1)] | None = None
    voltage_reserve_growth: Annotated[float, Strict(), AllowInfNan(False), Field(ge=0, le=1)] | None = None
    motor_families: list[str] = Field(default_factory=list)
    current_limit_a: _Current | None = None
    ambient_temperature_c: Annotated[float, Strict(), AllowInfNan(False), Field(ge=-40, le=80)] = 25.0
    shortlist: StrictInt = Field(default=3, ge=0, le=10)
    confirm: StrictInt = Field(default=3, ge=0, le=10)
    demand_source: Literal["stiff", "elastic"] = "stiff"
    joint_deviation: StrictBool = True
    ocp: SizingOcp = SizingOcp()

    @field_validator("efficiency_model")
    @classmethod
    def _efficiency_model_removed(cls, value: str) -> str:
        if value != "plant":
            raise ValueError(
                f"sizing.efficiency_model {value!r} was removed: the screen now uses the plant's direction-dependent "
                "gearhead efficiency (1/eta while the motor drives, eta_back while driven back, as step 3 does; "
                "eta_back is the catalog's backdrive_efficiency, default eta); delete this line (allowed: 'plant')")
        return value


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


#: Longest problem name [bytes of UTF-8]: file systems allow 255 bytes per folder name, and the
#: report adds suffixes (an override hash, a temporary-folder tag) to it.
MAX_NAME_BYTES = 120


def folder_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a report folder (None if it can).

    Any letters (non-ASCII too), digits, spaces and punctuation are fine; refused are path
    separators, control characters and a leading dot (hidden folders, ``.`` and ``..``).
    """
    if "/" in name or "\\" in name:
        return "it contains a path separator"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return "it contains a control character"
    if name.startswith("."):
        return "it starts with a dot"
    try:
        size = len(name.encode("utf-8"))
    except UnicodeEncodeError:
        return "it is not valid Unicode text (undecodable bytes)"
    if size > MAX_NAME_BYTES:
        return f"it is {size} bytes long in UTF-8"
    return None


def _check_folder_name(name: str) -> str:
    why = folder_name_problem(name)
    if why is not None:
        raise ValueError(f"{why}; allowed: a name usable as a report folder (any letters, digits, spaces and "
                         f"punctuation except / and \\, not starting with a dot, at most {MAX_NAME_BYTES} bytes)")
    return name


class Problem(Frozen):
    """A complete problem file.

    Attributes
    ----------
    name : str
        Problem name (default: the file stem); names the report folder, so it may hold any letters,
        digits, spaces and punctuation except path separators, and may not start with a dot.
    description : str
        Free text.
    robot : RobotDescription
        The robot (a path to a robot file is resolved by the loader).
    motion, reference, actuators, contact, pipeline, solver, sizing, pareto, report
        See the respective classes.
    checks : Checks
        Thresholds of the simulation status and of the design verdict.
    ocp : Ocp, optional
        The optimal-control problem solved by ``biped-ocp optimize``.
    """

    name: str = ""
    description: str = ""
    robot: RobotDescription
    motion: Motion
    reference: Annotated[HoppingReference | RunningReference, Field(discriminator="kind")]
    actuators: Actuators
    contact: Contact = Contact()
    pipeline: Pipeline
    solver: Solver = Solver()
    sizing: Sizing = Sizing()
    pareto: Pareto = Pareto()
    report: Report = Report()

    _folder_name = field_validator("name")(_check_folder_name)
    checks: Checks = Checks()  # thresholds of the simulation status and design verdict
    ocp: Ocp | None = None  # optimal-control problem (biped-ocp optimize)

    @model_validator(mode="after")
    def _ocp_in_the_loop_needs_a_task(self) -> "Problem":
        if self.sizing.ocp.enabled and self.ocp is None:
            raise FieldProblems([(("sizing", "ocp", "enabled"), "value true: the OCP in the loop of sizing re-optimizes "
                                  "the problem's 'ocp' task, and the problem has no 'ocp' section; allowed: add one "
                                  "(see problems/biobiped1_hopping_sizing.yaml) or false")])
        return self
