"""The sweep's SQLite file: one row per job identity, committed as each job finishes.

The ``jobs`` table has the identity as its primary key, so a job is recorded once whatever
happens (a resumed sweep, a Dask task run twice after a lost worker). Rows are written only by
the process that drives the sweep, in WAL mode with one transaction per job, so a kill -9 loses
at most the jobs in flight, never a committed one and never half a row.

An existing file is checked before anything is written to it (:class:`Store`; a 0-byte file, left by
a driver killed as it created the store, holds nothing and is used as a new one): an SQLite file at
all, not damaged (``PRAGMA quick_check``), this schema (``PRAGMA user_version`` and the ``jobs``
columns). A file that fails is refused with :class:`StoreError` (exit 2) and left as it was. The
driving process holds an exclusive lock on the file (``flock``) while it runs, so a second driver
of the same store waits for it (at most ``wait_s``, the CLI's ``--wait``; default: not at all) and is
then refused, instead of running the pending jobs a second time; one that gets the lock after the
first finished runs only what is left. A failed write (a
full disk) is a :class:`StoreError` naming what is kept.

Fault points (:mod:`biped_ocp.faults`): ``store.open`` (before the checks), ``store.locked`` (the
lock taken) and ``store.record`` (before a record is written).
"""

from __future__ import annotations

import fcntl
import json
import os
import sqlite3
import stat
import time
from pathlib import Path
from typing import Any, Iterable

from biped_ocp import faults, progress
from biped_ocp.batch.plan import JobSpec
from biped_ocp.errors import UserError

#: Schema version, kept in ``PRAGMA user_version`` (0: a store of an earlier release with the same tables).
SCHEMA_VERSION = 1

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

#: Seconds between two tries at a store's lock while waiting for another driver (``wait_s``).
LOCK_POLL_S = 0.5

_HEADER = b"SQLite format 3\x00"
_WHAT_TO_DO = ("the file was not modified; keep it for inspection, and run the sweep into a new folder (--out), "
               "or move the file away and run the sweep again without --resume")


class StoreError(UserError):
    """A batch store that cannot be used (damaged, foreign, another schema, in use) or written (exit 2)."""


def _refuse(path: Path, why: str) -> StoreError:
    return StoreError(f"{path}: {why}: {_WHAT_TO_DO}")


def _file_kind(path: Path) -> str:
    """What a path that is not a regular file is, in words."""
    mode = path.stat().st_mode
    return ("a folder" if stat.S_ISDIR(mode) else "a named pipe (FIFO)" if stat.S_ISFIFO(mode) else
            "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else
            "not a regular file")


