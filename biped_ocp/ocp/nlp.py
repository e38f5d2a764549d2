"""A scaled NLP with named variable blocks, named constraint groups and named cost terms.

Every decision block is stored scaled (``physical = scale * stored``) and every constraint group
divided by its scale, so IPOPT sees O(1) numbers; results are reported back in physical units.
An infeasible or unconverged solve is a :class:`SolveResult` with IPOPT's status, iterations and
the most violated named groups with where, not an exception.
"""

from __future__ import annotations

import atexit
import itertools
import multiprocessing.util
import os
import re
import shutil
import tempfile
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import casadi as ca
import numpy as np

from biped_ocp import progress
from biped_ocp.errors import Interrupted
from biped_ocp.model.cache import BuildCache
from biped_ocp.ocp.backstop import ChildEnded, WallTimeStop, bounded_call

#: IPOPT options of a warm start that uses the previous solve's multipliers (with a small ``mu_init``
#: added by the caller): start from the given primal-dual point, pushed off the bounds by only 1e-9
#: instead of IPOPT's 1e-2 default (which would undo most of the warm start).
WARM_START_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                      "ipopt.warm_start_bound_frac": 1e-9, "ipopt.warm_start_slack_bound_push": 1e-9,
                      "ipopt.warm_start_slack_bound_frac": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9}


@dataclass
class _Block:
    name: str
    sym: ca.MX
    shape: tuple[int, int]
    lb: np.ndarray
    ub: np.ndarray
    scale: np.ndarray
    guess: np.ndarray
    labels: tuple[str, ...] = ()  # one per row (empty: the row numbers)


@dataclass
class _Group:
    name: str
    expr: ca.MX  # physical
    lb: np.ndarray
    ub: np.ndarray
    scale: np.ndarray
    times: ca.MX | None
    labels: tuple[str, ...]
    description: str
    relax: str  # which bound a unit relaxation moves: "upper", "lower", "both" (|g| <= b), "none"


def _full(value, shape) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float).reshape(
        (-1, 1) if np.ndim(value) == 1 and np.size(value) == shape[0] and shape[0] != 1 else np.shape(value)),
        shape).astype(float).copy()


@dataclass
class _PointFunction:
    name: str
    fun: ca.Function  # (z, p) -> rows: one SX Function evaluated at every point
    z: ca.MX  # (nz, M) its inputs at the points: affine in the decision variables
    p: ca.MX  # its parameter input (an expression of the NLP's parameters, or of the variables)
    sym: ca.MX  # (rows, M) what the NLP's expressions use in place of its values


@dataclass(frozen=True)
class GroupReport:
    """One constraint group at the solution.

    Attributes
    ----------
    name : str
    description : str
    size : int
        Scalar constraints in the group.
    max_violation : float
        Largest bound violation [physical unit of the group].
    where : str
        Row label and time [s] of the largest violation (or of the largest multiplier if none).
    active : int
        Entries whose multiplier exceeds 1e-6 of the largest multiplier of all groups.
    multiplier_sum : float
        Sum of |multiplier| in physical units: the objective decrease per unit relaxation of every
        bound of the group [objective unit per group unit].
    multiplier_max : float
        Largest |multiplier| of one entry.
    where_active : str
        Label and time of the largest multiplier.
    """

    name: str
    description: str
    size: int
    max_violation: float
    where: str
    active: int
    multiplier_sum: float
    multiplier_max: float
    where_active: str

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class SolveResult:
    """Outcome of one IPOPT solve.

    Attributes
    ----------
    status : str
        IPOPT's return status (``Solve_Succeeded``, ``Infeasible_Problem_Detected``, ...).
    success : bool
        IPOPT reported success (including "solved to acceptable level").
    iterations : int
    objective : float
        Objective value (physical units of the cost terms).
    costs : dict of str -> float
        Each weighted cost term.
    groups : tuple of GroupReport
        Every constraint group at the returned point.
    values : dict of str -> ndarray
        Decision blocks in physical units.
    w : ndarray
        Stored (scaled) primal solution, for warm starts.
    lam_g, lam_x : ndarray
        Multipliers (scaled), for warm starts.
    history : dict of str -> list
        Per-iteration ``obj``, ``inf_pr``, ``inf_du``.
    timing : dict of str -> float
        Wall times [s]: ``solve`` and IPOPT's ``t_wall_*`` statistics.
    """

    status: str
    success: bool
    iterations: int
    objective: float
    costs: dict[str, float]
    groups: tuple[GroupReport, ...]
    values: dict[str, np.ndarray]
    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    history: dict[str, list]
    timing: dict[str, float]

    def violated(self, tol: float = 1e-6, top: int = 5) -> list[GroupReport]:
        """Groups violated by more than ``tol`` (relative to their scale), worst first."""
        bad = [g for g in self.groups if g.max_violation > tol]
        return sorted(bad, key=lambda g: -g.max_violation)[:top]

    def group(self, name: str) -> GroupReport:
        """A group report by name."""
        return next(g for g in self.groups if g.name == name)


#: IPOPT's status of a solve stopped by its wall-time limit (also given where the backstop ended it).
WALL_TIME_STATUS = "Maximum_WallTime_Exceeded"
#: The status of a solve whose process ended without an answer (killed, out of memory).
PROCESS_ENDED_STATUS = "Solver_Process_Ended"
#: ``SolveResult.timing`` key: the solve ran beyond its limit inside an iteration and its process was
#: ended after this many seconds (:mod:`biped_ocp.ocp.backstop`).
BACKSTOP_TIMING = "wall_time_backstop_s"

#: Seconds between the progress lines of a running IPOPT solve (when progress output is on).
HEARTBEAT_S = 10.0
_LOG_DIRS: dict[int, Path] = {}  # per process id: forked workers (a multi-start) get their own
_LOG_COUNT = itertools.count()
#: One line of IPOPT's iteration table: iteration (``r`` in restoration), objective, inf_pr, inf_du.
_ITERATION = re.compile(rb"^\s*(\d+)r?\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)\s", re.M)


def _new_iteration_log() -> Path:
    """A fresh path for one solver's IPOPT output file, in a directory of this process removed at its
    exit (a forked worker's own directory, so that two workers never write one file: they would
    share the parent's directory and file counter; a pool worker ends without running ``atexit``,
    so its directory is removed by a multiprocessing finalizer)."""
    folder = _LOG_DIRS.get(os.getpid())
    if folder is None:
        folder = _LOG_DIRS[os.getpid()] = Path(tempfile.mkdtemp(prefix="biped_ocp_ipopt_"))
        atexit.register(shutil.rmtree, folder, True)
        multiprocessing.util.Finalize(None, shutil.rmtree, args=(folder, True), exitpriority=0)
    return folder / f"solver_{next(_LOG_COUNT)}.log"


