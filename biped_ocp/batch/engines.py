"""Where jobs run: local worker processes, or a Dask distributed scheduler.

Both engines take the jobs and a callback that is called in the driving process, once per job,
as each finishes; the callback commits the record. The jobs themselves are the same function
(:func:`biped_ocp.batch.jobs.run_job`) on plain data, so a sweep moves from one engine to the
other without changes.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, Callable, Sequence

from biped_ocp.batch.jobs import preload, run_job
from biped_ocp.batch.plan import JobSpec
from biped_ocp.errors import UserError
from biped_ocp.workers import held_signals

OnResult = Callable[[JobSpec, dict[str, Any]], None]

#: Extra time a local worker gets past a job's limit before the engine ends its process [s]
#: (the job's own cooperative checks come first).
KILL_GRACE_S = 5.0


def _die_with_parent() -> None:
    """Linux: have the kernel end this worker if the driving process dies (kill -9 included)."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _worker_main(conn: Connection) -> None:
    """Loop of a local worker process: receive a job, send its record back."""
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driving process handles Ctrl-C and ends the workers
    preload()
    try:
        conn.send("ready")
    except (BrokenPipeError, OSError):
        return
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        try:
            conn.send(run_job(spec))
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Slot:
    process: Any
    conn: Connection
    spec: JobSpec | None = None
    started: float = 0.0
    ready: bool = False


def _failure(spec: JobSpec, status: str, error: str, wall: float, worker: str) -> dict[str, Any]:
    return {"id": spec.id, "status": status, "feasible": None, "margin": None, "binding": None, "mass_kg": None,
            "energy_j": None, "figures": {}, "error": error, "wall_s": wall, "worker": worker, "rss_mb": None}


class LocalEngine:
    """Worker processes on this machine (``spawn``: each starts clean and loads compiled code from disk).

    Parameters
    ----------
    workers : int
        Number of processes.
    kill_grace_s : float
        See :data:`KILL_GRACE_S`.
    """

    name = "local"

    def __init__(self, workers: int, kill_grace_s: float = KILL_GRACE_S):
        if workers < 1:
            raise UserError(f"--workers {workers}: allowed: 1 or more")
        self.workers = workers
        self.kill_grace_s = kill_grace_s
        self._ctx = mp.get_context("spawn")

    def _start(self) -> _Slot:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_worker_main, args=(child,), daemon=True, name="biped-ocp-batch-worker")
        with held_signals():
            proc.start()
        child.close()
        return _Slot(proc, parent)

    @staticmethod
    def _stop(slot: _Slot, kill: bool = False) -> None:
        if kill and slot.process.is_alive():
            slot.process.kill()
        else:
            try:
                slot.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        slot.process.join(timeout=5)
        if slot.process.is_alive():
            slot.process.kill()
            slot.process.join()
        slot.conn.close()

    def run(self, phases: Sequence[Sequence[JobSpec]], on_result: OnResult) -> None:
        """Run every job, phase after phase (the same worker processes); ``on_result(spec, record)``
        in this process as each finishes."""
        queue = [list(reversed(p)) for p in phases if p]
        pending = queue.pop(0) if queue else []
        slots = [self._start() for _ in range(min(self.workers, max((len(p) for p in phases), default=0)))]
        try:
            while pending or queue or any(s.spec is not None for s in slots):
                if not pending and queue and all(s.spec is None for s in slots):
                    pending = queue.pop(0)  # the previous phase is complete
                for s in slots:
                    if s.ready and s.spec is None and pending:
                        s.spec, s.started = pending.pop(), time.perf_counter()
                        s.conn.send(s.spec)
                ready = wait([s.conn for s in slots] + [s.process.sentinel for s in slots], timeout=0.5)
                now = time.perf_counter()
                for i, s in enumerate(slots):
                    if not s.ready:  # starting: imports the package, then says "ready"
                        if s.conn in ready:
                            try:
                                s.ready = s.conn.recv() == "ready"
                            except (EOFError, OSError):
                                pass
                        if not s.ready and (s.process.sentinel in ready or not s.process.is_alive()):
                            raise RuntimeError(f"a local batch worker could not start (exit code "
                                               f"{s.process.exitcode})")
                        continue
                    if s.spec is None:
                        continue
                    spec, worker = s.spec, f"{os.uname().nodename}:{s.process.pid}"
                    if s.conn in ready:
                        try:
                            outcome = s.conn.recv()
                        except (EOFError, OSError):
                            outcome = None
                        if outcome is not None:
                            s.spec = None
                            on_result(spec, outcome)
                            continue
                    if s.process.sentinel in ready or not s.process.is_alive():
                        code = s.process.exitcode
                        self._stop(s, kill=True)
                        slots[i] = self._start()
                        on_result(spec, _failure(spec, "failed", f"the worker process died while running the job "
                                                 f"(exit code {code})", now - s.started, worker))
                    elif now - s.started > spec.timeout_s + self.kill_grace_s:
                        self._stop(s, kill=True)
                        slots[i] = self._start()
                        on_result(spec, _failure(spec, "timeout", f"time limit of {spec.timeout_s:g} s exceeded: the "
                                                 f"job did not stop by itself and its worker process was ended after "
                                                 f"{now - s.started:.1f} s", now - s.started, worker))
        finally:
            for s in slots:
                self._stop(s, kill=s.spec is not None)


