"""Schema and loading of sweep files (``biped-ocp batch``): a base problem, axes, the job and what to record.

A sweep file names a base problem and axes whose Cartesian product is the set of designs; each
design is the base problem with some fields changed. Axes:

* ``values``: explicit values of one or more problem fields (``actuators.joints.*.lever_ratio``
  sets the field of every joint group; several fields get the same value);
* ``range``: evenly spaced values, ``start``..``stop`` inclusive with ``step`` or ``num``;
* ``units``: catalog motor-gear units on the joints: named motors and/or a catalog filter, with
  all their compatible gearheads (optionally a ratio window) or named gearheads;
* ``problems``: problem files replacing the base problem (the other axes apply to each).

Example::

    name: hopping_units
    base: ../biobiped1_hopping_catalog.yaml
    job: {kind: pipeline, timeout_s: 60}
    axes:
      - {kind: units, motors: ["310007"], gearheads: compatible, ratio_min: 20, ratio_max: 200}
      - {kind: values, field: "actuators.joints.*.lever_ratio", values: [2.0, 3.0, 4.0]}
      - {kind: range, field: actuators.joints.knee.stiffness_nm_per_rad, start: 60, stop: 200, num: 8}

The file is validated like a problem file: every problem at once, each naming the file, the
line, the field path, the bad value and what is allowed. The catalog-dependent expansion (which
gearheads fit which motor) happens in :mod:`biped_ocp.batch`; this module needs neither the
catalog nor CasADi.
"""

from __future__ import annotations

