"""Result types of the sizing screen: the candidate table, ranked unit summaries and the time series of
one candidate. Plain data only; the report imports this module, :mod:`.outcome` (the outcome of
``size`` and ``compare``), :mod:`.io` (the files) and the :class:`~.supply.SupplyFigures` type."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_ocp.sizing.options import (
    CHECKS,
    Objective,
    SizingError,
    SizingOptions,
)

_VALUE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("peak_voltage", "V"),
    ("peak_current", "A"),
    ("rms_current", "A"),
    ("rms_torque", "N m"),
    ("winding_temperature", "C"),
    ("peak_motor_speed", "rad/s"),
    ("rms_motor_speed", "rad/s"),
    ("gear_peak_torque", "N m"),
    ("gear_rms_torque", "N m"),
    ("energy", "J"),
    ("joule_loss", "J"),
)
#: Units of the value columns of :attr:`SizingResult.table`.
COLUMN_UNITS: dict[str, str] = {"n_p": "1", "ratio": "1", "mass": "kg", "margin": "1", **dict(_VALUE_COLUMNS)}
COLUMN_UNITS.update({f"util_{c}": "1" for c in CHECKS})

TABLE_DTYPE = np.dtype(
    [
        ("joint", "i2"),
        ("motor", "i4"),
        ("gearhead", "i4"),
        ("n_p", "f8"),
        ("ratio", "f8"),
        ("mass", "f8"),
        ("feasible", "?"),
        ("margin", "f8"),
        ("binding", "i1"),
        ("missing", "i2"),
    ]
    + [(f"util_{c}", "f8") for c in CHECKS]
    + [(name, "f8") for name, _ in _VALUE_COLUMNS]
)


class ColumnTable(Mapping[str, np.ndarray]):
    """Columns of equal length (name -> 1-D array), indexed like a NumPy structured array.

    ``table["margin"]`` is a column; ``table[rows]`` (int array, slice or list) is a new table of those
    rows; ``table[i]`` is one row as a dict of scalars. Columns are contiguous, which keeps filling and
    reading them fast for millions of candidates.
    """

    def __init__(self, columns: Mapping[str, np.ndarray]):
        self._columns = {name: np.asarray(values) for name, values in columns.items()}
        sizes = {v.shape for v in self._columns.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of different lengths: {sizes}")

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, in order."""
        return tuple(self._columns)

    @property
    def size(self) -> int:
        """Number of rows."""
        return int(next(iter(self._columns.values())).size) if self._columns else 0

    def __len__(self) -> int:
        return len(self._columns)

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            return self._columns[key]
        if isinstance(key, (int, np.integer)):
            return {name: values[key] for name, values in self._columns.items()}
        index = np.asarray(key) if isinstance(key, list) else key
        return ColumnTable({name: values[index] for name, values in self._columns.items()})


def empty_table(n: int) -> ColumnTable:
    """A table of :data:`TABLE_DTYPE` columns with ``n`` uninitialized rows."""
    return ColumnTable({name: np.empty(n, dtype=TABLE_DTYPE[name]) for name in TABLE_DTYPE.names})


def _chunks(n: int, size: int) -> Iterator[slice]:
    for start in range(0, n, size):
        yield slice(start, min(n, start + size))


