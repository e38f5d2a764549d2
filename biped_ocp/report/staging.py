"""Staged writing of an output folder, and which command owns it.

Every report writer writes its whole folder through a :class:`StagedReport`::

    with StagedReport(out_dir, "ocp") as staged:
        write_files(staged.folder)       # a hidden staging folder next to out_dir
        staged.commit()                  # the finished files replace the previous report's

The staging folder is a sibling of the target (``.<name>.<random>.staging``, same file system), so
:meth:`StagedReport.commit` only renames: the previous report stays as it was until the new one
is complete, and the few renames run with SIGINT and SIGTERM held back (delivered right after) and
under a lock of the parent folder, so an interrupt or a second command finishing the same report
leaves either the previous report or a new one, never a mix. On an error, a signal
or a partial disk (no space left, file too large) the staging folder is removed, the previous
state is left untouched and a write error becomes an :class:`OutputWriteError` that says what
happened and that the previous report is unchanged.

Ownership: each folder records the command that wrote it in :data:`MARKER` (``kind``, ``command``
and the entries it wrote). A command writes only into a new or empty folder, or over an earlier
report of its own kind; a folder holding another kind of report, or files that no report of
biped-ocp wrote, is refused with :class:`OutputRefused` (exit 2), so no command deletes or replaces
a file it did not write. Inside its own folder a report replaces only the entries its marker lists:
another command's report in a subfolder (``sizing/`` under a run report) and a user's notes stay.

Fault points (:mod:`biped_ocp.faults`): ``<kind>.begin`` (staging folder made, nothing written),
``<kind>.written`` (every file written into the staging folder, before the move) and
``<kind>.install`` (in the middle of the move).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from biped_ocp import faults
from biped_ocp.errors import UserError
from biped_ocp.workers import held_signals

#: The ownership record in every report folder.
MARKER = ".biped-ocp-report.json"
#: Format tag of :data:`MARKER`.
MARKER_FORMAT = "biped_ocp.report_owner/1"

#: Report kinds and what they are, as the messages name them.
KINDS = {
    "pipeline": "a pipeline report (biped-ocp run / pipeline)",
    "sizing": "a sizing report (biped-ocp size)",
    "compare": "a unit comparison (biped-ocp compare)",
    "ocp": "an OCP report (biped-ocp optimize)",
    "ocp_shortlist": "an OCP unit shortlist (biped-ocp ocp-shortlist)",
    "sensitivity": "a sensitivity study (biped-ocp sensitivity)",
    "batch": "a batch sweep folder (biped-ocp batch)",
    "retarget": "a retargeting report (biped-ocp retarget)",
    "pareto": "a Pareto front of actuator mass against energy (biped-ocp pareto)",
}
#: The command that usually writes each kind (recorded when the writer is not told).
COMMANDS = {"pipeline": "run", "sizing": "size", "compare": "compare", "ocp": "optimize",
            "ocp_shortlist": "ocp-shortlist", "sensitivity": "sensitivity", "batch": "batch",
            "retarget": "retarget", "pareto": "pareto"}

#: The subfolder of a run report each kind writes into by default.
SUBFOLDERS = {"sizing": "sizing", "compare": "compare", "ocp": "ocp", "ocp_shortlist": "ocp_shortlist",
              "sensitivity": "sensitivity", "pareto": "pareto"}

#: What a failed write was, by errno, as the message says it.
_WRITE_ERRORS = {errno.ENOSPC: "no space left on device", errno.EFBIG: "file too large (the file-size limit)",
                 errno.EDQUOT: "disk quota exceeded", errno.EIO: "input/output error",
                 errno.EROFS: "read-only file system", errno.EACCES: "permission denied",
                 errno.EPERM: "operation not permitted"}
#: What to do about it.
_ADVICE = {errno.ENOSPC: "free some space and run the command again",
           errno.EDQUOT: "free some space and run the command again",
           errno.EFBIG: "raise the file-size limit (ulimit -f) and run the command again",
           errno.EACCES: "choose an output folder you may write (--out)",
           errno.EPERM: "choose an output folder you may write (--out)",
           errno.EROFS: "choose an output folder you may write (--out)"}
_STAGING_SUFFIXES = (".staging", ".old")

#: A report written before folders carried :data:`MARKER`: (summary.json format prefix or a test of its
#: content, the report's own entry names).
Legacy = tuple[str | Callable[[dict], bool], Callable[[str], bool]]


def _names(pattern: str) -> Callable[[str], bool]:
    return re.compile(pattern).fullmatch  # type: ignore[return-value]


#: How each kind's reports of earlier releases (without :data:`MARKER`) are recognized.
LEGACY: dict[str, Legacy] = {
    "pipeline": ("biped_ocp.pipeline_report/",
                 _names(r"index\.html|summary\.json|fig5\.png|grf\.png|filmstrip\.png|animation(_0\.25x)?\.gif|"
                        r"timeseries_(stiff|computed|elastic|reference)\.(csv|npz)|"
                        r"(angles|torque_voltage)_[A-Za-z0-9_]+\.png")),
    "sensitivity": ("biped_ocp.sensitivity_report/", _names(r"index\.html|sensitivity\.csv|summary\.json")),
    "sizing": (lambda s: {"objective", "candidates", "feasible", "shortlist", "options"} <= s.keys(),
               _names(r"index\.html|summary\.json|candidates\.csv|candidates_all\.(parquet|csv\.gz)|units\.csv|"
                      r"margins\.png|(torque_speed|voltage_current)_\d+\.png")),
    "compare": (lambda s: set(s) == {"title", "units"},
                _names(r"index\.html|summary\.json|comparison\.csv|(torque_speed|traces)_[A-Za-z0-9_]+\.png")),
    "ocp": (lambda s: {"ipopt_status", "groups", "stages", "violated"} <= s.keys(),
            _names(r"index\.html|summary\.json|constraints\.json|trajectory\.(csv|npz)|nodes\.npz|[a-z_]+\.png")),
}


class OutputRefused(UserError):
    """The output folder holds another command's report or files no report wrote (exit 2)."""


