"""A hard bound on the wall time of one solve: the solve runs in a forked child process, ended after its limit.

IPOPT checks its ``max_wall_time`` only between iterations, and one iteration of a badly scaled
problem (a dual infeasibility of 1e10) was seen to run for minutes. :func:`bounded_call` runs the
solver call in a child forked from this process: the child inherits every built solver, compiled
function and loaded library, so nothing is built twice and the result is the one the call gives
here, bit for bit. The parent waits for the child's answer at most the limit plus a grace
(:func:`grace_s`, time for IPOPT to stop itself at the end of an iteration); then it kills the
child and raises :class:`WallTimeStop`. A signal to the parent (Ctrl-C, SIGTERM) ends the child
too; the child ignores Ctrl-C of the terminal, the parent handles it.

Without ``fork``, outside the main thread (a Dask worker's job: forking a process whose other
threads may hold locks can deadlock the child) or with :data:`ENABLED` False the call runs in this
process, bounded only by IPOPT's own check. Fault point (:mod:`biped_ocp.faults`): ``ocp.solve``, in the child just before
the call (``ocp.solve:hang`` makes the call never return, as an iteration that does not end).
"""

from __future__ import annotations

import math
import os
import pickle
import select
import signal
import threading
import time
from collections.abc import Callable
from typing import TypeVar

from biped_ocp import faults

T = TypeVar("T")

#: Run bounded calls in a forked child (False: in this process, as without ``fork``).
ENABLED = hasattr(os, "fork")
#: The grace after the limit: this fraction of the limit, at least :data:`GRACE_MIN_S` [s].
GRACE_FRACTION = 0.1
GRACE_MIN_S = 1.0
_PR_SET_PDEATHSIG = 1


class WallTimeStop(Exception):
    """The call did not return within its limit plus the grace and was ended.

    Attributes
    ----------
    limit_s : float
        The wall-time limit [s].
    waited_s : float
        How long the call ran before it was ended [s].
    """

    def __init__(self, limit_s: float, waited_s: float):
        super().__init__(f"stopped by the wall-time limit of {limit_s:g} s after {waited_s:.1f} s")
        self.limit_s, self.waited_s = limit_s, waited_s


class ChildEnded(RuntimeError):
    """The child process of a bounded call ended without an answer (killed by a signal, out of memory)."""


def grace_s(limit_s: float) -> float:
    """Time allowed after ``limit_s`` before the call is ended [s]."""
    return max(GRACE_MIN_S, GRACE_FRACTION * limit_s)


def bounded_call(call: Callable[[], T], limit_s: float | None) -> T:
    """``call()``, ended after ``limit_s`` plus :func:`grace_s` of wall time.

    Parameters
    ----------
    call : callable
        No arguments; returns a picklable value (its exceptions are raised here).
    limit_s : float or None
        Wall-time limit [s]; None or not finite: ``call()`` in this process, unbounded (also outside
        the main thread).

    Raises
    ------
    WallTimeStop
        The call ran beyond the limit and the grace.
    ChildEnded
        The child ended without an answer.
    """
    if not ENABLED or limit_s is None or not math.isfinite(limit_s) or \
            threading.current_thread() is not threading.main_thread():
        return call()
    read_fd, write_fd = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child; covered through the parent's answer
        os.close(read_fd)
        _die_with(parent)
        _child(call, write_fd)
    os.close(write_fd)
    start = time.monotonic()
    try:
        data = _receive(read_fd, start + limit_s + grace_s(limit_s))
    finally:
        os.close(read_fd)
        _end(pid)
    if data is None:
        raise WallTimeStop(limit_s, time.monotonic() - start)
    if not data:
        raise ChildEnded("the solver's process ended without an answer (killed, or out of memory)")
    ok, value = pickle.loads(data)
    if not ok:
        raise value
    return value


def _die_with(parent: int) -> None:  # pragma: no cover - runs in the child
    """End this child when ``parent`` ends (Linux's PR_SET_PDEATHSIG), e.g. a multi-start worker ended
    by its pool: a solve nobody waits for must not go on."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the pipe's reader gone ends it when it answers
        pass
    if os.getppid() != parent:  # the parent ended before the request
        os._exit(1)


def _child(call: Callable[[], T], fd: int) -> None:  # pragma: no cover - runs in the child
    """Run ``call`` and write ``(ok, value or exception)`` to ``fd``; never returns."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the terminal's Ctrl-C: the parent ends this child
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        faults.inject("ocp.solve")
        answer = (True, call())
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the parent
        answer = (False, exc)
    try:
        data = pickle.dumps(answer)
    except Exception as exc:  # noqa: BLE001 - an exception that cannot be pickled
        data = pickle.dumps((False, RuntimeError(f"{type(answer[1]).__name__}: {answer[1]} ({exc})")))
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    except OSError:
        code = 1
    os._exit(code)


def _receive(fd: int, deadline: float) -> bytes | None:
    """Everything written to ``fd`` until its end; None: the deadline passed first."""
    chunks = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        ready, _, _ = select.select([fd], [], [], left)
        if not ready:
            continue
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _end(pid: int) -> None:
    """Kill the child ``pid`` if it still runs (it has answered, timed out or the parent was interrupted),
    and reap it."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass
