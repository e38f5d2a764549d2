"""Every report kind in headless Chromium at 1280 px: the verdict banner first, nothing wider than the page.

Uses Debian's ``/usr/bin/chromium`` when it is installed (``apt-get install chromium``) and installs
nothing; skipped without it. Each report comes from the cheapest command of its verb.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PARETO_TOY

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
HOPPING = str(PROBLEMS / "biobiped1_hopping.yaml")
OCP = str(ROOT / "tests" / "data" / "ocp_band_hopping.yaml")
CHROMIUM = os.environ.get("BIPED_OCP_CHROMIUM", "/usr/bin/chromium")
WIDTH = 1280
SHORT = "pipeline.duration_s=0.32"
TINY_OCP = ["ocp.mesh.intervals=16", "ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
            "ocp.elastic.enabled=false", "ocp.starts.from_store=false"]
SIZING = PROBLEMS / "biobiped1_hopping_sizing.yaml"
#: size --ocp on a coarse loop (12 intervals, soft contact, two units; as tests/test_unit_loop.py)
SIZING_TOY = ["pipeline.duration_s=0.7", "report.animation=false", "ocp.mesh.intervals=12", "ocp.settle_cycles=1",
              "ocp.continuation=[]", "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
              "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
              "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0, 4.0]", "sizing.confirm=1",
              "sizing.shortlist=1", "sizing.ocp.units=2", "sizing.ocp.screen_margin=1.0"]
SWEEP = f"""\
description: "two lever ratios, analytic screen of the problem's unit"
base: {HOPPING}
job: {{kind: screen, timeout_s: 300}}
overrides: [{SHORT}]
axes:
  - {{kind: values, name: n_p, field: actuators.joints.knee.lever_ratio, values: [2.5, 3.0]}}
report: {{objective: mass, best: 5, full_reports: 0}}
"""


def report_commands(out: Path) -> dict[str, list[str]]:
    """The cheapest command of each report kind, writing under ``out`` (its report: ``out/<kind>/index.html``)."""
    sweep = out / "sweep.yaml"
    sweep.parent.mkdir(parents=True, exist_ok=True)
    sweep.write_text(SWEEP, encoding="utf-8")
    return {
        "run": ["run", HOPPING, SHORT, "--no-animation", "--out", str(out / "run")],
        "size": ["size", HOPPING, SHORT, "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0]", "sizing.confirm=1",
                 "sizing.shortlist=1", "--out", str(out / "size")],
        "compare": ["compare", HOPPING, "310007+166940@hip=3,knee=3,ankle=3", "310007+166940", SHORT,
                    "--out", str(out / "compare")],
        "batch": ["batch", str(sweep), "--workers", "1", "--out", str(out / "batch")],
        "optimize": ["optimize", OCP, *TINY_OCP, "--out", str(out / "optimize")],
        "size-ocp": ["size", str(SIZING), *SIZING_TOY, "--ocp", "--out", str(out / "size-ocp")],
        "codesign": ["optimize", str(PROBLEMS / "ocp_codesign_hopping.yaml"), "ocp.mesh.intervals=8", "ocp.continuation=[]",
                     "ocp.settle_cycles=1", "pipeline.duration_s=0.7", "ocp.resimulation.closed_loop_cycles=0",
                     "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
                     "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
                     "ocp.starts.from_store=false", "--out", str(out / "codesign")],
        "pareto": ["pareto", str(PROBLEMS / "pareto_hopping.yaml"), *PARETO_TOY, "ocp.starts.from_store=false",
                   "--out", str(out / "pareto")],
        "sensitivity": ["sensitivity", HOPPING, SHORT, "--cutoffs", "10", "--turnarounds", "20", "--no-convergence",
                        "--out", str(out / "sensitivity")],
    }


def write_reports(out: Path, kinds: list[str] | None = None) -> dict[str, Path]:
    """Run the commands of :func:`report_commands`; the index.html of each report kind."""
    pages = {}
    for kind, args in report_commands(out).items():
        if kinds and kind not in kinds:
            continue
        proc = subprocess.run([sys.executable, "-m", "biped_ocp", *args], capture_output=True, text=True, timeout=900,
                              stdin=subprocess.DEVNULL, cwd=out)
        index = out / kind / "index.html"
        assert index.is_file(), f"{kind}: exit {proc.returncode}\n{proc.stderr[-2000:]}"
        pages[kind] = index
    return pages


#: Appended to a copy of the page: writes the measurements into the DOM for ``--dump-dom``.
_MEASURE = """<script>
(function () {
  var first = document.body.firstElementChild;
  var widest = null, right = 0;
  document.querySelectorAll('body *').forEach(function (el) {
    if (el.closest('.table-wrap') && !el.classList.contains('table-wrap')) return;  // scrolls inside its container
    var r = el.getBoundingClientRect().right;
    if (r > right) { right = r; widest = el.tagName + (el.className ? '.' + el.className : ''); }
  });
  var m = {scrollWidth: document.documentElement.scrollWidth, first: first ? first.id : null,
           firstText: first ? first.innerText.slice(0, 200) : '', widest: widest, right: right};
  var pre = document.createElement('pre'); pre.id = 'measure'; pre.textContent = JSON.stringify(m);
  document.body.appendChild(pre);
})();
</script>"""


def _chromium(*args: str, profile: Path) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                           "--disable-background-networking", "--disable-component-update", "--disable-sync",
                           f"--user-data-dir={profile}", f"--window-size={WIDTH},2400", *args],
                          capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)


def measure(index: Path, profile: Path) -> dict:
    """Open ``index`` (a copy with :data:`_MEASURE`) at 1280 px; the page's measurements."""
    copy = index.with_name("_measure.html")
    copy.write_text(index.read_text(encoding="utf-8").replace("</body>", _MEASURE + "</body>"), encoding="utf-8")
    try:
        proc = _chromium("--virtual-time-budget=5000", "--dump-dom", copy.as_uri(), profile=profile)
    finally:
        copy.unlink()
    found = re.search(r'<pre id="measure">(.*?)</pre>', proc.stdout, re.S)
    assert found, proc.stderr[-2000:]
    return json.loads(found.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def screenshot(index: Path, png: Path, profile: Path) -> None:
    """A PNG of ``index`` at 1280 px wide (the first 2400 px of the page)."""
    _chromium(f"--screenshot={png}", "--hide-scrollbars", index.as_uri(), profile=profile)


@pytest.mark.slow
@pytest.mark.skipif(not shutil.which(CHROMIUM), reason=f"no Chromium at {CHROMIUM} (apt-get install chromium)")
def test_every_report_fits_1280_px_and_opens_with_its_verdict(tmp_path):
    pages = write_reports(tmp_path / "reports")
    assert sorted(pages) == sorted(report_commands(tmp_path / "x"))
    for kind, index in pages.items():
        m = measure(index, tmp_path / "profile")
        assert m["first"] == "verdict-banner", (kind, m)
        assert m["scrollWidth"] <= WIDTH, (kind, m)
