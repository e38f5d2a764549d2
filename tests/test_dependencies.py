"""Every third-party module the package imports comes from a distribution pyproject.toml declares: a
plain ``pip install -e .`` runs every verb (a module that only a test extra pulls in, such as PyYAML
through Dask, would fail there with ModuleNotFoundError after minutes of work). Optional extras are
allowed where the import is guarded, in the modules listed here."""

from __future__ import annotations

import ast
import re
import sys
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "biped_ocp"
#: module -> the optional extra that declares it (the import is guarded where it is used)
OPTIONAL = {"pyarrow": "parquet", "dask": "batch", "distributed": "batch"}
#: modules whose distribution metadata does not name them, or that a declared distribution provides
#: in lock-step with itself: module -> the declared distribution
PROVIDED_BY = {"pinocchio": "pin", "pydantic_core": "pydantic"}


def _requirement_names(reqs: list[str]) -> set[str]:
    """Distribution names of requirement strings, with the extras of ``name[extra]`` (``dask[distributed]``
    installs ``distributed``)."""
    out = set()
    for r in reqs:
        m = re.match(r"\s*([A-Za-z0-9_.-]+)(?:\[([^\]]+)\])?", r)
        out.add(m.group(1).lower().replace("_", "-"))
        out.update(x.strip().lower() for x in (m.group(2) or "").split(",") if x.strip())
    return out


def _imported_top_modules() -> dict[str, set[str]]:
    """Top-level module name -> the package files that import it (every import statement, nested too)."""
    out: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                out.setdefault(name.split(".")[0], set()).add(str(path.relative_to(ROOT)))
    return out


def test_every_imported_distribution_is_declared():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    declared = _requirement_names(meta["dependencies"])
    extras = {k: _requirement_names(v) for k, v in meta["optional-dependencies"].items()}
    dists = packages_distributions()
    missing = []
    for module, files in sorted(_imported_top_modules().items()):
        if module == "biped_ocp" or module in sys.stdlib_module_names:
            continue
        if module in OPTIONAL:
            if module.replace("_", "-") not in extras.get(OPTIONAL[module], set()):
                missing.append(f"{module} (optional) not in the {OPTIONAL[module]!r} extra")
            continue
        names = {d.lower().replace("_", "-") for d in dists.get(module, [])} | (
            {PROVIDED_BY[module]} if module in PROVIDED_BY else set())
        if not names & declared:
            missing.append(f"{module} (distribution {sorted(names) or 'not installed'}) in {sorted(files)}")
    assert not missing, "imported but not declared in pyproject.toml dependencies: " + "; ".join(missing)