class OutputWriteError(UserError):
    """Writing a report failed (a full disk, the file-size limit); the previous state is unchanged (exit 2)."""


@dataclass(frozen=True)
class Owner:
    """Who wrote a report folder.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    command : str
        The ``biped-ocp`` command that wrote it.
    files : tuple of str
        The entries (files and folders) of the folder it wrote.
    source : str
        Where that is recorded: :data:`MARKER`, or summary.json for a report of an earlier release.
    """

    kind: str
    command: str
    files: tuple[str, ...]
    source: str = MARKER


def read_owner(folder: str | Path) -> Owner | None:
    """The :class:`Owner` recorded in ``folder`` (None: no record, or one that cannot be read)."""
    path = Path(folder) / MARKER
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != MARKER_FORMAT or data.get("kind") not in KINDS:
            return None
        files = tuple(str(f) for f in data.get("files", ()))
        if not all(_plain_name(f) for f in files):  # a damaged or edited record: not ours to act on
            return None
        return Owner(kind=data["kind"], command=str(data.get("command", "")), files=files)
    except (OSError, ValueError, TypeError, AttributeError, KeyError):
        return None


def _plain_name(name: str) -> bool:
    """An entry directly in the folder (no path, not the marker itself)."""
    return bool(name) and name not in (".", "..", MARKER) and "/" not in name and "\0" not in name


def _folder(target: str | Path) -> Path:
    """``target`` as a path with a name (``.`` and ``..`` resolved), so that its staging folder is a sibling."""
    path = Path(target)
    return path.resolve() if path.name in ("", "..") else path


