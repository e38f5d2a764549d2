"""Every command README.md shows runs and exits as the README says, so the README cannot go stale.

The commands are read from README.md's ```bash blocks (one per ``&&``-joined part, trailing comments
stripped). Each one has a rule below (run as written, or a cheap variant of it with extra overrides and
options) or a named exclusion with its reason; a command with neither fails the completeness test.
Every run is a real subprocess (``python -m biped_ocp``, no stdin) in a temporary folder, paths into the
checkout made absolute and ``/tmp/...`` or ``--out`` paths moved into that folder, so nothing is written
into the checkout. The full, as-written runs of the commands with a cheap variant are marked slow.
"""

from __future__ import annotations

import glob
import json
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from conftest import PARETO_TOY

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def readme_commands() -> list[str]:
    """The commands of README.md's bash blocks, in order, each once: a line's ``&&``-joined parts one by
    one, its trailing ``# comment`` dropped, each written back as its words joined by one space."""
    text = README.read_text(encoding="utf-8")
    commands: list[str] = []
    in_bash = False
    for line in text.splitlines():
        fence = line.strip()
        if fence.startswith("```"):
            in_bash = not in_bash and fence == "```bash"
            continue
        if not in_bash:
            continue
        words = shlex.split(line, comments=True)
        part: list[str] = []
        for word in [*words, "&&"]:
            if word != "&&":
                part.append(word)
                continue
            command = " ".join(part)
            if command and command not in commands:
                commands.append(command)
            part = []
    return commands


#: Commands the test does not run, each with the reason.
EXCLUDED = {
    # set-up and CI lines: exactly what .ci/run runs (a fresh venv, the install, lint and the test suite)
    "python3 -m venv .venv": "set-up: .ci/run creates the venv",
    ". .venv/bin/activate": "set-up: .ci/run activates the venv",
    "pip install -e .": "set-up: .ci/run installs the package (with the test extra)",
    "pip install -e .[test]": "set-up: .ci/run runs this install",
    "ruff check .": "lint: .ci/run runs it",
    "lint-imports": "layer contracts: .ci/run runs it",
    "python -m pytest -q -m not slow -n auto": "the test suite itself: .ci/run runs it",
    # placeholders
    "biped-ocp batch SWEEP --scheduler tcp://HOST:8786": "placeholders SWEEP and tcp://HOST: no sweep, no cluster",
}

#: ``run`` on the shipped hopping problem, 0.32 s of motion (one hopping cycle), no animation
SHORT = ["pipeline.duration_s=0.32", "--no-animation"]
#: optimize on a coarse mesh, one settle cycle, no continuation and no closed-loop re-simulation (with the
#: number of mesh intervals: 8 for running and co-design; hopping solves on 16, fails on 8 and 12)
TINY_OCP = ["ocp.continuation=[]", "ocp.settle_cycles=1", "pipeline.duration_s=0.7",
            "ocp.resimulation.closed_loop_cycles=0"]
#: a 3 mm (30x softer) contact and the open-loop re-simulation's velocity and current tolerances lifted to
#: 100 %: the coarse mesh does not resolve them (the test checks the command, not the mesh)
SOFT_OCP = ["contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
            "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0"]
#: size --ocp on a coarse loop (12 intervals, soft contact, two units; as tests/test_unit_loop.py)
SIZING_TOY = ["pipeline.duration_s=0.7", "report.animation=false", "ocp.mesh.intervals=12", "ocp.settle_cycles=1",
              "ocp.continuation=[]", "contact.smoothing_m=3.0e-3", "contact.friction_velocity_m_per_s=0.3",
              "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
              "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0, 4.0]", "sizing.confirm=1",
              "sizing.shortlist=1", "sizing.ocp.units=2", "sizing.ocp.screen_margin=1.0"]
TINY_SWEEP = "tiny_sweep.yaml"


@dataclass(frozen=True)
class Rule:
    """How one README command is run in the default run: as written (``cheap`` None) or with ``cheap``
    appended; ``exit_code`` is what the README documents for the command as written, ``cheap_exit`` the
    cheap variant's when it differs (the reason in the rule's comment); ``replace`` swaps words of the
    command in both runs (a path into the checkout moved into the run's folder), ``cheap_replace`` in
    the cheap variant only; ``cheap_says`` is text the cheap variant's stdout must contain."""

    exit_code: int = 0
    cheap: tuple[str, ...] | None = None
    cheap_exit: int | None = None
    replace: tuple[tuple[str, str], ...] = ()
    cheap_replace: tuple[tuple[str, str], ...] = ()
    cheap_says: str = ""


