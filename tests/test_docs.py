"""The guides in docs/ cannot go stale: every reference table is the schema's, every worked example
is re-run (its cheap command) and its output compared within the tolerances of docs/build.py."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_SPEC = importlib.util.spec_from_file_location("docs_build", ROOT / "docs" / "build.py")
build = importlib.util.module_from_spec(_SPEC)
sys.modules["docs_build"] = build  # its dataclasses look their module up
_SPEC.loader.exec_module(build)


@pytest.mark.parametrize("name", sorted(build.REFERENCES))
def test_reference_is_the_schemas(name):
    assert build.current("reference", name) == build.reference(name), f"stale: run python docs/build.py --only {name}"


@pytest.mark.parametrize("name", sorted(build.EXAMPLES))
def test_worked_example_reproduces(name):
    problems = build.same_output(build.current("example", name), build.run_example(name))
    assert not problems, f"docs example {name} changed (python docs/build.py --only {name} rewrites it): {problems}"


def test_same_output_tolerances():
    a = "margin +0.068 (binding knee: rms_torque), 1,813,110 candidates in 2.9 s, 53.8 jobs/min, sum 9.874e-10"
    assert build.same_output(a, a.replace("+0.068", "+0.069").replace("2.9 s", "40.1 s")
                             .replace("53.8", "12.0").replace("9.874e-10", "9.875e-10")) == []
    assert build.same_output(a, a.replace("+0.068", "+0.075")) == ["+0.068 -> +0.075"]
    assert build.same_output(a, a.replace("rms_torque", "supply_voltage"))[0].startswith("text differs")


def test_every_guide_is_linked_from_the_readme():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for guide in sorted((ROOT / "docs").glob("*.md")):
        assert f"(docs/{guide.name})" in readme, guide.name
