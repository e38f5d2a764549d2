"""Run the three-step pipeline on a validated problem."""

from __future__ import annotations

import dataclasses
import math
import time as _time

import numpy as np

from biped_ocp.model.biped import BipedModel, build_biped
from biped_ocp.pipeline.steps import ControllerLimits, computed_motor_signals, elastic_robot, stiff_robot
from biped_ocp.reference import ReferenceMotion
from biped_ocp.reference.problem import REFERENCE_GROUPS, problem_reference
from biped_ocp.results import ActuatorInfo, PipelineResult, RunMetadata, Trajectory
from biped_ocp.spec.loader import LoadedProblem


def _reference_rows(biped: BipedModel) -> list[int]:
    """Row of the six-joint reference (hip, knee, ankle of leg 1, then of leg 2) for each actuated joint.

    The legs are those of the joint map; "right" is leg 1 and "left" leg 2 when the feet are so
    named (the running reference's left leg lags the right by half a cycle), else the sorted order.
    """
    from biped_ocp.errors import UserError

    unknown = sorted({e.group for e in biped.joints} - set(REFERENCE_GROUPS))
    if unknown:
        raise UserError(f"the reference motions define the joint groups {', '.join(REFERENCE_GROUPS)}; this robot's "
                        f"actuated groups include {', '.join(unknown)}: allowed groups are "
                        f"{', '.join(REFERENCE_GROUPS)}")
    legs = sorted({e.leg for e in biped.joints if e.leg is not None}, key=lambda leg: (leg != "right", leg))
    if len(legs) > 2 or any(e.leg is None for e in biped.joints):
        raise UserError(f"the reference motions are for one or two legs whose actuated joints each lie above one foot; "
                        f"this robot has legs {legs} and joints {[e.name for e in biped.joints if e.leg is None]} "
                        f"above no single foot")
    rows = [legs.index(e.leg) * len(REFERENCE_GROUPS) + REFERENCE_GROUPS.index(e.group) for e in biped.joints]
    if len(set(rows)) != len(rows):
        raise UserError("two actuated joints of one leg share a joint group; the reference gives one motion per group "
                        "and leg")
    return rows


def build_reference(loaded: LoadedProblem, biped: BipedModel) -> ReferenceMotion:
    """Desired joint trajectories of the problem, in the biped's actuated-joint order (via its joint map)."""
    rows = _reference_rows(biped)
    full = problem_reference(loaded.problem, loaded.base_dir)
    if rows == list(range(len(full.joint_names))) and tuple(biped.actuated) == tuple(full.joint_names):
        return full
    return dataclasses.replace(full, mean=full.mean[rows], cos_coeffs=full.cos_coeffs[rows],
                               sin_coeffs=full.sin_coeffs[rows], joint_ranges=full.joint_ranges[rows],
                               joint_names=tuple(biped.actuated))


def initial_state(loaded: LoadedProblem, biped: BipedModel, reference: ReferenceMotion) -> np.ndarray:
    """Initial (q, v) of the rigid robot: reference posture and rates, base at rest on the ground."""
    q_d, dq_d, _ = reference.evaluate(np.array([0.0]))
    q = np.zeros(biped.nq)
    v = np.zeros(biped.nq)
    q[biped.actuated_index] = q_d[0]
    v[biped.actuated_index] = dq_d[0]
    axes = biped.robot.base_axes
    if "z" in axes:
        q[axes.index("z")] = biped.standing_height(q[biped.n_base:], loaded.problem.motion.initial_clearance_m)
    if "x" in axes:
        v[axes.index("x")] = loaded.problem.motion.initial_speed_m_per_s
    return np.concatenate([q, v])


def leg_length(biped: BipedModel) -> float | None:
    """Vertical distance from the base to the lowest contact point, every joint at zero [m].

    The robot files' zero position has the legs straight down, so this is the leg length; None
    for a robot whose base does not move vertically.
    """
    if "z" not in biped.robot.base_axes:
        return None
    return float(biped.standing_height(np.zeros(biped.nq - biped.n_base), 0.0))


def no_load_speeds(biped: BipedModel) -> np.ndarray:
    """No-load speed of each unit at the supply, reflected to the joint: U / (k_e z) [rad/s].

    The elastic robot starts each motor at step 2's computed speed, but no faster than this: a
    unit whose ratio or spring asks for more at t = 0 could not be turning that fast (with n_p =
    100 on BioBiped1's hip, 15 times its no-load speed).
    """
    return np.array([biped.supply_voltage / (u.motor.back_emf_constant * u.total_ratio) for u in biped.units])


