"""Benchmark of the analytic sizing screen (target: the whole catalog in under 10 s).

One synthetic but realistic hopping demand (3.125 Hz, 1000 samples per cycle, BioBiped1
magnitudes: peak joint speeds 21 / 42 / 37 rpm as reported in Sec. V-A, joint torques +/-20 (hip),
+/-30 (knee), +/-25 N m (ankle) with a second harmonic, Table I springs and d_e = 0.05 N m s/rad)
is screened against every maxon motor x compatible gearhead of the shipped catalog x a 10-value
n_p grid (1..10) for three joints. Each joint carries the step-3 motor PD of the hopping problem
(kp 32 N m/rad, kd 5 N m s/rad, Table I), so the screen evaluates its controller-aware rows bin by
bin of the motor loop (:mod:`biped_ocp.sizing.tracking`), as ``biped-ocp size`` does; ``--ideal``
screens perfect tracking (no controller rows, one basis for all candidates; the screen before
the controller-aware prediction).

Prints the number of candidates, the wall time (median of 5 runs after a warm-up run), candidates
per second, the time to rank the unit types (summarize_units, median), the CPU time of the process
(all threads; the screen runs one thread per core) and the load average (other processes on the
machine inflate the wall time), and peak memory (resident set size from getrusage, and the traced
Python/NumPy allocation peak of one extra run under tracemalloc).

Run: ``python -m benchmarks.bench_screen [--runs 5] [--ideal]``
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import statistics
import time
import tracemalloc

import numpy as np

from biped_ocp.catalog import load_catalog
from biped_ocp.sizing import JointDemand, screen, summarize_units
from biped_ocp.sizing.demand import MotorTracking

FREQUENCY_HZ = 3.125
SAMPLES = 1000
#: joint -> (peak joint speed [rpm], torque amplitude [N m], spring K [N m/rad], torque phase [rad])
JOINTS = {"hip": (21.0, 20.0, 260.0, 0.3), "knee": (42.0, 30.0, 100.0, 0.5), "ankle": (37.0, 25.0, 290.0, 0.2)}


#: The hopping problem's step-3 motor PD (Table I: kp 32 N m/rad, kd 5 N m s/rad).
TRACKING = MotorTracking(kp=32.0, kd=5.0)


def hopping_demand(tracking: MotorTracking | None = TRACKING) -> list[JointDemand]:
    """Three periodic joint demands of BioBiped1 hopping magnitude (with ``tracking`` as controller)."""
    period = 1.0 / FREQUENCY_HZ
    omega = 2.0 * math.pi * FREQUENCY_HZ
    t = np.arange(SAMPLES) * period / SAMPLES
    demands = []
    for name, (speed_rpm, torque, stiffness, phase) in JOINTS.items():
        amplitude = speed_rpm * 2.0 * math.pi / 60.0 / omega
        q = amplitude * np.sin(omega * t)
        tau = torque / 1.25 * (np.sin(omega * t + phase) + 0.25 * np.sin(2.0 * omega * t + phase))
        demands.append(JointDemand(name, t, q, tau, stiffness, 0.05, period_s=period, controller=tracking))
    return demands


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs (median reported)")
    parser.add_argument("--ideal", action="store_true", help="perfect tracking (no controller rows)")
    args = parser.parse_args()

    t0 = time.perf_counter()
    catalog = load_catalog()
    load_s = time.perf_counter() - t0
    demands = hopping_demand(None if args.ideal else TRACKING)
    grid = np.arange(1.0, 11.0)

    result = screen(demands, catalog, grid)  # warm-up
    times, cpu = [], []
    for _ in range(args.runs):
        del result  # keep one table alive at a time
        t0, c0 = time.perf_counter(), time.process_time()
        result = screen(demands, catalog, grid)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    tracemalloc.start()
    screen(demands, catalog, grid)
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    median = statistics.median(times)
    rank_times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        all_units = summarize_units(result, "mass")
        rank_times.append(time.perf_counter() - t0)
    units = all_units[:3]
    print(f"catalog: {len(catalog.motors)} motors, {len(catalog.gearheads)} gearheads, {catalog.n_pairs} compatible pairs "
          f"(loaded in {load_s:.2f} s, not timed)")
    print(f"demand: 3 joints x {SAMPLES} samples, {FREQUENCY_HZ} Hz; n_p grid: {len(grid)} values; "
          f"{'perfect tracking' if args.ideal else f'step-3 controller kp {TRACKING.kp:g}, kd {TRACKING.kd:g}'}")
    print(f"candidates: {len(result)} ({result.n_feasible} feasible)")
    print(f"wall time: median {median:.3f} s of {args.runs} runs (min {min(times):.3f} s, max {max(times):.3f} s); "
          f"CPU time (all threads): median {statistics.median(cpu):.3f} s; {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"throughput: {len(result) / median:,.0f} candidates/s")
    print(f"ranking: {len(all_units)} unit types (summarize_units) in median {statistics.median(rank_times):.3f} s")
    print(f"peak memory: {rss_mb:.0f} MB resident (getrusage), {traced_peak / 2**20:.0f} MB traced allocations (tracemalloc)")
    for k, u in enumerate(units, start=1):
        print(f"best unit {k}: {u.motor} + {u.gearhead}, {u.mass:.3f} kg, margin {u.margin:.3f}, n_p {u.n_p}")


if __name__ == "__main__":
    main()