HOPPING = "biped-ocp run problems/biobiped1_hopping.yaml"
RULES: dict[str, Rule] = {
    "biped-ocp validate problems/*.yaml": Rule(),
    "biped-ocp model problems/biobiped1_running.yaml --urdf /tmp/biobiped1.urdf": Rule(),
    # as written (about 6 s): also the set-up line's last command; an infeasible design exits 0
    HOPPING: Rule(),
    HOPPING + " actuators.joints.knee.lever_ratio=2.5": Rule(),
    # the shipped design is infeasible (knee: supply_voltage): 3, as the README's comment says
    HOPPING + " --out /tmp/r --require-feasible": Rule(exit_code=3),
    "biped-ocp size problems/biobiped1_hopping.yaml": Rule(cheap=(
        "pipeline.duration_s=0.32", "sizing.motor_families=[RE]", "sizing.lever_ratios=[3.0]", "sizing.confirm=1",
        "--out", "size")),
    "biped-ocp size problems/biobiped1_hopping_sizing.yaml --ocp": Rule(cheap=(*SIZING_TOY, "--out", "size-ocp")),
    # as written (measured: 8 points, 7 feasible, the lightest alone on the front, about 4 minutes): 0
    "biped-ocp pareto problems/pareto_hopping.yaml": Rule(cheap=(*PARETO_TOY, "--out", "pareto"),
                                                            cheap_says="front: "),
    "biped-ocp compare problems/biobiped1_hopping.yaml 310007+166940@hip=3,knee=3,ankle=3 310007+166940": Rule(),
    "biped-ocp sensitivity problems/biobiped1_hopping.yaml": Rule(cheap=(
        "pipeline.duration_s=0.32", "--cutoffs", "10", "--turnarounds", "20", "--no-convergence",
        "--out", "sensitivity")),
    "biped-ocp optimize problems/ocp_hopping.yaml": Rule(cheap=(
        "ocp.mesh.intervals=16", *TINY_OCP, *SOFT_OCP, "--out", "optimize")),
    # as written (measured: status ok, 71 s, design feasible within the RE 40 + GP 42 C's ratings) and the
    # cheap variant (16 intervals: 8 do not resolve the re-simulation's joint angles): 0; both say the
    # objective's positive work is smoothed
    # (the cheap variant's one stage as the file's first: a wide efficiency switch, without the ratings;
    # straight from the template guess at 0.5 W with the ratings it took 99 s, with it 29 s: measured)
    "biped-ocp optimize problems/ocp_running.yaml": Rule(cheap=(
        "ocp.mesh.intervals=16", "ocp.continuation=[{efficiency_switch_w: 20.0, ratings: false}]", *TINY_OCP[1:],
        "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0",
        "ocp.resimulation.rating_tolerance=100", "--out", "optimize"), cheap_says="positive work smoothed in the objective"),
    # as written (measured: status ok, about 5 minutes) and the cheap variant (8 intervals, tolerances lifted): 0
    "biped-ocp optimize problems/ocp_codesign_hopping.yaml": Rule(cheap=(
        "ocp.mesh.intervals=8", *TINY_OCP, *SOFT_OCP, "--out", "optimize"),
        cheap_says="co-design: baseline"),
    # the cheap variant: the same sweep file reduced to one unit, one n_p and two knee springs, 0.32 s each
    "biped-ocp batch problems/sweeps/hopping_units_pipeline.yaml --workers 2": Rule(
        cheap=("--out", "batch"), cheap_replace=(("problems/sweeps/hopping_units_pipeline.yaml", TINY_SWEEP),)),
    # a coarse retargeting (30 intervals, no continuation, no closed loop, no pipeline), its open-loop
    # re-simulation's tolerances lifted (the coarse mesh does not resolve it: the test checks the command);
    # as written the optimum's closed loop departs (README "Known limitations"): implausible, exit 1
    "biped-ocp retarget biped_ocp/data/gait/running_mean_cycle.csv": Rule(exit_code=1, cheap_exit=0, cheap=(
        "ocp.mesh.intervals=30", "ocp.continuation=[]", "ocp.resimulation.closed_loop_cycles=0",
        "ocp.resimulation.joint_tolerance_deg=90", "ocp.resimulation.base_tolerance_m=1.0",
        "ocp.resimulation.velocity_tolerance=1.0", "ocp.resimulation.current_tolerance=1.0", "--no-pipeline",
        "--out", "retarget"), cheap_says="retargeted gait file"),
    "biped-ocp catalog list --family RE --voltage 24": Rule(),
    "biped-ocp catalog drivers": Rule(),
    # written into the run's folder, not over the checkout's schema (compared with it below)
    "biped-ocp schema problem --out schemas/problem.schema.json": Rule(
        replace=(("schemas/problem.schema.json", "problem.schema.json"),)),
    "biped-ocp --version": Rule(),
}


def test_every_readme_command_has_a_rule_or_an_exclusion():
    commands = readme_commands()
    assert any(c.startswith("biped-ocp ") for c in commands), "no biped-ocp command found in README.md"
    missing = [c for c in commands if c not in RULES and c not in EXCLUDED]
    assert not missing, f"README commands with neither a run rule nor an exclusion: {missing}"
    stale = [c for c in [*RULES, *EXCLUDED] if c not in commands]
    assert not stale, f"rules or exclusions for commands the README no longer shows: {stale}"


