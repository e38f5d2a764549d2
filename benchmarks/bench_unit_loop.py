"""Benchmark of the OCP in the loop of sizing: unit optimizations per minute, warm against cold.

On ``problems/biobiped1_hopping_sizing.yaml`` (or ``--problem``): the screen ranks the catalog, the loop
(:func:`biped_ocp.ocp.unit_loop.optimize_units`) re-optimizes the best unit of each motor frame x gearhead
family (``--units``; ``--margin`` widens the screen's margin to find that many), the first cold and every
other warm-started from its optimum on the one NLP; then ``--cold`` of the warm-started units are solved
again cold (the pipeline's guess through the problem's continuation, on the same NLP), in the same run.
Prints per unit the solve's wall time and iterations, the medians, and unit optimizations per minute
both ways (solve time only: the screen, the step-3 runs of the fixed motion and the re-simulations are
printed apart).

Run: ``python -m benchmarks.bench_unit_loop [--units 10] [--cold 3] [--margin 1.0] [key=value ...]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from biped_ocp import api, progress
from biped_ocp.ocp.unit_loop import optimize_units
from biped_ocp.sizing.job import run_sizing

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "biobiped1_hopping_sizing.yaml"


def _cold_times(loaded, result, loop, units, count: int) -> list[tuple[str, float, int, str]]:
    """(unit, solve s, iterations, status) of ``count`` warm-started units (screen ``units``) solved again cold."""
    from biped_ocp.ocp.unit_loop import _solve_unit

    out = []
    for u in [u for u in loop.units if u.start == "warm"][:count]:
        summary = next(s for s in units if (s.motor, s.gearhead) == (u.motor, u.gearhead))
        res, _ = _solve_unit(loaded, summary, loaded.problem.sizing.ocp.intervals, result, None)
        out.append((u.label, res.timing.solve_s, int(sum(st.iterations for st in res.stages)), res.solve.status))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", type=Path, default=PROBLEM)
    ap.add_argument("--units", type=int, default=10)
    ap.add_argument("--cold", type=int, default=3)
    ap.add_argument("--margin", type=float, default=1.0)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    progress.disable()
    loaded = api.load(args.problem, [*args.overrides, f"sizing.ocp.units={args.units}",
                                     f"sizing.ocp.screen_margin={args.margin}", "sizing.ocp.enabled=true"])
    biped = api.model(loaded)
    t0 = time.perf_counter()
    result = api.simulate(loaded, biped)
    outcome = run_sizing(loaded, biped, result)
    print(f"pipeline + screen + step-3 confirmations: {time.perf_counter() - t0:.1f} s "
          f"({len(outcome.units)} unit types)")
    t0 = time.perf_counter()
    loop = optimize_units(loaded, biped, result, outcome.units, outcome.catalog)
    total = time.perf_counter() - t0
    print(f"loop: {len(loop.units)} units on {loop.intervals} intervals in {total:.1f} s (solves, re-simulations "
          "and the fixed motion's step 3 of each)")
    for u in loop.units:
        print(f"  {u.label:55s} {u.start:30s} {u.iterations:5d} it {u.wall_s:7.2f} s  {u.outcome}"
              + (f", {u.verdict.status} {u.verdict.margin:+.3f}" if u.verdict is not None else ""))
    warm = [u.wall_s for u in loop.units if u.start == "warm"]
    cold = _cold_times(loaded, result, loop, outcome.units, args.cold)
    for label, wall, iters, status in cold:
        print(f"  cold again: {label:55s} {iters:5d} it {wall:7.2f} s  {status}")
    first = loop.units[0].wall_s if loop.units else float("nan")
    if warm:
        mw = statistics.median(warm)
        print(f"warm: {len(warm)} units, median solve {mw:.2f} s -> {60 / mw:.1f} unit optimizations per minute "
              f"(50 in {50 * mw / 60:.1f} min of solve)")
    if cold:
        mc = statistics.median([w for _, w, _, _ in cold])
        print(f"cold: {len(cold)} units (and the first unit {first:.1f} s), median solve {mc:.2f} s -> "
              f"{60 / mc:.1f} per minute; warm/cold median ratio {statistics.median(warm) / mc:.3f}" if warm else "")


if __name__ == "__main__":
    main()
