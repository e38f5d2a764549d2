"""Motor pre-selection of Sec. IV-B (Radkhah and von Stryk, IROS 2011).

Before the three-step pipeline runs, a motor-gear unit and a range for the lever ratio n_p are
chosen from two requirements and a speed target:

* static requirement: the actuated joints bear the robot's weight, tau_static = m g r / n_legs
  (r: horizontal moment arm of the supported weight about the joint);
* dynamic requirement: they lift it at a given joint speed, P = dtheta * tau_m (the paper's
  "P = theta_dot tau_m");
* speed: the motor's no-load speed, derated "preventively" by 20 % (the paper's "reduction of 20 %
  of the level of efficiency": 8810 rpm -> 7048 rpm for RE 30 310007), divided by the gear ratio
  n_g and by the target joint speed gives the lever ratio, n_p = omega_derated / (n_g dq_target)
  (7048 / 66 / 16 = 6.7 ~ 7 for the hip, 7048 / 66 / 33 = 3.2 ~ 3 for knee and ankle).

All functions take and return SI units (rad/s, N m, W, kg, m); :data:`RPM` converts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

from biped_ocp.catalog import Gearhead, Motor
from biped_ocp.errors import UserError

#: rad/s per rpm.
RPM = 2.0 * math.pi / 60.0
#: Standard gravity [m/s^2].
GRAVITY = 9.81
#: The paper's preventive derating of the motor-gear unit (Sec. IV-B).
PAPER_DERATING = 0.2
#: The paper's joint speed targets [rpm] (Sec. IV-B).
PAPER_SPEED_TARGETS_RPM = MappingProxyType({"hip": 16.0, "knee": 33.0, "ankle": 33.0})


def _positive(name: str, value: float, unit: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise UserError(f"pre-selection: {name} must be a finite number > 0 [{unit}], got {value!r}.")
    return float(value)


def derated_speed(no_load_speed: float, derating: float = PAPER_DERATING) -> float:
    """Usable motor speed after the preventive derating.

    Parameters
    ----------
    no_load_speed : float
        Motor no-load speed at the supply voltage [rad/s].
    derating : float
        Fraction removed, in [0, 1) (paper: 0.2).

    Returns
    -------
    float
        (1 - derating) * no_load_speed [rad/s]; 8810 rpm -> 7048 rpm for the paper's drive.
    """
    _positive("no-load speed", no_load_speed, "rad/s")
    if not (0.0 <= derating < 1.0):
        raise UserError(f"pre-selection: derating must lie in [0, 1), got {derating!r}.")
    return (1.0 - derating) * no_load_speed


def required_lever_ratio(motor_speed: float, gear_ratio: float, joint_speed: float) -> float:
    """Lever ratio n_p at which the motor speed gives the target joint speed.

    Parameters
    ----------
    motor_speed : float
        Usable (derated) motor speed [rad/s].
    gear_ratio : float
        Gearhead ratio n_g [1].
    joint_speed : float
        Target maximum joint speed [rad/s].

    Returns
    -------
    float
        n_p = motor_speed / (n_g * joint_speed) [1]; a larger n_p would not reach the target speed.
    """
    _positive("motor speed", motor_speed, "rad/s")
    _positive("gear ratio", gear_ratio, "1")
    _positive("joint speed", joint_speed, "rad/s")
    return motor_speed / (gear_ratio * joint_speed)


def mechanical_power(speed: float, torque: float) -> float:
    """Mechanical power P = dtheta * tau [W] (speed [rad/s], torque [N m])."""
    return speed * torque


def static_joint_torque(mass: float, moment_arm: float, n_legs: int = 2, gravity: float = GRAVITY) -> float:
    """Joint torque that bears the robot's weight (static requirement).

    Parameters
    ----------
    mass : float
        Supported mass [kg] (BioBiped1: 9.2 kg).
    moment_arm : float
        Horizontal distance from the joint axis to the supported centre of mass [m].
    n_legs : int
        Legs sharing the weight (2 for synchronous hopping, 1 in single support).
    gravity : float
        [m/s^2].

    Returns
    -------
    float
        tau_static = m g r / n_legs [N m].
    """
    _positive("mass", mass, "kg")
    if not (math.isfinite(moment_arm) and moment_arm >= 0.0):
        raise UserError(f"pre-selection: moment arm must be a finite number >= 0 [m], got {moment_arm!r}.")
    if n_legs < 1:
        raise UserError(f"pre-selection: n_legs must be >= 1, got {n_legs!r}.")
    return mass * gravity * moment_arm / n_legs


@dataclass(frozen=True)
class JointPreselection:
    """Pre-selection figures of one joint.

    Attributes
    ----------
    joint : str
        Joint name.
    target_speed : float
        Target maximum joint speed [rad/s].
    lever_ratio : float
        n_p = omega_derated / (n_g * target_speed) [1].
    lever_ratio_rounded : int
        Nearest integer (the paper's "n_p ~ 7"), at least 1.
    lever_ratio_max_integer : int
        Largest integer n_p that still reaches the target speed (floor, at least 1).
    continuous_torque : float
        Joint torque the unit delivers continuously at ``lever_ratio_rounded``:
        tau_N * eta * n_g * n_p, limited by the gearhead's continuous output torque * n_p [N m].
    peak_torque : float
        Same with the stall torque and the intermittent output torque [N m].
    max_joint_speed : float
        Joint speed at the derated motor speed with ``lever_ratio_rounded`` [rad/s].
    """

    joint: str
    target_speed: float
    lever_ratio: float
    lever_ratio_rounded: int
    lever_ratio_max_integer: int
    continuous_torque: float
    peak_torque: float
    max_joint_speed: float

    @property
    def continuous_power(self) -> float:
        """Continuous joint power at the target speed, P = dtheta tau [W]."""
        return mechanical_power(self.target_speed, self.continuous_torque)


@dataclass(frozen=True)
class Preselection:
    """Result of :func:`preselect`.

    Attributes
    ----------
    motor_key, gearhead_key : str
        The unit.
    no_load_speed : float
        Motor no-load speed [rad/s].
    derating : float
        Fraction removed [1].
    derated_speed : float
        (1 - derating) * no_load_speed [rad/s].
    gear_ratio : float
        Ratio used [1] (absolute or nominal, see ``ratio``).
    ratio : str
        ``"absolute"`` or ``"nominal"``.
    joints : Mapping[str, JointPreselection]
    """

    motor_key: str
    gearhead_key: str
    no_load_speed: float
    derating: float
    derated_speed: float
    gear_ratio: float
    ratio: str
    joints: Mapping[str, JointPreselection]

    def check_static(self, torques: Mapping[str, float]) -> dict[str, bool]:
        """Static requirement per joint: continuous joint torque >= required torque [N m]."""
        return {name: self.joints[name].continuous_torque >= float(t) for name, t in torques.items()}

    def check_dynamic(self, torques: Mapping[str, float]) -> dict[str, bool]:
        """Dynamic requirement per joint: the unit delivers torque ``t`` at the target speed.

        The continuous torque at the target speed must reach ``t`` [N m] and the target speed must
        not exceed the derated speed (guaranteed when n_p <= :attr:`JointPreselection.lever_ratio`).
        """
        out = {}
        for name, t in torques.items():
            joint = self.joints[name]
            out[name] = joint.continuous_torque >= float(t) and joint.max_joint_speed >= joint.target_speed
        return out


def preselect(
    motor: Motor,
    gearhead: Gearhead,
    speed_targets: Mapping[str, float],
    *,
    derating: float = PAPER_DERATING,
    ratio: Literal["absolute", "nominal"] = "absolute",
) -> Preselection:
    """Sec. IV-B pre-selection of one motor-gear unit for several joints.

    Parameters
    ----------
    motor, gearhead : Motor, Gearhead
        The unit (paper: RE 30 310007 + GP 32 C 166940).
    speed_targets : Mapping[str, float]
        Joint name -> target maximum joint speed [rad/s] (paper: 16 rpm hip, 33 rpm knee/ankle).
    derating : float
        Preventive derating of the no-load speed (paper: 0.2).
    ratio : {"absolute", "nominal"}
        Gear ratio used: the exact one (66.22 for 16224/245) or maxon's rounded one (66).

    Returns
    -------
    Preselection
        The derated speed (7048 rpm for the paper's drive) and per joint n_p (6.7 -> 7 hip,
        3.2 -> 3 knee and ankle) with the torques the unit then delivers at the joint.
    """
    omega = derated_speed(motor.no_load_speed, derating)
    n_g = gearhead.ratio_nominal if ratio == "nominal" and math.isfinite(gearhead.ratio_nominal) else gearhead.ratio
    joints = {
        name: _joint_figures(name, float(speed), omega, n_g, motor, gearhead) for name, speed in speed_targets.items()
    }
    return Preselection(
        motor_key=motor.key,
        gearhead_key=gearhead.key,
        no_load_speed=motor.no_load_speed,
        derating=derating,
        derated_speed=omega,
        gear_ratio=n_g,
        ratio=ratio,
        joints=MappingProxyType(joints),
    )


def _joint_figures(
    name: str, speed: float, omega: float, n_g: float, motor: Motor, gearhead: Gearhead
) -> JointPreselection:
    n_p = required_lever_ratio(omega, n_g, speed)
    rounded = max(1, int(round(n_p)))
    eta = gearhead.efficiency
    continuous = min(motor.nominal_torque * eta * n_g, gearhead.max_continuous_torque) * rounded
    peak = min(motor.stall_torque * eta * n_g, gearhead.max_intermittent_torque) * rounded
    return JointPreselection(
        joint=name,
        target_speed=speed,
        lever_ratio=n_p,
        lever_ratio_rounded=rounded,
        lever_ratio_max_integer=max(1, math.floor(n_p)),
        continuous_torque=continuous,
        peak_torque=peak,
        max_joint_speed=omega / (n_g * rounded),
    )


def problem_notes(
    pre: Preselection,
    problem_n_p: Mapping[str, float],
    reference_peak_speeds: Mapping[str, float] | None = None,
) -> list[str]:
    """What a problem does differently from the pre-selection rule, one sentence per finding.

    * the problem's n_p differs from the rule's rounded n_p (Table I: n_p = 3 at the hip where
      7048 rpm / 66 / 16 rpm gives 6.7 ~ 7), with the joint speed the problem's n_p reaches;
    * a speed target below the reference motion's peak joint speed (the rule then picks an n_p too
      large for the motion: the derated motor cannot follow the reference's fastest part).

    Parameters
    ----------
    pre : Preselection
    problem_n_p : Mapping[str, float]
        The problem's lever ratio per joint group [1].
    reference_peak_speeds : Mapping[str, float], optional
        Peak |dq/dt| of the reference per joint group [rad/s] (the larger of the two legs).

    Returns
    -------
    list of str
    """
    notes = []
    for name, j in pre.joints.items():
        n_p = problem_n_p.get(name)
        if n_p is not None and not math.isclose(float(n_p), j.lever_ratio_rounded, rel_tol=1e-9):
            reach = pre.derated_speed / (pre.gear_ratio * float(n_p))
            notes.append(
                f"{name}: the problem's n_p {float(n_p):g} differs from the rule's {j.lever_ratio:.2f} "
                f"(~{j.lever_ratio_rounded}) for the {j.target_speed / RPM:.0f} rpm target; with n_p {float(n_p):g} "
                f"the derated unit reaches {reach / RPM:.1f} rpm at the joint"
            )
        if reference_peak_speeds and name in reference_peak_speeds:
            peak = float(reference_peak_speeds[name])
            if peak > j.target_speed:
                notes.append(
                    f"{name}: the speed target {j.target_speed / RPM:.1f} rpm is below the reference's peak joint "
                    f"speed {peak / RPM:.1f} rpm"
                )
    return notes