#: Address schemes of a Dask scheduler.
SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")


def check_address(address: str) -> None:
    """Refuse what is not a scheduler address (``SCHEME://HOST:PORT`` or ``HOST:PORT``) before any job runs.

    Raises
    ------
    UserError
        Naming the address and the allowed forms.
    """
    scheme, sep, rest = address.strip().partition("://")
    if not sep:
        scheme, rest = "tcp", address.strip()
    host, colon, port = rest.rstrip("/").rpartition(":")
    ok = scheme in SCHEMES and (scheme == "inproc" or (colon and host and port.isdigit() and 0 < int(port) < 65536
                                                      and not any(c in host for c in " /?#")))
    if not ok:
        raise UserError(f"--scheduler {address!r}: not a Dask scheduler address; allowed: tcp://HOST:PORT (or "
                        f"HOST:PORT, or the schemes {', '.join(s + '://' for s in SCHEMES[1:])})")


class DaskEngine:
    """A running Dask distributed scheduler (``tcp://host:port``): one task per job.

    Tasks are keyed by job identity; records are written here, in the client, as futures
    complete, so a task that the scheduler re-runs after losing its worker is still recorded
    once. A job that cannot complete at all (its workers died repeatedly, :class:`KilledWorker`)
    is recorded as failed with that error.

    Parameters
    ----------
    address : str
        Scheduler address.
    connect_timeout_s : float
        How long to wait for the scheduler [s].
    """

    name = "dask"

    def __init__(self, address: str, connect_timeout_s: float = 20.0):
        check_address(address)
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UserError("--scheduler needs Dask distributed: pip install 'biped_ocp[batch]'") from None
        self.address = address
        self.connect_timeout_s = connect_timeout_s
        self._client: Any = None

    def connect(self) -> None:
        """Connect to the scheduler (before any job runs, so a wrong address fails at once).

        Raises
        ------
        UserError
            The scheduler cannot be reached within ``connect_timeout_s``.
        """
        from distributed import Client

        if self._client is not None:
            return
        try:
            self._client = Client(self.address, timeout=f"{self.connect_timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise UserError(f"--scheduler {self.address}: cannot reach the Dask scheduler ({exc}); start one "
                            "(dask scheduler) or give its address, tcp://HOST:PORT") from None

    def close(self) -> None:
        """Close the connection to the scheduler (if any)."""
        if self._client is not None:
            self._client.close()
            self._client = None

    def run(self, phases: Sequence[Sequence[JobSpec]], on_result: OnResult) -> None:
        """Run every job on the cluster, phase after phase; ``on_result(spec, record)`` here as each finishes."""
        self.connect()
        try:
            for specs in phases:
                self._run_phase(self._client, specs, on_result)
        finally:
            self.close()

    @staticmethod
    def _run_phase(client: Any, specs: Sequence[JobSpec], on_result: OnResult) -> None:
        from distributed import as_completed

        if not specs:
            return
        by_key = {}
        futures = []
        for spec in specs:
            fut = client.submit(run_job, spec, key=f"biped-ocp-job-{spec.id}", pure=False)
            by_key[fut.key] = spec
            futures.append(fut)
        start = time.perf_counter()
        for fut in as_completed(futures, loop=client.loop):
            spec = by_key[fut.key]
            try:
                outcome = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, a worker-side error: recorded, the sweep goes on
                outcome = _failure(spec, "failed", f"{type(exc).__name__} on the Dask cluster: {exc}",
                                   time.perf_counter() - start, "dask")
            fut.release()
            on_result(spec, outcome)
