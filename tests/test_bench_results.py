"""benchmarks/results.py: figures read from the benchmarks' output, the table kept across partial runs."""

from __future__ import annotations

import pytest

from benchmarks import results

SCREEN = """candidates: 1813110 (9391 feasible)
wall time: median 2.888 s of 5 runs (min 2.888 s, max 2.888 s); CPU time (all threads): median 2.802 s
"""
RUN = """biped-ocp run biobiped1_hopping.yaml: 5 fresh processes each (after a warm-up), ...
run, without animation, wall [s]                 4.10     4.00     4.20   exit codes [0]
run, with animation, wall [s]                    4.58     4.58     4.58   exit codes [0]
"""
BATCH = """engine                                  ok  wall [s]  jobs/min  job own [s]  overhead/job [s] overhead %
in-process, sequential (no engine)      2/2       0.94     128.2        0.468             0.002         0%
local engine, 2 workers                 2/2       3.80      31.6        0.470             3.329       708%
"""
PIPELINE = """=== hopping: 0.32 s of motion, rtol 1e-05, atol 1e-07
  ratio baseline / project (medians): 54x with a fresh model per call, 55x with the model reused
"""
OCP = """first call: status Solve_Succeeded, stages ['ok']
  set-up 3.00 s (transcription 1.00 s), solve 20.00 s over 100 iterations (200.0 ms/iteration), total 25.00 s
second call: status Solve_Succeeded, stages ['ok']
  set-up 0.00 s (transcription 1.00 s), solve 10.00 s over 50 iterations (200.0 ms/iteration), total 11.00 s
"""


@pytest.mark.parametrize("name, text, figure", [
    ("screen", SCREEN, "1,813,110 candidates screened in 2.888 s (median of 5 runs)"),
    ("run", RUN, "biped-ocp run wall time 4.10 s without animation, 4.58 s with animation (median of 5 fresh "
                 "processes)"),
    ("batch", BATCH, "in-process, sequential (no engine): 128.2 jobs/min (2/2 ok); local engine, 2 workers: 31.6 "
                     "jobs/min (2/2 ok)"),
    ("pipeline", PIPELINE, "hopping: 54x faster than the solve_ivp baseline (55x with the model reused)"),
    ("ocp", OCP, "last call: Solve_Succeeded, 50 iterations, solve 10.00 s (200.0 ms per iteration)"),
])
def test_figures_from_the_output(name, text, figure):
    assert results.BENCHMARKS[name].figure(text) == figure
    assert results.BENCHMARKS[name].figure("nothing printed") is None


def test_table_keeps_earlier_rows_and_names_what_is_pending(tmp_path):
    path = tmp_path / "RESULTS.md"
    row = {"benchmark": "screen", "date": "2026-12-25 03:45 UTC", "commit": "abc1234", "machine": "cpu | x, 2 cores",
           "command": "`python -m benchmarks.bench_screen --runs 1` (quick)", "figure": "1 s"}
    path.write_text(results.render({"screen": row}), encoding="utf-8")
    assert results.read_rows(path) == {"screen": row}
    text = path.read_text(encoding="utf-8")
    assert "Pending: not run yet: run, batch, pipeline, ocp; run at the quick sizes only: screen." in text
    assert "| ocp | - | - | - | `python -m benchmarks.bench_ocp --symmetry mirror --calls 2` | pending (not run yet) |" in text


def test_choose():
    assert [b.name for b in results.choose(None, False)] == ["screen", "run", "batch", "pipeline"]
    assert [b.name for b in results.choose("ocp,run", False)] == ["ocp", "run"]
    with pytest.raises(SystemExit, match="unknown benchmark"):
        results.choose("screan", False)
