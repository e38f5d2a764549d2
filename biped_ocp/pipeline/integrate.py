"""The forward simulator shared by the pipeline steps: CasADi + SUNDIALS CVODES/IDAS (BDF).

The contact makes the dynamics stiff, so a variable-order BDF method with an exact (AD) Jacobian
is used instead of the paper's ode45. The right-hand side is a CasADi SX expression of the state
and of time, so the whole integration runs in compiled code without Python callbacks.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from biped_ocp import progress
from biped_ocp.pipeline.compiled import label
from biped_ocp.results import StepStats
from biped_ocp.spec.problem import Integrator

#: Seconds between the progress lines of a long integration.
HEARTBEAT_S = 5.0


@dataclass(frozen=True)
class IntegrationResult:
    """States on the output grid and integrator statistics.

    Attributes
    ----------
    time : ndarray (N,)
        Output times actually reached [s] (shorter than requested on failure).
    states : ndarray (N, nx)
        State at each output time.
    stats : StepStats
    """

    time: np.ndarray
    states: np.ndarray
    stats: StepStats


class Simulator:
    """A compiled integrator for ``dx/dt = ode(x, t; p)`` on an equally spaced output grid.

    Built once (code generation, compilation, integrator set-up) and run many times with
    different initial states, start times and parameter values.

    Parameters
    ----------
    x, t : casadi.SX
        State and time symbols.
    ode : casadi.SX
        Right-hand side.
    settings : Integrator
        Method and tolerances.
    dt : float
        Output spacing [s].
    n_out : int
        Output points after the initial one.
    p : casadi.SX, optional
        Parameters of the right-hand side.
    chunk : int
        At most this many output points per integrator call; on failure the samples of completed
        chunks are kept.
    name : str
        Name of the compiled right-hand side.
    cache : BuildCache, optional
        Where the loaded compiled library is kept (and compilation failures are warned about once).

    Notes
    -----
    Limits: at most ``settings.max_steps`` integrator steps per output chunk and
    ``settings.max_wall_time_s`` of wall time per run (checked between chunks), when the
    integrator settings have these fields; a run that reaches one stops with ``success = False``
    and says which limit it hit.
    """

    def __init__(self, x: ca.SX, t: ca.SX, ode: ca.SX, settings: Integrator, dt: float, n_out: int,
                 p: ca.SX | None = None, chunk: int = 250, name: str = "dae", cache=None):
        from biped_ocp.pipeline.compiled import dae_function

        # csparse: the default "qr" linear solver returns NaN on near-singular pivots (entries ~1e-160
        # from the contact softplus tails when a foot is in the air)
        self.max_steps = int(getattr(settings, "max_steps", None) or 100000)
        self.max_wall_time = float(getattr(settings, "max_wall_time_s", None) or float("inf"))
        opts = {"abstol": settings.atol, "reltol": settings.rtol, "max_num_steps": self.max_steps,
                "linear_solver": "csparse",
                "show_eval_warnings": False, "print_stats": False}
        # largest divisor of the output count not above ``chunk``: no integration past the end
        chunk = max(d for d in range(1, min(chunk, n_out) + 1) if n_out % d == 0)
        if chunk < 20 and n_out > 20:
            chunk = min(250, n_out)
        self.chunk, self.dt, self.nx, self.name = chunk, dt, x.numel(), name
        # time as tau + t0 so that one integrator serves every chunk
        t0 = ca.SX.sym("t0")
        tau = ca.SX.sym("tau")
        p = ca.SX(0, 1) if p is None else p
        ode_shift = ca.substitute(ode, t, tau + t0)
        dae = dae_function(tau, x, ca.vertcat(t0, p), ode_shift, name=name, cache=cache)
        self.fun = ca.integrator("sim", settings.method, dae, 0.0, np.arange(1, chunk + 1) * dt, opts)

    def run(self, x0: np.ndarray, tgrid: np.ndarray, p_value: np.ndarray | None = None) -> IntegrationResult:
        """Integrate from ``x0`` at ``tgrid[0]``; ``tgrid`` must have this simulator's spacing."""
        pv = np.zeros(0) if p_value is None else np.asarray(p_value, dtype=float).ravel()
        n = len(tgrid)
        states = np.empty((n, self.nx))
        states[0] = x0
        xk = np.asarray(x0, dtype=float)
        start = _time.perf_counter()
        steps = fevals = 0
        k = 0
        ok, msg = True, ""
        # a line every few seconds of a long integration (a closed loop over cycles, a long motion)
        with progress.heartbeat(f"integrating with {label(self.name)}",
                                lambda: f"t = {tgrid[min(k, n - 1)]:.3f} of {tgrid[-1]:.3f} s", HEARTBEAT_S):
            while k < n - 1:
                m = min(self.chunk, n - 1 - k)
                if _time.perf_counter() - start > self.max_wall_time:
                    ok, msg = False, (f"stopped at t = {tgrid[k]:.4f} s: wall-time limit of "
                                      f"{self.max_wall_time:g} s reached (integrator.max_wall_time_s)")
                    break
                try:
                    out = self.fun(x0=xk, p=np.concatenate([[tgrid[k]], pv]))
                except RuntimeError as exc:
                    last = str(exc).splitlines()[-1][:200]
                    if "mxstep" in str(exc).lower() or "too much work" in str(exc).lower():
                        last = (f"more than {self.max_steps} integrator steps in one output chunk "
                                f"(integrator.max_steps); the dynamics are too stiff or too fast for this problem ({last})")
                    ok, msg = False, f"integrator failed after t = {tgrid[k]:.4f} s: {last}"
                    break
                xf = np.array(out["xf"]).T
                if not np.all(np.isfinite(xf[:m])):
                    ok, msg = False, f"non-finite state after t = {tgrid[k]:.4f} s"
                    break
                states[k + 1:k + 1 + m] = xf[:m]
                st = self.fun.stats()
                steps += int(st.get("nsteps", -1))
                fevals += int(st.get("nfevals", -1))
                xk = xf[m - 1]
                k += m
        wall = _time.perf_counter() - start
        return IntegrationResult(time=tgrid[:k + 1], states=states[:k + 1],
                                 stats=StepStats(wall_time_s=wall, steps=steps, rhs_evaluations=fevals, success=ok,
                                                 message=msg))


def integrate(x: ca.SX, t: ca.SX, ode: ca.SX, x0: np.ndarray, tgrid: np.ndarray, settings: Integrator,
              p: ca.SX | None = None, p_value: np.ndarray | None = None, chunk: int = 250,
              name: str = "dae") -> IntegrationResult:
    """Integrate ``dx/dt = ode(x, t; p)`` from ``x0`` at ``tgrid[0]`` and record every grid time.

    One-shot form of :class:`Simulator` (see there for the parameters).

    Returns
    -------
    IntegrationResult
        ``stats.success`` is False when the integrator stopped early (message says why).
    """
    sim = Simulator(x, t, ode, settings, float(tgrid[1] - tgrid[0]), len(tgrid) - 1, p=p, chunk=chunk, name=name)
    return sim.run(x0, tgrid, p_value)