# ---------------------------------------------------------------------------------------------
# Results, ranking, unit summaries
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SizingResult:
    """Outcome of :func:`screen`: one row per (joint, motor, gearhead, n_p) candidate.

    Attributes
    ----------
    joints, motors, gearheads : tuple of str
        Names; the table's ``joint``, ``motor`` and ``gearhead`` columns index them.
    table : ColumnTable
        Columns (:data:`TABLE_DTYPE`, units in :data:`COLUMN_UNITS`): ``n_p``, ``ratio`` (z),
        ``mass`` (motor + gearhead) [kg], ``feasible``, ``margin`` (1 - max utilization),
        ``binding`` (index into :data:`CHECKS` of the highest utilization), ``missing`` (bit i set:
        check i lacks data and is mandatory), ``util_<check>`` (demand / limit; NaN: skipped), and
        the demands ``peak_voltage`` [V], ``peak_current`` [A], ``rms_current`` [A],
        ``rms_torque`` [N m], ``winding_temperature`` [C], ``peak_motor_speed`` [rad/s],
        ``rms_motor_speed`` [rad/s], ``gear_peak_torque`` [N m], ``gear_rms_torque`` [N m],
        ``energy`` (electrical energy per cycle, integral of U i) [J], ``joule_loss`` [J].
    options : SizingOptions
    demands : tuple of dict
        Summary of each prepared demand.
    catalog_description : str
    """

    joints: tuple[str, ...]
    motors: tuple[str, ...]
    gearheads: tuple[str, ...]
    table: ColumnTable
    options: SizingOptions
    demands: tuple[dict[str, Any], ...] = ()
    catalog_description: str = ""

    def __len__(self) -> int:
        return int(self.table.size)

    @property
    def n_feasible(self) -> int:
        """Number of feasible candidates."""
        return int(self.table["feasible"].sum())

    def rows(self, joint: str | None = None) -> np.ndarray:
        """Indices of the rows of one joint (all rows if None)."""
        if joint is None:
            return np.arange(self.table.size)
        return np.flatnonzero(self.table["joint"] == self.joints.index(joint))

    def binding_name(self, row: int) -> str:
        """Name of the binding check of ``row``, or ``missing data: ...``."""
        return str(_binding_names(self.table[row : row + 1])[0])

    def ranked(self, objective: Objective = "mass", joint: str | None = None) -> np.ndarray:
        """Row indices sorted feasible first, then by ``objective``.

        ``mass``: lightest first (unknown mass last), ties by larger margin; ``energy``: least
        electrical energy per cycle first, ties by margin; ``margin``: largest margin first.
        """
        rows = self.rows(joint)
        t = self.table
        order = _rank_order(t["feasible"][rows], t["mass"][rows], t["energy"][rows], t["margin"][rows], objective)
        return rows[order]

    def ranked_head(self, objective: Objective = "mass", joint: str | None = None, n: int = 0) -> np.ndarray:
        """Every feasible row in :meth:`ranked` order, then the best infeasible ones up to ``n`` rows in all.

        Equal to the start of :meth:`ranked` (``ranked()[:max(n, n_feasible)]``) without sorting the
        infeasible rows that are not shown (most of a catalog screen).
        """
        rows = self.rows(joint)
        t = self.table
        feasible = t["feasible"][rows]
        good = rows[feasible]
        head = good[_rank_order(feasible[feasible], t["mass"][good], t["energy"][good], t["margin"][good], objective)]
        need = n - head.size
        if need <= 0:
            return head
        bad = rows[~feasible]
        key = np.where(np.isnan(t["margin"][bad]), np.inf, -t["margin"][bad])
        if need < bad.size:
            cut = np.partition(key, need - 1)[need - 1]
            bad, key = bad[key <= cut], key[key <= cut]  # ties at the cut stay in: the order below decides
        energy = t["energy"][bad]
        order = np.lexsort((np.where(np.isnan(energy), np.inf, energy), key))
        return np.concatenate([head, bad[order][:need]])

    def candidate(self, row: int) -> dict[str, Any]:
        """One row as a plain dict with names (for display and JSON)."""
        r = self.table[row]
        out: dict[str, Any] = {
            "joint": self.joints[int(r["joint"])],
            "motor": self.motors[int(r["motor"])],
            "gearhead": self.gearheads[int(r["gearhead"])],
            "binding": self.binding_name(row),
        }
        for name in self.table.names:
            if name in ("joint", "motor", "gearhead", "binding", "missing"):
                continue
            value = r[name].item()
            out[name] = _json_number(value)
        return out

    def find(self, joint: str, motor: str, gearhead: str, n_p: float) -> int:
        """Row index of one candidate (KeyError if it was not screened)."""
        t = self.table
        hit = np.flatnonzero(
            (t["joint"] == self.joints.index(joint))
            & (t["motor"] == self.motors.index(motor))
            & (t["gearhead"] == self.gearheads.index(gearhead))
            & np.isclose(t["n_p"], n_p, rtol=1e-12, atol=0)
        )
        if hit.size == 0:
            raise KeyError(f"candidate {joint}/{motor}/{gearhead}/n_p={n_p} was not screened")
        return int(hit[0])


