"""The forked-pool helper: when jobs may fork, and that a pool's jobs come back."""

from __future__ import annotations

import multiprocessing
import threading

import pytest

from biped_ocp import workers
from biped_ocp.errors import UserError

ENV = "BIPED_OCP_TEST_WORKERS"


def _square(k: int) -> int:
    return k * k


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
def test_worker_count_and_a_pool(monkeypatch):
    monkeypatch.setenv(ENV, "2")
    assert workers.worker_count(5, ENV) == 2
    assert workers.worker_count(1, ENV) == 0  # one job: run it here
    monkeypatch.setenv(ENV, "1")
    assert workers.worker_count(5, ENV) == 0 and workers.forked_pool(5, ENV) is None
    monkeypatch.setenv(ENV, "two")
    with pytest.raises(UserError, match=f"{ENV}='two': allowed: a whole number"):
        workers.worker_count(5, ENV)
    # the pipeline report's own count reads its variable the same way (was a ValueError traceback)
    from biped_ocp.report.pipeline_report import _n_workers

    monkeypatch.setenv("BIPED_OCP_REPORT_WORKERS", "many")
    with pytest.raises(UserError, match="BIPED_OCP_REPORT_WORKERS='many': allowed: a whole number"):
        _n_workers(None)
    monkeypatch.setenv("BIPED_OCP_REPORT_WORKERS", "1")
    assert _n_workers(None) == 1
    monkeypatch.delenv("BIPED_OCP_REPORT_WORKERS")
    monkeypatch.setenv(ENV, "2")
    seen = []
    thread = threading.Thread(target=lambda: seen.append(workers.worker_count(5, ENV)))
    thread.start()
    thread.join()
    assert seen == [0], "a job outside the main thread (a Dask worker's) must not fork"
    pool = workers.forked_pool(3, ENV, quiet=True)
    failed = True
    try:
        assert [job.get(timeout=60) for job in [pool.apply_async(_square, (k,)) for k in range(3)]] == [0, 1, 4]
        failed = False
    finally:
        workers.close(pool, failed)


def _log_folder(_: int) -> str:
    from biped_ocp.ocp.nlp import _new_iteration_log

    return str(_new_iteration_log().parent)


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
def test_forked_workers_write_iteration_logs_of_their_own(monkeypatch):
    """Two multi-start workers never share an IPOPT output file (they would share the parent's folder and
    file counter), and a worker's folder is gone when it exits (pool workers skip ``atexit``)."""
    from pathlib import Path

    monkeypatch.setenv(ENV, "2")
    parent = _log_folder(0)
    pool = workers.forked_pool(2, ENV, quiet=True)
    failed = True
    try:
        folders = [job.get(timeout=60) for job in [pool.apply_async(_log_folder, (k,)) for k in range(4)]]
        failed = False
    finally:
        workers.close(pool, failed)
    assert parent not in folders and 1 <= len(set(folders)) <= 2, (parent, folders)
    assert not any(Path(f).exists() for f in folders), folders
    assert Path(parent).exists()


def _count_in_child(queue) -> None:
    import os

    os.environ[ENV] = "2"
    queue.put(workers.worker_count(5, ENV))


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
def test_no_workers_inside_a_daemonic_process():
    """A local batch worker is a daemonic process, which may not have children: its jobs run one after another."""
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_count_in_child, args=(queue,), daemon=True)
    proc.start()
    try:
        assert queue.get(timeout=60) == 0
    finally:
        proc.join(timeout=60)


def _die_or_square(k: int) -> int:
    import os
    import signal as _signal

    if k == 1:
        os.kill(os.getpid(), _signal.SIGKILL)  # as the out-of-memory killer would
    return k * k


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
def test_a_killed_worker_is_an_error_not_a_hang(monkeypatch):
    """multiprocessing.Pool replaces a killed worker and drops its job: ``job.get()`` would wait for
    ever. ``workers.result`` raises WorkerLost (exit code 1, the signal and the variable named)."""
    from biped_ocp.errors import WorkerLost

    monkeypatch.setenv(ENV, "2")
    pool = workers.forked_pool(3, ENV, quiet=True)
    try:
        jobs = [pool.apply_async(_die_or_square, (k,)) for k in range(3)]
        assert workers.result(pool, jobs[0], poll_s=0.1) == 0
        with pytest.raises(WorkerLost, match=rf"killed by signal 9 \(SIGKILL\).*{ENV}=1 runs the jobs") as err:
            workers.result(pool, jobs[1], poll_s=0.1)
        assert err.value.exit_code == 1
    finally:
        workers.close(pool, failed=True)


def _wait_for_death(procs, timeout_s: float = 30.0) -> None:
    import time

    end = time.monotonic() + timeout_s
    while any(p.exitcode is None for p in procs) and time.monotonic() < end:
        time.sleep(0.05)


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
@pytest.mark.parametrize("busy", [False, True], ids=["idle", "busy"])
@pytest.mark.parametrize("failed", [False, True], ids=["done", "failed"])
def test_close_returns_when_the_workers_were_killed(busy, failed):
    """Workers killed with SIGKILL (the out-of-memory killer) may leave a queue lock of the pool taken:
    Pool.join then waits for ever for workers that never get their stop sentinel and Pool.terminate for
    the lock. workers.close must return all the same (bounded waits, then the workers are killed)."""
    import os
    import signal as _signal
    import time

    pool = workers.fork(2, ENV, workers.leave_interrupts_to_parent)
    first = list(pool._pool)
    try:
        assert [job.get(timeout=60) for job in [pool.apply_async(_square, (k,)) for k in range(4)]] == [0, 1, 4, 9]
        if busy:
            [pool.apply_async(time.sleep, (60,)) for _ in range(2)]
            time.sleep(0.5)
        for w in first:
            os.kill(w.pid, _signal.SIGKILL)
        _wait_for_death(first)
        time.sleep(0.3)  # the pool's handler forks replacements meanwhile
        closer = threading.Thread(target=workers.close, args=(pool, failed), daemon=True)
        closer.start()
        closer.join(30.0)
        assert not closer.is_alive(), "workers.close hung on a pool whose workers were killed"
        assert not [p for p in multiprocessing.active_children() if p in pool._pool], "workers left alive"
    finally:
        for p in [*first, *pool._pool]:
            if p.exitcode is None:
                p.kill()


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
def test_no_alone_pool_while_another_thread_runs(monkeypatch):
    """Forking a multi-threaded process copies the locks the other threads hold: jobs asked to run
    alone (the report figures) then run in this process; the other pools still fork."""
    monkeypatch.setenv(ENV, "2")
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        assert not workers.only_thread()
        assert workers.forked_pool(3, ENV, quiet=True, alone=True) is None
        pool = workers.forked_pool(3, ENV, quiet=True)
        try:
            assert pool.apply_async(_square, (3,)).get(timeout=60) == 9
        finally:
            workers.close(pool, failed=False)
    finally:
        stop.set()
        other.join()
