"""Gait cycle CSV files: strict reading with file:line errors, plausibility of units and signs."""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from biped_ocp.errors import ReferenceDataError

#: Column names of the gait CSV form (right leg, human conventions, degrees).
GAIT_PCT_COLUMN = "gait_cycle_pct"
GAIT_ANGLE_COLUMNS: tuple[str, str, str] = (
    "hip_flexion_r_deg",
    "knee_flexion_r_deg",
    "ankle_dorsiflexion_r_deg",
)
#: Optional column: right-leg vertical ground reaction force of the human in body weights.
GAIT_VGRF_COLUMN = "vgrf_r_bw_subject1"
#: Fewest data rows a gait CSV may have (one sample every 5 % of the cycle).
GAIT_MIN_SAMPLES = 21
#: Largest plausible |joint angle| in a gait CSV, deg.
GAIT_MAX_ABS_ANGLE_DEG = 180.0
#: Plausible range of the vertical GRF column, body weights (small negative force-plate noise allowed).
GAIT_VGRF_RANGE_BW: tuple[float, float] = (-0.1, 10.0)

_PCT_TOL = 1e-6  # tolerance on the 0 % and 100 % end points of gait_cycle_pct
#: Smallest plausible range of motion of the largest-moving joint over a gait cycle, deg. Human
#: walking and running move the knee 60-110 deg and the hip 40-60 deg per cycle; the same data in
#: radians span 1-2 "deg". Below this the file is refused as probably not in degrees.
GAIT_MIN_RANGE_OF_MOTION_DEG = 10.0
#: Knee flexion samples below this [deg] count as of the wrong sign: the human knee extends to about
#: -5 deg (hyperextension) at most, so a column mostly below -5 deg uses the robot's convention
#: (flexion negative) instead of the file's (flexion positive).
GAIT_KNEE_MIN_FLEXION_DEG = -5.0
#: Largest share of knee samples allowed below :data:`GAIT_KNEE_MIN_FLEXION_DEG`.
GAIT_KNEE_WRONG_SIGN_SHARE = 0.5
#: A decimal number as the gait form allows it: ASCII digits, optional sign, point and exponent
#: (``float()`` alone also takes ``1_0.5`` as 10.5, ``nan``, ``inf`` and non-ASCII digits).
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


@dataclass(frozen=True, eq=False)
class GaitCycle:
    """One gait cycle read from a CSV file, in the file's (human) conventions and units.

    Attributes
    ----------
    path : Path
        The file read.
    pct : ndarray, shape (n,)
        Gait cycle in %, strictly increasing from 0 to 100.
    hip_flexion_deg, knee_flexion_deg, ankle_dorsiflexion_deg : ndarray, shape (n,)
        Right-leg joint angles in deg; + = flexion, flexion, dorsiflexion.
    vgrf_bw : ndarray, shape (n,), or None
        Right-leg vertical ground reaction force in body weights, if the file has the column.
    lines : ndarray of int, shape (n,)
        Line number of each sample in the file (1 = header), for messages.
    """

    path: Path
    pct: NDArray[np.float64]
    hip_flexion_deg: NDArray[np.float64]
    knee_flexion_deg: NDArray[np.float64]
    ankle_dorsiflexion_deg: NDArray[np.float64]
    vgrf_bw: NDArray[np.float64] | None
    lines: NDArray[np.int64]

    @property
    def angles_deg(self) -> NDArray[np.float64]:
        """(hip_flexion, knee_flexion, ankle_dorsiflexion) as an (n, 3) array, deg."""
        return np.column_stack([self.hip_flexion_deg, self.knee_flexion_deg, self.ankle_dorsiflexion_deg])

    @property
    def closure_mismatch_deg(self) -> NDArray[np.float64]:
        """Angles at 100 % minus angles at 0 % per joint, deg (0 for a perfectly closed cycle)."""
        a = self.angles_deg
        return a[-1] - a[0]


def _data_error(path: Path, where: str, problem: str, allowed: str) -> ReferenceDataError:
    where_text = f", {where}" if where else ""
    return ReferenceDataError(f"reference data file '{path}'{where_text}: {problem}. Allowed: {allowed}.")


_FORM = (
    f"a comma-separated text file whose first line names the columns {GAIT_PCT_COLUMN}, "
    f"{', '.join(GAIT_ANGLE_COLUMNS)} (other columns are ignored, {GAIT_VGRF_COLUMN} is used "
    "if present), followed by one row of numbers per sample"
)


