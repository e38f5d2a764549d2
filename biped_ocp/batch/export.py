"""The results table of a sweep: flat rows, CSV and (with pyarrow) Parquet, written atomically."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Iterable

#: Columns that depend on the machine and the run, not on the design (left out when comparing runs).
TIMING_COLUMNS = ("wall_s", "worker", "rss_mb", "attempts", "finished_at")
_FIRST = ("idx", "id", "kind", "status", "feasible", "margin", "binding", "mass_kg", "energy_j", "error")


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(value, list):
        out[prefix] = json.dumps(value)
    else:
        out[prefix] = value


def flat_rows(rows: Iterable[dict[str, Any]], timing: bool = True) -> list[dict[str, Any]]:
    """Store rows as flat dicts: the fixed columns, ``param.<axis>`` and ``fig.<figure path>``."""
    out = []
    for r in rows:
        flat: dict[str, Any] = {k: r.get(k) for k in _FIRST}
        for k, v in r["params"].items():
            flat[f"param.{k}"] = v
        _flatten("fig", r["figures"], flat)
        if timing:
            for k in TIMING_COLUMNS:
                flat[k] = r.get(k)
        out.append(flat)
    return out


def _columns(flat: list[dict[str, Any]]) -> list[str]:
    cols: dict[str, None] = {}
    for r in flat:
        for k in r:
            cols.setdefault(k, None)
    return list(cols)


def _atomic(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_csv(rows: Iterable[dict[str, Any]], path: str | Path) -> Path:
    """The results table as CSV (replaced atomically when complete)."""
    path = Path(path)
    flat = flat_rows(rows)
    tmp = _atomic(path)
    with tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=_columns(flat), restval="")
        writer.writeheader()
        for r in flat:
            writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
    os.replace(tmp, path)
    return path


def write_parquet(rows: Iterable[dict[str, Any]], path: str | Path) -> Path | None:
    """The results table as Parquet if pyarrow is installed (None otherwise)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    path = Path(path)
    flat = flat_rows(rows)
    cols = _columns(flat)
    data = {}
    for c in cols:
        values = [r.get(c) for r in flat]
        kinds = {type(v) for v in values if v is not None}
        if len(kinds) > 1 and not kinds <= {int, float}:
            values = [None if v is None else str(v) for v in values]
        data[c] = values
    tmp = _atomic(path)
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)
    return path
