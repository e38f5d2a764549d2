"""Cross-field checks of a validated problem: everything one field alone cannot tell.

Each check returns ``(field path, message)`` pairs; the loader adds file and line.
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
        else:
            try:
                from biped_ocp.reference import load_gait_csv

                load_gait_csv(path)
            except ImportError:  # pragma: no cover
                pass
            except UserError as exc:
                out.append((("reference", "file"), str(exc)))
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


CHECKS = (_check_groups, _check_reference, _check_catalog_keys)


def cross_field_problems(loaded: "LoadedProblem") -> Problem:
    """Run every cross-field check; returns all problems found (empty when the problem is sound)."""
    out: Problem = []
    for check in CHECKS:
        out.extend(check(loaded))
    return out