def load_gait_csv(path: str | Path) -> GaitCycle:
    """Read one gait cycle from a CSV file of the form of ``running_mean_cycle.csv``.

    The form: a header line with the columns ``gait_cycle_pct`` (0..100 % of the cycle, strictly
    increasing, first 0 and last 100), ``hip_flexion_r_deg``, ``knee_flexion_r_deg``,
    ``ankle_dorsiflexion_r_deg`` (right leg, deg, + = flexion / flexion / dorsiflexion) and
    optionally ``vgrf_r_bw_subject1`` (right-leg vertical GRF, body weights); other columns are
    allowed and ignored; at least :data:`GAIT_MIN_SAMPLES` data rows; |angle| <= 180 deg.
    Blank lines are skipped.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    GaitCycle
        The samples, in the file's conventions and units.

    Raises
    ------
    ReferenceDataError
        If the file is missing, empty, not CSV text or breaks the form; the message names the
        file, the line and column, the bad value and what is allowed.
    """
    path = Path(path)
    rows = _read_rows(path)
    header_line, header = rows[0]
    index = _column_index(path, header_line, header)
    data_rows = rows[1:]
    if len(data_rows) < GAIT_MIN_SAMPLES:
        first = data_rows[0][0] if data_rows else header_line + 1
        last = data_rows[-1][0] if data_rows else header_line + 1
        lines_text = f"line {first}" if first == last else f"lines {first}-{last}"
        raise _data_error(
            path,
            f"{lines_text}, column {GAIT_PCT_COLUMN!r}",
            f"too few samples: {len(data_rows)} data row{'s' if len(data_rows) != 1 else ''}",
            f"at least {GAIT_MIN_SAMPLES} data rows (one sample every 5 % of the cycle or denser)",
        )
    values = {c: np.empty(len(data_rows)) for c in index}
    lines = np.array([ln for ln, _ in data_rows], dtype=np.int64)
    for r, (line, fields) in enumerate(data_rows):
        if len(fields) != len(header):
            raise _data_error(
                path,
                f"line {line}",
                f"the row has {len(fields)} fields but the header has {len(header)}",
                "the same number of comma-separated fields in every row as in the header",
            )
        for c, i in index.items():
            values[c][r] = _parse_number(path, line, c, fields[i])
    _check_values(path, values, lines)
    for arr in (*values.values(), lines):
        arr.setflags(write=False)
    return GaitCycle(
        path=path,
        pct=values[GAIT_PCT_COLUMN],
        hip_flexion_deg=values[GAIT_ANGLE_COLUMNS[0]],
        knee_flexion_deg=values[GAIT_ANGLE_COLUMNS[1]],
        ankle_dorsiflexion_deg=values[GAIT_ANGLE_COLUMNS[2]],
        vgrf_bw=values.get(GAIT_VGRF_COLUMN),
        lines=lines,
    )


def _read_rows(path: Path) -> list[tuple[int, list[str]]]:
    """Non-blank rows of a CSV text file as (line number, stripped fields); file-level checks."""
    if not path.exists():
        raise _data_error(path, "", "the file does not exist", "the path of an existing CSV file")
    if path.is_dir():
        raise _data_error(path, "", "this is a directory, not a file", "the path of a CSV file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise _data_error(path, "", f"the file cannot be read ({exc.strerror})", "a readable CSV file") from exc
    if not raw.strip():
        raise _data_error(path, "line 1", "the file is empty", _FORM)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise _data_error(
            path, f"line {line}", f"byte {exc.start} is not UTF-8 text, so this is not a CSV file", _FORM
        ) from exc
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise _data_error(path, f"line {line}", "the file contains NUL bytes, so this is not a CSV file", _FORM)
    reader = csv.reader(io.StringIO(text))
    rows: list[tuple[int, list[str]]] = []
    try:
        for fields in reader:
            if any(f.strip() for f in fields):
                rows.append((reader.line_num, [f.strip() for f in fields]))
    except csv.Error as exc:
        raise _data_error(path, f"line {reader.line_num}", f"not valid CSV ({exc})", _FORM) from exc
    return rows


def _column_index(path: Path, header_line: int, header: list[str]) -> dict[str, int]:
    """Field index of each column used (the required ones, and the GRF column if present)."""
    if len(header) < 2:
        raise _data_error(
            path,
            f"line {header_line}",
            f"the header {_short(','.join(header))!r} is not a comma-separated list of column names "
            f"(found {len(header)} field)",
            _FORM,
        )
    used = (GAIT_PCT_COLUMN, *GAIT_ANGLE_COLUMNS, GAIT_VGRF_COLUMN)
    for name in used:
        if header.count(name) > 1:
            raise _data_error(path, f"line {header_line}, column {name!r}", "the column appears twice", _FORM)
    missing = [c for c in used[:-1] if c not in header]
    if missing:
        raise _data_error(
            path,
            f"line {header_line}",
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(repr(c) for c in missing)} "
            f"(the header has {', '.join(repr(h) for h in header)})",
            _FORM,
        )
    return {c: header.index(c) for c in used if c in header}


