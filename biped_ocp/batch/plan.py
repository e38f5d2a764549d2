"""Expand a sweep into jobs: every design validated as a problem, each with its identity hash.

A job's identity is the SHA-256 of its kind (and kind settings), the resolved problem (the
validated problem's JSON after the sweep's overrides and the design's axis values), the content
of the catalog files and of any referenced data file, and the tool version. Two sweeps that
contain the same design share its record; a changed catalog row or a new version of the tool
gives new identities, so stale results are never taken for current ones.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from pydantic import ValidationError

import biped_ocp
from biped_ocp import progress
from biped_ocp.catalog import CATALOG_FILES, load_catalog
from biped_ocp.errors import SpecError, UserError
from biped_ocp.paths import catalog_dir
from biped_ocp.spec.checks import cross_field_problems
from biped_ocp.spec.loader import LoadedProblem, _allowed, _format_loc, _short
from biped_ocp.spec.problem import Problem
from biped_ocp.spec.sweep import LoadedSweep, ProblemsAxis, RangeAxis, UnitsAxis, ValuesAxis


@dataclass(frozen=True)
class JobSpec:
    """One job of a sweep: everything a worker needs, as plain picklable data.

    Attributes
    ----------
    id : str
        Identity hash (64 hex digits).
    index : int
        Position in the sweep (problems outermost, then the axes in file order).
    kind : str
        ``screen``, ``pipeline`` or ``ocp``.
    problem_path : str
        Absolute path of the design's problem file (relative paths in it resolve against its folder).
    problem_json : str
        The resolved, validated problem.
    params : dict
        Axis name -> value of this design (what the results table shows).
    timeout_s : float
        Wall-time limit [s].
    screen_scope : str
        ``catalog`` or ``unit`` (screen jobs).
    record : tuple of str
        Figure groups to record.
    warm_json : str
        ``ocp`` jobs with ``job.warm_start: base``: the problem (JSON) whose cold optimum every such job
        starts from (empty: cold).
    """

    id: str
    index: int
    kind: str
    problem_path: str
    problem_json: str
    params: dict = field(compare=False)
    timeout_s: float = 300.0
    screen_scope: str = "catalog"
    record: tuple[str, ...] = ()
    warm_json: str = ""

    def loaded(self) -> LoadedProblem:
        """The design as a :class:`LoadedProblem` (re-validated from its JSON, microseconds)."""
        return LoadedProblem(problem=Problem.model_validate_json(self.problem_json), path=Path(self.problem_path))


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    if path.is_dir():
        for p in sorted(path.rglob("*")):
            if p.is_file():
                h.update(p.relative_to(path).as_posix().encode())
                h.update(p.read_bytes())
    elif path.is_file():
        h.update(path.read_bytes())
    return h.hexdigest()


@lru_cache(maxsize=16)
def _digest_cached(path: str, mtime_ns: int, size: int) -> str:
    return _file_digest(Path(path))


def content_digest(path: Path) -> str:
    """SHA-256 of a file's bytes, or of every file of a directory (names and bytes)."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError:
        return "missing"
    return _digest_cached(str(path.resolve()), st.st_mtime_ns, st.st_size)


def catalog_digest(loaded: LoadedProblem) -> str:
    """Digest of the catalog a problem uses: the shipped files plus its user catalog, if any."""
    h = hashlib.sha256()
    root = catalog_dir()
    for name in CATALOG_FILES:
        h.update(name.encode())
        h.update(content_digest(root / name).encode())
    if loaded.problem.actuators.catalog:
        h.update(content_digest(loaded.resolve(loaded.problem.actuators.catalog)).encode())
    return h.hexdigest()


def job_identity(kind: str, settings: dict, problem: Problem, loaded: LoadedProblem) -> str:
    """Identity hash of a job (see the module docstring)."""
    files = {}
    ref_file = getattr(problem.reference, "file", None)
    if ref_file:
        files["reference"] = content_digest(loaded.resolve(ref_file))
    payload = {"kind": kind, "settings": settings, "problem": json.loads(problem.model_dump_json()),
               "catalog": catalog_digest(loaded), "files": files, "version": biped_ocp.__version__}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


# --------------------------------------------------------------------------------------------
# Axis values: (display value, [(field path, value), ...])

Setting = tuple[tuple[str, ...], Any]


def _expand_field(path: str, problem: Problem) -> list[tuple[str, ...]]:
    keys = tuple(path.split("."))
    if "*" not in keys:
        return [keys]
    i = keys.index("*")
    node: Any = problem
    for k in keys[:i]:
        node = node[k] if isinstance(node, dict) else getattr(node, k)
    out = []
    for name in node:
        out.extend(_expand_field(".".join(keys[:i] + (name,) + keys[i + 1:]), problem))
    return out