def last_iteration(path: Path) -> str | None:
    """The newest line of IPOPT's iteration table in its output file, in words (None: none yet)."""
    try:
        with open(path, "rb") as fh:
            fh.seek(max(0, os.path.getsize(path) - 8192))
            found = _ITERATION.findall(fh.read())
    except OSError:
        return None
    if not found:
        return None
    try:
        it, obj, inf_pr, inf_du = (float(v) for v in found[-1])
    except ValueError:
        return None
    return f"iteration {it:.0f}, objective {obj:.5g}, constraint violation {inf_pr:.1e}, dual infeasibility {inf_du:.1e}"


def _iterations_in(path: Path | None) -> int:
    """The newest iteration number in IPOPT's output file (0: no file or none yet)."""
    if path is None:
        return 0
    try:
        with open(path, "rb") as fh:
            found = _ITERATION.findall(fh.read())
    except OSError:
        return 0
    return int(found[-1][0]) if found else 0


def _call(solver: ca.Function, kw: dict) -> tuple[dict, dict]:
    """One call of an nlpsol ``solver``: its answer (arrays) and statistics."""
    sol = solver(**kw)
    return {k: v.full() for k, v in sol.items()}, solver.stats()


class Nlp:
    """Builder of a scaled NLP from named blocks, groups and cost terms.

    Examples
    --------
    >>> nlp = Nlp()
    >>> x = nlp.variable("x", (2, 1), lb=-10, ub=10)
    >>> nlp.constrain("sum", x[0] + x[1], lb=1, ub=1)
    >>> nlp.cost("norm", ca.sumsqr(x))
    >>> res = nlp.solve()
    >>> bool(abs(res.objective - 0.5) < 1e-6)
    True
    """

    def __init__(self) -> None:
        self._blocks: list[_Block] = []
        self._groups: list[_Group] = []
        self._bounds: list[tuple] = []  # (name, block, rows, times, labels, description)
        self._costs: list[tuple[str, ca.MX, float]] = []
        self._params: list[tuple[str, ca.MX, np.ndarray]] = []
        self._points: list[_PointFunction] = []
        self.objective_scale = 1.0
        self._solvers: dict[str, ca.Function] = {}
        self._logs: dict[str, Path] = {}  # IPOPT output file of each solver that writes one
        self._build_cache = BuildCache()  # compiled per-point functions and derivatives (loaded libraries)
        self.point_derivatives_used: str | None = None
        self._invalidate()
        self.setup_time = 0.0

    #: Solvers kept per Nlp (each of other IPOPT options; they share the derivative Functions).
    max_solvers = 3

    # ------------------------------------------------------------------ building

    @property
    def compile_s(self) -> float:
        """Wall time spent compiling this NLP's per-point functions to C [s] (0 when they were cached)."""
        return self._build_cache.compile_s

    def variable(self, name: str, shape: tuple[int, int], lb=-np.inf, ub=np.inf, scale=1.0, guess=0.0,
                 labels: tuple[str, ...] = ()) -> ca.MX:
        """A decision block; returns its physical value (``scale * stored``).

        ``lb``, ``ub``, ``scale`` and ``guess`` broadcast to ``shape`` (a vector of length
        ``shape[0]`` is taken per row); ``labels`` name the rows (default: their numbers).
        """
        sym = ca.MX.sym(name, *shape)
        sc = _full(scale, shape)
        blk = _Block(name, sym, shape, _full(lb, shape), _full(ub, shape), sc, _full(guess, shape),
                     tuple(labels) or tuple(str(i) for i in range(shape[0])))
        self._blocks.append(blk)
        self._invalidate()
        return sym * ca.DM(sc)

    def parameter(self, name: str, size: int, value) -> ca.MX:
        """A numeric NLP parameter (changes without rebuilding), e.g. contact smoothing."""
        sym = ca.MX.sym(name, size)
        self._params.append((name, sym, np.asarray(value, dtype=float).reshape(size)))
        return sym

    def point_function(self, name: str, fun: ca.Function, z: ca.MX, p: ca.MX) -> ca.MX:
        """The values of ``fun(z_k, p)`` at M points, for the NLP's expressions to use.

        Parameters
        ----------
        name : str
        fun : casadi.Function
            An SX Function ``(z, p) -> rows`` (column vectors).
        z : casadi.MX
            (nz, M) its inputs at the points, affine in the decision variables (states, their
            unscaled collocation derivatives, controls, interval lengths, quadrature weights).
        p : casadi.MX
            Its parameter input.

        Returns
        -------
        casadi.MX
            (rows, M) stand-in for the values (each solver substitutes ``fun.map(M)(z, p)``). With the
            build option ``point_derivatives`` the exact Hessian of the Lagrangian and the constraint
            Jacobian are assembled from compiled per-point derivatives of ``fun`` (see :meth:`build`).
        """
        sym = ca.MX.sym(f"{name}_at_points", int(fun.size1_out(0)), int(z.shape[1]))
        self._points.append(_PointFunction(name, fun, z, p, sym))
        self._invalidate()
        return sym

    def _closed(self, exprs: list[ca.MX]) -> list[ca.MX]:
        """``exprs`` with every point function's stand-in replaced by its mapped evaluation."""
        if not self._points:
            return list(exprs)
        syms = [pf.sym for pf in self._points]
        values = [pf.fun.map(int(pf.z.shape[1]))(pf.z, pf.p) for pf in self._points]
        return list(ca.substitute(list(exprs), syms, values))

    def set_parameter(self, name: str, value) -> None:
        """Change a parameter's value for the next solve."""
        for i, (n, sym, _) in enumerate(self._params):
            if n == name:
                self._params[i] = (n, sym, np.asarray(value, dtype=float).reshape(sym.shape[0]))
                return
        raise KeyError(name)

    def constrain(self, name: str, expr: ca.MX, lb=-np.inf, ub=np.inf, scale=1.0, times: ca.MX | None = None,
                  labels: tuple[str, ...] = (), description: str = "", relax: str = "none") -> None:
        """A named group ``lb <= expr <= ub`` (physical units), divided by ``scale`` for IPOPT.

        Parameters
        ----------
        times : casadi.MX, optional
            (1, columns) time of each column, to say where a violation is.
        labels : tuple of str
            One label per row.
        relax : {"upper", "lower", "both", "none"}
            Which bounds one unit of relaxation of the group's limit moves (for the cost of the group).
        """
        expr = ca.MX(expr) if not isinstance(expr, ca.MX) else expr
        shape = (int(expr.shape[0]), int(expr.shape[1]))
        if any(g.name == name for g in self._groups):
            raise ValueError(f"constraint group {name!r} defined twice")
        self._groups.append(_Group(name, expr, _full(lb, shape), _full(ub, shape), _full(scale, shape), times,
                                   tuple(labels) or tuple(str(i) for i in range(shape[0])), description, relax))
        self._invalidate()

    def bound(self, name: str, block: str, lb=-np.inf, ub=np.inf, rows: list[int] | None = None,
              times: ca.MX | None = None, labels: tuple[str, ...] = (), description: str = "") -> None:
        """A named group of simple bounds on rows of a decision block (IPOPT keeps them strictly).

        Reported like a constraint group; its multipliers are IPOPT's bound multipliers.
        """
        b = next(b for b in self._blocks if b.name == block)
        rows = list(range(b.shape[0])) if rows is None else list(rows)
        lo = _full(lb, (len(rows), b.shape[1]))
        hi = _full(ub, (len(rows), b.shape[1]))
        b.lb[rows] = np.maximum(b.lb[rows], lo)
        b.ub[rows] = np.minimum(b.ub[rows], hi)
        self._bounds.append((name, block, rows, times, tuple(labels) or tuple(str(r) for r in rows), description,
                             lo, hi))
        self._invalidate()

    def cost(self, name: str, expr: ca.MX, weight: float = 1.0) -> None:
        """A named scalar cost term (its weighted sum is the objective)."""
        self._costs.append((name, expr, float(weight)))
        self._invalidate()

    @property
    def group_names(self) -> tuple[str, ...]:
        """Names of the constraint groups in order."""
        return tuple(g.name for g in self._groups)

    def set_bounds(self, name: str, lb=None, ub=None) -> None:
        """Change a group's bounds (physical) without rebuilding."""
        g = next(g for g in self._groups if g.name == name)
        shape = g.lb.shape
        if lb is not None:
            g.lb = _full(lb, shape)
        if ub is not None:
            g.ub = _full(ub, shape)

    def set_variable_bounds(self, name: str, lb=None, ub=None) -> None:
        """Change a decision block's bounds (physical, broadcast to its shape) without rebuilding."""
        b = next(b for b in self._blocks if b.name == name)
        if lb is not None:
            b.lb = _full(lb, b.shape)
        if ub is not None:
            b.ub = _full(ub, b.shape)

    def block_slice(self, name: str) -> slice:
        """A decision block's entries in the stored vector w (and in lam_x)."""
        k = 0
        for b in self._blocks:
            n = b.shape[0] * b.shape[1]
            if b.name == name:
                return slice(k, k + n)
            k += n
        raise KeyError(name)

    def variable_bounds(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """A decision block's bounds (physical): copies of (lb, ub)."""
        b = next(b for b in self._blocks if b.name == name)
        return b.lb.copy(), b.ub.copy()

    def parameter_slices(self) -> dict[str, slice]:
        """Each named parameter's entries in the NLP's parameter vector."""
        out, k = {}, 0
        for name, sym, _ in self._params:
            out[name] = slice(k, k + int(sym.shape[0]))
            k += int(sym.shape[0])
        return out

    def _physical(self, items, lam_all: np.ndarray):
        """(item, its multipliers in objective units per physical unit) for groups or blocks ``items``
        and their part ``lam_all`` of a solution's scaled multipliers."""
        k = 0
        for it in items:
            n = it.lb.size
            yield it, lam_all[k:k + n].reshape(it.lb.shape, order="F") / it.scale * self.objective_scale
            k += n

    def group_multipliers(self, res: "SolveResult", name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A group's multipliers at a solution in objective units per physical unit of the constraint
        (+: the upper bound active; d J* / d bound = -multiplier), and its bounds (lb, ub)."""
        for g, lam in self._physical(self._groups, res.lam_g):
            if g.name == name:
                return lam, g.lb.copy(), g.ub.copy()
        raise KeyError(name)

    def physical_multipliers(self, res: "SolveResult") -> dict[str, np.ndarray]:
        """Every group's and decision block's multipliers at a solution in objective units per physical
        unit (``g:<group>``, ``x:<block>``): independent of the scaling, so that another NLP of the same
        structure starts from them (:meth:`multiplier_start`)."""
        out = {"g:" + g.name: lam for g, lam in self._physical(self._groups, res.lam_g)}
        out.update({"x:" + b.name: lam for b, lam in self._physical(self._blocks, res.lam_x)})
        return out

    def multiplier_start(self, multipliers: dict[str, np.ndarray]) -> "SolveResult | None":
        """A primal-dual start at the current guess with :meth:`physical_multipliers` of a solution of a
        problem of the same structure (every group and block by name and shape); None where they do not
        correspond (then start from the primal point only)."""
        lam = {}
        for items, prefix in ((self._groups, "g:"), (self._blocks, "x:")):
            parts = []
            for it in items:
                m = multipliers.get(prefix + it.name)
                if m is None or np.shape(m) != it.lb.shape:
                    return None
                parts.append((np.asarray(m) * it.scale / self.objective_scale).ravel(order="F"))
            lam[prefix] = np.concatenate(parts) if parts else np.zeros(0)
        w = self._stack("guess") / self._stack("scale")
        return SolveResult(status="stored", success=True, iterations=0, objective=float("nan"), costs={}, groups=(),
                           values=self.evaluate(w), w=w, lam_g=lam["g:"], lam_x=lam["x:"], history={}, timing={})

    def relax(self, name: str, delta: float) -> None:
        """Move the active side(s) of a group's bounds outward by ``delta`` (physical; negative tightens back).

        Constraint groups move the sides named by their ``relax`` setting; bound groups both sides.
        """
        for g in self._groups:
            if g.name == name:
                if g.relax in ("lower", "both"):
                    g.lb = g.lb - delta
                if g.relax in ("upper", "both"):
                    g.ub = g.ub + delta
                return
        for bd in self._bounds:
            if bd[0] == name:
                b = next(b for b in self._blocks if b.name == bd[1])
                rows = bd[2]
                b.lb[rows] = b.lb[rows] - delta
                b.ub[rows] = b.ub[rows] + delta
                return
        raise KeyError(name)

    def set_guess(self, name: str, value) -> None:
        """Initial guess of a block (physical units)."""
        b = next(b for b in self._blocks if b.name == name)
        b.guess = _full(value, b.shape)

    def guesses(self) -> dict[str, np.ndarray]:
        """The current guess of every block (copies, physical units; :meth:`set_guess` takes them back)."""
        return {b.name: b.guess.copy() for b in self._blocks}

    def perturb_guess(self, spread: float, seed: int) -> None:
        """Add Gaussian noise to the current guess: standard deviation ``spread`` times each variable's
        scale, drawn from a generator seeded with ``seed``, kept within the variable's bounds."""
        rng = np.random.default_rng(seed)
        for b in self._blocks:
            b.guess = np.clip(b.guess + spread * b.scale * rng.standard_normal(b.shape), b.lb, b.ub)

    def represented_warm_start(self, source: "Nlp", result: SolveResult, representative: Callable[[str], str],
                               new_groups: bool = False) -> SolveResult | None:
        """A primal-dual start for this NLP from a solution of a reduced copy of it (a mirrored problem).

        ``source`` has the same groups, blocks and columns as this NLP, but only representative
        rows: a row labelled ``l`` here is represented by the source's row ``representative(l)``
        (the left leg's rows by the right leg's). The primal point is this NLP's current guess (the
        source's solution expanded, see :func:`biped_ocp.ocp.guess.solution_guess`); each row's
        multiplier is its representative's divided by the number of rows it represents. At a
        symmetric point that is a KKT point of this NLP: with f(x) = F(E x), g = S G(E x) for the
        reduced problem and the full problem invariant under the leg swap, the full stationarity
        holds iff its symmetric part does, i.e. iff E^T (grad F + J^T lam) = 0, which the halved
        multipliers make the reduced stationarity.

        With ``new_groups``, a group of this NLP that the source lacks starts with zero multipliers
        (the source is this problem without those groups, e.g. a continuation stage without the
        ratings: at a source optimum that holds them strictly, a KKT point of this NLP).

        Returns None when the structures do not correspond (then start from the primal point only).
        """
        def spread(labels_t, labels_s, lam_s):
            # the o-th row labelled l here <- the o-th source row labelled representative(l)
            seen: dict[str, int] = {}
            rows_s: dict[str, list[int]] = {}
            for j, lab in enumerate(labels_s):
                rows_s.setdefault(lab, []).append(j)
            idx = []
            for lab in labels_t:
                o = seen[lab] = seen.get(lab, -1) + 1
                cand = rows_s.get(representative(lab), [])
                if o >= len(cand):
                    return None
                idx.append(cand[o])
            count = np.bincount(idx, minlength=len(labels_s)).astype(float)
            return lam_s[idx] / count[idx][:, None]

        def carry(items, src_items, lam_all) -> np.ndarray | None:
            # groups (lam_g) or blocks (lam_x): physical multipliers spread, then scaled for this NLP
            start, k = {}, 0
            for it in src_items:
                start[it.name] = k
                k += it.lb.size
            src = {it.name: it for it in src_items}
            out = []
            for it in items:
                its = src.get(it.name)
                if its is None and new_groups and items is self._groups:
                    out.append(np.zeros(it.lb.size))
                    continue
                if its is None or its.lb.shape[1] != it.lb.shape[1]:
                    return None
                k0 = start[it.name]
                lam = lam_all[k0:k0 + its.lb.size].reshape(its.lb.shape, order="F") / its.scale * source.objective_scale
                lam_t = spread(it.labels, its.labels, lam)
                if lam_t is None or lam_t.shape != it.lb.shape:
                    return None
                out.append((lam_t * it.scale / self.objective_scale).ravel(order="F"))
            return np.concatenate(out) if out else np.zeros(0)

        lam_g = carry(self._groups, source._groups, result.lam_g)
        lam_x = carry(self._blocks, source._blocks, result.lam_x)
        if lam_g is None or lam_x is None:
            return None
        w = self._stack("guess") / self._stack("scale")
        return replace(result, w=w, lam_g=lam_g, lam_x=lam_x, values=self.evaluate(w))

    # ------------------------------------------------------------------ vectors
    def _w(self) -> ca.MX:
        return ca.vertcat(*[ca.vec(b.sym) for b in self._blocks])

    def _stack(self, attr: str) -> np.ndarray:
        return np.concatenate([getattr(b, attr).ravel(order="F") for b in self._blocks])

    def _g_open(self) -> ca.MX:
        """The scaled constraint groups, point values as their stand-ins (see :meth:`point_function`)."""
        return ca.vertcat(*[ca.vec(g.expr / ca.DM(g.scale)) for g in self._groups])

    def _g(self) -> ca.MX:
        """The scaled constraint groups as functions of the variables and parameters."""
        return self._closed([self._g_open()])[0]

    def _gbounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb = np.concatenate([(g.lb / g.scale).ravel(order="F") for g in self._groups]) if self._groups else np.zeros(0)
        ub = np.concatenate([(g.ub / g.scale).ravel(order="F") for g in self._groups]) if self._groups else np.zeros(0)
        return lb, ub

    def _p(self) -> ca.MX:
        return ca.vertcat(*[s for _, s, _ in self._params]) if self._params else ca.MX(0, 1)

    def _pval(self) -> np.ndarray:
        return np.concatenate([v for *_, v in self._params]) if self._params else np.zeros(0)

    def _objective_open(self) -> ca.MX:
        return sum((w * e for _, e, w in self._costs), ca.MX(0))

    def objective_expr(self) -> ca.MX:
        """Weighted sum of the cost terms (physical)."""
        return self._closed([self._objective_open()])[0]

    # ------------------------------------------------------------------ solving
    def build(self, options: dict | None = None, iteration_log: bool = False) -> ca.Function:
        """Create (once per structure and options) the IPOPT solver.

        The NLP's functions are expanded once and their derivatives (gradient, constraint Jacobian,
        exact Hessian of the Lagrangian) generated by the first solver built; every further solver of
        this structure (other IPOPT options: a warm start's, another tolerance) is handed those same
        Functions, so it costs no new derivative generation (measured on ocp_running, 80 intervals:
        15.3 s for the first solver, 2.1 s for the next) and shares their memory. Solvers are kept
        per options, at most :attr:`max_solvers` (the oldest dropped first).

        ``iteration_log``: IPOPT also writes its iteration table to a file of its own (read by
        :func:`last_iteration` for the progress lines of a long solve; removed with the solver).

        The option ``point_derivatives`` (ours, not IPOPT's; default False): with point functions
        declared, the exact Hessian of the Lagrangian and, where the groups weight the point values
        by constants, the constraint Jacobian are assembled from compiled per-point derivatives
        (:meth:`_point_hessian`, :meth:`_point_jacobian`); :attr:`point_derivatives_used` is then
        ``"yes"`` or the reason it could not be done (CasADi's derivatives of the expanded NLP are
        used instead).
        """
        opts = {"ipopt.linear_solver": "mumps", "ipopt.hessian_approximation": "exact", "ipopt.print_level": 0,
                "print_time": False, "ipopt.sb": "yes", "record_time": True, "expand": True}
        opts.update(options or {})
        key = repr(sorted(opts.items(), key=lambda kv: kv[0])) + ("|iteration log" if iteration_log else "")
        if key in self._solvers:
            self._solver = self._solvers[key]
            self._solver_log = self._logs.get(key)
            return self._solver
        start = _time.perf_counter()
        # expand: the MX graph (mapped residual calls) becomes one SX graph before the derivatives
        # are taken; the exact Hessian is then 20x cheaper per evaluation than through MX's map
        # (0.022 s vs 0.48 s at 40 intervals of ocp_hopping), at the price of a longer set-up
        expand = bool(opts.pop("expand"))
        structured = bool(opts.pop("point_derivatives", False))
        if self._oracle is None or self._oracle[0] != (expand, structured):
            w, p = self._w(), self._p()
            fg = ca.Function("nlp", [w, p], self._closed([self._objective_open() / self.objective_scale, self._g_open()]),
                             ["x", "p"], ["f", "g"])
            self._oracle = ((expand, structured), fg.expand() if expand else fg)
            self._derivatives = {}
            self.point_derivatives_used = None
            if structured and self._points:
                hess, why = self._point_hessian()
                self.point_derivatives_used = why if hess is None else "yes"
                if hess is not None:
                    self._derivatives["hess_lag"] = (hess, True)
                    jac = self._point_jacobian()
                    if jac is not None:
                        self._derivatives["jac_g"] = (jac, False)
        approx = opts.get("ipopt.hessian_approximation", "exact")
        given = {opt: f for opt, (f, hess) in self._derivatives.items() if approx == "exact" or not hess}
        while len(self._solvers) >= self.max_solvers:
            self._drop(next(iter(self._solvers)))
        log = {}
        if iteration_log:
            self._logs[key] = path = _new_iteration_log()
            log = {"ipopt.output_file": str(path), "ipopt.file_print_level": 5}
        solver = ca.nlpsol("ocp", "ipopt", self._oracle[1], {**opts, **given, **log})
        for opt, name in (("grad_f", "nlp_grad_f"), ("jac_g", "nlp_jac_g"), ("hess_lag", "nlp_hess_l")):
            if opt not in self._derivatives and solver.has_function(name):
                self._derivatives[opt] = (solver.get_function(name), opt == "hess_lag")
        self._solvers[key] = self._solver = solver
        self._solver_log = self._logs.get(key)
        if self._eval is None:
            w, p = self._w(), self._p()
            self._eval = ca.Function("nlp_eval", [w, p], self._closed(
                [self._g_open(), *[e for _, e, _ in self._costs],
                 *[g.times if g.times is not None else ca.MX(1, 0) for g in self._groups],
                 *[bd[3] if bd[3] is not None else ca.MX(1, 0) for bd in self._bounds]]))
        self.setup_time += _time.perf_counter() - start  # every solver built so far
        return self._solver

    def _input_matrices(self) -> dict:
        """Per point function, the CSR matrix A with vec(z) = A w + c (None: z not affine in w); built
        once per structure, for the per-point Hessian and Jacobian alike."""
        if self._inputs is None:
            w = self._w()
            self._inputs = {pf.name: _input_matrix(pf, w) for pf in self._points}
        return self._inputs

    def _point_hessian(self) -> tuple[ca.Function | None, str]:
        """The exact Hessian of the Lagrangian assembled from one compiled per-point Hessian per point
        function; (None, why) when the NLP does not have the structure it needs.

        Write the Lagrangian as L0(w, Y) with Y = F(z) at the points, z_k = A_k w + c_k. When L0 is
        affine in Y with coefficients mu = dL0/dY that depend on neither w nor Y (every use of a
        point value is a weighted sum of it, the weights being constants, parameters or
        multipliers), the Hessian is

            d2L/dw2 = d2L0/dw2 (Y held) + sum_k A_k^T (sum_i mu_ik d2F_i/dz2 (z_k)) A_k.

        The first term is the SX Hessian of the small remainder; the second one compiled function
        of (z, mu, p) mapped over the points and scattered into the global pattern by a constant
        sparse matrix. It equals CasADi's Hessian of the expanded NLP to rounding (tests/test_ocp_core.py),
        and replaces its evaluation (38 ms per iteration at 160 intervals of ocp_hopping, mirrored,
        an SX function of 7.8 M instructions) and generation (most of the set-up).
        """
        from biped_ocp.pipeline.compiled import compiled_function

        w, p = self._w(), self._p()
        nw = int(w.shape[0])
        g = self._g_open()
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", int(g.shape[0]))
        lag = lam_f * self._objective_open() / self.objective_scale + ca.dot(lam_g, g)
        syms = [pf.sym for pf in self._points]
        zeros = [ca.MX.zeros(*pf.sym.shape) for pf in self._points]
        ins = [w, p, lam_f, lam_g, *syms]
        mus = ca.Function("point_multipliers", ins, [ca.reshape(ca.jacobian(lag, ca.vec(pf.sym)), *pf.sym.shape)
                                                     for pf in self._points]).expand()
        for k, pf in enumerate(self._points):
            if any(mus.sparsity_jac(i, k).nnz() for i in (0, *range(4, 4 + len(syms)))):
                return None, (f"the NLP is not affine in the values of {pf.name!r} with constant weights "
                              "(e.g. an RMS group divides by the cycle time)")
            if ca.Function("p_of_w", [w, p], [pf.p]).sparsity_jac(0, 0).nnz():
                return None, f"the parameters of {pf.name!r} depend on the decision variables (co-design)"
        rest = ca.Function("lagrangian_rest", ins, [lag]).expand()
        ws, ps = ca.SX.sym("w", nw), ca.SX.sym("p", int(p.shape[0]))
        lfs, lgs = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", int(g.shape[0]))
        lsx = rest(ws, ps, lfs, lgs, *[ca.SX.zeros(*pf.sym.shape) for pf in self._points])
        rest_h = ca.Function("hessian_rest", [ws, ps, lfs, lgs], [ca.triu(ca.hessian(lsx, ws)[0])])
        mu_val = mus(w, p, lam_f, lam_g, *zeros)
        mu_val = mu_val if isinstance(mu_val, (list, tuple)) else [mu_val]
        total = rest_h(w, p, lam_f, lam_g)
        for pf, mu in zip(self._points, mu_val):
            nz, m = int(pf.z.shape[0]), int(pf.z.shape[1])
            amat = self._input_matrices()[pf.name]
            if amat is None:
                return None, f"the inputs of {pf.name!r} are not affine in the decision variables"
            zs, ms = ca.SX.sym("z", nz), ca.SX.sym("mu", int(pf.sym.shape[0]))
            pps = ca.SX.sym("p", int(pf.p.shape[0]))
            hz = ca.triu(ca.hessian(ca.dot(ms, pf.fun(zs, pps)), zs)[0])
            li, lj = hz.sparsity().get_triplet()
            hfun = compiled_function(ca.Function(f"{pf.name}_point_hessian", [zs, ms, pps],
                                                 [ca.vertcat(*hz.nonzeros())]), self._build_cache)
            smat, sp_glob = _scatter(amat, np.asarray(li), np.asarray(lj), nz, m, nw)
            sdm = ca.DM(ca.Sparsity(smat.shape[0], smat.shape[1], smat.indptr.tolist(), smat.indices.tolist()),
                        smat.data)
            values = hfun.map(m)(pf.z, mu, pf.p)
            total = total + ca.MX(sp_glob, ca.mtimes(sdm, ca.vec(values)))
        hess = ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [total], ["x", "p", "lam_f", "lam_g"],
                           ["triu_hess_gamma_x_x"])
        return hess, "yes"

    def _point_jacobian(self) -> ca.Function | None:
        """The constraint Jacobian assembled from compiled per-point Jacobians (None: the groups weight
        the point values by parameters, or the point functions' parameters depend on the decision
        variables; then CasADi's Jacobian of the expanded NLP is used).

        With g = G(w, Y) = G0(w) + C vec(Y) and C constant (checked), dg/dw = dG0/dw (Y held, the SX
        Jacobian of the remainder) + C blockdiag(dF/dz (z_k)) A: one compiled Jacobian of each point
        function mapped over the points, scattered by a constant sparse matrix (C and A folded in).
        """
        from scipy import sparse

        from biped_ocp.pipeline.compiled import compiled_function

        w, p = self._w(), self._p()
        nw = int(w.shape[0])
        g = self._g_open()
        ng = int(g.shape[0])
        syms = [pf.sym for pf in self._points]
        ins = [w, p, *syms]
        cfun = ca.Function("point_weights", ins, [ca.jacobian(g, ca.vec(pf.sym)) for pf in self._points]).expand()
        if any(cfun.sparsity_jac(i, k).nnz() for k in range(len(syms)) for i in range(len(ins))):
            return None
        if any(ca.Function("p_of_w", [w, p], [pf.p]).sparsity_jac(0, 0).nnz() for pf in self._points):
            return None  # parameters that depend on the variables (co-design): their derivative is not assembled
        zero_in = [np.zeros(nw), self._pval(), *[np.zeros(pf.sym.shape) for pf in self._points]]
        cmats = cfun(*zero_in)
        cmats = cmats if isinstance(cmats, (list, tuple)) else [cmats]
        rest = ca.Function("constraints_rest", ins, [g]).expand()
        ws, ps = ca.SX.sym("w", nw), ca.SX.sym("p", int(p.shape[0]))
        gsx = rest(ws, ps, *[ca.SX.zeros(*pf.sym.shape) for pf in self._points])
        total = ca.Function("jacobian_rest", [ws, ps], [ca.jacobian(gsx, ws)])(w, p)
        for pf, cm in zip(self._points, cmats):
            nz, m = int(pf.z.shape[0]), int(pf.z.shape[1])
            amat = self._input_matrices()[pf.name]  # affine (checked by _point_hessian, which runs first)
            ci, cj = cm.sparsity().get_triplet()
            cmat = sparse.csc_matrix((np.array(cm.nonzeros()), (ci, cj)), shape=(ng, int(pf.sym.numel())))
            cmat.eliminate_zeros()
            zs, pps = ca.SX.sym("z", nz), ca.SX.sym("p", int(pf.p.shape[0]))
            jz = ca.jacobian(pf.fun(zs, pps), zs)
            li, la = jz.sparsity().get_triplet()  # (row of F, entry of z)
            jfun = compiled_function(ca.Function(f"{pf.name}_point_jacobian", [zs, pps], [ca.vertcat(*jz.nonzeros())]),
                                     self._build_cache)
            rows_f = int(pf.sym.shape[0])
            smat, sp_glob = _jacobian_scatter(cmat, amat, np.asarray(li), np.asarray(la), rows_f, nz, m, ng, nw)
            sdm = ca.DM(ca.Sparsity(smat.shape[0], smat.shape[1], smat.indptr.tolist(), smat.indices.tolist()),
                        smat.data)
            values = jfun.map(m)(pf.z, pf.p)
            total = total + ca.MX(sp_glob, ca.mtimes(sdm, ca.vec(values)))
        # the values too, from the compiled point functions (IPOPT takes g from the oracle; CasADi's
        # signature of nlp_jac_g has it)
        compiled = [compiled_function(pf.fun, self._build_cache).map(int(pf.z.shape[1]))(pf.z, pf.p)
                    for pf in self._points]
        g_closed = ca.substitute([g], syms, compiled)[0]
        return ca.Function("nlp_jac_g", [w, p], [g_closed, total], ["x", "p"], ["g", "jac_g_x"])

    def detach_logs(self) -> None:
        """In a forked worker: forget the solvers that write an iteration log (their files are the
        parent's, and another worker may write them too); a later solve builds its own, from the
        same derivative Functions. The parent's files stay."""
        for key in list(self._logs):
            self._solvers.pop(key, None)
            self._logs.pop(key)
        self._solver = None
        self._solver_log = None

    def release(self) -> None:
        """Drop the built solvers and the derivative Functions; the next solve builds them again."""
        self._invalidate()

    def _drop(self, key: str) -> None:
        self._solvers.pop(key)
        path = self._logs.pop(key, None)
        if path is not None:
            path.unlink(missing_ok=True)

    def _invalidate(self) -> None:
        """Drop everything built from the structure (solvers, their logs, the oracle, derivatives)."""
        for key in list(self._solvers):
            self._drop(key)
        self._solver_log = None
        self._solver = None
        self._oracle = None
        self._derivatives = {}
        self._eval = None
        self._inputs = None

    def solve(self, options: dict | None = None, warm: SolveResult | None = None,
              warm_multipliers: dict | None = None) -> SolveResult:
        """Solve with IPOPT (MUMPS, exact Hessian); ``warm`` starts from a previous result.

        Parameters
        ----------
        options : dict, optional
            nlpsol options (``ipopt.*``).
        warm : SolveResult, optional
            Start from its primal point and pass its multipliers (``lam_g0``, ``lam_x0``).
        warm_multipliers : dict, optional
            IPOPT options that make it use those multipliers (IPOPT ignores them unless
            ``warm_start_init_point`` is ``yes``), e.g. :data:`WARM_START_OPTIONS` with a small
            ``mu_init``; applied only when ``warm`` is given (a solver of these options is built
            beside the cold one, from the same derivative Functions: see :meth:`build`).
        """
        if warm is not None and warm_multipliers:
            options = {**(options or {}), **warm_multipliers}
        solver = self.build(options, iteration_log=progress.mode() != "off")
        log = self._solver_log
        lbx = self._stack("lb") / self._stack("scale")
        ubx = self._stack("ub") / self._stack("scale")
        x0 = self._stack("guess") / self._stack("scale") if warm is None else warm.w
        lbg, ubg = self._gbounds()
        kw = {"x0": x0, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "p": self._pval()}
        if warm is not None:
            kw.update(lam_g0=warm.lam_g, lam_x0=warm.lam_x)
        start = _time.perf_counter()
        stopped = None
        with progress.heartbeat("IPOPT", lambda: last_iteration(log) if log is not None else None, HEARTBEAT_S):
            try:  # in a child process ended after the wall-time limit (IPOPT checks it between iterations only)
                sol, st = bounded_call(lambda: _call(solver, kw), (options or {}).get("ipopt.max_wall_time"))
            except (WallTimeStop, ChildEnded) as exc:
                stopped = exc
                sol, st = self._unsolved(kw, exc, log)
        wall = _time.perf_counter() - start
        if Interrupted.last_signal is not None and st.get("return_status") in (
                "User_Requested_Stop", "NonIpopt_Exception_Thrown"):  # CasADi swallowed the CLI's signal
            raise Interrupted(Interrupted.last_signal)
        res = self._result({k: ca.DM(v) for k, v in sol.items()}, st, wall)
        if isinstance(stopped, WallTimeStop):
            res = replace(res, timing={**res.timing, BACKSTOP_TIMING: stopped.waited_s})
        return res

    def _unsolved(self, kw: dict, exc: Exception, log: Path | None) -> tuple[dict, dict]:
        """The answer and statistics of a solve whose process was ended (:mod:`biped_ocp.ocp.backstop`):
        its start point, no multipliers, the iterations IPOPT's output file shows."""
        status = WALL_TIME_STATUS if isinstance(exc, WallTimeStop) else PROCESS_ENDED_STATUS
        sol = {"x": np.asarray(kw["x0"], dtype=float), "lam_g": np.zeros(len(kw["lbg"])),
               "lam_x": np.zeros(len(kw["lbx"])), "f": np.full((1, 1), np.nan)}
        return sol, {"return_status": status, "success": False, "iter_count": _iterations_in(log)}

    def evaluate(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """Decision blocks (physical) of a stored vector ``w``."""
        out, k = {}, 0
        for b in self._blocks:
            n = b.shape[0] * b.shape[1]
            out[b.name] = (w[k:k + n].reshape(b.shape, order="F") * b.scale)
            k += n
        return out

    def function(self, name: str, exprs: list[ca.MX]) -> ca.Function:
        """A Function of (stored w, parameters) -> ``exprs`` (to evaluate any expression at a solution)."""
        return ca.Function(name, [self._w(), self._p()], self._closed(exprs))

    @property
    def parameter_values(self) -> np.ndarray:
        """Current parameter vector (every parameter, stacked in the order they were added)."""
        return self._pval()

    def parameter_value(self, name: str) -> np.ndarray:
        """The current value of one parameter (a copy)."""
        return next(v for n, _, v in self._params if n == name).copy()

    def parameter_vector(self, **values) -> np.ndarray:
        """The stacked parameter vector with the named parameters replaced by ``values``."""
        return np.concatenate([np.asarray(values.get(n, v), dtype=float).reshape(sym.shape[0])
                               for n, sym, v in self._params]) if self._params else np.zeros(0)

    def _result(self, sol: dict, st: dict, wall: float) -> SolveResult:
        w = sol["x"].full().ravel()
        lam_g = sol["lam_g"].full().ravel()
        lam_x = sol["lam_x"].full().ravel()
        outs = self._eval(w, self._pval())
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        g_all = outs[0].full().ravel()
        nc = len(self._costs)
        costs = {name: weight * float(outs[1 + i]) for i, (name, _, weight) in enumerate(self._costs)}
        times = outs[1 + nc:]
        lbg, ubg = self._gbounds()
        reports = []
        k = 0
        lam_scale_f = self.objective_scale
        biggest = max(1e-300, float(np.max(np.abs(lam_g))) if lam_g.size else 0.0)
        for gi, g in enumerate(self._groups):
            rows, cols = g.lb.shape
            n = rows * cols
            gs = g_all[k:k + n].reshape((rows, cols), order="F") * g.scale
            viol = np.maximum(np.maximum(g.lb - gs, gs - g.ub), 0.0)
            viol[~np.isfinite(viol)] = 0.0
            lam = lam_g[k:k + n].reshape((rows, cols), order="F") / g.scale * lam_scale_f
            t = times[gi].full().ravel() if times[gi] is not None and times[gi].numel() else None
            k += n

            def where(idx: tuple[int, int], g=g, t=t) -> str:
                lab = g.labels[idx[0]] if idx[0] < len(g.labels) else str(idx[0])
                return f"{lab} at t = {t[idx[1]]:.4f} s" if t is not None and idx[1] < len(t) else lab

            iv = np.unravel_index(int(np.argmax(viol)), viol.shape)
            il = np.unravel_index(int(np.argmax(np.abs(lam))), lam.shape)
            active = int(np.sum(np.abs(lam_g[k - n:k]) > 1e-6 * biggest))
            reports.append(GroupReport(name=g.name, description=g.description, size=n,
                                       max_violation=float(viol.max()) if n else 0.0,
                                       where=where(iv) if n else "", active=active,
                                       multiplier_sum=float(np.abs(lam).sum()),
                                       multiplier_max=float(np.abs(lam).max()) if n else 0.0,
                                       where_active=where(il) if n else ""))
        values = self.evaluate(w)
        btimes = times[len(self._groups):]
        for bi, (name, block, rows, _bt, labels, description, lo, hi) in enumerate(self._bounds):
            b = next(b for b in self._blocks if b.name == block)
            lam_all = lam_x[self.block_slice(block)].reshape(b.shape, order="F")
            lam = lam_all[rows] / b.scale[rows] * lam_scale_f
            val = values[block][rows]
            viol = np.maximum(np.maximum(lo - val, val - hi), 0.0)
            viol[~np.isfinite(viol)] = 0.0
            t = btimes[bi].full().ravel() if btimes[bi] is not None and btimes[bi].numel() else None

            def bwhere(idx, labels=labels, t=t) -> str:
                lab = labels[idx[0]]
                return f"{lab} at t = {t[idx[1]]:.4f} s" if t is not None and idx[1] < len(t) else lab

            iv = np.unravel_index(int(np.argmax(viol)), viol.shape)
            il = np.unravel_index(int(np.argmax(np.abs(lam))), lam.shape)
            reports.append(GroupReport(name=name, description=description + " (variable bounds)", size=int(lam.size),
                                       max_violation=float(viol.max()), where=bwhere(iv),
                                       active=int(np.sum(np.abs(lam) > 1e-6 * max(biggest, float(np.abs(lam).max()))
                                                         )) if np.abs(lam).max() > 0 else 0,
                                       multiplier_sum=float(np.abs(lam).sum()), multiplier_max=float(np.abs(lam).max()),
                                       where_active=bwhere(il)))
        it = st.get("iterations", {}) or {}
        history = {key: list(map(float, it.get(key, []))) for key in ("obj", "inf_pr", "inf_du")}
        if history["obj"]:
            history["obj"] = [v * self.objective_scale for v in history["obj"]]
        timing = {"solve": wall, "setup": self.setup_time}
        timing.update({key: float(v) for key, v in st.items() if key.startswith("t_wall_")})
        timing.update({key.replace("n_call_", "calls_"): float(v) for key, v in st.items() if key.startswith("n_call_")})
        status = str(st.get("return_status", "unknown"))
        return SolveResult(status=status, success=bool(st.get("success", False)),
                           iterations=int(st.get("iter_count", -1)),
                           objective=float(sol["f"]) * self.objective_scale, costs=costs, groups=tuple(reports),
                           values=values, w=w, lam_g=lam_g, lam_x=lam_x, history=history, timing=timing)



def _input_matrix(pf: _PointFunction, w: ca.MX):
    """A (nz M, nw) CSR with vec(z) = A w + c for a point function's inputs z; None if z is not affine in w."""
    from scipy import sparse

    jac = ca.Function("z_jacobian", [w], [ca.jacobian(ca.vec(pf.z), w)])
    if jac.sparsity_jac(0, 0).nnz():
        return None
    a = jac(np.zeros(int(w.shape[0])))
    ai, aj = a.sparsity().get_triplet()
    amat = sparse.csr_matrix((np.array(a.nonzeros()), (ai, aj)), shape=(int(pf.z.numel()), int(w.shape[0])))
    amat.eliminate_zeros()  # a structural entry of value 0 (a product with a dense constant) is no dependence
    return amat


def _entry_pairs(ip_a: np.ndarray, rows_a: np.ndarray, ip_b: np.ndarray, rows_b: np.ndarray):
    """Every pair of stored entries (s of row ``rows_a[q]``, t of row ``rows_b[q]``) of two compressed
    matrices (index pointers ``ip_a``, ``ip_b``), for every q at once: (q, s, t) as arrays."""
    na, nb = ip_a[rows_a + 1] - ip_a[rows_a], ip_b[rows_b + 1] - ip_b[rows_b]
    count = na * nb
    q = np.repeat(np.arange(len(rows_a)), count)
    offs = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    return q, ip_a[rows_a[q]] + offs // nb[q], ip_b[rows_b[q]] + offs % nb[q]


def _pattern_scatter(rows: np.ndarray, cols: np.ndarray, coef: np.ndarray, src: np.ndarray, shape: tuple[int, int],
                     sources: int):
    """S (nonzeros x sources) with ``nonzeros = S @ source values`` for contributions ``coef * value[src]`` to
    entries (rows, cols) of a ``shape`` matrix, and that matrix's pattern (CasADi's column-major nonzero order)."""
    from scipy import sparse

    keys, rank = np.unique(cols.astype(np.int64) * shape[0] + rows, return_inverse=True)
    smat = sparse.csc_matrix((coef, (rank, src)), shape=(len(keys), sources))
    smat.sum_duplicates()
    return smat, ca.Sparsity.triplet(*shape, (keys % shape[0]).tolist(), (keys // shape[0]).tolist())


def _scatter(amat, li: np.ndarray, lj: np.ndarray, nz: int, m: int, nw: int):
    """The constant matrix S and the pattern of ``sum_k A_k^T H_k A_k`` (upper triangle) from the local
    upper-triangle entries (li, lj) of every point's H_k: ``nonzeros = S @ vec(H values, one column per
    point)``; ``amat`` (nz m, nw) CSR stacks the A_k. Each local entry (a, b) adds
    H_ab (A_a^T A_b + A_b^T A_a) for a < b and H_aa A_a^T A_a for a = b (its upper triangle once)."""
    nl = len(li)
    ra = np.repeat(np.arange(m) * nz, nl) + np.tile(li, m)
    rb = np.repeat(np.arange(m) * nz, nl) + np.tile(lj, m)
    diag = np.tile(li == lj, m)
    ix, dv = amat.indices, amat.data
    rep, sidx, tidx = _entry_pairs(amat.indptr, ra, amat.indptr, rb)
    keep = ~diag[rep] | (tidx >= sidx)
    rep, sidx, tidx = rep[keep], sidx[keep], tidx[keep]
    i, j = ix[sidx], ix[tidx]
    coef = dv[sidx] * dv[tidx] * np.where(~diag[rep] & (i == j), 2.0, 1.0)
    return _pattern_scatter(np.minimum(i, j), np.maximum(i, j), coef, rep, (nw, nw), m * nl)


def _jacobian_scatter(cmat, amat, li: np.ndarray, la: np.ndarray, rows_f: int, nz: int, m: int, ng: int, nw: int):
    """S and the pattern of ``C blockdiag(J_k) A`` from the local Jacobian entries (li, la) (row of F, entry of
    z) of every point: ``nonzeros = S @ vec(J values, one column per point)``; ``cmat`` (ng, rows_f m) CSC,
    ``amat`` (nz m, nw) CSR."""
    nl = len(li)
    yc = np.repeat(np.arange(m) * rows_f, nl) + np.tile(li, m)  # column of C (the value's entry of vec Y)
    zr = np.repeat(np.arange(m) * nz, nl) + np.tile(la, m)  # row of A (the entry of vec z)
    rep, cidx, aidx = _entry_pairs(cmat.indptr, yc, amat.indptr, zr)
    return _pattern_scatter(cmat.indices[cidx], amat.indices[aidx], cmat.data[cidx] * amat.data[aidx], rep,
                            (ng, nw), m * nl)


def _soft_bounds(e: Nlp, nlp: Nlp) -> list[_Group]:
    """Each bound group of ``nlp`` as a constraint group on its rows, its bounds taken off ``e``'s blocks
    (where the group set them: a variable's own tighter bound stays)."""
    out = []
    for name, block, rows, _times, labels, description, lo, hi in nlp._bounds:
        b = next(b for b in e._blocks if b.name == block)
        sub_lb, sub_ub = b.lb[rows], b.ub[rows]
        sub_lb[sub_lb == lo] = -np.inf
        sub_ub[sub_ub == hi] = np.inf
        b.lb[rows], b.ub[rows] = sub_lb, sub_ub
        expr = b.sym[rows, :] * ca.DM(b.scale[rows])
        taken = name in nlp.group_names
        out.append(_Group(f"{name}_bound" if taken else name, expr, lo, hi, b.scale[rows], None, labels,
                          description + " (variable bounds)", "both"))
    return out


def elastic_copy(nlp: Nlp, penalty: float, start: SolveResult | None = None) -> tuple[Nlp, dict[str, str]]:
    """The elastic form of ``nlp``: every inequality group and every bound group gets one slack s >= 0 (in
    the group's scaled unit), ``lb - s <= g <= ub + s``, and the objective ``penalty * sum(s)``; equality
    groups stay hard. A bound group (a voltage limit, the joint ranges) becomes a constraint group on its
    rows, so that a bound no point can keep is named too.

    Returns the new Nlp and, per softened group, the name of its slack block.
    """
    e = Nlp()
    e._blocks = [_Block(b.name, b.sym, b.shape, b.lb.copy(), b.ub.copy(), b.scale,
                        (start.values[b.name] if start is not None else b.guess)) for b in nlp._blocks]
    e._params = list(nlp._params)
    e._points = list(nlp._points)
    e._costs = list(nlp._costs)
    e.objective_scale = nlp.objective_scale
    slacks = {}
    reported = {g.name: g for g in start.groups} if start is not None else {}
    for g in [*nlp._groups, *_soft_bounds(e, nlp)]:
        equality = np.all(g.lb == g.ub)
        if equality:
            e._groups.append(g)
            continue
        viol = 0.0
        if g.name in reported:
            viol = float(reported[g.name].max_violation / np.max(g.scale))
        s = e.variable(f"slack_{g.name}", (1, 1), lb=0.0, guess=viol)
        slacks[g.name] = f"slack_{g.name}"
        parts, lbs, ubs, scs = [], [], [], []
        if np.any(np.isfinite(g.lb)):
            parts.append(g.expr + s * ca.DM(g.scale))
            lbs.append(g.lb)
            ubs.append(np.full(g.lb.shape, np.inf))
            scs.append(g.scale)
        if np.any(np.isfinite(g.ub)):
            parts.append(g.expr - s * ca.DM(g.scale))
            lbs.append(np.full(g.ub.shape, -np.inf))
            ubs.append(g.ub)
            scs.append(g.scale)
        e.constrain(g.name, ca.vertcat(*parts), lb=np.vstack(lbs), ub=np.vstack(ubs), scale=np.vstack(scs),
                    labels=g.labels * len(parts), description=g.description + " (elastic)")
        e.cost(f"penalty_{g.name}", s, penalty)
    return e, slacks
