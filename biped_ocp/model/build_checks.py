"""Checks of a validated problem that need the catalog or the reference data, run at model build.

The spec layer validates fields and their combinations; what only the catalog or the gait data
can tell (a motor key that is not in the catalog, a gearhead that does not fit, a driver model, a
gait file that cannot give the requested harmonics) is checked here, without compiling anything,
and returned as ``(field path, message)`` pairs that
:meth:`biped_ocp.spec.loader.LoadedProblem.located` turns into the usual file:line errors.
:func:`biped_ocp.api.load` (every CLI verb, and ``validate``) runs them.
"""

from __future__ import annotations

from pathlib import Path

from biped_ocp.errors import UserError
from biped_ocp.model.mounts import unit_masses
from biped_ocp.model.robot import body_inertia
from biped_ocp.model.units import resolve_units
from biped_ocp.reference.problem import problem_reference
from biped_ocp.spec.problem import Problem
from biped_ocp.spec.urdf_reduce import expand_user

FieldProblems = list[tuple[tuple, str]]


def _resolve(base_dir: Path, relative: str) -> Path:
    p = expand_user(relative)
    return p if p.is_absolute() else base_dir / p


def reference_problems(problem: Problem, base_dir: Path) -> FieldProblems:
    """Build the reference motion as ``run`` does; its refusals become field-path errors."""
    ref = problem.reference
    try:
        problem_reference(problem, base_dir)
    except UserError as exc:  # a gait file that cannot be used
        text = str(exc)
        if "harmonic" in text:
            text += f" (reference.n_harmonics is {ref.n_harmonics})"
        field = ("reference", "file") if getattr(ref, "file", None) else ("reference",)
        shown = f"value {ref.file!r}: " if getattr(ref, "file", None) else "the shipped gait cycle: "
        return [(field, shown + text)]
    except ValueError as exc:  # an argument the reference refuses (ranges too narrow for clipping...)
        return [(("reference",), f"the reference motion cannot be built: {exc}")]
    return []


def catalog_problems(problem: Problem, base_dir: Path) -> FieldProblems:
    """Catalog keys of the actuators: known, and gearheads that fit their motors."""
    out: FieldProblems = []
    act = problem.actuators
    keyed = [(g, a) for g, a in act.joints.items() if isinstance(a.motor, str) or isinstance(a.gearhead, str)]
    for g, joint in keyed:
        try:
            resolve_units(joint, catalog_path=_resolve(base_dir, act.catalog) if act.catalog else None)
        except UserError as exc:
            text = str(exc)
            if text.startswith("catalog file"):  # the catalog itself is unusable: say so once, at its key
                out.append((("actuators", "catalog"), f"value {act.catalog!r}: {text}"))
                break
            field = "motor" if "motor" in text[:24].lower() else "gearhead"
            value = getattr(joint, field)
            shown = repr(value) if isinstance(value, str) else "explicit parameters"
            out.append((("actuators", "joints", g, field), f"value {shown}: {text}"))
    return out


def driver_problems(problem: Problem) -> FieldProblems:
    """The motor driver: a known model, a supply within its rated range."""
    act = problem.actuators
    if act.driver is None:
        return []
    from biped_ocp.catalog.drivers import resolve_driver

    try:
        resolve_driver(act.driver, act.supply_voltage_v)
    except UserError as exc:
        return [(("actuators", "driver"), str(exc))]
    return []


def mount_problems(problem: Problem, base_dir: Path) -> FieldProblems:
    """The links with their mounted units' net masses: each still a body (at least 1 g, a physical inertia)."""
    robot, act = problem.robot, problem.actuators
    if not any(j.actuator_mount is not None for j in robot.joints):
        return []
    catalog = _resolve(base_dir, act.catalog) if act.catalog else None
    try:
        by_group = {g: resolve_units(a, catalog_path=catalog) for g, a in act.joints.items()}
    except UserError:  # catalog_problems says why
        return []
    masses = unit_masses(robot, {j.name: by_group[j.group] for j in robot.joints if j.group in by_group})
    out: FieldProblems = []
    for k, link in enumerate(robot.links):
        try:
            body_inertia(link, masses)
        except UserError as exc:
            out.append((("robot", "links", k, "mass_kg"), f"value {link.mass_kg:g} kg: {exc}"))
    return out


def build_problems(problem: Problem, base_dir: str | Path) -> FieldProblems:
    """Every build-time check of a validated problem (empty: the model can be built)."""
    base = Path(base_dir)
    return (reference_problems(problem, base) + catalog_problems(problem, base) + driver_problems(problem)
            + mount_problems(problem, base))