def _field_values(axis: ValuesAxis | RangeAxis, problem: Problem) -> list[tuple[Any, list[Setting]]]:
    paths = [p for f in axis.field for p in _expand_field(f, problem)]
    return [(v, [(p, v) for p in paths]) for v in axis.values]


def _unit_values(axis: UnitsAxis, loaded: LoadedProblem, where: str) -> list[tuple[Any, list[Setting]]]:
    p = loaded.problem
    catalog = load_catalog(loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)
    motors = []
    try:
        motors = [catalog.motor(k) for k in axis.motors]
    except UserError as exc:
        raise SpecError([f"{where}: motors: {exc}"]) from None
    if axis.filter is not None:
        f = axis.filter
        found = catalog.filter_motors(family=f.family, voltage=f.voltage_v, max_mass=f.max_mass_kg,
                                      min_power=f.min_power_w, commutation=f.commutation)
        if not found:
            raise SpecError([f"{where}: filter: no catalog motor matches {f.model_dump(exclude_none=True)}"])
        motors += [m for m in found if m not in motors]
    joints = axis.joints or list(p.actuators.joints)
    out = []
    for m in motors:
        if axis.gearheads == "compatible":
            gears = list(catalog.compatible_gearheads(m))
        else:
            try:
                gears = [catalog.gearhead(k) for k in axis.gearheads]
                for g in gears:
                    catalog.require_fit(m, g)
            except UserError as exc:
                raise SpecError([f"{where}: gearheads: {exc}"]) from None
        gears = [g for g in gears if (axis.ratio_min is None or g.ratio >= axis.ratio_min)
                 and (axis.ratio_max is None or g.ratio <= axis.ratio_max)]
        for g in sorted(gears, key=lambda g: (g.ratio, g.key)):
            settings = [(("actuators", "joints", j, "motor"), m.key) for j in joints]
            settings += [(("actuators", "joints", j, "gearhead"), g.key) for j in joints]
            out.append((f"{m.key}+{g.key}", settings))
    if not out:
        raise SpecError([f"{where}: no motor-gear unit left (motors {[m.key for m in motors]}, ratio window "
                         f"{axis.ratio_min}..{axis.ratio_max})"])
    return out


def _set(data: dict, keys: tuple[str, ...], value: Any) -> None:
    node = data
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            node[k] = {}
        node = node[k]
    node[keys[-1]] = value


def _choices(sweep: LoadedSweep, pi: int, loaded: LoadedProblem) -> list[list[tuple[Any, list[Setting]]]]:
    """Each axis's (shown value, settings) for problem file ``pi``."""
    choices = []
    for i, axis in enumerate(sweep.sweep.axes):
        where = sweep.where(("axes", i))
        if isinstance(axis, ProblemsAxis):
            choices.append([(axis.files[pi], [])])
        elif isinstance(axis, UnitsAxis):
            choices.append(_unit_values(axis, loaded, where))
        else:
            choices.append(_field_values(axis, loaded.problem))
    return choices


def _axis_name(axis: Any, i: int) -> str:
    if getattr(axis, "name", None):
        return axis.name
    return axis.field[0].split(".")[-1] if hasattr(axis, "field") else f"axis{i}"


#: Most designs a sweep may have (the product of its axes' values over its problem files).
MAX_JOBS = 100_000
#: From this many designs on, planning shows its progress (about 1 ms per design).
PLAN_PROGRESS_FROM = 2_000


def _check_size(sweep: LoadedSweep, names: list[str], choices: list[list[list]]) -> int:
    """The number of designs; refused above :data:`MAX_JOBS` before any is planned."""
    total = sum(math.prod(len(c) for c in per_problem) for per_problem in choices)
    if total > MAX_JOBS:
        sizes = " x ".join(f"{n} {len(c)}" for n, c in zip(names, choices[0]))
        files = f" for each of {len(choices)} problem files" if len(choices) > 1 else ""
        raise SpecError([f"{sweep.where(('axes',))}: axes: the sweep has {total:,} designs ({sizes}{files}); "
                         f"allowed: at most {MAX_JOBS:,} per sweep: use fewer values per axis (step, num) or "
                         "split it into several sweeps"])
    return total


