"""One CLI grammar: positional overrides in every verb, ``pipeline`` an alias of ``run``, argument
checks before any work, and an example closing every verb's ``--help``."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from biped_ocp import api
from biped_ocp.cli import problem_cmd
from biped_ocp.cli.grammar import is_override, split_units
from biped_ocp.cli.main import _register, app, main
from biped_ocp.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
CATALOG = str(ROOT / "problems" / "biobiped1_hopping_catalog.yaml")
UNIT = "310007+166940"


def _verbs() -> list[list[str]]:
    _register([])  # every command module, the lazy catalog group included
    verbs = [[c.name or c.callback.__name__] for c in app.registered_commands if not c.hidden]
    for group in app.registered_groups:
        verbs += [[group.name, c.name or c.callback.__name__] for c in group.typer_instance.registered_commands]
    return verbs


@pytest.mark.parametrize("verb", _verbs(), ids=" ".join)
def test_every_help_ends_with_an_example(verb, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "250")  # no wrapping: the example is one line
    with pytest.raises(SystemExit) as exc:
        main([*verb, "--help"])
    assert exc.value.code == 0
    lines = [line.strip() for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert (lines[-1] + " ").startswith(f"Example: biped-ocp {' '.join(verb)} "), lines[-3:]


@pytest.mark.parametrize("text, override", [("pipeline.duration_s=0.64", True), ("name=x", True),
                                            ("actuators.joints.knee.lever_ratio=3", True), (UNIT, False),
                                            (f"{UNIT}@hip=3,knee=3,ankle=3", False), ("...", False),
                                            ("a+b=3", False)])
def test_override_or_unit(text, override):
    assert is_override(text) is override


def test_split_units_keeps_the_order_and_refuses_the_rest():
    units, overrides = split_units([UNIT, "pipeline.duration_s=0.64", f"{UNIT}@hip=3,knee=3,ankle=3", "a.b=1"])
    assert units == [UNIT, f"{UNIT}@hip=3,knee=3,ankle=3"] and overrides == ["pipeline.duration_s=0.64", "a.b=1"]
    for bad in ([UNIT, "..."], ["pipeline.duration_s=0.64"]):
        with pytest.raises(UserError):
            split_units(bad)


def _no_work(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("work began before the arguments were checked")

    monkeypatch.setattr(api, "simulate", fail)
    monkeypatch.setattr(api, "model", fail)


@pytest.mark.parametrize("args, message", [([UNIT, "..."], "argument '...': neither a unit nor an override"),
                                           (["..."], "argument '...'"),
                                           (["NOSUCH+166940"], "unknown motor 'NOSUCH'"),
                                           ([f"{UNIT}@foot=3"], "n_p for foot that the robot lacks")])
def test_compare_checks_its_arguments_before_any_work(args, message, monkeypatch, capsys, tmp_path):
    _no_work(monkeypatch)
    start = time.perf_counter()
    with pytest.raises(SystemExit) as exc:
        main(["compare", CATALOG, *args, "--out", str(tmp_path / "c")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert time.perf_counter() - start < 10.0


@pytest.mark.parametrize("form", [["pipeline.duration_s=0.32"], ["--set", "pipeline.duration_s=0.32"]])
def test_compare_takes_overrides_as_every_verb_does(form, monkeypatch, capsys):
    seen = {}

    def stop(loaded, units, **kwargs):
        seen.update(overrides=list(loaded.overrides), units=list(units))
        raise UserError("stopped by the test")

    monkeypatch.setattr(api, "compare", stop)
    with pytest.raises(SystemExit) as exc:
        main(["compare", CATALOG, UNIT, *form])
    assert exc.value.code == 2 and "stopped by the test" in capsys.readouterr().err
    assert seen == {"overrides": ["pipeline.duration_s=0.32"], "units": [UNIT]}


def test_pipeline_is_an_alias_of_run(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(problem_cmd, "_pipeline", lambda *args: calls.append(args) or 0)
    for verb in ("run", "pipeline"):
        with pytest.raises(SystemExit) as exc:
            main([verb, CATALOG, "pipeline.duration_s=0.32", "--no-convergence", "--no-animation"])
        assert exc.value.code == 0
    assert len(calls) == 2 and calls[0] == calls[1]
    with pytest.raises(SystemExit):
        main(["pipeline", "--help"])
    assert "An alias of 'run'" in capsys.readouterr().out
