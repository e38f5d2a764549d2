"""Forked worker processes for independent jobs of one command (step-3 confirmations, report figures,
the starts of a multi-start OCP).

The workers are forked, so they inherit what the parent built (compiled models, transcribed NLPs and
their derivative Functions, the screen's table) without pickling it; only a job's index goes out and
its result comes back. Every user of this module keeps the job's inputs in a module-level dict set
before the fork.

Workers leave SIGINT to the parent (Ctrl-C reaches the whole process group: the parent's handler
ends the pool with ``terminate``) and die quietly on SIGTERM (the CLI's handlers are inherited).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing.pool import Pool

from biped_ocp import progress
from biped_ocp.errors import UserError, WorkerLost


def cpu_count() -> int:
    """CPUs this process may run on (its affinity; ``os.cpu_count()`` where that is unknown)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def requested_workers(env_var: str) -> int | None:
    """The worker count that ``env_var`` asks for, None when it is unset or empty; a value that is
    not a whole number is a :class:`~biped_ocp.errors.UserError` naming the variable."""
    value = os.environ.get(env_var)
    if not value:
        return None
    try:
        count = int(value)
    except ValueError:
        count = -1
    if count < 0:
        raise UserError(f"environment variable {env_var}={value!r}: allowed: a whole number of worker processes "
                        ">= 0 (0 or 1: none)") from None
    return count


def worker_count(n_tasks: int, env_var: str) -> int:
    """Workers for ``n_tasks`` independent jobs: one per CPU (``env_var`` overrides), at most one per
    job; 0 when fewer than two would run, without ``fork``, inside a daemonic process (a local batch
    worker: it may not have children) or outside the main thread (a Dask worker's job: forking a
    process whose other threads may hold locks can deadlock the child)."""
    requested = requested_workers(env_var)
    n = min(cpu_count() if requested is None else requested, n_tasks)
    if n < 2 or "fork" not in multiprocessing.get_all_start_methods() or multiprocessing.current_process().daemon \
            or threading.current_thread() is not threading.main_thread():
        return 0
    return n


def only_thread() -> bool:
    """Whether this process runs no other Python thread (a pool's handler threads, a heartbeat, a
    Dask client): only then is a fork safe, since the child inherits the locks another thread held
    at the fork (the child of a multi-threaded parent can deadlock in its first print or import)."""
    return threading.active_count() == 1


def forked_pool(n_tasks: int, env_var: str, quiet: bool = False, alone: bool = False) -> Pool | None:
    """A forked pool for ``n_tasks`` jobs (see :func:`worker_count`), or None: run them here.

    ``quiet``: the workers print no progress (the parent reports the jobs as they end); else they
    print plain progress lines (no bars: they share the parent's terminal). ``alone``: no pool either
    while another thread runs (:func:`only_thread`), for jobs cheap enough to run here (figures).
    """
    n = worker_count(n_tasks, env_var)
    if n == 0 or (alone and not only_thread()):
        return None
    return fork(n, env_var, _worker_init, (quiet,))


def fork(n: int, env_var: str, initializer, initargs: tuple = ()) -> Pool:
    """A pool of ``n`` forked workers whose jobs :func:`result` collects (it remembers the workers
    forked now, to tell a lost one, and ``env_var``, the variable of the worker count, to name it)."""
    pool = multiprocessing.get_context("fork").Pool(n, initializer=initializer, initargs=initargs)
    pool.biped_ocp_workers = list(pool._pool)
    pool.biped_ocp_env_var = env_var
    return pool


def result(pool: Pool, job, poll_s: float = 0.5):
    """``job.get()`` of a job of a :func:`forked_pool` (or :func:`fork`), but a worker that died (a
    signal: the out-of-memory killer, a ``kill``) raises :class:`~biped_ocp.errors.WorkerLost` instead
    of waiting for ever: multiprocessing.Pool forks a replacement and drops the dead worker's job
    without a word.
    The workers of such a pool exit only when it is closed, so any exit before is a loss; the
    message names the pool's ``env_var``, its worker count (fewer workers need less memory)."""
    while True:
        try:
            return job.get(timeout=poll_s)
        except multiprocessing.TimeoutError:
            dead = [w for w in getattr(pool, "biped_ocp_workers", []) if w.exitcode is not None]
            if dead:
                code = dead[0].exitcode
                how = f"killed by signal {-code} ({signal.Signals(-code).name})" if code < 0 and -code in \
                    signal.valid_signals() else f"exit code {code}"
                raise WorkerLost(f"a worker process (pid {dead[0].pid}) died, {how}, before returning its job: its "
                                 f"result is lost (out of memory? {pool.biped_ocp_env_var}=1 runs the jobs one after another, "
                                 "in one process)") from None


