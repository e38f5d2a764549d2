"""Cross-field checks of a validated problem: everything one field alone cannot tell.

Checks that need the catalog or the reference data (catalog keys, gearhead fit, the driver model,
building the reference motion from a gait file) are not here, since the spec layer imports nothing
above it: they run when the model is built (:func:`biped_ocp.model.build_checks.build_problems`,
also run by ``validate`` and every command through :func:`biped_ocp.api.load`) and come back as
the same file:line errors through :meth:`biped_ocp.spec.loader.LoadedProblem.located`.

Each check returns ``(field path, message)`` pairs; the loader adds file and line.

"""

from __future__ import annotations

from typing import TYPE_CHECKING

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
    return out


def _check_ocp_design(loaded: "LoadedProblem") -> Problem:
    ocp = loaded.problem.ocp
    if ocp is None:
        return []
    out = [] if ocp.design is None else \
        [(("ocp", "design", *loc), msg) for loc, msg in ocp.design.group_problems(_groups(loaded))]
    if ocp.retarget is not None:
        out += [(("ocp", "retarget", *loc), msg) for loc, msg in ocp.retarget.group_problems(_groups(loaded))]
        if not isinstance(loaded.problem.reference, RunningReference):
            out.append((("reference", "kind"), f"value {loaded.problem.reference.kind!r}: ocp.retarget retargets a "
                        "gait file; allowed: 'running'"))
    return out


CHECKS = (_check_robot, _check_groups, _check_sampling, _check_reference, _check_ocp_design)


def cross_field_problems(loaded: "LoadedProblem") -> Problem:
    """Run every cross-field check; returns all problems found (empty when the problem is sound)."""
    out: Problem = []
    for check in CHECKS:
        out.extend(check(loaded))
    return out
