"""Benchmark of the hopping OCP (target: both legs, >= 160 intervals per 0.32 s cycle, target < 5 s).

Solves ``problems/ocp_hopping.yaml`` from the pipeline-based initial guess (the pipeline's step 3
run once; its time is printed separately), continuation stages included, twice in one process:
the first call builds the transcription and IPOPT's derivative functions (the set-up); the second
reuses them and is timed from the guess. Prints set-up time, iterations, time per iteration, time in
function evaluations (IPOPT's t_wall_nlp_* statistics), wall time, peak memory (getrusage).

Both legs (the default, ``--symmetry none``): the file's continuation stages, and one more at the
problem's own contact, are solved on the base and one leg mirrored (``ocp.continuation[k].symmetry``);
the both-legs problem then starts from that solution with the left leg copied and the multipliers
halved on every leg row, a KKT point of it (``Nlp.represented_warm_start``), so IPOPT only confirms
it. ``--direct`` solves every stage on both legs (the baseline to compare with in the same run).

Run: ``python -m benchmarks.bench_ocp [--intervals 160] [--symmetry mirror|none] [--hessian per_point] [key=value ...]``;
with ``--running`` the
same for ``problems/ocp_running.yaml`` (half-cycle running at 2.0 m/s, from its template guess, its own
mesh unless ``--intervals``; target < 60 s after the first call).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path

from biped_ocp import api
from biped_ocp.ocp.run import solve_ocp
from biped_ocp.pipeline.run import run_pipeline

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "ocp_hopping.yaml"
RUNNING = PROBLEM.with_name("ocp_running.yaml")


def _report(label: str, outcome) -> None:
    s = outcome.solve
    t = outcome.timing
    its = sum(st.iterations for st in outcome.stages)
    solve = t.solve_s
    nlp = {k: v for k, v in s.timing.items() if k.startswith("t_wall_nlp")}
    evals = sum(nlp.values())
    print(f"{label}: status {s.status}, stages {[st.status for st in outcome.stages]}")
    print(f"  set-up {t.setup_s:.2f} s (transcription {t.transcription_s:.2f} s), solve {solve:.2f} s over "
          f"{its} iterations ({1e3 * solve / max(its, 1):.1f} ms/iteration), total {t.total_s:.2f} s")
    print(f"  in function evaluations {sum(st.function_eval_s for st in outcome.stages):.2f} s of the solve's "
          f"{solve:.2f} s (every stage); final stage: {s.iterations} iterations, {s.timing['solve']:.2f} s, in function "
          f"evaluations {evals:.2f} s (" + ", ".join(f"{k[11:]} {v:.2f}" for k, v in nlp.items()) + ")")
    for k, st in enumerate(outcome.stages):
        print(f"    stage {k + 1}: {_stage_line(st)}")
    m = outcome.metrics
    if m.gait is not None:
        g = m.gait
        print(f"  running: speed {g.average_speed_m_per_s:.3f} m/s, step {g.step_length_m:.3f} m, flight per "
              f"step {g.flight_time_per_step_s * 1e3:.1f} ms, peak GRF {g.peak_vertical_grf_bw:.2f} BW")
    clear = "none" if m.clearance_mid_flight_m is None else f"{m.clearance_mid_flight_m * 100:.2f} cm"
    print(f"  objective {s.objective:.4f}, flight {m.flight_time_s * 1e3:.0f} ms, clearance {clear}, peak U "
          + ", ".join(f"{k} {v:.1f}" for k, v in m.peak_voltage_v.items()))


def _stage_line(st) -> str:
    """A stage report in one line: mesh, scheme, contact smoothing, start, status, iterations, time."""
    c = st.setting
    return (f"{c.intervals} intervals ({c.transcription}), smoothing {c.smoothing_m:g} m, start {st.start}: "
            f"{st.status}, {st.iterations} iterations, {st.wall_time_s:.2f} s ({st.function_eval_s:.2f} s in function "
            "evaluations" + (f", {1e3 * st.wall_time_s / st.iterations:.0f} ms per iteration)" if st.iterations else ")"))


def _compare_warm_start(loaded, biped, guess_source) -> None:
    """The same continuation with and without IPOPT's primal-dual warm start, side by side (solve times
    exclude the set-up; both are printed)."""
    runs = {}
    for flag in ("false", "true"):
        variant = api.load(loaded.path, [*loaded.overrides, f"ocp.solver.warm_start={flag}"])
        runs[flag] = out = solve_ocp(variant, biped, guess_source, resim=False)
        _report(f"warm_start={flag}", out)
        for st in out.stages:
            print(f"    stage {_stage_line(st)}")
    off, on = runs["false"], runs["true"]
    for k, (a, b) in enumerate(zip(off.stages, on.stages)):
        print(f"stage {k + 1}: iterations {a.iterations} -> {b.iterations} (x{b.iterations / max(a.iterations, 1):.2f}),"
              f" solve {a.wall_time_s:.1f} -> {b.wall_time_s:.1f} s (x{b.wall_time_s / max(a.wall_time_s, 1e-9):.2f})")
    print(f"total solve {off.timing.solve_s:.1f} -> {on.timing.solve_s:.1f} s "
          f"(x{on.timing.solve_s / off.timing.solve_s:.2f}), set-up {off.timing.setup_s:.1f} / "
          f"{on.timing.setup_s:.1f} s; objective {off.solve.objective:.5g} / {on.solve.objective:.5g}")


def mirrored_stages(spec) -> str:
    """Override of ``ocp.continuation``: the file's stages solved on one leg mirrored, and one more mirrored
    at the problem's own contact; the both-legs problem then starts from that solution with its
    multipliers (``ocp.continuation[k].symmetry``)."""
    stages = [{**st.model_dump(exclude_none=True), "symmetry": "mirror"} for st in spec.continuation]
    return "ocp.continuation=" + json.dumps(stages + [{"symmetry": "mirror"}])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, default=None, help="default 160 (hopping), the file's (running)")
    ap.add_argument("--running", action="store_true", help="problems/ocp_running.yaml (half-cycle running)")
    ap.add_argument("--refine", action="store_true", help="then solve on 2N intervals from the N optimum and compare "
                    "objective (tolerance 3 %%) and per-joint peak |U| (tolerance 1 V)")
    ap.add_argument("--calls", type=int, default=2, help="solves in one process (the first builds the set-up)")
    ap.add_argument("--mumps-pivot-order", type=int, default=None,
                    help="hopping: ocp.solver.mumps_pivot_order (0 AMD: 8x faster MUMPS here; default the file's)")
    ap.add_argument("--compare-warm-start", action="store_true",
                    help="hopping: solve with ocp.solver.warm_start off, then on (one call each, same process); "
                    "print iterations and solve time per stage and their ratios")
    ap.add_argument("--symmetry", choices=("mirror", "none"), default="none",
                    help="none: both legs as decision variables (the target's setting); mirror: one leg + base")
    ap.add_argument("--refine-mu-init", type=float, default=None,
                    help="the 2N solve's monotone barrier start (default: the problem's ocp.solver.mesh_start_mu_init)")
    ap.add_argument("--refine-levels", type=int, default=1,
                    help="--refine: how many doublings (2: N -> 2N -> 4N, each against the one before)")
    ap.add_argument("--refine-tolerances", type=float, nargs=2, default=(0.03, 1.0), metavar=("REL", "VOLTS"),
                    help="objective (relative) and peak |U| [V] tolerances of --refine (default 0.03 1.0)")
    ap.add_argument("--direct", action="store_true",
                    help="--symmetry none: every continuation stage on both legs (the baseline); default: the file's "
                    "stages and one more at the problem's contact solved mirrored, then both legs from that solution")
    ap.add_argument("--hessian", choices=("expanded", "per_point"), default=None,
                    help="ocp.solver.hessian (default the file's): per_point assembles the exact Hessian from a "
                    "compiled per-point Hessian (same values to rounding; IPOPT's path may part later)")
    ap.add_argument("overrides", nargs="*", metavar="key=value", help="problem overrides, as for biped-ocp optimize")
    args = ap.parse_args()
    if args.running:
        loaded = api.load(RUNNING, ([f"ocp.mesh.intervals={args.intervals}"] if args.intervals else [])
                          + args.overrides)
        args.intervals, args.symmetry = loaded.problem.ocp.mesh.intervals, loaded.problem.ocp.symmetry
    else:
        args.intervals = args.intervals or 160
        loaded = api.load(PROBLEM, [f"ocp.mesh.intervals={args.intervals}", f"ocp.symmetry={args.symmetry}"]
                          + ([f"ocp.solver.mumps_pivot_order={args.mumps_pivot_order}"]
                             if args.mumps_pivot_order is not None else []) + args.overrides)
    if args.hessian:
        loaded = api.load(loaded.path, [*loaded.overrides, f"ocp.solver.hessian={args.hessian}"])
    if not args.running and args.symmetry == "none" and not args.direct:
        loaded = api.load(loaded.path, [*loaded.overrides, mirrored_stages(loaded.problem.ocp)])
    print("continuation: " + " -> ".join(json.dumps(st.model_dump(exclude_none=True)) for st in
                                         loaded.problem.ocp.continuation) + f" -> final ({loaded.problem.ocp.symmetry})")
    biped = api.model(loaded)
    t0 = time.perf_counter()
    guess_source = run_pipeline(loaded, biped)
    if args.compare_warm_start:
        _compare_warm_start(loaded, biped, guess_source)
        return
    print(f"{loaded.problem.name}, {args.intervals} intervals, symmetry {args.symmetry}; pipeline "
          f"{time.perf_counter() - t0:.2f} s; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    first = solve_ocp(loaded, biped, guess_source, resim=False)
    _report("first call (builds the transcription and derivatives)", first)
    last = first
    for k in range(1, args.calls):
        cpu = time.process_time()
        last = solve_ocp(loaded, biped, guess_source, resim=False)
        guess = "template" if args.running else "pipeline"
        _report(f"call {k + 1} (from the {guess} guess; the solvers of the first call reused)", last)
        print(f"  process CPU time {time.process_time() - cpu:.1f} s (load average {os.getloadavg()[0]:.1f})")
    print(f"  variables {last.metadata.variables}, constraints {last.metadata.constraints}, Hessian "
          f"{last.metadata.hessian}")
    print(f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    if args.refine:
        _refine(loaded, biped, last, *args.refine_tolerances, mu_init=args.refine_mu_init, levels=args.refine_levels)


def _refine(loaded, biped, outcome, rel_objective: float = 0.03, volts: float = 1.0,
            mu_init: float | None = None, levels: int = 1) -> None:
    """Mesh refinement (:func:`biped_ocp.ocp.run.refine_mesh`): the problem on 2N intervals from the N
    optimum interpolated, at the problem's contact (``levels`` > 1: then 4N from the 2N optimum, ...);
    objective and per-joint peak |U| of each level against the one before and the stated tolerances."""
    from biped_ocp.ocp.run import refine_mesh

    m1 = outcome.metrics.to_dict()
    for ref in refine_mesh(loaded, biped, outcome, mu_init=mu_init, levels=levels):
        res, m2 = ref.solve, ref.metrics.to_dict()
        print(f"{ref.line()}; {res.iterations} iterations, {ref.wall_time_s:.1f} s (set-up included)")
        if res.success:
            print(f"  objective change {100 * ref.objective_change:.2f} % (tolerance {100 * rel_objective:g} %), "
                  f"largest peak |U| change {max(ref.peak_voltage_change_v.values()):.2f} V (tolerance {volts:g} V)")
        for k in ("cycle_time_s", "step_length_m", "flight_time_per_step_s", "peak_vertical_grf_bw"):
            if k in m1 and k in m2:
                print(f"  {k}: {m1[k]:.4g} -> {m2[k]:.4g}")
        print(f"  within tolerance: {ref.within(rel_objective, volts)}")
        m1 = m2


if __name__ == "__main__":
    main()
