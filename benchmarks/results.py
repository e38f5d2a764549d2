"""Run the benchmarks and write benchmarks/RESULTS.md: one current table (date, commit, machine, command, figure).

Each benchmark runs in a fresh process; its headline figure is read from what it prints. Rows of
benchmarks not run this time are kept from the existing RESULTS.md (with their own date, commit
and machine), and a benchmark never run is listed as pending with the command that would fill it.

    python -m benchmarks.results --quick                 # every benchmark but the heavy ones, small sizes
    python -m benchmarks.results --only screen,run       # the full sizes of these two
    python -m benchmarks.results --all                   # every benchmark, the heavy OCP one included

``--quick`` uses smaller sizes (fewer repeats, shorter motions): its figures answer "does it
still run, and roughly how fast", not the targets, and its rows say "quick" in the command.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import re
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().with_name("RESULTS.md")
COLUMNS = ("benchmark", "date", "commit", "machine", "command", "figure")


def _screen(out: str) -> str | None:
    m = re.search(r"candidates: (\d+).*?wall time: median ([\d.]+) s of (\d+) runs", out, re.S)
    return m and f"{int(m.group(1)):,} candidates screened in {m.group(2)} s (median of {m.group(3)} runs)"


def _run(out: str) -> str | None:
    n = re.search(r": (\d+) fresh processes each", out)
    walls = dict(re.findall(r"run, (without|with) animation, wall \[s\]\s+([\d.]+)", out))
    if not walls:
        return None
    parts = [f"{walls[k]} s {k} animation" for k in ("without", "with") if k in walls]
    return f"biped-ocp run wall time {', '.join(parts)} (median of {n.group(1) if n else '?'} fresh processes)"


def _pipeline(out: str) -> str | None:
    found = re.findall(r"=== (\w+):.*?ratio baseline / project \(medians\): (\d+)x with a fresh model per call, "
                       r"(\d+)x with the model reused", out, re.S)
    return "; ".join(f"{motion}: {a}x faster than the solve_ivp baseline ({b}x with the model reused)"
                     for motion, a, b in found) or None


def _batch(out: str) -> str | None:
    rows = re.findall(r"^(\S[^\n]*?)\s+(\d+)/(\d+)\s+([\d.]+)\s+([\d.]+)\s+[\d.]+", out, re.M)
    return "; ".join(f"{label.strip()}: {per_min} jobs/min ({ok}/{jobs} ok)" for label, ok, jobs, _, per_min in rows) \
        or None


def _ocp(out: str) -> str | None:
    found = re.findall(r"status (\S+),.*?solve ([\d.]+) s over (\d+) iterations \(([\d.]+) ms/iteration\)", out, re.S)
    if not found:
        return None
    status, solve, its, ms = found[-1]
    return f"last call: {status}, {its} iterations, solve {solve} s ({ms} ms per iteration)"


@dataclass(frozen=True)
class Benchmark:
    """One benchmark: its module, arguments (full and quick), whether it is heavy, and its figure."""

    name: str
    module: str
    full: tuple[str, ...]
    quick: tuple[str, ...]
    figure: Callable[[str], str | None]
    heavy: bool = False

    def command(self, quick: bool) -> list[str]:
        """The command line (``python -m benchmarks.<module> ...``)."""
        return ["python", "-m", f"benchmarks.{self.module}", *(self.quick if quick else self.full)]


BENCHMARKS = {b.name: b for b in (
    Benchmark("screen", "bench_screen", (), ("--runs", "1"), _screen),
    Benchmark("run", "bench_run", (), ("--repeat", "1", "--no-figures"), _run),
    Benchmark("batch", "bench_batch", (), ("--jobs", "2", "--duration", "0.32", "--no-dask"), _batch),
    Benchmark("pipeline", "bench_pipeline", (), ("--motion", "hopping", "--duration", "0.32", "--repeats", "1",
                                                 "--baseline-repeats", "1", "--no-reference-variant", "--no-tight"),
              _pipeline),
    Benchmark("ocp", "bench_ocp", ("--symmetry", "mirror", "--calls", "2"), ("--symmetry", "mirror", "--intervals",
                                                                                "40", "--calls", "2"), _ocp, heavy=True),
)}


def machine() -> str:
    """CPU model, core count and the load average now (the machine may be shared)."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = f", load {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}{load}"