def _write_tiny_sweep(folder: Path) -> None:
    """The README's sweep reduced: one unit (RE 30 + GP 32 C 66:1), n_p 3, two knee springs, 0.32 s."""
    sweep = yaml.safe_load((ROOT / "problems/sweeps/hopping_units_pipeline.yaml").read_text(encoding="utf-8"))
    sweep["base"] = str((ROOT / "problems/sweeps" / sweep["base"]).resolve())
    sweep["overrides"] = [o for o in sweep["overrides"] if not o.startswith("pipeline.duration_s=")]
    sweep["overrides"].append("pipeline.duration_s=0.32")
    units, n_p, k_knee = sweep["axes"]
    assert (units["kind"], n_p["name"], k_knee["name"]) == ("units", "n_p", "k_knee")
    units.update(motors=["310007"], ratio_min=60, ratio_max=70)
    n_p["values"] = [3.0]
    k_knee["num"] = 2
    sweep["report"]["full_reports"] = 1
    (folder / TINY_SWEEP).write_text(yaml.safe_dump(sweep, sort_keys=False), encoding="utf-8")


def _argv(command: str, rule: Rule, folder: Path, cheap: bool) -> list[str]:
    """The command's words as a subprocess's argv: checkout paths absolute (globs expanded), ``/tmp/x``
    moved to ``folder/x``, the rule's replacements made; with ``cheap`` its extras appended, an ``--out``
    of the extras replacing the command's own."""
    words = shlex.split(command)
    assert words[0] == "biped-ocp"
    swaps = dict(rule.replace) | (dict(rule.cheap_replace) if cheap else {})
    extras = list(rule.cheap or ()) if cheap else []
    if "--out" in extras:
        at = extras.index("--out")
        extras[at + 1] = str(folder / extras[at + 1])
        if "--out" in words:
            del words[words.index("--out"):words.index("--out") + 2]
    argv = [sys.executable, "-m", "biped_ocp"]
    for word in words[1:]:
        word = swaps.get(word, word)
        if "*" in word:
            hits = sorted(glob.glob(word, root_dir=ROOT))
            assert hits, f"{word} matches nothing in the checkout"
            argv += [str(ROOT / h) for h in hits]
        elif word.startswith("/tmp/"):
            argv.append(str(folder / word.removeprefix("/tmp/")))
        elif "/" in word and "=" not in word and (ROOT / word).exists():
            argv.append(str(ROOT / word))
        else:
            argv.append(word)
    return argv + extras


def _run(command: str, folder: Path, cheap: bool, timeout: float) -> subprocess.CompletedProcess:
    rule = RULES[command]
    if cheap and TINY_SWEEP in dict(rule.cheap_replace).values():
        _write_tiny_sweep(folder)
    proc = subprocess.run(_argv(command, rule, folder, cheap), capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL, cwd=folder)
    expected = rule.cheap_exit if cheap and rule.cheap_exit is not None else rule.exit_code
    said = f"{command}{' (cheap variant)' if cheap else ''}: exit {proc.returncode}\n{proc.stdout[-1500:]}\n" \
           f"{proc.stderr[-3000:]}"
    assert "Traceback (most recent call last)" not in proc.stdout + proc.stderr, said
    assert proc.returncode == expected, said
    if cheap:
        assert rule.cheap_says in proc.stdout, said
    return proc


def _check_outputs(command: str, folder: Path) -> None:
    """What the README says some commands write, where it says (relative to the run's folder)."""
    if command == HOPPING:
        assert (folder / "reports/biobiped1_hopping/index.html").is_file()
    elif command == HOPPING + " actuators.joints.knee.lever_ratio=2.5":
        assert list(folder.glob("reports/biobiped1_hopping__*/index.html"))
    elif command == HOPPING + " --out /tmp/r --require-feasible":
        summary = json.loads((folder / "r/summary.json").read_text(encoding="utf-8"))
        assert summary["status"] == "ok" and summary["design"] in ("infeasible", "not rated")
    elif command.startswith("biped-ocp schema problem"):
        assert (folder / "problem.schema.json").read_bytes() == (ROOT / "schemas/problem.schema.json").read_bytes()


DEFAULT = [c for c in RULES]
FULL = [c for c, rule in RULES.items() if rule.cheap is not None]


@pytest.mark.parametrize("command", DEFAULT)
def test_readme_command_runs(command, tmp_path):
    """As written, or its cheap variant where the rule has one."""
    cheap = RULES[command].cheap is not None
    _run(command, tmp_path, cheap=cheap, timeout=600)
    if not cheap:
        _check_outputs(command, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("command", FULL)
def test_readme_command_runs_as_written(command, tmp_path):
    """The full run of a command that has a cheap variant (minutes to hours on 2 cores)."""
    _run(command, tmp_path, cheap=False, timeout=6 * 3600)
    _check_outputs(command, tmp_path)