def output_grid(duration: float, step: float) -> np.ndarray:
    """Output times 0, step, ..., duration [s]."""
    n = int(round(duration / step))
    return np.linspace(0.0, n * step, n + 1)


def run_pipeline(loaded: LoadedProblem, biped: BipedModel | None = None,
                 reference: ReferenceMotion | None = None, limits: ControllerLimits | None = None) -> PipelineResult:
    """Steps 1-3 of the paper on the problem's robot, motion and actuators.

    Parameters
    ----------
    loaded : LoadedProblem
    biped : BipedModel, optional
        Reuse an already built model (its CasADi functions are cached).
    reference : ReferenceMotion, optional
        Override the problem's reference.
    limits : ControllerLimits, optional
        What step 3's controller may apply (supply voltage, driver current limit); default the
        model's: the voltage at the motor (supply less the driver's PWM headroom) and the driver's
        peak current when it has one. ``ControllerLimits(supply_voltage=math.inf)`` lifts the clip.

    Returns
    -------
    PipelineResult
        ``status`` is ``"failed"`` if an integration stopped early; signals up to that time are kept.
    """
    start = _time.perf_counter()
    p = loaded.problem
    biped = biped or build_biped(loaded.problem, loaded.base_dir)
    compiled_before = biped.cache.compile_s
    reference = reference or build_reference(loaded, biped)
    settings = p.pipeline
    tgrid = output_grid(settings.duration_s, settings.integrator.output_step_s)
    x0 = initial_state(loaded, biped, reference)

    if limits is None:
        limits = _default_limits(biped)
    stiff, res1 = stiff_robot(biped, reference, settings, x0, tgrid)
    computed = computed_motor_signals(biped, stiff, settings)
    x0e = _elastic_initial_state(biped, x0, computed)
    elastic, res3 = elastic_robot(biped, computed, settings, x0e, computed.time, limits)
    reference_traj = _reference_trajectory(biped, reference, elastic.time)
    _add_skeleton(biped, (stiff, elastic))
    ok = res1.stats.success and res3.stats.success
    meta = _run_metadata(loaded, biped, reference, messages=(res1.stats.message, res3.stats.message),
                         wall_time_s=_time.perf_counter() - start, compile_time_s=biped.cache.compile_s - compiled_before)
    return PipelineResult(problem_name=p.name, status="ok" if ok else "failed", stiff=stiff, computed=computed,
                          elastic=elastic, reference=reference_traj, stats={"stiff": res1.stats, "elastic": res3.stats},
                          metadata=meta)


def _default_limits(biped: BipedModel) -> ControllerLimits:
    """Step 3's limits by default: the model's supply, and the driver's peak current when it has one."""
    peak = biped.driver.peak_current if biped.driver is not None else math.inf
    return ControllerLimits(peak_current=np.full(biped.na, peak) if math.isfinite(peak) else None)


def _elastic_initial_state(biped: BipedModel, x0: np.ndarray, computed: Trajectory) -> np.ndarray:
    """Step 3's initial state: the stiff robot's, the motors at step 2's first sample (speeds within no-load).

    Parameters
    ----------
    biped : BipedModel
    x0 : ndarray
        The stiff robot's initial state (q, v) [m, rad, m/s, rad/s].
    computed : Trajectory
        Step 2's computed motor signals.

    Returns
    -------
    ndarray
        The state of the voltage-driven plant, with currents (where a motor has inductance) that give
        step 2's first motor torque.
    """
    lay = biped.plant("voltage").x
    x0e = np.zeros(lay.size)
    x0e[lay["q"]] = x0[:biped.nq]
    x0e[lay["v"]] = x0[biped.nq:]
    x0e[lay["theta"]] = computed["theta_c"][0]
    x0e[lay["dtheta"]] = np.clip(computed["dtheta_c"][0], -(w0 := no_load_speeds(biped)), w0)
    if lay["current"].stop > lay["current"].start:
        x0e[lay["current"]] = [computed["tau_mc"][0, i] / u.reflected_torque(u.motor.torque_constant)
                               for i, u in enumerate(biped.units) if u.motor.inductance > 0]
    return x0e


