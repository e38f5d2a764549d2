"""The forked-pool helper: when jobs may fork, and that a pool's jobs come back."""

from __future__ import annotations

import multiprocessing
import threading

import pytest

from biped_ocp import workers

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