def plan_jobs(sweep: LoadedSweep, timeout_s: float | None = None) -> list[JobSpec]:
    """Every design of the sweep as a job, validated, in sweep order.

    Parameters
    ----------
    sweep : LoadedSweep
    timeout_s : float, optional
        Overrides the sweep's ``job.timeout_s`` [s].

    Returns
    -------
    list of JobSpec
        Distinct identities (a design that repeats another is listed once).

    Raises
    ------
    SpecError
        A design that is not a valid problem (naming the axis line, the design and the field).
    """
    s = sweep.sweep
    settings = {"screen_scope": s.job.screen_scope} if s.job.kind == "screen" else {}
    settings["record"] = sorted(s.record)
    warm = s.job.kind == "ocp" and s.job.warm_start == "base"
    names = [_axis_name(a, i) for i, a in enumerate(s.axes)]
    if len(set(names)) != len(names):
        raise SpecError([f"{sweep.where(('axes',))}: axes: two axes share a name ({names}); give each a distinct name"])
    jobs: list[JobSpec] = []
    seen: set[str] = set()
    errors: list[str] = []
    all_choices = [_choices(sweep, pi, loaded) for pi, loaded in enumerate(sweep.problems)]
    total = _check_size(sweep, names, all_choices)
    for loaded, choices in zip(sweep.problems, all_choices):
        base = json.loads(loaded.problem.model_dump_json())
        warm_json = loaded.problem.model_dump_json() if warm else ""
        job_settings = {**settings, "warm_from": hashlib.sha256(warm_json.encode()).hexdigest()} if warm else settings
        combos: Any = itertools.product(*choices)
        if total >= PLAN_PROGRESS_FROM:
            combos = progress.track(combos, f"planning {loaded.path.name}", total=math.prod(len(c) for c in choices))
        for combo in combos:
            data, params, origin = _combo_data(sweep, base, combo, names)
            try:
                problem = Problem.model_validate(data)
            except ValidationError as exc:
                errors += _validation_errors(sweep, loaded, exc, origin, params)
                if len(errors) >= 10:
                    break
                continue
            design = LoadedProblem(problem=problem, path=loaded.path.resolve(), overrides=loaded.overrides)
            cross = cross_field_problems(design)
            if cross:
                errors += _cross_field_errors(sweep, loaded, cross, origin, params)
                if len(errors) >= 10:
                    break
                continue
            ident = job_identity(s.job.kind, job_settings, problem, design)
            if ident in seen:
                continue
            seen.add(ident)
            jobs.append(JobSpec(id=ident, index=len(jobs), kind=s.job.kind, problem_path=str(design.path),
                                problem_json=problem.model_dump_json(), params=params,
                                timeout_s=float(timeout_s if timeout_s is not None else s.job.timeout_s),
                                screen_scope=s.job.screen_scope, record=tuple(s.record), warm_json=warm_json))
        if len(errors) >= 10:
            break
    if errors:
        raise SpecError(errors)
    return jobs


def _combo_data(sweep: LoadedSweep, base: dict, combo: tuple, names: list[str]) -> tuple[dict, dict, dict]:
    """One design's problem data: ``base`` with every axis's settings of ``combo`` applied.

    Returns
    -------
    data : dict
        The problem as plain data (a copy of ``base``).
    params : dict
        The design's value per axis name, as shown.
    origin : dict
        The index of the axis that set each field path.

    Raises
    ------
    SpecError
        Two axes set one field.
    """
    data = copy.deepcopy(base)
    params = {}
    origin: dict[tuple, int] = {}
    for i, (shown, sets) in enumerate(combo):
        params[names[i]] = shown
        for keys, value in sets:
            if origin.get(keys, i) != i:  # two axes set one field: the later would silently win
                raise SpecError([f"{sweep.where(('axes', i))}: axes[{i}] ({names[i]}) sets "
                                 f"{'.'.join(map(str, keys))}, which axes[{origin[keys]}] "
                                 f"({names[origin[keys]]}) sets too; allowed: each field on one axis "
                                 "(put the values of both on one axis)"])
            _set(data, keys, value)
            origin[keys] = i
    return data, params, origin


def _where(sweep: LoadedSweep, loaded: LoadedProblem, origin: dict, loc: tuple) -> str:
    """The axis line that set the field at ``loc``, or the problem file where no axis did."""
    axis_i = next((origin[k] for k in origin if loc[:len(k)] == k), None)
    return sweep.where(("axes", axis_i)) if axis_i is not None else str(loaded.path)


def _validation_errors(sweep: LoadedSweep, loaded: LoadedProblem, exc: ValidationError, origin: dict,
                       params: dict) -> list[str]:
    """The first three schema errors of a design, each at the axis line that set the field."""
    errors = []
    for err in exc.errors(include_url=False)[:3]:
        loc = tuple(k for k in err["loc"] if not (isinstance(k, str) and (k[:1].isupper() or k in
                                                                        ("str", "float", "int", "bool"))))
        reason = err["msg"].replace("Value error, ", "") if err["type"] == "value_error" else \
            _allowed(err, Problem, loc)
        errors.append(f"{_where(sweep, loaded, origin, loc)}: design {params}: {_format_loc(loc)}: value "
                      f"{_short(err.get('input'))}: {reason}")
    return errors


def _cross_field_errors(sweep: LoadedSweep, loaded: LoadedProblem, cross: list, origin: dict,
                        params: dict) -> list[str]:
    """The first three cross-field problems of a design, each at the axis line that set the field."""
    return [f"{_where(sweep, loaded, origin, tuple(loc))}: design {params}: {_format_loc(tuple(loc))}: {text}"
            for loc, text in cross[:3]]
