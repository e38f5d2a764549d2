"""The one JSON writer: NaN and +/-inf as null, with a note naming each replaced value."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

# ------------------------------------------------------------------------------------------ JSON


def to_jsonable(obj: Any, path: str = "", non_finite: dict[str, str] | None = None) -> Any:
    """Plain-Python copy of ``obj`` for strict JSON (the tool's one rule for non-finite numbers).

    Parameters
    ----------
    obj : any
        Dataclasses, mappings, sequences, numpy arrays and scalars, str, None.
    path : str
        Dotted path of ``obj`` in the document (for the note on non-finite values).
    non_finite : dict, optional
        Filled with ``path -> "nan" | "inf" | "-inf"`` for every non-finite float replaced by None.

    Returns
    -------
    any
        Dicts with str keys, lists, bool, int, float, str and None only.
    """
    def sub(key: Any) -> str:
        return f"{path}.{key}" if path else str(key)

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name), sub(f.name), non_finite) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v, sub(k), non_finite) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), path, non_finite)
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v, sub(i), non_finite) for i, v in enumerate(obj)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isfinite(x):
            return x
        if non_finite is not None:
            non_finite[path] = "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_document(obj: Any) -> dict[str, Any] | Any:
    """``obj`` as strict JSON data; a mapping gets a ``"non_finite"`` note when values were replaced.

    Parameters
    ----------
    obj : any

    Returns
    -------
    any
        See :func:`to_jsonable`; for a mapping with non-finite values, the key ``"non_finite"``
        maps each replaced value's dotted path to ``"nan"``, ``"inf"`` or ``"-inf"``.
    """
    notes: dict[str, str] = {}
    data = to_jsonable(obj, "", notes)
    if notes and isinstance(data, dict):
        data["non_finite"] = notes
    return data


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as strict, indented JSON (atomically: a temporary file renamed into place).

    Non-finite numbers follow :func:`json_document`: ``null`` plus a ``"non_finite"`` note.

    Parameters
    ----------
    path : str or Path
    obj : any

    Returns
    -------
    Path
    """
    path = Path(path)
    text = json.dumps(json_document(obj), indent=2, allow_nan=False)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path

