"""Property-based problem overrides: exit 0 implies a plausible result (or an infeasible design
with its reason); anything else is refused with a user error or judged failed / implausible.

The overrides change plant parameters only (entries of ``p`` in :mod:`biped_ocp.model.plant`:
lever ratios, springs, transmission damping, motor and gearhead constants) and a plausibility
threshold, so that no example recompiles anything (contact parameters are in ``p`` too, but step 1's
rigid robot compiles its contact law in; a new one costs about a minute). Values are drawn
log-uniformly over the schema's physical range and a decade beyond it on either side, on a short
motion (one hopping cycle, 0.32 s). Each example goes through the public loader and
:func:`biped_ocp.api.pipeline` (without the tolerance re-run), and its exit code is the CLI's
(:func:`biped_ocp.cli.problem_cmd._exit_code`). A result with exit 0 is checked against physical
bounds computed here from the problem's own units, independently of the plausibility checks:
finite signals, no body point deeper than 2 cm, no motor current above 4 U / R or speed above
3 U / k_e.

Derandomized: the same examples every run, no example database.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from biped_ocp import api
from biped_ocp.cli.problem_cmd import _exit_code
from biped_ocp.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"
SHORT = "pipeline.duration_s=0.32"
GROUPS = ("hip", "knee", "ankle")
#: Examples of the default run (about 1-3 s each on the 2 shared cores); ``slow``: ten times as many.
EXAMPLES = 24

# (path below actuators.joints.<group>, lower, upper) of the schema's range; drawn log-uniformly
UNIT_PARAMETERS: tuple[tuple[str, float, float], ...] = (
    ("lever_ratio", 0.01, 100.0),
    ("stiffness_nm_per_rad", 0.1, 3.0e5),
    ("damping_nm_s_per_rad", 1.0e-4, 500.0),
    ("motor.resistance_ohm", 1.0e-3, 1.0e3),
    ("motor.rotor_inertia_kg_m2", 1.0e-10, 1.0e-2),
    ("motor.viscous_damping_nm_s_per_rad", 1.0e-8, 0.1),
    ("gearhead.ratio", 1.0, 1.0e4),
    ("gearhead.efficiency", 0.05, 1.0),
    ("gearhead.inertia_kg_m2", 1.0e-10, 1.0e-2),
)


def _log_uniform(lo: float, hi: float, beyond: float = 1.0):
    """Floats between lo / 10**beyond and hi * 10**beyond, uniform in log10, 4 significant digits."""
    return st.floats(math.log10(lo) - beyond, math.log10(hi) + beyond).map(lambda e: float(f"{10.0 ** e:.4g}"))


@st.composite
def overrides(draw) -> list[str]:
    out = []
    for _ in range(draw(st.integers(1, 3))):
        group = draw(st.sampled_from(GROUPS))
        which = draw(st.integers(0, len(UNIT_PARAMETERS)))
        if which == len(UNIT_PARAMETERS):  # k_t and k_e together: one constant in SI
            value = draw(_log_uniform(1.0e-4, 10.0))
            out += [f"actuators.joints.{group}.motor.torque_constant_nm_per_a={value!r}",
                    f"actuators.joints.{group}.motor.back_emf_constant_v_s_per_rad={value!r}"]
        else:
            path, lo, hi = UNIT_PARAMETERS[which]
            out.append(f"actuators.joints.{group}.{path}={draw(_log_uniform(lo, hi))!r}")
    if draw(st.booleans()):
        out.append(f"checks.plausibility.ground_penetration_factor={draw(_log_uniform(0.1, 1000.0))!r}")
    return out


def _physical_bounds_hold(outcome) -> None:
    """What a result with exit 0 must satisfy, from the problem's own units (not from the checks)."""
    res, biped = outcome.result, outcome.biped
    for traj in (res.stiff, res.elastic):
        for name, arr in traj.signals.items():
            assert np.all(np.isfinite(np.asarray(arr, dtype=float))), f"non-finite {name} with status ok"
        assert float(np.min(traj["skeleton_z"])) >= -0.02, "a body point deeper than 2 cm with status ok"
    supply = biped.supply_voltage
    for joint, unit in zip(biped.actuated, biped.units):
        current = float(np.max(np.abs(res.elastic.column("current", joint))))
        speed = float(np.max(np.abs(res.elastic.column("motor_speed", joint))))
        assert current <= 4.0 * supply / unit.motor.resistance, (joint, current)
        assert speed <= 3.0 * supply / unit.motor.back_emf_constant, (joint, speed)


def _check(ovs: list[str]) -> str:
    try:
        loaded = api.load(HOPPING, [SHORT, *ovs])
    except UserError as exc:
        assert str(exc).strip() and "Traceback" not in str(exc)
        return "refused"
    outcome = api.pipeline(loaded, convergence=False)
    v = outcome.verdicts
    assert v.status in ("ok", "failed", "implausible"), v.status
    code = _exit_code(outcome, require_feasible=False)
    if code == 0:
        assert v.status == "ok"
        assert v.design in ("feasible", "infeasible", "not rated"), v.design
        if v.design == "infeasible":
            bad = [c.name for c in v.design_checks if c.passed is False]
            assert bad and all(name in v.design_reason for name in bad), v.design_reason
        if v.design == "not rated":  # the units lack a mandatory rating: said, never passed
            assert "no rating for" in v.design_reason, v.design_reason
        _physical_bounds_hold(outcome)
        return v.design
    assert code == 1 and v.status != "ok"
    failed = [c.name for c in v.plausibility if c.passed is False]
    assert (failed or v.status == "failed") and all(name in v.status_reason for name in failed), v.status_reason
    return v.status


def _settings(slow: bool):
    return settings(max_examples=EXAMPLES * (10 if slow else 1), deadline=None, database=None,
                    derandomize=not slow, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@_settings(slow=False)
@given(overrides())
def test_exit_0_means_plausible_or_infeasible_with_reason(ovs):
    _check(ovs)


@pytest.mark.slow
@_settings(slow=True)
@given(overrides())
def test_exit_0_means_plausible_many(ovs):
    _check(ovs)
