"""``biped-ocp run`` end to end, warm cache: wall time and where it goes.

    python -m benchmarks.bench_run                       # default problem, 5 runs each
    python -m benchmarks.bench_run --repeat 7 --problem problems/biobiped1_running.yaml
    python -m benchmarks.bench_run --source /tmp/old_tree   # the same measurement of another checkout

Prints, as medians over ``--repeat`` fresh processes (after one warm-up run that fills the compiled
code cache):

* the wall time of ``biped-ocp run <problem>`` without and with the animation (``--no-animation`` /
  ``--animation``), as the user sees it (process start to exit), and its CPU time (user + system of
  the process and its report workers), which depends less on what else the machine is doing;
* the time until the command is ready to work (interpreter start and the imports of ``run``'s
  modules), measured in a separate fresh process;
* the stages the command reports on stderr (model, pipeline, verification, tolerance re-run,
  report), parsed from its plain progress lines (``[  t s] <stage>: done in <d> s``);
* the cost of each figure and file of the report drawn one after the other in one process (CPU
  seconds the report's worker processes share), and the CPU count the workers can use.

The machine is shared: compare figures taken in the same time window, and prefer medians.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_STAGE = re.compile(r"^\[\s*[\d.]+ s\]\s+(?P<name>.+?): done in (?P<dt>[\d.]+) s$")

_IMPORTS = ("import time; t = time.perf_counter(); "
            "from biped_ocp.cli.main import main; import biped_ocp.api, biped_ocp.pipeline.run, "
            "biped_ocp.report.pipeline_report, biped_ocp.reproduction; "
            "print(time.perf_counter() - t)")


def _env(source: Path | None) -> dict[str, str]:
    # the processes run in a scratch directory: ``python -m`` puts the working directory first on
    # sys.path, which would shadow ``--source``
    env = dict(os.environ)
    env.pop("CI", None)
    if source is not None:
        env["PYTHONPATH"] = str(source) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _run_once(problem: Path, out: Path, animation: bool,
              env: dict[str, str]) -> tuple[float, float, dict[str, float], int]:
    cmd = [sys.executable, "-m", "biped_ocp", "run", str(problem), "--out", str(out),
           "--animation" if animation else "--no-animation"]
    t, c = time.perf_counter(), _cpu()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=out.parent)
    wall, cpu = time.perf_counter() - t, _cpu() - c
    stages: dict[str, float] = {}
    for line in proc.stderr.splitlines():
        m = _STAGE.match(line.strip())
        if m:
            name = re.sub(r"report: .*", "report", m["name"])
            stages[name] = stages.get(name, 0.0) + float(m["dt"])
    return wall, cpu, stages, proc.returncode


def _figure_costs(problem: Path) -> dict[str, float]:
    """Each report task drawn in this process, one after the other [s]."""
    from biped_ocp import api
    from biped_ocp.report import pipeline_report as pr

    loaded = api.load(problem)
    result = api.simulate(loaded)
    folder = Path(tempfile.mkdtemp(prefix="bench_run_fig_"))
    costs = {}
    try:
        for task, _ in pr._tasks(result, animation=True):
            t = time.perf_counter()
            pr._run_task(result, folder, task)
            costs[task] = time.perf_counter() - t
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return costs


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", type=Path, default=ROOT / "problems" / "biobiped1_hopping.yaml")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--source", type=Path, default=None,
                    help="another source tree to measure (put first on PYTHONPATH), e.g. an older commit")
    ap.add_argument("--no-figures", action="store_true", help="skip the per-figure breakdown")
    args = ap.parse_args(argv)
    env = _env(args.source)
    problem = args.problem.resolve()
    tmp = Path(tempfile.mkdtemp(prefix="bench_run_"))
    try:
        print(f"biped-ocp run {problem.name}: {args.repeat} fresh processes each (after a warm-up), "
              f"source {args.source or ROOT}; CPUs available {len(os.sched_getaffinity(0))}, "
              f"load average {os.getloadavg()[0]:.2f}")
        _run_once(problem, tmp / "warm", True, env)  # fills the compiled-code cache
        imports = []
        for _ in range(args.repeat):
            out = subprocess.run([sys.executable, "-c", _IMPORTS], capture_output=True, text=True, env=env, cwd=tmp)
            imports.append(float(out.stdout.strip().splitlines()[-1]) if out.returncode == 0 else float("nan"))
        rows = {}
        for anim in (False, True):
            walls, cpus, per_stage, codes = [], [], {}, set()
            for k in range(args.repeat):
                wall, cpu, stages, rc = _run_once(problem, tmp / f"r{int(anim)}_{k}", anim, env)
                walls.append(wall)
                cpus.append(cpu)
                codes.add(rc)
                for name, dt in stages.items():
                    per_stage.setdefault(name, []).append(dt)
            rows[anim] = (walls, cpus, per_stage, codes)
        print(f"\n{'':44}{'median':>9}{'min':>9}{'max':>9}")
        print(f"{'imports of run (fresh process) [s]':44}{statistics.median(imports):9.2f}{min(imports):9.2f}"
              f"{max(imports):9.2f}")
        for anim in (False, True):
            walls, cpus, per_stage, codes = rows[anim]
            label = "with animation" if anim else "without animation"
            print(f"{'run, ' + label + ', wall [s]':44}{statistics.median(walls):9.2f}{min(walls):9.2f}"
                  f"{max(walls):9.2f}   exit codes {sorted(codes)}")
            print(f"{'  CPU time, process and workers [s]':44}{statistics.median(cpus):9.2f}{min(cpus):9.2f}"
                  f"{max(cpus):9.2f}")
            for name, values in per_stage.items():
                print(f"{'  stage: ' + name[:34]:44}{statistics.median(values):9.2f}{min(values):9.2f}"
                      f"{max(values):9.2f}")
        if not args.no_figures and args.source is None:
            costs = _figure_costs(problem)
            print(f"\nreport tasks drawn one after the other in one process (the workers share these) [s]:"
                  f" total {sum(costs.values()):.2f}")
            for task, dt in costs.items():
                print(f"  {task:40}{dt:9.2f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
