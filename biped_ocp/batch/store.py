"""The sweep's SQLite file: one row per job identity, committed as each job finishes.

The ``jobs`` table has the identity as its primary key, so a job is recorded once whatever
happens (a resumed sweep, a Dask task run twice after a lost worker). Rows are written only by
the process that drives the sweep, in WAL mode with one transaction per job, so a kill -9 loses
at most the jobs in flight, never a committed one and never half a row.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import Any, Iterable

from biped_ocp.batch.plan import JobSpec

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY NOT NULL,
    sweep TEXT NOT NULL,
    idx INTEGER NOT NULL,
    kind TEXT NOT NULL,
    params TEXT NOT NULL,
    problem TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed', 'timeout')),
    feasible INTEGER,
    margin REAL,
    binding TEXT,
    mass_kg REAL,
    energy_j REAL,
    figures TEXT NOT NULL,
    error TEXT,
    wall_s REAL,
    worker TEXT,
    rss_mb REAL,
    attempts INTEGER NOT NULL DEFAULT 1,
    finished_at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL);
"""

#: Columns of a results row, in table order (``params`` and ``figures`` are decoded dicts).
COLUMNS = ("id", "sweep", "idx", "kind", "params", "problem", "status", "feasible", "margin", "binding", "mass_kg",
           "energy_j", "figures", "error", "wall_s", "worker", "rss_mb", "attempts", "finished_at")


class Store:
    """The SQLite file of a sweep.

    Parameters
    ----------
    path : Path
        The database file (created with its folder if missing).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(SCHEMA)

    def close(self) -> None:
        """Close the connection."""
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def set_meta(self, **values: Any) -> None:
        """Store sweep-level facts (name, file, version) as JSON."""
        with self._db:
            for k, v in values.items():
                self._db.execute("INSERT INTO meta(key, value) VALUES(?, ?) ON CONFLICT(key) DO UPDATE SET "
                                 "value = excluded.value", (k, json.dumps(v)))

    def meta(self) -> dict[str, Any]:
        """The stored sweep-level facts."""
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM meta")}

    def statuses(self, ids: Iterable[str] | None = None) -> dict[str, str]:
        """Identity -> status of the recorded jobs (of ``ids`` only, if given)."""
        rows = self._db.execute("SELECT id, status FROM jobs").fetchall()
        if ids is None:
            return dict(rows)
        wanted = set(ids)
        return {i: s for i, s in rows if i in wanted}

    def record(self, spec: JobSpec, sweep: str, outcome: dict[str, Any]) -> bool:
        """Commit one finished job; returns False if an ``ok`` record of it already exists.

        A failed or timed-out record is replaced (``--retry-failed``), its ``attempts`` counted; an
        ``ok`` record is never replaced, so a duplicate completion (a Dask task re-run after its
        worker was lost) changes nothing.
        """
        row = (spec.id, sweep, spec.index, spec.kind, json.dumps(spec.params, sort_keys=True), spec.problem_json,
               outcome["status"], None if outcome.get("feasible") is None else int(bool(outcome["feasible"])),
               outcome.get("margin"), outcome.get("binding"), outcome.get("mass_kg"), outcome.get("energy_j"),
               json.dumps(outcome.get("figures", {})), outcome.get("error"), outcome.get("wall_s"),
               outcome.get("worker"), outcome.get("rss_mb"), time.time())
        with self._db:
            cur = self._db.execute(
                "INSERT INTO jobs(id, sweep, idx, kind, params, problem, status, feasible, margin, binding, mass_kg, "
                "energy_j, figures, error, wall_s, worker, rss_mb, finished_at) "
                "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(id) DO UPDATE SET sweep = excluded.sweep, idx = excluded.idx, params = excluded.params, "
                "status = excluded.status, feasible = excluded.feasible, margin = excluded.margin, "
                "binding = excluded.binding, mass_kg = excluded.mass_kg, energy_j = excluded.energy_j, "
                "figures = excluded.figures, error = excluded.error, wall_s = excluded.wall_s, "
                "worker = excluded.worker, rss_mb = excluded.rss_mb, attempts = jobs.attempts + 1, "
                "finished_at = excluded.finished_at WHERE jobs.status != 'ok'", row)
        return cur.rowcount > 0

    def rows(self, ids: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Recorded jobs as dicts (``params`` and ``figures`` decoded), in sweep order."""
        cur = self._db.execute(f"SELECT {', '.join(COLUMNS)} FROM jobs ORDER BY idx, id")
        wanted = set(ids) if ids is not None else None
        out = []
        for values in cur:
            row = dict(zip(COLUMNS, values))
            if wanted is not None and row["id"] not in wanted:
                continue
            row["params"] = json.loads(row["params"])
            row["figures"] = json.loads(row["figures"])
            row["feasible"] = None if row["feasible"] is None else bool(row["feasible"])
            out.append(row)
        return out
