#!/usr/bin/env python
"""Benchmark: batch throughput of pipeline jobs per engine.

One sweep of ``--jobs`` pipeline designs of the hopping problem (RE 30 + GP 32 A/C 66:1 units x
n_p values; ``--duration`` s of motion each) is run:

1. in this process, one job after the other (no engine: the jobs' own time);
2. by the local engine with 1 and with 2 worker processes;
3. on a local Dask cluster (``dask scheduler`` and 2 ``dask worker`` processes, 1 thread each,
   started here and not timed; the workers' first task imports the package and is timed).

The compiled code is warmed once before the timings (one job in this process), as ``biped-ocp
batch`` does. Per engine: wall time (including the local workers' start-up), pipeline jobs per
minute, the mean of the jobs' own wall times (measured inside each job), the per-job overhead of
the engine = wall x workers / jobs - mean own time (what a job slot spends on anything but the job:
start-up, transport, recording), and the peak resident memory of each worker process (from
``getrusage`` inside the jobs). Figures are printed, never asserted.

Usage::

    python -m benchmarks.bench_batch [--jobs 12] [--duration 1.5] [--no-dask]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PROBLEM = ROOT / "problems" / "biobiped1_hopping_catalog.yaml"
BIN = Path(sys.executable).parent


def _sweep(folder: Path, jobs: int, duration: float) -> Path:
    n_values = max(1, (jobs + 1) // 2)
    values = ", ".join(f"{2.0 + 2.0 * i / max(n_values - 1, 1):.4f}" for i in range(n_values))
    path = folder / "bench.yaml"
    path.write_text(f"""\
name: bench
base: {PROBLEM}
overrides: [pipeline.duration_s={duration}, report.animation=false]
job: {{kind: pipeline, timeout_s: 600}}
axes:
  - {{kind: units, motors: ["310007"], ratio_min: 60, ratio_max: 70}}
  - {{kind: values, name: n_p, field: "actuators.joints.*.lever_ratio", values: [{values}]}}
""", encoding="utf-8")
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_dask(folder: Path, workers: int = 2) -> tuple[str, list[subprocess.Popen]]:
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = (folder / "dask.log").open("w")
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=log, stderr=subprocess.STDOUT)]
    for i in range(workers):
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-nanny",
                                       "--no-dashboard", "--local-directory", str(folder / f"w{i}")],
                                      stdout=log, stderr=subprocess.STDOUT))
    with Client(address, timeout="60s") as client:
        client.wait_for_workers(workers, timeout=120)
    return address, procs


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


def _measure(label: str, sweep, jobs, slots: int, **options) -> dict:
    from biped_ocp.batch import BatchOptions, Store, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = run_sweep(sweep, BatchOptions(out_dir=Path(tmp), warm=False, report=False, **options), jobs=jobs)
        wall = time.perf_counter() - t0
        with Store(summary.database) as store:
            rows = store.rows()
    own = [r["wall_s"] for r in rows]
    rss: dict[str, float] = {}
    for r in rows:
        rss[r["worker"]] = max(rss.get(r["worker"], 0.0), r["rss_mb"] or 0.0)
    return {"label": label, "jobs": len(rows), "ok": sum(r["status"] == "ok" for r in rows), "wall": wall,
            "per_min": 60 * len(rows) / wall, "own": statistics.mean(own),
            "overhead": wall * slots / len(rows) - statistics.mean(own), "rss": sorted(rss.values())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--jobs", type=int, default=12, help="pipeline jobs per engine")
    parser.add_argument("--duration", type=float, default=1.5, help="simulated motion per job [s]")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask cluster")
    args = parser.parse_args()

    from biped_ocp.batch import plan_jobs
    from biped_ocp.batch.jobs import run_job
    from biped_ocp.spec.sweep import load_sweep

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = load_sweep(_sweep(folder, args.jobs, args.duration))
        jobs = plan_jobs(sweep)[: args.jobs]
        print(f"{len(jobs)} pipeline jobs, {args.duration:g} s of hopping each; {os.cpu_count()} cores")
        t0 = time.perf_counter()
        run_job(jobs[0])
        print(f"warm-up (compilation or loading of the cached libraries, one job): {time.perf_counter() - t0:.2f} s")
        t0 = time.perf_counter()
        own = [run_job(j)["wall_s"] for j in jobs]
        wall = time.perf_counter() - t0
        results = [{"label": "in-process, sequential (no engine)", "jobs": len(jobs), "ok": len(jobs), "wall": wall,
                    "per_min": 60 * len(jobs) / wall, "own": statistics.mean(own),
                    "overhead": wall / len(jobs) - statistics.mean(own), "rss": [run_job(jobs[0])["rss_mb"]]}]
        results.append(_measure("local engine, 1 worker", sweep, jobs, 1, workers=1))
        results.append(_measure("local engine, 2 workers", sweep, jobs, 2, workers=2))
        if not args.no_dask:
            address, procs = _start_dask(folder)
            try:
                results.append(_measure("Dask, 2 workers x 1 thread", sweep, jobs, 2, scheduler=address))
            finally:
                _stop(procs)
    print(f"{'engine':36s} {'ok':>5s} {'wall [s]':>9s} {'jobs/min':>9s} {'job own [s]':>12s} "
          f"{'overhead/job [s]':>17s} {'overhead %':>10s}  peak RSS per worker [MB]")
    for r in results:
        print(f"{r['label']:36s} {r['ok']:>2d}/{r['jobs']:<2d} {r['wall']:9.2f} {r['per_min']:9.1f} {r['own']:12.3f} "
              f"{r['overhead']:17.3f} {100 * r['overhead'] / r['own']:9.0f}%  "
              + ", ".join(f"{x:.0f}" for x in r["rss"]))


if __name__ == "__main__":
    main()
