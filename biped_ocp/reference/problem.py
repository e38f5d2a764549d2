"""The six-joint reference motion a validated problem asks for (hopping profile or gait file)."""

from __future__ import annotations

from pathlib import Path

from biped_ocp.reference.hopping import hopping_reference
from biped_ocp.reference.running import running_reference
from biped_ocp.reference.series import ReferenceMotion
from biped_ocp.spec.problem import HoppingReference, Problem

#: Joint groups the shipped reference motions define (per leg, in this order).
REFERENCE_GROUPS = ("hip", "knee", "ankle")


def group_ranges_deg(problem: Problem) -> list[tuple[float, float]]:
    """Joint range [deg] of each of :data:`REFERENCE_GROUPS` (the first joint of the group that has one)."""
    ranges: dict[str, tuple[float, float]] = {}
    for j in problem.robot.joints:
        if j.group and j.range_deg is not None:
            ranges.setdefault(j.group, tuple(j.range_deg))
    return [ranges.get(g, (-180.0, 180.0)) for g in REFERENCE_GROUPS]


def problem_reference(problem: Problem, base_dir: str | Path) -> ReferenceMotion:
    """The problem's reference for the six joints (hip, knee, ankle of two legs), before any row selection.

    Groups a hopping problem does not name take the default postures of :class:`HoppingReference`;
    a relative gait-file path resolves against ``base_dir``.

    Raises
    ------
    biped_ocp.errors.UserError
        A gait file that cannot be used.
    ValueError
        An argument the reference refuses.
    """
    ref = problem.reference
    ranges = group_ranges_deg(problem)
    if isinstance(ref, HoppingReference):
        defaults = HoppingReference()
        return hopping_reference([ref.q1_deg.get(g, defaults.q1_deg[g]) for g in REFERENCE_GROUPS],
                                 [ref.q2_deg.get(g, defaults.q2_deg[g]) for g in REFERENCE_GROUPS],
                                 ref.cycle_s, turnaround_s=ref.turnaround_s, start_at=ref.start,
                                 n_harmonics=ref.n_harmonics, joint_ranges_deg=ranges)
    path = None
    if ref.file:
        path = Path(ref.file).expanduser()
        path = path if path.is_absolute() else Path(base_dir) / path
    return running_reference(path, ref.cycle_s, n_harmonics=ref.n_harmonics, clip_to_range=ref.clip_to_range,
                             joint_ranges_deg=ranges)