#: Seconds :func:`close` waits for a pool to end before it kills the workers still alive.
CLOSE_TIMEOUT_S = 10.0
#: Seconds :func:`close` waits for ``terminate`` of a pool whose workers it killed.
_LOST_TIMEOUT_S = 2.0


def close(pool: Pool | None, failed: bool, timeout_s: float = CLOSE_TIMEOUT_S) -> None:
    """End a pool: let its workers exit after their jobs (``failed`` False, called once every job's
    result is in), or stop them at once (an error or an interrupt; ``close`` + ``join`` then could
    wait for a long job). Returns within about ``2 * timeout_s`` seconds whatever state the pool is in.

    A worker that died before the pool was closed (a signal) may have held one of the pool's queue
    locks, which then stays taken for ever: ``Pool.join`` waits for workers that never get their
    stop sentinel and ``Pool.terminate`` for that lock. Such a pool is ended by killing its workers,
    and every wait here is bounded: the ending runs in a daemon thread joined with ``timeout_s``
    [s]; when it has not returned by then, the workers still alive are killed (SIGKILL) and the
    pool's handler threads are left to the interpreter's exit (they are daemons).
    """
    if pool is None:
        return
    if _lost(pool):  # its queues may be locked for ever: do not wait for the workers' exit
        failed = True
        _kill(pool)
        timeout_s = min(timeout_s, _LOST_TIMEOUT_S)  # terminate() of a pool without workers returns at once or never
    if _ended(pool, pool.terminate if failed else pool.close, timeout_s):
        return
    _kill(pool)
    if not failed:  # terminate() too, so that the pool's exit handler does not wait at the interpreter's exit
        _ended(pool, pool.terminate, timeout_s)


def _lost(pool: Pool) -> bool:
    """Whether a worker of a :func:`fork` pool exited before the pool was closed (they exit only then)."""
    return any(w.exitcode is not None for w in getattr(pool, "biped_ocp_workers", []))


def _kill(pool: Pool) -> None:
    """SIGKILL every worker of ``pool`` still alive (those forked first and their replacements) and
    reap them (a killed process exits at once; the wait is bounded all the same)."""
    procs = {id(w): w for w in [*getattr(pool, "biped_ocp_workers", []), *getattr(pool, "_pool", [])]}
    for w in procs.values():
        if w.exitcode is None:
            try:
                w.kill()
            except (OSError, ValueError):  # already reaped or closed
                pass
    for w in procs.values():
        try:
            w.join(timeout=1.0)
        except (AssertionError, ValueError):  # not a child of this process (never started) or closed
            pass


def _ended(pool: Pool, first, timeout_s: float) -> bool:
    """Run ``first()`` then ``pool.join()`` in a daemon thread; whether they returned within
    ``timeout_s`` [s] (a thread left waiting on a lock held by a dead worker never keeps the
    interpreter from exiting)."""
    def end() -> None:
        first()
        pool.join()

    ender = threading.Thread(target=end, name="ending a worker pool", daemon=True)
    ender.start()
    ender.join(timeout_s)
    return not ender.is_alive()


def leave_interrupts_to_parent() -> None:
    """A worker's signal handlers: SIGINT ignored (Ctrl-C goes to the whole process group: the parent
    handles it and ends the workers), SIGTERM ends the worker quietly (default action)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _worker_init(quiet: bool) -> None:
    if quiet:
        progress.disable()
    else:
        progress.lines_only()
    leave_interrupts_to_parent()


@contextmanager
def held_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back (their handlers run right after), in the main thread only.

    The handlers are swapped rather than the signals blocked: the kernel may deliver a signal to
    any thread (a BLAS thread), and Python then runs its handler in the main thread anyway.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    stop = (signal.SIGINT, signal.SIGTERM)
    old = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in stop}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)
