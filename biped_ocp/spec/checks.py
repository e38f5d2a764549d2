"""Cross-field checks of a validated problem: everything one field alone cannot tell.

Each check returns ``(field path, message)`` pairs; the loader adds file and line.

Layering note: the reference check builds the reference motion with
:mod:`biped_ocp.reference` and the catalog check resolves catalog keys with
:mod:`biped_ocp.model.units`, exactly as ``run`` does, so that ``validate`` refuses what ``run``
would. Both import layers above ``spec``; they are imported lazily here until those build-time
checks move into model building (issue 7) and come back as the same field-path errors.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from biped_ocp.errors import UserError
from biped_ocp.spec.problem import HoppingReference, RunningReference

if TYPE_CHECKING:
    from biped_ocp.spec.loader import LoadedProblem

Problem = list[tuple[tuple, str]]


def _groups(loaded: "LoadedProblem") -> list[str]:
    return sorted({j.group for j in loaded.problem.robot.joints if j.group})


def _check_groups(loaded: "LoadedProblem") -> Problem:
    p = loaded.problem
    groups = _groups(loaded)
    out: Problem = []
    have = sorted(p.actuators.joints)
    for g in groups:
        if g not in p.actuators.joints:
            out.append((("actuators", "joints"), f"no actuator for the robot's joint group {g!r}; "
                        f"allowed: exactly the groups {groups}, got {have}"))
    for g in have:
        if g not in groups:
            out.append((("actuators", "joints", g), f"group {g!r} is not a joint group of robot "
                        f"{p.robot.name!r}; allowed: {groups}"))
    for label, gains in (("stiff_pd", p.pipeline.stiff_pd), ("motor_pd", p.pipeline.motor_pd)):
        for part in ("kp", "kd"):
            keys = sorted(getattr(gains, part))
            if keys != groups:
                out.append((("pipeline", label, part), f"value {keys}: gains must be given for exactly the "
                            f"groups {groups}"))
    for spring in p.actuators.biarticular:
        bad = [g for g in spring.joints if g not in groups]
        if bad:
            out.append((("actuators", "biarticular"), f"spring {spring.name!r} spans {bad}, which are not "
                        f"joint groups; allowed: {groups}"))
    return out


def _check_robot(loaded: "LoadedProblem") -> Problem:
    if not loaded.problem.robot.contacts:
        return [(("robot", "contacts"), "the robot has no contact points; allowed: at least one point per foot "
                 "(hopping and running stand on the ground through them)")]
    return []


#: Fewest output samples a hopping turnaround must span: step 2 differentiates theta_c sampled at
#: the output step, which cannot follow a reversal shorter than two samples.
MIN_TURNAROUND_SAMPLES = 2


def _check_sampling(loaded: "LoadedProblem") -> Problem:
    p = loaded.problem
    ref = p.reference
    step = p.pipeline.integrator.output_step_s
    if isinstance(ref, HoppingReference) and ref.turnaround_s < MIN_TURNAROUND_SAMPLES * step:
        return [(("reference", "turnaround_s"), f"value {ref.turnaround_s:g} s is shorter than "
                 f"{MIN_TURNAROUND_SAMPLES} output steps of pipeline.integrator.output_step_s = {step:g} s; allowed: "
                 f"at least {MIN_TURNAROUND_SAMPLES * step:g} s, or a shorter output step")]
    return []


def _group_ranges_deg(loaded: "LoadedProblem") -> list[tuple[float, float]]:
    """Joint ranges of (hip, knee, ankle), as ``run`` passes them to the reference (pipeline.run)."""
    ranges: dict[str, tuple[float, float]] = {}
    for j in loaded.problem.robot.joints:
        if j.group and j.range_deg is not None:
            ranges.setdefault(j.group, tuple(j.range_deg))
    return [ranges.get(g, (-180.0, 180.0)) for g in ("hip", "knee", "ankle")]


def _build_reference(loaded: "LoadedProblem") -> Problem:
    """Build the reference motion as ``run`` does; its refusals become field-path errors."""
    try:
        from biped_ocp.reference import hopping_reference, running_reference
    except ImportError:  # pragma: no cover - while the reference package is being split
        return []
    ref = loaded.problem.reference
    ranges = _group_ranges_deg(loaded)
    try:
        if isinstance(ref, HoppingReference):
            hopping_reference([ref.q1_deg.get(g, 0.0) for g in ("hip", "knee", "ankle")],
                              [ref.q2_deg.get(g, 0.0) for g in ("hip", "knee", "ankle")], ref.cycle_s,
                              turnaround_s=ref.turnaround_s, n_harmonics=ref.n_harmonics, start_at=ref.start,
                              joint_ranges_deg=ranges)
        else:
            running_reference(loaded.resolve(ref.file) if ref.file else None, ref.cycle_s,
                              n_harmonics=ref.n_harmonics, clip_to_range=ref.clip_to_range, joint_ranges_deg=ranges)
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


def _check_reference(loaded: "LoadedProblem") -> Problem:
    p = loaded.problem
    out: Problem = []
    ref = p.reference
    if ref.kind != p.motion.kind:
        out.append((("reference", "kind"), f"value {ref.kind!r} does not match motion.kind {p.motion.kind!r}; "
                    f"allowed: {p.motion.kind!r}"))
    if isinstance(ref, HoppingReference):
        groups = _groups(loaded)
        ranges = {}
        for j in p.robot.joints:
            if j.group and j.range_deg is not None:
                ranges.setdefault(j.group, j.range_deg)
        for label in ("q1_deg", "q2_deg"):
            q = getattr(ref, label)
            if sorted(q) != groups:
                out.append((("reference", label), f"value {sorted(q)}: give exactly the groups {groups}"))
                continue
            for g, val in q.items():
                lo, hi = ranges.get(g, (-360.0, 360.0))
                if not lo <= val <= hi:
                    out.append((("reference", label, g), f"value {val} deg is outside the joint range; "
                                f"allowed: {lo} .. {hi} deg"))
    if isinstance(ref, RunningReference) and ref.file is not None:
        path = loaded.resolve(ref.file)
        if not path.exists():
            out.append((("reference", "file"), f"value {ref.file!r}: reference file not found at {path}; "
                        "allowed: a CSV of the shipped gait form (relative to the problem file)"))
    if not out:
        out.extend(_build_reference(loaded))
    return out


def _check_catalog_keys(loaded: "LoadedProblem") -> Problem:
    p = loaded.problem
    out: Problem = []
    keyed = [(g, a) for g, a in p.actuators.joints.items() if isinstance(a.motor, str) or isinstance(a.gearhead, str)]
    if not keyed:
        return out
    try:
        from biped_ocp.model.units import resolve_units
    except ImportError:  # pragma: no cover
        return out
    for g, act in keyed:
        try:
            resolve_units(act, catalog_path=loaded.resolve(p.actuators.catalog) if p.actuators.catalog else None)
        except UserError as exc:
            text = str(exc)
            if text.startswith("catalog file"):  # the catalog itself is unusable: say so once, at its key
                out.append((("actuators", "catalog"), f"value {p.actuators.catalog!r}: {text}"))
                break
            field = "motor" if "motor" in text[:24].lower() else "gearhead"
            value = getattr(act, field)
            shown = repr(value) if isinstance(value, str) else "explicit parameters"
            out.append((("actuators", "joints", g, field), f"value {shown}: {text}"))
    return out


CHECKS = (_check_robot, _check_groups, _check_sampling, _check_reference, _check_catalog_keys)


def cross_field_problems(loaded: "LoadedProblem") -> Problem:
    """Run every cross-field check; returns all problems found (empty when the problem is sound)."""
    out: Problem = []
    for check in CHECKS:
        out.extend(check(loaded))
    return out
