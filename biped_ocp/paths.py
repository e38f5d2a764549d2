"""Where the project's shipped files live (catalogs/, problems/, package data)."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: Package data shipped inside the wheel (gait reference data with attribution).
DATA_DIR = PACKAGE_DIR / "data"
#: Project root of a source checkout / editable install.
PROJECT_ROOT = PACKAGE_DIR.parent


def catalog_dir() -> Path:
    """Directory of the shipped maxon catalogs (``$BIPED_OCP_CATALOG_DIR`` overrides)."""
    env = os.environ.get("BIPED_OCP_CATALOG_DIR")
    return Path(env) if env else PROJECT_ROOT / "catalogs"


def problems_dir() -> Path:
    """Directory of the shipped problem files."""
    return PROJECT_ROOT / "problems"
