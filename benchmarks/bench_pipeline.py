#!/usr/bin/env python
"""Benchmark: the three-step pipeline against the same steps written the obvious way (target: at least 20x faster at the same accuracy).

For each motion (problems/biobiped1_hopping.yaml, problems/biobiped1_running.yaml), in one process:

1. the project pipeline ``run_pipeline(loaded)`` (CasADi CVODES on C-compiled right-hand sides with
   exact Jacobians): one warm-up call (compilation / loading of the cached libraries excluded), then
   the median of ``--repeats`` calls, with the integration wall time of steps 1 and 3 from
   ``result.stats``; the median of ``--repeats`` calls ``run_pipeline(loaded, biped)`` reusing one
   model (whose simulators it caches); one more call under ``tracemalloc`` for the Python-heap peak;
2. the baseline ``benchmarks/baseline_scipy.py``: ``scipy.integrate.solve_ivp`` (BDF, Jacobian by
   scipy's finite differences) on Python + Pinocchio right-hand sides of the same model, control laws,
   tolerances and 1 ms output grid; run once, and up to ``--baseline-repeats`` times (median) if a run
   takes less than 60 s;
3. optionally (``--reference-variant``, on by default) the baseline once more with the reference
   q_d(t) evaluated by the reference's CasADi function instead of its NumPy ``evaluate`` (identical
   values): the NumPy evaluation of the 132-harmonic hopping series costs about 2 ms per scalar call
   and dominates the baseline's step 1, so this shows how much of the ratio is owed to it;
4. agreement of the two (and, with ``--tight``, on by default, of both against the project at
   rtol 1e-7 / atol 1e-9): step-3 voltage differences, peak |U| per joint, peak vertical GRF per foot,
   final base height.

Timings are printed, never asserted: the machine is shared and noisy, so medians and ratios are quoted.
The BDF/Radau choice for the baseline: ``--compare-methods`` times both on 0.32 s of each motion
(BDF took about half Radau's time on both in development). "Same accuracy" means the same rtol/atol;
the achieved accuracy is shown by the tight-tolerance column (at equal tolerances the baseline came
out closer to the tight solution than the project); ``--baseline-rtol/--baseline-atol`` loosen the
baseline to compare at matched achieved accuracy instead.

Usage::

    python -m benchmarks.bench_pipeline [--motion hopping|running|both] [--repeats 5]
        [--baseline-repeats 3] [--duration 1.5] [--baseline-method BDF|Radau]
        [--baseline-rtol R] [--baseline-atol A] [--no-reference-variant] [--no-tight] [--compare-methods]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

import casadi  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio  # noqa: E402
import scipy  # noqa: E402

from benchmarks.baseline_scipy import DEFAULT_METHOD, run_baseline  # noqa: E402
from biped_ocp.model.biped import build_biped  # noqa: E402
from biped_ocp.model.cache import BuildCache  # noqa: E402
from biped_ocp.pipeline.run import run_pipeline  # noqa: E402
from biped_ocp.spec.loader import load_problem  # noqa: E402

MOTIONS = {"hopping": ROOT / "problems" / "biobiped1_hopping.yaml",
           "running": ROOT / "problems" / "biobiped1_running.yaml"}
#: a baseline run longer than this is not repeated [s]
REPEAT_LIMIT_S = 60.0
TIGHT = ("1e-7", "1e-9")


def peak_rss_mib() -> float:
    """Peak resident set size of this process so far [MiB] (Linux ru_maxrss is in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def git_state() -> str:
    """Commit and modified files of the checkout the benchmark ran on."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.split("\n")
        dirty = [d[3:] for d in dirty if d.strip()]
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + (f" + uncommitted changes in {', '.join(dirty)}" if dirty else " (clean)")


def _fmt_t(x: float) -> str:
    return f"{x:.3f}" if x < 10 else f"{x:.1f}"


def _median_range(xs: list[float]) -> str:
    if len(xs) == 1:
        return f"{_fmt_t(xs[0])} (1 run)"
    return f"{_fmt_t(statistics.median(xs))} ({len(xs)} runs, {_fmt_t(min(xs))}..{_fmt_t(max(xs))})"


# ------------------------------------------------------------------------------------------- runs


def time_project(loaded, repeats: int) -> dict:
    """``run_pipeline`` timings: ``repeats`` calls with a fresh model each, built with the process's
    :class:`~biped_ocp.model.cache.BuildCache` (as a sizing run or a sweep builds its candidates), and
    ``repeats`` calls reusing one ``BipedModel``, each after a warm-up call; plus one fresh call under
    ``tracemalloc``. The first call (a new process: empty cache, compiled code loaded from disk or
    compiled) is timed on its own."""
    cache = BuildCache()
    t0 = time.perf_counter()
    first = run_pipeline(loaded, build_biped(loaded.problem, loaded.base_dir, cache=cache))
    first_s = time.perf_counter() - t0
    out = {"first_s": first_s, "result": first}
    for mode in ("fresh", "reused"):
        biped = build_biped(loaded.problem, loaded.base_dir, cache=cache) if mode == "reused" else None
        if biped is not None:
            run_pipeline(loaded, biped)  # warm-up
        walls, s1, s3 = [], [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            model = biped if biped is not None else build_biped(loaded.problem, loaded.base_dir, cache=cache)
            result = run_pipeline(loaded, model)
            walls.append(time.perf_counter() - t0)
            s1.append(result.stats["stiff"].wall_time_s)
            s3.append(result.stats["elastic"].wall_time_s)
        out[mode] = {"walls": walls, "stiff": s1, "elastic": s3, "result": result}
    out["result"] = out["fresh"]["result"]
    out["rss_mib"] = peak_rss_mib()
    tracemalloc.start()
    run_pipeline(loaded)
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    out["traced_mib"] = traced_peak / 2**20
    return out


def time_baseline(loaded, biped, repeats: int, method: str, reference_mode: str, duration: float) -> dict:
    """At least one baseline run; more (up to ``repeats``) while a run takes less than 60 s."""
    runs = []
    while len(runs) < max(repeats, 1):
        runs.append(run_baseline(loaded, biped, method=method, duration=duration, reference_mode=reference_mode))
        if runs[-1].wall_time_s >= REPEAT_LIMIT_S:
            break
    walls = [r.wall_time_s for r in runs]
    k = int(np.argsort(walls)[len(walls) // 2])  # the median run (upper median for an even count)
    return {"result": runs[0], "median_run": runs[k], "walls": walls, "rss_mib": peak_rss_mib()}


# ------------------------------------------------------------------------------------------- agreement


def _status(t_end: float, duration: float, ok: bool, message: str = "") -> str:
    if ok and t_end >= duration - 1e-9:
        return "ok"
    return f"FAILED at t = {t_end:.3f} s" + (f" ({message[:200]})" if message else "")


def _metrics(elastic, stiff, n: int, base_z: int) -> dict:
    """Figures compared between runs, over the first ``n`` samples."""
    return {"U": elastic["voltage"][:n], "peak_U": np.abs(elastic["voltage"][:n]).max(axis=0),
            "peak_grf": elastic["grf_z"][:n].max(axis=0), "peak_grf_st": stiff["grf_z"][:n].max(axis=0),
            "z_end": float(elastic["q"][n - 1, base_z]), "z_end_st": float(stiff["q"][n - 1, base_z]),
            "t_end": float(elastic.time[n - 1])}


def print_agreement(biped, proj, base, tight=None) -> None:
    """Side-by-side figures of the project, the baseline and (optionally) the tight-tolerance project."""
    runs = [proj, base] + ([tight] if tight is not None else [])
    n = min(len(r.elastic.time) for r in runs)
    n = min([n] + [len(r.stiff.time) for r in runs])
    z = biped.robot.coordinate_names.index("base_z")
    mp, mb = _metrics(proj.elastic, proj.stiff, n, z), _metrics(base.elastic, base.stiff, n, z)
    mt = _metrics(tight.elastic, tight.stiff, n, z) if tight is not None else None
    feet = proj.elastic.columns["grf_z"]
    print(f"\n  agreement over the common span 0..{mp['t_end']:.3f} s ({n} samples)")
    head = f"  {'':40s}{'project':>12s}{'baseline':>12s}{'base-proj':>12s}"
    if mt is not None:
        head += f"{'tight proj':>12s}{'proj-tight':>12s}{'base-tight':>12s}"
    print(head)

    def row(label, p, b, t=None, unit="", rel=False, fmt="{:.2f}"):
        def diff(a, c):
            d = a - c
            return f"{100 * d / c:+.1f}%" if rel and c != 0 else fmt.format(d) + unit
        line = f"  {label:40s}{fmt.format(p) + unit:>12s}{fmt.format(b) + unit:>12s}{diff(b, p):>12s}"
        if t is not None:
            line += f"{fmt.format(t) + unit:>12s}{diff(p, t):>12s}{diff(b, t):>12s}"
        print(line)

    du = np.abs(mb["U"] - mp["U"])
    line = f"  {'step-3 voltage max |dU| (any joint) [V]':40s}{'':24s}{du.max():>12.2f}"
    line2 = f"  {'step-3 voltage RMS dU (all joints) [V]':40s}{'':24s}{np.sqrt(np.mean(du**2)):>12.3f}"
    if mt is not None:
        dpt, dbt = np.abs(mp["U"] - mt["U"]), np.abs(mb["U"] - mt["U"])
        line += f"{'':12s}{dpt.max():>12.2f}{dbt.max():>12.2f}"
        line2 += f"{'':12s}{np.sqrt(np.mean(dpt**2)):>12.3f}{np.sqrt(np.mean(dbt**2)):>12.3f}"
    print(line)
    print(line2)
    for i, name in enumerate(biped.actuated):
        row(f"peak |U| {name} [V]", mp["peak_U"][i], mb["peak_U"][i], None if mt is None else mt["peak_U"][i])
    for k, foot in enumerate(feet):
        row(f"peak GRF z, {foot} foot, step 3 [N]", mp["peak_grf"][k], mb["peak_grf"][k],
            None if mt is None else mt["peak_grf"][k], rel=True, fmt="{:.1f}")
    for k, foot in enumerate(feet):
        row(f"peak GRF z, {foot} foot, step 1 [N]", mp["peak_grf_st"][k], mb["peak_grf_st"][k],
            None if mt is None else mt["peak_grf_st"][k], rel=True, fmt="{:.1f}")
    row(f"base height at t = {mp['t_end']:.3f} s, step 3 [mm]", 1e3 * mp["z_end"], 1e3 * mb["z_end"],
        None if mt is None else 1e3 * mt["z_end"], fmt="{:.1f}")
    row(f"base height at t = {mp['t_end']:.3f} s, step 1 [mm]", 1e3 * mp["z_end_st"], 1e3 * mb["z_end_st"],
        None if mt is None else 1e3 * mt["z_end_st"], fmt="{:.1f}")


# ------------------------------------------------------------------------------------------- main


def bench_motion(motion: str, args) -> None:
    overrides = [f"pipeline.duration_s={args.duration}"]
    loaded = load_problem(MOTIONS[motion], overrides)
    st = loaded.problem.pipeline
    integ = st.integrator
    print(f"\n=== {motion}: {args.duration:g} s of motion, rtol {integ.rtol:g}, atol {integ.atol:g}, "
          f"output step {integ.output_step_s * 1e3:g} ms ({MOTIONS[motion].relative_to(ROOT)}) ===")
    biped = build_biped(loaded.problem, loaded.base_dir)

    pj = time_project(loaded, args.repeats)
    pres = pj["result"]
    pstat = _status(pres.elastic.time[-1], args.duration, pres.status == "ok", "; ".join(pres.metadata["messages"]))
    base_loaded = loaded
    if args.baseline_rtol is not None or args.baseline_atol is not None:
        base_loaded = load_problem(MOTIONS[motion], overrides + [
            f"pipeline.integrator.rtol={args.baseline_rtol if args.baseline_rtol is not None else integ.rtol}",
            f"pipeline.integrator.atol={args.baseline_atol if args.baseline_atol is not None else integ.atol}"])
        bi = base_loaded.problem.pipeline.integrator
        print(f"  baseline tolerances overridden: rtol {bi.rtol:g}, atol {bi.atol:g} (NOT the problem's)")
    bl = time_baseline(base_loaded, biped, args.baseline_repeats, args.baseline_method, "numpy", args.duration)
    bres, bmed = bl["result"], bl["median_run"]
    bstat = _status(bres.elastic.time[-1], args.duration, bres.success,
                    "; ".join(s.message for s in bres.stats.values() if s.message))
    variant = None
    if args.reference_variant:
        variant = run_baseline(base_loaded, biped, method=args.baseline_method, duration=args.duration,
                               reference_mode="casadi")
    tight = None
    if args.tight:
        tl = load_problem(MOTIONS[motion], overrides + [f"pipeline.integrator.rtol={TIGHT[0]}",
                                                        f"pipeline.integrator.atol={TIGHT[1]}"])
        t0 = time.perf_counter()
        tight = run_pipeline(tl)
        tight_s = time.perf_counter() - t0

    fresh, reused = pj["fresh"], pj["reused"]
    p_med = statistics.median(fresh["walls"])
    r_med = statistics.median(reused["walls"])
    b_med = statistics.median(bl["walls"])
    p_s1, p_s3 = statistics.median(fresh["stiff"]), statistics.median(fresh["elastic"])
    ps, bs = pres.stats, bmed.stats
    w1, w2 = 40, 44
    baseline = f"baseline (solve_ivp {args.baseline_method}, Pinocchio)"
    print(f"  {'':36s}{'project (CVODES, compiled C)':<{w1}s}{baseline:<{w2}s}")

    def line(label, a, b):
        print(f"  {label:36s}{a:<{w1}s}{b:<{w2}s}")

    line("status", pstat.split(" (")[0], bstat.split(" (")[0])
    line("wall time, median [s]", _median_range(fresh["walls"]), _median_range(bl["walls"]))
    line("  same, model reused [s]", _median_range(reused["walls"]), "-")
    line("  first call (compile/load) [s]", _fmt_t(pj["first_s"]), "-")
    line("  step 1 stiff robot [s]", f"{_fmt_t(p_s1)} (integration)",
         f"{_fmt_t(bmed.step_times_s['stiff'])} ({_fmt_t(bs['stiff'].wall_time_s)} solve_ivp)")
    line("  step 2 computed signals [s]", "(in the rest)", _fmt_t(bmed.step_times_s["computed"]))
    line("  step 3 elastic robot [s]", f"{_fmt_t(p_s3)} (integration)",
         f"{_fmt_t(bmed.step_times_s['elastic'])} ({_fmt_t(bs['elastic'].wall_time_s)} solve_ivp)")
    line("  rest (build, step 2, outputs) [s]", _fmt_t(p_med - p_s1 - p_s3), "-")
    line("integrator steps, step 1 / 3", f"{ps['stiff'].steps} / {ps['elastic'].steps}",
         f"{bs['stiff'].steps} / {bs['elastic'].steps}")
    line("RHS evaluations, step 1 / 3", f"{ps['stiff'].rhs_evaluations} / {ps['elastic'].rhs_evaluations}",
         f"{bs['stiff'].rhs_evaluations} / {bs['elastic'].rhs_evaluations}")
    line("Jacobians, step 1 / 3", "exact (AD, compiled)",
         f"{bs['stiff'].jacobian_evaluations} / {bs['elastic'].jacobian_evaluations} (finite differences)")
    line("peak RSS of the process [MiB]", f"{pj['rss_mib']:.0f} (after the project runs)",
         f"{bl['rss_mib']:.0f} (after the baseline runs)")
    line("tracemalloc peak, one run [MiB]", f"{pj['traced_mib']:.1f} (Python heap only)", "-")
    for who, stat in (("project", pstat), ("baseline", bstat)):
        if stat != "ok":
            print(f"  {who}: {stat}")
    note = "" if pstat == "ok" and bstat == "ok" else "  (NOT like for like: a run failed, see status)"
    print(f"  ratio baseline / project (medians): {b_med / p_med:.0f}x with a fresh model per call, "
          f"{b_med / r_med:.0f}x with the model reused{note}")
    if variant is not None:
        vstat = _status(variant.elastic.time[-1], args.duration, variant.success)
        print(f"  baseline with q_d(t) from the reference's CasADi function instead of NumPy evaluate (1 run): "
              f"{_fmt_t(variant.wall_time_s)} s (step 1 {_fmt_t(variant.step_times_s['stiff'])} s, step 3 "
              f"{_fmt_t(variant.step_times_s['elastic'])} s, {vstat}) -> ratio {variant.wall_time_s / p_med:.0f}x / "
              f"{variant.wall_time_s / r_med:.0f}x")
    if tight is not None:
        tstat = _status(tight.elastic.time[-1], args.duration, tight.status == "ok",
                        "; ".join(tight.metadata["messages"]))
        print(f"  project at rtol {TIGHT[0]} / atol {TIGHT[1]} (accuracy reference for the agreement table): "
              f"{tight_s:.2f} s, steps {tight.stats['stiff'].steps} / {tight.stats['elastic'].steps}, {tstat}")
    print_agreement(biped, pres, bres, tight)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--motion", choices=("hopping", "running", "both"), default="both")
    ap.add_argument("--repeats", type=int, default=5, help="timed project runs after the warm-up (median)")
    ap.add_argument("--baseline-repeats", type=int, default=3,
                    help=f"baseline runs (median); a run over {REPEAT_LIMIT_S:g} s is not repeated")
    ap.add_argument("--duration", type=float, default=1.5, help="simulated time [s]")
    ap.add_argument("--baseline-method", choices=("BDF", "Radau"), default=DEFAULT_METHOD)
    ap.add_argument("--baseline-rtol", type=float, default=None,
                    help="baseline rtol (default the problem's), to compare at matched achieved accuracy")
    ap.add_argument("--baseline-atol", type=float, default=None, help="baseline atol (default the problem's)")
    ap.add_argument("--no-reference-variant", dest="reference_variant", action="store_false",
                    help="skip the baseline run with the CasADi reference evaluation")
    ap.add_argument("--no-tight", dest="tight", action="store_false",
                    help="skip the tight-tolerance project run used as accuracy reference")
    ap.add_argument("--compare-methods", action="store_true",
                    help="time the baseline with BDF and with Radau on 0.32 s of each motion first")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    motions = ("hopping", "running") if args.motion == "both" else (args.motion,)
    print("biped_ocp pipeline benchmark: project vs solve_ivp + Pinocchio baseline")
    print(f"  checkout {git_state()}")
    print(f"  Python {platform.python_version()}, CasADi {casadi.__version__}, Pinocchio {pinocchio.__version__}, "
          f"SciPy {scipy.__version__}, NumPy {np.__version__}; {os.cpu_count()} CPUs, "
          f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"  peak RSS after imports: {peak_rss_mib():.0f} MiB")
    if args.compare_methods:
        for motion in motions:
            loaded = load_problem(MOTIONS[motion])
            biped = build_biped(loaded.problem, loaded.base_dir)
            for method in ("BDF", "Radau"):
                r = run_baseline(loaded, biped, method=method, duration=0.32)
                print(f"  baseline {motion}, 0.32 s, {method}: {r.wall_time_s:.2f} s "
                      f"(steps {r.stats['stiff'].steps} / {r.stats['elastic'].steps})")
    for motion in motions:
        bench_motion(motion, args)
    print(f"\n  peak RSS of the whole benchmark: {peak_rss_mib():.0f} MiB; load average at the end "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