def commit() -> str:
    """The checkout's short commit, ``+changes`` when the work tree differs from it."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=ROOT).stdout.strip()

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + ("+changes" if git("status", "--porcelain", "--untracked-files=no") else "")


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def read_rows(path: Path) -> dict[str, dict[str, str]]:
    """The rows of an existing RESULTS.md table, by benchmark name (empty without the file)."""
    if not path.is_file():
        return {}
    rows = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        if len(cells) == len(COLUMNS) and cells[0] in BENCHMARKS and cells[1] != "-":  # not a pending row
            rows[cells[0]] = dict(zip(COLUMNS, cells))
    return rows


def pending(bench: Benchmark) -> dict[str, str]:
    """The row of a benchmark not run yet."""
    return {"benchmark": bench.name, "date": "-", "commit": "-", "machine": "-",
            "command": f"`{' '.join(bench.command(False))}`", "figure": "pending (not run yet)"}


def run(bench: Benchmark, quick: bool, timeout_s: float) -> dict[str, str]:
    """Run one benchmark in a fresh process; its row."""
    cmd = bench.command(quick)
    date = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    where, start = machine(), time.perf_counter()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    try:
        proc = subprocess.run([sys.executable, *cmd[1:]], capture_output=True, text=True, cwd=ROOT, env=env,
                              timeout=timeout_s, stdin=subprocess.DEVNULL)
        figure = bench.figure(proc.stdout)
        if proc.returncode != 0 or figure is None:
            tail = (proc.stderr.strip().splitlines() or ["no output"])[-1][:160]
            figure = f"no figure: exit {proc.returncode} ({tail})" if figure is None else \
                f"{figure} (exit {proc.returncode})"
    except subprocess.TimeoutExpired:
        figure = f"no figure: stopped after {timeout_s:g} s (--timeout)"
    wall = time.perf_counter() - start
    label = " (quick)" if quick else ""
    return {"benchmark": bench.name, "date": date, "commit": commit(), "machine": where,
            "command": f"`{' '.join(cmd)}`{label}", "figure": f"{figure}; benchmark wall {wall:.0f} s"}


def render(rows: dict[str, dict[str, str]]) -> str:
    """RESULTS.md: a short header and one table, a row per benchmark."""
    lines = ["# Benchmark results", "",
             "Written by `python -m benchmarks.results` (see its `--help`); each row is the latest run of one "
             "benchmark. Rows marked (quick) used smaller sizes: they show the benchmark runs and its order of "
             "magnitude, not its target. The machine may be shared: the load average is in the machine column.", "",
             *_pending_line(rows), "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for name in BENCHMARKS:
        row = rows.get(name) or pending(BENCHMARKS[name])
        lines.append("| " + " | ".join(_cell(row[c]) for c in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def _pending_line(rows: dict[str, dict[str, str]]) -> list[str]:
    """A sentence naming the benchmarks not run yet and those run at the quick sizes only (none: nothing)."""
    never = [n for n in BENCHMARKS if n not in rows]
    quick = [n for n in BENCHMARKS if n in rows and rows[n]["command"].endswith("(quick)")]
    parts = ([f"not run yet: {', '.join(never)}"] if never else []) + \
        ([f"run at the quick sizes only: {', '.join(quick)}"] if quick else [])
    return [f"Pending: {'; '.join(parts)}.", ""] if parts else []


def choose(only: str | None, everything: bool) -> list[Benchmark]:
    """The benchmarks to run: those named by ``only``, else every one (the heavy ones only with ``everything``)."""
    if only:
        names = [n.strip() for n in only.split(",") if n.strip()]
        unknown = [n for n in names if n not in BENCHMARKS]
        if unknown:
            raise SystemExit(f"--only: unknown benchmark(s) {', '.join(unknown)}; allowed: {', '.join(BENCHMARKS)}")
        return [BENCHMARKS[n] for n in names]
    return [b for b in BENCHMARKS.values() if everything or not b.heavy]


def main(argv: list[str] | None = None) -> int:
    """Run the chosen benchmarks and write the table; exit 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a few minutes in all without the heavy ones)")
    ap.add_argument("--only", help=f"comma-separated benchmarks of {', '.join(BENCHMARKS)}")
    ap.add_argument("--all", action="store_true", help="also the heavy ones (" +
                    ", ".join(b.name for b in BENCHMARKS.values() if b.heavy) + ")")
    ap.add_argument("--out", type=Path, default=RESULTS, help="the table (default benchmarks/RESULTS.md)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per benchmark [s]")
    args = ap.parse_args(argv)
    chosen = choose(args.only, args.all)  # checked before any benchmark runs
    rows = read_rows(args.out)
    for bench in chosen:
        print(f"running {bench.name}: {' '.join(bench.command(args.quick))} ...", flush=True)
        rows[bench.name] = run(bench, args.quick, args.timeout)
        print(f"  {rows[bench.name]['figure']}", flush=True)
        args.out.write_text(render(rows), encoding="utf-8")  # a row kept even if a later benchmark is stopped
    args.out.write_text(render(rows), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