def _reference_trajectory(biped: BipedModel, reference: ReferenceMotion, time: np.ndarray) -> Trajectory:
    """The reference's angles, rates and accelerations at ``time`` [s], and the human vertical GRF if it has one."""
    q_d, dq_d, ddq_d = reference.evaluate(time)
    refs = {"q_d": q_d, "dq_d": dq_d, "ddq_d": ddq_d}
    vgrf = reference.human_vgrf_bw(time)
    cols = {k: biped.actuated for k in refs}
    if vgrf is not None:
        refs["human_grf_z_bw"] = np.asarray(vgrf)
        cols["human_grf_z_bw"] = ("right", "left") if np.ndim(vgrf) == 2 else ()
    return Trajectory(time, refs, cols)


def _add_skeleton(biped: BipedModel, trajs: tuple[Trajectory, ...]) -> None:
    """Add the skeleton points' x and z [m] per sample to each trajectory's signals."""
    skel, point_names, _ = biped.skeleton
    for traj in trajs:
        pts = np.array(skel.map(len(traj.time))(traj["q"].T)).reshape(3, -1, len(traj.time), order="F")
        traj.signals["skeleton_x"] = pts[0].T
        traj.signals["skeleton_z"] = pts[2].T
        traj.columns["skeleton_x"] = point_names
        traj.columns["skeleton_z"] = point_names


def _actuator_infos(biped: BipedModel) -> dict[str, ActuatorInfo]:
    """Each actuated joint's unit as recorded in the metadata."""
    return {name: ActuatorInfo(
        group=g, motor=u.motor.name, gearhead=u.gearhead.name, gear_ratio=u.gearhead.ratio,
        lever_ratio=u.transmission.lever_ratio, total_ratio=u.total_ratio, efficiency=u.gearhead.efficiency,
        torque_constant_nm_per_a=u.motor.torque_constant, back_emf_constant_v_s_per_rad=u.motor.back_emf_constant,
        resistance_ohm=u.motor.resistance, stiffness_nm_per_rad=u.transmission.stiffness,
        sea=u.transmission.kind, reflected_inertia_kg_m2=u.reflected_inertia,
        reflected_damping_nm_s_per_rad=u.reflected_damping)
        for name, g, u in zip(biped.actuated, biped.groups, biped.units)}


def _run_metadata(loaded: LoadedProblem, biped: BipedModel, reference: ReferenceMotion, messages: tuple[str, ...],
                  wall_time_s: float, compile_time_s: float) -> RunMetadata:
    """The run's metadata: problem, robot, units, settings and the integrators' messages.

    Parameters
    ----------
    loaded : LoadedProblem
    biped : BipedModel
    reference : ReferenceMotion
    messages : tuple of str
        The integrators' messages (empty ones are left out).
    wall_time_s : float
        Wall time of the run, s.
    compile_time_s : float
        Time spent compiling C code during the run, s.

    Returns
    -------
    RunMetadata
    """
    p = loaded.problem
    settings = p.pipeline
    _, _, edges = biped.skeleton
    names = biped.robot.coordinate_names
    lo, hi = biped.robot.lower_limits, biped.robot.upper_limits
    return RunMetadata(
        problem=p.name, description=p.description, motion=p.motion.kind,
        actuated=tuple(biped.actuated), groups=tuple(biped.groups), feet=tuple(sorted(set(biped.robot.contact_feet))),
        legs=tuple(e.leg for e in biped.joints),
        coordinates=tuple(names), mass_kg=biped.mass,
        supply_voltage_v=biped.supply_voltage, reference=reference.description,
        duration_s=settings.duration_s, integrator=settings.integrator.model_dump(),
        derivative_filter=settings.derivative_filter.model_dump(), wall_time_s=wall_time_s,
        compile_time_s=compile_time_s, skeleton_edges=tuple((int(a), int(b)) for a, b in edges),
        actuators=_actuator_infos(biped),
        messages=tuple(m for m in messages if m),
        joint_limits_rad={n: (float(lo[k]), float(hi[k])) for k, n in enumerate(names) if k >= biped.n_base},
        reference_penetration_m=float(biped.contact.static_penetration(biped.weight)),
        leg_length_m=leg_length(biped),
        overrides=tuple(loaded.overrides),
    )
