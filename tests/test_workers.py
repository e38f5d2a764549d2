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