def write_owner(folder: str | Path, owner: Owner) -> Path:
    """Write ``owner`` as the folder's :data:`MARKER` (a temporary file renamed into place)."""
    path = Path(folder) / MARKER
    tmp = path.with_name(path.name + ".tmp")
    doc = {"format": MARKER_FORMAT, "kind": owner.kind, "command": owner.command,
           "files": sorted(owner.files), "written_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    try:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def is_staging_name(name: str) -> bool:
    """True for the name of a staging or discarded folder of :class:`StagedReport` (``.<name>.<x>.staging``)."""
    return name.startswith(".") and name.endswith(_STAGING_SUFFIXES)


def _is_report_folder(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink() and read_owner(path) is not None


def _legacy_owner(target: Path, kind: str, legacy: Legacy | None) -> Owner | None:
    """An earlier report of this kind without a marker, recognized by its summary.json's format tag."""
    legacy = legacy or LEGACY.get(kind)
    if legacy is None:
        return None
    test, owns = legacy
    try:
        summary = json.loads((target / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict):
        return None
    if isinstance(test, str):
        fmt = summary.get("format", "")
        if not isinstance(fmt, str) or not fmt.startswith(test):
            return None
    elif not test(summary):
        return None
    return Owner(kind=kind, command=COMMANDS[kind], files=tuple(p.name for p in target.iterdir() if owns(p.name)),
                 source="summary.json")


def _listing(names: list[str], shown: int = 4) -> str:
    head = ", ".join(sorted(names)[:shown])
    return head + (f" and {len(names) - shown} more" if len(names) > shown else "")


def _check_creatable(target: Path, kind: str) -> None:
    """Refuse a missing output folder that cannot be made: its nearest existing parent is a file, or
    a folder this process may not write (a read-only file system, no permission)."""
    parent = target.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputRefused(f"{target} cannot be made: {parent} is a file, not a folder; {KINDS[kind]} needs a "
                            "folder: choose another output folder (--out)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputRefused(f"{target} cannot be made: the folder {parent} is not writable (permission or a "
                            "read-only file system): choose an output folder you may write (--out)")


def check_target(target: str | Path, kind: str, legacy: Legacy | None = None) -> Owner | None:
    """Refuse an output folder this kind of report may not write; returns the earlier report's owner.

    Allowed: a folder that does not exist, an empty one, one that holds an earlier report of the
    same kind, and one that holds only other reports' folders (``reports/<stem>/`` with nothing
    but ``sizing/``) or staging folders.

    Parameters
    ----------
    target : str or Path
        The output folder.
    kind : str
        One of :data:`KINDS`: what is to be written.
    legacy : (str or callable, callable), optional
        How to recognize an earlier report of this kind written without a marker (default
        :data:`LEGACY` of the kind).

    Returns
    -------
    Owner or None
        The earlier report of this kind (None: nothing of it there).

    Raises
    ------
    OutputRefused
        The folder holds another kind of report, or files that no report wrote, or is a file.
    """
    target = _folder(target)
    if not target.exists() and not target.is_symlink():
        _check_creatable(target, kind)
        return None
    if not target.is_dir():
        raise OutputRefused(f"{target} is a file, not a folder: {KINDS[kind]} needs a folder; choose another "
                            "output folder (--out)")
    owner = read_owner(target) or _legacy_owner(target, kind, legacy) or \
        next(filter(None, (_legacy_owner(target, k, None) for k in LEGACY if k != kind)), None)
    if owner is not None:
        if owner.kind != kind:
            sub = f" (its own place under a run report is {target / SUBFOLDERS[kind]})" \
                if owner.kind == "pipeline" and kind in SUBFOLDERS else ""
            raise OutputRefused(
                f"{target} holds {KINDS[owner.kind]}, written by `biped-ocp {owner.command}` (its {owner.source}); "
                f"this command writes {KINDS[kind]} and never replaces another command's output: choose another "
                f"output folder (--out){sub}, or remove that report first")
        return owner
    foreign = [p.name for p in target.iterdir() if not is_staging_name(p.name) and not _is_report_folder(p)]
    if foreign:
        n = f"{len(foreign)} entr{'y' if len(foreign) == 1 else 'ies'}"
        raise OutputRefused(
            f"{target} is not empty and holds no biped-ocp report ({n} that no biped-ocp command wrote: "
            f"{_listing(foreign)}); biped-ocp never deletes or replaces files it did not write: choose a new or "
            "empty output folder (--out)")
    return None


def claim(target: str | Path, kind: str, command: str | None = None, files: Iterable[str] = ()) -> Owner:
    """Make ``target`` a folder of this kind before anything is written into it (the batch store's folder).

    Checks it (:func:`check_target`), creates it if missing and records the owner with ``files``
    added to the entries an earlier record lists.

    Returns
    -------
    Owner
        As recorded.
    """
    target = _folder(target)
    previous = check_target(target, kind)
    target.mkdir(parents=True, exist_ok=True)
    listed = set(previous.files) if previous is not None else set()
    if previous is not None and set(files) <= listed and read_owner(target) is not None:
        return previous  # already recorded: the folder is not touched
    owner = Owner(kind=kind, command=command or COMMANDS[kind], files=tuple(sorted(listed | set(files))))
    write_owner(target, owner)
    return owner


def write_error(exc: BaseException, target: Path, existed: bool, what: str,
                staging: Path | None = None) -> BaseException:
    """``exc`` as the user should read it: an :class:`OSError` becomes an :class:`OutputWriteError`.

    Parameters
    ----------
    exc : BaseException
    target : Path
        The output folder.
    existed : bool
        Whether a previous report was there (the message says it is unchanged).
    what : str
        What was being written, e.g. "the OCP report".
    staging : Path, optional
        The staging folder (a file in it is named by its place in the report).
    """
    if not isinstance(exc, OSError) or isinstance(exc, UserError):
        return exc
    reason = _WRITE_ERRORS.get(exc.errno or 0) or (exc.strerror or str(exc)).lower()
    at = ""
    if exc.filename and Path(exc.filename) != target:
        name = Path(exc.filename)
        if staging is not None and name.is_relative_to(staging):
            name = name.relative_to(staging)
        at = f" (at {name})" if str(name) != "." else ""
    state = (f"the previous report at {target} is unchanged" if existed
             else f"nothing was written ({target} did not exist before)")
    advice = _ADVICE.get(exc.errno or 0, "run the command again once the cause is fixed")
    err = OutputWriteError(f"{reason} while writing {what} into {target}{at}: {state}, and nothing half-written "
                           f"was left; {advice}")
    err.errno = exc.errno  # type: ignore[attr-defined]
    return err


class StagedReport:
    """An output folder written into a staging folder next to it and moved into place when complete.

    Parameters
    ----------
    target : str or Path
        The report folder.
    kind : str
        One of :data:`KINDS`.
    command : str, optional
        The command writing it (default :data:`COMMANDS` of the kind).
    keep : iterable of str
        Own entries of the folder that are not staged and stay as they are (the batch database).
    legacy : (str or callable, callable), optional
        See :func:`check_target`.

    Attributes
    ----------
    folder : Path
        The staging folder: write every file of the report here.
    target : Path

    Raises
    ------
    OutputRefused
        See :func:`check_target`.
    """

    def __init__(self, target: str | Path, kind: str, command: str | None = None, keep: Iterable[str] = (),
                 legacy: Legacy | None = None):
        self.target = _folder(target)
        self.kind = kind
        self.command = command or COMMANDS[kind]
        self.keep = frozenset(keep)
        self._legacy = legacy
        self.existed = check_target(self.target, kind, legacy) is not None
        self._open = True
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            self.folder = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".staging",
                                                dir=self.target.parent))
        except OSError as exc:
            raise self.error(exc) from None
        try:
            os.chmod(self.folder, 0o755)
            faults.inject(f"{kind}.begin", self.folder)
        except OSError as exc:  # a full disk, the file-size limit: said so
            self.abort()
            raise self.error(exc) from None
        except BaseException:
            self.abort()
            raise

    @property
    def what(self) -> str:
        """The report, as messages name it."""
        return KINDS[self.kind].split(" (")[0]

    def error(self, exc: BaseException) -> BaseException:
        """See :func:`write_error`."""
        return write_error(exc, self.target, self.existed, self.what, getattr(self, "folder", None))

    def abort(self) -> None:
        """Remove the staging folder (the previous report stays as it was); nothing to do after :meth:`commit`."""
        if self._open:
            self._open = False
            shutil.rmtree(self.folder, ignore_errors=True)

    def commit(self) -> Path:
        """Move the finished report into place; returns :attr:`target`.

        The earlier report's entries (as its marker lists them) are replaced or removed, nothing
        else in the folder is touched. On any failure the staging folder is removed and the folder
        is as it was before.
        """
        try:
            faults.inject(f"{self.kind}.written", self.folder)
            new = sorted(p.name for p in self.folder.iterdir() if p.name != MARKER)
            with _installing(self.target.parent):  # one report moved into this folder at a time
                previous = check_target(self.target, self.kind, self._legacy)  # it may have changed meanwhile
                kept = {n for n in self.keep if (self.target / n).exists()}
                write_owner(self.folder, Owner(self.kind, self.command, tuple(sorted(set(new) | kept))))
                with held_signals():
                    _install(self.folder, self.target, set(previous.files) - self.keep if previous else set(), new,
                             self.kind)
        except OSError as exc:  # a full disk, the file-size limit: said so
            self.abort()
            raise self.error(exc) from None
        except BaseException:
            self.abort()
            raise
        self._open = False
        shutil.rmtree(self.folder, ignore_errors=True)
        return self.target

    def __enter__(self) -> StagedReport:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.abort()
        if isinstance(exc, OSError):
            raise self.error(exc) from None


@contextmanager
def _installing(parent: Path) -> Iterator[None]:
    """An exclusive lock (``flock``) on the folder that holds the report while it is moved in: two commands
    finishing the same report at once take turns instead of mixing their files (a signal still stops
    the wait)."""
    fd = os.open(parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _install(staging: Path, target: Path, old: set[str], new: list[str], kind: str) -> None:
    """Rename the staged entries into ``target``, the earlier report's ``old`` entries out (rolled back on failure)."""
    if not target.exists():
        faults.inject(f"{kind}.install", target)
        staging.rename(target)
        return
    clash = [n for n in new if n not in old and (target / n).exists()]
    if clash:
        raise OutputRefused(f"{target} holds {_listing(clash)}, which this report would replace but which no earlier "
                            "report of it wrote: move them away or choose another output folder (--out)")
    trash = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
    moved_out: list[str] = []
    moved_in: list[str] = []
    try:
        for name in sorted(n for n in old if (target / n).exists() or (target / n).is_symlink()):
            os.rename(target / name, trash / name)
            moved_out.append(name)
        faults.inject(f"{kind}.install", target)
        for name in sorted(new, key=lambda n: n == "index.html"):  # the page last
            os.rename(staging / name, target / name)
            moved_in.append(name)
        os.replace(staging / MARKER, target / MARKER)
    except BaseException:
        for name in reversed(moved_in):
            os.rename(target / name, staging / name)
        for name in reversed(moved_out):
            os.rename(trash / name, target / name)
        shutil.rmtree(trash, ignore_errors=True)
        raise
    shutil.rmtree(trash, ignore_errors=True)