def _rank_order(
    feasible: np.ndarray, mass: np.ndarray, energy: np.ndarray, margin: np.ndarray, objective: Objective
) -> np.ndarray:
    """Feasible first, ordered by ``objective``; then the infeasible ones, largest margin first
    (closest to feasible). Ties: margin, then energy. Unknown values sort last."""

    def last(x: np.ndarray) -> np.ndarray:
        return np.where(np.isnan(x), np.inf, x)

    by_margin = last(-margin)
    if objective == "mass":
        primary = last(mass)
    elif objective == "energy":
        primary = last(energy)
    elif objective == "margin":
        primary = by_margin
    else:
        raise SizingError(f"unknown objective {objective!r}; allowed: mass, energy, margin")
    primary = np.where(feasible, primary, by_margin)
    return np.lexsort((last(energy), by_margin, primary, ~feasible))


def _json_number(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


@dataclass(frozen=True)
class UnitSummary:
    """One motor-gear unit used on every joint, each joint with its best n_p.

    Attributes
    ----------
    motor, gearhead : str
        Keys.
    feasible : bool
        Feasible on every joint.
    mass : float
        Total mass of the units on all joints [kg].
    energy : float
        Sum over joints of the electrical energy per cycle [J].
    margin : float
        Smallest margin over the joints [1].
    binding : str
        ``joint: check`` of the joint with the smallest margin.
    n_p : Mapping[str, float]
        Chosen lever ratio per joint.
    rows : Mapping[str, int]
        Table row per joint.
    """

    motor: str
    gearhead: str
    feasible: bool
    mass: float
    energy: float
    margin: float
    binding: str
    n_p: Mapping[str, float]
    rows: Mapping[str, int]


def summarize_units(
    result: SizingResult, objective: Objective = "mass", *, limit: int | None = None
) -> list[UnitSummary]:
    """Rank motor-gear units as one choice for all joints (the paper's use: one unit type).

    For each (motor, gearhead) pair and joint the best n_p is taken: among feasible n_p the best by
    ``objective`` (for ``mass``, where n_p does not change the mass, the largest margin), otherwise
    the one with the largest margin. A unit is feasible when it is feasible on every joint.

    Parameters
    ----------
    result : SizingResult
    objective : {"mass", "energy", "margin"}
    limit : int, optional
        Return only the first ``limit`` units.

    Returns
    -------
    list of UnitSummary
        Feasible units first, then by objective.
    """
    t = result.table
    if t.size == 0:
        return []
    pair_id = t["motor"].astype(np.int64) * (len(result.gearheads) + 1) + t["gearhead"]
    per_joint = [_best_rows_per_pair(result, j, pair_id, objective) for j in range(len(result.joints))]
    pairs = per_joint[0][0]
    for ids, _ in per_joint[1:]:
        pairs = np.intersect1d(pairs, ids, assume_unique=True)
    if pairs.size == 0:
        return []
    rows = np.array([best[np.searchsorted(ids, pairs)] for ids, best in per_joint])  # (joints, units)
    feasible = t["feasible"][rows].all(axis=0)
    mass = t["mass"][rows].sum(axis=0)
    energy = t["energy"][rows].sum(axis=0)
    margins = t["margin"][rows]
    worst_joint = np.argmin(np.where(np.isnan(margins), np.inf, margins), axis=0)
    margin = margins[worst_joint, np.arange(pairs.size)]
    order = _rank_order(feasible, mass, energy, margin, objective)
    if limit is not None:
        order = order[:limit]
    return _units(
        result, rows[:, order], feasible[order], mass[order], energy[order], margin[order], worst_joint[order]
    )


def _best_rows_per_pair(
    result: SizingResult, joint: int, pair_id: np.ndarray, objective: Objective
) -> tuple[np.ndarray, np.ndarray]:
    """Sorted pair ids of one joint and the best row of each."""
    t = result.table
    rows = np.flatnonzero(t["joint"] == joint)
    margin, feasible = t["margin"][rows], t["feasible"][rows]
    key = t["energy"][rows] if objective == "energy" else -margin
    key = np.where(np.isnan(key), np.inf, key)
    fallback = np.where(np.isnan(margin), np.inf, -margin)
    order = np.lexsort((fallback, key, ~feasible, pair_id[rows]))
    ids = pair_id[rows][order]
    first = np.r_[True, ids[1:] != ids[:-1]]
    return ids[first], rows[order][first]


def _units(
    result: SizingResult,
    rows: np.ndarray,
    feasible: np.ndarray,
    mass: np.ndarray,
    energy: np.ndarray,
    margin: np.ndarray,
    worst: np.ndarray,
) -> list[UnitSummary]:
    """UnitSummary per column of ``rows`` (joints, units), built from whole columns at once."""
    t = result.table
    n = rows.shape[1]
    worst_rows = rows[worst, np.arange(n)]
    binding = _binding_names(ColumnTable({"binding": t["binding"][worst_rows], "missing": t["missing"][worst_rows]}))
    motors = np.asarray(result.motors, dtype=object)[t["motor"][rows[0]]].tolist()
    gears = np.asarray(result.gearheads, dtype=object)[t["gearhead"][rows[0]]].tolist()
    joints = result.joints
    n_p = t["n_p"][rows].T.tolist()
    row_lists = rows.T.tolist()
    worst_names = [joints[w] for w in worst.tolist()]
    return [
        UnitSummary(
            motor=motors[k],
            gearhead=gears[k],
            feasible=f,
            mass=m,
            energy=e,
            margin=g,
            binding=f"{worst_names[k]}: {binding[k]}",
            n_p=dict(zip(joints, n_p[k])),
            rows=dict(zip(joints, row_lists[k])),
        )
        for k, (f, m, e, g) in enumerate(zip(feasible.tolist(), mass.tolist(), energy.tolist(), margin.tolist()))
    ]


@dataclass(frozen=True, eq=False)
class CandidateSignals:
    """Motor-side signals of one candidate over the demand, with the unit's limits.

    Attributes
    ----------
    joint, motor, gearhead : str
    n_p, ratio : float
        Lever ratio and total ratio z [1].
    time : ndarray
        [s]
    motor_speed : ndarray
        omega [rad/s].
    motor_torque : ndarray
        Shaft torque tau_m [N m] (without no-load friction).
    current : ndarray
        i [A].
    voltage : ndarray
        U [V].
    gear_output_torque : ndarray
        tau / n_p [N m].
    limits : Mapping[str, float]
        ``supply_voltage`` [V], ``torque_constant`` [N m/A], ``back_emf_constant`` [V s/rad],
        ``resistance`` [ohm], ``no_load_current`` [A], ``nominal_torque`` [N m], ``current_limit`` [A],
        ``max_speed`` [rad/s], ``gear_max_input_speed`` [rad/s], ``gear_continuous_torque`` [N m],
        ``gear_intermittent_torque`` [N m] (NaN where unknown).
    """

    joint: str
    motor: str
    gearhead: str
    n_p: float
    ratio: float
    time: np.ndarray
    motor_speed: np.ndarray
    motor_torque: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    gear_output_torque: np.ndarray
    limits: Mapping[str, float]


def _binding_names(t: ColumnTable) -> np.ndarray:
    names = np.asarray(CHECKS, dtype=object)[t["binding"]]
    for i in np.flatnonzero(t["missing"] != 0):
        names[i] = "missing data: " + "+".join(c for k, c in enumerate(CHECKS) if int(t["missing"][i]) >> k & 1)
    return names
