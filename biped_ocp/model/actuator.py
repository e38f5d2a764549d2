"""Actuator models of the paper's Sec. III: DC motor, gearhead, elastic transmission (b-/u-SEA).

All methods work on floats, numpy arrays and CasADi symbols alike. Reflected quantities are on
the joint side of the total ratio ``z = n_g * n_p``:

- motor electrics (eq. 1, optional inductance): ``u = R i + L di/dt + k_v * dtheta_motor``, ``tau_m = k_t i``
- reflection: ``dtheta* = dtheta_motor / z``, ``tau_m* = z tau_m``, ``I* = z^2 (I_m + I_g)``,
  ``d* = z^2 (d_m + d_g)``
- spring torque (eq. 2, with transmission damping): ``tau = K (theta* - q) + d_e (dtheta* - dq)``
- motor mechanics (eq. 3): ``I* ddtheta* + d* dtheta* = tau_m* - tau``
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from biped_ocp.model.numeric import fmax, softplus, tanh
from biped_ocp.spec.problem import EFFICIENCY_SWITCH_POWER_W


def efficiency_factor(motor_power, efficiency, backdrive_efficiency, width: float = EFFICIENCY_SWITCH_POWER_W):
    """Ratio of the gearhead's output torque to its lossless value, direction dependent and smooth.

    Motoring (power flows from the motor to the load, ``motor_power > 0``) the output torque is
    ``eta`` times the lossless one; back-driven (the load drives the motor) it is ``1 / eta_back``
    times it, i.e. the motor torque needed is ``eta_back`` times the lossless one. The switch is a
    tanh of the motor-side mechanical power, so the law is differentiable.

    Parameters
    ----------
    motor_power : float, ndarray or casadi
        Mechanical power at the motor shaft tau_motor * omega_motor [W].
    efficiency : float or casadi
        Forward efficiency eta in (0, 1].
    backdrive_efficiency : float or casadi
        Back-drive efficiency eta_back in (0, 1].
    width : float
        Switching power [W].

    Returns
    -------
    float, ndarray or casadi
        ``s eta + (1 - s) / eta_back`` (evaluated as ``1/eta_back + s (eta - 1/eta_back)``) with
        ``s = (1 + tanh(P / width)) / 2``; exactly 1 when
        eta = eta_back = 1.
    """
    s = 0.5 * (1.0 + tanh(motor_power / width))
    back = 1.0 / backdrive_efficiency
    return back + s * (efficiency - back)  # exactly 1.0 when eta = eta_back = 1, whatever s is


@dataclass(frozen=True)
class DCMotor:
    """Brushed or brushless DC motor, linear electrical model.

    Attributes
    ----------
    torque_constant : float
        k_t [N m/A].
    back_emf_constant : float
        k_v (back-EMF, the paper's "speed constant") [V s/rad].
    resistance : float
        Terminal resistance R_a [ohm].
    rotor_inertia : float
        I_m [kg m^2].
    inductance : float
        Terminal inductance L [H]; 0 neglects it (paper).
    viscous_damping : float
        d_m [N m s/rad].
    name : str
        Label for reports.
    nominal_current : float or None
        Max continuous current [A], for limits.
    max_speed : float or None
        Max permissible speed [rad/s].
    mass : float or None
        Motor mass [kg] (None: not known); carried by the link the unit is mounted on
        (:mod:`biped_ocp.model.mounts`), never by the motor model itself.
    """

    torque_constant: float
    back_emf_constant: float
    resistance: float
    rotor_inertia: float
    inductance: float = 0.0
    viscous_damping: float = 0.0
    name: str = "motor"
    nominal_current: float | None = None
    max_speed: float | None = None
    mass: float | None = None

    def current(self, torque):
        """Armature current [A] for motor torque [N m]."""
        return torque / self.torque_constant

    def voltage(self, torque, speed, current_rate=0.0):
        """Terminal voltage [V] (eq. 1) for motor torque [N m], speed [rad/s], di/dt [A/s]."""
        return self.resistance / self.torque_constant * torque + self.back_emf_constant * speed \
            + self.inductance * current_rate

    def torque_from_voltage(self, voltage, speed):
        """Steady-state (L = 0) motor torque [N m] for terminal voltage [V] and speed [rad/s]."""
        return self.torque_constant * (voltage - self.back_emf_constant * speed) / self.resistance

    def current_rate(self, voltage, current, speed):
        """di/dt [A/s] of the armature circuit (requires inductance > 0)."""
        return (voltage - self.resistance * current - self.back_emf_constant * speed) / self.inductance

    def stall_torque(self, voltage: float) -> float:
        """Stall torque k_t U / R [N m] at ``voltage`` [V]."""
        return self.torque_constant * voltage / self.resistance

    def no_load_speed(self, voltage: float) -> float:
        """Ideal no-load speed U / k_v [rad/s] at ``voltage`` [V] (no friction)."""
        return voltage / self.back_emf_constant

    @property
    def electrical_time_constant(self) -> float:
        """L / R [s]."""
        return self.inductance / self.resistance


@dataclass(frozen=True)
class Gearhead:
    """Speed-reducing gearhead.

    Attributes
    ----------
    ratio : float
        n_g = input speed / output speed.
    inertia : float
        I_g at the input [kg m^2].
    viscous_damping : float
        d_g at the input [N m s/rad].
    efficiency : float
        Forward (motoring) torque efficiency in (0, 1]: output torque = efficiency * n_g * input torque.
    name : str
        Label for reports.
    backdrive_efficiency : float or None
        Efficiency when the load drives the motor (input torque = efficiency * output torque / n_g).
        None: equal to ``efficiency`` (maxon datasheets give one maximum efficiency figure).
    mass : float or None
        Gearhead mass [kg] (None: not known), as :attr:`DCMotor.mass`.
    """

    ratio: float
    inertia: float = 0.0
    viscous_damping: float = 0.0
    efficiency: float = 1.0
    name: str = "gearhead"
    backdrive_efficiency: float | None = None
    mass: float | None = None

    @property
    def back_efficiency(self) -> float:
        """The back-drive efficiency in use (``efficiency`` when not given)."""
        return self.efficiency if self.backdrive_efficiency is None else self.backdrive_efficiency


SeaKind = Literal["bidirectional", "unidirectional"]


@dataclass(frozen=True)
class ElasticTransmission:
    """Cable-and-spring transmission with lever-arm ratio n_p (b-SEA or u-SEA, paper Fig. 1).

    Attributes
    ----------
    lever_ratio : float
        n_p.
    stiffness : float
        K at the joint [N m/rad].
    damping : float
        d_e [N m s/rad].
    kind : {"bidirectional", "unidirectional"}
        A u-SEA cable only pulls: the torque is ``pull_direction * max(0, pull_direction * tau)``.
    pull_direction : {1, -1}
        Sign of the torque a u-SEA can exert.
    slack_smoothing : float or casadi.SX
        Torque width [N m] of the smooth max of a u-SEA (0: exact max, non-smooth; symbolic in a
        plant whose ``p`` scales it).
    """

    lever_ratio: float
    stiffness: float
    damping: float = 0.0
    kind: SeaKind = "bidirectional"
    pull_direction: int = 1
    slack_smoothing: float = 0.0

    def torque(self, theta_star, q, dtheta_star=0.0, dq=0.0):
        """Joint torque [N m] of the spring (eq. 2) plus transmission damping.

        Parameters
        ----------
        theta_star : motor angle reflected to the joint side [rad]
        q : joint angle [rad]
        dtheta_star, dq : their rates [rad/s]
        """
        tau = self.stiffness * (theta_star - q) + self.damping * (dtheta_star - dq)
        if self.kind == "bidirectional":
            return tau
        s = float(self.pull_direction)
        pulled = s * tau
        exact = isinstance(self.slack_smoothing, (int, float)) and self.slack_smoothing <= 0
        slack = fmax(pulled, 0.0) if exact else softplus(pulled, self.slack_smoothing)
        return s * slack

    def deflection(self, torque):
        """Spring deflection theta* - q [rad] carrying ``torque`` [N m] statically (tau / K)."""
        return torque / self.stiffness


@dataclass(frozen=True)
class ActuationUnit:
    """Geared DC motor driving a joint through an elastic transmission.

    Attributes
    ----------
    motor : DCMotor
    gearhead : Gearhead
    transmission : ElasticTransmission
    """

    motor: DCMotor
    gearhead: Gearhead
    transmission: ElasticTransmission

    @property
    def total_ratio(self) -> float:
        """z = n_g * n_p."""
        return self.gearhead.ratio * self.transmission.lever_ratio

    @property
    def mass(self) -> float | None:
        """Motor plus gearhead mass [kg]; None where either is not known."""
        if self.motor.mass is None or self.gearhead.mass is None:
            return None
        return self.motor.mass + self.gearhead.mass

    @property
    def reflected_inertia(self) -> float:
        """I* = z^2 (I_m + I_g) [kg m^2]."""
        return self.total_ratio**2 * (self.motor.rotor_inertia + self.gearhead.inertia)

    @property
    def reflected_damping(self) -> float:
        """d* = z^2 (d_m + d_g) [N m s/rad]."""
        return self.total_ratio**2 * (self.motor.viscous_damping + self.gearhead.viscous_damping)

    @property
    def mechanical_time_constant(self) -> float:
        """R (I_m + I_g) / (k_t k_v) [s]: the motor's speed response time."""
        m = self.motor
        return m.resistance * (m.rotor_inertia + self.gearhead.inertia) / (m.torque_constant * m.back_emf_constant)

    def motor_speed(self, dtheta_star):
        """Motor speed [rad/s] from the reflected (joint-side) speed [rad/s]."""
        return self.total_ratio * dtheta_star

    def reflected_torque(self, motor_torque):
        """Joint-side motor torque tau_m* = eta z tau_m [N m]."""
        return self.gearhead.efficiency * self.total_ratio * motor_torque

    def motor_torque(self, reflected_torque):
        """Motor torque tau_m [N m] producing the joint-side torque ``reflected_torque``."""
        return reflected_torque / (self.gearhead.efficiency * self.total_ratio)

    def voltage(self, reflected_torque, dtheta_star, current_rate=0.0):
        """Terminal voltage [V] for joint-side torque [N m] and speed [rad/s] (eq. 1 reflected)."""
        return self.motor.voltage(self.motor_torque(reflected_torque), self.motor_speed(dtheta_star), current_rate)

    def reflected_torque_from_voltage(self, voltage, dtheta_star):
        """Joint-side motor torque [N m] produced by terminal ``voltage`` [V] at speed [rad/s], L = 0."""
        return self.reflected_torque(self.motor.torque_from_voltage(voltage, self.motor_speed(dtheta_star)))

    def motor_acceleration(self, reflected_motor_torque, spring_torque, dtheta_star):
        """ddtheta* [rad/s^2] from eq. (3)."""
        return (reflected_motor_torque - spring_torque - self.reflected_damping * dtheta_star) / self.reflected_inertia


@dataclass(frozen=True)
class BiarticularSpring:
    """Passive cable spring across two joints.

    Attributes
    ----------
    name : str
    joints : tuple of 2 int
        Coordinate indices spanned.
    lever_arms : tuple of 2 float
        Signed moment arms [m].
    rest_angles : tuple of 2 float
        Angles at which the cable is taut [rad].
    stiffness : float
        [N/m].
    one_sided : bool
        Pulls only.
    slack_smoothing : float
        Force width [N] of the smooth max (0: exact).
    """

    name: str
    joints: tuple[int, int]
    lever_arms: tuple[float, float]
    rest_angles: tuple[float, float]
    stiffness: float
    one_sided: bool = True
    slack_smoothing: float = 0.0

    def force(self, q_a, q_b):
        """Cable force [N] for the two joint angles [rad]."""
        stretch = self.lever_arms[0] * (q_a - self.rest_angles[0]) + self.lever_arms[1] * (q_b - self.rest_angles[1])
        f = self.stiffness * stretch
        if not self.one_sided:
            return f
        return softplus(f, self.slack_smoothing) if self.slack_smoothing > 0 else fmax(f, 0.0)

    def torques(self, q_a, q_b):
        """Joint torques [N m] (tau_a, tau_b) = -(r_a, r_b) * force."""
        f = self.force(q_a, q_b)
        return -self.lever_arms[0] * f, -self.lever_arms[1] * f


@dataclass(frozen=True)
class MonoarticularSpring:
    """Passive spring across one joint (robot description ``passive_springs``).

    Attributes
    ----------
    name : str
    joint : int
        Coordinate index of the joint.
    stiffness : float
        K [N m/rad].
    rest_angle : float
        q_rest [rad].
    acts : {"both", "above_rest", "below_rest"}
        ``both``: tau = -K (q - q_rest); ``above_rest``: -K max(0, q - q_rest);
        ``below_rest``: K max(0, q_rest - q).
    smoothing : float
        Torque width [N m] of the smooth max of a one-sided spring (0: exact max, non-smooth); the
        smooth torque exceeds the exact one by at most ``smoothing * log 2``.
    """

    name: str
    joint: int
    stiffness: float
    rest_angle: float = 0.0
    acts: Literal["both", "above_rest", "below_rest"] = "both"
    smoothing: float = 0.01

    def torque(self, q):
        """Joint torque [N m] at joint angle ``q`` [rad]."""
        if self.acts == "both":
            return -self.stiffness * (q - self.rest_angle)
        sign = 1.0 if self.acts == "above_rest" else -1.0
        stretch = self.stiffness * sign * (q - self.rest_angle)
        pulled = softplus(stretch, self.smoothing) if self.smoothing > 0 else fmax(stretch, 0.0)
        return -sign * pulled
