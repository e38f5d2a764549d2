"""Saving and loading sizing results (CSV, Parquet + JSON, never pickle)."""

from __future__ import annotations

import csv
import gzip
import json
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from biped_ocp.sizing.options import (
    CHECKS,
    DerivativeFilter,
    SizingOptions,
)
from biped_ocp.sizing.result import (
    COLUMN_UNITS,
    CandidateSignals,
    ColumnTable,
    SizingResult,
    _binding_names,
    _chunks,
    _json_number,
    empty_table,
)

CSV_TEXT_COLUMNS = ("joint", "motor", "gearhead", "binding")


def write_candidates_csv(
    result: SizingResult,
    path: str | Path,
    rows: np.ndarray | None = None,
    *,
    digits: int = 17,
    columns: Sequence[str] | None = None,
) -> Path:
    """Write candidate rows (all, or ``rows`` in that order) to CSV with names and units in the header.

    Columns: joint, motor, gearhead, binding, then the numeric columns of the table (all, or those
    named in ``columns``) as ``name [unit]`` (``feasible`` as 0/1), with ``digits`` significant
    digits (17: exact round trip). Non-finite values are written ``nan`` / ``inf`` / ``-inf``.
    A path ending in ``.gz`` is written gzip-compressed.
    """
    path = Path(path)
    rows = np.arange(len(result)) if rows is None else np.asarray(rows)
    numeric = [n for n in result.table.names if n not in ("joint", "motor", "gearhead", "binding", "missing")]
    if columns is not None:
        numeric = [n for n in numeric if n in columns]
    header = list(CSV_TEXT_COLUMNS) + [f"{n} [{COLUMN_UNITS[n]}]" if n in COLUMN_UNITS else n for n in numeric]
    t = result.table[rows]
    values = [
        np.asarray(result.joints, dtype=object)[t["joint"]].tolist(),
        np.asarray(result.motors, dtype=object)[t["motor"]].tolist(),
        np.asarray(result.gearheads, dtype=object)[t["gearhead"]].tolist(),
        _binding_names(t).tolist(),
    ]
    values += [t[n].astype(int).tolist() if n == "feasible" else t[n].tolist() for n in numeric]
    fmt = ",".join(["%s"] * len(CSV_TEXT_COLUMNS) + ["%d" if n == "feasible" else f"%.{digits}g" for n in numeric])
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "wt", encoding="utf-8", **({"compresslevel": 1} if path.suffix == ".gz" else {})) as handle:
        handle.write(",".join(header) + "\n")
        for part in _chunks(rows.size, 100_000):
            lines = [fmt % row for row in zip(*(c[part] for c in values))]
            handle.write("\n".join(lines) + "\n" if lines else "")
    return path


def write_candidates_table(result: SizingResult, stem: str | Path, rows: np.ndarray | None = None) -> Path:
    """Every numeric column of candidate ``rows`` (all by default, in that order), compactly.

    Parquet (``<stem>.parquet``, full double precision; joint, motor, gearhead and binding as
    dictionary-encoded strings; units in the field metadata) when pyarrow is installed (the
    ``parquet`` extra), else gzip CSV (``<stem>.csv.gz``, 7 significant digits). The 1.8 million
    rows of the MGDB screen take about 1 s and 0.1 GB as Parquet against 20 s and 1.7 GB as CSV.

    Returns
    -------
    Path
        The file written.
    """
    stem = Path(stem)
    rows = np.arange(len(result)) if rows is None else np.asarray(rows)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return write_candidates_csv(result, stem.with_name(stem.name + ".csv.gz"), rows, digits=7)
    t = result.table[rows]
    codes = _binding_codes(t)
    labels = sorted(set(codes.tolist()))
    arrays = {
        "joint": pa.DictionaryArray.from_arrays(t["joint"].astype(np.int32), list(result.joints)),
        "motor": pa.DictionaryArray.from_arrays(t["motor"].astype(np.int32), list(result.motors)),
        "gearhead": pa.DictionaryArray.from_arrays(t["gearhead"].astype(np.int32), list(result.gearheads)),
        "binding": pa.DictionaryArray.from_arrays(
            np.searchsorted(labels, codes).astype(np.int32), _binding_labels(labels)
        ),
    }
    fields = [pa.field(name, arrays[name].type) for name in CSV_TEXT_COLUMNS]
    for name in result.table.names:
        if name in ("joint", "motor", "gearhead", "binding", "missing"):
            continue
        arrays[name] = pa.array(t[name])
        fields.append(pa.field(name, arrays[name].type, metadata={"unit": COLUMN_UNITS.get(name, "1")}))
    table = pa.Table.from_arrays([arrays[f.name] for f in fields], schema=pa.schema(fields))
    path = stem.with_name(stem.name + ".parquet")
    pq.write_table(table, path, compression="zstd")
    return path