def _check_values(path: Path, values: dict[str, NDArray[np.float64]], lines: NDArray[np.int64]) -> None:
    """Cycle coverage and monotonicity of gait_cycle_pct, plausible angles and GRF."""
    pct = values[GAIT_PCT_COLUMN]
    for r in range(1, pct.size):
        if not pct[r] > pct[r - 1]:
            raise _data_error(
                path,
                f"line {lines[r]}, column {GAIT_PCT_COLUMN!r}",
                f"value {pct[r]:g} does not increase on {pct[r - 1]:g} at line {lines[r - 1]}",
                "strictly increasing gait cycle percentages from 0 to 100",
            )
    for r, expected in ((0, 0.0), (pct.size - 1, 100.0)):
        if abs(pct[r] - expected) > _PCT_TOL:
            raise _data_error(
                path,
                f"line {lines[r]}, column {GAIT_PCT_COLUMN!r}",
                f"the cycle {'starts' if r == 0 else 'ends'} at {pct[r]:g} %, so the samples do not "
                "cover the whole cycle 0..100 %",
                f"a first value of 0 and a last value of 100 (within {_PCT_TOL:g})",
            )
    limits = {c: (-GAIT_MAX_ABS_ANGLE_DEG, GAIT_MAX_ABS_ANGLE_DEG) for c in GAIT_ANGLE_COLUMNS}
    limits[GAIT_VGRF_COLUMN] = GAIT_VGRF_RANGE_BW
    for c, (lo, hi) in limits.items():
        if c not in values:
            continue
        bad = np.nonzero((values[c] < lo) | (values[c] > hi))[0]
        if bad.size:
            r = int(bad[0])
            if c == GAIT_VGRF_COLUMN:
                what = "body weights is not a plausible vertical ground reaction force"
                allowed = f"values in [{lo:g}, {hi:g}] body weights"
            else:
                what = "deg is not a plausible joint angle"
                allowed = f"angles in degrees with |angle| <= {hi:g}"
            raise _data_error(path, f"line {lines[r]}, column {c!r}", f"value {values[c][r]:g} {what}", allowed)
    _check_units_and_signs(path, values, lines)


def _check_units_and_signs(path: Path, values: dict[str, NDArray[np.float64]], lines: NDArray[np.int64]) -> None:
    """Degrees, not radians (range of motion), and knee flexion positive (the file's human convention)."""
    spans = {c: float(np.ptp(values[c])) for c in GAIT_ANGLE_COLUMNS}
    widest = max(spans, key=spans.__getitem__)
    if spans[widest] < GAIT_MIN_RANGE_OF_MOTION_DEG:
        lo, hi = int(np.argmin(values[widest])), int(np.argmax(values[widest]))
        radians = all(float(np.max(np.abs(values[c]))) <= 2.0 * math.pi for c in GAIT_ANGLE_COLUMNS)
        hint = (
            f"; the values look like radians ({spans[widest]:.3g} rad = {math.degrees(spans[widest]):.0f} deg)"
            if radians
            else ""
        )
        raise _data_error(
            path,
            f"lines {lines[min(lo, hi)]}-{lines[max(lo, hi)]}, column {widest!r}",
            f"the joint that moves most spans only {spans[widest]:.3g} deg over the cycle{hint}",
            f"angles in degrees (a gait cycle moves some joint by at least {GAIT_MIN_RANGE_OF_MOTION_DEG:g} deg; "
            "convert radians with x 180/pi)",
        )
    knee = values[GAIT_ANGLE_COLUMNS[1]]
    wrong = knee < GAIT_KNEE_MIN_FLEXION_DEG
    if wrong.mean() > GAIT_KNEE_WRONG_SIGN_SHARE:
        r = int(np.argmin(knee))
        raise _data_error(
            path,
            f"line {lines[r]}, column {GAIT_ANGLE_COLUMNS[1]!r}",
            f"knee flexion is below {GAIT_KNEE_MIN_FLEXION_DEG:g} deg in {100 * wrong.mean():.0f} % of the samples "
            f"(down to {knee[r]:g} deg): the column looks like the robot's convention (flexion negative)",
            "knee flexion positive, as in the human convention of this form (negate the column)",
        )


def _short(text: str, n: int = 60) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def _parse_number(path: Path, line: int, column: str, text: str) -> float:
    where = f"line {line}, column {column!r}"
    allowed = "a finite decimal number" + (" (deg)" if column in GAIT_ANGLE_COLUMNS else "")
    try:
        value = float(text)
    except ValueError:
        shown = repr(_short(text)) if text else "an empty field"
        raise _data_error(path, where, f"value {shown} is not a number", allowed) from None
    if not math.isnan(value) and not math.isinf(value) and not _DECIMAL.fullmatch(text):
        raise _data_error(
            path,
            where,
            f"value {_short(text)!r} is not a plain decimal number (read loosely it would be {value:g})",
            allowed + ": digits 0-9, an optional sign, point and exponent",
        )
    if math.isnan(value):
        raise _data_error(path, where, f"value {text!r} is NaN (a missing sample)", allowed)
    if math.isinf(value):
        raise _data_error(path, where, f"value {text!r} is infinite", allowed)
    return value
