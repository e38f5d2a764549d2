"""Progress output: plain lines off a terminal (CI, pipes), silent unless enabled, callbacks see every stage."""

from __future__ import annotations

import io
import re

import pytest

from biped_ocp import progress


@pytest.fixture(autouse=True)
def _off():
    yield
    progress.disable()
    progress.set_callback(None)


def test_silent_by_default(capsys):
    progress.disable()
    with progress.stage("compiling step 3"):
        pass
    progress.note("Solve_Succeeded")
    assert list(progress.track(range(3), "items")) == [0, 1, 2]
    assert capsys.readouterr() == ("", "")


def test_plain_lines_and_callback(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    stream = io.StringIO()  # not a terminal: plain mode
    progress.enable("auto", stream)
    assert progress.mode() == "plain"
    events = []
    progress.set_callback(lambda event, name, dt: events.append((event, name)))
    with progress.stage("compiling step 3"):
        for _ in progress.track(list(range(20)), "figures"):
            pass
    with pytest.raises(ValueError), progress.stage("report"):
        raise ValueError("boom")
    lines = stream.getvalue().splitlines()
    assert all(re.match(r"^\[\s*\d+\.\d s\] ", line) for line in lines), lines
    assert lines[0].endswith("compiling step 3 ...") and "figures: 20 of 20" in lines[-4]
    assert re.search(r"compiling step 3: done in \d+\.\d\d s$", lines[-3]), lines
    assert lines[-1].endswith("report: stopped after 0.0 s (ValueError)"), lines
    assert "\r" not in stream.getvalue()
    assert events[0] == ("start", "compiling step 3") and ("end", "compiling step 3") in events
    assert events[-1] == ("fail", "report")


def test_ci_forces_plain(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setenv("CI", "1")
    progress.enable("auto", Tty())
    assert progress.mode() == "plain"
    monkeypatch.delenv("CI")
    progress.enable("auto", Tty())
    assert progress.mode() == "bar"


def test_a_note_is_one_line_at_the_current_depth():
    stream = io.StringIO()
    progress.enable("plain", stream)
    with progress.stage("OCP final"):
        progress.note("IPOPT running")
    progress.note("  Solve_Succeeded, 12 iterations")
    lines = stream.getvalue().splitlines()
    assert re.match(r"^\[\s*\d+\.\d s\]   IPOPT running$", lines[1]), lines
    assert re.match(r"^\[\s*\d+\.\d s\]   Solve_Succeeded, 12 iterations$", lines[3]), lines


def test_tagged_lines_and_lines_only():
    """A worker's lines carry its job's tag while it runs it; bars become plain lines in a worker."""
    stream = io.StringIO()
    progress.enable("bar", stream)
    progress.lines_only()
    assert progress.mode() == "plain"
    with progress.tagged("start 2 of 4"):
        with progress.stage("OCP final"):
            progress.note("IPOPT running")
    progress.note("untagged")
    lines = stream.getvalue().splitlines()
    assert re.match(r"^\[\s*\d+\.\d s\] start 2 of 4 \| OCP final \.\.\.$", lines[0]), lines
    assert re.match(r"^\[\s*\d+\.\d s\] start 2 of 4 \|   IPOPT running$", lines[1]), lines
    assert re.match(r"^\[\s*\d+\.\d s\] untagged$", lines[3]), lines
    progress.disable()
    progress.lines_only()
    assert progress.mode() == "off"
