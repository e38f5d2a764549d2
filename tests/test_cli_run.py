"""``biped-ocp run`` as a user runs it: where reports go, what survives, version, exit codes of typer.

Real processes in a scratch working directory (``report.directory`` is relative: ``reports/``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from biped_ocp import api
from biped_ocp.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
HOPPING = ROOT / "problems" / "biobiped1_hopping.yaml"
#: An override that changes no compiled code and no result (so the run reuses the warm cache).
HARMLESS = "checks.design.max_peak_grf_bw=20.0"


def _run(args: list[str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    return subprocess.run([sys.executable, "-m", "biped_ocp", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=timeout)


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip().startswith("biped-ocp 0.")


def test_usage_error_exit_code(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run"])  # missing FILE
    assert exc.value.code == 2


def test_overrides_get_their_own_folder(tmp_path):
    loaded = api.load(HOPPING, [HARMLESS])
    expected = Path("reports") / f"biobiped1_hopping__{api.overrides_hash([HARMLESS])}"
    assert api.report_dir(loaded) == expected
    assert api.report_dir(api.load(HOPPING)) == Path("reports") / "biobiped1_hopping"
    proc = _run(["run", str(HOPPING), HARMLESS, "--no-animation"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    folder = tmp_path / expected
    assert f"the report goes to {expected}" in proc.stdout, proc.stdout[-1500:]
    assert f"report: {expected / 'index.html'}" in proc.stdout
    s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    assert s["overrides"] == [HARMLESS] and s["metadata"]["overrides"] == [HARMLESS]
    assert not (tmp_path / "reports" / "biobiped1_hopping").exists(), "the problem's own folder was written"
    assert sorted(p.name for p in (tmp_path / "reports").iterdir()) == [expected.name], "temporary folder left"


def test_run_after_size_keeps_the_sizing_report(tmp_path):
    """``size`` then ``run`` of the same problem (and overrides): the sizing report survives."""
    narrow = ["sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0]", "sizing.confirm=0", "sizing.shortlist=1"]
    proc = _run(["size", str(HOPPING), *narrow], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    folder = tmp_path / "reports" / f"biobiped1_hopping__{api.overrides_hash(narrow)}"
    sizing = sorted(p.relative_to(folder) for p in (folder / "sizing").rglob("*") if p.is_file())
    assert Path("sizing/index.html") in sizing, sizing
    before = {p: (folder / p).read_bytes() for p in sizing}
    proc = _run(["run", str(HOPPING), *narrow, "--no-animation"], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (folder / "index.html").is_file() and (folder / "summary.json").is_file()
    after = {p: (folder / p).read_bytes() for p in sizing}
    assert after == before, "run changed or removed the sizing report"


def test_size_refuses_demands_of_an_implausible_simulation(tmp_path, capsys):
    """A start 0.5 m inside the ground: `size` says so (exit 1), screens nothing and writes no report."""
    out = tmp_path / "sizing"
    with pytest.raises(SystemExit) as exc:
        main(["size", str(ROOT / "problems" / "biobiped1_hopping.yaml"), "motion.initial_clearance_m=-0.5",
              "pipeline.duration_s=0.32", "--out", str(out)])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "demand simulation is implausible" in err and "ground_penetration" in err and "Nothing was screened" in err
    assert not out.exists()


def test_console_script_exits_quickly_with_every_line_and_code(tmp_path):
    """The console entry (``python -m biped_ocp``) ends with os._exit after the exit handlers: every
    line of a long listing still arrives through a pipe, and the exit codes are main()'s."""
    run = [sys.executable, "-m", "biped_ocp"]
    listing = subprocess.run(run + ["catalog", "list"], capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0, listing.stderr
    inproc = subprocess.run([sys.executable, "-c", "import sys\nfrom biped_ocp.cli.main import main\n"
                             "sys.argv = ['biped-ocp', 'catalog', 'list']\nmain()"],
                            capture_output=True, text=True, timeout=120)
    assert inproc.returncode == 0 and listing.stdout == inproc.stdout and listing.stdout.count("\n") > 600
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: {}\nnot_a_section: 1\n", encoding="utf-8")
    refused = subprocess.run(run + ["validate", str(bad)], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "not_a_section" in refused.stderr
    assert subprocess.run(run + ["--version"], capture_output=True, text=True, timeout=60).returncode == 0
