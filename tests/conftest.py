"""Shared fixtures: the shipped problems, loaded once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
#: ``pareto`` on a coarse front: three RE units on 16 intervals of a 30x softer contact (3 mm smoothing,
#: friction velocity 0.3 m/s), no continuation; the re-simulation's velocity and current tolerances
#: lifted to 100 % (this mesh does not resolve them: the tests check the command, not the mesh), its
#: angle and base tolerances the problem's
PARETO_TOY = ["pipeline.duration_s=0.7", "ocp.mesh.intervals=16", "ocp.settle_cycles=1", "ocp.continuation=[]",
              "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
              "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
              "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0, 4.0]", "pareto.points=3",
              "pareto.screen_margin=1.0"]


@pytest.fixture(scope="session")
def hopping_loaded():
    from biped_ocp.spec.loader import load_problem

    return load_problem(PROBLEMS / "biobiped1_hopping.yaml")


@pytest.fixture(scope="session")
def running_loaded():
    from biped_ocp.spec.loader import load_problem

    return load_problem(PROBLEMS / "biobiped1_running.yaml")


@pytest.fixture(scope="session")
def hopping_biped(hopping_loaded):
    from biped_ocp.model.biped import build_biped

    return build_biped(hopping_loaded.problem, hopping_loaded.base_dir)


@pytest.fixture(scope="session")
def running_biped(running_loaded):
    from biped_ocp.model.biped import build_biped

    return build_biped(running_loaded.problem, running_loaded.base_dir)


@pytest.fixture
def located_problem():
    """Check that a SpecError names ``field`` and ``allowed`` in one problem starting ``path:line: ``;
    returns that message."""
    import re

    def check(error, path: Path, field: str, allowed: str) -> str:
        hits = [m for m in error.problems if field in m and allowed in m]
        assert hits, f"no message names {field!r} and {allowed!r}:\n{error}"
        assert re.match(rf"{re.escape(str(path))}:\d+: ", hits[0]), f"no file:line: {hits[0]}"
        return hits[0]

    return check


@pytest.fixture(autouse=True)
def _progress_off_after_each_test():
    """No test leaves progress output enabled for the next one (the CLI's main() enables it)."""
    yield
    from biped_ocp import progress

    progress.disable()
    progress.set_callback(None)


@pytest.fixture(autouse=True)
def _own_store_of_optima(tmp_path_factory, monkeypatch):
    """Every test starts with an empty store of optima of its own (a stored optimum is an extra start:
    a test's result must not depend on what earlier tests or runs stored); subprocesses inherit it."""
    from biped_ocp.ocp.store import STORE_ENV

    monkeypatch.setenv(STORE_ENV, str(tmp_path_factory.mktemp("optima")))
