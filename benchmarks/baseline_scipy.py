"""The three-step pipeline written "the obvious way", as the benchmark's baseline.

Same model, same control laws, same tolerances and output grid as :func:`biped_ocp.pipeline.run.run_pipeline`,
but integrated with ``scipy.integrate.solve_ivp`` (an implicit method, Jacobian estimated by scipy's
finite differences) on right-hand sides written in Python with Pinocchio:

- forward dynamics ``pin.aba(model, data, q, v, tau)``;
- contact points: ``pin.forwardKinematics`` + ``pin.updateFramePlacements`` for positions,
  ``pin.getFrameVelocity(..., LOCAL_WORLD_ALIGNED)`` for velocities, ``pin.getFrameJacobian`` (after
  ``pin.computeJointJacobians``) to map the point forces to generalized forces ``J^T F``;
- the project's own numeric model pieces: ``biped.contact.force`` (Hunt-Crossley, works on floats),
  the actuation units' ``voltage`` / ``motor_speed`` / ``reflected_torque`` / ``torque_from_voltage`` /
  ``transmission.torque``, the biarticular springs' ``torques``, ``reference.evaluate(t)``;
- step 2 is the project's :func:`biped_ocp.pipeline.steps.computed_motor_signals` (NumPy);
- step 3's theta_c, dtheta_c, tau_mc are interpolated linearly in time with ``np.interp``
  (the project uses a CasADi linear interpolant on the same samples);
- the supply clip is ``steps.smooth_clip``'s formula ``x - softplus(x - U) + softplus(-x - U)`` in NumPy.

Nothing here is used by the project; it exists to be timed against it and to check that both compute
the same thing (``tests/test_baseline_agreement.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from biped_ocp.model.actuator import EFFICIENCY_SWITCH_POWER_W
from biped_ocp.model.biped import BipedModel
from biped_ocp.model.numeric import softplus
from biped_ocp.pipeline.run import build_reference, initial_state, output_grid
from biped_ocp.pipeline.steps import computed_motor_signals
from biped_ocp.results import Trajectory

#: scipy method used by default: on this model BDF (variable order 1-5, Jacobian reused across steps)
#: took about half the time of Radau (3-stage implicit Runge-Kutta, a real and a complex LU per
#: Jacobian update, twice the right-hand-side calls) on 0.32 s of hopping, 6.2 s against 11.2 s;
#: see ``benchmarks/bench_pipeline.py --compare-methods``.
DEFAULT_METHOD = "BDF"


@dataclass
class BaselineStepStats:
    """What solve_ivp reports for one integration.

    Attributes
    ----------
    wall_time_s : float
        Wall time of ``solve_ivp`` alone [s].
    steps : int
        Accepted steps (segments of the dense output).
    rhs_evaluations : int
        Every call of the right-hand side during ``solve_ivp``, including the ``nx + 1`` per
        finite-difference Jacobian (scipy's ``nfev`` leaves those out).
    jacobian_evaluations, lu_decompositions : int
        ``njev``, ``nlu``.
    success : bool
    message : str
    """

    wall_time_s: float
    steps: int
    rhs_evaluations: int
    jacobian_evaluations: int
    lu_decompositions: int
    success: bool
    message: str


@dataclass
class BaselineResult:
    """Outcome of :func:`run_baseline`; trajectories use the project's signal names.

    Attributes
    ----------
    stiff : Trajectory
        q, v, a, tau_st, grf_x, grf_z.
    computed : Trajectory
        theta_c, dtheta_c, ddtheta_c, tau_mc.
    elastic : Trajectory
        q, v, a, theta, dtheta, ddtheta, tau_el, tau_m, voltage, voltage_cmd, current, motor_speed,
        grf_x, grf_z.
    stats : dict of str -> BaselineStepStats
        ``"stiff"`` and ``"elastic"``.
    step_times_s : dict of str -> float
        Wall time of each step including its output evaluation ("stiff", "computed", "elastic").
    wall_time_s : float
        Total wall time [s].
    method : str
    """

    stiff: Trajectory
    computed: Trajectory
    elastic: Trajectory
    stats: dict[str, BaselineStepStats]
    step_times_s: dict[str, float] = field(default_factory=dict)
    wall_time_s: float = 0.0
    method: str = DEFAULT_METHOD

    @property
    def success(self) -> bool:
        """Both integrations reached the final time."""
        return all(s.success for s in self.stats.values())


def smooth_clip_np(x, limit: float, width: float):
    """NumPy version of :func:`biped_ocp.pipeline.steps.smooth_clip`."""
    if width <= 0:
        return np.clip(x, -limit, limit)
    return x - softplus(x - limit, width) + softplus(-x - limit, width)


class PinocchioBiped:
    """Python + Pinocchio right-hand sides of steps 1 and 3 of the pipeline.

    Parameters
    ----------
    biped : BipedModel
        The project's model (its Pinocchio model, contact law, actuation units).
    reference : ReferenceMotion
        Desired joint angles (``evaluate(t)``).
    settings : biped_ocp.spec.problem.Pipeline
        Gains, feedforward switch, voltage-clip smoothing.
    reference_mode : {"numpy", "casadi"}
        How q_d(t) is evaluated at each call: ``reference.evaluate(t)`` (NumPy, the obvious way; about
        2 ms per scalar call for the 132-harmonic hopping series) or the same series'
        ``reference.casadi_function`` called numerically (identical values, about 0.1 ms), a
        sensitivity check of how much of the baseline's time is the reference.

    Attributes
    ----------
    calls : int
        Right-hand-side evaluations so far (``stiff_rhs`` and ``elastic_rhs``).
    """

    def __init__(self, biped: BipedModel, reference, settings, reference_mode: str = "numpy") -> None:
        if reference_mode not in ("numpy", "casadi"):
            raise ValueError(f"reference_mode must be 'numpy' or 'casadi', got {reference_mode!r}")
        self.biped = biped
        self.reference = reference
        self.reference_mode = reference_mode
        self._ref_fun = reference.casadi_function if reference_mode == "casadi" else None
        self.calls = 0
        self.settings = settings
        self.model = biped.robot.model
        self.data = self.model.createData()
        self.nq = biped.nq
        self.na = biped.na
        self.idx = np.asarray(biped.actuated_index)
        self.frame_ids = [self.model.getFrameId(f) for f in biped.robot.contact_frames]
        self.feet = tuple(sorted(set(biped.robot.contact_feet)))
        self.foot_of_point = [self.feet.index(f) for f in biped.robot.contact_feet]
        self.kp_st = biped.vector(settings.stiff_pd.kp)
        self.kd_st = biped.vector(settings.stiff_pd.kd)
        self.kp_m = biped.vector(settings.motor_pd.kp)
        self.kd_m = biped.vector(settings.motor_pd.kd)
        self.ff = 1.0 if settings.feedforward else 0.0
        self.layout = biped.plant("voltage").x  # shares only the layout with the project's plant
        self.inductive = [i for i, u in enumerate(biped.units) if u.motor.inductance > 0]
        self._computed = None

    # ------------------------------------------------------------------ shared pieces
    def contact(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contact point forces (3, nc) [N] and their generalized forces J^T F (nq,)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        forces = np.zeros((3, len(self.frame_ids)))
        tau_ext = np.zeros(self.nq)
        for k, fid in enumerate(self.frame_ids):
            p = data.oMf[fid].translation
            dp = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
            f = np.array(self.biped.contact.force(p[2], dp[0], dp[1], dp[2]), dtype=float)
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
            forces[:, k] = f
            tau_ext += jac.T @ f
        return forces, tau_ext

    def passive(self, q: np.ndarray) -> np.ndarray:
        """Generalized forces of the biarticular and monoarticular passive springs (nq,)."""
        tau = np.zeros(self.nq)
        for m in self.biped.passive:
            x = m.joint
            if m.acts == "both":
                tau[x] += -m.stiffness * (q[x] - m.rest_angle)
            else:
                sign = 1.0 if m.acts == "above_rest" else -1.0
                tau[x] += -sign * softplus(m.stiffness * sign * (q[x] - m.rest_angle), m.smoothing)
        for s in self.biped.biarticular:
            ta, tb = s.torques(q[s.joints[0]], q[s.joints[1]])
            tau[s.joints[0]] += ta
            tau[s.joints[1]] += tb
        return tau

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau_joint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations (nq,) and contact forces (3, nc) for actuator joint torques ``tau_joint`` (na,)."""
        forces, tau_ext = self.contact(q, v)
        gen = tau_ext + self.passive(q)
        gen[self.idx] += tau_joint
        a = pin.aba(self.model, self.data, q, v, gen).copy()
        return a, forces

    def per_foot(self, forces: np.ndarray) -> np.ndarray:
        """Point forces (3, nc) -> per-foot sums (n_feet, 3), feet in sorted order."""
        out = np.zeros((len(self.feet), 3))
        for k, foot in enumerate(self.foot_of_point):
            out[foot] += forces[:, k]
        return out

    # ------------------------------------------------------------------ step 1
    def stiff_torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint PD torques of the stiff robot."""
        if self._ref_fun is None:
            qd, dqd, _ = self.reference.evaluate(t)
            qd, dqd = qd[0], dqd[0]
        else:
            qd, dqd, _ = (np.asarray(o).ravel() for o in self._ref_fun(t))
        return self.kp_st * (qd - q[self.idx]) + self.kd_st * (dqd - v[self.idx])

    def stiff_rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """d/dt (q, v) of the stiff robot."""
        self.calls += 1
        q, v = x[:self.nq], x[self.nq:]
        a, _ = self.forward_dynamics(q, v, self.stiff_torque(t, q, v))
        return np.concatenate([v, a])

    def stiff_outputs(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """a (nq,), tau_st (na,), per-foot forces (n_feet, 3) at one state."""
        q, v = x[:self.nq], x[self.nq:]
        tau = self.stiff_torque(t, q, v)
        a, forces = self.forward_dynamics(q, v, tau)
        return a, tau, self.per_foot(forces)

    # ------------------------------------------------------------------ step 3
    def set_computed(self, computed: Trajectory) -> None:
        """Sampled theta_c, dtheta_c, tau_mc of step 2 that step 3 tracks."""
        self._computed = (np.asarray(computed.time, dtype=float), np.asarray(computed["theta_c"]),
                          np.asarray(computed["dtheta_c"]), np.asarray(computed["tau_mc"]))

    def computed_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta_c, dtheta_c, tau_mc (na,) each, linearly interpolated at ``t``."""
        tt, th, dth, tau = self._computed
        return tuple(np.array([np.interp(t, tt, s[:, i]) for i in range(self.na)]) for s in (th, dth, tau))

    @staticmethod
    def _efficiency(power: float, unit) -> float:
        """Gearhead torque factor: eta when motoring (power > 0), 1 / eta_back when back-driven, tanh-blended."""
        s = 0.5 * (1.0 + np.tanh(power / EFFICIENCY_SWITCH_POWER_W))
        return s * unit.gearhead.efficiency + (1.0 - s) / unit.gearhead.back_efficiency

    def plant_terms(self, x: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
        """The elastic plant at state ``x`` and motor voltages ``u`` [V], written with NumPy and pin.aba."""
        lay, biped = self.layout, self.biped
        q, v = x[lay["q"]], x[lay["v"]]
        th, dth, cur = x[lay["theta"]], x[lay["dtheta"]], x[lay["current"]]
        n = self.na
        current, w_m, tau_m, tau_el = (np.zeros(n) for _ in range(4))
        dcur = np.zeros(len(self.inductive))
        li = 0
        for i, unit in enumerate(biped.units):
            m, z = unit.motor, unit.total_ratio
            w_m[i] = z * dth[i]
            if m.inductance > 0:
                current[i] = cur[li]
                dcur[li] = (u[i] - m.resistance * current[i] - m.back_emf_constant * w_m[i]) / m.inductance
                li += 1
            else:
                current[i] = (u[i] - m.back_emf_constant * w_m[i]) / m.resistance
            torque = m.torque_constant * current[i]
            tau_m[i] = z * torque * self._efficiency(torque * w_m[i], unit)
            j = self.idx[i]
            tau_el[i] = unit.transmission.torque(th[i], q[j], dth[i], v[j])
        ddth = (tau_m - tau_el - biped.reflected_damping * dth) / biped.reflected_inertia
        a, forces = self.forward_dynamics(q, v, tau_el)
        return {"a": a, "ddtheta": ddth, "tau_el": tau_el, "tau_m": tau_m, "voltage": np.asarray(u, dtype=float),
                "current": current, "motor_speed": w_m, "dcurrent": dcur, "forces": forces}

    def plant_rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """d/dt (q, v, theta, dtheta, [current]) of the plant for voltages ``u`` [V]."""
        s = self.plant_terms(x, u)
        lay = self.layout
        return np.concatenate([x[lay["v"]], s["a"], x[lay["dtheta"]], s["ddtheta"], s["dcurrent"]])

    def elastic_terms(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        """Every signal of the elastic robot at one state (controller + plant; the right-hand side and outputs)."""
        lay, biped = self.layout, self.biped
        th, dth = x[lay["theta"]], x[lay["dtheta"]]
        th_c, dth_c, tau_mc = self.computed_at(t)
        tau_cmd = self.ff * tau_mc + self.kp_m * (th_c - th) + self.kd_m * (dth_c - dth)
        us, width = biped.supply_voltage, self.settings.voltage_clip_smoothing_v
        u_cmd = np.zeros(self.na)
        for i, unit in enumerate(biped.units):
            z, m = unit.total_ratio, unit.motor
            factor = self._efficiency(tau_cmd[i] * dth[i], unit)
            u_cmd[i] = m.resistance / m.torque_constant * tau_cmd[i] / (z * factor) + m.back_emf_constant * z * dth[i]
        u = smooth_clip_np(u_cmd, us, width)
        return {**self.plant_terms(x, u), "voltage_cmd": u_cmd}

    def elastic_rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """d/dt (q, v, theta, dtheta, [current]) of the elastic robot."""
        self.calls += 1
        s = self.elastic_terms(t, x)
        lay = self.layout
        return np.concatenate([x[lay["v"]], s["a"], x[lay["dtheta"]], s["ddtheta"], s["dcurrent"]])


def _solve(rhs: PinocchioBiped, fun, tgrid: np.ndarray, x0: np.ndarray, method: str, rtol: float, atol: float):
    calls0 = rhs.calls
    start = time.perf_counter()
    sol = solve_ivp(fun, (float(tgrid[0]), float(tgrid[-1])), np.asarray(x0, dtype=float), method=method,
                    t_eval=tgrid, rtol=rtol, atol=atol, dense_output=True)
    wall = time.perf_counter() - start
    steps = len(sol.sol.ts) - 1 if sol.sol is not None else -1
    stats = BaselineStepStats(wall_time_s=wall, steps=steps, rhs_evaluations=rhs.calls - calls0,
                              jacobian_evaluations=int(sol.njev), lu_decompositions=int(sol.nlu),
                              success=bool(sol.success) and len(sol.t) == len(tgrid),
                              message="" if sol.success else str(sol.message))
    return sol.t, sol.y.T, stats


def run_baseline(loaded, biped: BipedModel, reference=None, method: str = DEFAULT_METHOD,
                 duration: float | None = None, reference_mode: str = "numpy") -> BaselineResult:
    """Steps 1-3 with solve_ivp and Pinocchio, at the problem's tolerances and output grid.

    Parameters
    ----------
    loaded : LoadedProblem
    biped : BipedModel
        The model the project pipeline uses (same Pinocchio tree, contact, units).
    reference : ReferenceMotion, optional
        Default the problem's.
    method : {"BDF", "Radau"}
        solve_ivp method; the Jacobian is left to scipy's finite differences.
    duration : float, optional
        Simulated time [s]; default the problem's ``pipeline.duration_s``.
    reference_mode : {"numpy", "casadi"}
        See :class:`PinocchioBiped`.

    Returns
    -------
    BaselineResult
    """
    start = time.perf_counter()
    settings = loaded.problem.pipeline
    reference = reference or build_reference(loaded, biped)
    rhs = PinocchioBiped(biped, reference, settings, reference_mode)
    tol = settings.integrator
    tgrid = output_grid(duration if duration is not None else settings.duration_s, tol.output_step_s)
    x0 = initial_state(loaded, biped, reference)
    nq, names = biped.nq, biped.robot.coordinate_names

    # step 1: stiff robot
    t1, x1, st1 = _solve(rhs, rhs.stiff_rhs, tgrid, x0, method, tol.rtol, tol.atol)
    outs = [rhs.stiff_outputs(t, x) for t, x in zip(t1, x1)]
    a1 = np.array([o[0] for o in outs]).reshape(len(t1), nq)
    tau1 = np.array([o[1] for o in outs]).reshape(len(t1), biped.na)
    feet1 = np.array([o[2] for o in outs]).reshape(len(t1), len(rhs.feet), 3)
    stiff = Trajectory(t1, {"q": x1[:, :nq], "v": x1[:, nq:], "a": a1, "tau_st": tau1,
                            "grf_x": feet1[:, :, 0], "grf_z": feet1[:, :, 2]},
                       {"q": names, "v": names, "a": names, "tau_st": biped.actuated,
                        "grf_x": rhs.feet, "grf_z": rhs.feet})
    t_after1 = time.perf_counter()

    # step 2: the project's analytic motor signals (NumPy)
    computed = computed_motor_signals(biped, stiff, settings)
    rhs.set_computed(computed)
    t_after2 = time.perf_counter()

    # step 3: elastic robot
    lay = rhs.layout
    x0e = np.zeros(lay.size)
    x0e[lay["q"]] = x0[:nq]
    x0e[lay["v"]] = x0[nq:]
    x0e[lay["theta"]] = computed["theta_c"][0]
    x0e[lay["dtheta"]] = computed["dtheta_c"][0]
    if rhs.inductive:
        x0e[lay["current"]] = [computed["tau_mc"][0, i] / biped.units[i].reflected_torque(
            biped.units[i].motor.torque_constant) for i in rhs.inductive]
    t3, x3, st3 = _solve(rhs, rhs.elastic_rhs, computed.time, x0e, method, tol.rtol, tol.atol)
    terms = [rhs.elastic_terms(t, x) for t, x in zip(t3, x3)]
    sig = {k: np.array([s[k] for s in terms]).reshape(len(t3), -1)
           for k in ("a", "ddtheta", "tau_el", "tau_m", "voltage", "voltage_cmd", "current", "motor_speed")}
    feet3 = np.array([rhs.per_foot(s["forces"]) for s in terms]).reshape(len(t3), len(rhs.feet), 3)
    elastic_signals = {"q": x3[:, lay["q"]], "v": x3[:, lay["v"]], "theta": x3[:, lay["theta"]],
                       "dtheta": x3[:, lay["dtheta"]], **sig, "grf_x": feet3[:, :, 0], "grf_z": feet3[:, :, 2]}
    cols = {"q": names, "v": names, "a": names, "grf_x": rhs.feet, "grf_z": rhs.feet}
    cols.update({k: biped.actuated for k in elastic_signals if k not in cols})
    elastic = Trajectory(t3, elastic_signals, cols)
    end = time.perf_counter()
    return BaselineResult(stiff=stiff, computed=computed, elastic=elastic, stats={"stiff": st1, "elastic": st3},
                          step_times_s={"stiff": t_after1 - start, "computed": t_after2 - t_after1,
                                        "elastic": end - t_after2},
                          wall_time_s=end - start, method=method)
