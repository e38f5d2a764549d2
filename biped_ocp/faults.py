"""Deterministic fault injection at named stages, for the fault tests of the command-line tool.

The environment variable ``BIPED_OCP_FAULT`` holds one or more ``<stage>:<kind>`` entries separated
by commas, e.g. ``BIPED_OCP_FAULT=ocp.written:sigterm``. When the code reaches a stage named there
(:func:`inject`), the fault happens at that point of the program, the same way on every run:

``sigint``, ``sigterm``
    the signal is raised in this process (its handler runs at once; where the signal is blocked,
    as while a report is moved into place, as soon as it is unblocked);
``enospc``, ``efbig``, ``eio``
    an :class:`OSError` with that errno (no space left on device, file too large, input/output error);
``sqlite-io``
    the :class:`sqlite3.OperationalError` SQLite raises on a failed write ("disk I/O error");
``stop``
    the process stops itself (SIGSTOP) until it is continued (SIGCONT): a test then knows the state
    it is in (e.g. a batch driver holding its store's lock) without timing;
``hang``
    the process never goes on from that point (as an IPOPT iteration that does not end);
``kill``
    the process kills itself (SIGKILL), as the kernel's out-of-memory killer would.

Without the variable :func:`inject` does nothing. The stages are listed where they are reached:
``<report kind>.begin``, ``.written`` and ``.install`` in :mod:`biped_ocp.report.staging`, ``store.open``,
``store.locked`` and ``store.record`` in :mod:`biped_ocp.batch.store`, ``ocp.solve`` in
:mod:`biped_ocp.ocp.backstop`.
"""

from __future__ import annotations

import errno
import os
import signal
import time
from pathlib import Path

#: The environment variable read by :func:`inject`.
ENV = "BIPED_OCP_FAULT"

_ERRNOS = {"enospc": errno.ENOSPC, "efbig": errno.EFBIG, "eio": errno.EIO}
_SIGNALS = {"sigint": signal.SIGINT, "sigterm": signal.SIGTERM}
KINDS = frozenset({*_ERRNOS, *_SIGNALS, "sqlite-io", "stop", "hang", "kill"})


def planned(stage: str) -> list[str]:
    """The fault kinds ``BIPED_OCP_FAULT`` names for ``stage`` (empty without the variable)."""
    spec = os.environ.get(ENV, "")
    out = []
    for item in spec.split(","):
        name, _, kind = item.strip().rpartition(":")
        if name == stage and kind in KINDS:
            out.append(kind)
    return out


def inject(stage: str, path: str | Path | None = None) -> None:
    """Make the faults ``BIPED_OCP_FAULT`` names for ``stage`` happen here (nothing without it).

    Parameters
    ----------
    stage : str
        Name of the point reached, e.g. ``pipeline.written``.
    path : str or Path, optional
        The file being written, named by an injected :class:`OSError`.

    Raises
    ------
    OSError
        For ``enospc``, ``efbig``, ``eio``.
    sqlite3.OperationalError
        For ``sqlite-io``.
    """
    for kind in planned(stage):
        if kind in _SIGNALS:
            signal.raise_signal(_SIGNALS[kind])
        elif kind == "stop":
            os.kill(os.getpid(), signal.SIGSTOP)
        elif kind == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        elif kind == "hang":
            while True:
                time.sleep(3600.0)
        elif kind == "sqlite-io":
            import sqlite3

            raise sqlite3.OperationalError("disk I/O error")
        else:
            code = _ERRNOS[kind]
            raise OSError(code, os.strerror(code), None if path is None else str(path))