import difflib
import math
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import (
    AllowInfNan,
    BaseModel,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from biped_ocp.errors import SpecError
from biped_ocp.spec.base import FiniteFloat, Frozen, PositiveFloat, StrictBool, StrictInt

# the loader's YAML reading (line numbers) and message formatting are reused as they are
from biped_ocp.spec.loader import _allowed, _format_loc, _line_of, _plain, _read_yaml, _short, load_problem
from biped_ocp.spec.problem import Problem
from biped_ocp.spec.urdf_reduce import expand_user

JobKind = Literal["screen", "pipeline", "ocp"]
#: Longest wall-time limit of one batch job [s]: a week (the job's timer cannot take an infinite one).
MAX_JOB_TIMEOUT_S = 604_800.0
#: Figure groups a job can record (``feasible``, ``margin``, ``binding`` are always recorded).
FigureGroup = Literal["joints", "peaks", "energy", "mass", "tracking"]
FIGURE_GROUPS: tuple[str, ...] = typing.get_args(FigureGroup)

_NAME = r"^[A-Za-z0-9_.\-]+$"


class JobSettings(Frozen):
    """What every job of the sweep runs.

    Attributes
    ----------
    kind : {"screen", "pipeline", "ocp"}
        ``pipeline``: the three-step pipeline of the design, limits checked on the step-3
        signals; ``screen``: the analytic catalog screen of the design's step-1 demands;
        ``ocp``: the optimal-control problem (needs :mod:`biped_ocp.ocp`).
    timeout_s : float
        Wall-time limit of one job [s] (the CLI's ``--timeout`` overrides it); at most
        :data:`MAX_JOB_TIMEOUT_S`.
    screen_scope : {"catalog", "unit"}
        For ``screen``: the whole catalog (restricted by the problem's ``sizing`` settings) or only
        the design's own units at their n_p (catalog keys needed).
    warm_start : {"none", "base"}
        For ``ocp``: ``base`` starts every design's OCP from the optimum of the sweep's base design
        (each problem of ``base`` with the sweep's overrides, no axis), solved cold once per worker
        process; the source is part of each job's identity, so every worker and engine gives the same
        records. A design whose warm-started solve fails is recorded so (no feasible motion found from
        that start; no cold solve, so a sweep's cost stays bounded).
        ``none``: every design cold (the problem's continuation).
    """

    kind: JobKind = "pipeline"
    timeout_s: Annotated[float, Strict(), AllowInfNan(False), Field(gt=0, le=MAX_JOB_TIMEOUT_S)] = 300.0
    screen_scope: Literal["catalog", "unit"] = "catalog"
    warm_start: Literal["none", "base"] = "none"


class MotorFilter(Frozen):
    """Catalog motor filter (every given criterion must hold).

    Attributes
    ----------
    family : str, optional
        Family name (``RE``, ``EC flat``, ...), case-insensitive.
    voltage_v : float, optional
        Nominal voltage [V].
    max_mass_kg : float, optional
        Upper bound on the motor mass [kg].
    min_power_w : float, optional
        Lower bound on the nominal power [W].
    commutation : {"DC", "BLDC"}, optional
    """

    family: str | None = None
    voltage_v: PositiveFloat | None = None
    max_mass_kg: PositiveFloat | None = None
    min_power_w: PositiveFloat | None = None
    commutation: Literal["DC", "BLDC"] | None = None


Scalar = Union[StrictBool, StrictInt, FiniteFloat, str]


def _as_list(v: object) -> object:
    return [v] if isinstance(v, str) else v


class ValuesAxis(Frozen):
    """Explicit values of one or more problem fields.

    Attributes
    ----------
    field : str or list of str
        Dotted problem field path(s); ``*`` in place of a joint group name means every group.
    values : list
        The values (numbers, strings or booleans), validated with the problem.
    name : str, optional
        Column name in the results (default: the last part of the first field).
    """

    kind: Literal["values"] = "values"
    field: list[str] = Field(min_length=1)
    values: list[Scalar] = Field(min_length=1)
    name: str | None = Field(default=None, pattern=_NAME)

    _f = field_validator("field", mode="before")(_as_list)


class RangeAxis(Frozen):
    """Evenly spaced values ``start``, ..., ``stop`` (inclusive) of one or more problem fields.

    Attributes
    ----------
    field : str or list of str
        As for :class:`ValuesAxis`.
    start, stop : float
        First and last value (``stop >= start``).
    step : float, optional
        Spacing; ``stop`` is included when it falls on the grid (to 1e-9 of a step).
    num : int, optional
        Number of values (exactly one of ``step`` and ``num``).
    name : str, optional
    """

    kind: Literal["range"] = "range"
    field: list[str] = Field(min_length=1)
    start: FiniteFloat
    stop: FiniteFloat
    step: PositiveFloat | None = None
    num: StrictInt | None = Field(default=None, ge=1, le=100_000)
    name: str | None = Field(default=None, pattern=_NAME)

    _f = field_validator("field", mode="before")(_as_list)

    @model_validator(mode="after")
    def _one_spacing(self) -> RangeAxis:
        if (self.step is None) == (self.num is None):
            raise ValueError("give exactly one of step and num")
        if self.stop < self.start:
            raise ValueError(f"stop {self.stop:g} is below start {self.start:g}; allowed: stop >= start")
        if self.step is not None and (self.stop - self.start) / self.step > 100_000:
            raise ValueError(f"{(self.stop - self.start) / self.step:.0f} steps; allowed: at most 100000")
        return self

    @property
    def values(self) -> list[float]:
        """The grid."""
        if self.num is not None:
            if self.num == 1:
                return [float(self.start)]
            return [self.start + (self.stop - self.start) * i / (self.num - 1) for i in range(self.num)]
        n = int(math.floor((self.stop - self.start) / self.step + 1e-9))
        return [self.start + i * self.step for i in range(n + 1)]


class UnitsAxis(Frozen):
    """Catalog motor-gear units, the same unit on the listed joint groups.

    Attributes
    ----------
    motors : list of str
        Catalog keys, aliases or order numbers.
    filter : MotorFilter, optional
        Motors matching a catalog filter (added to ``motors``).
    gearheads : "compatible" or list of str
        Every compatible gearhead of each motor, or these gearheads (each must fit).
    ratio_min, ratio_max : float, optional
        Keep gearheads with a reduction n_g in this window [1].
    joints : list of str, optional
        Joint groups that get the unit (default: every group of the problem).
    name : str
    """

    kind: Literal["units"] = "units"
    motors: list[str] = Field(default_factory=list)
    filter: MotorFilter | None = None
    gearheads: Literal["compatible"] | list[str] = "compatible"
    ratio_min: PositiveFloat | None = None
    ratio_max: PositiveFloat | None = None
    joints: list[str] | None = None
    name: str = Field(default="unit", pattern=_NAME)

    @field_validator("motors", "gearheads", mode="before")
    @classmethod
    def _keys(cls, v: object) -> object:
        if isinstance(v, list):
            return [str(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v]
        return v

    @model_validator(mode="after")
    def _some_motor(self) -> UnitsAxis:
        if not self.motors and self.filter is None:
            raise ValueError("give motors (catalog keys) or a filter")
        if self.ratio_min is not None and self.ratio_max is not None and self.ratio_max < self.ratio_min:
            raise ValueError(f"ratio_max {self.ratio_max:g} is below ratio_min {self.ratio_min:g}")
        return self


class ProblemsAxis(Frozen):
    """Problem files, each replacing the base problem.

    Attributes
    ----------
    files : list of str
        Paths relative to the sweep file.
    name : str
    """

    kind: Literal["problems"] = "problems"
    files: list[str] = Field(min_length=1)
    name: str = Field(default="problem", pattern=_NAME)


_AXIS_TAGS = {"values": "ValuesAxis", "range": "RangeAxis", "units": "UnitsAxis", "problems": "ProblemsAxis"}
_AXIS_MODELS: dict[str, type[BaseModel]] = {"ValuesAxis": ValuesAxis, "RangeAxis": RangeAxis, "UnitsAxis": UnitsAxis,
                                            "ProblemsAxis": ProblemsAxis}


def _axis_tag(v: Any) -> str | None:
    kind = v.get("kind") if isinstance(v, dict) else getattr(v, "kind", None)
    return _AXIS_TAGS.get(kind) if isinstance(kind, str) else None


# tags are class names: the loader's location cleaning drops capitalized union-member names
Axis = Annotated[
    Union[Annotated[ValuesAxis, Tag("ValuesAxis")], Annotated[RangeAxis, Tag("RangeAxis")],
          Annotated[UnitsAxis, Tag("UnitsAxis")], Annotated[ProblemsAxis, Tag("ProblemsAxis")]],
    Discriminator(_axis_tag, custom_error_type="axis_kind",
                  custom_error_message="unknown axis kind", custom_error_context={"kinds": ", ".join(_AXIS_TAGS)}),
]


class BatchReport(Frozen):
    """What the sweep's report shows.

    Attributes
    ----------
    objective : {"mass", "energy", "margin"}
        Ranking of the best designs.
    best : int
        Best feasible designs listed.
    full_reports : int
        Of these, how many get a full pipeline report (re-run after the sweep; pipeline jobs only).
    """

    objective: Literal["mass", "energy", "margin"] = "mass"
    best: StrictInt = Field(default=10, ge=0, le=100)
    full_reports: StrictInt = Field(default=3, ge=0, le=10)


class Sweep(Frozen):
    """A sweep file.

    Attributes
    ----------
    name : str
        Sweep name (default: the file stem); names the output folder.
    description : str
    base : str, optional
        Base problem file, relative to the sweep file (may be left out when a ``problems`` axis
        gives the problems).
    overrides : list of str
        ``key=value`` changes applied to every design before the axes.
    job : JobSettings
    axes : list
        ``values``, ``range``, ``units`` and ``problems`` axes; designs are their Cartesian product.
    record : list of str
        Figure groups recorded per job: ``joints`` (per-joint margin, binding limit,
        utilizations, n_p, K, unit), ``peaks`` (peak voltage/current), ``energy``, ``mass``,
        ``tracking`` (RMS tracking error, time at the voltage limit).
    report : BatchReport
    """

    name: str = Field(default="", pattern=r"^[A-Za-z0-9_.\-]*$")
    description: str = ""
    base: str | None = None
    overrides: list[str] = Field(default_factory=list)
    job: JobSettings = JobSettings()
    axes: list[Axis] = Field(default_factory=list)
    record: list[FigureGroup] = Field(default_factory=lambda: list(FIGURE_GROUPS))
    report: BatchReport = BatchReport()

    @model_validator(mode="after")
    def _has_problem(self) -> Sweep:
        if self.base is None and not any(isinstance(a, ProblemsAxis) for a in self.axes):
            raise ValueError("give a base problem (base: path) or a problems axis")
        if sum(isinstance(a, ProblemsAxis) for a in self.axes) > 1:
            raise ValueError("at most one problems axis")
        return self


@dataclass(frozen=True)
class LoadedSweep:
    """A validated sweep with where it came from.

    Attributes
    ----------
    sweep : Sweep
    path : Path
        The sweep file.
    problems : tuple of LoadedProblem
        The base problem, or the files of the problems axis, validated (with ``overrides``).
    lines : dict
        Line of each top-level item (``("axes", i)`` -> line), for errors found while expanding.
    """

    sweep: Sweep
    path: Path
    problems: tuple
    lines: dict

    @property
    def name(self) -> str:
        """The sweep's name."""
        return self.sweep.name or self.path.stem

    def where(self, loc: tuple) -> str:
        """``file:line`` of an item of the sweep file."""
        line = self.lines.get(loc)
        return f"{self.path}:{line}" if line else str(self.path)


# --------------------------------------------------------------------------------------------
# Field paths


def _field_error(path: str, problem: Problem | None) -> str | None:
    """Why ``path`` is not a settable problem field (None if it is)."""
    keys = path.split(".")
    if any(not k for k in keys):
        return f"empty part in field path {path!r}"
    current: Any = Problem
    value: Any = problem
    for i, key in enumerate(keys):
        here = ".".join(keys[:i]) or "(top level)"
        types = _members(current)
        models = [t for t in types if isinstance(t, type) and issubclass(t, BaseModel)]
        dicts = [t for t in types if typing.get_origin(t) is dict]
        if models:
            fields = {n for m in models for n in m.model_fields}
            if key not in fields:
                close = difflib.get_close_matches(key, sorted(fields), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                return f"{key!r} is not a field of {here}{hint}; allowed: {', '.join(sorted(fields))}"
            nxt = [m.model_fields[key].annotation for m in models if key in m.model_fields]
            value = getattr(value, key, None) if value is not None else None
            current = nxt
        elif dicts:
            if value is not None and isinstance(value, dict) and key != "*" and key not in value:
                close = difflib.get_close_matches(key, sorted(value), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                return f"{key!r} is not a key of {here}{hint}; allowed: {', '.join(sorted(value))} or *"
            if isinstance(value, dict):
                value = next(iter(value.values()), None) if key == "*" else value.get(key)
            else:
                value = None
            current = [typing.get_args(d)[1] for d in dicts]
        else:
            return f"{here} has no fields (it is a value); {path!r} goes too deep"
    return None


def _members(tp: Any) -> list[Any]:
    items = tp if isinstance(tp, list) else [tp]
    out: list[Any] = []
    for t in items:
        origin = typing.get_origin(t)
        if origin is Annotated:
            out.extend(_members(typing.get_args(t)[0]))
        elif origin is Union or type(t).__name__ == "UnionType":
            out.extend(_members(list(typing.get_args(t))))
        else:
            out.append(t)
    return out


# --------------------------------------------------------------------------------------------
# Messages


def _messages(exc: ValidationError, data: Any, path: Path) -> list[str]:
    out = []
    seen = set()
    for err in exc.errors(include_url=False):
        raw = tuple(err["loc"])
        tag_model = next((_AXIS_MODELS[k] for k in raw if isinstance(k, str) and k in _AXIS_MODELS), None)
        loc = tuple(k for k in raw if not (isinstance(k, str) and (k[:1].isupper() or k.startswith("function-")
                                                                    or k in ("str", "float", "int", "bool"))))
        if (loc, err["type"]) in seen:
            continue
        seen.add((loc, err["type"]))
        line = _line_of(data, loc)
        where = f"{path}:{line}" if line else f"{path}"
        kind = err["type"]
        value = "" if kind == "missing" else f" value {_short(err.get('input'))}:"
        if kind == "extra_forbidden" and tag_model is not None and len(loc) == 3:
            names = list(tag_model.model_fields)
            close = difflib.get_close_matches(str(loc[-1]), names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            reason = f"unknown key{hint}; allowed keys here: {', '.join(names)}"
        elif kind == "axis_kind":
            reason = f"allowed: kind one of {', '.join(_AXIS_TAGS)}"
        elif kind == "value_error":
            reason = err["msg"].replace("Value error, ", "")
        else:
            reason = _allowed(err, Sweep, loc)
        out.append(f"{where}: {_format_loc(loc)}:{value} {reason}")
    return out


# --------------------------------------------------------------------------------------------
# Public API


def load_sweep(path: str | Path) -> LoadedSweep:
    """Load and validate a sweep file and the problem files it names.

    Parameters
    ----------
    path : str or Path
        The sweep YAML file.

    Returns
    -------
    LoadedSweep

    Raises
    ------
    SpecError
        Every problem found, each naming the file, the line, the field path, the value and what is
        allowed (problem files' own errors name those files).
    """
    path = Path(path)
    data = _read_yaml(path)
    try:
        sweep = Sweep.model_validate(_plain(data))
    except ValidationError as exc:
        raise SpecError(_messages(exc, data, path)) from None
    lines = {(): 1}
    for key in data:
        lines[(key,)] = _line_of(data, (key,))
    for i in range(len(sweep.axes)):
        lines[("axes", i)] = _line_of(data, ("axes", i))
        for key in ("field", "files", "motors", "gearheads", "filter", "joints"):
            if isinstance(data["axes"][i], dict) and key in data["axes"][i]:
                lines[("axes", i, key)] = _line_of(data, ("axes", i, key))
    for i in range(len(sweep.overrides)):
        lines[("overrides", i)] = _line_of(data, ("overrides", i))

    problems_axis = next((a for a in sweep.axes if isinstance(a, ProblemsAxis)), None)
    files = ([(("axes", sweep.axes.index(problems_axis), "files"), f) for f in problems_axis.files] if problems_axis
             else [(("base",), sweep.base)])
    msgs: list[str] = []
    loaded = []
    for loc, rel in files:
        p = expand_user(rel)
        p = p if p.is_absolute() else path.parent / p
        if not p.exists():
            msgs.append(f"{path}:{lines.get(loc) or lines.get(loc[:1])}: {_format_loc(loc)}: value {rel!r}: problem "
                        f"file not found at {p}; allowed: a path relative to the sweep file")
            continue
        try:
            loaded.append(load_problem(p, sweep.overrides))
        except SpecError as exc:
            msgs.extend(exc.problems)
    for i, axis in enumerate(sweep.axes):
        if isinstance(axis, (ValuesAxis, RangeAxis)):
            for f in axis.field:
                for lp in loaded:
                    why = _field_error(f, lp.problem)
                    if why:
                        msgs.append(f"{path}:{lines.get(('axes', i, 'field'))}: axes[{i}].field: value {f!r}: {why}")
                        break
        if isinstance(axis, UnitsAxis) and axis.joints:
            for lp in loaded:
                bad = [j for j in axis.joints if j not in lp.problem.actuators.joints]
                if bad:
                    msgs.append(f"{path}:{lines.get(('axes', i, 'joints'))}: axes[{i}].joints: value {bad}: not joint "
                                f"groups of {lp.path}; allowed: {', '.join(lp.problem.actuators.joints)}")
                    break
    if msgs:
        raise SpecError(msgs)
    return LoadedSweep(sweep=sweep, path=path, problems=tuple(loaded), lines=lines)
