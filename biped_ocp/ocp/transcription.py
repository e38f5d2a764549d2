"""Direct-collocation transcriptions of an implicit DAE ``r(x, xdot, u, p) = 0``.

A transcription turns the decision variables of N intervals (state columns, control columns and,
where the scheme needs them, derivative columns) into

- the *evaluation points*: states, state derivatives, controls, times and quadrature weights at
  the points where the residual is enforced and path constraints and integral costs are taken;
- the *defects*: the collocation equations, as named blocks of MX columns.

The residual is evaluated at all points at once with ``Function.map`` (one call node in the MX
graph, no Python loop over nodes). Interval lengths ``h`` are an MX row, so free phase durations
and non-uniform meshes need nothing special.

Schemes
-------
:class:`RadauCollocation`
    Radau IIA of ``degree`` stages per interval (order 2 degree - 1 at the interval ends,
    L-stable: the natural fit for the stiff motor/contact dynamics). Piecewise-constant controls.
:class:`HermiteSimpson`
    Separated Hermite-Simpson (order 4 at the nodes): states and derivatives at nodes and
    midpoints, Simpson quadrature, Hermite midpoint interpolation. Controls at nodes and
    midpoints, piecewise linear.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Points:
    """Quantities at the evaluation points of a discretization (M points).

    Attributes
    ----------
    x, xdot, u : casadi.MX
        (nx, M), (nx, M), (nu, M).
    t : casadi.MX
        (1, M) times [s] from the start of the mesh.
    w : casadi.MX
        (1, M) quadrature weights [s]: ``sum(w * g)`` integrates g over the mesh.
    interval : ndarray of int
        (M,) interval of each point.
    y, h : casadi.MX
        (nx, M) and (1, M) with ``xdot = y / h``, both linear in the decision variables (Radau:
        the collocation polynomial's derivative in the interval's unit time and the interval
        length; Hermite-Simpson: the derivative variables and ones), for functions of the points
        that need their inputs affine in the variables (:meth:`biped_ocp.ocp.nlp.Nlp.point_function`).
    """

    x: ca.MX
    xdot: ca.MX
    u: ca.MX
    t: ca.MX
    w: ca.MX
    interval: np.ndarray
    y: ca.MX
    h: ca.MX

    @property
    def count(self) -> int:
        """Number of points M."""
        return int(self.x.shape[1])


@dataclass(frozen=True)
class Discretized:
    """Result of :meth:`Transcription.discretize`.

    Attributes
    ----------
    points : Points
        Evaluation points (residual, path constraints, integral costs).
    defects : dict of str -> casadi.MX
        Collocation equations (= 0), each (nx or nr, columns).
    node_x : casadi.MX
        (nx, N + 1) states at the interval boundaries.
    node_t : casadi.MX
        (1, N + 1) boundary times [s].
    """

    points: Points
    defects: dict[str, ca.MX]
    node_x: ca.MX
    node_t: ca.MX


def _node_times(h: ca.MX) -> ca.MX:
    """(1, N + 1) cumulative times of interval lengths ``h`` (1, N)."""
    n = int(h.shape[1])
    upper = np.triu(np.ones((n, n + 1)), 1)  # t_j = sum_{k < j} h_k
    return h @ ca.DM(upper)


@dataclass(frozen=True)
class RadauCollocation:
    """Radau IIA collocation with ``degree`` stages per interval.

    State columns: ``N * degree + 1`` (the initial node, then the stages of each interval, the
    last stage being the interval's end). Control columns: ``N`` (one per interval).

    Parameters
    ----------
    degree : int
        Stages per interval (1 = implicit Euler).
    """

    degree: int = 3
    name: str = field(default="radau", init=False)

    def __post_init__(self) -> None:
        if self.degree < 1:
            raise ValueError(f"Radau degree must be >= 1, got {self.degree}")

    @property
    def label(self) -> str:
        """The scheme in words, e.g. ``Radau IIA degree 3``."""
        return f"Radau IIA degree {self.degree}"

    @property
    def tau(self) -> np.ndarray:
        """Collocation points in (0, 1] (the last is 1)."""
        return np.array(ca.collocation_points(self.degree, "radau"))

    def _matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """D (d+1, d): derivative of the interpolant at the stages; b (d,): quadrature weights."""
        d = self.degree
        nodes = np.concatenate([[0.0], self.tau])
        deriv = np.zeros((d + 1, d))
        for i in range(d + 1):
            others = np.delete(nodes, i)
            basis = np.poly1d(others, r=True) / np.prod(nodes[i] - others)
            deriv[i] = np.polyder(basis)(nodes[1:])
        quad = np.zeros(d)
        for j in range(d):  # weights of the stage values (Radau IIA: b_j = a_{d j})
            others = np.delete(nodes[1:], j)
            basis = np.poly1d(others, r=True) / np.prod(nodes[1 + j] - others)
            quad[j] = np.polyint(basis)(1.0)
        return deriv, quad

    @property
    def key(self) -> str:
        """A short identity of the scheme (its degree included), e.g. ``radau3``."""
        return f"radau{self.degree}"

    def control_times_expr(self, node_t: ca.MX) -> ca.MX:
        """(1, control columns) times of the control columns from the symbolic node times (interval starts)."""
        return node_t[:, :-1]

    def path_state_times(self, disc: Discretized) -> ca.MX:
        """Times of the state columns a path bound on the states covers (the initial node and every stage)."""
        return ca.horzcat(disc.node_t[:, :1], disc.points.t)

    def point_controls(self, u_cols: np.ndarray, interval: np.ndarray) -> np.ndarray:
        """Controls at the points (rows in time) from the control columns (rows in time): the interval's."""
        return u_cols[interval]

    def node_controls(self, u_cols: np.ndarray) -> np.ndarray:
        """Controls at the nodes (rows in time): each interval's at its start, the first again at the end."""
        return np.vstack([u_cols, u_cols[:1]])

    def interval_controls(self, node_u: np.ndarray) -> np.ndarray:
        """The piecewise-constant input of a re-simulation per interval from :meth:`node_controls`."""
        return node_u[:-1]

    def point_times(self, node_t: np.ndarray) -> np.ndarray:
        """Times of the evaluation points (the stages of every interval) for numeric node times."""
        return self.state_times(node_t)[1:]

    def resample_controls(self, t_src: np.ndarray, u_src: np.ndarray, t_new: np.ndarray, span: float) -> np.ndarray:
        """This scheme's controls (rows per input, columns at ``t_src``) read at times ``t_new``: the value held
        over the interval that contains each time (``span``: the horizon's length [s], for the rounding)."""
        slack = 1e-9 * max(span, 1e-12)  # rounding of rebuilt node times
        idx = np.clip(np.searchsorted(t_src, t_new + slack, side="right") - 1, 0, u_src.shape[1] - 1)
        return u_src[:, idx]

    def state_columns(self, n: int) -> int:
        """Number of state columns for ``n`` intervals."""
        return n * self.degree + 1

    def control_columns(self, n: int) -> int:
        """Number of control columns for ``n`` intervals."""
        return n

    def node_columns(self, n: int) -> np.ndarray:
        """State columns at the interval boundaries."""
        return np.arange(n + 1) * self.degree

    def extra_variables(self, nx: int, n: int) -> dict[str, tuple[int, int]]:
        """Further decision blocks the scheme needs (none)."""
        return {}

    def control_times(self, node_t: np.ndarray) -> np.ndarray:
        """Times of the control columns (interval starts) for numeric node times."""
        return np.asarray(node_t)[:-1]

    def state_times(self, node_t: np.ndarray) -> np.ndarray:
        """Times of the state columns for numeric node times."""
        node_t = np.asarray(node_t, dtype=float)
        h = np.diff(node_t)
        stages = (node_t[:-1, None] + h[:, None] * self.tau[None, :]).ravel()
        return np.concatenate([[node_t[0]], stages])

    def discretize(self, residual: ca.Function, x: ca.MX, u: ca.MX, h: ca.MX, p: ca.MX,
                   extra: dict[str, ca.MX] | None = None) -> Discretized:
        """Collocation equations of ``residual`` on the mesh of interval lengths ``h``.

        Parameters
        ----------
        residual : casadi.Function
            ``r(x, xdot, u, p)`` (column vectors).
        x : casadi.MX
            (nx, N d + 1) state columns.
        u : casadi.MX
            (nu, N) controls.
        h : casadi.MX
            (1, N) interval lengths [s].
        p : casadi.MX
            Parameters (column).
        """
        d = self.degree
        n = int(h.shape[1])
        deriv, quad = self._matrices()
        m = n * d
        # X @ Dmat gives, column k d + j, sum_i D[i, j] X[:, k d + i]  (before dividing by h_k)
        rows, cols, vals = [], [], []
        for k in range(n):
            for j in range(d):
                for i in range(d + 1):
                    rows.append(k * d + i)
                    cols.append(k * d + j)
                    vals.append(deriv[i, j])
        dmat = ca.DM(ca.Sparsity.triplet(m + 1, m, rows, cols), vals)
        h_rep = ca.repmat(h, d, 1)
        h_rep = ca.reshape(h_rep, 1, m)  # column k d + j -> h_k
        y = x @ dmat
        xdot = y / ca.repmat(h_rep, int(x.shape[0]), 1)
        expand = ca.DM(np.kron(np.eye(n), np.ones((1, d))))
        u_pts = u @ expand
        node_t = _node_times(h)
        t_pts = node_t[:, :-1] @ expand + h_rep * ca.DM(np.tile(self.tau, n)).T
        w_pts = h_rep * ca.DM(np.tile(quad, n)).T
        x_pts = x[:, 1:]
        r = residual.map(m)(x_pts, xdot, u_pts, p)
        pts = Points(x=x_pts, xdot=xdot, u=u_pts, t=t_pts, w=w_pts, interval=np.repeat(np.arange(n), d), y=y, h=h_rep)
        return Discretized(points=pts, defects={"residual": r}, node_x=x[:, self.node_columns(n)], node_t=node_t)


@dataclass(frozen=True)
class HermiteSimpson:
    """Separated Hermite-Simpson collocation.

    State, derivative and control columns: ``2 N + 1`` (node k at column 2 k, the midpoint of
    interval k at 2 k + 1). The residual holds at every column; Simpson's rule links the nodes and
    the Hermite cubic the midpoints.
    """

    name: str = field(default="hermite_simpson", init=False)

    @property
    def label(self) -> str:
        """The scheme in words."""
        return "Hermite-Simpson"

    @property
    def key(self) -> str:
        """A short identity of the scheme."""
        return "hermite_simpson"

    def control_times_expr(self, node_t: ca.MX) -> ca.MX:
        """(1, 2 N + 1) times of the control columns (nodes and midpoints) from the symbolic node times."""
        n = int(node_t.shape[1]) - 1
        mid = 0.5 * (node_t[:, :-1] + node_t[:, 1:])
        cols = []
        for k in range(n):
            cols += [node_t[:, k], mid[:, k]]
        cols.append(node_t[:, n])
        return ca.horzcat(*cols)

    def path_state_times(self, disc: Discretized) -> ca.MX:
        """Times of the state columns a path bound on the states covers (every column is a point)."""
        return disc.points.t

    def point_controls(self, u_cols: np.ndarray, interval: np.ndarray) -> np.ndarray:
        """Controls at the points: the control columns themselves."""
        return u_cols

    def node_controls(self, u_cols: np.ndarray) -> np.ndarray:
        """Controls at the nodes and midpoints (the control columns themselves)."""
        return u_cols

    def interval_controls(self, node_u: np.ndarray) -> np.ndarray:
        """The piecewise-constant input of a re-simulation per interval: the midpoint values."""
        return node_u[1::2]

    def point_times(self, node_t: np.ndarray) -> np.ndarray:
        """Times of the evaluation points (every node and midpoint) for numeric node times."""
        return self.state_times(node_t)

    def resample_controls(self, t_src: np.ndarray, u_src: np.ndarray, t_new: np.ndarray, span: float) -> np.ndarray:
        """This scheme's (piecewise-linear) controls read at times ``t_new``: linear interpolation."""
        return np.vstack([np.interp(t_new, t_src, row) for row in u_src])

    def state_columns(self, n: int) -> int:
        """Number of state columns for ``n`` intervals."""
        return 2 * n + 1

    def control_columns(self, n: int) -> int:
        """Number of control columns for ``n`` intervals."""
        return 2 * n + 1

    def node_columns(self, n: int) -> np.ndarray:
        """State columns at the interval boundaries."""
        return np.arange(n + 1) * 2

    def extra_variables(self, nx: int, n: int) -> dict[str, tuple[int, int]]:
        """The state derivatives at every column are decision variables."""
        return {"xdot": (nx, 2 * n + 1)}

    def control_times(self, node_t: np.ndarray) -> np.ndarray:
        """Times of the control columns (nodes and midpoints) for numeric node times."""
        node_t = np.asarray(node_t)
        mid = 0.5 * (node_t[:-1] + node_t[1:])
        out = np.empty(2 * len(mid) + 1)
        out[0::2] = node_t
        out[1::2] = mid
        return out

    def state_times(self, node_t: np.ndarray) -> np.ndarray:
        """Times of the state columns (nodes and midpoints)."""
        return self.control_times(node_t)

    def discretize(self, residual: ca.Function, x: ca.MX, u: ca.MX, h: ca.MX, p: ca.MX,
                   extra: dict[str, ca.MX] | None = None) -> Discretized:
        """Collocation equations; ``extra["xdot"]`` holds the (nx, 2 N + 1) derivatives."""
        n = int(h.shape[1])
        xd = extra["xdot"]
        nx = int(x.shape[0])
        xk, xm, xk1 = x[:, 0:-1:2], x[:, 1::2], x[:, 2::2]
        fk, fm, fk1 = xd[:, 0:-1:2], xd[:, 1::2], xd[:, 2::2]
        hh = ca.repmat(h, nx, 1)
        simpson = xk1 - xk - hh / 6 * (fk + 4 * fm + fk1)
        hermite = xm - 0.5 * (xk + xk1) - hh / 8 * (fk - fk1)
        r = residual.map(2 * n + 1)(x, xd, u, p)
        node_t = _node_times(h)
        # points: nodes and midpoints; weights h/6, 4h/6, with the shared nodes summed
        wmat = np.zeros((n, 2 * n + 1))
        tmat = np.zeros((n + 1, 2 * n + 1))
        for k in range(n):
            wmat[k, 2 * k] += 1 / 6
            wmat[k, 2 * k + 1] += 4 / 6
            wmat[k, 2 * k + 2] += 1 / 6
            tmat[k, 2 * k] = 1.0
            tmat[k, 2 * k + 1] = 0.5
            tmat[k + 1, 2 * k + 1] = 0.5
        tmat[n, 2 * n] = 1.0
        pts = Points(x=x, xdot=xd, u=u, t=node_t @ ca.DM(tmat), w=h @ ca.DM(wmat),
                     interval=np.minimum(np.arange(2 * n + 1) // 2, n - 1), y=xd, h=ca.MX.ones(1, 2 * n + 1))
        return Discretized(points=pts, defects={"residual": r, "simpson": simpson, "hermite": hermite},
                           node_x=x[:, self.node_columns(n)], node_t=node_t)


Transcription = RadauCollocation | HermiteSimpson


def make_transcription(kind: str, degree: int = 3) -> Transcription:
    """The transcription object named in a problem file (``"radau"`` or ``"hermite_simpson"``)."""
    if kind == "radau":
        return RadauCollocation(degree)
    if kind == "hermite_simpson":
        return HermiteSimpson()
    raise ValueError(f"unknown transcription {kind!r}; allowed: 'radau', 'hermite_simpson'")