def _binding_codes(t: ColumnTable) -> np.ndarray:
    """One integer per row: the binding check index, or 1000 + the missing-data bit mask."""
    return np.where(t["missing"] != 0, 1000 + t["missing"].astype(np.int32), t["binding"].astype(np.int32))


def _binding_labels(codes: Sequence[int]) -> list[str]:
    out = []
    for code in codes:
        if code >= 1000:
            mask = code - 1000
            out.append("missing data: " + "+".join(c for k, c in enumerate(CHECKS) if mask >> k & 1))
        else:
            out.append(CHECKS[code])
    return out


def save_sizing_result(result: SizingResult, directory: str | Path) -> tuple[Path, Path]:
    """Write ``candidates.csv`` (every row) and ``sizing.json`` (names, options, demands) to ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    csv_path = write_candidates_csv(result, directory / "candidates.csv")
    meta = {
        "format": "biped_ocp.sizing/1",
        "joints": list(result.joints),
        "motors": list(result.motors),
        "gearheads": list(result.gearheads),
        "checks": list(CHECKS),
        "options": asdict(result.options),
        "demands": list(result.demands),
        "catalog_description": result.catalog_description,
        "candidates": len(result),
        "feasible": result.n_feasible,
    }
    json_path = directory / "sizing.json"
    json_path.write_text(json.dumps(meta, indent=2, default=_json_number), encoding="utf-8")
    return csv_path, json_path


def load_sizing_result(directory: str | Path) -> SizingResult:
    """Read what :func:`save_sizing_result` wrote."""
    directory = Path(directory)
    meta = json.loads((directory / "sizing.json").read_text(encoding="utf-8"))
    opts = dict(meta["options"])
    opts["derivative_filter"] = DerivativeFilter(**opts["derivative_filter"])
    result_names = {"joint": meta["joints"], "motor": meta["motors"], "gearhead": meta["gearheads"]}
    with (directory / "candidates.csv").open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = [h.split(" [")[0] for h in next(reader)]
        rows = list(reader)
    table = empty_table(len(rows))
    cols = list(zip(*rows)) if rows else [[] for _ in header]
    for name, values in zip(header, cols):
        if name in result_names:
            lookup = {n: i for i, n in enumerate(result_names[name])}
            table[name][:] = [lookup[v] for v in values]
        elif name == "binding":
            table["binding"][:], table["missing"][:] = _parse_binding(values)
        else:
            table[name][:] = np.array(values, dtype=float)
    return SizingResult(
        joints=tuple(meta["joints"]),
        motors=tuple(meta["motors"]),
        gearheads=tuple(meta["gearheads"]),
        table=table,
        options=SizingOptions(**opts),
        demands=tuple(meta["demands"]),
        catalog_description=meta.get("catalog_description", ""),
    )


def _parse_binding(values: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    binding = np.zeros(len(values), dtype=np.int8)
    missing = np.zeros(len(values), dtype=np.int16)
    for i, text in enumerate(values):
        if text.startswith("missing data: "):
            for name in text[len("missing data: ") :].split("+"):
                missing[i] |= 1 << CHECKS.index(name)
        else:
            binding[i] = CHECKS.index(text)
    return binding, missing


def write_signals_csv(signals: Sequence[CandidateSignals], path: str | Path) -> Path:
    """Long-format CSV of candidate time series (one row per joint and sample)."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [
                "joint",
                "motor",
                "gearhead",
                "n_p",
                "time [s]",
                "motor_speed [rad/s]",
                "motor_torque [N m]",
                "current [A]",
                "voltage [V]",
                "gear_output_torque [N m]",
            ]
        )
        for s in signals:
            for k in range(s.time.size):
                writer.writerow(
                    [
                        s.joint,
                        s.motor,
                        s.gearhead,
                        repr(s.n_p),
                        repr(float(s.time[k])),
                        repr(float(s.motor_speed[k])),
                        repr(float(s.motor_torque[k])),
                        repr(float(s.current[k])),
                        repr(float(s.voltage[k])),
                        repr(float(s.gear_output_torque[k])),
                    ]
                )
    return path