def holds_data(path: Path) -> bool:
    """The store file exists with content: a 0-byte file (a driver killed as it created the store, before
    SQLite wrote its first page) holds no data and is used as a new store, unless its write-ahead log
    (``<store>-wal``) holds what was written. A dangling symbolic link is refused: opening it would
    create the store at the link's target, out of sight."""
    if path.is_symlink() and not path.exists():
        raise StoreError(f"{path}: a symbolic link to {os.readlink(path)}, which does not exist (a store moved or "
                         "deleted?): nothing was created; point the link at the store, remove the link to start a "
                         "new store there, or run the sweep into a new folder (--out)")
    if not path.exists():
        return False
    if not path.is_file():  # opening a named pipe would wait for a writer for ever
        raise _refuse(path, f"{_file_kind(path)}, not a batch store file")
    if path.stat().st_size == 0:
        wal = path.with_name(path.name + "-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise _refuse(path, f"the file is empty but its write-ahead log {wal.name} is not (a store whose "
                                "writer was killed)")
        return False
    return True


def _check_header(path: Path) -> None:
    """Refuse a file that is not an SQLite database (read without opening it as one)."""
    with open(path, "rb") as fh:
        head = fh.read(len(_HEADER))
    if not head:
        raise _refuse(path, "the file is empty (truncated?), not a batch store")
    if head != _HEADER:
        raise _refuse(path, "not an SQLite database (a foreign file), not a batch store")


def _check_contents(db: sqlite3.Connection, path: Path) -> None:
    """Refuse a damaged store, a foreign database and another schema; nothing is written."""
    try:
        problems = [r[0] for r in db.execute("PRAGMA quick_check").fetchall()]
        if problems != ["ok"]:
            raise _refuse(path, f"the database is damaged (integrity check: {'; '.join(problems[:3])})")
        version = db.execute("PRAGMA user_version").fetchone()[0]
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        columns = [r[1] for r in db.execute("PRAGMA table_info(jobs)")] if "jobs" in tables else []
    except sqlite3.DatabaseError as exc:
        raise _refuse(path, f"the database is damaged or truncated ({exc})") from None
    if version > SCHEMA_VERSION:
        raise _refuse(path, f"written by a newer biped-ocp (store schema {version}; this version reads "
                            f"{SCHEMA_VERSION}): use that version")
    if not {"jobs", "meta"} <= tables:
        raise _refuse(path, f"an SQLite database of something else (tables {sorted(tables) or 'none'}; a batch "
                            "store has jobs and meta), not a batch store")
    missing = [c for c in COLUMNS if c not in columns]
    if missing:
        raise _refuse(path, f"a store of an older or other schema (its jobs table has no column "
                            f"{', '.join(missing)}); this version cannot resume it")


def _holder(fd: int) -> str:
    """Who holds the lock of the open file ``fd``, in words: "pid N" from Linux's /proc/locks, else "pid unknown"."""
    try:
        st = os.fstat(fd)
        with open("/proc/locks", encoding="ascii") as fh:
            for line in fh:
                parts = line.split()
                dev_ino = parts[5].split(":") if len(parts) > 5 else []
                if "FLOCK" in parts[1:2] and len(dev_ino) == 3 and int(dev_ino[2]) == st.st_ino:
                    return f"pid {parts[4]}"
    except (OSError, ValueError, IndexError):
        pass
    return "pid unknown"


def _write_failed(path: Path, exc: Exception, what: str) -> StoreError:
    return StoreError(f"{path}: {what} failed ({exc}; a full disk?): every job recorded before is kept; free some "
                      "space and run the same command with --resume to finish the sweep")


class Store:
    """The SQLite file of a sweep, checked at open and locked while open.

    Parameters
    ----------
    path : Path
        The database file (created with its folder if missing).

    Raises
    ------
    StoreError
        The file is not a batch store of this schema, is damaged, or another process has it open
        as a store; the file is left as it was.
    """

    def __init__(self, path: str | Path, wait_s: float = 0.0):
        self.path = Path(path)
        self.wait_s = float(wait_s)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        existed = holds_data(self.path)
        faults.inject("store.open", self.path)
        if existed:
            _check_header(self.path)
        self._lock = self._take_lock()
        try:
            faults.inject("store.locked", self.path)
            self._db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
            try:
                self._open(existed)
            except BaseException:
                self._db.close()
                raise
        except BaseException:
            os.close(self._lock)
            raise

    def _take_lock(self) -> int:
        """The store's lock, taken at once or within ``wait_s`` seconds (a line says whom it waits for)."""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + self.wait_s
        said = False
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return fd
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    os.close(fd)
                    raise self._in_use(said) from None
            if not said:
                progress.note(f"waiting for the driver holding {self.path} ({_holder(fd)}) to finish, at most "
                              f"{self.wait_s:g} s (--wait)")
                said = True
            time.sleep(min(LOCK_POLL_S, max(0.0, deadline - time.monotonic())))

    def _in_use(self, waited: bool) -> StoreError:
        after = f" after waiting {self.wait_s:g} s" if waited else ""
        return StoreError(f"{self.path} is in use by another batch driver{after} (a `biped-ocp batch` of this sweep "
                          "is running): wait until it has finished, then run the command again (--resume runs what "
                          "is left), or give --wait SECONDS to wait for it")

    def _open(self, existed: bool) -> None:
        if existed:
            _check_contents(self._db, self.path)
        try:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(SCHEMA)
            if self._db.execute("PRAGMA user_version").fetchone()[0] < SCHEMA_VERSION:
                self._db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
        except sqlite3.DatabaseError as exc:
            raise _write_failed(self.path, exc, "opening the store") from None

    def close(self) -> None:
        """Close the connection and release the lock."""
        self._db.close()
        os.close(self._lock)

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def set_meta(self, **values: Any) -> None:
        """Store sweep-level facts (name, file, version) as JSON."""
        try:
            self._set_meta(values)
        except sqlite3.DatabaseError as exc:
            raise _write_failed(self.path, exc, "writing the sweep's facts") from None

    def _set_meta(self, values: dict[str, Any]) -> None:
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
        try:
            faults.inject("store.record", self.path)
            cur = self._insert(row)
        except (sqlite3.DatabaseError, OSError) as exc:
            raise _write_failed(self.path, exc, f"recording job {spec.index} ({spec.id[:12]})") from None
        return cur.rowcount > 0

    def _insert(self, row: tuple) -> sqlite3.Cursor:
        with self._db:
            return self._db.execute(
                "INSERT INTO jobs(id, sweep, idx, kind, params, problem, status, feasible, margin, binding, mass_kg, "
                "energy_j, figures, error, wall_s, worker, rss_mb, finished_at) "
                "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(id) DO UPDATE SET sweep = excluded.sweep, idx = excluded.idx, params = excluded.params, "
                "status = excluded.status, feasible = excluded.feasible, margin = excluded.margin, "
                "binding = excluded.binding, mass_kg = excluded.mass_kg, energy_j = excluded.energy_j, "
                "figures = excluded.figures, error = excluded.error, wall_s = excluded.wall_s, "
                "worker = excluded.worker, rss_mb = excluded.rss_mb, attempts = jobs.attempts + 1, "
                "finished_at = excluded.finished_at WHERE jobs.status != 'ok'", row)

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
